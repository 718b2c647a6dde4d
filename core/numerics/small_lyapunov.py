"""Lyapunov equations of small order, a batch at a time, in one compiled loop.

``A' P + P A + Qc = 0`` is, row-major ``vec``, the ``n^2`` linear equations
``(A' kron I + I kron A') vec(P) = -vec(Qc)``; at the quarter-car's order
(n = 4, 16 unknowns) Gaussian elimination with partial pivoting solves them
in about a microsecond. A numpy batched ``solve`` of the same systems costs
some 6 us a member, most of it in building the Kronecker matrices and
LAPACK's per-matrix overhead (2026-12-21, 80 members: 0.47 ms against 0.10
ms). A singular system (``l_i + l_j = 0`` for two eigenvalues of ``A``: the
cost integral diverges) gives ``P = inf``, as :func:`core.numerics.lyapunov.solve_lyapunov`.

:func:`lyapunov_into` is the single-member loop, inlined into other compiled
loops (:mod:`core.numerics.root_locus_lqr`); :func:`lyapunov_small` runs it over a
batch. :func:`core.numerics.lyapunov.lyapunov_batch` is the entry point for any order.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.base.jit import jit, jit_inline

__all__ = ["lyapunov_into", "lyapunov_small"]

Array = npt.NDArray[np.float64]


@jit_inline
def lyapunov_into(A: Array, Qc: Array, out: Array) -> None:  # pragma: no cover - compiled
    """Write the symmetric solution of ``A' P + P A + Qc = 0`` (n, n) into ``out``."""
    n = A.shape[0]
    m = n * n
    L = np.zeros((m, m))
    x = np.empty(m)
    for i in range(n):
        for j in range(n):
            r = i * n + j  # the equation of entry (i, j): sum_k A[k, i] P[k, j] + P[i, k] A[k, j]
            x[r] = -Qc[i, j]
            for k in range(n):
                L[r, k * n + j] += A[k, i]
                L[r, i * n + k] += A[k, j]
    for c in range(m):  # elimination with partial pivoting
        p = c
        big = abs(L[c, c])
        for r in range(c + 1, m):
            if abs(L[r, c]) > big:
                big = abs(L[r, c])
                p = r
        if p != c:
            for k in range(c, m):
                t = L[c, k]
                L[c, k] = L[p, k]
                L[p, k] = t
            t = x[c]
            x[c] = x[p]
            x[p] = t
        piv = L[c, c]
        for r in range(c + 1, m):
            f = L[r, c] / piv
            if f != 0.0:
                for k in range(c + 1, m):
                    L[r, k] -= f * L[c, k]
                x[r] -= f * x[c]
    for c in range(m - 1, -1, -1):  # back substitution
        s = x[c]
        for k in range(c + 1, m):
            s -= L[c, k] * x[k]
        x[c] = s / L[c, c]
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.5 * (x[i * n + j] + x[j * n + i])


@jit
def _batch(A: Array, Qc: Array, out: Array) -> None:  # pragma: no cover - compiled
    for b in range(A.shape[0]):
        lyapunov_into(A[b], Qc[b], out[b])


def lyapunov_small(A: Array, Qc: Array) -> Array:
    """Solve ``A' P + P A + Qc = 0`` for a batch (N, n, n) of small order.

    Parameters
    ----------
    A, Qc : ndarray, shape (N, n, n)
        ``Qc`` symmetric.

    Returns
    -------
    ndarray, shape (N, n, n)
        The symmetric ``P``; ``inf`` throughout a member whose equation is singular.

    Examples
    --------
    >>> import numpy as np
    >>> lyapunov_small(np.array([[[-1.0]]]), np.array([[[2.0]]]))
    array([[[1.]]])
    """
    A = np.ascontiguousarray(A, dtype=float)
    Qc = np.ascontiguousarray(Qc, dtype=float)
    out = np.empty_like(Qc)
    _batch(A, Qc, out)
    out[~np.all(np.isfinite(out), axis=(1, 2))] = np.inf
    return out
