"""Estimator model, detectability and Kalman gains (continuous and discrete)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy import integrate, linalg

from core.models.model import StateSpaceModel
from core.models.process_noise import road_noise
from core.models.sensors import SensorSpec, default_sensors, full_state_sensors, measurement
from core.output_feedback.estimation import (
    discrete_kalman,
    discrete_noise,
    estimator_model,
    kalman,
    pbh_detectability,
)


def _est(model: StateSpaceModel, sensors: object = None, **kw: float) -> object:
    meas = measurement(model, default_sensors(model) if sensors is None else sensors)  # type: ignore[arg-type]
    return estimator_model(model, meas, road_noise(model), **kw)


def test_common_heave_is_removed_on_the_quarter_car(qcar: StateSpaceModel) -> None:
    # reference: a heave of body, axle and road together deflects no spring, so no
    # accelerometer or deflection sensor sees it (statics); the frame is Z2 -> Z2 - w
    est = _est(qcar)
    assert est.detectability.removed_directions == 1
    v = est.removed[:, 0] / est.removed[0, 0]
    np.testing.assert_allclose(v, [1, 0, 0, 0, 1], atol=1e-12)  # Z2 and the road
    np.testing.assert_allclose(est.frame[:, 0], [1, 0, 0, 0], atol=1e-12)
    assert est.detectability.detectable


def test_half_car_frame_is_the_static_configuration_on_the_road(hcar: StateSpaceModel) -> None:
    # reference: statics. The removed directions are the rigid motions with every
    # spring at rest (heave, pitch, bogie rocking): three, spanning every road, so
    # Pi w is the static equilibrium for road w: A Pi + B_w = 0.
    est = _est(hcar)
    assert est.detectability.removed_directions == 3
    np.testing.assert_allclose(
        hcar.A @ est.frame + hcar.B_w, 0, atol=1e-8 * np.max(np.abs(hcar.B_w))
    )
    assert est.n_states == hcar.n_states


def test_an_absolute_sensor_keeps_the_road_states(qcar: StateSpaceModel) -> None:
    # reference: with every state measured, B_w has full column rank, so the road is
    # observable from x' (nothing to remove)
    est = _est(qcar, full_state_sensors(qcar, 1e-3))
    assert est.detectability.removed_directions == 0
    assert est.n_states == qcar.n_states + qcar.n_roads


def test_pbh_detectability_small_examples() -> None:
    # reference: analytic PBH on 2x2 examples
    A = np.array([[0.0, 1.0], [0.0, -1.0]])
    ok, bad, _ = pbh_detectability(A, np.array([[0.0, 1.0]]))  # mode at 0 not seen
    assert not ok and len(bad) == 1 and abs(bad[0]) < 1e-12
    ok, bad, _ = pbh_detectability(A, np.array([[1.0, 0.0]]))
    assert ok and not bad
    ok, bad, _ = pbh_detectability(np.diag([-1.0, -2.0]), np.array([[1.0, 0.0]]))
    assert ok and len(bad) == 1  # unobservable but stable: detectable
    ok, _, _ = pbh_detectability(np.diag([0.5, 2.0]), np.array([[1.0, 0.0]]), discrete=True)
    assert not ok


@pytest.mark.parametrize("car", ["qcar", "hcar"])
def test_kalman_gain_without_cross_covariance_is_control_lqe(
    car: str, request: pytest.FixtureRequest
) -> None:
    # reference: control.lqe (python-control) and scipy's CARE, L = P C' R^-1
    model: StateSpaceModel = request.getfixturevalue(car)
    sensors = [s for s in default_sensors(model) if "axle" not in s.name]
    est = _est(model, sensors)
    kf = kalman(est)
    assert not kf.cross_covariance
    _, R, _ = est.noise_intensities
    # the unscaled solves below leave a relative Riccati residual of ~5e-7 on the
    # half-car (R spans 6 decades); kalman() solves for unit-diagonal outputs
    GWG = est.G @ est.W @ est.G.T
    res = est.A @ kf.P + kf.P @ est.A.T - kf.P @ est.C.T @ np.linalg.solve(R, est.C @ kf.P) + GWG
    assert np.linalg.norm(res) <= 1e-10 * np.linalg.norm(GWG)
    # L = P C' R^-1 computed two ways (kalman() works on scaled outputs): each product of
    # n-term sums is exact to gamma_n = n eps per entry *of the absolute products*
    # (Higham, Accuracy and Stability, 3.5), not of |L|, which cancels on the half-car
    # (1.7e-12 relative seen on an AMD EPYC); two such roundings give the 2 n eps bound
    Ri = np.linalg.inv(R)
    scale = np.abs(kf.P) @ np.abs(est.C.T) @ np.abs(Ri)
    bound = 2 * kf.P.shape[0] * np.finfo(float).eps * scale
    assert np.all(np.abs(kf.L - kf.P @ est.C.T @ Ri) <= bound)
    L_ref, _, _ = control.lqe(est.A, est.G, est.C, est.W, R, method="scipy")
    np.testing.assert_allclose(kf.L, L_ref, rtol=1e-5, atol=1e-9 * np.max(np.abs(L_ref)))
    P = linalg.solve_continuous_are(est.A.T, est.C.T, GWG, R)
    L2 = P @ est.C.T @ np.linalg.inv(R)
    np.testing.assert_allclose(kf.L, L2, rtol=0, atol=1e-5 * np.max(np.abs(L2)))
    assert np.all(kf.error_poles.real < 0)


def _kleinman(
    A: np.ndarray,
    C: np.ndarray,
    Qx: np.ndarray,
    R: np.ndarray,
    S: np.ndarray,
    P: np.ndarray,
    steps: int = 4,
) -> np.ndarray:
    """Newton-Kleinman refinement of a filter Riccati solution (cross term S)."""
    Ri = np.linalg.inv(R)
    for _ in range(steps):
        L = (P @ C.T + S) @ Ri
        Ak = A - L @ C
        P = linalg.solve_continuous_lyapunov(Ak, -(Qx - S @ L.T - L @ S.T + L @ R @ L.T))
        P = 0.5 * (P + P.T)
    out: np.ndarray = (P @ C.T + S) @ Ri
    return out


@pytest.mark.parametrize(("car", "rtol"), [("qcar", 1e-9), ("hcar", 1e-7)])
def test_kalman_gain_with_road_velocity_feedthrough(
    car: str, rtol: float, request: pytest.FixtureRequest
) -> None:
    # reference: scipy.linalg.solve_continuous_are with its cross term s = S (an
    # independent path to the decorrelated control.lqe used by the engine), refined by
    # Newton-Kleinman steps; L = (P C' + S) R^-1. The half-car (cond R ~ 3e10, pivot
    # at 1e8 N/m) fixes its gain to ~1e-8 of its largest entry by any method.
    model: StateSpaceModel = request.getfixturevalue(car)
    est = _est(model)
    kf = kalman(est)
    assert kf.cross_covariance
    Qx, R, S = est.noise_intensities
    P = linalg.solve_continuous_are(est.A.T, est.C.T, Qx, R, s=S)
    L_ref = _kleinman(est.A, est.C, Qx, R, S, P)
    np.testing.assert_allclose(kf.L, L_ref, rtol=0, atol=rtol * np.max(np.abs(L_ref)))
    # the filter Riccati residual is zero
    res = (
        est.A @ kf.P
        + kf.P @ est.A.T
        - (kf.P @ est.C.T + S) @ np.linalg.solve(R, est.C @ kf.P + S.T)
        + Qx
    )
    assert np.max(np.abs(res)) <= 1e-8 * np.max(np.abs(Qx))


def test_discrete_noise_is_the_integral(qcar: StateSpaceModel) -> None:
    # reference: scipy.integrate.quad_vec of e^(As) G W G' e^(A's) over one period
    est = _est(qcar)
    dt = 5e-3
    Phi, Gamma, Qd, Rd, _ = discrete_noise(est, dt)
    Qx, R, _ = est.noise_intensities
    ref, _ = integrate.quad_vec(
        lambda s: linalg.expm(est.A * s) @ Qx @ linalg.expm(est.A.T * s),
        0.0,
        dt,
        epsabs=0,
        epsrel=1e-12,
    )
    np.testing.assert_allclose(Qd, ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))
    np.testing.assert_allclose(Phi, linalg.expm(est.A * dt), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(Rd, R / dt, rtol=1e-15)
    assert Gamma.shape == (est.n_states, 1)


@pytest.mark.parametrize("dens", [(1e-12, 1e6), (1e-9, 1e3), (1e-12, 1e-12)])
def test_sensor_noise_many_decades_apart_is_solved(
    qcar: StateSpaceModel, dens: tuple[float, float]
) -> None:
    # the unscaled Riccati solvers refuse R = diag(rho^2) once its entries are more
    # than 1/eps apart ("Matrix r is numerically singular"); the filter of the
    # scaled outputs is the same filter. Reference: the Riccati equations' residuals
    sensors = [SensorSpec("state:Z2", dens[0]), SensorSpec("working_space", dens[1])]
    est = _est(qcar, sensors)
    _, R, _ = est.noise_intensities
    kf = kalman(est)
    GWG = est.G @ est.W @ est.G.T
    res = est.A @ kf.P + kf.P @ est.A.T - kf.P @ est.C.T @ np.linalg.solve(R, est.C @ kf.P) + GWG
    assert np.linalg.norm(res) <= 1e-8 * max(np.linalg.norm(GWG), np.linalg.norm(est.A @ kf.P))
    assert np.all(kf.error_poles.real < 0)
    dt = 1 / 200
    kd = discrete_kalman(est, dt)
    Phi, _, Qd, Rd, Sd = discrete_noise(est, dt)
    assert _dare_residual(kd.P, Phi, est.C, Qd, Rd, Sd) <= 1e-8
    assert np.all(np.abs(kd.error_poles) < 1)


def _dare_residual(
    P: np.ndarray, Phi: np.ndarray, C: np.ndarray, Qd: np.ndarray, Rd: np.ndarray, Sd: np.ndarray
) -> float:
    """Relative residual of the filter DARE with cross term (the equation itself)."""
    K = Phi @ P @ C.T + Sd
    res = Phi @ P @ Phi.T - K @ np.linalg.solve(C @ P @ C.T + Rd, K.T) + Qd - P
    return float(np.linalg.norm(res) / np.linalg.norm(P))


@pytest.mark.parametrize(("car", "rtol"), [("qcar", 1e-9), ("hcar", 1e-5)])
def test_discrete_kalman_gain_is_control_dlqe(
    car: str, rtol: float, request: pytest.FixtureRequest
) -> None:
    # references: the filter DARE's own residual; control.dlqe (uncorrelated sensors)
    # and scipy's DARE with cross term: predictor gain L = (Phi P C' + S)(C P C' + R)^-1.
    # On the half-car R spans 6 decades: the unscaled solvers carry ~1e-6 of relative
    # error there (discrete_kalman solves for unit-diagonal outputs), hence rtol 1e-5
    model: StateSpaceModel = request.getfixturevalue(car)
    dt = 1 / 200
    plain = _est(model, [s for s in default_sensors(model) if "axle" not in s.name])
    kf = discrete_kalman(plain, dt)
    Phi, _, Qd, Rd, _ = discrete_noise(plain, dt)
    assert _dare_residual(kf.P, Phi, plain.C, Qd, Rd, 0 * plain.C.T) <= 1e-11
    L_ref, _, _ = control.dlqe(Phi, np.eye(plain.n_states), plain.C, Qd, Rd, method="scipy")
    np.testing.assert_allclose(kf.L, L_ref, rtol=rtol, atol=rtol * np.max(np.abs(L_ref)))
    corr = _est(model)
    kc = discrete_kalman(corr, dt)
    Phi, _, Qd, Rd, Sd = discrete_noise(corr, dt)
    assert _dare_residual(kc.P, Phi, corr.C, Qd, Rd, Sd) <= 1e-11
    P = linalg.solve_discrete_are(Phi.T, corr.C.T, Qd, Rd, s=Sd)
    L2 = (Phi @ P @ corr.C.T + Sd) @ np.linalg.inv(corr.C @ P @ corr.C.T + Rd)
    np.testing.assert_allclose(kc.L, L2, rtol=0, atol=rtol * np.max(np.abs(L2)))
    assert np.all(np.abs(kc.error_poles) < 1)


def test_force_noise_is_validated_and_enters_like_the_force(qcar: StateSpaceModel) -> None:
    est = _est(qcar, force_noise_density=50.0)
    np.testing.assert_allclose(est.G[:, -1], est.B[:, 0], rtol=1e-15)
    assert est.W[-1, -1] == pytest.approx(50.0**2 / 2, rel=1e-15)
    from core.output_feedback.estimation import EstimatorError

    with pytest.raises(EstimatorError, match="force_noise_density"):
        _est(qcar, force_noise_density=-1.0)
