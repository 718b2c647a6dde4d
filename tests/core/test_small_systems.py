"""The compiled small-system solvers: Kronecker Lyapunov and the root-locus LQR (issue 16)."""

from __future__ import annotations

import control
import numpy as np
import pytest
from scipy import linalg

from core.models.model import StateSpaceModel
from core.numerics.batch_lqr import _riccati, lqr_batch
from core.numerics.root_locus_lqr import MAX_ORDER, lqr_root_locus, plant_polynomials
from core.numerics.small_lyapunov import lyapunov_small
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import ga_problem, weights_from_genes


def _plant(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random controllable single-input plant, some of them open-loop unstable."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) - rng.uniform(-0.5, 2.0) * np.eye(n)
    return A, rng.normal(size=(n, 1))


@pytest.mark.parametrize("n", range(1, MAX_ORDER + 1))
def test_small_lyapunov_matches_scipy(n: int) -> None:
    # reference: scipy.linalg.solve_continuous_lyapunov (Bartels-Stewart)
    rng = np.random.default_rng(n)
    A = rng.normal(size=(5, n, n)) - 3.0 * np.eye(n)
    G = rng.normal(size=(5, n, n))
    Qc = G @ np.swapaxes(G, 1, 2)
    P = lyapunov_small(A, Qc)
    for i in range(5):
        ref = linalg.solve_continuous_lyapunov(A[i].T, -Qc[i])
        np.testing.assert_allclose(P[i], ref, rtol=0, atol=1e-12 * np.abs(ref).max())


def test_small_lyapunov_singular_member_is_inf_alone() -> None:
    # reference: analytic; a pole at the origin makes l_i + l_j = 0 (the cost diverges)
    A = np.stack([np.diag([0.0, -1.0]), np.diag([-1.0, -2.0])])
    P = lyapunov_small(A, np.stack([np.eye(2), np.eye(2)]))
    assert np.all(np.isinf(P[0]))
    np.testing.assert_allclose(P[1], np.diag([0.5, 0.25]), rtol=1e-15)


def _riccati_gap_bound(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, r: float, P: np.ndarray, Pc: np.ndarray
) -> float:
    """How far two solutions of one Riccati equation may lie apart, from their residuals.

    To first order ``dP`` solves ``Acl' dP + dP Acl = -(Res(P) - Res(Pc))``, so
    ``|dP| <= |L^-1| (|Res(P)| + |Res(Pc)|)`` with ``L(X) = Acl' X + X Acl`` (the
    separation of Acl' and -Acl: Kronecker form, n <= 6 here). Each residual is
    taken no smaller than its own rounding, ``n eps`` times the size of its terms.
    Ill-conditioned random plants make ``|L^-1|`` large: then two correct solvers
    (ours, scipy's Schur method) differ by more than 1e-9 of ``|P|`` on some BLAS
    kernels (2.1e-9 seen with OpenBLAS's Sandybridge kernels), by rounding alone.
    """
    n = A.shape[0]
    eps = np.finfo(float).eps
    Acl = A - B @ (B.T @ Pc) / r
    L = np.kron(np.eye(n), Acl.T) + np.kron(Acl.T, np.eye(n))
    inv_sep = 1.0 / float(np.linalg.svd(L, compute_uv=False)[-1])

    def res(X: np.ndarray) -> float:
        AtX = A.T @ X
        XB = X @ B
        terms = 2 * np.linalg.norm(AtX) + np.linalg.norm(XB @ XB.T) / r + np.linalg.norm(Q)
        R_ = AtX + AtX.T - XB @ XB.T / r + Q
        return max(float(np.linalg.norm(R_)), n * eps * float(terms))

    return 2.0 * inv_sep * (res(P) + res(Pc))


@pytest.mark.parametrize("n", range(1, MAX_ORDER + 1))
def test_root_locus_equals_control_lqr(n: int) -> None:
    # reference: control.lqr (scipy's Schur solver). lqr_batch's contract is its Riccati
    # residual (below); two solvers then agree to 1e-9 relative, or, where the loop's
    # Lyapunov operator is ill-conditioned, to its conditioning times the residuals
    # (_riccati_gap_bound), whichever is larger
    for seed in range(4):
        A, B = _plant(n, 100 * n + seed)
        rng = np.random.default_rng(seed)
        G = rng.normal(size=(6, n, n))
        Q = G @ np.swapaxes(G, 1, 2) * 10.0 ** rng.uniform(-3, 3, (6, 1, 1))
        R = 10.0 ** rng.uniform(-3, 3, 6)
        fast = lqr_root_locus(A, B, Q, R)
        assert fast is not None
        K, P, poles, converged = fast
        assert converged.all()
        _, rel = _riccati(A, B, Q, 1.0 / R, P)
        assert float(rel.max()) < 1e-10  # random plants up to n = 6: 7e-12 at worst
        for i in range(6):
            Kc, Pc, Ec = control.lqr(A, B, Q[i], np.array([[R[i]]]), method="scipy")
            dP = _riccati_gap_bound(A, B, Q[i], R[i], P[i], Pc)
            dK = float(np.linalg.norm(B, 2)) / R[i] * dP  # K = R^-1 B' P
            np.testing.assert_allclose(K[i], Kc, rtol=0, atol=max(1e-9 * np.abs(Kc).max(), dK))
            np.testing.assert_allclose(P[i], Pc, rtol=0, atol=max(1e-9 * np.abs(Pc).max(), dP))
            np.testing.assert_allclose(
                np.sort_complex(poles[i]),
                np.sort_complex(Ec),
                rtol=1e-8,
                atol=1e-11 * np.abs(Ec).max(),  # a root's error scales with the largest
            )


def test_the_ga_s_quarter_car_weightings_all_take_the_root_locus(qcar: StateSpaceModel) -> None:
    # reference: the Riccati residual (lqr_batch's acceptance test) of 2 000 weightings spread
    # over the GA's gene box and, log-uniform, six decades below its top
    p = ga_problem(GAConfig())
    rng = np.random.default_rng(3)
    genes = np.vstack([rng.uniform(p.lo, p.hi, (1000, 5)), 10.0 ** rng.uniform(-4, 2, (1000, 5))])
    Q, R = weights_from_genes(p, genes)
    fast = lqr_root_locus(qcar.A, qcar.B_u, Q, R)
    assert fast is not None
    K, P, _, converged = fast
    _, rel = _riccati(qcar.A, qcar.B_u, Q, 1.0 / R, P)
    assert converged.all()
    assert float(rel.max()) < 1e-12  # lqr_batch accepts below 1e-3 of its 1e-9 tolerance
    sol = lqr_batch(qcar.A, qcar.B_u, Q, R)
    assert sol.ok.all()
    np.testing.assert_array_equal(sol.K, K)


def test_zero_state_weight_keeps_a_stable_plant_open_loop(qcar: StateSpaceModel) -> None:
    # reference: analytic; with Q = 0 the optimal input of a stable plant is none
    n = qcar.n_states
    fast = lqr_root_locus(qcar.A, qcar.B_u, np.zeros((1, n, n)), np.ones(1))
    assert fast is not None
    K, _, poles, converged = fast
    assert converged[0]
    np.testing.assert_allclose(K, 0.0, atol=1e-9)
    np.testing.assert_allclose(
        np.sort_complex(poles[0]), np.sort_complex(np.linalg.eigvals(qcar.A)), rtol=1e-9
    )


def test_plants_it_does_not_handle_go_to_the_hamiltonian_path(hcar: StateSpaceModel) -> None:
    # an uncontrollable plant (singular controllability matrix) and the half-car (n = 14)
    assert plant_polynomials(np.diag([1.0, -1.0]), np.array([[0.0], [1.0]])) is None
    assert plant_polynomials(hcar.A, hcar.B_u) is None
    assert lqr_root_locus(np.eye(2), np.ones((2, 2)), np.eye(2)[None], np.ones(1)) is None
