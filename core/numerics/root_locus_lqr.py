"""The LQR of a small single-input plant from its symmetric root locus, a batch at a time.

For ``u = -K x`` with one input ``b`` and weights ``Q``, ``r``, Kalman's
return-difference identity gives the optimal loop's characteristic
polynomial ``alpha(s)`` as the stable spectral factor of::

    alpha(s) alpha(-s) = a(s) a(-s) + N(-s)' Q N(s) / r,

with ``a(s) = det(sI - A)`` and ``N(s) = adj(sI - A) b``. The right side is
even in ``s``: a polynomial of degree ``n`` in ``w = s^2``, monic up to the
sign ``(-1)^n``, whose roots ``w_j`` give the closed-loop poles
``p_j = -sqrt(w_j)``. Per member, in one compiled loop:

1. the ``n`` coefficients in ``w`` (linear in ``Q / r``: a fixed tensor of
   the plant's polynomials, :func:`plant_polynomials`);
2. their roots by the Aberth-Ehrlich iteration (cubic convergence; 8
   iterations typical, 17 at most over 40 000 GA weightings of the
   quarter-car), started on a circle of the roots' geometric-mean radius,
   then made exact conjugate pairs (the polynomial is real);
3. ``alpha`` from the poles, and the gain ``K0`` that places them
   (Ackermann's formula, ``K0 = e_n' C^-1 alpha(A)``, ``C`` the
   controllability matrix);
4. one Newton-Kleinman step: ``P`` is ``K0``'s cost (the Lyapunov equation of
   ``A - b K0``, :func:`core.numerics.small_lyapunov.lyapunov_into`) and
   ``K = b' P / r``. The Riccati residual of that ``P`` is exactly
   ``r (K0 - K)' (K0 - K)``: quadratic in the error the roots and
   Ackermann's formula left in ``K0``.

:func:`core.numerics.batch_lqr.lqr_batch` uses it for single-input plants up to order
:data:`MAX_ORDER` whose controllability matrix is well conditioned, checks
every member's Riccati residual, and solves the rare member it does not
accept by the Hamiltonian's eigenvectors instead. On the paper's GA
(quarter-car, 80 weightings a generation) ``lqr_batch`` takes 0.39 ms
where the Hamiltonian's batched eigendecomposition and its refinement took
1.89 ms, with residuals about 1e-15 instead of 1e-12 (2026-12-21, this
2-core machine, best of 7 x 50 calls).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.base.jit import jit
from core.numerics.small_lyapunov import lyapunov_into

__all__ = ["MAX_COND", "MAX_ORDER", "PlantPolynomials", "lqr_root_locus", "plant_polynomials"]

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]
Bool = npt.NDArray[np.bool_]

#: The largest order solved this way: the roots' and Ackermann's conditioning
#: grows quickly with it (the half-car, n = 14, goes to the Hamiltonian path).
MAX_ORDER = 6
#: Controllability matrices worse conditioned than this are left to the Hamiltonian
#: path: Ackermann's formula would lose more digits than one Newton step restores.
MAX_COND = 1e8
#: Aberth iterations before a member is given up (and re-solved by the Hamiltonian path).
_MAX_ITER = 60


@dataclass(frozen=True)
class PlantPolynomials:
    """What the root locus needs of one plant ``(A, b)``, computed once.

    Attributes
    ----------
    c0 : ndarray, shape (n + 1,)
        ``(-1)^n`` times the coefficients of ``a(s) a(-s)`` in ``w = s^2``, highest first
        (``c0[0] = 1``).
    T : ndarray, shape (n * n, n)
        ``(-1)^n`` times the coefficients of ``w^(n-1) .. w^0`` of ``N_i(-s) N_j(s)``,
        row ``i * n + j``: the weights' part of the polynomial is ``vec(Q) @ T / r``.
    M : ndarray, shape (n + 1, n)
        Ackermann's formula: ``K = alpha @ M`` for ``alpha(s) = s^n + alpha_1 s^(n-1) + ...``.
    """

    c0: Array
    T: Array
    M: Array


def plant_polynomials(A: Array, b: Array) -> PlantPolynomials | None:
    """:class:`PlantPolynomials` of ``(A, b)``, or None where this method does not apply.

    It does not apply above :data:`MAX_ORDER` or where the controllability
    matrix's condition number exceeds :data:`MAX_COND` (an uncontrollable
    plant included). Cached for the last 32 plants.

    Examples
    --------
    >>> import numpy as np
    >>> pp = plant_polynomials(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]))
    >>> pp.c0.tolist()  # a(s) a(-s) = s^4 = w^2
    [1.0, 0.0, 0.0]
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float).reshape(-1)
    n = A.shape[0]
    if A.shape != (n, n) or b.shape != (n,) or not 1 <= n <= MAX_ORDER:
        return None
    return _plant_polynomials(A.tobytes(), b.tobytes(), n)


