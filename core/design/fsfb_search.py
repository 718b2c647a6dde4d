"""FSFB from specs: closed-loop poles that meet the specs on the simulated response.

Two methods (``FSFBSpec.method``):

``"formula"``
    The paper's: the dominant pair from the second-order formulas,
    eqs. (7)-(8) as printed (``zeta`` from Mp, ``zeta wn = 4 / Ts``), placed
    on the chosen mode; every other pole stays. Its prediction ignores the
    zeros of the road path and the steady-state error of absolute-position
    feedback, so the response can miss the specs it was made from.
``"meet_specs"`` (default)
    A search over the chosen modes' new locations, judged on the simulated
    1 m step itself (:func:`core.design.spec_check.check_specs`): Mp and Ts relative
    to the step, the steady-state error and the peak force against
    ``max_force_n``. Candidates are placed by modal placement
    (:func:`core.design.modal.modal_place`: the poles not moved stay exactly) and
    evaluated in batches by the kernel. The search:

    1. a grid over each moved pair's decay rate ``sigma`` (0.25x to 6x the
       ``4 / Ts`` of the spec) and damping ratio (0.15 to 0.98);
    2. two refinements, each a finer grid around the best point;
    3. if the specs are still not met and another mode is reachable, the
       next mode (by body participation / decay rate: the one that keeps the
       body from settling) is added to the
       moved set and the search repeats for it with the first pair fixed;
       it is kept only if it brings the design closer to the specs.

    The objective is the summed excess of the normalised margins
    ``value / limit - 1`` over the four specs (0: all met), then the worst
    margin: among designs that meet the specs the one with the most slack on
    its tightest spec. The result is the best design found: it meets the
    specs, or it is the closest one and the answer names the specs it misses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from core.base.errors import PolePlacementError
from core.design.methods import dominant_poles_from_specs
from core.design.modal import MIN_MODAL_CONTROLLABILITY, ModalPlacer, default_modes, modal_place
from core.design.spec_check import SpecCheck, check_design, check_specs
from core.models.loop import StateFeedback, closed_loop_matrix
from core.models.model import StateSpaceModel, modes
from core.models.params import DesignSpecs

__all__ = ["FSFBMethod", "SpecPlacement", "place_for_specs"]

Array = npt.NDArray[np.float64]
FSFBMethod = Literal["meet_specs", "formula"]

#: The step specs the search meets (the comfort specs are reported, not searched).
_SEARCHED = ("overshoot_pct", "settling_time_s", "steady_state_error_pct", "max_force_n")
#: A margin standing for "never reached" (a response that does not settle).
_NOT_REACHED = 1e3
#: Further modes the search may move when the chosen one alone cannot meet the specs.
_MAX_EXTRA_MODES = 1


@dataclass(frozen=True)
class SpecPlacement:
    """An FSFB designed from specs.

    Attributes
    ----------
    feedback : StateFeedback
    check : SpecCheck
        What the design achieves against every spec, and its feasibility.
    method : {"meet_specs", "formula"}
    moved : list of complex
        The open-loop poles that were moved (a conjugate-closed set).
    targets : list of complex
        Where they went.
    evaluated : int
        Candidate designs simulated by the search.
    notes : list of str
    """

    feedback: StateFeedback
    check: SpecCheck
    method: FSFBMethod
    moved: list[complex]
    targets: list[complex]
    evaluated: int = 0
    notes: list[str] = field(default_factory=list)


def _pair(sigma: float, zeta: float) -> tuple[complex, complex]:
    wn = sigma / zeta
    wd = wn * math.sqrt(max(1.0 - zeta * zeta, 0.0))
    return complex(-sigma, wd), complex(-sigma, -wd)


def _objective(margin: dict[str, Array]) -> Array:
    """Keys (N, 2), compared lexicographically: the summed excess over the limits
    (0 when every searched spec is met; a response that never settles counts
    as :data:`_NOT_REACHED`), then the worst margin (most negative: the most
    robust design among those that meet the specs, the closest among those
    that do not)."""
    m = np.stack([margin[s] for s in _SEARCHED])
    m = np.where(np.isfinite(m), np.minimum(m, _NOT_REACHED), _NOT_REACHED)
    return np.stack([np.sum(np.maximum(m, 0.0), axis=0), np.max(m, axis=0)], axis=1)


def _feedback(model: StateSpaceModel, K: Array, targets: Sequence[complex]) -> StateFeedback:
    poles = np.asarray(np.linalg.eigvals(closed_loop_matrix(model, K)), dtype=complex)
    order = np.lexsort((poles.imag, -poles.real))
    return StateFeedback(
        "fsfb", K, poles[order], requested_poles=np.asarray(list(targets), dtype=complex)
    )


def _search_pair(
    placer: ModalPlacer,
    vehicle: str,
    specs: DesignSpecs,
    fixed_move: list[complex],
    fixed_to: list[complex],
    pair: list[complex],
    sigma0: float,
) -> tuple[Array, list[complex], Array, int]:
    """Grid and refine one pair's (sigma, zeta), the others fixed: the best key, poles, gain."""
    model = placer.model
    lo, hi = math.log(0.25 * sigma0), math.log(6.0 * sigma0)
    zlo, zhi = 0.15, 0.98
    ls = np.linspace(lo, hi, 32)
    zs = np.linspace(zlo, zhi, 24)
    best_key = np.full(2, np.inf)
    best_to: list[complex] = []
    best_K = np.zeros((1, model.n_states))
    evaluated = 0
    for _ in range(3):
        a, z = np.meshgrid(ls, zs, indexing="ij")
        sig, zet = np.exp(a.ravel()), z.ravel()
        wd = sig / zet * np.sqrt(np.maximum(1.0 - zet**2, 0.0))
        tgt = np.stack([-sig + 1j * wd, -sig - 1j * wd], axis=1)
        fx = np.asarray(fixed_to, dtype=complex)
        if fx.size:  # a target on a pole already placed cannot be placed again
            clash = np.min(np.abs(tgt[:, :, None] - fx[None, None, :]), axis=(1, 2))
            tgt = tgt[clash > 1e-9 * max(1.0, float(np.max(np.abs(fx))))]
        if not tgt.shape[0]:
            break
        fixed = np.broadcast_to(fx, (tgt.shape[0], fx.size))
        K = placer.gains([*fixed_move, *pair], np.concatenate([fixed, tgt], axis=1))
        _, margin, _ = check_specs(model, vehicle, K, specs, comfort=False)
        evaluated += K.shape[0]
        keys = _objective(margin)
        i = int(np.lexsort(keys.T[::-1])[0])
        if tuple(keys[i]) < tuple(best_key):
            best_key, best_to, best_K = keys[i], list(tgt[i]), K[i]
        a0 = math.log(-best_to[0].real)
        z0 = -best_to[0].real / abs(best_to[0])
        da, dz = ls[1] - ls[0], zs[1] - zs[0]
        ls = np.linspace(a0 - da, a0 + da, 9)
        zs = np.clip(np.linspace(z0 - dz, z0 + dz, 9), zlo, zhi)
    return best_key, best_to, best_K, evaluated


