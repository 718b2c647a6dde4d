"""A discrete controller run on a measurement sequence, compiled, in the exported C's order.

:meth:`core.output_feedback.discrete.SampledLaw.run` sums left to right in plain floats, in
the order of the C code of :mod:`core.exports.c`, so that the two agree to
rounding; it is a Python loop (about 0.6 s for the half-car's 12 000 samples
of a 60 s road). :func:`run_law` is the same loop compiled by numba, without
fast-math (no reassociation, no fused multiply-add contraction), so its
result is bit for bit that of ``SampledLaw.run`` (tested) and therefore of
the C code. Linear: no saturation (the service's simulations are linear).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from core.base.jit import jit
from core.output_feedback.discrete import SampledLaw

__all__ = ["run_law"]

Array = npt.NDArray[np.float64]


def _run(Ac: Array, Bc: Array, cc: Array, dc: Array, Y: Array) -> Array:  # pragma: no cover
    # numba-compiled (coverage does not see inside); the order of SampledLaw.run
    nc = Ac.shape[0]
    K, p = Y.shape
    xi = np.zeros(nc)
    xn = np.zeros(nc)
    out = np.empty(K)
    for k in range(K):
        u = 0.0
        for i in range(nc):
            u += cc[i] * xi[i]
        uy = 0.0
        for j in range(p):
            uy += dc[j] * Y[k, j]
        u += uy
        for i in range(nc):
            acc = 0.0
            for j in range(nc):
                acc += Ac[i, j] * xi[j]
            acc_y = 0.0
            for j in range(p):
                acc_y += Bc[i, j] * Y[k, j]
            xn[i] = acc + acc_y
        for i in range(nc):
            xi[i] = xn[i]
        out[k] = u
    return out


_compiled: Any = None


def run_law(law: SampledLaw, Y: npt.ArrayLike) -> Array:
    """``u[k]`` of ``law`` on the measurements ``Y`` (K, p) from rest, unsaturated.

    Equal bit for bit to ``law.run(Y)`` (:meth:`core.output_feedback.discrete.SampledLaw.run`).

    Examples
    --------
    >>> import numpy as np
    >>> law = SampledLaw(np.array([[0.5]]), np.array([[1.0]]), np.array([[2.0]]),
    ...                  np.array([[0.0]]), np.zeros((1, 1)), 0.01, 1)
    >>> run_law(law, np.ones((3, 1))).tolist()
    [0.0, 2.0, 3.0]
    """
    global _compiled
    if _compiled is None:
        _compiled = jit(_run)
    Ya = np.ascontiguousarray(np.atleast_2d(np.asarray(Y, dtype=float)))
    out: Array = _compiled(
        np.ascontiguousarray(law.Ac, dtype=float),
        np.ascontiguousarray(law.Bc, dtype=float),
        np.ascontiguousarray(law.Cc[0], dtype=float),
        np.ascontiguousarray(law.Dc[0], dtype=float),
        Ya,
    )
    return out
