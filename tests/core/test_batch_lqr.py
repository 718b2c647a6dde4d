"""Batched LQR against python-control, its residual, and failures marked as such."""

from __future__ import annotations

import control
import numpy as np
import pytest

from core.models.model import StateSpaceModel
from core.numerics.batch_lqr import lqr_batch
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import ga_problem, weights_from_genes


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
def test_equals_control_lqr(vehicle: str, qcar: StateSpaceModel, hcar: StateSpaceModel) -> None:
    # reference: control.lqr (scipy's Schur solver) per member, 1e-9 relative (issue 16)
    model = qcar if vehicle == "quarter-car" else hcar
    p = ga_problem(GAConfig(vehicle=vehicle))
    genes = np.random.default_rng(11).uniform(p.lo, p.hi, (24, 5))
    Q, R = weights_from_genes(p, genes)
    sol = lqr_batch(model.A, model.B_u, Q, R)
    assert sol.ok.all()
    assert float(sol.residual.max()) < 1e-9
    for i in range(Q.shape[0]):
        K, P, E = control.lqr(model.A, model.B_u, Q[i], np.array([[R[i]]]), method="scipy")
        np.testing.assert_allclose(sol.K[i], K, rtol=0, atol=1e-9 * np.abs(K).max())
        np.testing.assert_allclose(sol.P[i], P, rtol=0, atol=1e-9 * np.abs(P).max())
        np.testing.assert_allclose(
            np.sort_complex(sol.poles[i]), np.sort_complex(E), rtol=1e-8, atol=1e-9
        )


def test_double_integrator_closed_form() -> None:
    # reference: analytic, A = [[0, 1], [0, 0]], B = [0, 1]', Q = diag(q, 0), R = r:
    # K = [sqrt(q/r), sqrt(2 sqrt(q/r))]
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    q = np.array([1.0, 4.0, 100.0])
    r = np.array([1.0, 0.25, 2.0])
    Q = np.zeros((3, 2, 2))
    Q[:, 0, 0] = q
    sol = lqr_batch(A, B, Q, r)
    k1 = np.sqrt(q / r)
    np.testing.assert_allclose(sol.K[:, 0, 0], k1, rtol=1e-12)
    np.testing.assert_allclose(sol.K[:, 0, 1], np.sqrt(2 * k1), rtol=1e-12)


def test_bad_members_fail_alone(qcar: StateSpaceModel) -> None:
    # reference: control.lqr for the good member; R <= 0 and non-finite Q are no LQR problem
    n = qcar.n_states
    Q = np.stack([np.eye(n), np.eye(n), np.full((n, n), np.nan), np.eye(n)])
    R = np.array([1e-6, 0.0, 1e-6, -1.0])
    sol = lqr_batch(qcar.A, qcar.B_u, Q, R)
    assert sol.ok.tolist() == [True, False, False, False]
    assert np.all(sol.K[1:] == 0.0)
    K, _, _ = control.lqr(qcar.A, qcar.B_u, np.eye(n), np.array([[1e-6]]), method="scipy")
    np.testing.assert_allclose(sol.K[0], K, rtol=0, atol=1e-9 * np.abs(K).max())


def test_unstabilisable_plant_is_not_ok() -> None:
    # reference: an unstable mode the input cannot reach has no stabilising solution
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])
    sol = lqr_batch(A, B, np.eye(2)[None], np.array([1.0]))
    assert not sol.ok[0]
    assert np.all(sol.K == 0.0)


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
def test_poles_are_those_of_the_returned_gain(
    vehicle: str, qcar: StateSpaceModel, hcar: StateSpaceModel
) -> None:
    # the poles come from the Hamiltonian's stable eigenvalues (or eig(A - B K) for a refined
    # member); reference: numpy eigvals of A - B K of the returned gain, 1e-10 relative
    model = qcar if vehicle == "quarter-car" else hcar
    p = ga_problem(GAConfig(vehicle=vehicle))
    genes = np.random.default_rng(5).uniform(p.lo, p.hi, (80, 5))
    Q, R = weights_from_genes(p, genes)
    sol = lqr_batch(model.A, model.B_u, Q, R)
    ref = np.linalg.eigvals(model.A[None] - model.B_u[None] @ sol.K)
    for i in np.flatnonzero(sol.ok):
        got, want = np.sort_complex(sol.poles[i]), np.sort_complex(ref[i])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())