def place_for_specs(
    model: StateSpaceModel,
    vehicle: str,
    specs: DesignSpecs,
    *,
    method: FSFBMethod = "meet_specs",
    move: Sequence[complex] | None = None,
) -> SpecPlacement:
    """An FSFB from ``specs`` by ``method``, moving the modes ``move`` (default: the body's).

    Parameters
    ----------
    model : StateSpaceModel
    vehicle : str
        The vehicle ``model`` is of (its spec scenarios).
    specs : DesignSpecs
    method : {"meet_specs", "formula"}
    move : sequence of complex, optional
        Open-loop poles to move (conjugate-closed). Default
        :func:`core.design.modal.default_modes`; the search may add the next
        reachable mode when these alone cannot meet the specs (only when
        ``move`` is not given).

    Returns
    -------
    SpecPlacement

    Raises
    ------
    UncontrollableError
        A mode to move is out of the actuator's reach.
    PolePlacementError
        ``move`` names poles the model does not have.

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR, PAPER_SPECS
    >>> from core.models.vehicles import QUARTER_CAR, quarter_car
    >>> r = place_for_specs(quarter_car(PAPER_QUARTER_CAR), QUARTER_CAR, PAPER_SPECS)
    >>> r.check.meets_specs
    True
    """
    given = move is not None
    moved = list(move) if move is not None else default_modes(model)
    if method == "formula":
        dom = list(dominant_poles_from_specs(specs))
        uppers = [z for z in moved if z.imag > 0]
        if not uppers:
            raise PolePlacementError(
                "modes: the formula places a complex pair; choose an oscillatory mode to move"
            )
        top = max(uppers, key=lambda z: z.real)  # the formula's pair replaces the slowest
        pair = [top, top.conjugate()]
        K = modal_place(model, pair, dom)
        fb = _feedback(model, K, dom)
        if len(moved) > 2:
            fb.notes.append(f"the formula places one pair: it replaced the slowest, {top:.4g}")
        chk = check_design(model, vehicle, K, specs, controller="FSFB (eqs. 7-8)")
        return SpecPlacement(fb, chk, "formula", pair, dom, 0)

    sigma0 = 4.0 / specs.settling_time_s
    fixed_move: list[complex] = []
    fixed_to: list[complex] = []
    evaluated = 0
    notes: list[str] = []
    # the given set in conjugate pairs (a real pole moves on the real axis with a partner)
    pairs = [[z, z.conjugate()] for z in moved if z.imag > 0]
    reals = [z for z in moved if z.imag == 0]
    if reals:
        raise PolePlacementError(
            "modes: the search moves oscillatory modes (pairs); give real poles as explicit poles"
        )
    queue = list(pairs)
    # the next candidates: reachable modes by their weight in a slow body response
    extra = [
        [m.pole, m.pole.conjugate()]
        for m in sorted(modes(model), key=lambda m: m.body_participation / m.pole.real)
        if m.pole.imag > 0
        and m.controllability >= MIN_MODAL_CONTROLLABILITY
        and not any(abs(m.pole - p[0]) < 1e-9 * max(abs(m.pole), 1.0) for p in pairs)
    ]
    placer = ModalPlacer(model)
    best: tuple[tuple[float, float], Array, list[complex], list[complex]] | None = None
    tried_extra = 0
    while queue:
        pair = queue.pop(0)
        key, to, K, n = _search_pair(placer, vehicle, specs, fixed_move, fixed_to, pair, sigma0)
        evaluated += n
        if to and (best is None or (float(key[0]), float(key[1])) < best[0]):
            fixed_move += pair
            fixed_to += to
            best = ((float(key[0]), float(key[1])), K, list(fixed_move), list(fixed_to))
        elif to:
            notes.append(f"moving the mode at {pair[0]:.4g} as well did not help: left in place")
        unmet = best is not None and best[0][0] > 0
        if not queue and unmet and not given and tried_extra < _MAX_EXTRA_MODES and extra:
            nxt = extra.pop(0)
            tried_extra += 1
            notes.append(
                f"the specs are not met by moving the chosen mode alone: trying the mode "
                f"at {nxt[0]:.4g} too"
            )
            queue.append(nxt)
    if best is None:
        raise PolePlacementError("no placement of the chosen modes could be evaluated")
    (excess, _), best_K, fixed_move, fixed_to = best
    if excess > 0:  # say what holds the design back: the dominant mode it could not move
        still = [
            m
            for m in modes(model)
            if m.pole.imag >= 0
            and not any(abs(m.pole - z) < 1e-9 * max(abs(z), 1.0) for z in fixed_move)
        ]
        if still:
            slow = max(still, key=lambda m: m.body_participation / -m.pole.real)
            notes.append(
                f"the {slow.frequency_hz:.3g} Hz mode ({slow.label}, damping "
                f"{slow.damping_ratio:.3g}) carries {slow.body_participation:.0%} of the body "
                f"response and the actuator reaches it weakly (modal controllability "
                f"{slow.controllability:.2g}): within max_force_n it cannot be moved far enough"
            )
    fb = _feedback(model, best_K, fixed_to)
    fb.notes.extend(notes)
    chk = check_design(model, vehicle, best_K, specs, controller="FSFB (meet specs)")
    return SpecPlacement(fb, chk, "meet_specs", fixed_move, fixed_to, evaluated, notes)
