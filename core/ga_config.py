"""Settings of the GA-LQR search (paper Table 1, eqs. 14-19), all editable.

Defaults are the paper's where it gives them; where it is silent or
ambiguous the default is a documented choice (README "GA-LQR").
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from core.params import BumpRoad, CostWeights, HalfCarParams, QuarterCarParams
from core.presets import PAPER_BUMP_ROAD, PAPER_HALF_CAR, PAPER_QUARTER_CAR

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
    state_max: tuple[float, float, float, float] = Field(
        default=(0.1, 1.0, 0.127, 1.0),
        description="Maximum of body position [m], body velocity [m/s], working space [m], "
        "working-space rate [m/s]",
    )
    force_max_n: float = Field(default=1e4, gt=0, le=1e8, description="Maximum force u_max [N]")

    @model_validator(mode="after")
    def _positive(self) -> GeneScaling:
        if any(not 0 < x <= 1e3 for x in self.state_max):
            raise ValueError("state_max entries must be in (0, 1000]")
        return self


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
    penalties: tuple[float, float, float, float] = Field(
        default=(1.0, 100.0, 10.0, 1.0), description="Penalty factors a1..a4 (paper: 1, 100, 10, 1)"
    )
    failure_fitness: float = Field(
        default=1e6,
        gt=0,
        le=1e12,
        description="Fitness of a candidate whose LQR fails or whose loop is unstable",
    )

    @model_validator(mode="after")
    def _nonneg(self) -> ConstraintSettings:
        if any(not 0 <= a <= 1e9 for a in self.penalties):
            raise ValueError("penalties must be in [0, 1e9]")
        return self


class GAScenario(_Settings):
    """What each fitness term is evaluated on (paper-notes 9).

    ``kind="step"`` (quarter-car default): J, Mp, Ts on a road step of
    ``step_amplitude_m``; F1 and F2 on a step of ``comfort_amplitude_m``
    (the same response scaled, the model being linear). A 1 m step cannot
    meet 0.315 m/s^2 and 0.127 m with any realistic actuator, so the
    comfort constraints are judged on a smaller, kerb-sized step.
    ``kind="bumps"`` (half-car default): every term on the bump road.
    The steady-state error F4 is always the exact DC error of the body
    position for a road step; F3 uses the poles.
    """

    kind: Literal["step", "bumps"] = "step"
    step_amplitude_m: float = Field(default=1.0, gt=0, le=1, description="J/Mp/Ts step [m]")
    comfort_amplitude_m: float = Field(
        default=0.03, gt=0, le=1, description="Step for F1 and F2 [m]"
    )
    road: BumpRoad = PAPER_BUMP_ROAD
    duration_s: float = Field(default=5.0, gt=0, le=600, description="Horizon [s]")
    dt_s: float = Field(default=1e-3, ge=1e-4, le=0.1, description="Grid step [s]")

    @model_validator(mode="after")
    def _points(self) -> GAScenario:
        n = round(self.duration_s / self.dt_s) + 1
        if n > 200_001:
            raise ValueError(f"duration_s / dt_s gives {n} points, more than the limit 200001")
        if n < 11:
            raise ValueError("the horizon must hold at least 10 steps")
        return self


def default_scenario(vehicle: str) -> GAScenario:
    """The documented default scenario of each vehicle."""
    if vehicle == "half-car":
        return GAScenario(kind="bumps", duration_s=60.0, dt_s=5e-3)
    return GAScenario()


class GAConfig(_Settings):
    """A GA-LQR run: vehicle, Table 1 operators, genes, constraints, scenario, seed."""

    vehicle: Literal["quarter-car", "half-car"] = "quarter-car"
    quarter_car: QuarterCarParams = PAPER_QUARTER_CAR
    half_car: HalfCarParams = PAPER_HALF_CAR
    population: int = Field(default=100, ge=4, le=MAX_POPULATION, description="Population size")
    generations: int = Field(
        default=30, ge=1, le=MAX_GENERATIONS, description="Generations after the initial one"
    )
    elite_fraction: float = Field(default=0.2, gt=0, lt=1, description="Elitist selection")
    crossover_fraction: float = Field(default=0.5, ge=0, lt=1, description="Crossover children")
    mutation_fraction: float = Field(default=0.3, ge=0, lt=1, description="One-gene mutants")
    crossover_split: int = Field(
        default=3, ge=1, le=4, description="Genes 1..split from parent 1, the rest from parent 2"
    )
    gene_lower: tuple[Gene, Gene, Gene, Gene, Gene] = Field(
        default=(0.0, 0.0, 0.0, 0.0, 1e-3),
        description="Lower gene bounds [q1..q4, r1]; r1 > 0 (LQR needs R > 0)",
    )
    gene_upper: tuple[Gene, Gene, Gene, Gene, Gene] = Field(
        default=(100.0, 100.0, 100.0, 100.0, 100.0), description="Upper gene bounds"
    )
    scaling: GeneScaling = GeneScaling()
    constraints: ConstraintSettings = ConstraintSettings()
    cost_weights: CostWeights = CostWeights()
    scenario: GAScenario | None = Field(
        default=None, description="Evaluation scenario; None = the vehicle's default"
    )
    seed: int = Field(default=0, ge=0, le=2**63 - 1, description="Seed of the run's generator")
    stall_generations: int | None = Field(
        default=None, ge=1, le=MAX_GENERATIONS, description="Stop after this many without gain"
    )
    stall_tolerance: float = Field(
        default=1e-6, ge=0, le=1, description="Relative gain that counts as an improvement"
    )
    time_limit_s: float | None = Field(default=None, gt=0, le=86_400, description="Wall time")

    @model_validator(mode="after")
    def _check(self) -> GAConfig:
        total = self.elite_fraction + self.crossover_fraction + self.mutation_fraction
        if abs(total - 1.0) > 1e-9:
            raise ValueError(
                f"elite_fraction + crossover_fraction + mutation_fraction must be 1, got {total:g}"
            )
        if self.n_elite < 2 and self.n_children > 0:
            raise ValueError("crossover needs at least 2 elites (raise elite_fraction)")
        for i, (lo, hi) in enumerate(zip(self.gene_lower, self.gene_upper, strict=True)):
            if lo > hi:
                raise ValueError(f"gene_lower[{i}] = {lo} exceeds gene_upper[{i}] = {hi}")
        if self.gene_lower[4] <= 0:
            raise ValueError("gene_lower[4] (r1) must be > 0: LQR needs R > 0")
        return self

    @property
    def n_elite(self) -> int:
        """Elites carried over unchanged."""
        return max(1, round(self.population * self.elite_fraction))

    @property
    def n_children(self) -> int:
        """Crossover children per generation."""
        return round(self.population * self.crossover_fraction)

    @property
    def n_mutants(self) -> int:
        """One-gene mutants per generation (the rest of the population)."""
        return self.population - self.n_elite - self.n_children

    @property
    def effective_scenario(self) -> GAScenario:
        """The scenario, the vehicle's default when unset."""
        return self.scenario or default_scenario(self.vehicle)
