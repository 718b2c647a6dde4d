"""Statistics of sampled signals on a uniform grid."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["rms"]

Array = npt.NDArray[np.float64]


def rms(y: Array, dt: float) -> Array:
    """Root mean square over the grid (trapezoidal rule) along the last axis."""
    duration = dt * (y.shape[-1] - 1)
    out: Array = np.sqrt(np.trapezoid(y**2, dx=dt, axis=-1) / duration)
    return out
