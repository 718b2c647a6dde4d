"""The loop algebra: a state-feedback gain, its closed loop, and when a loop is stable.

Convention (MATLAB's): the control law is ``u = -K x`` on the *physical*
state ``x`` of :class:`core.models.model.StateSpaceModel`. The paper writes
``u = K x`` with ``K = -R^-1 B' P`` (eq. 9): the same law with the sign folded
into ``K``.

This module is the one place where ``A - B K`` is formed (:func:`close_loops`)
on a model; stability is decided by :func:`core.numerics.stability.is_stable`, with
its margin.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import numpy as np
import numpy.typing as npt

from core.base.errors import GainError
from core.models.model import StateSpaceModel
from core.numerics.stability import is_stable

__all__ = [
    "MAX_CLOSED_LOOP_CONDITION",
    "ClosedLoop",
    "ControllerKind",
    "StateFeedback",
    "check_gain",
    "close_loops",
    "closed_loop",
    "closed_loop_matrix",
    "loop_zeros",
    "sorted_poles",
    "stack_closed_loops",
    "transmission_zeros",
]

Array = npt.NDArray[np.float64]
ControllerKind = Literal["passive", "fsfb", "lqr", "ga_lqr"]

#: An explicit gain whose closed loop is worse conditioned than this is refused as singular.
MAX_CLOSED_LOOP_CONDITION = 1e13


@dataclass(frozen=True, eq=False)
class StateFeedback:
    """A full-state feedback ``u = -K x`` and how it was obtained.

    Attributes
    ----------
    kind : {"passive", "fsfb", "lqr", "ga_lqr"}
    K : ndarray, shape (1, n)
        Gain on the physical state [N per state unit].
    closed_loop_poles : ndarray of complex
        Eigenvalues of ``A - B_u K``, sorted by real part (slowest first).
    requested_poles : ndarray of complex or None
        For FSFB, the poles that were asked for.
    Q, R : ndarray or None
        For LQR, the design weights.
    P : ndarray or None
        For LQR, the stabilising solution of the Riccati equation (10).
    riccati_residual : float or None
        For LQR, ``|A'P + PA - P B R^-1 B' P + Q| / (|A'P| + |Q|)`` (2-norms).
    notes : list of str
        Diagnostics for the user (for example which poles were kept).
    """

    kind: ControllerKind
    K: Array
    closed_loop_poles: npt.NDArray[np.complex128]
    requested_poles: npt.NDArray[np.complex128] | None = None
    Q: Array | None = None
    R: Array | None = None
    P: Array | None = None
    riccati_residual: float | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def stable(self) -> bool:
        """All closed-loop poles in the open left half-plane."""
        return bool(is_stable(self.closed_loop_poles))

    def to_json(self) -> dict[str, Any]:
        """Kind, gain, poles and diagnostics as plain JSON types."""

        def cplx(z: complex) -> list[float]:
            return [float(z.real), float(z.imag)]

        return {
            "kind": self.kind,
            "K": [float(k) for k in self.K[0]],
            "closed_loop_poles": [cplx(p) for p in self.closed_loop_poles],
            "requested_poles": None
            if self.requested_poles is None
            else [cplx(p) for p in self.requested_poles],
            "stable": self.stable,
            "notes": list(self.notes),
            "sign_convention": "u = -K x on the physical state",
        }


def sorted_poles(p: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    """Poles sorted by real part, slowest first (then by imaginary part)."""
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, -p.real))]


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """Closed loop(s) of a model and a gain, in the shifted state ``x~``.

    ``x~' = A x~ + B w`` and ``y = C x~ + D w`` with ``w`` the road inputs;
    the outputs are those of the model (the actuator force included). The
    arrays have a leading batch axis when the loop was closed on a batch.
    """

    A: Array
    B: Array
    C: Array
    D: Array

    @property
    def size(self) -> int:
        """Number of loops (1 for an unbatched loop)."""
        return 1 if self.A.ndim == 2 else int(self.A.shape[0])


class _Plant(Protocol):
    @property
    def A(self) -> Array: ...
    @property
    def B_u(self) -> Array: ...
    @property
    def B_w(self) -> Array: ...
    @property
    def B_wd(self) -> Array: ...
    @property
    def C(self) -> Array: ...
    @property
    def D_u(self) -> Array: ...
    @property
    def D_w(self) -> Array: ...


def close_loops(plant: _Plant, K: npt.ArrayLike) -> ClosedLoop:
    """Close ``u = -K x`` around a plant or a batch of plants (physical state ``x = x~ + B_wd w``).

    The one place where a loop is closed. Shapes broadcast over a leading
    batch axis: a model (2-D matrices) with ``K`` of shape (1, n) gives one
    loop; with ``K`` (N, 1, n), or a :class:`core.models.model.PlantBatch` (3-D
    matrices) with ``K`` (1, n) or (N, 1, n), a batch of ``N`` loops.

    Returns
    -------
    ClosedLoop
        ``A = A - B_u K``, ``B = B_w~ - B_u K B_wd``, ``C = C - D_u K``,
        ``D = D_w~ - D_u K B_wd`` with ``B_w~ = B_w + A B_wd`` and
        ``D_w~ = D_w + C B_wd``.
    """
    Ka = np.asarray(K, dtype=float)
    KE = Ka @ plant.B_wd
    return ClosedLoop(
        A=closed_loop_matrix(plant, Ka),
        B=plant.B_w + plant.A @ plant.B_wd - plant.B_u @ KE,
        C=plant.C - plant.D_u @ Ka,
        D=plant.D_w + plant.C @ plant.B_wd - plant.D_u @ KE,
    )


def closed_loop_matrix(plant: _Plant, K: npt.ArrayLike) -> Array:
    """The state matrix ``A - B_u K`` of ``u = -K x`` on the physical state (batches broadcast).

    The closed loop's poles are its eigenvalues; :func:`close_loops` uses it
    for the whole loop.

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> bool(np.array_equal(closed_loop_matrix(m, np.zeros((1, 4))), m.A))
    True
    """
    out: Array = plant.A - plant.B_u @ np.asarray(K, dtype=float)
    return out


def check_gain(model: StateSpaceModel, K: npt.ArrayLike | StateFeedback) -> Array:
    """A gain as a checked (1, n) array: the one check of a gain's shape and values.

    Raises
    ------
    GainError
        A shape other than (1, n) (or n values), or a non-finite entry.

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> check_gain(quarter_car(PAPER_QUARTER_CAR), [0, 0, 0, 0]).shape
    (1, 4)
    """
    raw = K.K if isinstance(K, StateFeedback) else K
    Ka = np.asarray(raw, dtype=float)
    n = model.n_states
    if Ka.ndim == 1 and Ka.size == n:
        Ka = Ka[None]
    if Ka.shape != (1, n):
        raise GainError(
            f"K has shape {Ka.shape} but the {model.name} needs (1, {n}): one gain per state"
        )
    if not np.all(np.isfinite(Ka)):
        raise GainError("K must be finite")
    return Ka


def closed_loop(model: StateSpaceModel, K: npt.ArrayLike | StateFeedback) -> ClosedLoop:
    """Close ``u = -K x`` around ``model``: one loop (2-D matrices).

    Raises
    ------
    GainError
        A gain of the wrong shape or not finite.
    """
    return close_loops(model, check_gain(model, K))


def stack_closed_loops(
    model: StateSpaceModel, gains: Sequence[npt.ArrayLike] | Array
) -> ClosedLoop:
    """Closed loops of many gains at once: arrays with a leading batch axis.

    ``gains`` has shape (N, 1, n) or (N, n).
    """
    Kb = np.asarray(gains, dtype=float).reshape(-1, 1, model.n_states)
    return close_loops(model, Kb)


def transmission_zeros(
    A: npt.ArrayLike, b: npt.ArrayLike, c: npt.ArrayLike, d: float
) -> npt.NDArray[np.complex128]:
    """Zeros of the single-input single-output system ``(A, b, c, d)``.

    The finite generalised eigenvalues of the Rosenbrock pencil
    ``[[A, b], [c, d]] - s [[I, 0], [0, 0]]``, sorted by real part (slowest
    first); the infinite ones (and the numerically huge ones, beyond 1e8
    times the largest pole) are dropped.

    Examples
    --------
    >>> z = transmission_zeros([[0.0, 1.0], [-2.0, -3.0]], [0.0, 1.0], [3.0, 1.0], 0.0)
    >>> [complex(round(x.real, 9), round(x.imag, 9)) for x in z]
    [(-3+0j)]
    """
    import scipy.linalg

    Aa = np.asarray(A, dtype=float)
    n = Aa.shape[0]
    top = np.hstack([Aa, np.asarray(b, dtype=float).reshape(n, 1)])
    bottom = np.hstack([np.asarray(c, dtype=float).reshape(1, n), [[float(d)]]])
    M = np.vstack([top, bottom])
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = scipy.linalg.eigvals(M, N)
    scale = max(1.0, float(np.max(np.abs(np.linalg.eigvals(Aa))))) if n else 1.0
    z = z[np.isfinite(z) & (np.abs(z) < 1e8 * scale)]
    return sorted_poles(z)


def loop_zeros(
    model: StateSpaceModel, K: npt.ArrayLike | StateFeedback | None = None, road: int = 0
) -> dict[str, npt.NDArray[np.complex128]]:
    """Zeros of road ``road`` -> each output, open loop (``K`` None) or closed by ``u = -K x``.

    The road input is the shifted one of :func:`close_loops` (the tyre
    damper's road velocity folded in), so these are the zeros of the transfer
    functions the simulations and the frequency responses show.

    Raises
    ------
    GainError
        A gain of the wrong shape or not finite.
    """
    Ka = np.zeros((1, model.n_states)) if K is None else check_gain(model, K)
    cl = close_loops(model, Ka)
    return {
        name: transmission_zeros(cl.A, cl.B[:, road], cl.C[i], float(cl.D[i, road]))
        for i, name in enumerate(model.output_names)
    }
