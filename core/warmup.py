"""Compile, or load from numba's disk cache, every compiled loop a GA evaluation runs.

It sits above every package because it touches the compiled loops of
several (:mod:`core.numerics`, :mod:`core.simulation`); the service calls
:func:`warm_up` at start and in each worker.
"""

from __future__ import annotations

import time

import numpy as np

from core.numerics import crossings
from core.numerics.batch_lqr import lqr_batch
from core.numerics.lyapunov import lyapunov_batch
from core.simulation.fused import warm_up_fused

__all__ = ["warm_up"]


def warm_up() -> float:
    """Compile, or load from numba's disk cache, the loops a GA evaluation runs.

    Those are :func:`core.simulation.fused.warm_up_fused`'s, the small-system Lyapunov and
    root-locus LQR loops, and the level crossings of :mod:`core.numerics.crossings`.
    Returns the seconds taken: about half a second from the cache, some 20 s
    of CPU when there is none yet (once per installation). The service calls
    it at start and in each worker.

    Examples
    --------
    >>> warm_up() >= 0.0
    True
    """
    t0 = time.perf_counter()
    warm_up_fused()
    A = np.array([[0.0, 1.0], [-1.0, -1.0]])
    lqr_batch(A, np.array([[0.0], [1.0]]), np.eye(2)[None], np.ones(1))
    lyapunov_batch(A[None], np.eye(2)[None])
    t, one = np.arange(3.0), np.ones(2)
    for y in (np.zeros((2, 3)), np.zeros((2, 2, 3))[:, 0]):  # a block's rows are strided
        crossings.first_crossing(t, y, one)
        crossings.last_exit(t, y, one, one)
    return time.perf_counter() - t0
