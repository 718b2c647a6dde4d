"""Response metrics: step characteristics, quadratic cost, RMS and peaks.

Our own step metrics, batched over a leading axis: python-control's
``step_info`` breaks on signals that settle to zero, snaps the settling time
to the grid and reports ``max |y|`` as the peak. Here crossing times are
interpolated linearly between samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import linalg

__all__ = [
    "StepMetrics",
    "lyapunov_batch",
    "quadratic_cost_from_state",
    "rms",
    "step_metrics",
]

Array = npt.NDArray[np.float64]

#: Settling band (fraction of the final value): the paper's 2 % criterion (eq. 8).
SETTLING_BAND = 0.02


@dataclass(frozen=True)
class StepMetrics:
    """Step-response characteristics of a batch of signals (arrays of shape (N,)).

    Attributes
    ----------
    overshoot_pct : ndarray
        ``100 (max y - y_final) / |y_final|`` (0 when the response never
        exceeds its final value).
    settling_time_s : ndarray
        Last time ``|y - y_final|`` leaves the 2 % band, interpolated;
        ``inf`` when the signal has not settled by the end of the grid.
    rise_time_s : ndarray
        10 % to 90 % of the final value, interpolated; ``inf`` if not reached.
    peak : ndarray
        ``max y`` in the direction of the final value.
    peak_time_s : ndarray
    steady_state_error_pct : ndarray
        ``100 |reference - y_final| / |reference|``.
    """

    overshoot_pct: Array
    settling_time_s: Array
    rise_time_s: Array
    peak: Array
    peak_time_s: Array
    steady_state_error_pct: Array


def _first_crossing(t: Array, y: Array, level: Array) -> Array:
    """First time each row of ``y`` reaches ``level`` (interpolated), inf if never."""
    above = y >= level[:, None]
    k = np.argmax(above, axis=1)
    hit = above[np.arange(y.shape[0]), k]
    out = np.full(y.shape[0], np.inf)
    i = np.flatnonzero(hit)
    ki = k[i]
    prev = np.maximum(ki - 1, 0)
    y0, y1 = y[i, prev], y[i, ki]
    frac = np.where((ki > 0) & (y1 != y0), (level[i] - y0) / np.where(y1 != y0, y1 - y0, 1.0), 1.0)
    out[i] = np.where(ki > 0, t[prev] + frac * (t[ki] - t[prev]), t[0])
    return out


def step_metrics(t: Array, y: Array, y_final: Array, reference: float) -> StepMetrics:
    """Step metrics of signals ``y`` (N, T) that settle to ``y_final`` (N,).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Uniform time grid [s].
    y : ndarray, shape (N, T)
    y_final : ndarray, shape (N,)
        Final values: pass the exact DC value, not the last sample.
    reference : float
        The commanded value (the road step height), for the steady-state error.

    Returns
    -------
    StepMetrics

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 10, 10001)
    >>> y = 1 - np.exp(-t)
    >>> m = step_metrics(t, y[None], np.array([1.0]), 1.0)
    >>> round(float(m.settling_time_s[0]), 4)  # ln(50)
    3.912
    """
    y = np.atleast_2d(y)
    yf = np.asarray(y_final, dtype=float).reshape(-1)
    sgn = np.where(yf < 0, -1.0, 1.0)
    ys = y * sgn[:, None]
    af = np.abs(yf)
    safe = np.where(af > 0, af, 1.0)
    kpk = np.argmax(ys, axis=1)
    peak = ys[np.arange(y.shape[0]), kpk] * sgn
    overshoot = np.where(af > 0, np.maximum(0.0, (peak * sgn - af) / safe) * 100.0, 0.0)
    # settling: last sample outside the band, then interpolate to the band edge
    band = SETTLING_BAND * np.where(af > 0, af, np.max(np.abs(y), axis=1))
    dev = np.abs(y - yf[:, None]) - band[:, None]
    outside = dev > 0
    T = y.shape[1]
    last = T - 1 - np.argmax(outside[:, ::-1], axis=1)
    any_out = outside.any(axis=1)
    ts = np.zeros(y.shape[0])
    ok = any_out & (last < T - 1)
    i = np.flatnonzero(ok)
    k = last[i]
    d0, d1 = dev[i, k], dev[i, k + 1]
    ts[i] = t[k] + d0 / (d0 - d1) * (t[k + 1] - t[k])
    ts[any_out & (last == T - 1)] = np.inf
    rise = _first_crossing(t, ys, 0.9 * af) - _first_crossing(t, ys, 0.1 * af)
    sse = np.abs(reference - yf) / abs(reference) * 100.0
    return StepMetrics(
        overshoot_pct=overshoot,
        settling_time_s=ts,
        rise_time_s=rise,
        peak=peak,
        peak_time_s=t[kpk],
        steady_state_error_pct=sse,
    )


def rms(y: Array, dt: float) -> Array:
    """Root mean square over the grid (trapezoidal rule) along the last axis."""
    duration = dt * (y.shape[-1] - 1)
    out: Array = np.sqrt(np.trapezoid(y**2, dx=dt, axis=-1) / duration)
    return out


#: Up to this order Lyapunov equations are solved as one batched Kronecker
#: system; above it, by scipy's Bartels-Stewart solver per member.
KRONECKER_MAX_N = 6


def lyapunov_batch(A: Array, Qc: Array) -> Array:
    """Solve ``A' P + P A + Qc = 0`` for a batch (N, n, n).

    Small orders (the quarter-car) use one batched Kronecker solve; larger
    ones (the half-car, n = 14) call ``scipy.linalg.solve_continuous_lyapunov``
    per member, which is Schur-based and robust.
    """
    N, n, _ = A.shape
    if n > KRONECKER_MAX_N:
        out = np.empty((N, n, n))
        for i in range(N):
            Pi = linalg.solve_continuous_lyapunov(A[i].T, -Qc[i])
            out[i] = 0.5 * (Pi + Pi.T)
        return out
    eye = np.eye(n)
    At = np.swapaxes(A, 1, 2)
    # vec(A'P + PA) = (I kron A' + A' kron I) vec(P), row-major vec
    L = np.einsum("ij,nkl->nikjl", eye, At).reshape(N, n * n, n * n) + np.einsum(
        "nik,jl->nijkl", At, eye
    ).reshape(N, n * n, n * n)
    P = np.linalg.solve(L, -Qc.reshape(N, n * n, 1)).reshape(N, n, n)
    return 0.5 * (P + np.swapaxes(P, 1, 2))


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
