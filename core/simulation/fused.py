"""Fused, batched simulate-and-accumulate for LTI systems on a uniform grid.

:func:`fused_statistics` runs the same exact simulation as
:func:`core.numerics.foh.foh_trajectories` (first-order hold on the input, the
matrix-exponential discretisation of :func:`core.numerics.foh.discretize_foh`,
the blocked solution on constant-input stretches) but keeps no trajectory:
every output sample updates running statistics the moment it is computed,
so the memory does not grow with the horizon.

Per output row it accumulates the peak ``max |y|``, the maximum and minimum
with their sample indices and the trapezoidal integral of ``y^2`` (RMS =
``sqrt(sq_integral / duration)``, as :func:`core.numerics.statistics.rms`). For one
*step row* it also tracks the last exit from a settling band (the settling
time of :func:`core.numerics.lyapunov.step_metrics`) and the first crossings of given
levels (its rise time). Rows can be weighted with ISO 2631-1 Wk exactly as
:func:`core.simulation.comfort.wk_weighted_output` does (vehicle and 8-state filter as
one system), and chosen rows can still be returned in full for plots.

Use
---
A road step, step metrics of the body position (row 0) as
:func:`core.simulation.response.simulate` computes them::

    cl = stack_closed_loops(model, K)                  # (N, ...) closed loops
    rows = [model.output_index(n) for n in names]      # names[0] = "body_position"
    yf = (dc_gain_of_each(cl) @ w[0])[:, rows[0]]      # exact final values (N,)
    st = fused_statistics(cl.A, cl.B, cl.C[:, rows], cl.D[:, rows], w, dt,
                        step_row=0, center=yf, band=0.02 * abs(yf),
                        levels=np.stack([0.1 * abs(yf), 0.9 * abs(yf)], 1),
                        level_sign=np.sign(yf))
    overshoot = max(0, (max_towards_yf - |yf|) / |yf|) * 100  # st.max / -st.min
    settling, rise = st.settling_time_s, np.diff(st.level_time_s, axis=1)[:, 0]
    peak_time = st.argmax[:, 0] * dt                   # (argmin for yf < 0)

Any road, peak and RMS of several outputs and the Wk-weighted RMS of the
acceleration (rows ``p + j`` are the Wk versions of ``wk_rows[j]``)::

    st = fused_statistics(cl.A, cl.B, cl.C[:, rows], cl.D[:, rows], w, dt,
                        wk_rows=[rows_of_acceleration], keep=[0])  # keep: plots
    st.peak_abs, st.rms, st.rms[:, p]                  # (N, p + 1)

How it is computed
------------------
The candidates of a batch are processed in groups of at most ``_GROUP``;
inside a group the candidate is the innermost array axis, so the compiled
loops (numba) update every candidate with the same vector instructions,
and four samples are accumulated per pass over the statistics.

- Constant-input stretches (a road step, flat road around bumps): with ``B``
  samples per block, the state ``j`` samples into block ``k`` is
  ``e_(kB+j) = Ad^(kB) (e_j - e_0) + s_k`` (see :mod:`core.numerics.foh`). The
  first block ``e_j`` is stepped once; ``C Ad^(kB)`` and the block starts
  ``s_k`` are carried from block to block, and every output sample is then
  ``C Ad^(kB) (e_j - e_0) + C s_k + D w``: ``n + 1`` multiply-adds.
- Other stretches are stepped sample by sample, ``x[k+1] = Ad x[k] + Bd0
  w[k] + Bd1 w[k+1]``, in a compiled loop, the outputs accumulated as they
  come.
- The discretisation is batched (one Pade-13 scaling and squaring for the
  whole group) where the norms are moderate, scipy's ``expm`` otherwise.
- A Wk row is its own cascade system (the closed loop feeding the filter),
  built by :func:`core.simulation.comfort.wk_cascade`, as the trajectory path's. Its
  block-triangular structure is not exploited: on constant stretches every
  weighted sample needs all ``n + 8`` states anyway, and on stepped ones it
  would save only the recomputed vehicle states (a quarter of the cascade's
  stepping on the half-car).

- The per-sample helpers are inlined into the two kernels (numba
  ``inline="always"``): a call per four samples with a dozen array
  arguments was a fifth of a generation's kernel time. The sample indices
  of the extremes are tracked only when asked (``indices``): the GA reads
  none (2026-12-21, the GA's call of 80 candidates: 8.5 ms before, 6.4 ms
  after, measured alternately in one process).

numba compiles the loops on first use (13-24 s of CPU on this shared
machine, once per installation) and caches them on disk (``cache=True``:
next to this file, else in the user's cache directory, or where
``NUMBA_CACHE_DIR`` says); loading them from the cache takes about 0.4 s in
a new process. With no writable place the loops are compiled in each
process. :func:`warm_up_fused` does either ahead of the first request.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import numpy.typing as npt
from scipy import linalg

from core.base.errors import ScenarioError, SimulationError
from core.base.jit import jit, jit_inline
from core.simulation.comfort import wk_cascade

__all__ = ["SimStats", "fused_statistics", "warm_up_fused"]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Samples per block of the constant-input solution (as core.numerics.foh).
_BLOCK = 64
#: Constant-input stretches shorter than this are stepped, not blocked (as core.numerics.foh).
_MIN_DOUBLING_RUN = 16
#: Candidates simulated together (the innermost axis of the compiled loops).
_GROUP = 128
#: Entries of Ad^m below this are set to zero (as core.numerics.foh: no denormals).
_TINY = 1e-250

# indices into the packed accumulators (candidate innermost)
# F[q, r, i]: float statistics of row r
_MAX, _MIN, _SQ = 0, 1, 2
# I[q, r, i]: sample indices
_AMAX, _AMIN = 0, 1
# S[q, i]: the step row: band centre and half-width, deviation at the last
# sample outside and at the sample after it, sign of the level test, previous
# signed sample
_CEN, _BAND, _D_OUT, _D_AFTER, _SGN, _PREV = 0, 1, 2, 3, 4, 5
# LV[q, l, i]: level l, the signed samples before and at its first crossing
_LEV, _Y_BEFORE, _Y_AT = 0, 1, 2


@dataclass(frozen=True)
class SimStats:
    """Statistics of every output row of a batch, accumulated while simulating.

    Rows: the ``p`` rows of ``C``, then one row per entry of ``wk_rows`` (the
    Wk-weighted version of that row). Leading axis: the batch.

    Attributes
    ----------
    peak_abs : ndarray, shape (N, R)
        ``max_k |y_k|``.
    max, min : ndarray, shape (N, R)
        ``max_k y_k`` and ``min_k y_k``.
    argmax, argmin : ndarray of int, shape (N, R)
        Sample index of the first maximum / minimum (time = index x ``dt``);
        -1 when not tracked (``indices=False``).
    sq_integral : ndarray, shape (N, R)
        Trapezoidal integral of ``y^2`` over the grid.
    duration_s : float
        ``dt (T - 1)``.
    settling_time_s : ndarray, shape (N,) or None
        Last time ``|y - center|`` of ``step_row`` leaves the band (``> band``),
        interpolated between the two samples around that exit; 0 if never
        outside, ``inf`` if still outside at the last sample. None without
        ``step_row``.
    level_time_s : ndarray, shape (N, L) or None
        First time ``level_sign * y >= level`` on ``step_row``, interpolated
        as :func:`core.numerics.lyapunov.step_metrics` does for the rise time; ``inf``
        if never. None without ``levels``.
    trajectories : ndarray, shape (N, len(keep), T) or None
        The rows named in ``keep``, in full.
    keep : tuple of int
        Which rows ``trajectories`` holds.
    """

    peak_abs: Array
    max: Array
    min: Array
    argmax: IntArray
    argmin: IntArray
    sq_integral: Array
    duration_s: float
    settling_time_s: Array | None
    level_time_s: Array | None
    trajectories: Array | None
    keep: tuple[int, ...]

    @property
    def rms(self) -> Array:
        """``sqrt(sq_integral / duration_s)`` (N, R), as :func:`core.numerics.statistics.rms`."""
        out: Array = np.sqrt(self.sq_integral / self.duration_s)
        return out


#: Pade-13 coefficients and the 1-norm up to which it is accurate (Higham 2005).
_PADE13 = (
    64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
    129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
    40840800.0, 960960.0, 16380.0, 182.0, 1.0,
)  # fmt: skip
_THETA13 = 5.371920351148152
#: Batched scaling and squaring only up to this many squarings (after
#: balancing); stiffer batches go to scipy's expm, which picks the scaling
#: matrix by matrix.
_MAX_SQUARINGS = 3


#: Sweeps of the batched balancing (each moves every scale a quarter of the way,
#: in powers of two, towards equal row and column norms; two already take the
#: half-car's closed loops at 5 ms from ~10 squarings to 1).
_BALANCE_SWEEPS = 3


def _balance(M: Array) -> Array:
    """Diagonal scales ``d`` (N, k), powers of two, balancing each matrix of ``M`` on its own.

    Osborne's iteration with all indices updated at once (vectorised over the
    batch), damped against the oscillation of simultaneous updates:
    ``d_i *= 2**round(log2(r_i / c_i) / 4)`` with ``c_i`` and ``r_i`` the
    off-diagonal column and row 1-norms of ``D^-1 M D``. Each
    matrix's scales depend on that matrix only, so a candidate's result does
    not depend on the batch it is evaluated in (chunked generations rely on
    this, bit for bit).
    """
    N, k, _ = M.shape
    A = np.abs(M)
    A[:, np.arange(k), np.arange(k)] = 0.0
    e = np.zeros((N, k))  # d = 2**e
    for _ in range(_BALANCE_SWEEPS):
        S = A * np.exp2(e[:, None, :] - e[:, :, None])  # |D^-1 M D|
        c = S.sum(axis=1)
        r = S.sum(axis=2)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.rint(0.25 * np.log2(r / c))
        step = np.where((c > 0) & (r > 0) & np.isfinite(step), step, 0.0)
        if not step.any():
            break
        e += step
    return np.exp2(e)


def _expm(M: Array) -> Array:
    """``expm`` of a batch (N, k, k): Pade-13 scaling and squaring, batched.

    scipy's ``expm`` loops over the batch in Python (~12 us a matrix); for
    moderate norms (after balancing) this batched pass agrees with it to
    rounding (tests hold it to 1e-14). Matrices that still need more than
    ``_MAX_SQUARINGS`` squarings are handed to scipy. Every step is per
    matrix: a matrix's exponential does not depend on the rest of the batch.
    """
    N = M.shape[0]
    if N == 0 or not np.all(np.isfinite(M)):
        out0: Array = linalg.expm(M)
        return out0
    # a diagonal similarity (powers of two: exact) per matrix;
    # expm(D^-1 M D) = D^-1 expm(M) D. The half-car's stiff, mixed-unit states
    # need ~10 squarings unbalanced and 1 balanced (at 5 ms).
    # A matrix that needs no squaring as it is gains nothing from balancing (the
    # quarter-car's at 1 ms): only the others are balanced, each on its own.
    norm = np.max(np.sum(np.abs(M), axis=1), axis=1)
    d = np.ones(M.shape[:2])
    big = norm > _THETA13
    if big.any():
        d[big] = _balance(M[big])
        M = M / d[:, :, None] * d[:, None, :]
        norm = np.max(np.sum(np.abs(M), axis=1), axis=1)
    s = np.ceil(np.log2(np.maximum(norm, 1e-300) / _THETA13))
    s = np.maximum(s, 0).astype(np.int64)
    stiff = s > _MAX_SQUARINGS
    if not stiff.any():
        E = _pade13(M, s)
    else:
        E = np.empty_like(M)
        E[stiff] = linalg.expm(M[stiff])
        easy = ~stiff
        if easy.any():
            E[easy] = _pade13(M[easy], s[easy])
    if big.any():
        E *= d[:, :, None] / d[:, None, :]
    return E


def _pade13(M: Array, s: npt.NDArray[np.int64]) -> Array:
    """Pade-13 with ``s`` squarings per matrix (Higham 2005), batched."""
    k = M.shape[1]
    b = _PADE13
    X: Array = M * np.ldexp(1.0, -s)[:, None, None]
    eye = np.eye(k)
    X2 = X @ X
    X4 = X2 @ X2
    X6 = X4 @ X2
    U = X @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2) + b[7] * X6 + b[5] * X4 + b[3] * X2
             + b[1] * eye)  # fmt: skip
    V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 + b[0] * eye
    E = cast(Array, np.linalg.solve(V - U, V + U))
    for t in range(int(s.max(initial=0))):
        sel = s > t
        E[sel] = E[sel] @ E[sel]
    return E


def _discretize_foh(A: Array, B: Array, dt: float) -> tuple[Array, Array, Array]:
    """:func:`core.numerics.foh.discretize_foh` with the batched :func:`_expm`."""
    N, n, _ = A.shape
    m = B.shape[2]
    M = np.zeros((N, n + 2 * m, n + 2 * m))
    M[:, :n, :n] = A * dt
    M[:, :n, n : n + m] = B * dt
    M[:, n : n + m, n + m :] = np.eye(m)
    E = _expm(M)
    Ad = E[:, :n, :n]
    Bd1 = E[:, :n, n + m :]
    Bd0 = E[:, :n, n : n + m] - Bd1
    return Ad, Bd0, Bd1


# --------------------------------------------------------------------------
# compiled loops. Candidate innermost; the statistics of row r, candidate i
# sit at r * Ng + i, so one loop covers every row.


@jit
def _affine(out: Array, base: Array, M: Array, V: Array) -> None:  # pragma: no cover - compiled
    """``out = base + sum_a M[a] * V[a]`` elementwise over the last axis.

    Two terms a pass over ``out``: fewer loads and stores than one product a
    pass, and few enough arrays in each loop for it to vectorise.
    """
    n, L = M.shape
    a = 0
    if n >= 2:
        m0, m1, v0, v1 = M[0], M[1], V[0], V[1]
        for i in range(L):
            out[i] = base[i] + m0[i] * v0[i] + m1[i] * v1[i]
        a = 2
    else:
        for i in range(L):
            out[i] = base[i]
    while a + 2 <= n:
        m0, m1, v0, v1 = M[a], M[a + 1], V[a], V[a + 1]
        for i in range(L):
            out[i] += m0[i] * v0[i] + m1[i] * v1[i]
        a += 2
    if a < n:
        m0, v0 = M[a], V[a]
        for i in range(L):
            out[i] += m0[i] * v0[i]


#: Samples accumulated per pass: a statistic is loaded and stored once for all of them.
_PASS = 4


@jit_inline
def _rows_one(
    y: Array, k: int, F: Array, I: IntArray, indices: bool
) -> None:  # pragma: no cover - compiled
    """Max, min (their indices if ``indices``) and sum of squares of one sample ``y`` (P Ng)."""
    if indices:
        for q in range(y.size):
            v = y[q]
            hi = v > F[_MAX, q]
            F[_MAX, q] = v if hi else F[_MAX, q]
            I[_AMAX, q] = k if hi else I[_AMAX, q]
            lo = v < F[_MIN, q]
            F[_MIN, q] = v if lo else F[_MIN, q]
            I[_AMIN, q] = k if lo else I[_AMIN, q]
            F[_SQ, q] += v * v
    else:
        for q in range(y.size):
            v = y[q]
            F[_MAX, q] = v if v > F[_MAX, q] else F[_MAX, q]
            F[_MIN, q] = v if v < F[_MIN, q] else F[_MIN, q]
            F[_SQ, q] += v * v


@jit_inline
def _rows_four(
    Y: Array, k: int, F: Array, I: IntArray, indices: bool
) -> None:  # pragma: no cover - compiled
    """:func:`_rows_one` of the samples ``Y[0..3]`` (indices ``k .. k+3``) in one pass.

    The same comparisons and additions in the same order, so the results are
    those of four single passes, bit for bit (and the same with or without
    ``indices``).
    """
    if indices:
        for q in range(Y.shape[1]):
            m, am, n, an, s = F[_MAX, q], I[_AMAX, q], F[_MIN, q], I[_AMIN, q], F[_SQ, q]
            v = Y[0, q]
            m, am = (v, k) if v > m else (m, am)
            n, an = (v, k) if v < n else (n, an)
            s += v * v
            v = Y[1, q]
            m, am = (v, k + 1) if v > m else (m, am)
            n, an = (v, k + 1) if v < n else (n, an)
            s += v * v
            v = Y[2, q]
            m, am = (v, k + 2) if v > m else (m, am)
            n, an = (v, k + 2) if v < n else (n, an)
            s += v * v
            v = Y[3, q]
            m, am = (v, k + 3) if v > m else (m, am)
            n, an = (v, k + 3) if v < n else (n, an)
            s += v * v
            F[_MAX, q], I[_AMAX, q], F[_MIN, q], I[_AMIN, q], F[_SQ, q] = m, am, n, an, s
    else:
        for q in range(Y.shape[1]):
            m, n, s = F[_MAX, q], F[_MIN, q], F[_SQ, q]
            v = Y[0, q]
            m = v if v > m else m
            n = v if v < n else n
            s += v * v
            v = Y[1, q]
            m = v if v > m else m
            n = v if v < n else n
            s += v * v
            v = Y[2, q]
            m = v if v > m else m
            n = v if v < n else n
            s += v * v
            v = Y[3, q]
            m = v if v > m else m
            n = v if v < n else n
            s += v * v
            F[_MAX, q], F[_MIN, q], F[_SQ, q] = m, n, s


@jit_inline
def _exit(
    v: float, k: int, cen: float, band: float, last: int, d_out: float, d_after: float
) -> tuple[int, float, float]:  # pragma: no cover - compiled
    """One sample ``v`` at index ``k``: the last exit from the band and the deviations."""
    dev = abs(v - cen) - band
    out = dev > 0.0
    after = (dev <= 0.0) & (last == k - 1)  # & not `and`: selects, not branches
    return (k if out else last), (dev if out else d_out), (dev if after else d_after)


@jit
def _step_row(
    Y: Array, J: int, k: int, S: Array, SI: IntArray, LV: Array, LH: IntArray, srow: int
) -> None:  # pragma: no cover - compiled
    """The step row of the samples ``Y[:J]`` (indices ``k ..``): band exits, level crossings.

    Four samples a pass over the candidates, the state in registers.
    """
    Ng = SI.size
    r0 = srow * Ng
    if J == _PASS:
        for i in range(Ng):
            c, b = S[_CEN, i], S[_BAND, i]
            ls, d0, d1 = SI[i], S[_D_OUT, i], S[_D_AFTER, i]
            ls, d0, d1 = _exit(Y[0, r0 + i], k, c, b, ls, d0, d1)
            ls, d0, d1 = _exit(Y[1, r0 + i], k + 1, c, b, ls, d0, d1)
            ls, d0, d1 = _exit(Y[2, r0 + i], k + 2, c, b, ls, d0, d1)
            ls, d0, d1 = _exit(Y[3, r0 + i], k + 3, c, b, ls, d0, d1)
            SI[i], S[_D_OUT, i], S[_D_AFTER, i] = ls, d0, d1
    else:
        for j in range(J):
            for i in range(Ng):
                ls, d0, d1 = _exit(Y[j, r0 + i], k + j, S[_CEN, i], S[_BAND, i], SI[i],
                                   S[_D_OUT, i], S[_D_AFTER, i])  # fmt: skip
                SI[i], S[_D_OUT, i], S[_D_AFTER, i] = ls, d0, d1
    if LH.shape[0] == 0:
        return
    for j in range(J):
        for lv in range(LH.shape[0]):
            for i in range(Ng):
                v = S[_SGN, i] * Y[j, r0 + i]
                hit = (LH[lv, i] < 0) & (v >= LV[_LEV, lv, i])
                LH[lv, i] = k + j if hit else LH[lv, i]
                LV[_Y_BEFORE, lv, i] = S[_PREV, i] if hit else LV[_Y_BEFORE, lv, i]
                LV[_Y_AT, lv, i] = v if hit else LV[_Y_AT, lv, i]
        for i in range(Ng):
            S[_PREV, i] = S[_SGN, i] * Y[j, r0 + i]


@jit
def _take(
    Y: Array,
    J: int,
    k: int,
    F: Array,
    I: IntArray,
    indices: bool,
    S: Array,
    SI: IntArray,
    LV: Array,
    LH: IntArray,
    srow: int,
    keep: IntArray,
    kept: Array,
) -> None:  # pragma: no cover - compiled
    """Accumulate the samples ``Y[:J]`` (J <= _PASS, each P Ng) of indices ``k ..``."""
    if J == _PASS:
        _rows_four(Y, k, F, I, indices)
    else:
        for j in range(J):
            _rows_one(Y[j], k + j, F, I, indices)
    if srow >= 0:
        _step_row(Y, J, k, S, SI, LV, LH, srow)
    for j in range(J):
        _store(Y[j], k + j, keep, kept)


@jit
def _store(y: Array, k: int, keep: IntArray, kept: Array) -> None:  # pragma: no cover
    """Copy the kept rows of ``y`` (P Ng) into ``kept[:, k]`` (Nk, T, Ng)."""
    Ng = kept.shape[2]
    for q in range(keep.size):
        r = keep[q] * Ng
        for i in range(Ng):
            kept[q, k, i] = y[r + i]


@jit
def _outputs_four(Y: Array, S0: Array, CP: Array, dE: Array, j: int) -> None:  # pragma: no cover
    """``Y[jj, r] = S0[r] + sum_a CP[r, a] * dE[j + jj, a]``, jj < 4, every row r.

    :func:`_affine` four times at once: each ``CP[r, a]`` is read once for
    the four samples, and the products are added in :func:`_affine`'s order,
    so the samples are the same bit for bit. Shapes: Y (4, P Ng), S0 (P Ng),
    CP (P, n, Ng), dE (B, n, Ng).
    """
    P, n, Ng = CP.shape
    for r in range(P):
        o = r * Ng
        a = 0
        if n >= 2:
            for i in range(Ng):
                c0, c1, s0 = CP[r, 0, i], CP[r, 1, i], S0[o + i]
                Y[0, o + i] = s0 + c0 * dE[j, 0, i] + c1 * dE[j, 1, i]
                Y[1, o + i] = s0 + c0 * dE[j + 1, 0, i] + c1 * dE[j + 1, 1, i]
                Y[2, o + i] = s0 + c0 * dE[j + 2, 0, i] + c1 * dE[j + 2, 1, i]
                Y[3, o + i] = s0 + c0 * dE[j + 3, 0, i] + c1 * dE[j + 3, 1, i]
            a = 2
        else:
            for i in range(Ng):
                Y[0, o + i] = Y[1, o + i] = Y[2, o + i] = Y[3, o + i] = S0[o + i]
        while a + 2 <= n:
            for i in range(Ng):
                c0, c1 = CP[r, a, i], CP[r, a + 1, i]
                Y[0, o + i] += c0 * dE[j, a, i] + c1 * dE[j, a + 1, i]
                Y[1, o + i] += c0 * dE[j + 1, a, i] + c1 * dE[j + 1, a + 1, i]
                Y[2, o + i] += c0 * dE[j + 2, a, i] + c1 * dE[j + 2, a + 1, i]
                Y[3, o + i] += c0 * dE[j + 3, a, i] + c1 * dE[j + 3, a + 1, i]
            a += 2
        if a < n:
            for i in range(Ng):
                c0 = CP[r, a, i]
                Y[0, o + i] += c0 * dE[j, a, i]
                Y[1, o + i] += c0 * dE[j + 1, a, i]
                Y[2, o + i] += c0 * dE[j + 2, a, i]
                Y[3, o + i] += c0 * dE[j + 3, a, i]


@jit
def _const_kernel(
    Ad: Array,
    g: Array,
    C: Array,
    dw: Array,
    AdB: Array,
    e0: Array,
    L: int,
    k0: int,
    first: bool,
    F: Array,
    I: IntArray,
    indices: bool,
    S: Array,
    SI: IntArray,
    LV: Array,
    LH: IntArray,
    srow: int,
    keep: IntArray,
    kept: Array,
) -> tuple[Array, Array]:  # pragma: no cover - compiled
    """Grid indices ``k0+1 .. k0+L`` of ``x[k+1] = Ad x[k] + g`` from ``e0`` at ``k0``.

    With ``first`` also index ``k0`` itself (the first stretch of the grid).

    Shapes: Ad, AdB = Ad^B (n, n, Ng), g, e0 (n, Ng), C (P, n, Ng), dw = D w
    (P, Ng). The first block ``e_j`` (j < B) is stepped; in block ``k``
    sample ``j`` is ``C Ad^(kB) (e_j - e_0) + C s_k + D w``, where
    ``C Ad^(kB)`` and the block starts ``s_(k+1) = s_k + Ad^(kB) (e_B - e_0)``
    follow block by block (entries below ``_TINY`` flushed to zero).

    Returns the start ``s`` of the last block and ``e_j - e_0`` of the last
    sample's position ``j`` in it.
    """
    n, Ng = e0.shape
    P = C.shape[0]
    PN = P * Ng
    B = min(_BLOCK, L + 1)
    dE = np.empty((B, n, Ng))  # e_j - e_0 of the first block
    e = e0.copy()
    en = np.empty((n, Ng))
    for j in range(B + 1):
        if j > 0:
            for a in range(n):
                _affine(en[a], g[a], Ad[a], e)
            e[:] = en
        if j == B:
            break
        for a in range(n):
            for i in range(Ng):
                dE[j, a, i] = e[a, i] - e0[a, i]
    # now e = e_B; V = Ad^(kB) (e_B - e_0), s = s_k, CP[r] = (C Ad^(kB))[r]
    V = e - e0
    Vn = np.empty((n, Ng))
    s = e0.copy()
    CP = C.copy()
    CPn = np.empty((P, n, Ng))
    ABt = np.empty((n, n, Ng))  # ABt[c, a] = AdB[a, c]
    for a in range(n):
        for c in range(n):
            ABt[c, a] = AdB[a, c]
    zero = np.zeros(Ng)
    S0 = np.empty(PN)
    Y = np.empty((_PASS, PN))
    K = (L + 1 + B - 1) // B
    for kb in range(K):
        if kb > 0:
            for r in range(P):
                for c in range(n):
                    _affine(CPn[r, c], zero, CP[r], ABt[c])
            for a in range(n):
                _affine(Vn[a], zero, AdB[a], V)
            for r in range(P):
                for a in range(n):
                    for i in range(Ng):
                        v = CPn[r, a, i]
                        CP[r, a, i] = v if abs(v) >= _TINY else 0.0
            for a in range(n):
                for i in range(Ng):
                    s[a, i] += V[a, i]
                    V[a, i] = Vn[a, i] if abs(Vn[a, i]) >= _TINY else 0.0
        for r in range(P):
            _affine(S0[r * Ng : (r + 1) * Ng], dw[r], C[r], s)
        j = 1 if kb == 0 and not first else 0
        j_end = min(B, L + 1 - kb * B)
        while j < j_end:
            J = min(_PASS, j_end - j)
            if J == _PASS:
                _outputs_four(Y, S0, CP, dE, j)
            else:
                for jj in range(J):
                    for r in range(P):
                        o = r * Ng
                        _affine(Y[jj, o : o + Ng], S0[o : o + Ng], CP[r], dE[j + jj])
            _take(Y, J, k0 + kb * B + j, F, I, indices, S, SI, LV, LH, srow, keep, kept)
            j += J
    jj = L - (K - 1) * B
    return s, dE[jj].copy()


@jit
def _advance(
    f: Array, out: Array, G0: Array, G1: Array, Ad: Array, w0: Array, w1: Array, x: Array
) -> None:  # pragma: no cover - compiled
    """One state row: ``out = Ad x + G0 w0 + G1 w1`` (``f`` scratch for the forcing)."""
    for i in range(f.size):
        f[i] = 0.0
    for b in range(w0.size):
        g0, g1, u0, u1 = G0[b], G1[b], w0[b], w1[b]
        for i in range(f.size):
            f[i] += g0[i] * u0 + g1[i] * u1
    _affine(out, f, Ad, x)


@jit
def _step_kernel(
    Ad: Array,
    G0: Array,
    G1: Array,
    C: Array,
    D: Array,
    w: Array,
    x: Array,
    k0: int,
    first: bool,
    F: Array,
    I: IntArray,
    indices: bool,
    S: Array,
    SI: IntArray,
    LV: Array,
    LH: IntArray,
    srow: int,
    keep: IntArray,
    kept: Array,
) -> None:  # pragma: no cover - compiled
    """Step ``x[k+1] = Ad x[k] + G0 w[k] + G1 w[k+1]`` over ``w`` (L+1, m), in place.

    ``x`` (n, Ng) is the state at grid index ``k0``; the outputs
    ``C x + D w`` of indices ``k0 + 1 .. k0 + L`` are accumulated (and of
    ``k0`` itself with ``first``).
    Shapes: Ad (n, n, Ng), G0 and G1 (n, m, Ng), C (P, n, Ng), D (P, m, Ng).
    """
    n, Ng = x.shape
    P = C.shape[0]
    m = w.shape[1]
    f = np.empty((n, Ng))  # forcing of the step
    xn = np.empty((n, Ng))
    dw = np.empty((P, Ng))  # D w of the new sample
    Y = np.empty((_PASS, P * Ng))  # outputs waiting to be accumulated
    J = 0
    j0 = -1 if first else 0
    for j in range(j0, w.shape[0] - 1):
        if j >= 0:
            for a in range(n):
                _advance(f[a], xn[a], G0[a], G1[a], Ad[a], w[j], w[j + 1], x)
            x[:] = xn
        y = Y[J]
        for r in range(P):
            dr = dw[r]
            for i in range(Ng):
                dr[i] = 0.0
            for b in range(m):
                wb = w[j + 1, b]
                d = D[r, b]
                for i in range(Ng):
                    dr[i] += d[i] * wb
            _affine(y[r * Ng : (r + 1) * Ng], dr, C[r], x)
        J += 1
        if J == _PASS or j == w.shape[0] - 2:
            _take(Y, J, k0 + j + 2 - J, F, I, indices, S, SI, LV, LH, srow, keep, kept)
            J = 0


# --------------------------------------------------------------------------
# one group of candidates of one system


def _inner(a: Array) -> Array:
    """Move the leading (candidate) axis last, contiguous."""
    return np.ascontiguousarray(np.moveaxis(a, 0, -1))


def _runs(w: Array) -> list[tuple[int, int, bool]]:
    """Steps ``k -> k+1`` as runs ``(start, stop, constant_input)`` (as core.numerics.foh)."""
    T = w.shape[0]
    const = np.all(w[1:] == w[:-1], axis=1)
    edges = np.flatnonzero(np.diff(const.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [T - 1]])
    return [(int(a), int(b), bool(const[a])) for a, b in itertools.pairwise(bounds)]


@dataclass
class _Acc:
    """Packed accumulators of one group (candidate innermost), see the index constants."""

    F: Array
    I: IntArray
    indices: bool
    S: Array
    SI: IntArray
    LV: Array
    LH: IntArray
    srow: int
    keep: IntArray
    kept: Array

    @classmethod
    def new(
        cls,
        P: int,
        indices: bool,
        T: int,
        srow: int,
        center: Array,
        band: Array,
        levels: Array,
        level_sign: Array,
        keep: Sequence[int],
    ) -> _Acc:
        Ng = center.size
        F = np.zeros((3, P * Ng))
        F[_MAX] = -np.inf
        F[_MIN] = np.inf
        S = np.zeros((6, Ng))
        S[_CEN], S[_BAND], S[_SGN] = center, band, level_sign
        LV = np.zeros((3, levels.shape[0], Ng))
        LV[_LEV] = levels
        return cls(
            F=F,
            I=np.zeros((2, P * Ng), dtype=np.int64),
            indices=indices,
            S=S,
            SI=np.full(Ng, -1, dtype=np.int64),
            LV=LV,
            LH=np.full((levels.shape[0], Ng), -1, dtype=np.int64),
            srow=srow,
            keep=np.asarray(keep, dtype=np.int64).reshape(-1),
            kept=np.zeros((len(keep), T if len(keep) else 0, Ng)),
        )

    def args(
        self,
    ) -> tuple[Array, IntArray, bool, Array, IntArray, Array, IntArray, int, IntArray, Array]:
        """The accumulators as the compiled loops take them."""
        return (
            self.F, self.I, self.indices, self.S, self.SI, self.LV, self.LH, self.srow, self.keep,
            self.kept,
        )  # fmt: skip

    def per_row(self, a: npt.NDArray[Any]) -> npt.NDArray[Any]:
        """(q, P Ng) -> (q, P, Ng)."""
        return a.reshape(a.shape[0], -1, self.SI.size)


def _simulate_group(
    A: Array, B: Array, C: Array, D: Array, w: Array, dt: float, x0: Array, acc: _Acc
) -> Array:
    """Accumulate one group of one system over the whole grid; returns the final state."""
    Ad, Bd0, Bd1 = _discretize_foh(A, B, dt)
    x = x0.copy()
    Adi = _inner(Ad)
    Ci = _inner(C)
    powers: dict[int, tuple[Array, Array]] = {}  # block length -> Ad^B, candidate inner
    stepped: tuple[Array, Array, Array, Array, Array] | None = None
    for start, stop, constant in _runs(w):
        L = stop - start
        if constant and L >= _MIN_DOUBLING_RUN:
            Bl = min(_BLOCK, L + 1)
            if Bl not in powers:
                AdB = np.linalg.matrix_power(Ad, Bl)
                AdB[np.abs(AdB) < _TINY] = 0.0
                powers[Bl] = AdB, _inner(AdB)
            AdB, AdBi = powers[Bl]
            g = (Bd0 + Bd1) @ w[start]
            s_last, dE_last = _const_kernel(
                Adi, _inner(g), Ci, _inner(D @ w[start]), AdBi, _inner(x), L, start,
                start == 0, *acc.args(),
            )  # fmt: skip
            kk = L // Bl
            Pk = np.linalg.matrix_power(AdB, kk)
            x = (Pk @ np.ascontiguousarray(dE_last.T)[..., None])[..., 0] + s_last.T
            continue
        if stepped is None:
            stepped = (Adi, _inner(Bd0), _inner(Bd1), Ci, _inner(D))
        xi = _inner(x)
        G0, G1, Di = stepped[1], stepped[2], stepped[4]
        _step_kernel(
            Adi,
            G0,
            G1,
            Ci,
            Di,
            np.ascontiguousarray(w[start : stop + 1]),
            xi,
            start,
            start == 0,
            *acc.args(),
        )
        x = np.ascontiguousarray(xi.T)
    return x


# --------------------------------------------------------------------------
# the public function


def _finish_times(acc: _Acc, T: int, dt: float) -> tuple[Array, Array]:
    """Settling time and level times of one group from its accumulators."""
    last = acc.SI
    d0, d1 = acc.S[_D_OUT], acc.S[_D_AFTER]
    ts = np.zeros(last.size)
    mid = (last >= 0) & (last < T - 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        tk = last * dt
        ts = np.where(mid, tk + d0 / (d0 - d1) * ((last + 1) * dt - tk), ts)
    ts[last == T - 1] = np.inf
    k = acc.LH
    y0, y1, lev = acc.LV[_Y_BEFORE], acc.LV[_Y_AT], acc.LV[_LEV]
    tprev = np.maximum(k - 1, 0) * dt
    with np.errstate(divide="ignore", invalid="ignore"):
        frac = np.where((k > 0) & (y1 != y0), (lev - y0) / np.where(y1 != y0, y1 - y0, 1.0), 1.0)
    lt = np.where(k > 0, tprev + frac * (k * dt - tprev), 0.0)
    lt = np.where(k < 0, np.inf, lt)
    return ts, lt.T


def _as_batch(x: npt.ArrayLike | None, N: int, name: str, width: int | None = None) -> Array:
    a = np.asarray(x, dtype=float)
    shape = (N,) if width is None else (N, width)
    if a.shape != shape:
        raise ScenarioError(f"{name} has shape {a.shape} but should be {shape}")
    if not np.all(np.isfinite(a)):
        raise ScenarioError(f"{name} must be finite")
    return a


def fused_statistics(
    A: Array,
    B: Array,
    C: Array,
    D: Array,
    w: Array,
    dt: float,
    *,
    x0: Array | None = None,
    step_row: int | None = None,
    center: npt.ArrayLike | None = None,
    band: npt.ArrayLike | None = None,
    levels: npt.ArrayLike | None = None,
    level_sign: npt.ArrayLike | None = None,
    wk_rows: Sequence[int] = (),
    keep: Sequence[int] = (),
    indices: bool = True,
    max_abs: float = 1e12,
) -> SimStats:
    """Simulate a batch of LTI systems and accumulate output statistics in one pass.

    The discretisation and the arithmetic are those of
    :func:`core.numerics.foh.foh_trajectories` (first-order hold on ``w``); the
    results equal its trajectories reduced afterwards, to rounding.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes (N, n, n), (N, n, m), (N, p, n), (N, p, m).
    w : ndarray, shape (T, m)
        Input samples on the grid ``t_k = k dt``, linear in between.
    dt : float
        Sample interval [s].
    x0 : ndarray, shape (N, n), optional
        Initial state (default zero); Wk filters start at rest.
    step_row : int, optional
        The row (of the ``p + len(wk_rows)`` rows) whose settling time and
        level crossings are tracked.
    center, band : array_like, shape (N,), optional
        With ``step_row``: the settling band ``|y - center| <= band`` (for
        :func:`core.numerics.lyapunov.step_metrics`: ``center = y_final``,
        ``band = 0.02 |y_final|``). ``band`` must be known in advance.
    levels : array_like, shape (N, L), optional
        With ``step_row``: levels whose first crossing times are wanted.
    level_sign : array_like, shape (N,), optional
        Crossing means ``level_sign * y >= level`` (default +1; pass
        ``sign(y_final)`` for the rise time of a response settling below zero).
    wk_rows : sequence of int
        Rows of ``C`` whose ISO 2631-1 Wk-weighted versions are added as
        rows ``p, p+1, ...``: the system and the 8-state filter of
        :func:`core.simulation.comfort.wk_state_space` simulated as one system, as
        :func:`core.simulation.comfort.wk_weighted_output` does.
    keep : sequence of int
        Rows returned in full in ``SimStats.trajectories``.
    indices : bool
        Track the sample indices of each row's maximum and minimum (default);
        without them ``argmax`` and ``argmin`` are -1. Leaving them out saves
        their work in the innermost loop; nothing else changes, bit for bit.
    max_abs : float
        A final state larger than this is reported as a divergence.

    Returns
    -------
    SimStats

    Raises
    ------
    ScenarioError
        Shapes that disagree, non-finite input, a bad ``dt`` or row index, or
        band/levels without ``step_row``.
    SimulationError
        The response diverged (an unstable system over a long horizon).

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[[-1.0]]]); B = np.array([[[1.0]]])
    >>> C = np.array([[[1.0]]]); D = np.zeros((1, 1, 1))
    >>> s = fused_statistics(A, B, C, D, np.ones((10001, 1)), 1e-3, step_row=0,
    ...                    center=[1.0], band=[0.02], levels=[[0.1, 0.9]])
    >>> round(float(s.settling_time_s[0]), 4)  # ln(50)
    3.912
    >>> round(float(s.level_time_s[0, 1] - s.level_time_s[0, 0]), 4)  # ln(9)
    2.1972
    """
    A, B, C, D = (np.asarray(a, dtype=float) for a in (A, B, C, D))
    w = np.asarray(w, dtype=float)
    if A.ndim != 3 or A.shape[1] != A.shape[2]:
        raise ScenarioError(f"A has shape {A.shape} but should be (N, n, n)")
    N, n, _ = A.shape
    if w.ndim != 2 or w.shape[0] < 2:
        raise ScenarioError(f"w has shape {w.shape} but should be (T, m) with T >= 2")
    T, m = w.shape
    if (
        B.shape != (N, n, m)
        or C.ndim != 3
        or C.shape[0::2] != (N, n)
        or D.shape
        != (
            N,
            C.shape[1],
            m,
        )
    ):
        raise ScenarioError(
            f"shapes disagree: A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}, w {w.shape}"
        )
    if not np.all(np.isfinite(w)):
        raise ScenarioError("the road input has non-finite samples")
    if not (math.isfinite(dt) and dt > 0):
        raise ScenarioError(f"dt must be finite and > 0 s, got {dt}")
    p = C.shape[1]
    wk = [int(r) for r in wk_rows]
    R = p + len(wk)
    for name, rows, lim in (("wk_rows", wk, p), ("keep", list(keep), R)):
        bad = [r for r in rows if not 0 <= r < lim]
        if bad:
            raise ScenarioError(f"{name}: rows {bad} outside 0..{lim - 1}")
    x = np.zeros((N, n)) if x0 is None else _as_batch(x0, N, "x0", n)
    srow = -1 if step_row is None else int(step_row)
    if step_row is None and any(v is not None for v in (center, band, levels, level_sign)):
        raise ScenarioError("center, band, levels and level_sign need step_row")
    if step_row is not None and not 0 <= srow < R:
        raise ScenarioError(f"step_row {srow} outside 0..{R - 1}")
    cen = np.zeros(N) if center is None else _as_batch(center, N, "center")
    bnd = np.full(N, np.inf) if band is None else _as_batch(band, N, "band")
    if np.any(bnd < 0):
        raise ScenarioError("band must be >= 0")
    lev = np.zeros((N, 0)) if levels is None else np.asarray(levels, dtype=float)
    if lev.ndim != 2 or lev.shape[0] != N or not np.all(np.isfinite(lev)):
        raise ScenarioError(f"levels has shape {lev.shape} but should be (N, L), finite")
    sgn = np.ones(N) if level_sign is None else _as_batch(level_sign, N, "level_sign")

    # the systems: the batch itself (rows 0..p-1), then one Wk cascade per wk row
    systems: list[tuple[tuple[Array, ...], list[int], Array]] = [((A, B, C, D), list(range(p)), x)]
    for j, r in enumerate(wk):
        cas = wk_cascade(A, B, C, D, [r])
        systems.append((cas, [p + j], np.concatenate([x, np.zeros((N, 8))], axis=1)))

    F = np.empty((3, R, N))
    I = np.empty((2, R, N), dtype=np.int64)
    first = np.empty((R, N))
    last = np.empty((R, N))
    ts = np.zeros(N) if step_row is not None else None
    lt = np.full((N, lev.shape[1]), np.inf) if levels is not None else None
    kept_all = np.empty((N, len(keep), T)) if keep else None
    for (As, Bs, Cs, Ds), rows, xs0 in systems:
        local = {r: q for q, r in enumerate(rows)}
        srow_l = local.get(srow, -1)
        keep_l = [local[r] for r in keep if r in local]
        keep_pos = [q for q, r in enumerate(keep) if r in local]
        for g0 in range(0, N, _GROUP):
            sl = slice(g0, min(g0 + _GROUP, N))
            acc = _Acc.new(
                len(rows), indices, T, srow_l, cen[sl], bnd[sl], lev[sl].T, sgn[sl], keep_l
            )
            with np.errstate(all="ignore"):
                xe = _simulate_group(As[sl], Bs[sl], Cs[sl], Ds[sl], w, dt, xs0[sl], acc)
            _check_final(xe, max_abs)
            F[:, rows, sl] = acc.per_row(acc.F)
            I[:, rows, sl] = acc.per_row(acc.I)
            y_first = (Cs[sl] @ xs0[sl][..., None])[..., 0] + Ds[sl] @ w[0]
            y_last = (Cs[sl] @ xe[..., None])[..., 0] + Ds[sl] @ w[-1]
            first[rows, sl] = y_first.T
            last[rows, sl] = y_last.T
            if srow_l >= 0:
                tsg, ltg = _finish_times(acc, T, dt)
                if ts is not None:
                    ts[sl] = tsg
                if lt is not None:
                    lt[sl] = ltg
            if kept_all is not None and keep_l:
                kept_all[sl, keep_pos] = np.moveaxis(acc.kept, 2, 0)
    sq = dt * (F[_SQ] - 0.5 * (first**2 + last**2))
    if not indices:
        I[:] = -1
    mx, mn = F[_MAX].T, F[_MIN].T
    return SimStats(
        peak_abs=np.maximum(mx, -mn),
        max=mx,
        min=mn,
        argmax=I[_AMAX].T.copy(),
        argmin=I[_AMIN].T.copy(),
        sq_integral=sq.T.copy(),
        duration_s=dt * (T - 1),
        settling_time_s=ts,
        level_time_s=lt,
        trajectories=kept_all,
        keep=tuple(int(r) for r in keep),
    )


def _check_final(x: Array, max_abs: float) -> None:
    """A divergence (or a NaN) shows in the final state (as core.numerics.foh)."""
    peak = float(np.max(np.abs(x))) if x.size else 0.0
    if not peak <= max_abs:  # also catches NaN
        raise SimulationError(
            f"the response diverged (|x| > {max_abs:g}): the closed loop is unstable"
        )


def warm_up_fused() -> float:
    """Compile (or load from the disk cache) the compiled loops; returns the seconds taken.

    The first call of :func:`fused_statistics` in a process loads the loops
    from numba's cache (~0.2 s), or compiles them when there is no cache yet
    (~7 s of CPU, once per installation). A service can call this at start
    (or in each worker's initializer) so that no request pays for it.

    Examples
    --------
    >>> warm_up_fused() >= 0.0
    True
    """
    t0 = time.perf_counter()
    A = -np.eye(2)[None]
    B, C, D = np.ones((1, 2, 1)), np.ones((1, 1, 2)), np.zeros((1, 1, 1))
    w = np.zeros((_MIN_DOUBLING_RUN + 4, 1))
    w[2:4] = 1.0  # a stepped stretch, then a constant one
    fused_statistics(
        A, B, C, D, w, 1e-2, step_row=0, center=[0.0], band=[1.0], levels=[[0.5]], keep=[0]
    )
    return time.perf_counter() - t0
