"""Modes of a vehicle model: how well the actuator reaches each, and moving only some.

For ``A = V diag(l) W`` (right eigenvectors ``V``, left ``W = V^-1``) the
actuator drives mode ``j`` through ``b_j = W_j B_u``; its modal
controllability (:attr:`core.models.model.Mode.controllability`) is the cosine of
the angle between the left eigenvector and the actuator column in
energy-scaled coordinates. A mode near 0 needs a gain of order
``|shift| / |b_j|`` to move.

The modes, their controllability and their share of the body response are
:func:`core.models.model.modes`'s. **Modal placement** moves only the chosen
modes: with ``K = Re(f W_S)``, ``W_S`` the left eigenvectors of the chosen
set ``S`` (closed under conjugation), every other mode's right eigenvector
``v`` has ``W_S v = 0``, so
``(A - B_u K) v = l v``: the poles not asked to move stay exactly where they
are (to the rounding of the eigenvectors). On the diagonal subsystem the
single-input placement has a closed form,
``f_j = prod_i (l_j - m_i) / (b_j prod_(i != j) (l_j - l_i))``
(Ackermann's formula in modal coordinates).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core.base.errors import PolePlacementError, UncontrollableError
from core.models.model import StateSpaceModel, modes

__all__ = [
    "MIN_MODAL_CONTROLLABILITY",
    "ModalPlacer",
    "default_modes",
    "modal_place",
]

CArray = npt.NDArray[np.complex128]
Array = npt.NDArray[np.float64]

#: Below this modal controllability a mode counts as out of the actuator's reach: moving it
#: would take a gain some 1e4 times the one a well-reached mode needs for the same shift.
MIN_MODAL_CONTROLLABILITY = 1e-6


def _eig(model: StateSpaceModel) -> tuple[CArray, CArray, CArray]:
    lam, V = np.linalg.eig(model.A)
    W = np.linalg.inv(V)
    return lam, V, W


def default_modes(model: StateSpaceModel) -> list[complex]:
    """The mode the FSFB search moves by default, as its poles (a pair, or one real pole).

    The mode that dominates the body position's step response among those the
    actuator reaches: the largest ``body_participation x controllability``
    (a mode the actuator barely reaches, like the half-car's 2.03 Hz pitch
    mode at ~3e-5, would need an enormous gain to move).
    """
    ms = [m for m in modes(model) if m.controllability >= MIN_MODAL_CONTROLLABILITY]
    if not ms:
        raise UncontrollableError("no mode of the model is reachable from the actuator")
    best = max(ms, key=lambda m: m.body_participation * m.controllability)
    return [best.pole, best.pole.conjugate()] if best.pole.imag != 0 else [best.pole]


def _match(lam: CArray, wanted: Sequence[complex]) -> list[int]:
    """Indices of the open-loop poles ``wanted`` names (each within 1e-6 relative)."""
    idx: list[int] = []
    for z in wanted:
        d = np.abs(lam - z)
        j = int(np.argmin(d))
        if d[j] > 1e-6 * max(abs(z), 1.0) or j in idx:
            raise PolePlacementError(
                f"modes: {complex(z):.6g} is not an open-loop pole of the model "
                f"(nearest {complex(lam[j]):.6g})"
            )
        idx.append(j)
    return idx


def _check_targets(tgt: CArray) -> None:
    """Targets closed under conjugation, in the open left half-plane, each once (per row)."""
    for row in np.atleast_2d(tgt):
        scale = max(1.0, float(np.max(np.abs(row))))
        for z in row:
            if z.imag != 0 and not np.any(np.abs(row - np.conj(z)) <= 1e-9 * scale):
                raise PolePlacementError(f"poles: {complex(z):.6g} has no complex conjugate")
            if int(np.sum(np.abs(row - z) <= 1e-12 * scale)) > 1:
                raise PolePlacementError(
                    f"poles: {complex(z):.6g} is repeated; with one actuator each pole can be "
                    "placed once"
                )
        if np.any(row.real >= 0):
            raise PolePlacementError("poles: every target needs Re < 0")


class ModalPlacer:
    """Modal placement on one model, its eigen-decomposition computed once.

    ``gains(move, targets)`` places a whole batch of target sets at once
    (the FSFB search evaluates hundreds).
    """

    def __init__(self, model: StateSpaceModel) -> None:
        self.model = model
        self.lam, _, self.W = _eig(model)
        self.b = self.W @ model.B_u[:, 0]
        self.modes = modes(model)

    def _indices(self, move: Sequence[complex]) -> list[int]:
        mv = np.asarray(move, dtype=complex)
        scale = max(1.0, float(np.max(np.abs(mv)))) if mv.size else 1.0
        for z in mv:
            if z.imag != 0 and not np.any(np.abs(mv - np.conj(z)) <= 1e-9 * scale):
                raise PolePlacementError(f"modes: {complex(z):.6g} has no complex conjugate")
        S = _match(self.lam, move)
        for j in S:
            z = complex(self.lam[j])
            mode = min(self.modes, key=lambda m: abs(m.pole - complex(z.real, abs(z.imag))))
            if mode.controllability < MIN_MODAL_CONTROLLABILITY:
                raise UncontrollableError(
                    f"modes: the mode at {z:.6g} ({mode.frequency_hz:.3g} Hz) is out of the "
                    f"actuator's reach (modal controllability {mode.controllability:.2e} < "
                    f"{MIN_MODAL_CONTROLLABILITY:.0e}); choose another mode"
                )
        return S

    def gains(self, move: Sequence[complex], targets: npt.ArrayLike) -> Array:
        """Gains (N, 1, n) moving ``move`` to each row of ``targets`` (N, len(move))."""
        S = self._indices(move)
        tgt = np.atleast_2d(np.asarray(targets, dtype=complex))
        if tgt.shape[1] != len(S):
            raise PolePlacementError(f"modes: {len(S)} poles to move but {tgt.shape[1]} targets")
        _check_targets(tgt)
        ls, b, WS = self.lam[S], self.b[S], self.W[S]
        f = np.empty(tgt.shape, dtype=complex)
        for a, lj in enumerate(ls):
            others = np.delete(ls, a)
            f[:, a] = np.prod(lj - tgt, axis=1) / (b[a] * np.prod(lj - others))
        K = f @ WS  # (N, n)
        big = np.maximum(1.0, np.max(np.abs(K.real), axis=1))
        if np.any(np.max(np.abs(K.imag), axis=1) > 1e-8 * big):
            raise PolePlacementError("modes and poles must each be closed under conjugation")
        return np.asarray(K.real, dtype=float)[:, None, :]


def modal_place(
    model: StateSpaceModel, move: Sequence[complex], to: Sequence[complex]
) -> npt.NDArray[np.float64]:
    """The gain ``K`` (1, n) moving the open-loop poles ``move`` to ``to``; the rest stay.

    Parameters
    ----------
    model : StateSpaceModel
    move : sequence of complex
        Open-loop poles to move, closed under conjugation.
    to : sequence of complex
        Their new places, as many, closed under conjugation, Re < 0.

    Raises
    ------
    PolePlacementError
        Sizes differ, a set is not closed under conjugation, or a pole is
        repeated.
    UncontrollableError
        A mode to move is out of the actuator's reach.

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> body = default_modes(m)
    >>> K = modal_place(m, body, [-2.5 + 3j, -2.5 - 3j])
    >>> p = np.linalg.eigvals(m.A - m.B_u @ K)
    >>> bool(np.min(np.abs(p - (-2.5 + 3j))) < 1e-8)
    True
    """
    if len(move) != len(to):
        raise PolePlacementError(f"modes: {len(move)} poles to move but {len(to)} targets")
    out: Array = ModalPlacer(model).gains(move, [list(to)])[0]
    return out
