"""Request and response models of the API, grouped by area.

Requests reuse the engine's own specifications (:mod:`core.engine`,
:mod:`core.design.controllers`); the service adds only references to what it
stores (a saved design, a GA job), which it resolves before the engine runs.
Every route declares its answer with a model here, so the OpenAPI document
says what comes back.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import orjson
from pydantic import BaseModel, ConfigDict, Field, field_validator

from app.job_status import JobStatus
from core.design import (
    DiscreteSettings,
    DiscreteSpec,
    FSFBSpec,
    GainSpec,
    LQGSpec,
    LQRSpec,
    LQRWeights,
    OutputFeedbackSettings,
    PassiveSpec,
    PlacementTarget,
    StaticOutputSpec,
)
from core.engine import SimulationSpec
from core.models import DEFAULT_NOISE_SEED, DEFAULT_VEHICLE, DesignSpecs, ISO8608Road, VehicleName
from core.simulation import MIN_POINTS, ScenarioSpec
from core.studies import DEFAULT_OUTPUTS, MAX_FORCE_LIMIT, SensitivitySettings, Uncertainty

__all__ = [
    "ApiControllerSpec",
    "ComfortRequest",
    "DesignCreate",
    "DesignRef",
    "FeasibilityOut",
    "FrequencyRequest",
    "JobRef",
    "JobStatus",
    "LQRRequest",
    "ModelRequest",
    "MonteCarloRequest",
    "ParetoDesignOut",
    "ParetoEvaluateOut",
    "ParetoEvaluateRequest",
    "ParetoOptionsOut",
    "PlaceRequest",
    "RoadRequest",
    "SamplesOut",
    "SaturationRequest",
    "SensitivityRequest",
    "SimulateRequest",
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


# ------------------------------------------------------------------ requests
class DesignRef(_Strict):
    """A stored design's gain."""

    kind: Literal["design"]
    design_id: str = Field(max_length=64)


class JobRef(_Strict):
    """The best gain of a GA job (done, or the best so far)."""

    kind: Literal["job"]
    job_id: str = Field(max_length=64)


ApiControllerSpec = Annotated[
    PassiveSpec | FSFBSpec | LQRSpec | GainSpec | DesignRef | JobRef,
    Field(discriminator="kind"),
]


def _passive() -> PassiveSpec:
    return PassiveSpec(kind="passive")


Params = Annotated[
    dict[str, float] | None,
    Field(
        max_length=64,
        description="Overrides of the vehicle's preset parameters (see /api/presets for the "
        "names, units and limits); validated against QuarterCarParams / HalfCarParams",
    ),
]


class VehicleSpec(_Strict):
    """A vehicle and its parameter overrides."""

    vehicle: VehicleName = DEFAULT_VEHICLE
    params: Params = None


class ModelRequest(_Strict):
    """Parameters of ``POST /api/models/{vehicle}``."""

    params: Params = None


class PlaceRequest(VehicleSpec, PlacementTarget):
    """Pole placement: explicit poles, or from the specs (eqs. 7-8)."""


class LQRRequest(VehicleSpec, LQRWeights):
    """LQR from ``Q`` (full matrix) or ``Q_diag``, exactly one, and ``R``."""

    def spec(self) -> LQRSpec:
        """As the engine's controller spec."""
        return LQRSpec(kind="lqr", Q=self.Q, Q_diag=self.Q_diag, R=self.R)


class SimulateRequest(SimulationSpec):
    """A simulation: vehicle, controller (or a stored design / job), scenario, what to return."""

    controller: ApiControllerSpec = Field(default_factory=_passive)  # type: ignore[assignment]
    figure: bool = Field(default=False, description="Also return a Plotly figure (JSON)")
    max_points: int | None = Field(
        default=None,
        ge=MIN_POINTS,
        le=1_000_000,
        description="Return at most this many samples of the time series (t, road, outputs), "
        "chosen per bucket of the grid as each series' minimum and maximum, so peaks survive "
        "(for a plot); the metrics are always those of the full grid. Default: every sample",
    )


