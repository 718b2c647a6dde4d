"""The engine's entry points: one specification in, one result out.

A client (the service, the CLI, a benchmark) describes what it wants as data
(:class:`SimulationSpec`: vehicle, parameter overrides, controller spec,
scenario, evaluation weights) and gets back one :class:`SimulationResult`.
Everything between (parameters, model, controller design, simulation,
metrics, warnings) happens here, so no client repeats it. Errors are
:class:`core.base.errors.EngineError` located at the field of the spec they
concern (``params.sprung_mass``, ``controller.K``, ``scenario.dt_s``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from core.base.errors import EngineError, ScenarioError
from core.design.controllers import (
    AnyControllerSpec,
    OutputFeedbackSpec,
    PassiveSpec,
    design_controller,
)
from core.design.fsfb_search import SpecPlacement
from core.design.kinds import controller_kind
from core.design.spec_check import check_design, judge_rows, spec_scenarios
from core.models.loop import StateFeedback
from core.models.model import (
    RankReport,
    StateSpaceModel,
    controllability,
    modes,
    observability,
    transfer_function,
)
from core.models.params import (
    CostWeights,
    DesignSpecs,
    TimeGrid,
)
from core.models.presets import PAPER_SPECS
from core.models.roads import Road
from core.models.vehicles import DEFAULT_VEHICLE, Params, Vehicle, VehicleName, vehicle
from core.output_feedback import designs as ofb
from core.simulation.response import Response, simulate
from core.simulation.scenario import ScenarioSpec

__all__ = [
    "SimulationResult",
    "SimulationSpec",
    "controller_report",
    "describe_model",
    "output_feedback_report",
    "planned_grid",
    "resolve",
    "run_simulation",
]

T = TypeVar("T")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


def _passive() -> PassiveSpec:
    return PassiveSpec(kind="passive")


class SimulationSpec(_Strict):
    """One simulation: vehicle and parameter overrides, controller, scenario, what to return."""

    vehicle: VehicleName = DEFAULT_VEHICLE
    params: dict[str, float] | None = Field(
        default=None,
        max_length=64,
        description="Overrides of the vehicle's preset parameters (see /api/presets for the "
        "names, units and limits); validated against QuarterCarParams / HalfCarParams",
    )
    controller: AnyControllerSpec = Field(default_factory=_passive)
    scenario: ScenarioSpec = Field(default_factory=ScenarioSpec)
    outputs: list[str] | None = Field(
        default=None, max_length=32, description="Outputs to return (default: all)"
    )
    cost_weights: CostWeights = Field(default_factory=CostWeights)
    specs: DesignSpecs | None = Field(
        default=None,
        description="The specs the answer's spec_check and feasibility judge the design "
        "against (default: an FSFB's own specs, else the paper's)",
    )


def _located(prefix: str, fn: Callable[[], T]) -> T:
    """``fn()``, with an engine error located below ``prefix``."""
    try:
        return fn()
    except EngineError as exc:
        raise exc.at(prefix) from None


def resolve(
    vehicle_name: str, overrides: dict[str, float] | None
) -> tuple[Vehicle, Params, StateSpaceModel]:
    """The vehicle, its validated parameters and its (cached) model.

    Raises
    ------
    ParameterError
        A parameter out of range or unknown, located at ``params.<field>``.
    """
    v = vehicle(vehicle_name)
    params = v.params(overrides)
    return v, params, v.model(params)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """What :func:`run_simulation` computed.

    Attributes
    ----------
    spec : SimulationSpec
    vehicle : Vehicle
    params : QuarterCarParams | HalfCarParams
        The full resolved parameters (preset plus overrides).
    model : StateSpaceModel
    controller : StateFeedback or OutputFeedbackDesign
    road : Road
    grid : TimeGrid
    response : Response
    report : dict
        :func:`controller_report`: the feasibility verdict and the specs
        (the controller's own for an FSFB from specs, else the paper's)
        judged on their scenarios.
    output_feedback : dict, optional
        Output feedback only: what the controller saw and did
        (:attr:`core.output_feedback.designs.OutputFeedbackRun.samples`).
    """

    spec: SimulationSpec
    vehicle: Vehicle
    params: Params
    model: StateSpaceModel
    controller: StateFeedback | ofb.OutputFeedbackDesign
    road: Road
    grid: TimeGrid
    response: Response
    report: dict[str, Any]
    output_feedback: dict[str, Any] | None = None

    def to_json(self) -> dict[str, Any]:
        """The answer: time series (numpy arrays), metrics, warnings, controller, scenario."""
        r = self.response
        return {
            "vehicle": self.vehicle.name,
            "params": self.params.model_dump(),
            "t": r.t,
            "road": {n: r.road[:, i] for i, n in enumerate(self.model.road_names)},
            "outputs": r.outputs,
            "units": r.units,
            "metrics": r.metrics,
            "stable": r.stable,
            "warnings": r.warnings,
            "controller": {
                **self.controller.to_json(),
                "feasibility": self.report["feasibility"],
            },
            "scenario": {"road": self.road.model_dump(), "grid": self.grid.model_dump()},
            "feasibility": self.report["feasibility"],
            "spec_check": {
                k: self.report[k]
                for k in ("achieved", "meets_specs", "violations", "spec_scenarios")
            },
        } | ({} if self.output_feedback is None else {"output_feedback": self.output_feedback})


def controller_report(
    model: StateSpaceModel,
    feedback: StateFeedback,
    specs: DesignSpecs | None = None,
    *,
    placement: SpecPlacement | None = None,
    label: str | None = None,
    known: Mapping[str, Mapping[str, float | None]] | None = None,
) -> dict[str, Any]:
    """What every controller answer carries beside the gain: the verdict against the specs.

    ``{"feasibility", "achieved", "meets_specs", "violations", "spec_scenarios",
    "gain_max_abs", "modes"}`` (and for an FSFB from specs ``"method"``,
    ``"moved_modes"``, ``"evaluated"``), every number from the kernel on the
    spec scenarios (:mod:`core.design.spec_check`). ``known``: metrics of the gain already
    computed on a spec scenario (see :func:`core.design.spec_check.check_design`).
    """
    specs = specs or PAPER_SPECS
    # a designed controller is named by its label; the passive suspension by its kind
    name = label or (
        feedback.kind if feedback.kind == "passive" else controller_kind(feedback.kind).label
    )
    check = (
        placement.check
        if placement is not None
        else check_design(model, model.name, feedback.K, specs, controller=name, known=known)
    )
    out: dict[str, Any] = check.to_json()
    out["gain_max_abs"] = float(np.max(np.abs(feedback.K)))
    out["modes"] = [m.to_json() for m in modes(model)]
    if placement is not None:
        out["method"] = placement.method
        out["moved_modes"] = [_cplx(z) for z in placement.moved if z.imag >= 0]
        out["evaluated"] = placement.evaluated
    return out


def planned_grid(spec: SimulationSpec) -> tuple[float, float]:
    """``(duration_s, dt_s)`` that ``spec`` will simulate on (the vehicle's default where unset).

    For a service to check its own limits before anything is built.

    Raises
    ------
    ParameterError
        Bad parameters.
    """
    v, _, model = resolve(spec.vehicle, spec.params)
    duration, dt = spec.scenario.values(v, model)
    return duration, ofb.sampled_dt(spec.controller, dt, given=spec.scenario.dt_s is not None)


def run_simulation(spec: SimulationSpec) -> SimulationResult:
    """Resolve, design and simulate ``spec``.

    Raises
    ------
    EngineError
        Located at the field of ``spec`` it concerns.

    Examples
    --------
    >>> r = run_simulation(SimulationSpec())
    >>> round(r.response.metrics["body_position_overshoot_pct"], 2)  # Table 3 open loop
    29.43
    """
    v, params, model = resolve(spec.vehicle, spec.params)
    names = list(model.output_names) if spec.outputs is None else list(spec.outputs)
    unknown = [n for n in names if not model.has_output(n)]
    if unknown:
        raise ScenarioError(
            f"unknown output {unknown[0]!r}; the {model.name} has {list(model.output_names)}",
            loc=("outputs",),
        )
    c = spec.controller
    if isinstance(c, OutputFeedbackSpec):
        return _run_output_feedback(spec, c, v, params, model, names)
    controller = _located("controller", lambda: design_controller(model, c))
    grid = spec.scenario.grid(v, model)
    road = spec.scenario.road
    response = _located(
        "scenario",
        lambda: simulate(model, controller, road, grid, weights=spec.cost_weights, outputs=names),
    )
    specs = spec.specs or getattr(spec.controller, "specs", None)
    # a stable response on the spec's own step scenario is that scenario's evaluation: the
    # verdict reads the numbers of the answer's table instead of simulating them again
    step = spec_scenarios(model.name)["step"]
    same = response.stable and road.model_dump() == step.road.model_dump() and grid == step.grid
    known = {"step": response.metrics} if same else None
    report = _located(
        "controller", lambda: controller_report(model, controller, specs, known=known)
    )
    return SimulationResult(
        spec=spec,
        vehicle=v,
        params=params,
        model=model,
        controller=controller,
        road=road,
        grid=grid,
        response=response,
        report=report,
    )


def _run_output_feedback(
    spec: SimulationSpec,
    c: OutputFeedbackSpec,
    v: Vehicle,
    params: Params,
    model: StateSpaceModel,
    names: list[str],
) -> SimulationResult:
    """:func:`run_simulation` of an output-feedback controller
    (:mod:`core.output_feedback.designs`)."""
    design = _located("controller", lambda: ofb.design_output_feedback(model, c))
    given = spec.scenario.dt_s is not None
    grid = ofb.sampled_grid(c, spec.scenario.grid(v, model), given=given)
    road = spec.scenario.road
    run = _located(
        "scenario",
        lambda: ofb.output_feedback_response(
            model,
            design,
            road,
            grid,
            seed=spec.scenario.noise_seed,
            weights=spec.cost_weights,
            outputs=names,
        ),
    )
    return SimulationResult(
        spec=spec,
        vehicle=v,
        params=params,
        model=model,
        controller=design,
        road=road,
        grid=grid,
        response=run.response,
        report=_located("controller", lambda: output_feedback_report(model, v, design, spec)),
        output_feedback=run.samples,
    )


def output_feedback_report(
    model: StateSpaceModel,
    vehicle: Vehicle,
    design: ofb.OutputFeedbackDesign,
    spec: SimulationSpec,
) -> dict[str, Any]:
    """:func:`controller_report` of an output-feedback loop.

    The same keys, judged on the same spec scenarios, from the noisy
    sampled-data simulation of the loop (:func:`core.output_feedback.designs.assess_design`,
    with the scenario's noise seed).
    """
    specs = spec.specs or PAPER_SPECS
    verdict, step, comfort = ofb.assess_design(
        model,
        vehicle.name,
        design,
        max_force_n=specs.max_force_n,
        seed=spec.scenario.noise_seed,
        weights=spec.cost_weights,
    )
    out: dict[str, Any] = judge_rows(vehicle.name, specs, step, comfort, verdict).to_json()
    out["gain_max_abs"] = float(np.max(np.abs(design.lqr.K)))
    out["modes"] = [m.to_json() for m in modes(model)]
    return out


def _cplx(z: complex) -> list[float]:
    return [float(z.real), float(z.imag)]


def _rank(r: RankReport) -> dict[str, Any]:
    return {
        "full_rank": r.full_rank,
        "rank": r.rank,
        "margin": r.margin,
        "tolerance": r.tolerance,
        "defective_modes": [_cplx(z) for z in r.defective_modes],
        "stable_defects": r.stable_defects,
    }


def describe_model(vehicle_name: str, overrides: dict[str, float] | None) -> dict[str, Any]:
    """Matrices, names, poles, modes, controllability and observability of a vehicle.

    Raises
    ------
    ParameterError
        A parameter out of range or unknown.
    """
    _, params, model = resolve(vehicle_name, overrides)
    ctrb = controllability(model)
    obsv = observability(model)
    num, den = transfer_function(model)
    return {
        "vehicle": model.name,
        "params": params.model_dump(),
        "state_names": list(model.state_names),
        "input_names": ["actuator_force", *model.road_names],
        "road_names": list(model.road_names),
        "output_names": list(model.output_names),
        "output_units": list(model.output_units),
        "A": model.A.tolist(),
        "B": np.hstack([model.B_u, model.B_w]).tolist(),
        "B_u": model.B_u.tolist(),
        "B_w": model.B_w.tolist(),
        "B_wd": model.B_wd.tolist(),
        "C": model.C.tolist(),
        "D": np.hstack([model.D_u, model.D_w]).tolist(),
        "realization": (
            "x' = A x + B_u u + B_w w + B_wd w' (physical state); simulate in x~ = x - B_wd w"
        ),
        "open_loop_poles": [_cplx(p) for p in np.linalg.eigvals(model.A)],
        "modes": [md.to_json() for md in modes(model)],
        "controllability": _rank(ctrb),
        "observability_from_body_position": _rank(obsv),
        "transfer_function_road_to_body": {"num": num.tolist(), "den": den.tolist()},
        "axle_positions_m": list(model.axle_positions_m),
        "static_tyre_loads_n": list(model.static_tyre_loads_n),
    }
