"""Seeded noisy simulation of output-feedback loops on every road."""

from __future__ import annotations

import numpy as np
import pytest

from core.design.methods import design_lqr
from core.models.iso8608 import ISO8608Road
from core.models.model import StateSpaceModel
from core.models.params import BumpRoad, HalfCosineBump, StepRoad, TimeGrid
from core.output_feedback.lqg import OutputFeedback, design_lqg
from core.output_feedback.noisy_response import noise_samples, noisy_output_feedback_response

ROADS = [
    StepRoad(amplitude_m=0.1),
    BumpRoad(height_m=0.05, wavelength_m=7.0, speed_m_s=10.0, start_m=5.0, n_bumps=2),
    HalfCosineBump(height_m=0.1, length_m=2.0, speed_m_s=10.0, start_m=5.0),
    ISO8608Road(length_m=40.0),
]


def _lqg(model: StateSpaceModel) -> OutputFeedback:
    if model.n_states == 4:
        return design_lqg(model, design_lqr(model, np.diag([1.0, 1.0, 1.0, 0.1]), 1e-8))
    return design_lqg(model, design_lqr(model, np.eye(14) * 1e3, 1e-7))


@pytest.mark.parametrize("car", ["qcar", "hcar"])
@pytest.mark.parametrize("road", ROADS, ids=lambda r: r.kind)
def test_every_road_with_noise(car: str, road: object, request: pytest.FixtureRequest) -> None:
    # reference: the noiseless run of the same loop (linearity: the difference is the
    # response to the noise alone, which must be small but present)
    model: StateSpaceModel = request.getfixturevalue(car)
    c = _lqg(model)
    grid = TimeGrid(duration_s=5.0, dt_s=1e-3)
    r = noisy_output_feedback_response(model, c, road, grid, seed=3)  # type: ignore[arg-type]
    r0 = noisy_output_feedback_response(model, c, road, grid, seed=None)  # type: ignore[arg-type]
    assert r.metrics["stable"]
    f, f0 = r.outputs["actuator_force"], r0.outputs["actuator_force"]
    assert np.all(np.isfinite(f))
    assert 0 < np.max(np.abs(f - f0)) < 0.5 * max(np.max(np.abs(f0)), 1.0)
    assert set(r.estimates) == set(model.state_names) == set(r.relative_states)
    assert set(r.measurements) == set(c.measurement.names)


def test_same_seed_same_run_and_noise_statistics(qcar: StateSpaceModel) -> None:
    # reference: numpy.random.default_rng(seed): a seed fixes the sequence; the samples
    # have variance V / dt with V = rho^2 / 2 (core.models.sensors convention)
    c = _lqg(qcar)
    grid = TimeGrid(duration_s=2.0, dt_s=1e-3)
    a = noisy_output_feedback_response(qcar, c, ROADS[0], grid, seed=11)
    b = noisy_output_feedback_response(qcar, c, ROADS[0], grid, seed=11)
    d = noisy_output_feedback_response(qcar, c, ROADS[0], grid, seed=12)
    np.testing.assert_array_equal(a.outputs["actuator_force"], b.outputs["actuator_force"])
    assert not np.array_equal(a.outputs["actuator_force"], d.outputs["actuator_force"])
    V = c.measurement.V
    v = noise_samples(V, 200_000, 1e-3, 5)
    np.testing.assert_allclose(np.var(v, axis=0), np.diag(V) / 1e-3, rtol=0.02)
    assert a.noise_std["body_acceleration"] == pytest.approx(np.sqrt(V[0, 0] / 1e-3), rel=1e-12)


def test_estimate_tracks_the_relative_state(qcar: StateSpaceModel) -> None:
    # reference: the true relative state x - Pi w; with the default sensors the
    # estimation error of the working space stays far below its motion
    c = _lqg(qcar)
    r = noisy_output_feedback_response(
        qcar, c, ROADS[2], TimeGrid(duration_s=5.0, dt_s=1e-3), seed=1
    )
    err = r.estimates["Z2-Z1"] - r.relative_states["Z2-Z1"]
    assert np.max(np.abs(err)) < 0.05 * np.max(np.abs(r.relative_states["Z2-Z1"]))
    # the axle accelerometer's measurement includes its road-velocity term
    assert "axle_acceleration" in r.measurements
