"""Batched continuous-time LQR for a population of weightings.

A GA evaluates a hundred weightings of one plant per generation; a loop of
``control.lqr`` costs a fraction of a millisecond each. Here the stabilising
Riccati solutions of the whole batch come from the Hamiltonian's stable
invariant subspace (one batched eigendecomposition), refined by Newton-
Kleinman steps (batched Lyapunov solves) to the accuracy of a Schur solver.
Tests hold the result to ``control.lqr`` at 1e-9 relative.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.metrics import lyapunov_batch

__all__ = ["BatchLQR", "lqr_batch"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class BatchLQR:
    """Result of :func:`lqr_batch` (leading axis: batch).

    Attributes
    ----------
    K : ndarray, shape (N, 1, n)
        Gains of ``u = -K x``; zero where ``ok`` is False.
    P : ndarray, shape (N, n, n)
    poles : ndarray of complex, shape (N, n)
        Closed-loop poles ``eig(A - B K)``.
    ok : ndarray of bool, shape (N,)
        A stabilising solution was found and is accurate.
    residual : ndarray, shape (N,)
        Relative Riccati residual ``|A'P + PA - PBR^-1B'P + Q| / (|A'P| + |Q|)``.
    """

    K: Array
    P: Array
    poles: npt.NDArray[np.complex128]
    ok: npt.NDArray[np.bool_]
    residual: Array


def _residual(A: Array, B: Array, Q: Array, Rinv: Array, P: Array) -> Array:
    AtP = np.swapaxes(A, 1, 2) @ P
    PB = P @ B
    res = AtP + np.swapaxes(AtP, 1, 2) - PB @ (Rinv[:, None, None] * np.swapaxes(PB, 1, 2)) + Q
    scale = np.linalg.norm(AtP, axis=(1, 2)) + np.linalg.norm(Q, axis=(1, 2))
    out: Array = np.linalg.norm(res, axis=(1, 2)) / np.where(scale > 0, scale, 1.0)
    return out


def lqr_batch(
    A: Array, B: Array, Q: Array, R: Array, *, newton_steps: int = 1, tol: float = 1e-9
) -> BatchLQR:
    """Solve ``A'P + PA - P B R^-1 B' P + Q = 0`` for a batch of ``Q``, ``R``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The plant (shared by the batch).
    B : ndarray, shape (n, 1)
        The actuator column.
    Q : ndarray, shape (N, n, n)
        Symmetric positive semidefinite state weights.
    R : ndarray, shape (N,)
        Positive force weights.
    newton_steps : int
        Newton-Kleinman refinements after the eigenvector solution.
    tol : float
        Relative residual above which a member is marked not ``ok``.

    Returns
    -------
    BatchLQR
    """
    N = Q.shape[0]
    n = A.shape[0]
    finite = np.all(np.isfinite(Q), axis=(1, 2)) & np.isfinite(R) & (R > 0)
    if not np.all(finite):  # solve placeholders, then mark those members failed
        Q = np.where(finite[:, None, None], Q, np.eye(n))
        R = np.where(finite, R, 1.0)
    Rinv = 1.0 / R
    G = B @ B.T  # (n, n); B R^-1 B' = Rinv * G
    H = np.empty((N, 2 * n, 2 * n))
    H[:, :n, :n] = A
    H[:, :n, n:] = -Rinv[:, None, None] * G
    H[:, n:, :n] = -Q
    H[:, n:, n:] = -A.T
    with np.errstate(all="ignore"):
        lam, V = np.linalg.eig(H)
        order = np.argsort(lam.real, axis=1)[:, :n]
        Vs = np.take_along_axis(V, order[:, None, :], axis=2)
        stable_half = np.take_along_axis(lam.real, order, axis=1) < 0
        split = np.all(stable_half, axis=1) & (
            np.take_along_axis(lam.real, np.argsort(lam.real, axis=1)[:, n:], axis=1) > 0
        ).all(axis=1)
        U1, U2 = Vs[:, :n], Vs[:, n:]
        good = finite & split & (np.linalg.cond(U1) < 1e12)
        P = np.zeros((N, n, n))
        if np.any(good):
            Pg = np.linalg.solve(np.swapaxes(U1[good], 1, 2), np.swapaxes(U2[good], 1, 2))
            Pg = np.real(np.swapaxes(Pg, 1, 2))
            P[good] = 0.5 * (Pg + np.swapaxes(Pg, 1, 2))
        Bt = B.T[None]
        for _ in range(newton_steps):
            K = Rinv[:, None, None] * (Bt @ P)
            Acl = A[None] - B[None] @ K
            Qk = Q + np.swapaxes(K, 1, 2) @ (R[:, None, None] * K)
            ok_step = good & np.all(np.linalg.eigvals(Acl).real < 0, axis=1)
            if np.any(ok_step):
                P[ok_step] = lyapunov_batch(Acl[ok_step], Qk[ok_step])
        K = Rinv[:, None, None] * (Bt @ P)
        poles = np.asarray(np.linalg.eigvals(A[None] - B[None] @ K), dtype=complex)
        residual = _residual(
            np.broadcast_to(A, (N, n, n)), np.broadcast_to(B, (N, n, 1)), Q, Rinv, P
        )
    ok = (
        good
        & np.all(np.isfinite(P), axis=(1, 2))
        & (residual <= tol)
        & np.all(poles.real < 0, axis=1)
    )
    K = np.where(ok[:, None, None], K, 0.0)
    return BatchLQR(
        K=K, P=P, poles=poles, ok=ok, residual=np.where(np.isfinite(residual), residual, np.inf)
    )
