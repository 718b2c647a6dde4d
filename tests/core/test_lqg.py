"""LQG and static output feedback: separation, limits, the frame of the estimate."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from core.design.methods import design_lqr
from core.models.loop import closed_loop
from core.models.model import StateSpaceModel
from core.models.params import HalfCosineBump, StepRoad
from core.models.roads import road_profile
from core.models.sensors import full_state_sensors
from core.numerics.foh import foh_trajectories
from core.output_feedback.lqg import design_lqg, output_feedback_loop, static_output_feedback

#: A quarter-car LQR (skyhook-heavy weights) and a mild one (about 20 % overshoot).
Q_STIFF = np.diag([1e5, 1e3, 1e4, 10.0])
Q_MILD = np.diag([1.0, 1.0, 1.0, 0.1])


def _match(a: np.ndarray, b: np.ndarray) -> float:
    """Largest relative distance between two pole sets, optimally paired."""
    D = np.abs(a[:, None] - b[None, :])
    i, j = linear_sum_assignment(D)
    return float(np.max(D[i, j] / np.maximum(np.abs(b[j]), 1.0)))


@pytest.mark.parametrize("car", ["qcar", "hcar"])
def test_separation_principle(car: str, request: pytest.FixtureRequest) -> None:
    # reference: separation principle: the closed-loop poles of plant + LQG are
    # eig(A - B K) together with eig(A_z - L C_z) (estimator's pair)
    model: StateSpaceModel = request.getfixturevalue(car)
    Q = Q_MILD if model.n_states == 4 else np.eye(model.n_states) * 1e3
    lqr = design_lqr(model, Q, 1e-8 if model.n_states == 4 else 1e-7)
    c = design_lqg(model, lqr)
    assert c.kalman is not None
    want = np.concatenate([np.linalg.eigvals(model.A - model.B_u @ lqr.K), c.kalman.error_poles])
    assert _match(c.closed_loop_poles, want) <= 1e-8
    assert c.stable


def _lqg_vs_lqr(model: StateSpaceModel, K: np.ndarray, density: float, road: object) -> float:
    c = design_lqg(model, K, full_state_sensors(model, density))
    loop = output_feedback_loop(model, c.measurement, c.Ac, c.Bc, c.Cc, c.Dc)
    dt = 1e-3
    t = np.arange(6001) * dt
    w = road_profile(road, t, model.axle_positions_m)  # type: ignore[arg-type]
    p = c.measurement.n_sensors
    u = np.hstack([w, np.zeros((t.size, p))])
    Y = foh_trajectories(loop.A[None], loop.B[None], loop.C[None], loop.D[None], u, dt)[0]
    Y = Y[loop.blocks["outputs"]]
    cl = closed_loop(model, K)
    Y0 = foh_trajectories(cl.A[None], cl.B[None], cl.C[None], cl.D[None], w, dt)[0]
    # the first sample of a road step is excluded: a strictly proper controller
    # cannot answer at t = 0 what u = -K x does (the step's impulse through C1)
    s = slice(1, None)
    return float(np.max(np.max(np.abs(Y[:, s] - Y0[:, s]), axis=1) / np.max(np.abs(Y0), axis=1)))


def test_lqg_with_every_state_measured_tends_to_the_lqr(qcar: StateSpaceModel) -> None:
    # reference: LQR (core.models.loop.closed_loop): with every state measured the Kalman
    # filter's gain grows as V^-1/2 and the LQG loop tends to u = -K x; the error
    # falls as sqrt(V) (a decade per two decades of V), here on a half-cosine bump
    K = design_lqr(qcar, Q_STIFF, 1e-8).K
    bump = HalfCosineBump(height_m=0.1, length_m=2.0, speed_m_s=10.0, start_m=5.0)
    errs = [_lqg_vs_lqr(qcar, K, float(np.sqrt(2 * V)), bump) for V in (1e-10, 1e-12, 1e-14)]
    assert errs[-1] <= 1e-6
    for a, b in itertools.pairwise(errs):
        assert 5.0 <= a / b <= 20.0
    step = [
        _lqg_vs_lqr(qcar, K, float(np.sqrt(2 * V)), StepRoad(amplitude_m=0.1))
        for V in (1e-10, 1e-12, 1e-14)
    ]
    assert step[-1] <= 1e-5 and 5.0 <= step[0] / step[1] <= 20.0


def test_lqg_feeds_k_on_the_height_above_the_road(qcar: StateSpaceModel) -> None:
    # reference: core.output_feedback.estimation frame analysis: with accelerometers and a
    # deflection
    # sensor the LQG's K entry on Z2 acts on Z2 - w, so on a road step the body returns
    # to its height over the road (DC gain 1), while u = -K x on absolute Z2 does not
    lqr = design_lqr(qcar, Q_MILD, 1e-8)
    c = design_lqg(qcar, lqr)
    loop = output_feedback_loop(qcar, c.measurement, c.Ac, c.Bc, c.Cc, c.Dc)
    ib = qcar.output_index("body_position")
    assert loop.dc_gain_roads()[ib, 0] == pytest.approx(1.0, abs=1e-9)
    cl = closed_loop(qcar, lqr.K)
    dc = (cl.D - cl.C @ np.linalg.solve(cl.A, cl.B))[ib, 0]
    assert abs(dc - 1.0) > 0.01
    np.testing.assert_allclose(c.K_z, lqr.K, rtol=0, atol=0)  # basis is the identity here
    assert any("relative to the road" in n for n in c.notes)


def test_static_output_feedback_with_every_state_is_the_lqr(qcar: StateSpaceModel) -> None:
    # reference: u = -F y with y = x is u = -K x exactly when F = K
    lqr = design_lqr(qcar, Q_MILD, 1e-8)
    s = static_output_feedback(qcar, lqr, full_state_sensors(qcar, 1e-3))
    assert s.F is not None and s.fit_residual is not None
    np.testing.assert_allclose(s.F[:, : qcar.n_states], lqr.K, rtol=1e-9)
    assert s.fit_residual <= 1e-9
    assert _match(s.closed_loop_poles, np.asarray(lqr.closed_loop_poles)) <= 1e-9


def test_static_output_feedback_leaves_out_the_axle_accelerometer(qcar: StateSpaceModel) -> None:
    # reference: a static gain on a sensor with road-velocity feedthrough would pass
    # the white road velocity straight to the force (core.output_feedback.lqg module docstring)
    lqr = design_lqr(qcar, Q_STIFF, 1e-8)
    s = static_output_feedback(qcar, lqr)
    assert s.F is not None
    i = s.measurement.names.index("axle_acceleration")
    assert s.F[0, i] == 0.0
    assert s.fit_residual is not None and s.fit_residual > 1e-3  # K is not in the row space
    assert s.n_states == 0
    if not s.stable:
        assert any("NOT stable" in n for n in s.notes)
