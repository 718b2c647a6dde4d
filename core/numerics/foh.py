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

from core.base.errors import ScenarioError, SimulationError

__all__ = ["discretize_foh", "foh_trajectories"]

Array = npt.NDArray[np.float64]

#: Entries of Ad^m below this are set to zero (they are below any output's resolution).
_TINY = 1e-250

#: Block length of the blocked constant-input solution.
_BLOCK = 64

#: Constant-input stretches shorter than this are stepped, not blocked.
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


def _constant_run(
    Ad: Array, g: Array, C: Array, dw: Array, e0: Array, L: int
) -> tuple[Array, Array]:
    """Outputs of ``L`` steps of ``x[k+1] = Ad x[k] + g`` from ``e0``, written to ``out``.

    With ``e_j`` the state ``j`` steps in, ``e_{kB+j} = Ad^(kB) (e_j - e_0) + e_(kB)``:
    the first block of ``B`` states is built by the same doubling (``log2 B``
    products instead of ``B`` steps), the block starts ``e_(kB)``
    follow from ``e_(k+1)B = Ad^B (e_(kB) - e_0) + e_B``, and every output
    sample is then one entry of a single batched product
    ``[C Ad^(kB), C e_(kB) + D w] @ [e_j - e_0; 1]``. No state trajectory is
    stored; the product writes each output sample once.

    Parameters
    ----------
    Ad : (N, n, n); g : (N, n) forcing; C : (N, p, n); dw : (N, p) the
    constant ``D w``; e0 : (N, n); L : number of steps.

    Returns
    -------
    Y : ndarray, shape (N, p, L + 1)
        The outputs (a view into a block-padded array).
    x : ndarray, shape (N, n)
        The state after the ``L`` steps.
    """
    N, n, _ = Ad.shape
    p = C.shape[1]
    B = min(_BLOCK, L + 1)
    K = -(-(L + 1) // B)
    E = np.empty((N, n, B))
    E[:, :, 0] = e0
    # the first block by doubling as well: with e_0 .. e_(m-1) known,
    # e_(m+j) = Ad^m (e_j - e_0) + e_m, one batched product per doubling
    m, Pm = 1, Ad
    while m < B:
        em = (Ad @ E[:, :, m - 1 : m])[..., 0] + g
        take = min(m, B - m)
        E[:, :, m : m + take] = Pm @ (E[:, :, :take] - e0[..., None]) + em[..., None]
        m += take
        if m < B:
            Pm = Pm @ Pm
            Pm[np.abs(Pm) < _TINY] = 0.0
    x = E[:, :, B - 1 :]
    AdB = np.linalg.matrix_power(Ad, B)
    eB = (Ad @ x)[..., 0] + g
    # C Ad^(kB) and Ad^(kB) d_1 for every block k, by doubling both sequences:
    # S[m:2m] = S[0:m] Ad^(mB); the powers themselves are never stored.
    CP = np.empty((N, K, p, n))
    CP[:, 0] = C
    d1 = eB - e0
    V = np.empty((N, K, n))  # V[k] = Ad^(kB) d_1
    V[:, 0] = d1
    m, Qm = 1, AdB
    while m < K:
        take = min(m, K - m)
        CP[:, m : m + take] = CP[:, :take] @ Qm[:, None]
        V[:, m : m + take] = V[:, :take] @ np.swapaxes(Qm, 1, 2)
        m += take
        if m < K:
            Qm = Qm @ Qm
            # powers of a stable Ad decay towards underflow; denormal numbers
            # would slow every later product by orders of magnitude
            Qm[np.abs(Qm) < _TINY] = 0.0
    # block starts: d_k = e_(kB) - e_0 obeys d_(k+1) = Ad^B d_k + d_1, d_0 = 0,
    # so d_k = sum_(i<k) V[i] (an exclusive cumulative sum)
    starts = e0[:, None, :] + np.cumsum(V, axis=1) - V
    M = np.empty((N, p, K, n + 1))
    M[..., :n] = np.swapaxes(CP, 1, 2)
    M[..., n] = np.swapaxes(starts @ np.swapaxes(C, 1, 2), 1, 2) + dw[..., None]
    Eaug = np.empty((N, n + 1, B))
    Eaug[:, :n] = E - e0[..., None]
    Eaug[:, n] = 1.0
    Yb = (M.reshape(N, p * K, n + 1) @ Eaug).reshape(N, p, K * B)
    kk, jj = divmod(L, B)
    Pk = np.linalg.matrix_power(AdB, kk)
    x_end = (Pk @ (E[:, :, jj] - e0)[..., None])[..., 0] + starts[:, kk]
    return Yb[:, :, : L + 1], x_end


def foh_trajectories(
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
    p = C.shape[1]
    x = np.zeros((N, n)) if x0 is None else np.array(x0, dtype=float).reshape(N, n)
    runs = _runs(w)
    if len(runs) == 1 and runs[0][2] and T - 1 >= _MIN_DOUBLING_RUN:
        # one constant input over the whole grid (a road step): no copy at all
        Y, x = _constant_run(Ad, (Bd0 + Bd1) @ w[0], C, D @ w[0], x, T - 1)
        _check_final(x, max_abs)
        return Y
    Y = np.empty((N, p, T))
    Y[:, :, 0] = (C @ x[..., None])[..., 0] + D @ w[0]
    if T == 1:
        return Y
    for start, stop, constant in runs:
        L = stop - start
        if constant and L >= _MIN_DOUBLING_RUN:
            if not np.any(x) and not np.any(w[start]):
                Y[:, :, start + 1 : stop + 1] = 0.0  # at rest with no input: stays zero
                continue
            g = (Bd0 + Bd1) @ w[start]
            Y[:, :, start : stop + 1], x = _constant_run(Ad, g, C, D @ w[start], x, L)
        else:
            # forcing of each step, (L, N, n, 1) so that F[j] adds without a copy
            F = np.ascontiguousarray(
                np.moveaxis(Bd0 @ w[start:stop].T + Bd1 @ w[start + 1 : stop + 1].T, 2, 0)
            )[..., None]
            Xs = np.empty((L, N, n, 1))
            xc = x[..., None]
            for j in range(L):
                xc = Ad @ xc + F[j]
                Xs[j] = xc
            x = xc[..., 0]
            Xs = np.moveaxis(Xs[..., 0], 0, 2)
            Y[:, :, start + 1 : stop + 1] = C @ Xs + D @ w[start + 1 : stop + 1].T
    _check_final(x, max_abs)
    return Y


def _check_final(x: Array, max_abs: float) -> None:
    """A divergence (or a NaN) shows in the final state."""
    peak = float(np.max(np.abs(x))) if x.size else 0.0
    if not peak <= max_abs:  # also catches NaN
        raise SimulationError(
            f"the response diverged (|x| > {max_abs:g}): the closed loop is unstable"
        )
