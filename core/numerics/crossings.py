"""Level crossings of sampled signals, row by row in one compiled loop.

The rise and settling times of a step response and a tyre's lift-off time
are the first sample at which a row reaches a level, or the last at which it
is outside a band, interpolated linearly to the crossing. For one displayed
response numpy's whole-row passes (compare, find, index, interpolate) cost
about 20 us each for 5 001 samples, mostly in call overhead; these loops
stop at the crossing. The arithmetic is the vectorised definition's, the same
operations in the same order, so the values are the same to the bit
(tested against the numpy formulas in tests/core/test_crossings.py).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.base.jit import jit

__all__ = ["first_crossing", "last_exit"]

Array = npt.NDArray[np.float64]


@jit
def _first_crossing(t: Array, y: Array, level: Array) -> Array:  # pragma: no cover - compiled
    N, T = y.shape
    out = np.full(N, np.inf)
    for i in range(N):
        for k in range(T):
            if y[i, k] >= level[i]:
                if k == 0:
                    out[i] = t[0]
                else:
                    y0, y1 = y[i, k - 1], y[i, k]
                    frac = (level[i] - y0) / (y1 - y0) if y1 != y0 else 1.0
                    out[i] = t[k - 1] + frac * (t[k] - t[k - 1])
                break
    return out


@jit
def _last_exit(t: Array, y: Array, center: Array, band: Array) -> Array:  # pragma: no cover
    N, T = y.shape
    out = np.zeros(N)
    for i in range(N):
        c, b = center[i], band[i]
        for k in range(T - 1, -1, -1):
            d0 = abs(y[i, k] - c) - b
            if d0 > 0:
                if k == T - 1:
                    out[i] = np.inf
                else:
                    d1 = abs(y[i, k + 1] - c) - b
                    out[i] = t[k] + d0 / (d0 - d1) * (t[k + 1] - t[k])
                break
    return out


def first_crossing(t: Array, y: Array, level: Array) -> Array:
    """First time each row of ``y`` reaches ``level``, interpolated; inf if never.

    Parameters
    ----------
    t : ndarray (T,)
        Sample times.
    y : ndarray (N, T)
    level : ndarray (N,)

    Returns
    -------
    ndarray (N,)
        ``t[0]`` where a row starts at or above its level.

    Examples
    --------
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> float(first_crossing(t, np.array([[0.0, 1.0, 2.0]]), np.array([1.5]))[0])
    1.5
    """
    out: Array = _first_crossing(t, y, _per_row(y, t, level=level)["level"])
    return out


def last_exit(t: Array, y: Array, center: Array, band: Array) -> Array:
    """Last time ``|y - center|`` leaves ``band``, interpolated, per row.

    Parameters
    ----------
    t : ndarray (T,)
    y : ndarray (N, T)
    center, band : ndarray (N,)

    Returns
    -------
    ndarray (N,)
        0 for a row never outside its band, inf for one still outside at the
        last sample.

    Examples
    --------
    >>> t = np.array([0.0, 1.0, 2.0])
    >>> y = np.array([[2.0, 1.0, 1.0]])
    >>> float(last_exit(t, y, np.array([1.0]), np.array([0.5]))[0])
    0.5
    """
    rows = _per_row(y, t, center=center, band=band)
    out: Array = _last_exit(t, y, rows["center"], rows["band"])
    return out


def _per_row(y: Array, t: Array, **values: Array) -> dict[str, Array]:
    """``values`` as contiguous float rows, one per row of ``y``; the shapes checked (the
    compiled loops do not check their indices)."""
    if y.ndim != 2 or t.shape != (y.shape[1],):
        raise ValueError(f"y has shape {y.shape} and t {t.shape}; expected (N, T) and (T,)")
    out = {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in values.items()}
    for k, v in out.items():
        if v.shape != (y.shape[0],):
            raise ValueError(f"{k} has shape {v.shape}; expected ({y.shape[0]},), one per row")
    return out
