"""When a set of poles is stable: the one test, with its margin."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["STABILITY_MARGIN", "is_stable"]


#: A pole is stable when its real part is below ``-STABILITY_MARGIN |pole|`` (and below
#: ``-STABILITY_MARGIN`` for poles near 0): an undamped mode (damping ratio < 1e-8) is not
#: stable, whatever the rounding of its real part.
STABILITY_MARGIN = 1e-8


def is_stable(poles: npt.ArrayLike, axis: int = -1) -> npt.NDArray[np.bool_]:
    """Whether every pole along ``axis`` lies in the open left half-plane, by a margin.

    Examples
    --------
    >>> bool(is_stable([-1 + 2j, -1 - 2j])), bool(is_stable([1e-17 + 3j, 1e-17 - 3j]))
    (True, False)
    """
    p = np.asarray(poles, dtype=complex)
    bound = -STABILITY_MARGIN * np.maximum(np.abs(p), 1.0)
    out: npt.NDArray[np.bool_] = np.all(np.isfinite(p) & (p.real < bound), axis=axis)
    return out
