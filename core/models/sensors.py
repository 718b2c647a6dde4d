"""Measured signals of a vehicle: which sensors, their rows and their noise.

A sensor reads a linear combination of the coordinates ``q``, their rates
and accelerations and the road under each axle. Its row is built here from
the model's physical form ``x' = A x + B_u u + B_w w + B_wd w'``:

    y_i = c_i x + du_i u + dw_i w + dwd_i w' + v_i.

Unlike the model's own outputs (``StateSpaceModel.C``), a sensor may depend
on the road *velocity* ``w'``: an accelerometer on an axle feels the tyre
damper force ``c_t (w' - z')``. That term, ``dwd``, is a direct feedthrough
of the process noise (white road velocity, :mod:`core.models.process_noise`) into the
measurement; :mod:`core.output_feedback.estimation` treats it as a cross-covariance between
process and measurement noise.

Noise convention. A data sheet gives a noise density ``rho`` [unit/sqrt(Hz)]:
the RMS noise in a band of ``B`` Hz is ``rho sqrt(B)``, a one-sided
spectrum ``G(f) = rho^2`` over ``f >= 0``. The white noise of the Kalman
filter has the two-sided intensity ``V`` (``E[v(t) v(s)] = V delta(t - s)``,
spectrum ``V`` over all ``f``), so ``V = rho^2 / 2``; sampled every ``dt``
behind an ideal anti-alias filter at the Nyquist frequency it is a white
sequence of variance ``V / dt = rho^2 / (2 dt)``.

Default densities (datasheet class; the installed noise of a real truck,
with vibration, cabling and mounting, is usually higher):

* accelerometers, body and axle: 80 ug/sqrt(Hz) = 7.85e-4 m/s^2/sqrt(Hz),
  the Analog Devices ADXL356/ADXL357 data sheet (Rev. 0, "ultralow noise
  density (all axes): 80 ug/sqrt(Hz)"; 75 in later revisions; ADXL359 is the
  AEC-Q100 automotive variant). The density holds on every range, so the
  axle sensor uses the same value on its +-40 g range.
* pitch-rate gyro: 0.015 deg/s/sqrt(Hz) = 2.62e-4 rad/s/sqrt(Hz), the rate
  noise density of the Analog Devices ADXRS450 data sheet (a rate-grade
  gyro of the vehicle-stability class).
* working-space (suspension deflection) sensor: 1e-6 m/sqrt(Hz), derived,
  not read off one data sheet: a rotary Hall-effect ride-height sensor or an
  LVDT over a 0.3 m stroke converted with 12 bits has a quantisation step
  of 73 um, 21 um RMS (step / sqrt(12)); white over the 500 Hz Nyquist band
  of a 1 kHz converter that is 21e-6 / sqrt(500) = 0.94e-6 m/sqrt(Hz).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from core.base.errors import ModelError
from core.models.model import StateSpaceModel
from core.models.vehicles import HALF_CAR, QUARTER_CAR

__all__ = [
    "ACCELEROMETER_DENSITY",
    "DEFAULT_NOISE_SEED",
    "GYRO_DENSITY",
    "HEIGHT_SENSOR_DENSITY",
    "Measurement",
    "SensorError",
    "SensorKind",
    "SensorSpec",
    "default_sensors",
    "full_state_sensors",
    "measurement",
    "noise_intensity",
    "sensor_catalog",
]

#: The sensor-noise seed of a simulation that does not say (``None``: no noise).
DEFAULT_NOISE_SEED = 0

Array = npt.NDArray[np.float64]
SensorKind = Literal["accelerometer", "gyro", "height", "ideal"]

#: Standard gravity used to convert ug/sqrt(Hz) [m/s^2 per g].
_G0 = 9.80665
#: ADXL356/357 data sheet (Rev. 0): 80 ug/sqrt(Hz) [m/s^2/sqrt(Hz)].
ACCELEROMETER_DENSITY = 80e-6 * _G0
#: ADXRS450 data sheet: 0.015 deg/s/sqrt(Hz) [rad/s/sqrt(Hz)].
GYRO_DENSITY = 0.015 * math.pi / 180.0
#: 12-bit conversion of a 0.3 m stroke at 1 kHz (module docstring) [m/sqrt(Hz)].
HEIGHT_SENSOR_DENSITY = 1e-6

_DEFAULT_DENSITY: dict[SensorKind, float] = {
    "accelerometer": ACCELEROMETER_DENSITY,
    "gyro": GYRO_DENSITY,
    "height": HEIGHT_SENSOR_DENSITY,
}

_SOURCE: dict[SensorKind, str] = {
    "accelerometer": "MEMS accelerometer, ADXL356/357 data sheet: 80 ug/sqrt(Hz)",
    "gyro": "MEMS rate gyro, ADXRS450 data sheet: 0.015 deg/s/sqrt(Hz)",
    "height": "ride-height sensor / LVDT, 12 bits over 0.3 m at 1 kHz: 1e-6 m/sqrt(Hz)",
    "ideal": "ideal state sensor (analysis only): density given by the caller",
}


class SensorError(ModelError):
    """A sensor cannot be built: unknown name, bad density, duplicate."""


@dataclass(frozen=True)
class SensorSpec:
    """A chosen sensor: its name and, optionally, its own noise density.

    Attributes
    ----------
    name : str
        A name from :func:`sensor_catalog`, or ``"state:<state name>"`` for
        an ideal sensor of one state (analysis and tests).
    noise_density : float or None
        One-sided amplitude density ``rho`` [unit/sqrt(Hz)]; ``None`` takes
        the catalogue default.
    """

    name: str
    noise_density: float | None = None


@dataclass(frozen=True)
class _Def:
    """A catalogue entry: a linear functional over ``q, q', q'', w``."""

    name: str
    unit: str
    kind: SensorKind
    pos: Array | None = None
    vel: Array | None = None
    acc: Array | None = None
    road: Array | None = None


