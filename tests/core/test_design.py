"""Controllers: pole placement, LQR, typed errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import linalg

from core.base.errors import PolePlacementError, UncontrollableError, WeightError
from core.design.methods import (
    damping_from_overshoot,
    design_lqr,
    design_place,
    dominant_poles_from_specs,
    poles_from_specs,
)
from core.models.model import StateSpaceModel, modes
from core.models.presets import PAPER_FSFB_POLES, PAPER_SPECS


def _match(achieved: np.ndarray, want: np.ndarray) -> float:
    return max(float(np.min(np.abs(achieved - z)) / abs(z)) for z in want)


def test_fsfb_places_the_papers_poles(qcar: StateSpaceModel) -> None:
    # reference: property eig(A - B K) == requested poles (issue 2: 1e-8 relative)
    c = design_place(qcar, PAPER_FSFB_POLES)
    eig = np.linalg.eigvals(qcar.A - qcar.B_u @ c.K)
    assert _match(eig, np.array(PAPER_FSFB_POLES)) <= 1e-8
    assert c.stable


def test_eq7_eq8_dominant_pair() -> None:
    # reference: eqs. (7)-(8) and paper-notes 4: Mp 25 % -> zeta 0.404, zeta wn = 4/1.8
    zeta = damping_from_overshoot(25.0)
    assert zeta == pytest.approx(0.40371, abs=1e-5)
    assert np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2)) == pytest.approx(0.25, rel=1e-12)
    p, pc = dominant_poles_from_specs(PAPER_SPECS)
    assert p.real == pytest.approx(-4 / 1.8, rel=1e-12)
    assert -p.real / abs(p) == pytest.approx(zeta, rel=1e-12)
    assert pc == p.conjugate()


def test_poles_from_specs_keep_the_wheel_hop_pair(qcar: StateSpaceModel) -> None:
    # reference: paper-notes 4 (the second pair is the open-loop wheel-hop pair)
    poles = poles_from_specs(qcar, PAPER_SPECS)
    hop = modes(qcar)[1].pole
    assert np.min(np.abs(poles - hop)) < 1e-12
    c = design_place(qcar, poles)
    assert _match(np.linalg.eigvals(qcar.A - qcar.B_u @ c.K), poles) <= 1e-8


def test_half_car_fsfb_keeps_uncontrollable_mode(hcar: StateSpaceModel) -> None:
    poles = poles_from_specs(hcar, PAPER_SPECS)
    c = design_place(hcar, poles)
    assert c.stable and any("uncontrollable" in n for n in c.notes)
    moved = poles.copy()
    moved = np.where(np.abs(np.abs(moved.imag) - 29.439) < 1e-2, moved * 1.5, moved)
    with pytest.raises(UncontrollableError, match="not controllable from the actuator"):
        design_place(hcar, moved)


@pytest.mark.parametrize(
    ("poles", "match"),
    [
        ([-1, -1, -2, -3], "repeated 2 times"),
        ([-1, -2, -3], "3 given, the model has 4 states"),
        ([-1, -2, -3, 0.5], r"not in the open left half-plane"),
        ([-1, -2, complex(-3, 1), complex(-3, 2)], "no complex conjugate"),
        ([-1, -2, -3, float("nan")], "finite"),
    ],
)
def test_bad_poles_are_refused(qcar: StateSpaceModel, poles: list[complex], match: str) -> None:
    with pytest.raises(PolePlacementError, match=match):
        design_place(qcar, poles)


def test_lqr_satisfies_riccati_and_matches_scipy(qcar: StateSpaceModel) -> None:
    # reference: eq. (10) residual, and scipy.linalg.solve_continuous_are
    Q = np.diag([1e4, 1e2, 1e3, 1.0])
    R = np.array([[1e-8]])
    c = design_lqr(qcar, Q, R)
    A, B = qcar.A, qcar.B_u
    P = c.P
    assert P is not None
    res = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T) @ P + Q
    scale = np.linalg.norm(A.T @ P, 2) + np.linalg.norm(Q, 2)
    assert np.linalg.norm(res, 2) / scale <= 1e-8
    P_ref = linalg.solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(P, P_ref, rtol=1e-8, atol=1e-8 * np.abs(P_ref).max())
    np.testing.assert_allclose(c.K, np.linalg.solve(R, B.T @ P_ref), rtol=1e-8)
    assert c.stable


@pytest.mark.parametrize(
    ("Q", "R", "match"),
    [
        (np.eye(3), 1.0, r"Q has shape \(3, 3\) but should be \(4, 4\)"),
        (np.diag([1.0, -1.0, 1.0, 1.0]), 1.0, "positive semidefinite"),
        (np.eye(4), 0.0, "R must be positive definite"),
        (np.eye(4), -1.0, "R must be positive definite"),
        (np.full((4, 4), np.inf), 1.0, "finite"),
        (np.eye(4), [[1.0, 0.0]], r"R has shape \(1, 2\)"),
    ],
)
def test_bad_weights_are_refused(qcar: StateSpaceModel, Q: object, R: object, match: str) -> None:
    with pytest.raises(WeightError, match=match):
        design_lqr(qcar, Q, R)  # type: ignore[arg-type]


def test_a_non_symmetric_q_is_its_symmetric_part(qcar: StateSpaceModel) -> None:
    # analytic: x'Qx = x'((Q + Q')/2)x, so both weightings give the same LQR
    skew = np.triu(np.full((4, 4), 7.0), 1)
    Q = np.diag([1e4, 1e2, 1e3, 1.0]) + skew - skew.T  # symmetric part: the diagonal
    a = design_lqr(qcar, Q, 1e-8)
    b = design_lqr(qcar, np.diag([1e4, 1e2, 1e3, 1.0]), 1e-8)
    np.testing.assert_allclose(a.K, b.K, rtol=1e-12)


def test_errors_are_value_errors() -> None:
    assert issubclass(WeightError, ValueError)
    assert issubclass(UncontrollableError, ValueError)


# --- zeros of road -> output (the pole-zero map, issue 11) ------------------------------


def _tf_at(A: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, s: complex) -> complex:
    return complex(c @ np.linalg.solve(s * np.eye(A.shape[0]) - A, b) + d)


def test_loop_zeros_quarter_car_match_the_numerator_roots() -> None:
    from scipy import signal

    from core.models.loop import loop_zeros
    from core.models.vehicles import vehicle

    m = vehicle("quarter-car").model()
    i = m.output_index("body_position")
    # reference: roots of the numerator of scipy's ss2tf (well conditioned on 4 states)
    num, _ = signal.ss2tf(m.A, m.B_w_shifted[:, [0]], m.C[[i]], m.D_w_shifted[[i]][:, [0]])
    coeffs = np.where(np.abs(num[0]) > 1e-9 * np.max(np.abs(num[0])), num[0], 0.0)
    ref = np.sort_complex(np.roots(np.trim_zeros(coeffs, "f")))
    z = np.sort_complex(loop_zeros(m)["body_position"])
    np.testing.assert_allclose(z, ref, rtol=1e-9)


@pytest.mark.parametrize("name", ["quarter-car", "half-car"])
def test_loop_zeros_closed_loop_make_the_transfer_vanish(name: str) -> None:
    from core.design.controllers import LQRSpec, design_controller
    from core.models.loop import close_loops, loop_zeros
    from core.models.vehicles import vehicle

    m = vehicle(name).model()
    K = design_controller(m, LQRSpec(kind="lqr", Q_diag=[1.0] * m.n_states, R=1e-8)).K
    zs = loop_zeros(m, K)
    cl = close_loops(m, K)
    i = m.output_index("body_position")
    b, c, d = cl.B[:, 0], cl.C[i], float(cl.D[i, 0])
    poles = np.linalg.eigvals(cl.A)
    assert zs["body_position"].size > 0
    for z in zs["body_position"]:
        if np.min(np.abs(poles - z)) < 1e-6 * max(1.0, abs(z)):
            continue  # a decoupling zero cancels a pole: G is finite there
        # reference: G(s) = c (sI - A)^-1 b + d evaluated directly; it vanishes at a zero
        near = abs(_tf_at(cl.A, b, c, d, z * 1.01 + 0.5))
        assert abs(_tf_at(cl.A, b, c, d, z)) < 1e-6 * near
