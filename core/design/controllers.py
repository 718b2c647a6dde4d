"""Controller specifications and their design: the one place a spec becomes a gain.

A :data:`ControllerSpec` says *what* controller is wanted (passive, pole
placement from poles or from the specs, LQR from weights, an explicit gain);
:func:`design_controller` turns it into a :class:`core.models.loop.StateFeedback`
for a model. The service, the CLI and the benchmarks share these types; the
service only adds references to stored designs and jobs, which it resolves to
a :class:`GainSpec` before the engine sees them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, model_validator

from core.base.errors import DesignError, GainError, WeightError
from core.design.methods import design_lqr, design_place, passive
from core.models.loop import ControllerKind, StateFeedback, check_gain, closed_loop_matrix

if TYPE_CHECKING:
    from core.design.fsfb_search import SpecPlacement
from core.models.loop import MAX_CLOSED_LOOP_CONDITION
from core.models.model import StateSpaceModel
from core.models.params import DesignSpecs
from core.models.presets import PAPER_SPECS
from core.models.sensors import MAX_NOISE_DENSITY, MIN_NOISE_DENSITY

__all__ = [
    "DESIGNERS",
    "MAX_STATES",
    "OUTPUT_FEEDBACK_KINDS",
    "ControllerSpec",
    "DiagWeight",
    "DiscreteSettings",
    "DiscreteSpec",
    "FSFBSpec",
    "GainEntry",
    "GainSpec",
    "LQGSpec",
    "LQRSpec",
    "LQRWeights",
    "OutputFeedbackSettings",
    "OutputFeedbackSpec",
    "PassiveSpec",
    "PlacementTarget",
    "Pole",
    "SensorChoice",
    "StaticOutputSpec",
    "Weight",
    "design_controller",
    "gain_controller",
    "parse_controller_spec",
    "place_fsfb",
]

__all__ += [
    "OUTPUT_FEEDBACK_KINDS",
    "AnyControllerSpec",
    "DiscreteSettings",
    "DiscreteSpec",
    "LQGSpec",
    "OutputFeedbackSettings",
    "OutputFeedbackSpec",
    "SensorChoice",
    "StaticOutputSpec",
    "parse_controller_spec",
]

#: The most states a vehicle has (the half-car): bounds every list in a spec.
MAX_STATES = 14

#: A weight of Q: bounded like R, so that no Riccati solve overflows.
Weight = Annotated[float, Field(ge=-1e12, le=1e12)]
#: A diagonal weight: Q >= 0 needs every diagonal entry >= 0.
DiagWeight = Annotated[float, Field(ge=0, le=1e12)]
QRow = Annotated[list[Weight], Field(max_length=MAX_STATES)]
#: A closed-loop pole ``[re, im]`` [1/s]: in the open left half-plane.
Pole = tuple[
    Annotated[float, Field(ge=-1e6, lt=0, description="Re < 0 [1/s]")],
    Annotated[float, Field(ge=-1e6, le=1e6, description="Im [rad/s]")],
]
GainEntry = Annotated[float, Field(ge=-1e12, le=1e12)]


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class PassiveSpec(_Spec):
    """No control force (``K = 0``)."""

    kind: Literal["passive"]


class PlacementTarget(_Spec):
    """What pole placement aims at: explicit ``poles``, or ``specs`` (default the paper's)."""

    poles: list[Pole] | None = Field(
        default=None, max_length=MAX_STATES, description="One pole per state as [re, im]"
    )
    specs: DesignSpecs | None = Field(default=None, description="Used when poles is null")
    method: Literal["meet_specs", "formula"] = Field(
        default="meet_specs",
        description="From specs: 'meet_specs' (search on the simulated response) or 'formula' "
        "(eqs. 7-8 as printed)",
    )
    modes: list[Pole] | None = Field(
        default=None,
        max_length=MAX_STATES,
        description="From specs: the open-loop poles to move, as [re, im] (both of a pair); "
        "default: the dominant reachable body mode",
    )


class FSFBSpec(PlacementTarget):
    """Pole placement: explicit ``poles``, or from ``specs`` (default the paper's).

    From specs, ``method`` says how (:mod:`core.design.fsfb_search`): ``"meet_specs"``
    (default) searches placements of the chosen ``modes`` until the simulated
    1 m step meets Mp, Ts, the steady-state error and ``max_force_n``;
    ``"formula"`` places the pair of eqs. (7)-(8) as printed. ``modes`` are
    open-loop poles to move (default: the mode that dominates the body
    response among those the actuator reaches); every other pole stays.
    """

    kind: Literal["fsfb"]


class LQRWeights(_Spec):
    """LQR weights: ``Q`` (full matrix) or ``Q_diag`` (its diagonal), exactly one, and ``R``."""

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        frozen=True,
        # "exactly one of Q and Q_diag" is not in the schema: as a oneOf below the
        # document root, schemathesis' negative generation builds a "not" of it that it
        # cannot generate from (README "API rules" lists it; the validator names it)
    )

    Q: list[QRow] | None = Field(
        default=None,
        max_length=MAX_STATES,
        description="State weight matrix (n x n), entries in +-1e12; give Q or Q_diag",
    )
    Q_diag: list[DiagWeight] | None = Field(
        default=None, max_length=MAX_STATES, description="Diagonal of Q (n values >= 0); or Q"
    )
    R: float = Field(
        ge=1e-16, le=1e12, description="Force weight [1/N^2] (Bryson: 1 / (max force)^2)"
    )

    @model_validator(mode="after")
    def _one_q(self) -> LQRWeights:
        if (self.Q is None) == (self.Q_diag is None):
            raise ValueError("give exactly one of Q (n x n) and Q_diag (n values)")
        return self

    def weights(self, n: int) -> np.ndarray:
        """``Q`` as an (n, n) array.

        Raises
        ------
        WeightError
            A diagonal of the wrong length, or a matrix that is not square.
        """
        if self.Q_diag is not None:
            if len(self.Q_diag) != n:
                raise WeightError(
                    f"Q_diag has {len(self.Q_diag)} values but the model has {n} states",
                    loc=("Q_diag",),
                )
            return np.diag(np.asarray(self.Q_diag, dtype=float))
        assert self.Q is not None
        if any(len(row) != len(self.Q) for row in self.Q):
            raise WeightError(
                "Q must be a square matrix (every row as long as the number of rows)", loc=("Q",)
            )
        return np.asarray(self.Q, dtype=float).reshape(len(self.Q), len(self.Q))