@dataclass(frozen=True, eq=False)
class Measurement:
    """The measured outputs of a model: ``y = C x + D_u u + D_w w + D_wd w' + v``.

    Attributes
    ----------
    names, units, kinds, sources : tuple of str
        One entry per sensor.
    C, D_u, D_w, D_wd : ndarray
        Shapes (p, n), (p, 1), (p, m), (p, m), on the model's physical state.
    noise_density : ndarray, shape (p,)
        ``rho`` of each sensor [unit/sqrt(Hz)], one-sided.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    kinds: tuple[str, ...]
    sources: tuple[str, ...]
    C: Array
    D_u: Array
    D_w: Array
    D_wd: Array
    noise_density: Array

    @property
    def n_sensors(self) -> int:
        """Number of sensors ``p``."""
        return len(self.names)

    @property
    def V(self) -> Array:
        """Two-sided noise intensity ``diag(rho^2 / 2)`` [unit^2 s]."""
        return np.diag(noise_intensity(self.noise_density))

    @property
    def feeds_road_velocity(self) -> npt.NDArray[np.bool_]:
        """Which sensors see the road velocity ``w'`` (``D_wd`` row not zero)."""
        out: npt.NDArray[np.bool_] = np.any(self.D_wd != 0, axis=1)
        return out

    def to_json(self) -> dict[str, object]:
        """Names, units, kinds, densities and sources as plain lists."""
        return {
            "names": list(self.names),
            "units": list(self.units),
            "kinds": list(self.kinds),
            "noise_density": self.noise_density.tolist(),
            "sources": list(self.sources),
            "road_velocity_feedthrough": self.feeds_road_velocity.tolist(),
        }


def noise_intensity(density: npt.ArrayLike) -> Array:
    """Two-sided white-noise intensity ``V = rho^2 / 2`` of one-sided densities ``rho``.

    Examples
    --------
    >>> float(noise_intensity(2.0))
    2.0
    """
    out: Array = np.asarray(density, dtype=float) ** 2 / 2.0
    return out


def _half_car_coordinates() -> dict[str, Array]:
    """Unit vectors over the half-car's ``q`` (order of ``core.models.model.HALF_CAR_DOFS``)."""
    e = np.eye(7)
    zc, th, _, _, z1, z2, z3 = (e[i] for i in range(7))
    return {"zc": zc, "th": th, "z1": z1, "z2": z2, "z3": z3}