@functools.lru_cache(maxsize=32)
def _plant_polynomials(A_bytes: bytes, b_bytes: bytes, n: int) -> PlantPolynomials | None:
    A = np.frombuffer(A_bytes).reshape(n, n)
    b = np.frombuffer(b_bytes)
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
        return None
    powers = [np.eye(n)]
    for _ in range(n):
        powers.append(A @ powers[-1])
    C = np.column_stack([powers[k] @ b for k in range(n)])
    if not np.linalg.cond(C) <= MAX_COND:
        return None
    a = np.real(np.poly(A))  # s^n + a_1 s^(n-1) + ... + a_n
    # N(s) = adj(sI - A) b = sum_k s^(n-1-k) E_k b, E_0 = I, E_k = A E_(k-1) + a_k I
    Nc = np.empty((n, n))  # Nc[i, k]: coefficient of s^(n-1-k) in N_i
    E = np.eye(n)
    Nc[:, 0] = b
    for k in range(1, n):
        E = A @ E + a[k] * np.eye(n)
        Nc[:, k] = E @ b
    sign = (-1.0) ** n  # the leading coefficient of a(s) a(-s)
    a_neg = a * (-1.0) ** (n - np.arange(n + 1))  # a(-s)
    c = np.convolve(a, a_neg) / sign  # degree 2n, highest first; odd powers cancel
    N_neg = Nc * (-1.0) ** (n - 1 - np.arange(n))  # N(-s)
    T = np.zeros((n, n, 2 * n - 1))
    for k in range(n):
        for m in range(n):
            T[:, :, k + m] += np.outer(N_neg[:, k], Nc[:, m])
    v = np.linalg.solve(C.T, np.eye(n)[-1])  # e_n' C^-1
    M = np.stack([v @ powers[n - k] for k in range(n + 1)])
    return PlantPolynomials(
        c0=np.ascontiguousarray(c[0::2]),
        T=np.ascontiguousarray(T[:, :, 0::2].reshape(n * n, n) / sign),
        M=M,
    )


@jit
def _aberth(d: CArray, z: CArray, max_iter: int) -> bool:  # pragma: no cover - compiled
    """Roots ``z`` of ``w^n + d[1] w^(n-1) + ... + d[n]``; whether they converged."""
    n = d.shape[0] - 1
    radius = abs(d[n]) ** (1.0 / n) if d[n] != 0.0 else 1.0
    for i in range(n):
        angle = 2.0 * np.pi * i / n + 0.4  # off the real axis: real roots are common
        z[i] = radius * complex(np.cos(angle), np.sin(angle))
    for _ in range(max_iter):
        converged = True
        for i in range(n):
            p = complex(1.0, 0.0)
            dp = complex(0.0, 0.0)
            for k in range(1, n + 1):  # Horner: p(z_i) and p'(z_i)
                dp = dp * z[i] + p
                p = p * z[i] + d[k]
            if p == 0.0:
                continue
            ratio = p / dp
            s = complex(0.0, 0.0)
            for j in range(n):
                if j != i:
                    s += 1.0 / (z[i] - z[j])
            step = ratio / (1.0 - ratio * s)
            z[i] -= step
            if not abs(step) <= 1e-14 * abs(z[i]):
                converged = False
        if converged:
            return True
    return False


@jit
def _real_polynomial_roots(z: CArray) -> None:  # pragma: no cover - compiled
    """Make roots of a real polynomial exact conjugate pairs, and real roots real.

    A root in the upper half-plane is paired with the lower-half-plane root
    nearest its conjugate if that is nearer than its imaginary part (a true
    pair agrees to rounding); both become the pair's mean. A root left
    without a partner is real up to rounding.
    """
    n = z.shape[0]
    paired = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if paired[i] or not z[i].imag > 0.0:
            continue
        best, dist = -1, abs(z[i].imag)
        for j in range(n):
            if j != i and not paired[j] and z[j].imag < 0.0:
                dj = abs(z[j] - np.conj(z[i]))
                if dj < dist:
                    best, dist = j, dj
        if best >= 0:
            mean = 0.5 * (z[i] + np.conj(z[best]))
            z[i], z[best] = mean, np.conj(mean)
            paired[i] = paired[best] = True
    for i in range(n):
        if not paired[i]:
            z[i] = complex(z[i].real, 0.0)


