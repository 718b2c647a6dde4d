"""Batched continuous-time LQR for a population of weightings.

A GA evaluates a hundred weightings of one plant per generation; a loop of
``control.lqr`` costs a fraction of a millisecond each. Two batched paths,
both held by tests to ``control.lqr`` at 1e-9 relative:

- a small single-input plant (the quarter-car, n = 4) is solved from its
  symmetric root locus with one Newton-Kleinman step, in one compiled loop
  (:mod:`core.numerics.root_locus_lqr`); a member whose Riccati residual is not below
  1e-3 of the tolerance (none of 40 000 GA weightings of the quarter-car)
  goes to the second path;
- any other plant (the half-car, n = 14) from the Hamiltonian's stable
  invariant subspace (one batched eigendecomposition), refined by a Newton
  step to the accuracy of a Schur solver where it is not that accurate
  already (residual above 1e-3 of the tolerance).

The Newton step is taken in residual form: with ``K0 = R^-1 B' P0`` and
``Acl = A - B K0``, the Newton-Kleinman update is ``P1 = P0 + dP`` with
``Acl' dP + dP Acl = -Res(P0)``. The update is tiny, so it needs only a few
correct digits: it is solved through the eigendecomposition of ``Acl``
(``dP = V^-T [(V' Res V)_ij / -(l_i + l_j)] V^-1``), which the Hamiltonian's
already holds: the stable eigenvalues and the upper block ``U1`` of their
eigenvectors (``Acl U1 = U1 diag(l)``, to the residual). Members where that
leaves the residual above the tolerance (a nearly defective ``Acl``) are
refined again by the Schur-based Lyapunov solver, as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.numerics.lyapunov import lyapunov_batch
from core.numerics.root_locus_lqr import lqr_root_locus
from core.numerics.stability import is_stable

__all__ = ["BatchLQR", "lqr_batch"]

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]
Bool = npt.NDArray[np.bool_]

#: A Newton step refines only members whose residual exceeds this fraction of ``tol``:
#: below it the eigenvector solution is already as accurate as the step would make it.
_REFINE_BELOW = 1e-3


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


def _riccati(A: Array, B: Array, Q: Array, Rinv: Array, P: Array) -> tuple[Array, Array]:
    """The Riccati residual matrix of ``P`` and its relative norm."""
    AtP = np.swapaxes(A, -1, -2) @ P
    PB = P @ B
    res = AtP + np.swapaxes(AtP, 1, 2) - PB @ (Rinv[:, None, None] * np.swapaxes(PB, 1, 2)) + Q
    scale = np.linalg.norm(AtP, axis=(1, 2)) + np.linalg.norm(Q, axis=(1, 2))
    rel: Array = np.linalg.norm(res, axis=(1, 2)) / np.where(scale > 0, scale, 1.0)
    return res, np.where(np.isfinite(rel), rel, np.inf)


def _stable_subspace_P(H: Array, n: int, finite: Bool) -> tuple[Array, Bool, CArray, CArray]:
    """``P = U2 U1^-1`` from the stable eigenvectors of the Hamiltonians ``H``.

    Also returns the stable eigenvalues (N, n) and ``U1`` (N, n, n): the closed-loop
    poles of that ``P``'s gain and their eigenvectors (``Acl U1 = U1 diag(l)``).
    """
    N = H.shape[0]
    lam, V = np.linalg.eig(H)
    order = np.argsort(lam.real, axis=1)
    re = np.take_along_axis(lam.real, order, axis=1)
    stable_lam = np.take_along_axis(lam, order[:, :n], axis=1)
    split = np.all(re[:, :n] < 0, axis=1) & np.all(re[:, n:] > 0, axis=1)
    Vs = np.take_along_axis(V, order[:, None, :n], axis=2)
    U1, U2 = Vs[:, :n], Vs[:, n:]
    good = finite & split
    P = np.zeros((N, n, n))
    U1t, U2t = np.swapaxes(U1, 1, 2), np.swapaxes(U2, 1, 2)
    try:  # one batched solve; a singular member (not stabilisable) sends us per member
        X = np.linalg.solve(U1t[good], U2t[good])
        idx = np.flatnonzero(good)
    except np.linalg.LinAlgError:
        good &= np.linalg.cond(U1) < 1e12
        idx = np.flatnonzero(good)
        X = np.linalg.solve(U1t[idx], U2t[idx])
    Pg = np.real(np.swapaxes(X, 1, 2))
    P[idx] = 0.5 * (Pg + np.swapaxes(Pg, 1, 2))
    return P, good, stable_lam, U1


def _newton_modal(V: CArray, lam: CArray, res: Array) -> Array:
    """``dP`` with ``Acl' dP + dP Acl = -res``, through ``Acl = V diag(lam) V^-1``.

    ``V`` and ``lam`` are the Hamiltonian's stable eigenvectors' upper block and
    eigenvalues: those of the eigenvector solution's loop, to its residual.
    """
    Vt = np.swapaxes(V, 1, 2)
    Y = -(Vt @ res @ V) / (lam[:, :, None] + lam[:, None, :])
    # dP = V^-T Y V^-1 = (V^-T (V^-T Y)')'... with two solves against V'
    Z = np.linalg.solve(Vt, Y)  # V^-T Y
    dP = np.real(np.swapaxes(np.linalg.solve(Vt, np.swapaxes(Z, 1, 2)), 1, 2))
    out: Array = 0.5 * (dP + np.swapaxes(dP, 1, 2))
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
        Newton refinements after the eigenvector solution, each of the members
        whose residual is still above ``1e-3 tol``.
    tol : float
        Relative residual above which a member is marked not ``ok``.

    Returns
    -------
    BatchLQR

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]]); B = np.array([[0.0], [1.0]])
    >>> sol = lqr_batch(A, B, np.eye(2)[None], np.array([1.0]))
    >>> np.round(sol.K[0], 6)  # double integrator: K = [1, sqrt(3)]
    array([[1.      , 1.732051]])
    """
    N = Q.shape[0]
    n = A.shape[0]
    finite = np.all(np.isfinite(Q), axis=(1, 2)) & np.isfinite(R) & (R > 0)
    if not np.all(finite):  # solve placeholders, then mark those members failed
        Q = np.where(finite[:, None, None], Q, np.eye(n))
        R = np.where(finite, R, 1.0)
    Rinv = 1.0 / R
    K = np.zeros((N, 1, n))
    P = np.zeros((N, n, n))
    poles = np.zeros((N, n), dtype=complex)
    residual = np.full(N, np.inf)
    good = np.zeros(N, dtype=bool)
    rest = np.arange(N)
    fast = lqr_root_locus(A, B, Q, R)
    if fast is not None:
        with np.errstate(all="ignore"):
            Kf, Pf, lam_f, converged = fast
            _, rel = _riccati(A, B, Q, Rinv, Pf)
        # accepted where as accurate as the Hamiltonian path's refined solutions would be
        take = converged & (rel <= _REFINE_BELOW * tol)
        K[take], P[take], poles[take], residual[take] = Kf[take], Pf[take], lam_f[take], rel[take]
        good[take] = True
        rest = np.flatnonzero(~take)
    if rest.size:
        Kh, Ph, lam_h, good_h, rel_h = _by_hamiltonian(
            A, B, Q[rest], R[rest], Rinv[rest], finite[rest], newton_steps=newton_steps, tol=tol
        )
        K[rest], P[rest], poles[rest], good[rest], residual[rest] = Kh, Ph, lam_h, good_h, rel_h
    ok = (
        finite
        & good
        & np.all(np.isfinite(P), axis=(1, 2))
        & (residual <= tol)
        & is_stable(poles, axis=1)
    )
    K = np.where(ok[:, None, None], K, 0.0)
    return BatchLQR(K=K, P=P, poles=poles, ok=ok, residual=residual)


