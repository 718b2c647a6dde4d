"""The design methods of a state feedback: passive, pole placement (FSFB) and LQR.

Convention (MATLAB's): the control law is ``u = -K x`` on the *physical*
state ``x`` of :class:`core.models.model.StateSpaceModel`, with ``K = R^-1 B' P``
for LQR. The paper writes ``u = K x`` with ``K = -R^-1 B' P`` (eq. 9): the
same law with the sign folded into ``K``.

The linear algebra is python-control's (``control.place``, ``control.lqr``);
this module validates the input, wraps the failures in typed errors and
checks the result.
"""

from __future__ import annotations

import math

import control
import numpy as np
import numpy.typing as npt

from core.base.errors import PolePlacementError, UncontrollableError, WeightError
from core.models.loop import ControllerKind, StateFeedback, closed_loop_matrix, sorted_poles
from core.models.model import StateSpaceModel, controllability
from core.models.params import DesignSpecs

__all__ = [
    "PLACE_RTOL",
    "damping_from_overshoot",
    "design_lqr",
    "design_place",
    "dominant_poles_from_specs",
    "passive",
    "poles_from_specs",
    "validate_weights",
]

Array = npt.NDArray[np.float64]

#: A placed pole counts as placed when it is within this relative distance.
PLACE_RTOL = 1e-6


def passive(model: StateSpaceModel) -> StateFeedback:
    """The passive suspension: ``K = 0``."""
    K = np.zeros((1, model.n_states))
    return StateFeedback("passive", K, sorted_poles(np.linalg.eigvals(model.A)))


def damping_from_overshoot(overshoot_pct: float) -> float:
    """Damping ratio of a second-order system with overshoot ``Mp`` (eq. 7 inverted).

    Examples
    --------
    >>> round(damping_from_overshoot(25.0), 4)
    0.4037
    """
    if not 0 < overshoot_pct < 100:
        raise PolePlacementError(f"overshoot_pct must be in (0, 100), got {overshoot_pct}")
    lnm = math.log(overshoot_pct) - math.log(100.0)  # no underflow for a tiny Mp
    return -lnm / math.sqrt(math.pi**2 + lnm**2)


def dominant_poles_from_specs(specs: DesignSpecs) -> tuple[complex, complex]:
    """The dominant pair from Mp (eq. 7) and the 2 % settling time (eq. 8).

    ``zeta`` from Mp, ``zeta wn = 4 / Ts``.

    Examples
    --------
    >>> from core.models.presets import PAPER_SPECS
    >>> p, _ = dominant_poles_from_specs(PAPER_SPECS)
    >>> round(p.real, 4), round(p.imag, 4)
    (-2.2222, 5.036)
    """
    zeta = damping_from_overshoot(specs.overshoot_pct)
    sigma = 4.0 / specs.settling_time_s
    wn = sigma / zeta
    wd = wn * math.sqrt(1.0 - zeta**2)
    return complex(-sigma, wd), complex(-sigma, -wd)


def poles_from_specs(model: StateSpaceModel, specs: DesignSpecs) -> npt.NDArray[np.complex128]:
    """A full pole set: the dominant pair from the specs, the rest open-loop.

    The open-loop pair nearest the imaginary axis (the body mode of the
    quarter-car) is replaced by the pair of eqs. (7)-(8); every other pole
    stays where it is (the paper keeps the wheel-hop pair, paper-notes 4).
    """
    ol = sorted_poles(np.linalg.eigvals(model.A))
    dom = dominant_poles_from_specs(specs)
    # slowest complex pair (largest real part) among the open-loop poles
    idx = [i for i, p in enumerate(ol) if p.imag != 0]
    if len(idx) < 2:
        raise PolePlacementError("the open loop has no oscillatory pair to replace")
    i0 = idx[0]
    pair = [i0, next(j for j in idx if j != i0 and np.isclose(ol[j], np.conj(ol[i0])))]
    rest = np.delete(ol, pair)
    return sorted_poles(np.concatenate([np.array(dom), rest]))


def _check_poles(poles: npt.ArrayLike, n: int) -> npt.NDArray[np.complex128]:
    p = np.asarray(poles, dtype=complex).ravel()
    if p.size != n:
        raise PolePlacementError(f"poles: {p.size} given, the model has {n} states")
    if not np.all(np.isfinite(p)):
        raise PolePlacementError("poles: every pole must be finite")
    if np.any(p.real >= 0):
        bad = p[p.real >= 0][0]
        raise PolePlacementError(
            f"poles: {bad:.6g} is not in the open left half-plane (Re < 0 required)"
        )
    scale = max(1.0, float(np.max(np.abs(p))))
    unmatched = [
        z for z in p if z.imag != 0 and not np.any(np.abs(p - np.conj(z)) <= 1e-12 * scale)
    ]
    if unmatched:
        raise PolePlacementError(
            f"poles: {unmatched[0]:.6g} has no complex conjugate (the gain must be real)"
        )
    for z in p:
        count = int(np.sum(np.abs(p - z) <= 1e-12 * scale))
        if count > 1:
            raise PolePlacementError(
                f"poles: {z:.6g} is repeated {count} times; with one actuator "
                "(rank B = 1) each pole can be placed at most once"
            )
    return p


