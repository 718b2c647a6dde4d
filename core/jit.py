"""numba as the engine uses it: compiled on first call, cached on disk, warmed up at start.

The compiled loops of :mod:`core.fused` (simulate and accumulate),
:mod:`core.small_lyapunov` and :mod:`core.root_locus_lqr` (the GA's small
Lyapunov and Riccati solves), :mod:`core.crossings` (step and lift-off
times) and :mod:`core.sampled_run` use these
decorators. numba caches the machine code next to the source, else in the
user's cache directory (``NUMBA_CACHE_DIR`` overrides both); with neither
writable it refuses ``cache=True``, and the loops are then compiled in each
process. :func:`warm_up` compiles (or loads) the GA's loops ahead of the
first request.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numba

__all__ = ["jit", "jit_inline", "warm_up"]


def jit(f: Callable[..., Any]) -> Any:
    """Compile ``f`` with numba (numpy's error model), cached on disk where numba can.

    Examples
    --------
    >>> jit(lambda x: 2.0 * x)(1.5)
    3.0
    """
    try:
        return numba.njit(cache=True, error_model="numpy")(f)
    except RuntimeError:  # pragma: no cover - no writable cache location
        return numba.njit(cache=False, error_model="numpy")(f)


def jit_inline(f: Callable[..., Any]) -> Any:
    """:func:`jit`, inlined where a compiled caller calls it (numba IR)."""
    try:
        return numba.njit(cache=True, error_model="numpy", inline="always")(f)
    except RuntimeError:  # pragma: no cover - no writable cache location
        return numba.njit(cache=False, error_model="numpy", inline="always")(f)


def warm_up() -> float:
    """Compile, or load from numba's disk cache, the loops a GA evaluation runs.

    Those are :func:`core.fused.warm_up`'s, the small-system Lyapunov and
    root-locus LQR loops, and the level crossings of :mod:`core.crossings`.
    Returns the seconds taken: about half a second from the cache, some 20 s
    of CPU when there is none yet (once per installation). The service calls
    it at start and in each worker.

    Examples
    --------
    >>> warm_up() >= 0.0
    True
    """
    import numpy as np

    from core import crossings, fused
    from core.batch_lqr import lqr_batch
    from core.metrics import lyapunov_batch

    t0 = time.perf_counter()
    fused.warm_up()
    A = np.array([[0.0, 1.0], [-1.0, -1.0]])
    lqr_batch(A, np.array([[0.0], [1.0]]), np.eye(2)[None], np.ones(1))
    lyapunov_batch(A[None], np.eye(2)[None])
    t, one = np.arange(3.0), np.ones(2)
    for y in (np.zeros((2, 3)), np.zeros((2, 2, 3))[:, 0]):  # a block's rows are strided
        crossings.first_crossing(t, y, one)
        crossings.last_exit(t, y, one, one)
    return time.perf_counter() - t0
