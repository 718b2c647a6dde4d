"""Actuator force and power, and force saturation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from core.base.errors import ScenarioError
from core.design.methods import design_lqr, design_place
from core.models.loop import closed_loop
from core.models.model import StateSpaceModel
from core.models.params import StepRoad, TimeGrid
from core.models.presets import PAPER_BUMP_ROAD, PAPER_FSFB_POLES
from core.models.roads import road_profile
from core.numerics.foh import foh_trajectories
from core.simulation.response import simulate
from core.studies.actuator import (
    _final_outputs,
    _step_limited,
    actuator_demand,
    demand_of_response,
    saturated_response,
    saturation_study,
)

GRID = TimeGrid(duration_s=5.0, dt_s=1e-3)
ROAD = StepRoad(amplitude_m=0.1)


def test_limit_above_the_peak_changes_nothing(qcar: StateSpaceModel) -> None:
    # reference: core.simulation.response.simulate (the linear engine); a limit the force never
    # reaches must give exactly the linear result
    c = design_place(qcar, PAPER_FSFB_POLES)
    lin = simulate(qcar, c, ROAD, GRID)
    peak = lin.metrics["force_peak_n"]
    assert isinstance(peak, float)
    sat = saturated_response(qcar, c, ROAD, GRID, force_limit_n=peak * 1.0001)
    assert sat.first_saturation_s is None and sat.fraction_saturated == 0.0
    for name, y in lin.outputs.items():
        scale = max(float(np.max(np.abs(y))), 1e-300)
        assert np.max(np.abs(sat.outputs[name] - y)) <= 1e-12 * scale, name
    rep = saturation_study(qcar, c, ROAD, GRID, force_limit_n=peak * 1.0001)
    assert all(v == 0.0 for v in rep.change.values() if v is not None)
    assert rep.linear["body_position_overshoot_pct"] == pytest.approx(
        lin.metrics["body_position_overshoot_pct"], rel=1e-12
    )


@pytest.mark.parametrize("vehicle", ["qcar", "hcar"])
def test_limited_stepping_is_exact_while_unsaturated(
    vehicle: str, request: pytest.FixtureRequest
) -> None:
    # reference: foh_trajectories of the linear closed loop. The step-by-step scheme used
    # once the limit is reached must itself be the linear discretisation when the limit
    # is never hit (so switching to it cannot change an unsaturated response)
    model: StateSpaceModel = request.getfixturevalue(vehicle)
    n = model.n_states
    c = design_lqr(model, np.eye(n) * 1e3, 1e-7)
    t = np.asarray(np.arange(2001) * 1e-3, dtype=np.float64)
    road = PAPER_BUMP_ROAD.model_copy(update={"start_m": 2.0, "height_m": 0.05})
    w = road_profile(road, t, model.axle_positions_m)
    X = _step_limited(model, c.K, w, 1e-3, 1e12, 0, np.zeros(n))
    cl = closed_loop(model, c.K)
    ref = foh_trajectories(
        cl.A[None], cl.B[None], np.eye(n)[None], np.zeros((1, n, w.shape[1])), w, 1e-3
    )
    ref_x = ref[0].T
    assert np.max(np.abs(X - ref_x)) <= 1e-12 * np.max(np.abs(ref_x))


def test_saturated_response_matches_an_ode_solver(qcar: StateSpaceModel) -> None:
    # reference: scipy solve_ivp (DOP853, rtol 1e-11) of x~' = A x~ + B_u sat(-K x) + B_w~ w
    c = design_place(qcar, PAPER_FSFB_POLES)
    L = 300.0
    h = ROAD.amplitude_m
    K = c.K[0]

    def rhs(_t: float, x: np.ndarray) -> np.ndarray:
        u = float(np.clip(-(K @ (x + qcar.B_wd[:, 0] * h)), -L, L))
        out: np.ndarray = qcar.A @ x + qcar.B_u[:, 0] * u + qcar.B_w_shifted[:, 0] * h
        return out

    errors = []
    for dt in (1e-3, 5e-4):
        grid = TimeGrid(duration_s=2.5, dt_s=dt)
        sat = saturated_response(qcar, c, ROAD, grid, force_limit_n=L)
        assert sat.first_saturation_s is not None and 0 < sat.fraction_saturated < 1
        sol = solve_ivp(
            rhs, (0.0, 2.5), np.zeros(4), t_eval=sat.t, rtol=1e-11, atol=1e-14, method="DOP853"
        )
        X = sol.y
        u = np.clip(-(K @ (X + qcar.B_wd[:, [0]] * h)), -L, L)
        ref = qcar.C @ X + qcar.D_u @ u[None] + qcar.D_w_shifted * h
        for name in ("body_position", "working_space", "body_acceleration", "actuator_force"):
            i = qcar.output_index(name)
            err = np.max(np.abs(sat.outputs[name] - ref[i])) / np.max(np.abs(ref[i]))
            assert err <= 1e-6, (dt, name)
        errors.append(
            np.max(np.abs(sat.outputs["body_position"] - ref[0])) / np.max(np.abs(ref[0]))
        )
        assert np.max(np.abs(sat.outputs["actuator_force"])) <= L
    # second order: halving dt divides the error by ~4 (only the steps into and out of
    # saturation are approximate)
    assert errors[0] / errors[1] > 3.0


def test_limited_steady_state(qcar: StateSpaceModel) -> None:
    # reference: the plant's steady state under the constant limit force,
    # x~ = -A^-1 (B_u L + B_w~ h), when the FSFB's steady force (11 % offset) exceeds it
    c = design_place(qcar, PAPER_FSFB_POLES)
    grid = TimeGrid(duration_s=12.0, dt_s=1e-3)
    lin_final = _final_outputs(qcar, c.K, np.array([0.1]), None)
    assert lin_final is not None
    f_ss = abs(lin_final[qcar.output_index("actuator_force")])
    L = 0.5 * f_ss
    sat = saturated_response(qcar, c, ROAD, grid, force_limit_n=L)
    lim_final = _final_outputs(qcar, c.K, np.array([0.1]), L)
    assert lim_final is not None
    x = -np.linalg.solve(
        qcar.A, qcar.B_u[:, 0] * math.copysign(L, lin_final[-1]) + 0.1 * qcar.B_w_shifted[:, 0]
    )
    ib = qcar.output_index("body_position")
    assert lim_final[ib] == pytest.approx(float(qcar.C[ib] @ x), rel=1e-12)
    assert sat.outputs["body_position"][-1] == pytest.approx(lim_final[ib], rel=1e-6)
    rep = saturation_study(qcar, c, ROAD, grid, force_limit_n=L)
    json.dumps(rep.to_json(), allow_nan=False)
    assert rep.limited["force_peak_n"] == pytest.approx(L)
    assert rep.change["force_peak_n"] is not None and rep.change["force_peak_n"] < 0
    sse = 100 * abs(0.1 - lim_final[ib]) / 0.1
    assert rep.limited["body_position_steady_state_error_pct"] == pytest.approx(sse, rel=1e-9)


def test_limit_bounds_a_linearly_unstable_loop(qcar: StateSpaceModel) -> None:
    # reference: statics. u = 1.2 K2 (Z2 - Z1) makes the suspension a negative spring, so
    # the linear loop diverges; limited to 2 kN the passive spring wins for large strokes
    # and the body settles where K2 ws + 2 kN balance: ws = -2000 / K2 (front end up)
    K = np.array([[0.0, 0.0, -1.2 * 59_600.0, 0.0]])
    grid = TimeGrid(duration_s=20.0, dt_s=1e-3)
    sat = saturated_response(qcar, K, StepRoad(amplitude_m=0.01), grid, force_limit_n=2000.0)
    assert sat.first_saturation_s is not None
    json.dumps(sat.to_json(), allow_nan=False)
    assert np.max(np.abs(sat.outputs["actuator_force"])) <= 2000.0
    ws = sat.outputs["working_space"][-1]
    assert abs(ws) == pytest.approx(2000.0 / 59_600.0, rel=1e-3)


def test_demand_closed_form() -> None:
    # reference: f = F sin, v = V sin over whole periods: P = F V sin^2, mean F V / 2,
    # RMS F V sqrt(3/8), peak F V
    dt = 1e-3
    t = np.arange(10001) * dt
    F, V = 2000.0, 0.3
    s = np.sin(2 * np.pi * 2.0 * t)
    d = actuator_demand(F * s, V * s, dt)
    assert d.values["power_peak_w"] == pytest.approx(F * V, rel=1e-6)
    assert d.values["power_mean_w"] == pytest.approx(F * V / 2, rel=1e-9)
    assert d.values["power_rms_w"] == pytest.approx(F * V * math.sqrt(3 / 8), rel=1e-9)
    assert d.values["force_rms_n"] == pytest.approx(F / math.sqrt(2), rel=1e-9)
    assert d.energy_absorbed_j == 0.0
    assert d.energy_supplied_j == pytest.approx(F * V / 2 * 10.0, rel=1e-9)


def test_demand_of_a_response(qcar: StateSpaceModel) -> None:
    # reference: the force and power figures of core.simulation.response.simulate's metrics
    c = design_place(qcar, PAPER_FSFB_POLES)
    r = simulate(qcar, c, ROAD, GRID)
    d = demand_of_response(r)
    assert d.values["force_peak_n"] == pytest.approx(r.metrics["force_peak_n"], rel=1e-15)
    assert d.values["force_rms_n"] == pytest.approx(r.metrics["force_rms_n"], rel=1e-15)
    assert d.values["power_peak_w"] == pytest.approx(r.metrics["power_peak_w"], rel=1e-15)
    assert set(d.to_json()) >= {"power_rms_w", "power_mean_w"}


def test_bad_limits(qcar: StateSpaceModel) -> None:
    c = design_place(qcar, PAPER_FSFB_POLES)
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ScenarioError, match="force_limit_n"):
            saturated_response(qcar, c, ROAD, GRID, force_limit_n=bad)
    with pytest.raises(ScenarioError, match="same length"):
        actuator_demand([1.0, 2.0], [1.0], 0.1)


def test_saturation_study_keeps_both_responses_to_plot(qcar: StateSpaceModel) -> None:
    from core.studies.actuator import SERIES_POINTS

    c = design_place(qcar, PAPER_FSFB_POLES)
    grid = TimeGrid(duration_s=5.0, dt_s=0.001)
    road = StepRoad(amplitude_m=1.0)
    rep = saturation_study(qcar, c, road, grid, force_limit_n=5000.0)
    series = rep.to_json()["series"]
    assert isinstance(series, dict)
    t = np.asarray(series["t"])
    assert t.size <= SERIES_POINTS and t[0] == 0.0
    step = round((t[1] - t[0]) / grid.dt_s)
    # reference: the limited response of saturated_response, every step-th sample
    ref = saturated_response(qcar, c, road, grid, force_limit_n=5000.0)
    lim = np.asarray(series["outputs"]["actuator_force"]["limited"])
    np.testing.assert_allclose(lim, ref.outputs["actuator_force"][::step], rtol=1e-12, atol=1e-9)
    assert np.max(np.abs(lim)) <= 5000.0 * (1 + 1e-12)
    # reference: the unlimited closed loop of foh_trajectories on the same road
    cl = closed_loop(qcar, c)
    Y = foh_trajectories(cl.A[None], cl.B[None], cl.C[None], cl.D[None], ref.road, grid.dt_s)[0]
    i = qcar.output_index("body_position")
    lin = np.asarray(series["outputs"]["body_position"]["linear"])
    np.testing.assert_allclose(lin, Y[i][::step], rtol=1e-12, atol=1e-12)