def design_place(model: StateSpaceModel, poles: npt.ArrayLike) -> StateFeedback:
    """Full-state feedback placing the closed-loop poles (FSFB).

    Parameters
    ----------
    model : StateSpaceModel
    poles : array_like of complex
        One pole per state, conjugate pairs complete, all with Re < 0.

    Returns
    -------
    StateFeedback
        ``kind="fsfb"``; ``closed_loop_poles`` are the achieved poles.

    Raises
    ------
    UncontrollableError
        A mode that cannot be moved from the actuator would have to move.
    PolePlacementError
        Bad poles, or the achieved poles differ from the requested ones by
        more than ``PLACE_RTOL``.
    """
    n = model.n_states
    p = _check_poles(poles, n)
    rep = controllability(model)
    notes: list[str] = []
    for s in rep.defective_modes:
        if not np.any(np.abs(p - s) <= 1e-6 * abs(s)):
            raise UncontrollableError(
                f"the mode at {s:.6g} is not controllable from the actuator "
                f"(PBH margin {rep.margin:.2e}); keep it among the requested poles"
            )
        notes.append(f"uncontrollable mode {s:.6g} kept in place")
    try:
        K = np.atleast_2d(np.asarray(control.place(model.A, model.B_u, p), dtype=float))
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise PolePlacementError(f"pole placement failed: {exc}") from exc
    achieved = sorted_poles(np.linalg.eigvals(closed_loop_matrix(model, K)))
    want = sorted_poles(p)
    err = max(float(np.min(np.abs(achieved - z))) / max(abs(z), 1.0) for z in want)
    if not np.all(np.isfinite(K)) or err > PLACE_RTOL:
        raise PolePlacementError(
            f"poles could not be placed accurately (relative error {err:.2e}); "
            "the problem is ill-conditioned for these poles"
        )
    return StateFeedback("fsfb", K, achieved, requested_poles=want, notes=notes)


def validate_weights(Q: npt.ArrayLike, R: npt.ArrayLike, n: int) -> tuple[Array, Array]:
    """Check LQR weights: Q (n x n) PSD, R (1 x 1) positive definite.

    ``x' Q x`` depends on the symmetric part of ``Q`` only, so a non-symmetric
    ``Q`` is the same weighting as ``(Q + Q') / 2``, which is what is returned.

    Raises
    ------
    WeightError
        With the name of the bad weight and the violated condition.
    """
    Qa = np.atleast_2d(np.asarray(Q, dtype=float))
    Ra = np.atleast_2d(np.asarray(R, dtype=float))
    if Qa.shape != (n, n):
        raise WeightError(f"Q has shape {Qa.shape} but should be ({n}, {n})")
    if Ra.shape != (1, 1):
        raise WeightError(f"R has shape {Ra.shape} but should be (1, 1) (one actuator)")
    if not (np.all(np.isfinite(Qa)) and np.all(np.isfinite(Ra))):
        raise WeightError("Q and R must be finite")
    qs = max(float(np.max(np.abs(Qa))), 1e-300)
    Qa = 0.5 * (Qa + Qa.T)  # the same cost x'Qx
    lam_min = float(np.min(np.linalg.eigvalsh(Qa)))
    if lam_min < -1e-12 * qs:
        raise WeightError(f"Q must be positive semidefinite (smallest eigenvalue {lam_min:.3g})")
    if not Ra[0, 0] > 0:
        raise WeightError(f"R must be positive definite (R = {Ra[0, 0]:.3g} <= 0)")
    return Qa, Ra


def design_lqr(
    model: StateSpaceModel, Q: npt.ArrayLike, R: npt.ArrayLike, *, kind: ControllerKind = "lqr"
) -> StateFeedback:
    """LQR by the algebraic Riccati equation (eqs. 9-10).

    Minimises ``int x'Qx + u'Ru dt`` for the physical state ``x``.

    Parameters
    ----------
    model : StateSpaceModel
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (1, 1) or scalar
        Force weight, positive.
    kind : {"lqr", "ga_lqr"}
        Recorded in the result.

    Raises
    ------
    WeightError
        Inadmissible weights, or no stabilising solution (``(A, Q^1/2)``
        has an unobservable mode on the imaginary axis).
    UncontrollableError
        ``(A, B_u)`` is not stabilisable.
    """
    n = model.n_states
    Qa, Ra = validate_weights(Q, R, n)
    rep = controllability(model)
    if not rep.stable_defects:
        raise UncontrollableError("(A, B) is not stabilisable: an unstable mode cannot be moved")
    try:
        # scipy's Schur solver explicitly: slycot (when installed) is less
        # accurate on the stiff half-car and would make results machine-dependent
        K, P, _ = control.lqr(model.A, model.B_u, Qa, Ra, method="scipy")
    except Exception as exc:  # python-control raises several types (ValueError, ControlArgument)
        raise WeightError(f"the Riccati equation has no stabilising solution: {exc}") from exc
    K = np.atleast_2d(np.asarray(K, dtype=float))
    Pa = np.asarray(P, dtype=float)
    res = (
        model.A.T @ Pa + Pa @ model.A - Pa @ model.B_u @ np.linalg.solve(Ra, model.B_u.T) @ Pa + Qa
    )
    scale = float(np.linalg.norm(model.A.T @ Pa, 2) + np.linalg.norm(Qa, 2))
    return StateFeedback(
        kind,
        K,
        sorted_poles(np.linalg.eigvals(closed_loop_matrix(model, K))),
        Q=Qa,
        R=Ra,
        P=Pa,
        riccati_residual=float(np.linalg.norm(res, 2) / scale) if scale else 0.0,
    )