def _by_hamiltonian(
    A: Array,
    B: Array,
    Q: Array,
    R: Array,
    Rinv: Array,
    finite: Bool,
    *,
    newton_steps: int,
    tol: float,
) -> tuple[Array, Array, CArray, Bool, Array]:
    """``K, P, poles, good, residual`` from the Hamiltonian's stable eigenvectors (docstring).

    ``good``: the eigenvalues split and the eigenvector solution exists.
    """
    N = Q.shape[0]
    n = A.shape[0]
    G = B @ B.T  # (n, n); B R^-1 B' = Rinv * G
    H = np.empty((N, 2 * n, 2 * n))
    H[:, :n, :n] = A
    H[:, :n, n:] = -Rinv[:, None, None] * G
    H[:, n:, :n] = -Q
    H[:, n:, n:] = -A.T
    Bt = B.T[None]
    with np.errstate(all="ignore"):
        P, good, lam, U1 = _stable_subspace_P(H, n, finite)
        _, rel = _riccati(A, B, Q, Rinv, P)
        recomputed = ~good  # members whose poles are not the Hamiltonian's eigenvalues
        for _ in range(newton_steps):
            # members already far below the tolerance gain nothing from a step
            idx = np.flatnonzero(good & (rel > _REFINE_BELOW * tol))
            if not idx.size:
                break
            Pi, Qi, Ri = P[idx], Q[idx], Rinv[idx]
            res, rel0 = _riccati(A, B, Qi, Ri, Pi)
            P1 = Pi + _newton_modal(U1[idx], lam[idx], res)
            _, rel1 = _riccati(A, B, Qi, Ri, P1)
            better = rel1 <= rel0
            P[idx[better]] = P1[better]
            # a nearly defective closed loop: the Schur-based Lyapunov solver instead
            redo = np.minimum(rel0, rel1) > tol
            if np.any(redo):
                j = idx[redo]
                Kj = Rinv[j, None, None] * (Bt @ P[j])
                Aj = A[None] - B[None] @ Kj
                Qk = Q[j] + np.swapaxes(Kj, 1, 2) @ (R[j, None, None] * Kj)
                P[j] = lyapunov_batch(Aj, Qk)
                recomputed[j] = True
            _, rel[idx] = _riccati(A, B, Q[idx], Rinv[idx], P[idx])
        K = Rinv[:, None, None] * (Bt @ P)
        # the Hamiltonian's stable eigenvalues are the poles of the eigenvector solution's
        # loop to its residual, and of a Newton step's (which moves the gain by a few 1e-12
        # relative: 7e-15 of the largest pole, half-car, 2026-12-21); the poles of a
        # member solved by the Lyapunov solver are computed anew
        poles = np.asarray(lam, dtype=complex)
        if recomputed.any():
            poles[recomputed] = np.linalg.eigvals(A[None] - B[None] @ K[recomputed])
    return K, P, poles, good, rel
