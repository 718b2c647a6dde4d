"""Exact, batched simulation of closed loops on a uniform grid.

The road input is linearly interpolated between samples (first-order hold,
as ``control.forced_response``); on that input the matrix-exponential
discretisation is exact:

    x[k+1] = Ad x[k] + Bd0 w[k] + Bd1 w[k+1].

A batch of systems (a GA population) is one leading array axis. Stretches
where the input is constant (a road step, flat road before and after a bump)
are not stepped sample by sample: with ``g = (Bd0 + Bd1) w`` the states obey
``x[s+m+j] = Ad^m (x[s+j] - x[s]) + x[s+m]``, so a block of ``m`` samples
doubles to ``2m`` with one batched matrix product (``log2`` of the length in
products). Only samples where the input changes are stepped one by one.
"""

from __future__ import annotations

import itertools

import numpy as np
import numpy.typing as npt
from scipy import linalg

from core.errors import ScenarioError, SimulationError

__all__ = ["discretize_foh", "simulate_batch"]

Array = npt.NDArray[np.float64]

#: Constant-input stretches shorter than this are stepped, not doubled.
_MIN_DOUBLING_RUN = 16


def discretize_foh(A: Array, B: Array, dt: float) -> tuple[Array, Array, Array]:
    """First-order-hold discretisation of a batch of systems.

    Parameters
    ----------
    A : ndarray, shape (N, n, n)
    B : ndarray, shape (N, n, m)
    dt : float
        Sample interval [s].

    Returns
    -------
    Ad, Bd0, Bd1 : ndarray
        ``x[k+1] = Ad x[k] + Bd0 w[k] + Bd1 w[k+1]``, exact for an input
        linear between samples.
    """
    N, n, _ = A.shape
    m = B.shape[2]
    M = np.zeros((N, n + 2 * m, n + 2 * m))
    M[:, :n, :n] = A * dt
    M[:, :n, n : n + m] = B * dt
    M[:, n : n + m, n + m :] = np.eye(m)
    E = linalg.expm(M)
    Ad = E[:, :n, :n]
    Bd1 = E[:, :n, n + m :]
    Bd0 = E[:, :n, n : n + m] - Bd1
    return Ad, Bd0, Bd1


def _runs(w: Array) -> list[tuple[int, int, bool]]:
    """Split steps ``k -> k+1`` into runs ``(start, stop, constant_input)``."""
    T = w.shape[0]
    if T < 2:
        return []
    const = np.all(w[1:] == w[:-1], axis=1)
    edges = np.flatnonzero(np.diff(const.astype(np.int8))) + 1
    bounds = np.concatenate([[0], edges, [T - 1]])
    return [(int(a), int(b), bool(const[a])) for a, b in itertools.pairwise(bounds)]


def _double(Ad: Array, g: Array, X: Array, start: int, stop: int) -> None:
    """Fill ``X[:, start+1 : stop+1]`` for constant forcing ``g`` by doubling."""
    x0 = X[:, start]
    total = stop - start + 1  # samples in the block, x0 included
    m = 1
    P = Ad  # Ad^m
    while m < total:
        xm = np.einsum("inj,ij->in", Ad, X[:, start + m - 1]) + g
        take = min(m, total - m)
        blk = X[:, start : start + take] - x0[:, None]
        X[:, start + m : start + m + take] = np.matmul(blk, np.swapaxes(P, 1, 2)) + xm[:, None]
        m += take
        if m < total:
            P = P @ P
    # m doubled exactly when take == m; P then equals Ad^m for the next round


def simulate_batch(
    A: Array,
    B: Array,
    C: Array,
    D: Array,
    w: Array,
    dt: float,
    *,
    x0: Array | None = None,
    max_abs: float = 1e12,
) -> Array:
    """Simulate a batch of LTI systems driven by the same input.

    Parameters
    ----------
    A, B, C, D : ndarray
        Shapes (N, n, n), (N, n, m), (N, p, n), (N, p, m).
    w : ndarray, shape (T, m)
        Input samples on the grid ``t_k = k dt``, linear in between.
    dt : float
        Sample interval [s].
    x0 : ndarray, shape (N, n), optional
        Initial state (default zero).
    max_abs : float
        A state larger than this is reported as a divergence.

    Returns
    -------
    Y : ndarray, shape (N, p, T)

    Raises
    ------
    ScenarioError
        Shapes that do not agree, or a non-finite input.
    SimulationError
        The response diverged (an unstable system over a long horizon).
    """
    if A.ndim != 3 or A.shape[1] != A.shape[2]:
        raise ScenarioError(f"A has shape {A.shape} but should be (N, n, n)")
    N, n, _ = A.shape
    T, m = w.shape
    if B.shape != (N, n, m) or C.shape[0::2] != (N, n) or D.shape != (N, C.shape[1], m):
        raise ScenarioError(
            f"shapes disagree: A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}, w {w.shape}"
        )
    if not np.all(np.isfinite(w)):
        raise ScenarioError("the road input has non-finite samples")
    Ad, Bd0, Bd1 = discretize_foh(A, B, dt)
    X = np.zeros((N, T, n))
    if x0 is not None:
        X[:, 0] = x0
    for start, stop, constant in _runs(w):
        if constant and stop - start >= _MIN_DOUBLING_RUN:
            if not np.any(X[:, start]) and not np.any(w[start]):
                continue  # at rest with no input: stays exactly zero
            g = np.einsum("inm,m->in", Bd0 + Bd1, w[start])
            _double(Ad, g, X, start, stop)
        else:
            F = np.einsum("inm,km->kin", Bd0, w[start:stop]) + np.einsum(
                "inm,km->kin", Bd1, w[start + 1 : stop + 1]
            )
            x = X[:, start]
            for j in range(stop - start):
                x = np.einsum("inj,ij->in", Ad, x) + F[j]
                X[:, start + j + 1] = x
    if not np.all(np.isfinite(X)) or np.max(np.abs(X)) > max_abs:
        raise SimulationError(
            f"the response diverged (|x| > {max_abs:g}): the closed loop is unstable"
        )
    Y: Array = np.einsum("ipn,ikn->ipk", C, X) + np.einsum("ipm,km->ipk", D, w)
    return Y