def _catalog_defs(model: StateSpaceModel) -> list[_Def]:
    """Physical sensors of ``model``; geometry comes from the model's outputs."""
    ndof = model.mass_matrix.shape[0]

    def out_pos(name: str) -> Array:
        # an output that reads positions only: its row over [q; q'] is [pos, 0]
        row = (model.C[model.output_index(name)] @ model.state_map)[:ndof]
        return np.asarray(row, dtype=float)

    defs: list[_Def] = []
    if model.name == QUARTER_CAR:
        body, axle = np.array([1.0, 0.0]), np.array([0.0, 1.0])
        defs += [
            _Def("body_acceleration", "m/s^2", "accelerometer", acc=body),
            _Def("working_space", "m", "height", pos=out_pos("working_space")),
            _Def("axle_acceleration", "m/s^2", "accelerometer", acc=axle),
        ]
    elif model.name == HALF_CAR:
        g = _half_car_coordinates()
        front = out_pos("front_body_position")
        defs += [
            _Def("front_body_acceleration", "m/s^2", "accelerometer", acc=front),
            _Def("body_acceleration", "m/s^2", "accelerometer", acc=g["zc"]),
            _Def("pitch_rate", "rad/s", "gyro", vel=g["th"]),
            _Def("working_space", "m", "height", pos=out_pos("working_space")),
            _Def(
                "working_space_intermediate",
                "m",
                "height",
                pos=out_pos("working_space_intermediate"),
            ),
            _Def("working_space_rear", "m", "height", pos=out_pos("working_space_rear")),
            _Def("front_axle_acceleration", "m/s^2", "accelerometer", acc=g["z1"]),
            _Def("intermediate_axle_acceleration", "m/s^2", "accelerometer", acc=g["z2"]),
            _Def("rear_axle_acceleration", "m/s^2", "accelerometer", acc=g["z3"]),
        ]
    else:  # pragma: no cover - the two builders are the only models
        raise SensorError(f"no sensor catalogue for model {model.name!r}")
    return defs


def sensor_catalog(model: StateSpaceModel) -> dict[str, dict[str, object]]:
    """The sensors a truck can carry on ``model``, with default densities.

    Returns
    -------
    dict
        ``name -> {"unit", "kind", "noise_density", "source",
        "road_velocity_feedthrough"}``.

    Examples
    --------
    >>> from core.models.vehicles import quarter_car
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> sorted(sensor_catalog(quarter_car(PAPER_QUARTER_CAR)))
    ['axle_acceleration', 'body_acceleration', 'working_space']
    """
    m = measurement(model, [SensorSpec(d.name) for d in _catalog_defs(model)])
    return {
        name: {
            "unit": m.units[i],
            "kind": m.kinds[i],
            "noise_density": float(m.noise_density[i]),
            "source": m.sources[i],
            "road_velocity_feedthrough": bool(m.feeds_road_velocity[i]),
        }
        for i, name in enumerate(m.names)
    }


def default_sensors(model: StateSpaceModel) -> list[SensorSpec]:
    """The default set: body acceleration, working space and axle acceleration.

    On the half-car: front body acceleration at the actuator, CG
    acceleration, pitch rate, the three working spaces and the front axle
    acceleration.
    """
    if model.name == QUARTER_CAR:
        names = ["body_acceleration", "working_space", "axle_acceleration"]
    else:
        names = [
            "front_body_acceleration",
            "body_acceleration",
            "pitch_rate",
            "working_space",
            "working_space_intermediate",
            "working_space_rear",
            "front_axle_acceleration",
        ]
    return [SensorSpec(n) for n in names]


def full_state_sensors(model: StateSpaceModel, noise_density: float) -> list[SensorSpec]:
    """An ideal sensor on every state (``state:<name>``), all with one density.

    No truck has these; they make the LQG tend to the LQR as the density
    tends to zero.
    """
    return [SensorSpec(f"state:{s}", noise_density) for s in model.state_names]


def _row(model: StateSpaceModel, d: _Def) -> tuple[Array, float, Array, Array]:
    """``(c, du, dw, dwd)`` of a functional over ``q, q', q'', w``.

    Built on ``[q; q']`` from the physical form and mapped to the model's
    state by ``x = state_map [q; q']``.
    """
    T = model.state_map
    Tinv = np.linalg.inv(T)
    ndof = model.mass_matrix.shape[0]
    n, m = model.n_states, model.n_roads
    Aq = Tinv @ model.A @ T
    rows = slice(ndof, n)
    c = np.zeros(n)
    du = 0.0
    dw = np.zeros(m) if d.road is None else np.asarray(d.road, dtype=float).copy()
    dwd = np.zeros(m)
    if d.pos is not None:
        c[:ndof] += d.pos
    if d.vel is not None:
        c[ndof:] += d.vel
    if d.acc is not None:
        c += d.acc @ Aq[rows]
        du += float(d.acc @ (Tinv @ model.B_u)[rows, 0])
        dw += d.acc @ (Tinv @ model.B_w)[rows]
        dwd += d.acc @ (Tinv @ model.B_wd)[rows]
    return c @ Tinv, du, dw, dwd


