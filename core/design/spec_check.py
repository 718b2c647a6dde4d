"""Does a design meet its specs? Measured on the responses the specs are defined on.

One definition per spec (README "Conventions and choices"), each judged on
its own, named scenario:

=======================  ===========================================  ==========
spec (DesignSpecs)       metric (core.simulation.metric_registry)                scenario
=======================  ===========================================  ==========
``overshoot_pct``        ``body_position_overshoot_pct`` (vs step)    step
``settling_time_s``      ``body_position_settling_time_s`` (vs step)  step
``steady_state_error``   ``body_position_steady_state_error_pct``     step
``max_force_n``          ``force_peak_n``                             step
``rms_body_accel_m_s2``  ``body_accel_rms_m_s2``                      comfort
``working_space_m``      ``working_space_peak_m``                     comfort
=======================  ===========================================  ==========

The *step* scenario is a 1 m road step on the vehicle's step grid (the
paper's Table 3 test); the *comfort* scenario is the one the GA judges F1
and F2 on (:attr:`core.models.vehicles.Vehicle.ga_scenario`): a 3 cm step on the
quarter-car, the paper's bump road on the half-car. Every value is a metric
of the one evaluation kernel, so what this module reports is what the tables
show. :func:`check_specs` evaluates a whole batch of gains at once (the FSFB
search uses it); :func:`check_design` one gain, with its feasibility verdict.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt

from core.base.errors import SimulationError
from core.base.memo import LRU, digest
from core.design.feasibility import Feasibility, FeasibilityIssue, assess, closed_loop_conditioning
from core.models.loop import closed_loop_matrix, stack_closed_loops
from core.models.model import StateSpaceModel
from core.models.params import CostWeights, DesignSpecs, StepRoad
from core.models.vehicles import vehicle as vehicle_of_name
from core.simulation.evaluation import SINGLE_LOOP_PATH, evaluate, evaluate_columns, finite_or_none
from core.simulation.scenario import Scenario, vehicle_scenario

__all__ = [
    "SPEC_METRICS",
    "SpecCheck",
    "SpecViolation",
    "check_design",
    "check_specs",
    "judge_rows",
    "spec_scenarios",
]

Array = npt.NDArray[np.float64]

#: Each spec: (the metric it limits, the scenario it is judged on, unit, label).
SPEC_METRICS: dict[str, tuple[str, str, str, str]] = {
    "overshoot_pct": ("body_position_overshoot_pct", "step", "%", "Mp vs step"),
    "settling_time_s": ("body_position_settling_time_s", "step", "s", "Ts (2 % of the step)"),
    "steady_state_error_pct": (
        "body_position_steady_state_error_pct",
        "step",
        "%",
        "steady-state error",
    ),
    "max_force_n": ("force_peak_n", "step", "N", "peak actuator force"),
    "rms_body_accel_m_s2": ("body_accel_rms_m_s2", "comfort", "m/s^2", "RMS body acceleration"),
    "working_space_m": ("working_space_peak_m", "comfort", "m", "peak working space"),
}


def spec_scenarios(vehicle: str) -> dict[str, Scenario]:
    """The step and comfort scenarios of ``vehicle`` (see the module docstring)."""
    return dict(_spec_scenarios(vehicle))


@lru_cache(maxsize=16)
def _spec_scenarios(vehicle: str) -> dict[str, Scenario]:
    """:func:`spec_scenarios`, built once per vehicle (a response reads them four times)."""
    v = vehicle_of_name(vehicle)
    step = Scenario(
        name="step",
        road=StepRoad(amplitude_m=1.0),
        grid=v.step_grid,
        description=f"1 m road step, {v.step_grid.duration_s:g} s on {v.step_grid.dt_s * 1e3:g} ms",
    )
    ga = vehicle_scenario(vehicle)
    if ga.kind == "step":
        comfort = Scenario(
            name="comfort",
            road=StepRoad(amplitude_m=ga.comfort_amplitude_m),
            grid=ga.grid,
            description=f"{ga.comfort_amplitude_m * 100:g} cm road step, {ga.duration_s:g} s "
            f"on {ga.dt_s * 1e3:g} ms (the GA's F1 and F2)",
        )
    else:
        comfort = Scenario(
            name="comfort",
            road=ga.road,
            grid=ga.grid,
            description=f"the paper's bump road ({ga.road.n_bumps} bumps of "
            f"{ga.road.height_m:g} m), {ga.duration_s:g} s on {ga.dt_s * 1e3:g} ms",
        )
    return {"step": step, "comfort": comfort}


@dataclass(frozen=True)
class SpecViolation:
    """A spec the design misses: the achieved value, the limit and why."""

    spec: str
    value: float | None
    limit: float
    reason: str

    def to_json(self) -> dict[str, object]:
        """``{"spec", "value", "limit", "reason"}`` (``value`` None: not reached at all)."""
        return {"spec": self.spec, "value": self.value, "limit": self.limit, "reason": self.reason}


@dataclass(frozen=True)
class SpecCheck:
    """One design against its specs.

    Attributes
    ----------
    achieved : dict of str to float or None
        Each spec's achieved value, keyed as the spec (``None``: not
        reached, e.g. a response that never settles within the band).
    violations : list of SpecViolation
    feasibility : Feasibility
    step_metrics, comfort_metrics : dict
        Every kernel metric on the two scenarios.
    scenarios : dict of str to Scenario
    """

    achieved: dict[str, float | None]
    violations: list[SpecViolation]
    feasibility: Feasibility
    step_metrics: dict[str, float | None]
    comfort_metrics: dict[str, float | None]
    scenarios: dict[str, Scenario]

    @property
    def meets_specs(self) -> bool:
        """Every spec met."""
        return not self.violations

    def to_json(self) -> dict[str, object]:
        """The API's keys: achieved, meets_specs, violations, feasibility, spec_scenarios."""
        return {
            "achieved": dict(self.achieved),
            "meets_specs": self.meets_specs,
            "violations": [v.to_json() for v in self.violations],
            "feasibility": self.feasibility.to_json(),
            "spec_scenarios": {
                k: {"scenario": SPEC_METRICS[k][1], "metric": SPEC_METRICS[k][0]}
                for k in SPEC_METRICS
            }
            | {"definitions": {n: s.to_json() for n, s in self.scenarios.items()}},
        }