@jit
def _solve(
    A: Array,
    b: Array,
    c0: Array,
    T: Array,
    M: Array,
    Q: Array,
    r: Array,
    K: Array,
    P: Array,
    poles: CArray,
    ok: Bool,
) -> None:  # pragma: no cover - compiled
    n = A.shape[0]
    d = np.empty(n + 1, dtype=np.complex128)
    w = np.empty(n, dtype=np.complex128)
    alpha = np.empty(n + 1, dtype=np.complex128)
    Acl = np.empty((n, n))
    Qc = np.empty((n, n))
    for m in range(Q.shape[0]):
        ok[m] = False
        d[0] = 1.0
        for j in range(n):
            acc = 0.0
            for e in range(n * n):
                acc += Q[m, e // n, e % n] * T[e, j]
            d[j + 1] = c0[j + 1] + acc / r[m]
        if not _aberth(d, w, _MAX_ITER):
            continue
        _real_polynomial_roots(w)
        stable = True
        for j in range(n):
            p = -np.sqrt(w[j])  # the principal root has Re >= 0
            poles[m, j] = p
            if not p.real < 0.0:
                stable = False
        if not stable:  # a pole on the imaginary axis: not stabilisable or not detectable
            continue
        alpha[0] = 1.0
        for j in range(1, n + 1):
            alpha[j] = 0.0
        for j in range(n):  # alpha(s) = prod (s - p_j)
            for k in range(j + 1, 0, -1):
                alpha[k] -= poles[m, j] * alpha[k - 1]
        for k in range(n):
            acc = 0.0
            for j in range(n + 1):
                acc += alpha[j].real * M[j, k]
            K[m, k] = acc
        for i in range(n):  # K0's loop and cost weight
            for j in range(n):
                Acl[i, j] = A[i, j] - b[i] * K[m, j]
                Qc[i, j] = Q[m, i, j] + r[m] * K[m, i] * K[m, j]
        lyapunov_into(Acl, Qc, P[m])
        for k in range(n):  # the Newton-Kleinman gain b' P / r
            acc = 0.0
            for i in range(n):
                acc += b[i] * P[m, i, k]
            K[m, k] = acc / r[m]
        ok[m] = True


def lqr_root_locus(
    A: Array, B: Array, Q: Array, R: Array
) -> tuple[Array, Array, CArray, Bool] | None:
    """Batched single-input LQR by the symmetric root locus (module docstring).

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, 1)
    Q : ndarray, shape (N, n, n)
        Symmetric, finite.
    R : ndarray, shape (N,)
        Positive.

    Returns
    -------
    (K, P, poles, ok) or None
        ``K`` (N, 1, n), ``P`` (N, n, n), the closed-loop poles (N, n) and
        whether each member's roots converged to a stabilising set; None when
        the plant is not one this method handles (:func:`plant_polynomials`).
        The caller checks the Riccati residual of ``P``.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[0.0, 1.0], [0.0, 0.0]]); B = np.array([[0.0], [1.0]])
    >>> K, P, poles, ok = lqr_root_locus(A, B, np.eye(2)[None], np.ones(1))
    >>> np.round(K[0], 6)  # double integrator: K = [1, sqrt(3)]
    array([[1.      , 1.732051]])
    """
    pp = plant_polynomials(A, B) if B.ndim == 2 and B.shape[1] == 1 else None
    if pp is None:
        return None
    N, n = Q.shape[0], A.shape[0]
    K = np.zeros((N, n))
    P = np.zeros((N, n, n))
    poles = np.zeros((N, n), dtype=complex)
    ok = np.zeros(N, dtype=bool)
    _solve(
        np.ascontiguousarray(A, dtype=float),
        np.ascontiguousarray(B[:, 0], dtype=float),
        pp.c0,
        pp.T,
        pp.M,
        np.ascontiguousarray(Q, dtype=float),
        np.ascontiguousarray(R, dtype=float),
        K,
        P,
        poles,
        ok,
    )
    return K[:, None, :], P, poles, ok