#: Free-form provenance of a design: bounded in size and depth, finite numbers only.
MAX_PROVENANCE_KEYS = 64
MAX_PROVENANCE_BYTES = 16_384


class DesignCreate(VehicleSpec):
    """A design to store: the controller is resolved to an explicit gain."""

    name: str = Field(min_length=1, max_length=200)
    controller: ApiControllerSpec
    provenance: dict[str, Any] | None = Field(
        default=None,
        max_length=MAX_PROVENANCE_KEYS,
        description="Free-form origin (job id and seed are filled in for job refs); at most "
        f"{MAX_PROVENANCE_KEYS} keys and {MAX_PROVENANCE_BYTES} bytes as JSON, finite numbers, "
        "integers within 64 bits",
    )

    @field_validator("provenance")
    @classmethod
    def _bounded(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        if v is None:
            return v
        bad = unstorable_reason(v)
        if bad is not None:
            raise ValueError(bad)
        size = len(orjson.dumps(v))
        if size > MAX_PROVENANCE_BYTES:
            raise ValueError(f"{size} bytes as JSON, more than the limit {MAX_PROVENANCE_BYTES}")
        return v


def unstorable_reason(x: Any) -> str | None:
    """Why ``x`` cannot be stored as JSON (NaN, inf, an integer beyond 64 bits), or None.

    A design's ``provenance`` is refused for it (422); the schema cannot bound every
    number of a free-form object (README "API rules").
    """
    if isinstance(x, float) and not math.isfinite(x):
        return "numbers must be finite (no NaN or Infinity)"
    if isinstance(x, int) and not isinstance(x, bool) and not -(2**63) <= x < 2**64:
        return "integers must fit in 64 bits"
    values = x.values() if isinstance(x, dict) else x if isinstance(x, list) else ()
    for item in values:
        why = unstorable_reason(item)
        if why is not None:
            return why
    return None


class FrequencyRequest(VehicleSpec):
    """Magnitude of road -> output per unit road input, passive and each controller.

    The band is ``f_min_hz`` to ``f_max_hz``; if they are given the wrong way
    round they are swapped, and an empty band is widened by a decade upwards.
    """

    controllers: dict[Annotated[str, Field(min_length=1, max_length=40)], ApiControllerSpec] = (
        Field(default_factory=dict, max_length=8, description="Label -> controller")
    )
    outputs: list[str] = Field(
        default_factory=lambda: list(DEFAULT_OUTPUTS), min_length=1, max_length=16
    )
    f_min_hz: float = Field(default=0.1, gt=0, le=1e3, description="Lowest frequency [Hz]")
    f_max_hz: float = Field(default=30.0, gt=0, le=1e3, description="Highest frequency [Hz]")
    n_points: int = Field(default=400, ge=2, le=5000)
    speed_m_s: float | None = Field(
        default=None, gt=0.1, le=60, description="Half-car: delay the rear axles at this speed"
    )

    def band(self) -> tuple[float, float]:
        """``(low, high)`` with ``low < high``."""
        lo, hi = sorted((self.f_min_hz, self.f_max_hz))
        return (lo, hi) if hi > lo else (lo, lo * 10.0)


class StudyRequest(VehicleSpec):
    """A study of one controller (default passive) on a scenario (default: the unit step)."""

    controller: ApiControllerSpec = Field(default_factory=_passive)
    scenario: ScenarioSpec | None = None


class SensitivityRequest(StudyRequest):
    """One-at-a-time sensitivity of a design."""

    settings: SensitivitySettings = Field(default_factory=SensitivitySettings)


class MonteCarloRequest(StudyRequest):
    """Monte Carlo robustness of a design."""

    uncertainty: Uncertainty = Field(default_factory=Uncertainty)


class ComfortRequest(StudyRequest):
    """ISO 2631-1 comfort of the body acceleration; default road: ISO 8608 class C."""

    iso_road: ISO8608Road | None = Field(
        default_factory=ISO8608Road, description="Used when scenario is not given"
    )
    dt_s: float = Field(default=2e-3, ge=1e-4, le=0.01, description="Grid step [s]")


class SaturationRequest(StudyRequest):
    """A design with an actuator force limit."""

    force_limit_n: float = Field(
        gt=0, le=min(1e8, MAX_FORCE_LIMIT), description="Actuator force limit [N]"
    )


class RoadRequest(_Strict):
    """An ISO 8608 profile to plot."""

    road: ISO8608Road = Field(default_factory=ISO8608Road)
    n_points: int = Field(default=2000, ge=10, le=20_000)


# ------------------------------------------------------------------ answers
Pair = Annotated[list[float], Field(min_length=2, max_length=2, description="[re, im]")]
Num = float | None


class HealthOut(BaseModel):
    """Liveness and load."""

    status: Literal["ok"]
    version: str
    jobs_queued: int
    subscribers: int


class FieldOut(BaseModel):
    """One editable field: its preset value, unit and limits."""

    value: float | int
    description: str
    unit: str
    minimum: float | None
    maximum: float | None
    exclusive_minimum: bool


class FieldsOut(BaseModel):
    """A parameter set's fields."""

    fields: dict[str, FieldOut]
    source: str | None = None


class VehicleOut(BaseModel):
    """One vehicle of the registry."""

    name: str
    key: str
    label: str
    source: str
    n_states: int
    state_names: list[str]
    output_names: list[str]
    output_units: list[str]
    step_grid: dict[str, float]
    road_grid: dict[str, float]
    fields: dict[str, FieldOut]
    assumptions: dict[str, str]


class VehiclePresetOut(BaseModel):
    """A vehicle's preset: fields with units and limits, state and output names."""

    source: str
    fields: dict[str, FieldOut]
    state_names: list[str]
    output_names: list[str]
    assumptions: dict[str, str]


class PresetsOut(BaseModel):
    """The paper's parameter sets, the vehicles, defaults and limits."""

    vehicles: dict[str, VehicleOut]
    quarter_car: VehiclePresetOut
    half_car: VehiclePresetOut
    bump_road: dict[str, Any]
    half_cosine_bump: FieldsOut
    step_grid: dict[str, float]
    specs: FieldsOut
    fsfb_poles: list[Pair]
    cost_weights: FieldsOut
    ga: dict[str, Any]


class MetricOut(BaseModel):
    """One metric of the engine's registry."""

    key: str
    signal: str
    stat: str
    unit: str
    unit_token: str
    label: str
    description: str
    applies: Literal["step", "any", "loop"]
    output: str


class MetricsOut(BaseModel):
    """Every metric the engine computes, by key (``<signal>_<stat>_<unit>``)."""

    metrics: dict[str, MetricOut]


class ControllerKindOut(BaseModel):
    """One controller kind: its spec's ``kind``, label, line colour and family."""

    key: str
    label: str
    colour: str
    family: Literal["state_feedback", "output_feedback"]
    description: str


class ControllerKindsOut(BaseModel):
    """Every controller kind, in the order the page lists them."""

    kinds: list[ControllerKindOut]


class RankOut(BaseModel):
    """PBH controllability or observability."""

    full_rank: bool
    rank: int
    margin: float
    tolerance: float
    defective_modes: list[Pair]
    stable_defects: bool


class ModeOut(BaseModel):
    """A mode of the passive model, with how well the actuator reaches it."""

    frequency_hz: float
    damping_ratio: float
    label: str
    pole: Pair
    energy_share: float
    controllability: float | None = Field(
        default=None, description="Modal controllability from the actuator, 0..1"
    )
    body_participation: float | None = Field(
        default=None, description="Share of the body position's step response, 0..1"
    )


class ModelOut(BaseModel):
    """A state-space model."""

    vehicle: str
    params: dict[str, float]
    state_names: list[str]
    input_names: list[str]
    road_names: list[str]
    output_names: list[str]
    output_units: list[str]
    A: list[list[float]]
    B: list[list[float]]
    B_u: list[list[float]]
    B_w: list[list[float]]
    B_wd: list[list[float]]
    C: list[list[float]]
    D: list[list[float]]
    realization: str
    open_loop_poles: list[Pair]
    modes: list[ModeOut]
    controllability: RankOut
    observability_from_body_position: RankOut
    transfer_function_road_to_body: dict[str, list[float]]
    axle_positions_m: list[float]
    static_tyre_loads_n: list[float]


class FeasibilityIssueOut(BaseModel):
    """One reason a design is not feasible (:mod:`core.design.feasibility`)."""

    code: str = Field(description="unstable | ill_conditioned | force_limit | tyre_lift_off")
    message: str


class FeasibilityOut(BaseModel):
    """The feasibility verdict: ``ok`` when there is no issue."""

    ok: bool
    issues: list[FeasibilityIssueOut]


class SpecViolationOut(BaseModel):
    """A spec the design misses: the achieved value (null: not reached), the limit, why."""

    spec: str
    value: float | None
    limit: float
    reason: str


class SpecCheckOut(BaseModel):
    """The design against its specs, each on its named scenario (:mod:`core.design.spec_check`)."""

    achieved: dict[str, Num]
    meets_specs: bool
    violations: list[SpecViolationOut]
    spec_scenarios: dict[str, Any]


class ControllerOut(BaseModel):
    """A designed controller ``u = -K x``."""

    kind: str
    K: list[float]
    closed_loop_poles: list[Pair]
    requested_poles: list[Pair] | None
    stable: bool
    notes: list[str]
    sign_convention: str
    feasibility: FeasibilityOut | None = Field(
        default=None, description="The verdict on the spec scenarios (absent on old records)"
    )


class DesignAnswerOut(ControllerOut):
    """A controller design with its verdict against the specs.

    ``achieved`` holds each spec's value keyed as the spec, ``violations`` the
    specs it misses; every value is measured on the simulated response of the
    spec's scenario (``spec_scenarios``), not predicted.
    """

    achieved: dict[str, Num]
    meets_specs: bool
    violations: list[SpecViolationOut]
    spec_scenarios: dict[str, Any]
    gain_max_abs: float
    modes: list[ModeOut]
    method: str | None = Field(default=None, description="FSFB from specs: meet_specs | formula")
    moved_modes: list[Pair] | None = Field(
        default=None, description="FSFB from specs: the open-loop poles moved (upper of a pair)"
    )
    evaluated: int | None = Field(default=None, description="Candidates the search simulated")


class LQROut(DesignAnswerOut):
    """An LQR design with its Riccati solution."""

    riccati_relative_residual: float | None
    P: list[list[float]]


class SamplesOut(BaseModel):
    """How many of the grid's samples a decimated answer keeps."""

    returned: int
    of: int


class SimulateOut(BaseModel):
    """Time series of the requested outputs and every metric."""

    vehicle: str
    params: dict[str, float]
    t: list[float]
    road: dict[str, list[float]]
    outputs: dict[str, list[float]]
    units: dict[str, str]
    metrics: dict[str, Num]
    stable: bool
    warnings: list[str]
    controller: ControllerOut
    scenario: dict[str, Any]
    provenance: dict[str, Any]
    feasibility: FeasibilityOut
    spec_check: SpecCheckOut
    figure: dict[str, Any] | None = None
    samples: SamplesOut | None = Field(
        default=None,
        description="With max_points only: how many samples of the grid the series keep",
    )
    output_feedback: dict[str, Any] | None = Field(
        default=None,
        description="Output-feedback controllers only: the sensors' measurements (noise "
        "included), the noise seed and standard deviations; a discrete controller's sample "
        "instants and forces u[k]",
    )


class JobUrls(BaseModel):
    """Where to follow a job."""

    self: str
    stream: str
    cancel: str
    resume: str


class JobOut(BaseModel):
    """An optimisation job (a GA, or another registered kind)."""

    id: str
    kind: str = Field(default="ga", description="The optimiser running the job (ga, nsga2)")
    status: JobStatus
    vehicle: str
    seed: int
    created_at: float
    updated_at: float
    generations_done: int
    generations_total: int | None
    stop_reason: str | None
    error: str | None
    result: dict[str, Any] | None
    urls: JobUrls


class JobDetailOut(JobOut):
    """A GA job with its configuration and every stored generation."""

    config: dict[str, Any]
    history: list[dict[str, Any]]


class JobListOut(BaseModel):
    """A page of jobs."""

    items: list[JobOut]
    total: int
    limit: int
    offset: int


class CancelOut(BaseModel):
    """A cancellation was asked for."""

    id: str
    status: Literal["cancelling"]


class DesignOut(BaseModel):
    """A saved design."""

    id: str
    name: str
    vehicle: str
    created_at: float
    params: dict[str, float]
    controller: ControllerOut
    controller_spec: dict[str, Any]
    metrics: dict[str, Num]
    metrics_scenario: str
    provenance: dict[str, Any]
    feasibility: FeasibilityOut | None = Field(
        default=None, description="The verdict when it was saved (absent on old records)"
    )
    spec_check: SpecCheckOut | None = None


class DesignListOut(BaseModel):
    """A page of designs."""

    items: list[DesignOut]
    total: int
    limit: int
    offset: int


class FrequencyOut(BaseModel):
    """Bode magnitudes and phases per controller, with the closed-loop modes."""

    frequencies_hz: list[float]
    outputs: list[str]
    units: dict[str, str]
    input: str
    speed_m_s: float | None
    controllers: dict[str, dict[str, Any]]
    notes: list[str]


class SensitivityOut(BaseModel):
    """A one-at-a-time sensitivity study."""

    vehicle: str
    K: list[float]
    changes_pct: list[float]
    scenario: dict[str, Any]
    nominal: dict[str, Num]
    nominal_stable: bool
    metrics: list[str]
    cases: list[dict[str, Any]]
    tornado: dict[str, list[dict[str, Any]]]
    notes: list[str]


class MonteCarloOut(BaseModel):
    """A Monte Carlo robustness study."""

    vehicle: str
    K: list[float]
    uncertainty: dict[str, Any]
    scenario: dict[str, Any]
    parameters: list[str]
    n_samples: int
    n_stable: int
    fraction_stable: float
    nominal: dict[str, Num]
    nominal_stable: bool
    metrics: list[str]
    stats: dict[str, dict[str, Any]]
    histograms: dict[str, dict[str, Any]]
    notes: list[str]


class ComfortOut(BaseModel):
    """ISO 2631-1 comfort of a design and the signals (decimated for a plot)."""

    comfort: dict[str, Any]
    controller: ControllerOut
    t: list[float]
    a: list[float]
    a_w: list[float]
    road: list[float]
    scenario: dict[str, Any]


class SaturationOut(BaseModel):
    """A design with and without a force limit."""

    force_limit_n: float
    linear: dict[str, Num]
    limited: dict[str, Num]
    change: dict[str, Num]
    change_pct: dict[str, Num]
    metrics: list[str]
    demand_linear: dict[str, float]
    demand_limited: dict[str, float]
    fraction_saturated: float
    first_saturation_s: float | None
    notes: list[str]
    series: dict[str, Any] | None = Field(
        default=None,
        description="Responses to plot, linear against limited (t, outputs: name -> both)",
    )


class RoadOut(BaseModel):
    """An ISO 8608 profile."""

    x_m: list[float]
    z_m: list[float]
    rms_m: float
    road: dict[str, Any]
    profile: dict[str, Any]


# ------------------------------------------------------------------ multi-objective design
from core.optimisation.pareto import ParetoConfig  # noqa: E402 (this section's own import)


def _passive_only() -> dict[str, Any]:
    return {"passive": PassiveSpec(kind="passive")}


DesignName = Annotated[str, Field(min_length=1, max_length=64)]


class ParetoEvaluateRequest(_Strict):
    """Designs to measure on a multi-objective problem's objectives and constraints."""

    problem: ParetoConfig = Field(
        default_factory=ParetoConfig,
        description="The problem (vehicle, objectives, scenario, constraints) as for "
        "POST /api/pareto/jobs; its algorithm fields are not used",
    )
    controllers: dict[DesignName, ApiControllerSpec] = Field(
        default_factory=_passive_only,
        max_length=32,
        description="Designs by name: passive, FSFB, LQR, a gain, a saved design, a GA job",
    )
    references: bool = Field(
        default=False,
        description="Also the reference designs passive, fsfb (the paper's poles on the "
        "quarter-car, from the specs otherwise) and lqr (every gene 1); GA-LQR comes from a "
        "GA job (a controller {'kind': 'job'})",
    )


class ParetoDesignOut(BaseModel):
    """A design measured on a multi-objective problem."""

    name: str
    gain: list[Num]
    objectives: list[Num] = Field(description="In the order of the problem's objectives")
    metrics: dict[str, Num] = Field(description="Kernel metrics on the problem's scenario")
    constraints: dict[str, Num] = Field(description="G by constraint name, <= 0 where met")
    feasible: bool = Field(description="Every constraint met, finite objectives")
    feasibility: FeasibilityOut
    provenance: dict[str, Any]


class ObjectiveOut(BaseModel):
    """An objective: the metric it minimises (labels and units: GET /api/metrics)."""

    name: str
    key: str
    what: str


class ParetoEvaluateOut(BaseModel):
    """Designs on the objectives of a multi-objective problem."""

    objectives: list[ObjectiveOut]
    constraint_names: list[str]
    scenario: dict[str, Any] = Field(
        description="The scenario as POST /api/simulate takes it (road, duration_s, dt_s)"
    )
    grid: dict[str, float] = Field(description="The grid it resolves to: duration_s, dt_s")
    designs: dict[str, ParetoDesignOut]


class ParetoOptionsOut(BaseModel):
    """What a multi-objective run can be asked for."""

    objectives: list[ObjectiveOut]
    scenarios: dict[str, dict[str, Any]] = Field(description="Named scenarios: label, scenario")
    step_specs: dict[str, dict[str, str]] = Field(description="Step specs that may be constraints")
    defaults: dict[str, Any] = Field(description="The default configuration (ParetoConfig)")
    fields: dict[str, dict[str, Any]] = Field(
        description="Numeric settings: value, description, unit, limits (as /api/presets)"
    )


# ------------------------------------------------------------ output feedback (issue 13)
__all__ += [
    "ApiAnyControllerSpec",
    "DiscreteOut",
    "DiscreteRequest",
    "ExportOut",
    "LQGOut",
    "LQGRequest",
    "MarginsOut",
    "MarginsRequest",
    "SensorsOut",
]

#: Every controller a simulation, a saved design or a margins study takes.
ApiAnyControllerSpec = Annotated[
    PassiveSpec
    | FSFBSpec
    | LQRSpec
    | GainSpec
    | LQGSpec
    | StaticOutputSpec
    | DiscreteSpec
    | DesignRef
    | JobRef,
    Field(discriminator="kind"),
]


class _OutputFeedbackRequest(VehicleSpec):
    """What an output-feedback design answer is judged with."""

    max_force_n: float = Field(
        default=DesignSpecs.model_fields["max_force_n"].default,
        gt=0,
        le=1e8,
        description="Actuator force limit of the feasibility verdict [N]",
    )
    noise_seed: int | None = Field(
        default=DEFAULT_NOISE_SEED,
        ge=0,
        le=2**53,
        description="Seed of the sensor noise in the simulations of the verdict; null: none",
    )


class LQGRequest(_OutputFeedbackRequest, OutputFeedbackSettings):
    """LQG: the LQR of ``Q`` (or ``Q_diag``) and ``R`` with a Kalman filter on the sensors."""

    def spec(self) -> LQGSpec:
        """As the engine's controller spec."""
        return LQGSpec(
            kind="lqg", **self.model_dump(include=set(OutputFeedbackSettings.model_fields))
        )


class DiscreteRequest(_OutputFeedbackRequest, DiscreteSettings):
    """A discrete LQG at a sample rate, with a computation delay, by a method."""

    def spec(self) -> DiscreteSpec:
        """As the engine's controller spec."""
        return DiscreteSpec(
            kind="discrete", **self.model_dump(include=set(DiscreteSettings.model_fields))
        )


class MarginsRequest(VehicleSpec):
    """Controllers whose loops at the plant input are wanted (label -> controller)."""

    controllers: dict[Annotated[str, Field(min_length=1, max_length=40)], ApiAnyControllerSpec] = (
        Field(min_length=1, max_length=8, description="Label -> controller")
    )
    n_bode: int = Field(default=400, ge=10, le=4000, description="Bode/Nyquist points")


class SensorOut(BaseModel):
    """One sensor of the catalogue."""

    unit: str
    kind: str
    noise_density: float
    source: str
    road_velocity_feedthrough: bool


class SensorsOut(BaseModel):
    """The sensors a truck can carry, the default set, and the noise defaults."""

    vehicle: str
    sensors: dict[str, SensorOut]
    default: list[str]
    ideal: list[str]
    noise: dict[str, Any]
    discrete: dict[str, Any]
    notes: list[str]


class _OutputFeedbackOut(BaseModel):
    """An output-feedback design: state space, gains, poles, margins, verdict."""

    kind: str
    vehicle: str
    controller: dict[str, Any]
    K: list[float]
    K_controller: list[float]
    K_z: list[float]
    L: list[list[float]] | None
    M: list[list[float]] | None
    estimator: dict[str, Any]
    sensors: dict[str, Any]
    closed_loop_poles: list[Pair]
    stable: bool
    margins: dict[str, Any]
    lqr: dict[str, Any]
    metrics: dict[str, Num]
    comfort_metrics: dict[str, Num]
    feasibility: dict[str, Any]
    noise_seed: int | None
    notes: list[str]


class LQGOut(_OutputFeedbackOut):
    """A continuous LQG, with the static output feedback beside it."""

    static_output_feedback: dict[str, Any]


class DiscreteOut(_OutputFeedbackOut):
    """A discrete LQG, with its z-plane poles and its cost against the continuous LQG."""

    closed_loop_poles_z: list[Pair]
    continuous: dict[str, Any]


class MarginsOut(BaseModel):
    """Margins at the plant input, Bode and Nyquist data, per controller."""

    vehicle: str
    loops: dict[str, dict[str, Any]]
    notes: list[str]


class ExportFile(BaseModel):
    """One exported file."""

    name: str
    media_type: str
    text: str


class ExportOut(BaseModel):
    """A saved design exported in one format (one file, or a C header and source)."""

    design_id: str
    name: str
    format: Literal["python", "matlab", "c", "json"]
    files: list[ExportFile]
    notes: list[str]


# ------------------------------------------------------------ the pole-zero map (issue 11)
__all__ += ["PoleZeroOut", "PoleZeroRequest", "SpecRegionOut"]


class PoleZeroRequest(VehicleSpec):
    """The loops of a pole-zero map (label -> controller) and the specs of its overlay."""

    specs: DesignSpecs | None = Field(
        default=None, description="Specs whose dominant-pole region is drawn (none: no region)"
    )
    controllers: dict[Annotated[str, Field(min_length=1, max_length=40)], ApiControllerSpec] = (
        Field(default_factory=dict, max_length=8, description="Label -> controller")
    )


class SpecRegionOut(BaseModel):
    """Where a dominant pole meets the specs: left of ``-sigma``, inside the damping rays."""

    sigma_1_s: float = Field(description="4 / Ts, the settling line [1/s] (eq. 8)")
    zeta: float = Field(description="Damping ratio from Mp (eq. 7 inverted)")
    dominant_poles: list[Pair] = Field(description="The pair of eqs. (7)-(8)")


class PoleZeroLoopOut(BaseModel):
    """The poles of one loop and the zeros of the road -> each output."""

    poles: list[Pair]
    zeros: dict[str, list[Pair]] = Field(description="Output -> zeros of road -> output")


class PoleZeroOut(BaseModel):
    """Poles and zeros of the open loop and of each controller, with the specs' region."""

    vehicle: str
    road: str = Field(description="The road input of the zeros (the front axle's)")
    outputs: list[str]
    output_units: list[str]
    spec_region: SpecRegionOut | None
    open_loop: PoleZeroLoopOut
    loops: dict[str, PoleZeroLoopOut]