def _limit(specs: DesignSpecs, spec: str) -> float:
    return float(getattr(specs, spec))


def check_specs(
    model: StateSpaceModel,
    vehicle: str,
    K: npt.ArrayLike,
    specs: DesignSpecs,
    *,
    weights: CostWeights | None = None,
    comfort: bool = True,
) -> tuple[dict[str, Array], dict[str, Array], Array]:
    """The spec metrics of a batch of gains ``K`` (N, 1, n) on their scenarios.

    Returns ``(achieved, margin, stable)``: for each spec the achieved values
    (N,) (NaN where not simulated, inf where never reached), the normalised
    margin ``value / limit - 1`` (<= 0 met; inf not reached) and stability.
    With ``comfort=False`` only the step specs are evaluated (the search's
    inner loop; the comfort ones are checked on its result).
    """
    Kb = np.asarray(K, dtype=float).reshape(-1, 1, model.n_states)
    sc = spec_scenarios(vehicle)
    groups: dict[str, list[str]] = {}
    for key, scen, _, _ in SPEC_METRICS.values():
        if scen == "comfort" and not comfort:
            continue
        groups.setdefault(scen, []).append(key)
    achieved: dict[str, Array] = {}
    stable = np.ones(Kb.shape[0], dtype=bool)
    for scen, keys in groups.items():
        s = sc[scen]
        values, ok = evaluate_columns(
            model, stack_closed_loops(model, Kb), s.road, s.grid, keys, weights=weights
        )
        stable &= ok
        for spec, (key, sscen, _, _) in SPEC_METRICS.items():
            if sscen == scen:
                achieved[spec] = values[key]
    margin = {}
    for spec, x in achieved.items():
        lim = _limit(specs, spec)
        m = np.where(np.isnan(x), np.inf, x / lim - 1.0) if lim > 0 else np.where(x > 0, np.inf, 0)
        margin[spec] = np.where(stable, m, np.inf)
    return achieved, margin, stable


def _reason(spec: str, value: float | None, limit: float, vehicle: str) -> str:
    _, scen, unit, label = SPEC_METRICS[spec]
    where = spec_scenarios(vehicle)[scen].description
    if value is None:
        if spec == "settling_time_s":
            return (
                f"{label}: the response does not stay within 2 % of the step by the end of {where}"
            )
        return f"{label}: not reached on {where}"
    return f"{label} {value:.4g} {unit} exceeds {limit:.4g} {unit} on {where}"


def _check_keys(model: StateSpaceModel) -> dict[str, list[str]]:
    """The metrics a spec check reads on each scenario: the specs' own, the peak force
    (:func:`core.design.feasibility.assess`) and each tyre's lift-off (judged on the road)."""
    keys: dict[str, list[str]] = {"step": ["force_peak_n"], "comfort": []}
    for key, scen, _, _ in SPEC_METRICS.values():
        keys[scen].append(key)
    for n in model.output_names:
        if n.startswith("tyre_deflection"):
            sfx = n.removeprefix("tyre_deflection")
            keys["comfort"] += [f"tyre_load{sfx}_liftoff_time_s", f"tyre_load{sfx}_max_rel"]
    return {k: list(dict.fromkeys(v)) for k, v in keys.items()}


@dataclass(frozen=True)
class _Rows:
    """What a spec check of one gain computes, before any spec is read.

    ``rows``: the metrics each spec scenario needs; ``diverged``: a message per scenario
    whose response diverged; ``poles`` and ``conditioning``: the closed loop's
    (:func:`core.design.feasibility.closed_loop_conditioning`), for the feasibility verdict.
    """

    rows: dict[str, dict[str, float | None]]
    diverged: tuple[str, ...]
    poles: npt.NDArray[np.complex128]
    conditioning: tuple[float, float]