class LQRSpec(LQRWeights):
    """LQR from weights."""

    kind: Literal["lqr"]


class GainSpec(_Spec):
    """An explicit gain ``u = -K x`` on the physical state."""

    kind: Literal["gain"]
    K: list[GainEntry] = Field(max_length=MAX_STATES, description="One entry per state")
    origin: ControllerKind = Field(
        default="lqr", description="How the gain was obtained (for display): its design method"
    )


ControllerSpec = Annotated[PassiveSpec | FSFBSpec | LQRSpec | GainSpec, Field(discriminator="kind")]


# ---------------------------------------------------------------- output feedback (issue 13)
# Not members of ControllerSpec: that union is "a spec -> a gain" (design_controller returns
# a StateFeedback, and every study takes it); these specs become dynamic controllers
# y -> u (core.output_feedback.designs.design_output_feedback). AnyControllerSpec is both.

#: ISO 8608 road classes (the process noise of the estimator).
RoadClass = Literal["A", "B", "C", "D", "E", "F", "G", "H"]


class SensorChoice(_Spec):
    """A measured signal and, optionally, its own noise density."""

    name: str = Field(
        min_length=1,
        max_length=80,
        description="A sensor of GET /api/sensors/{vehicle}, or 'state:<state name>' (an ideal "
        "sensor of one state: analysis only, needs a noise_density)",
    )
    noise_density: float | None = Field(
        default=None,
        ge=MIN_NOISE_DENSITY,
        le=MAX_NOISE_DENSITY,
        description="One-sided noise density rho [unit/sqrt(Hz)]; null: the catalogue default",
    )


class OutputFeedbackSettings(LQRWeights):
    """An output-feedback design: the LQR weights of its state-feedback part, sensors, noise."""

    sensors: list[SensorChoice] | None = Field(
        default=None,
        min_length=1,
        max_length=64,
        description="The measured signals; null: the vehicle's default set (GET /api/sensors)",
    )
    road_class: RoadClass = Field(
        default="C",
        description="ISO 8608 class of the process noise: white road velocity, intensity "
        "2 pi^2 n0^2 Gd(n0) v per axle",
    )
    speed_m_s: float = Field(
        default=10.0, gt=0.1, le=60, description="Vehicle speed of the process noise [m/s]"
    )
    force_noise_density: float = Field(
        default=0.0,
        ge=0,
        # 100 N/sqrt(Hz) already recovers the LQR's margins; beyond 1e4 the filter's
        # process noise outweighs the sensors' by 1e20 and its Riccati solve is singular
        le=1e4,
        description="Fictitious actuator-force noise [N/sqrt(Hz)] for robustness (loop-transfer "
        "recovery at the plant input), at most 1e4; 0: the road is the only process noise",
    )


class DiscreteSettings(OutputFeedbackSettings):
    """A discrete output-feedback design: sample rate, computation delay and method."""

    sample_rate_hz: float = Field(
        default=200.0, ge=1, le=100_000, description="ECU sample rate [Hz]"
    )
    delay_samples: int = Field(
        default=1, ge=0, le=20, description="Computation delay [whole samples]"
    )
    method: Literal["dlqr", "tustin", "zoh"] = Field(
        default="dlqr",
        description="dlqr: designed in discrete time (dlqr, dlqe, delay compensated); tustin, "
        "zoh: the continuous LQG discretised (delay not compensated)",
    )


class LQGSpec(OutputFeedbackSettings):
    """LQG: the LQR gain with a Kalman filter on the chosen sensors (continuous time)."""

    kind: Literal["lqg"]


class StaticOutputSpec(OutputFeedbackSettings):
    """Static output feedback ``u = -F y`` fitted to the LQR gain (for comparison)."""

    kind: Literal["static_output"]


