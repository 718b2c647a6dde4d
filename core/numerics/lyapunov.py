"""Batched Lyapunov solves and the quadratic cost they give.

The metrics themselves (names, definitions, step characteristics) are
computed by the kernel, :mod:`core.simulation.evaluation`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import linalg

from core.numerics.small_lyapunov import lyapunov_small

__all__ = [
    "lyapunov_batch",
    "quadratic_cost_from_state",
    "solve_lyapunov",
]

Array = npt.NDArray[np.float64]


#: Up to this order Lyapunov equations are solved as Kronecker systems in one
#: compiled loop (:mod:`core.numerics.small_lyapunov`); above it, by scipy's
#: Bartels-Stewart solver per member.
KRONECKER_MAX_N = 6


def lyapunov_batch(A: Array, Qc: Array) -> Array:
    """Solve ``A' P + P A + Qc = 0`` for a batch (N, n, n).

    Small orders (the quarter-car) are solved as Kronecker systems by
    :func:`core.numerics.small_lyapunov.lyapunov_small`; larger ones (the half-car,
    n = 14) call ``scipy.linalg.solve_continuous_lyapunov`` per member, which
    is Schur-based and robust. Either way a singular equation (two poles
    summing to zero: the cost integral diverges) gives ``inf``.
    """
    N, n, _ = A.shape
    if n <= KRONECKER_MAX_N:
        return lyapunov_small(A, Qc)
    out = np.empty((N, n, n))
    for i in range(N):
        Pi = solve_lyapunov(A[i].T, -Qc[i])
        out[i] = 0.5 * (Pi + Pi.T)
    return out


def solve_lyapunov(a: Array, q: Array) -> Array:
    """``a X + X a' = q`` by Bartels-Stewart, as ``scipy.linalg.solve_continuous_lyapunov``.

    Examples
    --------
    >>> import numpy as np
    >>> solve_lyapunov(np.array([[-1.0]]), np.array([[-2.0]]))
    array([[1.]])
    >>> solve_lyapunov(np.array([[0.0]]), np.array([[-2.0]]))  # a pole at the origin
    array([[inf]])

    Where scipy would warn that an eigenvalue pair of ``a`` sums to (nearly)
    zero and perturb the equation, the solution is undefined (a closed-loop
    pole at the origin: the cost integral does not converge) and this
    returns ``inf``, which the kernel reports as a null metric.
    """
    r, u = linalg.schur(a, output="real")
    f = u.T @ q @ u
    trsyl = linalg.get_lapack_funcs("trsyl", (r, f))
    y, scale, info = trsyl(r, r, f, tranb="T")
    if info != 0:
        return np.full_like(a, np.inf)
    out: Array = u @ (y * scale) @ u.T
    return out


def quadratic_cost_from_state(A: Array, Cj: Array, weights: Array, e0: Array) -> Array:
    """``int_0^inf sum_i w_i (Cj_i e(t))^2 dt`` for ``e' = A e``, ``e(0) = e0``.

    Parameters
    ----------
    A : ndarray, shape (N, n, n)
        Stable closed-loop matrices.
    Cj : ndarray, shape (N, r, n)
        The weighted output rows.
    weights : ndarray, shape (r,)
    e0 : ndarray, shape (N, n)

    Returns
    -------
    ndarray, shape (N,)
        ``e0' P e0`` with ``A'P + PA + Cj' W Cj = 0``.
    """
    Qc = np.einsum("nri,r,nrj->nij", Cj, weights, Cj)
    P = lyapunov_batch(A, Qc)
    J: Array = np.einsum("ni,nij,nj->n", e0, P, e0)
    return J
