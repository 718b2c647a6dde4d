"""Batched exact simulation against python-control, and step metrics."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy import linalg

from core.design.methods import design_lqr, design_place, passive, poles_from_specs
from core.models.loop import stack_closed_loops
from core.models.model import StateSpaceModel
from core.models.params import CostWeights, StepRoad, TimeGrid
from core.models.presets import PAPER_BUMP_ROAD, PAPER_FSFB_POLES, PAPER_SPECS
from core.models.roads import road_profile
from core.numerics.foh import foh_trajectories
from core.numerics.lyapunov import lyapunov_batch, quadratic_cost_from_state
from core.simulation.evaluation import _step_metrics
from core.simulation.response import simulate


def _rel_err(y: np.ndarray, ref: np.ndarray) -> float:
    scale = np.max(np.abs(ref), axis=1, keepdims=True)
    keep = scale[:, 0] > 0
    return float(np.max(np.abs(y - ref)[keep] / scale[keep]))


def _gains(model: StateSpaceModel) -> np.ndarray:
    n = model.n_states
    gains = [passive(model).K, design_lqr(model, np.eye(n) * 1e3, 1e-7).K]
    if n == 4:
        gains += [
            design_place(model, PAPER_FSFB_POLES).K,
            design_place(model, poles_from_specs(model, PAPER_SPECS)).K,
            design_lqr(model, np.diag([1e5, 1e3, 1e4, 10.0]), 1e-8).K,
        ]
    return np.stack(gains)


@pytest.mark.parametrize("vehicle", ["qcar", "hcar"])
@pytest.mark.parametrize("scenario", ["step", "bumps"])
def test_batch_equals_forced_response(
    vehicle: str, scenario: str, request: pytest.FixtureRequest
) -> None:
    # reference: control.forced_response (same first-order hold) per controller, 1e-9 relative
    model: StateSpaceModel = request.getfixturevalue(vehicle)
    dt = 1e-3
    t = np.arange(8001) * dt
    road = (
        StepRoad(amplitude_m=0.1)
        if scenario == "step"
        else PAPER_BUMP_ROAD.model_copy(update={"start_m": 20.0})
    )
    w = road_profile(road, t, model.axle_positions_m)
    cl = stack_closed_loops(model, _gains(model))
    Y = foh_trajectories(cl.A, cl.B, cl.C, cl.D, w, dt)
    for i in range(cl.A.shape[0]):
        sys = control.ss(cl.A[i], cl.B[i], cl.C[i], cl.D[i])
        ref = control.forced_response(sys, t, w.T).outputs
        assert _rel_err(Y[i], ref) <= 1e-9, i


def test_diverging_response_is_reported() -> None:
    A = np.array([[[5.0]]])
    B = np.array([[[1.0]]])
    C = np.array([[[1.0]]])
    D = np.zeros((1, 1, 1))
    with pytest.raises(ValueError, match="diverged"):
        foh_trajectories(A, B, C, D, np.ones((20_001, 1)), 1e-3)


def test_open_loop_step_matches_table3(qcar: StateSpaceModel) -> None:
    # reference: Table 3 "Open-loop" (29.429 %, 1.97 s); paper-notes: 29.43 %, 1.977 s
    r = simulate(qcar, passive(qcar), StepRoad(amplitude_m=1.0), TimeGrid(duration_s=5, dt_s=1e-3))
    assert r.metrics["body_position_overshoot_pct"] == pytest.approx(29.43, abs=0.005)
    assert r.metrics["body_position_settling_time_s"] == pytest.approx(1.977, abs=1.5e-3)
    assert r.metrics["body_position_steady_state_error_pct"] == pytest.approx(0.0, abs=1e-9)
    # the passive loop settles on the step height: both definitions agree
    assert r.metrics["body_position_overshoot_final_pct"] == pytest.approx(
        r.metrics["body_position_overshoot_pct"], rel=1e-12
    )


STEP_KEYS = {
    "body_position_overshoot_pct",
    "body_position_overshoot_final_pct",
    "body_position_settling_time_s",
    "body_position_settling_time_final_s",
    "body_position_rise_time_s",
    "body_position_peak_time_s",
    "body_position_final_m",
}


def test_step_metrics_second_order_analytic() -> None:
    # reference: eqs. (7)-(8) are exact for overshoot of a pure second-order system;
    # settling time against a fine brute-force search of the envelope crossing
    zeta, wn = 0.4, 5.0
    t = np.linspace(0, 6, 60_001)
    wd = wn * np.sqrt(1 - zeta**2)
    phi = np.arccos(zeta)
    y = 1 - np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / np.sqrt(1 - zeta**2)
    m = _step_metrics(t, y[None], np.array([1.0]), 1.0, STEP_KEYS)
    mp = 100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))
    assert m["body_position_overshoot_pct"][0] == pytest.approx(mp, rel=1e-6)
    assert m["body_position_overshoot_final_pct"][0] == pytest.approx(mp, rel=1e-6)
    assert m["body_position_peak_time_s"][0] == pytest.approx(np.pi / wd, abs=1e-4)
    outside = np.abs(y - 1) > 0.02
    ts = t[np.flatnonzero(outside)[-1]]
    assert m["body_position_settling_time_s"][0] == pytest.approx(ts, abs=2e-4)
    assert m["body_position_settling_time_final_s"][0] == pytest.approx(ts, abs=2e-4)


def test_step_metrics_relative_to_the_reference_and_to_the_final_value() -> None:
    # reference: analytic. y = 1.1 (1 - exp(-t)) settles 10 % above a unit step: its peak
    # (at t = 10 s) rises 100 (1.1 (1 - e^-10) - 1) % above the reference, never over its
    # own final value; it ends outside the 2 % band around the step (settling time inf),
    # while the band of 2 % of its own final value is entered for good at t = ln 50
    t = np.linspace(0, 10, 100_001)
    y = 1.1 * (1 - np.exp(-t))
    m = _step_metrics(t, y[None], np.array([1.1]), 1.0, STEP_KEYS)
    peak = 1.1 * (1 - np.exp(-10.0))
    assert m["body_position_overshoot_pct"][0] == pytest.approx(100 * (peak - 1.0), rel=1e-9)
    assert m["body_position_overshoot_final_pct"][0] == 0.0
    assert m["body_position_settling_time_s"][0] == np.inf
    assert m["body_position_settling_time_final_s"][0] == pytest.approx(np.log(50), abs=1e-6)


def test_step_metrics_signal_settling_to_zero() -> None:
    # reference: analytic; y = exp(-t) settles to 0: its own band is 2 % of the peak, t = ln 50
    t = np.linspace(0, 10, 100_001)
    m = _step_metrics(t, np.exp(-t)[None], np.array([0.0]), 1.0, STEP_KEYS)
    assert m["body_position_settling_time_final_s"][0] == pytest.approx(np.log(50), abs=1e-6)
    assert m["body_position_overshoot_final_pct"][0] == 0.0
    assert m["body_position_settling_time_s"][0] == np.inf  # never near the unit step


def test_unsettled_signal_has_infinite_settling_time() -> None:
    t = np.linspace(0, 1, 1001)
    m = _step_metrics(t, np.sin(20 * t)[None] + 1, np.array([1.0]), 1.0, STEP_KEYS)
    assert m["body_position_settling_time_s"][0] == np.inf
    assert m["body_position_settling_time_final_s"][0] == np.inf


def test_lyapunov_batch_matches_scipy(qcar: StateSpaceModel) -> None:
    # reference: scipy.linalg.solve_continuous_lyapunov
    cl = stack_closed_loops(qcar, _gains(qcar))
    Qc = np.einsum("nri,nrj->nij", cl.C[:, :3], cl.C[:, :3])
    P = lyapunov_batch(cl.A, Qc)
    for i in range(P.shape[0]):
        ref = linalg.solve_continuous_lyapunov(cl.A[i].T, -Qc[i])
        np.testing.assert_allclose(P[i], ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())


def test_lyapunov_batch_large_order_matches_scipy_and_a_pole_at_zero_is_inf() -> None:
    # reference: scipy.linalg.solve_continuous_lyapunov (Bartels-Stewart) at n = 14
    rng = np.random.default_rng(0)
    A = rng.normal(size=(3, 14, 14)) - 6 * np.eye(14)
    Qc = np.einsum("nij,nkj->nik", A, A)  # symmetric
    P = lyapunov_batch(A, Qc)
    for i in range(3):
        ref = linalg.solve_continuous_lyapunov(A[i].T, -Qc[i])
        np.testing.assert_allclose(P[i], 0.5 * (ref + ref.T), rtol=1e-10, atol=1e-12)
    # a pole at the origin: lambda_i + lambda_j = 0, the cost integral diverges.
    # scipy would warn and perturb; the kernel says inf (a null cost), no warning
    A0 = np.diag(np.r_[0.0, -np.arange(1.0, 14.0)])[None]
    assert np.all(np.isinf(lyapunov_batch(A0, np.eye(14)[None])))


def test_closed_form_cost_equals_long_simulation(qcar: StateSpaceModel) -> None:
    # reference: trapezoidal integral of the simulated deviations over 20 s on 0.1 ms
    c = design_place(qcar, PAPER_FSFB_POLES)
    r = simulate(qcar, c, StepRoad(amplitude_m=1.0), TimeGrid(duration_s=20, dt_s=1e-4))
    cl = stack_closed_loops(qcar, c.K[None])
    yf = (cl.D - cl.C @ np.linalg.solve(cl.A, cl.B))[0, :, 0]
    names = ["actuator_force", "body_position", "body_velocity"]
    cw = CostWeights()
    wts = np.array([cw.q1_force, cw.q2_position, cw.q3_velocity])
    dev = np.stack([r.outputs[n] - yf[qcar.output_index(n)] for n in names])
    j_sim = np.trapezoid(wts @ dev**2, dx=1e-4)
    assert r.metrics["cost_j_s"] == pytest.approx(j_sim, rel=1e-5)
    # the horizon integral of the same deviations
    assert r.metrics["cost_j_horizon_s"] == pytest.approx(j_sim, rel=1e-12)
    e0 = np.linalg.solve(cl.A[0], cl.B[0, :, 0])
    rows = [qcar.output_index(n) for n in names]
    j = quadratic_cost_from_state(cl.A, cl.C[:, rows], wts, e0[None])
    assert j[0] == pytest.approx(r.metrics["cost_j_s"], rel=1e-12)


def test_iso8608_road_through_simulate(qcar: StateSpaceModel) -> None:
    # reference: core.models.iso8608.axle_roads is the road the response reports
    from core.models.iso8608 import ISO8608Road, axle_roads

    road = ISO8608Road(road_class="B", length_m=100.0, seed=3)
    r = simulate(qcar, passive(qcar), road, TimeGrid(duration_s=10.0, dt_s=2e-3))
    np.testing.assert_array_equal(r.road, axle_roads(road, r.t, qcar.axle_positions_m))
    assert 0 < r.metrics["body_accel_wk_rms_m_s2"] < r.metrics["body_accel_rms_m_s2"] * 1.5
    assert "body_position_overshoot_pct" not in r.metrics  # a step metric: not on this road
