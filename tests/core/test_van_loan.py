"""The sampled Gramian: the integral it names, also on a stiff model (no overflow)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, linalg

from core.engine import resolve
from core.numerics.van_loan import sampled_gramian
from core.output_feedback.discrete import discrete_cost


def _quad(F: np.ndarray, Q: np.ndarray, dt: float) -> np.ndarray:
    # reference: scipy.integrate.quad_vec of e^(F's) Q e^(Fs) over the period
    out, _ = integrate.quad_vec(
        lambda s: linalg.expm(F.T * s) @ Q @ linalg.expm(F * s), 0.0, dt, epsabs=0, epsrel=1e-12
    )
    return np.asarray(out)


@pytest.mark.parametrize("scale", [1.0, 1e3, 1e6])
def test_sampled_gramian_is_the_integral(scale: float) -> None:
    rng = np.random.default_rng(7)
    F = scale * (rng.standard_normal((4, 4)) - 3 * np.eye(4))
    Q = rng.standard_normal((4, 4))
    Q = Q @ Q.T
    dt = 5e-3
    E, W = sampled_gramian(F, Q, dt)
    ref = _quad(F, Q, dt)
    assert np.all(np.isfinite(W))
    np.testing.assert_allclose(W, ref, rtol=0, atol=1e-9 * np.max(np.abs(ref)))
    np.testing.assert_allclose(E, linalg.expm(F * dt), rtol=1e-9, atol=1e-300)
    assert np.array_equal(W, W.T)


def test_discrete_weights_of_a_stiff_half_car_are_finite() -> None:
    # a 6 kg rear axle on a 1.7e7 N s/m damper: |lambda| ~ 1e6 1/s, e^(|lambda| dt) at 5 ms
    # overflowed Van Loan's one-step form (found by schemathesis: "Q must be symmetric")
    params = {"intermediate_suspension_damping": 1.75e7, "cg_height": 0.675, "rear_axle_mass": 6.0}
    _, _, model = resolve("half-car", params)
    Q = np.diag(np.linspace(1.0, 1e12, model.n_states))
    R = np.array([[3.9e11]])
    Qd, Rd, Nd = discrete_cost(model.A, model.B_u, Q, R, 5e-3)
    assert all(np.all(np.isfinite(x)) for x in (Qd, Rd, Nd))
    # the held-input cost is at least the period times R (the state part adds to it)
    assert Rd[0, 0] >= 5e-3 * R[0, 0] * (1 - 1e-12)
    assert np.min(np.linalg.eigvalsh(Qd)) >= -1e-9 * np.max(np.abs(Qd))
