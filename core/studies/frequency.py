"""Frequency response of the closed loops per unit road input.

``H(j w) = C (j w I - A)^-1 B + D`` from the closed-loop matrices of
:func:`core.models.loop.closed_loop` (shifted state: the road enters only as a
displacement, and the tyre damper's road-velocity path is in ``A, B, C, D``
exactly), solved for all frequencies at once.

Road input (documented choice): on the quarter-car, the single road. On the
half-car, by default one unit road displacement under every axle in phase
(a heave input, ``H = sum_i H_i``); with ``speed_m_s`` the rear axles see
the front road delayed by their distance behind the front axle,
``H = sum_i H_i exp(-j w (x_front - x_i) / v)``, which is what a vehicle at
that speed meets on a road of one wavelength; the magnitudes are per unit
road amplitude at the front axle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from core.base.errors import ScenarioError
from core.design.methods import passive
from core.models.loop import ClosedLoop, StateFeedback, closed_loop
from core.models.model import StateSpaceModel, modes
from core.numerics.stability import is_stable
from core.simulation.evaluation import dc_gain

__all__ = [
    "DEFAULT_OUTPUTS",
    "FrequencyResponse",
    "ModeMark",
    "frequency_grid",
    "frequency_response",
    "road_input_vector",
    "transfer_matrix",
]

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]

#: Outputs shown by default: body position, body acceleration, working space, tyre deflection.
DEFAULT_OUTPUTS = ("body_position", "body_acceleration", "working_space", "tyre_deflection")
#: Highest frequency accepted [Hz].
MAX_FREQUENCY_HZ = 1e4
#: Most frequency points of one response.
MAX_POINTS = 100_000


def transfer_matrix(cl: ClosedLoop, s: npt.ArrayLike) -> CArray:
    """``C (s I - A)^-1 B + D`` at every ``s``, vectorised.

    Parameters
    ----------
    cl : ClosedLoop
        Shapes (n, n), (n, m), (p, n), (p, m).
    s : array_like of complex, shape (F,)

    Returns
    -------
    ndarray of complex, shape (F, p, m)

    Raises
    ------
    ScenarioError
        A pole of ``A`` at one of the ``s``.
    """
    sa = np.asarray(s, dtype=complex).reshape(-1)
    n = cl.A.shape[0]
    M = sa[:, None, None] * np.eye(n)[None] - cl.A[None]
    try:
        X = np.linalg.solve(M, np.broadcast_to(cl.B.astype(complex), (sa.size, *cl.B.shape)))
    except np.linalg.LinAlgError:
        raise ScenarioError(
            "the closed loop has a pole exactly at one of the frequencies (sI - A is singular)"
        ) from None
    out: CArray = np.asarray(cl.C[None] @ X + cl.D[None], dtype=complex)
    return out


def frequency_grid(
    *,
    f_min_hz: float = 0.1,
    f_max_hz: float = 30.0,
    n_points: int = 400,
    spacing: Literal["log", "linear"] = "log",
) -> Array:
    """Frequencies [Hz] from ``f_min_hz`` to ``f_max_hz`` inclusive.

    Raises
    ------
    ScenarioError
        ``f_min_hz`` not in ``(0, f_max_hz)``, ``f_max_hz`` above the limit,
        ``n_points`` outside ``[2, 100000]`` or an unknown spacing.
    """
    if not (math.isfinite(f_min_hz) and f_min_hz > 0):
        raise ScenarioError(f"f_min_hz must be finite and > 0 Hz, got {f_min_hz}")
    if not (math.isfinite(f_max_hz) and f_min_hz < f_max_hz <= MAX_FREQUENCY_HZ):
        raise ScenarioError(
            f"f_max_hz must be greater than f_min_hz ({f_min_hz} Hz) and at most "
            f"{MAX_FREQUENCY_HZ:g} Hz, got {f_max_hz}"
        )
    if not 2 <= n_points <= MAX_POINTS:
        raise ScenarioError(f"n_points must be in [2, {MAX_POINTS}], got {n_points}")
    if spacing == "log":
        return np.geomspace(f_min_hz, f_max_hz, n_points)
    if spacing == "linear":
        return np.linspace(f_min_hz, f_max_hz, n_points)
    raise ScenarioError(f"spacing must be 'log' or 'linear', got {spacing!r}")


def road_input_vector(
    model: StateSpaceModel, f_hz: npt.ArrayLike, *, speed_m_s: float | None = None
) -> CArray:
    """How a unit road input reaches each axle: shape (F, m).

    In phase (ones) when ``speed_m_s`` is ``None``; otherwise
    ``exp(-j w (x_front - x_i) / v)``, the front axle first.
    """
    f = np.asarray(f_hz, dtype=float).reshape(-1)
    x = np.asarray(model.axle_positions_m, dtype=float)
    if speed_m_s is None:
        return np.ones((f.size, x.size), dtype=complex)
    if not (math.isfinite(speed_m_s) and 0 < speed_m_s <= 100):
        raise ScenarioError(f"speed_m_s must be in (0, 100] m/s, got {speed_m_s}")
    delay = (x.max() - x) / speed_m_s
    out: CArray = np.exp(-2j * np.pi * f[:, None] * delay[None, :])
    return out


@dataclass(frozen=True)
class ModeMark:
    """A closed-loop mode to mark on a plot.

    Attributes
    ----------
    frequency_hz, damping_ratio : float
    label : str
        The coordinate with the largest kinetic-energy share (:func:`core.models.model.modes`).
    pole_re, pole_im : float
        The upper pole of the pair.
    """

    frequency_hz: float
    damping_ratio: float
    label: str
    pole_re: float
    pole_im: float

    def to_json(self) -> dict[str, float | str]:
        """Plain dict."""
        return {
            "frequency_hz": self.frequency_hz,
            "damping_ratio": self.damping_ratio,
            "label": self.label,
            "pole_re": self.pole_re,
            "pole_im": self.pole_im,
        }


def _unit(model: StateSpaceModel, name: str) -> str:
    u = model.output_units[model.output_index(name)]
    return f"({u})/m" if "/" in u else f"{u}/m"


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """Magnitudes per unit road input, per controller and output.

    Attributes
    ----------
    frequencies_hz : ndarray, shape (F,)
    outputs : tuple of str
    units : dict of str to str
        Per unit road displacement, e.g. ``"m/s^2/m"``.
    response : dict of str to ndarray
        ``response[controller]`` has shape (len(outputs), F), complex.
    modes : dict of str to list of ModeMark
        Closed-loop modes per controller (one per conjugate pair; real
        poles have damping 1), sorted by frequency.
    dc_gain : dict of str to dict of str to float or None
        Exact steady-state gain per output (``None`` for an unstable loop).
    stable : dict of str to bool
    input : str
        ``"in phase"`` or ``"wheelbase delay at v m/s"``.
    speed_m_s : float or None
    """

    frequencies_hz: Array
    outputs: tuple[str, ...]
    units: dict[str, str]
    response: dict[str, CArray]
    modes: dict[str, list[ModeMark]]
    dc_gain: dict[str, dict[str, float | None]]
    stable: dict[str, bool]
    input: str
    speed_m_s: float | None = None
    notes: list[str] = field(default_factory=list)

    def magnitude(self, controller: str, output: str) -> Array:
        """``|H|`` of one controller and output over the frequencies."""
        out: Array = np.abs(self.response[controller][self.outputs.index(output)])
        return out

    def to_json(self) -> dict[str, object]:
        """Plain dict: magnitudes (and phases in degrees), modes, DC gains."""
        return {
            "frequencies_hz": self.frequencies_hz.tolist(),
            "outputs": list(self.outputs),
            "units": dict(self.units),
            "input": self.input,
            "speed_m_s": self.speed_m_s,
            "controllers": {
                name: {
                    "magnitude": {o: np.abs(H[i]).tolist() for i, o in enumerate(self.outputs)},
                    "phase_deg": {
                        o: np.degrees(np.angle(H[i])).tolist() for i, o in enumerate(self.outputs)
                    },
                    "modes": [m.to_json() for m in self.modes[name]],
                    "dc_gain": dict(self.dc_gain[name]),
                    "stable": self.stable[name],
                }
                for name, H in self.response.items()
            },
            "notes": list(self.notes),
        }


def frequency_response(
    model: StateSpaceModel,
    controllers: Mapping[str, StateFeedback | npt.ArrayLike] | None = None,
    *,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    f_min_hz: float = 0.1,
    f_max_hz: float = 30.0,
    n_points: int = 400,
    spacing: Literal["log", "linear"] = "log",
    speed_m_s: float | None = None,
    include_passive: bool = True,
) -> FrequencyResponse:
    """Frequency responses of the passive suspension and any controllers.

    Parameters
    ----------
    model : StateSpaceModel
    controllers : mapping of str to StateFeedback or gain (1, n), optional
        Named designs (``u = -K x``).
    outputs : sequence of str
        Model outputs (default body position, body acceleration, working
        space, tyre deflection).
    f_min_hz, f_max_hz, n_points, spacing
        The frequency grid (default 400 log-spaced points over 0.1-30 Hz).
    speed_m_s : float, optional
        Half-car: delay the rear axles' road by their distance at this
        speed; ``None`` (default) drives every axle in phase.
    include_passive : bool
        Add ``"passive"`` (``K = 0``) unless the mapping already has it.

    Returns
    -------
    FrequencyResponse

    Examples
    --------
    >>> from core.models.vehicles import quarter_car
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> fr = frequency_response(quarter_car(PAPER_QUARTER_CAR), n_points=50)
    >>> round(fr.dc_gain["passive"]["body_position"], 12)
    1.0
    """
    f = frequency_grid(f_min_hz=f_min_hz, f_max_hz=f_max_hz, n_points=n_points, spacing=spacing)
    designs: dict[str, StateFeedback | npt.ArrayLike] = {}
    if include_passive and (controllers is None or "passive" not in controllers):
        designs["passive"] = passive(model)
    designs.update(controllers or {})
    if not designs:
        raise ScenarioError("controllers: give at least one design or include_passive=True")
    rows = [model.output_index(o) for o in outputs]
    if not rows:
        raise ScenarioError("outputs: give at least one output")
    u = road_input_vector(model, f, speed_m_s=speed_m_s)
    s = 2j * np.pi * f
    response: dict[str, CArray] = {}
    mode_marks: dict[str, list[ModeMark]] = {}
    dcs: dict[str, dict[str, float | None]] = {}
    stable: dict[str, bool] = {}
    for name, c in designs.items():
        cl = closed_loop(model, c)
        sub = ClosedLoop(A=cl.A, B=cl.B, C=cl.C[rows], D=cl.D[rows])
        H = transfer_matrix(sub, s)  # (F, p, m)
        response[name] = np.einsum("fpm,fm->pf", H, u)
        ok = bool(is_stable(np.linalg.eigvals(cl.A)))
        stable[name] = ok
        dc = dc_gain(sub).sum(axis=1) if ok else None
        dcs[name] = {o: (float(dc[i]) if dc is not None else None) for i, o in enumerate(outputs)}
        mode_marks[name] = [
            ModeMark(
                frequency_hz=m.frequency_hz,
                damping_ratio=m.damping_ratio,
                label=m.label,
                pole_re=float(m.pole.real),
                pole_im=float(m.pole.imag),
            )
            for m in modes(model, cl.A)
        ]
    notes = []
    if model.n_roads > 1:
        notes.append(
            "per unit road input on every axle in phase"
            if speed_m_s is None
            else f"per unit road at the front axle, the others delayed at {speed_m_s:g} m/s"
        )
    return FrequencyResponse(
        frequencies_hz=f,
        outputs=tuple(outputs),
        units={o: _unit(model, o) for o in outputs},
        response=response,
        modes=mode_marks,
        dc_gain=dcs,
        stable=stable,
        input="in phase" if speed_m_s is None else f"wheelbase delay at {speed_m_s:g} m/s",
        speed_m_s=speed_m_s,
        notes=notes,
    )
