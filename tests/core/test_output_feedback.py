"""Output-feedback controllers from their specs: design, simulation, metrics, export description."""

from __future__ import annotations

import numpy as np
import pytest

from core.base.errors import EngineError, ScenarioError
from core.design.controllers import DiscreteSpec, LQGSpec, StaticOutputSpec
from core.engine import SimulationSpec, run_simulation
from core.exports.description import engine_metrics
from core.exports.saved import describe_saved
from core.models.model import StateSpaceModel
from core.models.params import BumpRoad, StepRoad, TimeGrid
from core.output_feedback.designs import (
    design_output_feedback,
    output_feedback_response,
    sampled_dt,
    sampled_grid,
)
from core.output_feedback.discrete import SampledLaw, sampled_data_response
from core.output_feedback.loop_metrics import SCENARIO_METRICS
from core.output_feedback.sampled_run import run_law

Q_MILD = [1.0, 1.0, 1.0, 0.1]
GRID = TimeGrid(duration_s=5.0, dt_s=1e-3)


def test_compiled_run_is_the_python_run_bit_for_bit(qcar: StateSpaceModel) -> None:
    # reference: core.output_feedback.discrete.SampledLaw.run (the order of the exported C code):
    # the numba
    # loop must give the same floats exactly, on a designed controller and on a random law
    d = design_output_feedback(qcar, DiscreteSpec(kind="discrete", Q_diag=Q_MILD, R=1e-8))
    ctrl = d.discrete
    assert ctrl is not None
    r = sampled_data_response(qcar, ctrl, StepRoad(amplitude_m=0.1), GRID, seed=3)
    assert np.array_equal(run_law(ctrl.law, r.measurements), ctrl.run(r.measurements))
    rng = np.random.default_rng(0)
    nc, p = 7, 3
    law = SampledLaw(
        rng.standard_normal((nc, nc)) * 0.3,
        rng.standard_normal((nc, p)),
        rng.standard_normal((1, nc)),
        rng.standard_normal((1, p)),
        rng.standard_normal((nc, 1)),
        0.005,
        1,
    )
    Y = rng.standard_normal((400, p))
    assert np.array_equal(run_law(law, Y), law.run(Y))


def test_sampled_grid_divides_the_period() -> None:
    # reference: arithmetic; 200 Hz on the half-car's 2 ms step grid needs 5/3 ms
    s = DiscreteSpec(kind="discrete", Q_diag=[1.0] * 14, R=1e-7)
    assert sampled_dt(s, 2e-3, given=False) == pytest.approx(5e-3 / 3, rel=1e-15)
    assert sampled_dt(s, 1e-3, given=False) == pytest.approx(1e-3, rel=1e-15)
    assert sampled_dt(s, 5e-3, given=False) == pytest.approx(5e-3)
    assert sampled_dt(s, 2e-3, given=True) == 2e-3  # given: kept (and refused later)
    lqg = LQGSpec(kind="lqg", Q_diag=[1.0] * 14, R=1e-7)
    assert sampled_dt(lqg, 2e-3, given=False) == 2e-3
    g = sampled_grid(s, TimeGrid(duration_s=20.0, dt_s=2e-3), given=False)
    assert g.n_points == 12001


@pytest.mark.parametrize("kind", ["lqg", "discrete", "static_output"])
def test_metrics_are_the_export_metrics(qcar: StateSpaceModel, kind: str) -> None:
    # reference: core.exports.description.engine_metrics of the same design (the numbers every
    # export
    # prints): the service's metrics come from the same trajectories and the same kernel
    # reduction, so they are equal exactly
    from core.models.presets import PAPER_QUARTER_CAR

    spec = {"kind": kind, "Q_diag": Q_MILD, "R": 1e-8}
    d = describe_saved(
        name="x",
        vehicle="quarter-car",
        params=PAPER_QUARTER_CAR.model_dump(),
        controller_spec=spec,
        controller={"kind": kind},
        max_force_n=2e4,
    )
    r = run_simulation(SimulationSpec(controller=spec))
    want = engine_metrics(d)
    assert set(want) == set(SCENARIO_METRICS)
    for k, v in want.items():
        assert r.response.metrics[k] == v, k


def test_closed_form_cost_is_the_integral_without_noise(qcar: StateSpaceModel) -> None:
    # reference: the trapezoidal integral of the same noise-free response over the horizon
    # (cost_j_horizon_s) against J in closed form (Lyapunov, core.simulation.evaluation) of the LQG
    # loop
    d = design_output_feedback(qcar, LQGSpec(kind="lqg", Q_diag=Q_MILD, R=1e-8))
    grid = TimeGrid(duration_s=10.0, dt_s=5e-4)
    m = output_feedback_response(
        qcar, d, StepRoad(amplitude_m=0.1), grid, seed=None
    ).response.metrics
    assert m["cost_j_s"] == pytest.approx(m["cost_j_horizon_s"], rel=1e-5)
    assert m["dominant_pole_re_1_s"] == pytest.approx(d.closed_loop_poles[0].real, rel=1e-12)


def test_discrete_poles_and_their_s_equivalents(qcar: StateSpaceModel) -> None:
    # reference: z = exp(s dt) for every nonzero pole of the sampled loop
    d = design_output_feedback(qcar, DiscreteSpec(kind="discrete", Q_diag=Q_MILD, R=1e-8))
    ctrl = d.discrete
    assert ctrl is not None
    z = ctrl.closed_loop_poles
    nz = z[np.abs(z) > 1e-9]
    back = np.exp(d.closed_loop_poles * ctrl.dt)
    assert back.size == nz.size
    for p in back:
        assert np.min(np.abs(nz - p)) < 1e-10
    assert d.to_json()["closed_loop_poles_z"][0] == [z[0].real, z[0].imag]


def test_static_output_feedback_and_errors(qcar: StateSpaceModel) -> None:
    s = design_output_feedback(qcar, StaticOutputSpec(kind="static_output", Q_diag=Q_MILD, R=1e-8))
    assert s.controller.Ac.shape == (0, 0) and s.kind == "static_output"
    bump = BumpRoad(height_m=0.05, wavelength_m=7.0, speed_m_s=10.0, start_m=2.0, n_bumps=1)
    r = output_feedback_response(qcar, s, bump, TimeGrid(duration_s=3.0, dt_s=1e-3), seed=1)
    assert r.samples["time"] == "continuous" and len(r.samples["measurements"]) == 3
    with pytest.raises(EngineError) as e:
        design_output_feedback(
            qcar, LQGSpec(kind="lqg", Q_diag=Q_MILD, R=1e-8, sensors=[{"name": "state:Z2"}])
        )
    assert e.value.loc == ("sensors",)
    d = design_output_feedback(qcar, DiscreteSpec(kind="discrete", Q_diag=Q_MILD, R=1e-8))
    with pytest.raises(ScenarioError, match="whole multiple"):
        output_feedback_response(qcar, d, StepRoad(), TimeGrid(duration_s=1.0, dt_s=3e-3))