#: A design's metric rows on its spec scenarios. They depend on the model, the gain and the
#: cost weights only, not on the specs or on the road a response is asked for, and the
#: dashboard asks again for the same designs (a spec edited, a tab shown, a design compared).
_ROWS: LRU[bytes, _Rows] = LRU(256)


def _scenario_rows(
    model: StateSpaceModel,
    vehicle: str,
    K: Array,
    weights: CostWeights | None,
    controller: str,
    known: Mapping[str, Mapping[str, float | None]] | None = None,
) -> _Rows:
    """The metrics each spec scenario needs, a message per scenario that diverged, and
    the closed loop's poles and conditioning (kept: see :data:`_ROWS`).

    ``known``: rows of scenarios already evaluated for this gain (a response on the
    step scenario itself), taken as they are where they hold every metric needed.
    """

    def compute() -> _Rows:
        cl = stack_closed_loops(model, K[None])
        needed = _check_keys(model)
        rows: dict[str, dict[str, float | None]] = {}
        diverged: list[str] = []
        for name, s in spec_scenarios(vehicle).items():
            given = (known or {}).get(name)
            if given is not None and all(k in given for k in needed[name]):
                rows[name] = {k: given[k] for k in needed[name]}
                continue
            try:
                with np.errstate(all="ignore"):
                    ev = evaluate(
                        model, cl, s.road, s.grid, weights=weights, metrics=needed[name],
                        path=SINGLE_LOOP_PATH,
                    )  # fmt: skip
                rows[name] = ev.row(0)
            except SimulationError as exc:
                rows[name] = {}
                diverged.append(f"{controller}: on the {s.description}: {exc}")
        Acl = closed_loop_matrix(model, K)
        finite = bool(np.all(np.isfinite(Acl)))
        poles = np.asarray(np.linalg.eigvals(Acl) if finite else [np.nan], dtype=np.complex128)
        poles.flags.writeable = False
        return _Rows(rows, tuple(diverged), poles, closed_loop_conditioning(model, K))

    w = (weights or CostWeights()).model_dump_json()
    key = digest([model.fingerprint, vehicle, K, w, controller])
    kept = _ROWS.get_or_compute(key, compute)
    return _Rows(
        {k: dict(v) for k, v in kept.rows.items()}, kept.diverged, kept.poles, kept.conditioning
    )


def check_design(
    model: StateSpaceModel,
    vehicle: str,
    K: npt.ArrayLike,
    specs: DesignSpecs,
    *,
    weights: CostWeights | None = None,
    controller: str = "the design",
    known: Mapping[str, Mapping[str, float | None]] | None = None,
) -> SpecCheck:
    """One gain against ``specs``: achieved values, violations and the feasibility verdict.

    The gain's metric rows are kept for the last 256 designs (they do not depend on
    ``specs``): a design asked for again is judged without being simulated again.
    ``known``: a scenario's metrics of this gain already computed by the kernel (the
    response of a request on the 1 m step itself, ``{"step": metrics}``), used instead
    of simulating that scenario again.
    """
    Kr = np.atleast_2d(np.asarray(K, dtype=float))
    kept = _scenario_rows(model, vehicle, Kr, weights, controller, known)
    rows = kept.rows
    verdict = assess(
        model,
        Kr,
        rows["step"],
        max_force_n=specs.max_force_n,
        road_metrics=rows["comfort"],
        controller=controller,
        poles=kept.poles,
        conditioning=kept.conditioning,
    )
    if kept.diverged:
        extra = tuple(FeasibilityIssue("ill_conditioned", m) for m in kept.diverged)
        verdict = Feasibility(verdict.issues + extra)
    return judge_rows(vehicle, specs, rows["step"], rows["comfort"], verdict)


def judge_rows(
    vehicle: str,
    specs: DesignSpecs,
    step: Mapping[str, float | None],
    comfort: Mapping[str, float | None],
    feasibility: Feasibility,
) -> SpecCheck:
    """``specs`` judged on a design's metrics on the step and comfort scenarios.

    The one place a spec meets its metric (:data:`SPEC_METRICS`), whichever
    controller produced the rows: :func:`check_design` for state feedback,
    :func:`core.output_feedback.designs.assess_design` for output feedback. A metric
    that is missing (the loop was not simulated) or not finite misses its spec.
    """
    rows = {"step": step, "comfort": comfort}
    achieved: dict[str, float | None] = {}
    violations: list[SpecViolation] = []
    for spec, (key, scen, _, _) in SPEC_METRICS.items():
        raw = rows[scen].get(key)
        value = None if raw is None or not math.isfinite(raw) else float(raw)
        achieved[spec] = value
        limit = _limit(specs, spec)
        if value is None or value > limit:
            violations.append(
                SpecViolation(spec, value, limit, _reason(spec, value, limit, vehicle))
            )
    return SpecCheck(
        achieved=achieved,
        violations=violations,
        feasibility=feasibility,
        step_metrics=dict(step),
        comfort_metrics=dict(comfort),
        scenarios=spec_scenarios(vehicle),
    )


def achieved_json(check: SpecCheck) -> Mapping[str, float | None]:
    """The achieved values with JSON-able floats."""
    return {k: finite_or_none(v) if v is not None else None for k, v in check.achieved.items()}
