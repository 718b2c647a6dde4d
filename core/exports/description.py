"""A design as a self-contained description, its engine metrics, and its export.

A :class:`DesignDescription` holds everything that defines a design: the
vehicle and its full resolved parameters, the controller as matrices (a
static gain ``K``; or a dynamic controller ``(Ac, Bc, Cc, Dc)``, continuous,
or discrete with its sample time, delay and anti-windup column ``Bu``), the
sensors (names and noise densities), the scenario (road, grid, noise seed)
and the actuator's force limit. From it:

* :func:`engine_metrics`: the scenario metrics of :mod:`core.output_feedback.loop_metrics`
  computed by the engine (the numbers every export must reproduce);
* :func:`design_json`: the description as JSON (the ``"json"`` export of
  :func:`core.exports.files.export_design`);
* :func:`description_from_json`: the description back from its JSON.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import TypeAdapter

from core.base.errors import DesignError
from core.models.loop import StateFeedback, closed_loop
from core.models.model import StateSpaceModel
from core.models.params import HalfCarParams, QuarterCarParams, StepRoad, TimeGrid
from core.models.roads import Road, road_profile
from core.models.sensors import Measurement, SensorSpec, measurement
from core.models.vehicles import HALF_CAR, QUARTER_CAR, VehicleName, half_car, quarter_car
from core.numerics.foh import foh_trajectories
from core.output_feedback.discrete import DiscreteController, SampledLaw, run_sampled_law
from core.output_feedback.loop_metrics import scenario_metrics
from core.output_feedback.lqg import OutputFeedback
from core.output_feedback.noisy_response import noisy_loop_response
from core.simulation.evaluation import dc_gain
from core.simulation.scenario import Scenario

__all__ = [
    "FORMAT_VERSION",
    "ControllerMatrices",
    "DesignDescription",
    "ExportError",
    "ExportFormat",
    "Scenario",
    "build_measurement",
    "describe",
    "description_from_json",
    "description_model",
    "design_json",
    "engine_metrics",
    "identifier",
]

Array = npt.NDArray[np.float64]
ExportFormat = Literal["python", "matlab", "c", "json"]
ControllerKind = Literal["state_feedback", "continuous", "discrete"]

#: Version of the JSON layout.
FORMAT_VERSION = 1

_ROAD_ADAPTER: TypeAdapter[Road] = TypeAdapter(Road)


class ExportError(DesignError):
    """A design cannot be exported as asked (unknown format, bad description)."""


@dataclass(frozen=True, eq=False)
class ControllerMatrices:
    """The controller of a design as matrices.

    ``kind="state_feedback"``: ``u = -K x`` on the physical state (``Q``,
    ``R`` kept when it is an LQR, so that MATLAB can recompute it).
    ``kind="continuous"``: ``xc' = Ac xc + Bc y``, ``u = Cc xc + Dc y``.
    ``kind="discrete"``: ``xi[k+1] = Ac xi + Bc y[k] + Bu (u_applied - u[k])``,
    ``u[k] = Cc xi + Dc y[k]``, sample time ``dt`` [s], ``u[k]`` applied
    ``delay_samples`` later.
    """

    kind: ControllerKind
    K: Array | None = None
    Q: Array | None = None
    R: Array | None = None
    Ac: Array | None = None
    Bc: Array | None = None
    Cc: Array | None = None
    Dc: Array | None = None
    Bu: Array | None = None
    dt: float | None = None
    delay_samples: int = 0
    method: str = ""

    def law(self) -> tuple[Array, Array, Array, Array]:
        """``(Ac, Bc, Cc, Dc)``; raises :class:`ExportError` for a static gain."""
        if self.Ac is None or self.Bc is None or self.Cc is None or self.Dc is None:
            raise ExportError(f"a {self.kind} controller has no (Ac, Bc, Cc, Dc)")
        return self.Ac, self.Bc, self.Cc, self.Dc

    def sampled(self) -> SampledLaw:
        """The discrete law with its timing."""
        Ac, Bc, Cc, Dc = self.law()
        if self.dt is None:
            raise ExportError("a discrete controller needs its sample time dt")
        Bu = np.zeros((Ac.shape[0], 1)) if self.Bu is None else self.Bu
        return SampledLaw(Ac, Bc, Cc, Dc, Bu, self.dt, self.delay_samples)


@dataclass(frozen=True, eq=False)
class DesignDescription:
    """Everything needed to rebuild, simulate and export a design.

    Attributes
    ----------
    name : str
    vehicle : VehicleName
        A name of the vehicle registry (:mod:`core.models.vehicles`).
    params : dict of str to float
        The full resolved parameters (``QuarterCarParams`` / ``HalfCarParams``).
    controller : ControllerMatrices
    sensors : tuple of SensorSpec
        Empty for state feedback; otherwise names with their densities.
    scenario : Scenario
    max_force_n : float
        Actuator force limit [N] (the C code saturates at it).
    design : dict
        How the design was made (weights, sensors, methods): free-form, JSON-able.
    """

    name: str
    vehicle: VehicleName
    params: dict[str, float]
    controller: ControllerMatrices
    sensors: tuple[SensorSpec, ...]
    scenario: Scenario
    max_force_n: float
    design: dict[str, Any] = field(default_factory=dict)


def identifier(name: str) -> str:
    """A C/MATLAB-safe identifier from a design name (letters, digits, ``_``).

    Examples
    --------
    >>> identifier("LQG 200 Hz / front")
    'lqg_200_hz_front'
    """
    s = re.sub(r"[^0-9a-zA-Z]+", "_", name).strip("_").lower() or "design"
    return s if s[0].isalpha() else f"d_{s}"


def description_model(desc: DesignDescription) -> StateSpaceModel:
    """The vehicle model of a description, rebuilt from its parameters."""
    if desc.vehicle == QUARTER_CAR:
        return quarter_car(QuarterCarParams(**desc.params))
    if desc.vehicle == HALF_CAR:
        return half_car(HalfCarParams(**desc.params))
    raise ExportError(f"vehicle must be {QUARTER_CAR!r} or {HALF_CAR!r}, got {desc.vehicle!r}")


def build_measurement(desc: DesignDescription, model: StateSpaceModel) -> Measurement | None:
    """The sensors of a description (``None`` for state feedback)."""
    if desc.controller.kind == "state_feedback":
        return None
    return measurement(model, desc.sensors)


def _specs(meas: Measurement) -> tuple[SensorSpec, ...]:
    return tuple(
        SensorSpec(n, float(r)) for n, r in zip(meas.names, meas.noise_density, strict=True)
    )


def describe(
    name: str,
    model: StateSpaceModel,
    params: QuarterCarParams | HalfCarParams,
    controller: StateFeedback | OutputFeedback | DiscreteController,
    scenario: Scenario,
    *,
    max_force_n: float,
    design: Mapping[str, Any] | None = None,
) -> DesignDescription:
    """The description of an engine design (state feedback, LQG/static, discrete).

    Parameters
    ----------
    name : str
    model : StateSpaceModel
        Built from ``params``.
    params : QuarterCarParams or HalfCarParams
    controller : StateFeedback, OutputFeedback or DiscreteController
    scenario : Scenario
    max_force_n : float
        Must be finite and > 0.
    design : mapping, optional
        Provenance (weights, sensors, method) recorded in the JSON.

    Returns
    -------
    DesignDescription
    """
    if not (math.isfinite(max_force_n) and max_force_n > 0):
        raise ExportError(f"max_force_n must be finite and > 0, got {max_force_n!r}")
    sensors: tuple[SensorSpec, ...] = ()
    if isinstance(controller, StateFeedback):
        cm = ControllerMatrices(
            "state_feedback", K=controller.K, Q=controller.Q, R=controller.R, method=controller.kind
        )
    elif isinstance(controller, OutputFeedback):
        cm = ControllerMatrices(
            "continuous",
            K=controller.K,
            Ac=controller.Ac,
            Bc=controller.Bc,
            Cc=controller.Cc,
            Dc=controller.Dc,
            method=controller.kind,
        )
        sensors = _specs(controller.measurement)
    else:
        cm = ControllerMatrices(
            "discrete",
            K=controller.K,
            Ac=controller.Ac,
            Bc=controller.Bc,
            Cc=controller.Cc,
            Dc=controller.Dc,
            Bu=controller.Bu,
            dt=controller.dt,
            delay_samples=controller.delay_samples,
            method=controller.method,
        )
        sensors = _specs(controller.estimator.measurement)
    return DesignDescription(
        name=name,
        vehicle=QUARTER_CAR if model.name == QUARTER_CAR else HALF_CAR,
        params={k: float(v) for k, v in params.model_dump().items()},
        controller=cm,
        sensors=sensors,
        scenario=scenario,
        max_force_n=float(max_force_n),
        design=dict(design or {}),
    )


def engine_metrics(desc: DesignDescription) -> dict[str, float | None]:
    """The scenario metrics of a description, computed by the engine.

    State feedback: :func:`core.models.loop.closed_loop` and
    :func:`core.numerics.foh.foh_trajectories`; continuous output feedback:
    :func:`core.output_feedback.noisy_response.noisy_loop_response`; discrete:
    :func:`core.output_feedback.discrete.run_sampled_law`. The scenario's noise seed
    applies to the sensors (state feedback has none).
    """
    model = description_model(desc)
    meas = build_measurement(desc, model)
    sc = desc.scenario
    c = desc.controller
    step = sc.road.amplitude_m if isinstance(sc.road, StepRoad) else None
    if c.kind == "state_feedback":
        assert c.K is not None
        cl = closed_loop(model, c.K)
        t = np.arange(sc.grid.n_points, dtype=np.float64) * np.float64(sc.grid.dt_s)
        w = road_profile(sc.road, t, model.axle_positions_m)
        Y = foh_trajectories(cl.A[None], cl.B[None], cl.C[None], cl.D[None], w, sc.grid.dt_s)[0]
        outputs = dict(zip(model.output_names, Y, strict=True))
        ib = model.output_index("body_position")
        yf = float(dc_gain(cl)[ib] @ w[0]) if step is not None else None
        return scenario_metrics(t, outputs, step_amplitude_m=step, body_final_m=yf)
    assert meas is not None
    if c.kind == "continuous":
        r = noisy_loop_response(model, meas, c.law(), sc.road, sc.grid, seed=sc.noise_seed)
    else:
        rs = run_sampled_law(model, meas, c.sampled(), sc.road, sc.grid, seed=sc.noise_seed)
        return {k: rs.metrics[k] for k in _METRIC_KEYS}  # type: ignore[misc]
    return {k: r.metrics[k] for k in _METRIC_KEYS}  # type: ignore[misc]


_METRIC_KEYS = (
    "force_peak_n",
    "working_space_peak_m",
    "body_accel_rms_m_s2",
    "body_accel_peak_m_s2",
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "body_position_steady_state_error_pct",
)


def _arr(a: Array | None) -> list[list[float]] | None:
    return None if a is None else np.asarray(a, dtype=float).tolist()


def design_json(desc: DesignDescription) -> dict[str, Any]:
    """Everything needed to rebuild the design, as plain JSON-able data.

    Layout (``format_version`` 1)::

        {"format": "suspension-studio/design", "format_version": 1,
         "name", "vehicle", "params": {field: value},
         "controller": {"kind", "method", "K", "Q", "R", "Ac", "Bc", "Cc",
                        "Dc", "Bu", "dt_s", "delay_samples"},
         "sensors": [{"name", "noise_density"}],
         "scenario": {"road": {...kind...}, "grid": {"duration_s", "dt_s"},
                      "noise_seed"},
         "max_force_n", "design": {...}, "metrics": {...}}

    ``metrics`` are :func:`engine_metrics`, for checking a rebuild.
    """
    c = desc.controller
    return {
        "format": "suspension-studio/design",
        "format_version": FORMAT_VERSION,
        "name": desc.name,
        "vehicle": desc.vehicle,
        "params": dict(desc.params),
        "controller": {
            "kind": c.kind,
            "method": c.method,
            "K": _arr(c.K),
            "Q": _arr(c.Q),
            "R": _arr(c.R),
            "Ac": _arr(c.Ac),
            "Bc": _arr(c.Bc),
            "Cc": _arr(c.Cc),
            "Dc": _arr(c.Dc),
            "Bu": _arr(c.Bu),
            "dt_s": c.dt,
            "delay_samples": c.delay_samples,
            "convention": _CONVENTION[c.kind],
        },
        "sensors": [{"name": s.name, "noise_density": s.noise_density} for s in desc.sensors],
        "scenario": {
            "road": desc.scenario.road.model_dump(),
            "grid": desc.scenario.grid.model_dump(),
            "noise_seed": desc.scenario.noise_seed,
        },
        "max_force_n": desc.max_force_n,
        "design": desc.design,
        "metrics": engine_metrics(desc),
    }


_CONVENTION = {
    "state_feedback": "u = -K x on the model's physical state",
    "continuous": "xc' = Ac xc + Bc y; u = Cc xc + Dc y",
    "discrete": (
        "u[k] = Cc xi + Dc y[k]; xi[k+1] = Ac xi + Bc y[k] + Bu (u_applied - u[k]); "
        "u[k] written delay_samples after y[k] was sampled; y[k] sees the force held before t_k"
    ),
}


def _opt(data: Mapping[str, Any], key: str) -> Array | None:
    v = data.get(key)
    return None if v is None else np.atleast_2d(np.asarray(v, dtype=float))


def description_from_json(data: Mapping[str, Any] | str) -> DesignDescription:
    """A description back from :func:`design_json` (a dict or its JSON text).

    Raises
    ------
    ExportError
        Not a design of this format.
    """
    d = json.loads(data) if isinstance(data, str) else data
    if d.get("format") != "suspension-studio/design" or d.get("format_version") != 1:
        raise ExportError("not a suspension-studio/design of format_version 1")
    c = d["controller"]
    cm = ControllerMatrices(
        kind=c["kind"],
        K=_opt(c, "K"),
        Q=_opt(c, "Q"),
        R=_opt(c, "R"),
        Ac=_opt(c, "Ac") if c.get("Ac") is not None else None,
        Bc=_opt(c, "Bc"),
        Cc=_opt(c, "Cc"),
        Dc=_opt(c, "Dc"),
        Bu=_opt(c, "Bu"),
        dt=c.get("dt_s"),
        delay_samples=int(c.get("delay_samples", 0)),
        method=c.get("method", ""),
    )
    cm = _fix_empty(cm)
    sc = d["scenario"]
    return DesignDescription(
        name=d["name"],
        vehicle=d["vehicle"],
        params={k: float(v) for k, v in d["params"].items()},
        controller=cm,
        sensors=tuple(SensorSpec(s["name"], s["noise_density"]) for s in d["sensors"]),
        scenario=Scenario(
            road=_ROAD_ADAPTER.validate_python(sc["road"]),
            grid=TimeGrid(**sc["grid"]),
            noise_seed=sc.get("noise_seed"),
        ),
        max_force_n=float(d["max_force_n"]),
        design=dict(d.get("design", {})),
    )


def _fix_empty(cm: ControllerMatrices) -> ControllerMatrices:
    """Static output feedback has no controller states: restore the (0, .) shapes."""
    if cm.kind == "state_feedback" or cm.Dc is None:
        return cm
    p = cm.Dc.shape[1]
    nc = 0 if cm.Ac is None or cm.Ac.size == 0 else cm.Ac.shape[0]
    if nc:
        return cm
    return ControllerMatrices(
        kind=cm.kind,
        K=cm.K,
        Q=cm.Q,
        R=cm.R,
        Ac=np.zeros((0, 0)),
        Bc=np.zeros((0, p)),
        Cc=np.zeros((1, 0)),
        Dc=cm.Dc,
        Bu=cm.Bu,
        dt=cm.dt,
        delay_samples=cm.delay_samples,
        method=cm.method,
    )
