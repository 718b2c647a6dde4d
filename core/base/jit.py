"""numba as the engine uses it: compiled on first call, cached on disk, warmed up at start.

The compiled loops of :mod:`core.simulation.fused` (simulate and accumulate),
:mod:`core.numerics.small_lyapunov` and :mod:`core.numerics.root_locus_lqr` (the GA's small
Lyapunov and Riccati solves), :mod:`core.numerics.crossings` (step and lift-off
times) and :mod:`core.output_feedback.sampled_run` use these
decorators. numba caches the machine code next to the source, else in the
user's cache directory (``NUMBA_CACHE_DIR`` overrides both); with neither
writable it refuses ``cache=True``, and the loops are then compiled in each
process. :func:`core.warmup.warm_up` compiles (or loads) the GA's loops ahead of the
first request.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba

__all__ = ["jit", "jit_inline"]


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
