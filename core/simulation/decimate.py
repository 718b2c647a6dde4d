"""Fewer samples of a set of time series on one grid, peaks kept (for plots).

A plot of a few thousand pixels cannot show 60 000 samples, but it must
show every peak. :func:`minmax_indices` splits the grid into buckets and
keeps, per bucket and per series, the sample of the minimum and of the
maximum (the M4 / min-max decimation of time-series plotting), plus the
first and the last sample. Every series shares the kept instants, so one
time column still serves them all, and each series' global extremes are
kept exactly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core.base.errors import EngineError

__all__ = ["MIN_POINTS", "minmax_indices"]

#: The fewest points asked for: the first, the last and one bucket of each of
#: a few dozen series fit.
MIN_POINTS = 100


def _kept(series: npt.NDArray[np.float64], buckets: int) -> npt.NDArray[np.intp]:
    """The sorted union of each bucket's argmin and argmax over every series, ends included."""
    n = series.shape[1]
    edges = np.linspace(0, n, buckets + 1).astype(np.intp)
    starts = edges[:-1][np.diff(edges) > 0]
    # reduceat gives each bucket's extreme; the sample index is found by comparison
    keep = [np.array([0, n - 1], dtype=np.intp)]
    lengths = np.diff(np.concatenate([starts, np.array([n], dtype=np.intp)]))
    owner = np.repeat(np.arange(starts.size), lengths)
    for row in series:
        for red in (np.minimum, np.maximum):
            ext = red.reduceat(row, starts)
            hit = np.flatnonzero(row == ext[owner])
            # the first hit of each bucket
            first = hit[np.unique(owner[hit], return_index=True)[1]]
            keep.append(first)
    return np.unique(np.concatenate(keep))


def minmax_indices(series: Sequence[npt.ArrayLike], max_points: int) -> npt.NDArray[np.intp]:
    """The sample indices to keep so that no series loses a bucket's minimum or maximum.

    Parameters
    ----------
    series : sequence of array_like, each shape (T,)
        The series sharing one time grid (non-finite samples are not expected:
        the service rejects them before answering).
    max_points : int
        The most indices to return (at least :data:`MIN_POINTS`).

    Returns
    -------
    ndarray of intp
        Sorted, unique indices into the grid: all of them when ``T <= max_points``;
        otherwise at most ``max_points``, the first and the last included, and per
        bucket and series the first sample of its minimum and of its maximum, with
        as many equal-width buckets as fit (found by bisection on the bucket count).

    Raises
    ------
    EngineError
        ``max_points`` below :data:`MIN_POINTS`, or series of different lengths.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0, 1, 10_001)
    >>> y = np.sin(40 * t) * np.exp(-t)
    >>> i = minmax_indices([y], 400)
    >>> bool(len(i) <= 400 and y[i].max() == y.max() and y[i].min() == y.min())
    True
    """
    if max_points < MIN_POINTS:
        raise EngineError(
            f"max_points must be at least {MIN_POINTS}, got {max_points}", loc=("max_points",)
        )
    rows = [np.asarray(s, dtype=np.float64).ravel() for s in series]
    n = rows[0].size if rows else 0
    if any(r.size != n for r in rows):
        raise EngineError("the series must share one time grid", loc=("max_points",))
    if n <= max_points:
        return np.arange(n, dtype=np.intp)
    stack = np.vstack(rows) if rows else np.empty((0, n))
    # the kept count grows with the bucket count (not strictly): bisect for the most
    # buckets whose union fits; one bucket always fits (2 per series + 2 <= MIN_POINTS
    # for the service's at most 32 outputs and 3 roads)
    lo, hi = 1, max_points // 2
    best = _kept(stack, lo)
    while lo < hi:
        mid = (lo + hi + 1) // 2
        k = _kept(stack, mid)
        if k.size <= max_points:
            lo, best = mid, k
        else:
            hi = mid - 1
    if best.size > max_points:  # more series than MIN_POINTS allows: the ends and a stride
        best = np.unique(np.linspace(0, n - 1, max_points).astype(np.intp))
    return best