#: Bounds of a sensor's noise density [unit/sqrt(Hz)]: 1e-12 keeps rho^2 (and the
#: Kalman filter's R) far from underflow; the filter is solved for unit-diagonal
#: outputs, so any spread between the sensors inside the bounds is solvable.
MIN_NOISE_DENSITY = 1e-12
MAX_NOISE_DENSITY = 1e6


def _check_density(name: str, rho: float) -> float:
    if not (math.isfinite(rho) and rho > 0):
        raise SensorError(
            f"sensor {name}: noise_density must be finite and > 0 (got {rho!r}); "
            "a noiseless sensor makes the Kalman filter singular"
        )
    if rho > MAX_NOISE_DENSITY:
        raise SensorError(
            f"sensor {name}: noise_density {rho:g} exceeds the limit {MAX_NOISE_DENSITY:g}"
        )
    if rho < MIN_NOISE_DENSITY:
        raise SensorError(
            f"sensor {name}: noise_density {rho:g} is below the limit {MIN_NOISE_DENSITY:g} "
            "(its variance would underflow)"
        )
    return float(rho)


def measurement(model: StateSpaceModel, sensors: Sequence[SensorSpec | str]) -> Measurement:
    """The measurement rows and noise of the chosen sensors.

    Parameters
    ----------
    model : StateSpaceModel
    sensors : sequence of SensorSpec or str
        Catalogue names (:func:`sensor_catalog`) or ``"state:<name>"``
        (an ideal state sensor, which needs an explicit density).

    Returns
    -------
    Measurement

    Raises
    ------
    SensorError
        Unknown or repeated name, no sensor, a density that is not finite
        and positive, or an ideal sensor without a density.

    Examples
    --------
    >>> from core.models.vehicles import quarter_car
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> m = measurement(quarter_car(PAPER_QUARTER_CAR), ["body_acceleration", "axle_acceleration"])
    >>> m.feeds_road_velocity.tolist()
    [False, True]
    """
    specs = [SensorSpec(s) if isinstance(s, str) else s for s in sensors]
    if not specs:
        raise SensorError("sensors: choose at least one sensor")
    if len(specs) > 64:
        raise SensorError(f"sensors: {len(specs)} given, the limit is 64")
    seen: set[str] = set()
    defs = {d.name: d for d in _catalog_defs(model)}
    names: list[str] = []
    units: list[str] = []
    kinds: list[str] = []
    sources: list[str] = []
    rows: list[tuple[Array, float, Array, Array]] = []
    dens: list[float] = []
    for s in specs:
        if s.name in seen:
            raise SensorError(f"sensors: {s.name} is listed twice")
        seen.add(s.name)
        if s.name.startswith("state:"):
            state = s.name.removeprefix("state:")
            if state not in model.state_names:
                raise SensorError(
                    f"sensor {s.name}: unknown state; {model.name} has {list(model.state_names)}"
                )
            if s.noise_density is None:
                raise SensorError(f"sensor {s.name}: an ideal sensor needs a noise_density")
            c = np.zeros(model.n_states)
            c[model.state_names.index(state)] = 1.0
            rows.append((c, 0.0, np.zeros(model.n_roads), np.zeros(model.n_roads)))
            kind: SensorKind = "ideal"
            unit = "state unit"
        elif s.name in defs:
            d = defs[s.name]
            rows.append(_row(model, d))
            kind, unit = d.kind, d.unit
        else:
            raise SensorError(
                f"sensor {s.name}: unknown; {model.name} has {sorted(defs)} or 'state:<state name>'"
            )
        rho = _DEFAULT_DENSITY[kind] if s.noise_density is None else s.noise_density
        dens.append(_check_density(s.name, rho))
        names.append(s.name)
        units.append(unit)
        kinds.append(kind)
        sources.append(_SOURCE[kind] if s.noise_density is None else "given by the user")
    return Measurement(
        names=tuple(names),
        units=tuple(units),
        kinds=tuple(kinds),
        sources=tuple(sources),
        C=np.array([r[0] for r in rows]),
        D_u=np.array([[r[1]] for r in rows]),
        D_w=np.array([r[2] for r in rows]),
        D_wd=np.array([r[3] for r in rows]),
        noise_density=np.array(dens),
    )
