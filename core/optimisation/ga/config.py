"""Settings of the GA-LQR search (paper Table 1, eqs. 14-19), all editable.

Defaults are the paper's where it gives them; where it is silent or
ambiguous the default is a documented choice (README "GA-LQR").
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from core.models.params import (
    MAX_SEED,
    CostWeights,
    DesignSpecs,
    HalfCarParams,
    QuarterCarParams,
)
from core.models.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.models.vehicles import DEFAULT_VEHICLE, VEHICLES, Params, VehicleName, vehicle
from core.simulation.scenario import GAScenario, vehicle_scenario

__all__ = [
    "MAX_GENERATIONS",
    "MAX_POPULATION",
    "ConstraintSettings",
    "GAConfig",
    "GAScenario",
    "GeneScaling",
]

MAX_POPULATION = 2000
MAX_GENERATIONS = 1000
N_GENES = 5
GENE_NAMES = ("q1", "q2", "q3", "q4", "r1")

Gene = Annotated[float, Field(ge=0, le=1e6)]
#: r1 weighs the force: LQR needs R > 0
PositiveGene = Annotated[float, Field(gt=0, le=1e6)]
#: The largest value of a weighted quantity in Bryson's rule.
StateMax = Annotated[float, Field(gt=0, le=1e3)]
#: A penalty factor of eq. (19).
Penalty = Annotated[float, Field(ge=0, le=1e9)]


class _Settings(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class GeneScaling(_Settings):
    """How genes become weights: ``Q = C_s' diag(q_i / x_i,max^2) C_s``, ``R = r / u_max^2``.

    Without a scaling the paper's genes in [0, 100] weigh metres against
    newtons and the gain is ~1e-7: the closed loop is the open loop
    (paper-notes 6). Bryson's rule makes a gene of 1 mean "this quantity at
    its maximum costs as much as the maximum force".

    The four weighted quantities are the quarter-car states of eq. (3):
    body position, body velocity, working space and its rate. On the
    half-car they are the same quantities at the front corner (body at the
    actuator, front working space): a reduced weighting of the 14 states
    that keeps the chromosome and the paper's crossover.
    """

    kind: Literal["bryson", "none"] = Field(
        default="bryson", description="'bryson' (divide by max^2) or 'none' (raw SI weights)"
    )
    state_max: tuple[StateMax, StateMax, StateMax, StateMax] = Field(
        default=(0.1, 1.0, 0.127, 1.0),
        description="Maximum of body position [m], body velocity [m/s], working space [m], "
        "working-space rate [m/s]",
    )
    force_max_n: float = Field(default=1e4, gt=0, le=1e8, description="Maximum force u_max [N]")


class ConstraintSettings(_Settings):
    """Thresholds and penalty factors of F1-F4 (eqs. 14-17, 19)."""

    rms_accel_limit_m_s2: float = Field(
        default=0.315, gt=0, le=100, description="F1: RMS body acceleration limit [m/s^2]"
    )
    comfort_measure: Literal["rms", "wk_rms"] = Field(
        default="rms",
        description="F1 on the plain RMS (the paper, eq. 14) or on the ISO 2631-1 Wk-weighted "
        "RMS (what the 0.315 m/s^2 band edge is stated for)",
    )
    working_space_limit_m: float = Field(
        default=0.127, gt=0, le=5, description="F2: peak working space limit [m]"
    )
    dominant_real_max: float = Field(
        default=-2.31,
        lt=0,
        ge=-1e4,
        description="F3: bound on Re(dominant closed-loop pole) [1/s] (paper-notes 5)",
    )
    steady_state_error_limit: float = Field(
        default=0.02, ge=0, le=1, description="F4: steady-state error limit (fraction)"
    )
    penalties: tuple[Penalty, Penalty, Penalty, Penalty] = Field(
        default=(1.0, 100.0, 10.0, 1.0), description="Penalty factors a1..a4 (paper: 1, 100, 10, 1)"
    )
    max_force_n: float | None = Field(
        default=None,
        gt=0,
        le=1e7,
        description="F5 (not in the paper): peak actuator force limit [N] on the scenario of J "
        "(DesignSpecs.max_force_n); null: no force constraint, as in the paper",
    )
    force_penalty: Penalty = Field(
        default=10.0, description="Penalty factor a5 of F5 = peak force / max_force_n - 1"
    )
    failure_fitness: float = Field(
        default=1e6,
        gt=0,
        le=1e12,
        description="Fitness of a candidate whose LQR fails or whose loop is unstable",
    )


def _vehicle_constraints(name: object) -> ConstraintSettings:
    """The default constraints of vehicle ``name`` (the paper's for an unknown one)."""
    extra = VEHICLES[name].ga_constraints if isinstance(name, str) and name in VEHICLES else {}
    return ConstraintSettings(**extra)


class GAConfig(_Settings):
    """A GA-LQR run: vehicle, Table 1 operators, genes, constraints, scenario, seed.

    Constraints not given are the vehicle's defaults
    (:attr:`core.models.vehicles.Vehicle.ga_constraints` over the paper's).
    """

    vehicle: VehicleName = DEFAULT_VEHICLE
    quarter_car: QuarterCarParams = PAPER_QUARTER_CAR
    half_car: HalfCarParams = PAPER_HALF_CAR
    population: int = Field(default=100, ge=4, le=MAX_POPULATION, description="Population size")
    generations: int = Field(
        default=30, ge=1, le=MAX_GENERATIONS, description="Generations after the initial one"
    )
    elite_fraction: float = Field(
        default=0.2,
        gt=0,
        lt=1,
        description="Elitist selection: share of the population (the three shares are "
        "normalised to sum to 1)",
    )
    crossover_fraction: float = Field(
        default=0.5, ge=0, lt=1, description="Crossover children: share of the population"
    )
    mutation_fraction: float = Field(
        default=0.3, ge=0, lt=1, description="One-gene mutants: share of the population"
    )
    crossover_split: int = Field(
        default=3, ge=1, le=4, description="Genes 1..split from parent 1, the rest from parent 2"
    )
    gene_lower: tuple[Gene, Gene, Gene, Gene, PositiveGene] = Field(
        default=(0.0, 0.0, 0.0, 0.0, 1e-3),
        description="Lower gene bounds [q1..q4, r1]; r1 > 0 (LQR needs R > 0)",
    )
    gene_upper: tuple[Gene, Gene, Gene, Gene, PositiveGene] = Field(
        default=(100.0, 100.0, 100.0, 100.0, 100.0), description="Upper gene bounds"
    )
    scaling: GeneScaling = GeneScaling()
    constraints: ConstraintSettings = Field(
        default_factory=lambda data: _vehicle_constraints(data.get("vehicle")),
        description="F1-F5 thresholds and penalties (default: the vehicle's, "
        "Vehicle.ga_constraints over the paper's)",
    )
    specs: DesignSpecs | None = Field(
        default=None,
        description="The design specs the run is driven by (the dashboard's Specs panel): when "
        "given they set F1 (RMS acceleration), F2 (working space), F3 (Re(dominant) <= -4/Ts, "
        "the decay a 2 % settling time needs), F4 (steady-state error) and F5 (max_force_n); "
        "the penalties and the comfort measure stay those of constraints",
    )
    cost_weights: CostWeights = CostWeights()
    scenario: GAScenario | None = Field(
        default=None, description="Evaluation scenario; None = the vehicle's default"
    )
    seed: int = Field(default=0, ge=0, le=MAX_SEED, description="Seed of the run's generator")
    stall_generations: int | None = Field(
        default=None, ge=1, le=MAX_GENERATIONS, description="Stop after this many without gain"
    )
    stall_tolerance: float = Field(
        default=1e-6, ge=0, le=1, description="Relative gain that counts as an improvement"
    )
    time_limit_s: float | None = Field(default=None, gt=0, le=86_400, description="Wall time")

    def _share(self, fraction: float) -> float:
        total = self.elite_fraction + self.crossover_fraction + self.mutation_fraction
        return fraction / total

    @property
    def n_elite(self) -> int:
        """Elites carried over unchanged (at least 2 when there are crossover children)."""
        n = max(1, round(self.population * self._share(self.elite_fraction)))
        if self.crossover_fraction > 0:
            n = max(n, 2)  # a child takes genes from two distinct elites
        return min(n, self.population)

    @property
    def n_children(self) -> int:
        """Crossover children per generation."""
        n = round(self.population * self._share(self.crossover_fraction))
        return min(n, self.population - self.n_elite)

    @property
    def gene_bounds(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """``(lower, upper)`` per gene: the interval between the two bounds given, either order."""
        pairs = list(zip(self.gene_lower, self.gene_upper, strict=True))
        return tuple(min(p) for p in pairs), tuple(max(p) for p in pairs)

    @property
    def n_mutants(self) -> int:
        """One-gene mutants per generation (the rest of the population)."""
        return self.population - self.n_elite - self.n_children

    @property
    def params(self) -> Params:
        """The parameters of the configured vehicle."""
        p: Params = getattr(self, vehicle(self.vehicle).key)
        return p

    @property
    def effective_constraints(self) -> ConstraintSettings:
        """``constraints``, with the limits ``specs`` sets when given (see ``specs``)."""
        if self.specs is None:
            return self.constraints
        s = self.specs
        return self.constraints.model_copy(
            update={
                "rms_accel_limit_m_s2": s.rms_body_accel_m_s2,
                "working_space_limit_m": s.working_space_m,
                "dominant_real_max": -4.0 / s.settling_time_s,
                "steady_state_error_limit": s.steady_state_error_pct / 100.0,
                "max_force_n": s.max_force_n,
            }
        )

    @property
    def effective_scenario(self) -> GAScenario:
        """The scenario, the vehicle's default when unset."""
        return self.scenario or vehicle_scenario(self.vehicle)