class DiscreteSpec(DiscreteSettings):
    """A discrete LQG at a sample rate with a computation delay (an ECU's controller)."""

    kind: Literal["discrete"]


#: The output-feedback specs.
OutputFeedbackSpec = LQGSpec | StaticOutputSpec | DiscreteSpec
#: Their kinds.
OUTPUT_FEEDBACK_KINDS = ("lqg", "static_output", "discrete")
#: Every controller a simulation takes: state feedback and output feedback.
AnyControllerSpec = Annotated[
    PassiveSpec | FSFBSpec | LQRSpec | GainSpec | LQGSpec | StaticOutputSpec | DiscreteSpec,
    Field(discriminator="kind"),
]
_ANY_SPEC: TypeAdapter[Any] = TypeAdapter(AnyControllerSpec)


def parse_controller_spec(data: Any) -> Any:
    """Any controller spec from its JSON form (e.g. a saved design's ``controller_spec``).

    Raises
    ------
    pydantic.ValidationError
        ``data`` is not a controller spec.
    """
    return _ANY_SPEC.validate_python(data)


def gain_controller(model: StateSpaceModel, K: Any, kind: ControllerKind = "lqr") -> StateFeedback:
    """A controller from an explicit gain, checked.

    Raises
    ------
    GainError
        A gain of the wrong length, not finite, or whose closed loop is
        singular (condition number above :data:`MAX_CLOSED_LOOP_CONDITION`:
        a pole at the origin, no steady state).
    """
    Ka = np.asarray(K, dtype=float).reshape(1, -1)
    if Ka.shape[1] != model.n_states:
        raise GainError(
            f"K has {Ka.shape[1]} entries but the {model.name} has {model.n_states} states",
            loc=("K",),
        )
    Ka = check_gain(model, Ka)
    closed = closed_loop_matrix(model, Ka)
    with np.errstate(all="ignore"):
        cond = float(np.linalg.cond(closed)) if np.all(np.isfinite(closed)) else math.inf
    if not cond <= MAX_CLOSED_LOOP_CONDITION:
        raise GainError(
            f"the closed loop A - B K is singular (condition number {cond:.3g}, more than the "
            f"limit {MAX_CLOSED_LOOP_CONDITION:g}): a pole at the origin, no steady state",
            loc=("K",),
        )
    poles = np.asarray(np.linalg.eigvals(closed), dtype=complex)
    return StateFeedback(kind, Ka, poles[np.lexsort((poles.imag, -poles.real))])


def place_fsfb(model: StateSpaceModel, spec: FSFBSpec) -> SpecPlacement:
    """FSFB from ``spec.specs`` (default the paper's) by ``spec.method`` on ``spec.modes``.

    Raises
    ------
    DesignError
        A mode to move that the actuator cannot reach, or poles the model lacks.
    """
    from core.design.fsfb_search import place_for_specs  # imports the kernel: loaded on use
    from core.models.vehicles import vehicle_of_model

    move = None if spec.modes is None else [complex(re, im) for re, im in spec.modes]
    return place_for_specs(
        model,
        vehicle_of_model(model).name,
        spec.specs or PAPER_SPECS,
        method=spec.method,
        move=move,
    )


def design_controller(model: StateSpaceModel, spec: ControllerSpec) -> StateFeedback:
    """The controller ``spec`` describes, designed for ``model``.

    Raises
    ------
    DesignError
        The design is not possible as asked (bad poles, an uncontrollable
        mode that would have to move, inadmissible weights, a bad gain).

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> c = design_controller(m, LQRSpec(kind="lqr", Q_diag=[100, 1, 62, 1], R=1e-8))
    >>> c.kind, c.stable
    ('lqr', True)
    """
    for cls in type(spec).__mro__:  # a per-vehicle subclass designs as its base
        designer = DESIGNERS.get(cls)
        if designer is not None:
            return designer(model, spec)
    raise DesignError(f"no design method for a {type(spec).__name__}")


def _design_passive(model: StateSpaceModel, spec: Any) -> StateFeedback:
    return passive(model)


def _design_fsfb(model: StateSpaceModel, spec: Any) -> StateFeedback:
    if spec.poles is not None:
        return design_place(model, [complex(re, im) for re, im in spec.poles])
    return place_fsfb(model, spec).feedback


def _design_lqr(model: StateSpaceModel, spec: Any) -> StateFeedback:
    return design_lqr(model, spec.weights(model.n_states), spec.R)


def _design_gain(model: StateSpaceModel, spec: Any) -> StateFeedback:
    return gain_controller(model, spec.K, spec.origin)


#: The design method of each state-feedback spec type: ``(model, spec) -> StateFeedback``.
#: :func:`design_controller` dispatches through it; a new kind adds its spec type here
#: (and to :data:`ControllerSpec`) and its entry to :data:`core.design.kinds.CONTROLLER_KINDS`.
DESIGNERS: dict[type[BaseModel], Callable[[StateSpaceModel, Any], StateFeedback]] = {
    PassiveSpec: _design_passive,
    FSFBSpec: _design_fsfb,
    LQRSpec: _design_lqr,
    GainSpec: _design_gain,
}
