"""Settings of the multi-objective suspension design (NSGA-II over LQR weights).

:class:`ParetoConfig` is an :class:`core.optimisation.nsga2.config.NSGA2Config` (population,
generations, seed, operators, hypervolume reference, time limit: pymoo 0.6.2's
defaults) with the problem beside it: vehicle and parameters, the objectives,
the scenario they are measured on, the constraints and the decision
variables. Every choice is a field with a documented default (README
"Multi-objective design (NSGA-II)").

- **Variables**: the GA's chromosome ``[q1, q2, q3, q4, r1]``, turned into
  ``Q, R`` exactly as the GA does (:func:`core.optimisation.ga.fitness.weights_from_genes`,
  Bryson scaling by default). Bounds ``[1e-3, 1e3]`` searched in log10 by
  default: weights spread over decades, and a uniform draw on ``[0, 100]``
  would put 99 % of the population above 1.
- **Objectives**: 2 or 3 of :data:`OBJECTIVES`, each a metric of the one
  kernel (:mod:`core.simulation.metric_registry`), minimised.
- **Scenario** (:data:`SCENARIOS`): an ISO 8608 class C road at 20 m/s, 300 m
  long (15 s; on the half-car every axle sees the same profile, delayed),
  seed 0, on a 5 ms grid. The grid resolves the wheel hop (6.2 Hz on the
  quarter-car, modes to 8.8 Hz on the half-car: 20 samples or more a
  period); against a 0.5 ms grid the objectives move by at most 0.3 %.
  300 m holds three of the band's longest waves (100 m) and nine body-mode
  periods; its RMS objectives are within about 1 % of a 3 km road's (peaks
  depend on the realisation, on any length). The paper's bump road and the
  1 m road step are the named alternatives; any road of ``/api/simulate``
  may be given.
- **Constraints** (Deb's constraint domination, not penalties): closed-loop
  stability, the peak actuator force within ``specs.max_force_n`` on the
  scenario, and optionally the step specs (Mp, Ts, steady-state error)
  judged as :mod:`core.design.spec_check` judges them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from core.models.iso8608 import ISO8608RoadTagged
from core.models.params import (
    BumpRoadTagged,
    CostWeights,
    DesignSpecs,
    HalfCarParams,
    QuarterCarParams,
    StepRoadTagged,
)
from core.models.presets import (
    PAPER_BUMP_ROAD,
    PAPER_HALF_CAR,
    PAPER_QUARTER_CAR,
    PAPER_ROAD_DURATION_S,
    PAPER_SPECS,
)
from core.models.vehicles import DEFAULT_VEHICLE, Params, VehicleName, vehicle
from core.optimisation.ga.config import GENE_NAMES, N_GENES, GeneScaling
from core.optimisation.nsga2.config import NSGA2Config
from core.simulation.scenario import ScenarioSpec

__all__ = [
    "CONSTRAINT_BASE",
    "DEFAULT_GENERATIONS",
    "OBJECTIVES",
    "SCENARIOS",
    "SCENARIO_LABELS",
    "STEP_SPECS",
    "Objective",
    "ObjectiveName",
    "ParetoConfig",
    "ParetoConstraints",
    "ParetoVariables",
    "StepSpec",
    "default_pareto_scenario",
]

#: What an objective may be: a name of :data:`OBJECTIVES`.
ObjectiveName = Literal[
    "comfort", "comfort_rms", "road_holding", "travel", "travel_rms", "force", "power", "cost"
]
#: A step spec that may be a constraint (its definition:
#: :data:`core.design.spec_check.SPEC_METRICS`).
StepSpec = Literal["overshoot_pct", "settling_time_s", "steady_state_error_pct"]
STEP_SPECS: tuple[str, ...] = ("overshoot_pct", "settling_time_s", "steady_state_error_pct")
#: The constraints every run has, in the order of ``G``; the chosen step specs follow.
CONSTRAINT_BASE: tuple[str, ...] = ("stability", "force")
#: Generations after generation 0 by default (the benchmark's size: 100 x 50).
DEFAULT_GENERATIONS = 50


@dataclass(frozen=True)
class Objective:
    """One objective: a kernel metric to minimise.

    Attributes
    ----------
    name : str
        As the API and the CLI spell it.
    key : str
        The metric (:data:`core.simulation.metric_registry.METRICS`); labels and units come from
        there.
    what : str
        What it measures, for messages and documentation.
    """

    name: str
    key: str
    what: str

    def to_json(self) -> dict[str, str]:
        """``{"name", "key", "what"}``."""
        return {"name": self.name, "key": self.key, "what": self.what}


#: The objectives, by name. On the half-car the body acceleration is the chassis CG's,
#: the working space the front corner's (where the actuator is), the tyre load the worst
#: of the three axles.
OBJECTIVES: dict[str, Objective] = {
    o.name: o
    for o in (
        Objective("comfort", "body_accel_wk_rms_m_s2", "ISO 2631-1 Wk-weighted RMS body accel."),
        Objective("comfort_rms", "body_accel_rms_m_s2", "plain RMS body acceleration"),
        Objective(
            "road_holding",
            "tyre_load_worst_rms_rel",
            "RMS dynamic tyre load over the static load, worst axle",
        ),
        Objective("travel", "working_space_peak_m", "peak suspension working space"),
        Objective("travel_rms", "working_space_rms_m", "RMS suspension working space"),
        Objective("force", "force_rms_n", "RMS actuator force"),
        Objective("power", "power_mean_positive_w", "mean power the actuator supplies"),
        Objective("cost", "cost_j_s", "the paper's J (eq. 11, fixed evaluation weights)"),
    )
}


def _iso_default() -> ScenarioSpec:
    road = ISO8608RoadTagged(kind="iso8608", road_class="C", speed_m_s=20.0, length_m=300.0, seed=0)
    return ScenarioSpec(road=road, dt_s=5e-3)


#: The named scenarios: the default random road, the paper's bump road, the 1 m road step.
SCENARIOS: dict[str, ScenarioSpec] = {
    "iso8608": _iso_default(),
    "bumps": ScenarioSpec(
        road=BumpRoadTagged(kind="bumps", **PAPER_BUMP_ROAD.model_dump(exclude={"kind"})),
        duration_s=PAPER_ROAD_DURATION_S,
        dt_s=5e-3,
    ),
    "step": ScenarioSpec(road=StepRoadTagged(kind="step", amplitude_m=1.0)),
}


#: What each named scenario is, for display.
SCENARIO_LABELS: dict[str, str] = {
    "iso8608": "ISO 8608 class C road, 20 m/s, 300 m (seed 0), 5 ms grid",
    "bumps": "the paper's bump road (3 bumps of 0.3 m at 10 m/s), 60 s on 5 ms",
    "step": "1 m road step, the vehicle's step grid",
}


def default_pareto_scenario() -> ScenarioSpec:
    """The default scenario: ISO 8608 class C, 20 m/s, 300 m, seed 0, 5 ms grid."""
    return SCENARIOS["iso8608"].model_copy(deep=True)


class _Settings(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


QGene = Annotated[float, Field(ge=0, le=1e6)]
RGene = Annotated[float, Field(gt=0, le=1e6)]


class ParetoVariables(_Settings):
    """The decision variables: the GA's genes ``[q1, q2, q3, q4, r1]`` and their bounds.

    ``Q = C_s' diag(q_i * scale_i) C_s``, ``R = r1 * scale_r`` as in the GA
    (:class:`core.optimisation.ga.config.GeneScaling`, Bryson's rule by default).
    """

    lower: tuple[QGene, QGene, QGene, QGene, RGene] = Field(
        default=(1e-3, 1e-3, 1e-3, 1e-3, 1e-3),
        description="Lower bounds of q1..q4, r1 (r1 > 0: LQR needs R > 0)",
    )
    upper: tuple[QGene, QGene, QGene, QGene, RGene] = Field(
        default=(1e3, 1e3, 1e3, 1e3, 1e3), description="Upper bounds of q1..q4, r1"
    )
    log_scale: bool = Field(
        default=True,
        description="Search log10 of every gene (weights spread over decades; bounds must be > 0)",
    )
    scaling: GeneScaling = GeneScaling()

    @model_validator(mode="after")
    def _bounds(self) -> ParetoVariables:
        for i, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if lo > hi:
                raise ValueError(
                    f"lower[{i}] ({GENE_NAMES[i]}) = {lo:g} is above upper[{i}] = {hi:g}"
                )
            if self.log_scale and lo <= 0:
                raise ValueError(
                    f"lower[{i}] ({GENE_NAMES[i]}) = {lo:g}: a log-scaled bound must be > 0 "
                    "(or set log_scale to false)"
                )
        return self


class ParetoConstraints(_Settings):
    """Constraints, handled by constraint domination (Deb's rules, as in NSGA-II).

    Always: closed-loop stability, and the peak actuator force on the
    scenario within ``specs.max_force_n``. ``step_specs`` adds the chosen step
    specs (limits from ``specs``), each judged on the 1 m road step of the
    vehicle's step grid as :func:`core.design.spec_check.check_specs` does.
    """

    specs: DesignSpecs = Field(
        default=PAPER_SPECS, description="Limits: max_force_n, and those of the step specs"
    )
    step_specs: tuple[StepSpec, ...] = Field(
        default=(),
        max_length=3,
        description="Step specs that are constraints (Mp, Ts, ess), each once",
        json_schema_extra={"uniqueItems": True},
    )

    @model_validator(mode="after")
    def _distinct(self) -> ParetoConstraints:
        if len(set(self.step_specs)) != len(self.step_specs):
            raise ValueError(f"step_specs repeats a spec: {list(self.step_specs)}")
        return self

    @property
    def names(self) -> tuple[str, ...]:
        """The constraint names, in the order of ``G``."""
        return (*CONSTRAINT_BASE, *self.step_specs)


class ParetoConfig(NSGA2Config):
    """An NSGA-II run over LQR weights: the algorithm's settings and the problem.

    The algorithm's fields are :class:`~core.optimisation.nsga2.config.NSGA2Config`'s;
    ``log`` and ``var_names`` follow from ``variables`` and stay unset here.
    """

    generations: int = Field(
        default=DEFAULT_GENERATIONS, ge=0, le=1000, description="Generations after generation 0"
    )
    log: None = Field(default=None, description="Not used here: set by variables.log_scale")
    var_names: None = Field(
        default=None, description="Not used here: the genes are q1, q2, q3, q4, r1"
    )
    vehicle: VehicleName = DEFAULT_VEHICLE
    quarter_car: QuarterCarParams = PAPER_QUARTER_CAR
    half_car: HalfCarParams = PAPER_HALF_CAR
    objectives: tuple[ObjectiveName, ...] = Field(
        default=("comfort", "travel"),
        min_length=2,
        max_length=3,
        description="2 or 3 objectives to minimise, each once: " + ", ".join(OBJECTIVES),
        json_schema_extra={"uniqueItems": True},
    )
    scenario: ScenarioSpec = Field(
        default_factory=default_pareto_scenario,
        description="Road and grid of the objectives and the force constraint (default: ISO "
        "8608 class C, 20 m/s, 300 m, seed 0, 5 ms grid)",
    )
    constraints: ParetoConstraints = ParetoConstraints()
    variables: ParetoVariables = ParetoVariables()
    cost_weights: CostWeights = CostWeights()

    @model_validator(mode="after")
    def _problem(self) -> ParetoConfig:
        if len(set(self.objectives)) != len(self.objectives):
            raise ValueError(f"objectives repeats one: {list(self.objectives)}")
        if self.ref_point is not None and len(self.ref_point) != len(self.objectives):
            raise ValueError(
                f"ref_point has {len(self.ref_point)} entries, one per objective "
                f"({len(self.objectives)}) needed"
            )
        return self

    @property
    def params(self) -> Params:
        """The parameters of the configured vehicle."""
        p: Params = getattr(self, vehicle(self.vehicle).key)
        return p

    @property
    def objective_keys(self) -> tuple[str, ...]:
        """The metric key of each objective, in order."""
        return tuple(OBJECTIVES[o].key for o in self.objectives)

    def engine_config(self) -> NSGA2Config:
        """The settings the NSGA-II engine runs with (log flags and gene names filled in)."""
        fields = set(NSGA2Config.model_fields) - {"log", "var_names"}
        return NSGA2Config(
            **{k: getattr(self, k) for k in fields},
            log=(self.variables.log_scale,) * N_GENES,
            var_names=GENE_NAMES,
        )
