"""The integral ``int_0^dt e^(F's) Q e^(Fs) ds`` of a sampled quadratic cost or noise.

Van Loan's block exponential ``expm([[-F', Q], [0, F]] t)`` gives it as
``E22' E12``, but ``E12`` grows like ``e^(|lambda| t)`` for the stable modes
of ``F``: on a stiff model (a 6 kg axle on a 1.7e7 N s/m damper, |lambda| ~
1e6 1/s) at a 5 ms sample period that is ``e^5000``, an overflow, and the
weights came out NaN. Here Van Loan's form is used only over ``dt / 2^k``
with ``||F|| dt / 2^k <= 1/2``, and the period is rebuilt by doubling,

    W(2t) = W(t) + e^(F't) W(t) e^(Ft),   e^(F 2t) = e^(Ft) e^(Ft),

in which the stable modes decay instead of growing: the same integral
(exact identities; rounding grows with ``k``, about 13 doublings for that
stiff model), with no overflow.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy import linalg

__all__ = ["sampled_gramian"]

Array = npt.NDArray[np.float64]


def sampled_gramian(F: Array, Q: Array, dt: float) -> tuple[Array, Array]:
    """``(e^(F dt), int_0^dt e^(F's) Q e^(Fs) ds)``, without overflow on stiff ``F``.

    Parameters
    ----------
    F : ndarray, shape (k, k)
    Q : ndarray, shape (k, k)
        Symmetric.
    dt : float
        The period [s], > 0.

    Returns
    -------
    E : ndarray
        ``e^(F dt)``.
    W : ndarray
        The integral, exactly symmetric.

    Examples
    --------
    >>> import numpy as np
    >>> E, W = sampled_gramian(np.array([[-2.0]]), np.array([[1.0]]), 1.0)
    >>> bool(np.isclose(W[0, 0], (1 - np.exp(-4.0)) / 4))  # int_0^1 e^(-4s) ds
    True
    >>> E, W = sampled_gramian(np.array([[-1e6]]), np.array([[1.0]]), 5e-3)
    >>> bool(np.isclose(W[0, 0], 5e-7))  # 1 / (2e6): no overflow
    True
    """
    k = F.shape[0]
    norm = float(np.max(np.abs(F).sum(axis=0))) * dt if F.size else 0.0
    halvings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    h = dt / 2.0**halvings
    M = np.zeros((2 * k, 2 * k))
    M[:k, :k] = -F.T
    M[:k, k:] = Q
    M[k:, k:] = F
    X = linalg.expm(M * h)
    E = X[k:, k:]
    W = E.T @ X[:k, k:]
    W = 0.5 * (W + W.T)
    for _ in range(halvings):
        W = W + E.T @ W @ E
        W = 0.5 * (W + W.T)
        E = E @ E
    return E, W
