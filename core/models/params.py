"""Validated parameter types, in SI units.

Every field carries its unit in its description and a physical range;
out-of-range, NaN and infinite values are refused by pydantic with a message
that names the field and the limit (``pydantic.ValidationError`` is a
``ValueError``). The paper's values live in :mod:`core.models.presets`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = [
    "MAX_HORIZON",
    "MAX_POINTS",
    "MAX_SEED",
    "BumpRoad",
    "BumpRoadTagged",
    "CostWeights",
    "DesignSpecs",
    "HalfCarParams",
    "HalfCosineBump",
    "HalfCosineBumpTagged",
    "QuarterCarParams",
    "StepRoad",
    "StepRoadTagged",
    "TimeGrid",
    "grid_points",
]

# Physical plausibility limits shared by all parameter types.
MAX_MASS = 1e6  # kg: 1000 t
MAX_INERTIA = 1e8  # kg m^2
MAX_STIFFNESS = 1e10  # N/m
MAX_DAMPING = 1e8  # N s/m
MAX_LENGTH = 50.0  # m
MAX_HORIZON = 600.0  # s
#: Default actuator force limit [N] (DesignSpecs.max_force_n). The paper gives none: 20 kN
#: is about 45 % of the front corner's static weight (4 500 kg x 9.81 m/s^2 = 44 kN), the
#: size of a hydraulic actuator for a heavy-vehicle active suspension, and 2.3x the peak
#: force of the paper's designs on the 1 m step (README "Conventions and choices").
MAX_FORCE_N = 20_000.0
MIN_DT = 1e-5  # s
MAX_POINTS = 2_000_000  # samples on one time grid
#: Largest seed: 2^53, so that any JSON client (which may hold numbers as doubles) keeps it exact
MAX_SEED = 2**53
# Lower plausibility limits: far below any vehicle, far enough from zero that no
# model is numerically singular (a 1e-300 N/m spring would make K singular)
MIN_MASS = 1.0  # kg
MIN_INERTIA = 1e-2  # kg m^2
MIN_STIFFNESS = 1.0  # N/m
MIN_LENGTH = 1e-2  # m

Mass = Annotated[float, Field(ge=MIN_MASS, le=MAX_MASS)]
Inertia = Annotated[float, Field(ge=MIN_INERTIA, le=MAX_INERTIA)]
Stiffness = Annotated[float, Field(ge=MIN_STIFFNESS, le=MAX_STIFFNESS)]
Damping = Annotated[float, Field(ge=0, le=MAX_DAMPING)]
Length = Annotated[float, Field(ge=MIN_LENGTH, le=MAX_LENGTH)]


class _Params(BaseModel):
    """Base: immutable, no unknown fields, no NaN or inf."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class _Road(_Params):
    """Base of the roads: ``kind`` tells them apart."""


class QuarterCarParams(_Params):
    """Quarter-car (2-DOF) parameters, paper Table 2 and eqs. (1)-(2)."""

    sprung_mass: Mass = Field(description="Sprung mass M2 [kg]")
    unsprung_mass: Mass = Field(description="Unsprung (axle) mass M1 [kg]")
    suspension_stiffness: Stiffness = Field(description="Suspension stiffness K2 [N/m]")
    suspension_damping: Damping = Field(description="Suspension damping C2 [N s/m]")
    tyre_stiffness: Stiffness = Field(description="Tyre stiffness K1 [N/m]")
    tyre_damping: Damping = Field(description="Tyre damping C1 [N s/m]")


class HalfCarParams(_Params):
    """Half-car (7-DOF, bogie rear axle) parameters, paper Table 4.

    Table 4 decoded as in paper-notes 12. The fields marked *assumption* are
    not given by the paper (paper-notes 13); see README "Model assumptions".
    """

    a1: Length = Field(description="Distance from the CG to the front axle a1 [m]")
    a2: Length = Field(description="Distance from the CG to the bogie centre (pivot) a2 [m]")
    b1: Length = Field(description="Bogie centre to intermediate axle b1 [m]")
    b2: Length = Field(description="Bogie centre to rear axle b2 [m]")
    cg_height: Annotated[float, Field(ge=0, le=MAX_LENGTH)] = Field(
        description="CG height h_CM [m] (not used by the linear pitch-plane model)"
    )
    chassis_mass: Mass = Field(description="Chassis (sprung) mass m_s [kg]")
    bogie_mass: Mass = Field(description="Bogie beam mass m_sb [kg]")
    front_axle_mass: Mass = Field(description="Front axle unsprung mass m1 [kg]")
    intermediate_axle_mass: Mass = Field(description="Intermediate axle unsprung mass m2 [kg]")
    rear_axle_mass: Mass = Field(description="Rear axle unsprung mass m3 [kg]")
    chassis_pitch_inertia: Inertia = Field(description="Chassis pitch inertia I_yy [kg m^2]")
    bogie_pitch_inertia: Inertia = Field(description="Bogie pitch inertia I_byy [kg m^2]")
    yaw_inertia: Inertia = Field(
        description="Vehicle yaw inertia I_zz [kg m^2] (not used in the pitch plane)"
    )
    front_suspension_stiffness: Stiffness = Field(
        description="Front suspension stiffness [N/m] (assumption: quarter-car K2)"
    )
    front_suspension_damping: Damping = Field(
        description="Front suspension damping [N s/m] (assumption: quarter-car C2)"
    )
    front_tyre_stiffness: Stiffness = Field(
        description="Front tyre stiffness [N/m] (assumption: quarter-car K1)"
    )
    front_tyre_damping: Damping = Field(
        description="Front tyre damping [N s/m] (assumption: quarter-car C1)"
    )
    intermediate_suspension_stiffness: Stiffness = Field(
        description="Intermediate suspension stiffness k_s2 [N/m]"
    )
    intermediate_suspension_damping: Damping = Field(
        description="Intermediate suspension damping c_s2 [N s/m]"
    )
    rear_suspension_stiffness: Stiffness = Field(description="Rear suspension stiffness k_s3 [N/m]")
    rear_suspension_damping: Damping = Field(description="Rear suspension damping c_s3 [N s/m]")
    intermediate_tyre_stiffness: Stiffness = Field(
        description="Intermediate axle tyre stiffness [N/m] (assumption: twin tyres, 2 K1)"
    )
    intermediate_tyre_damping: Damping = Field(
        description="Intermediate axle tyre damping [N s/m] (assumption: twin tyres, 2 C1)"
    )
    rear_tyre_stiffness: Stiffness = Field(
        description="Rear axle tyre stiffness [N/m] (assumption: twin tyres, 2 K1)"
    )
    rear_tyre_damping: Damping = Field(
        description="Rear axle tyre damping [N s/m] (assumption: twin tyres, 2 C1)"
    )
    pivot_stiffness: Stiffness = Field(
        description="Chassis-bogie pivot (trunnion) vertical stiffness [N/m] (assumption)"
    )
    pivot_damping: Damping = Field(
        description="Chassis-bogie pivot (trunnion) vertical damping [N s/m] (assumption)"
    )

    @property
    def total_mass(self) -> float:
        """Half-car mass m_v [kg]: chassis + bogie + three axles."""
        return (
            self.chassis_mass
            + self.bogie_mass
            + self.front_axle_mass
            + self.intermediate_axle_mass
            + self.rear_axle_mass
        )


def grid_points(duration_s: float, dt_s: float) -> int:
    """Samples of a grid ``0, dt, ..., duration``, both ends included: the one count.

    Examples
    --------
    >>> grid_points(5.0, 1e-3)
    5001
    """
    return round(duration_s / dt_s) + 1


class TimeGrid(_Params):
    """A uniform simulation grid from 0 to ``duration_s`` inclusive."""

    duration_s: float = Field(gt=0, le=MAX_HORIZON, description="Simulation horizon [s]")
    dt_s: float = Field(ge=MIN_DT, le=1.0, description="Sample interval [s]")

    @model_validator(mode="after")
    def _check_points(self) -> TimeGrid:
        if self.dt_s > self.duration_s:
            raise ValueError(
                f"dt_s ({self.dt_s} s) must not exceed duration_s ({self.duration_s} s)"
            )
        if self.n_points > MAX_POINTS:
            raise ValueError(
                f"duration_s / dt_s gives {self.n_points} points, more than the limit {MAX_POINTS}"
            )
        return self

    @property
    def n_points(self) -> int:
        """Number of samples, both ends included."""
        return grid_points(self.duration_s, self.dt_s)


class StepRoad(_Road):
    """A road step of ``amplitude_m`` at t = 0 on every axle (the paper's unit step)."""

    kind: Literal["step"] = "step"
    amplitude_m: float = Field(
        default=1.0,
        ge=-1.0,
        le=1.0,
        description="Step height [m], non-zero (0 < |h| <= 1 m: the step metrics are "
        "relative to it)",
        # "non-zero" is not in the schema: JSON Schema says it only with "not" (or an
        # "anyOf" of the two signs, whose negation is a "not"), from which schemathesis
        # cannot generate cases below the document root; README "API rules" lists it
    )

    @field_validator("amplitude_m")
    @classmethod
    def _nonzero(cls, h: float) -> float:
        if h == 0:
            raise ValueError("must be non-zero (the step metrics are relative to it)")
        return h


class BumpRoad(_Road):
    """Sinusoidal bumps of paper eqs. (22)-(24) and Table 5 (paper-notes 14).

    Each axle ``i`` sees ``h sin(2 pi / L (v t - x_i))`` for ``n_bumps`` full
    periods once it reaches the bump start ``d``, flat road before and after.
    """

    kind: Literal["bumps"] = "bumps"
    height_m: float = Field(gt=0, le=1.0, description="Bump height h [m]")
    wavelength_m: float = Field(gt=0.1, le=1000.0, description="Bump length L [m]")
    speed_m_s: float = Field(gt=0.1, le=60.0, description="Longitudinal speed v_x [m/s]")
    start_m: float = Field(ge=0, le=10_000.0, description="Bump start position d [m]")
    n_bumps: int = Field(
        default=3, ge=1, le=1000, description="Number of full sine periods (assumption)"
    )


class HalfCosineBump(_Road):
    """One half-cosine (haversine) bump ``h/2 (1 - cos(2 pi s / L))`` over 0 <= s <= L."""

    kind: Literal["half_cosine"] = "half_cosine"
    height_m: float = Field(gt=0, le=1.0, description="Bump height h [m]")
    length_m: float = Field(gt=0.05, le=1000.0, description="Bump length L [m]")
    speed_m_s: float = Field(gt=0.1, le=60.0, description="Longitudinal speed v_x [m/s]")
    start_m: float = Field(ge=0, le=10_000.0, description="Bump start position d [m]")


# Roads in a discriminated union (a scenario's road): there a JSON client must name the
# kind, and the schema says so; in Python a StepRoad() is a step by default.
class StepRoadTagged(StepRoad):
    """A road step (``kind`` required)."""

    kind: Literal["step"]


class BumpRoadTagged(BumpRoad):
    """Sinusoidal bumps (``kind`` required)."""

    kind: Literal["bumps"]


class HalfCosineBumpTagged(HalfCosineBump):
    """A half-cosine bump (``kind`` required)."""

    kind: Literal["half_cosine"]


class DesignSpecs(_Params):
    """Design requirements (paper section GA-LQR III and the FSFB specs)."""

    overshoot_pct: float = Field(
        gt=0, lt=100, description="Maximum overshoot Mp of the body position step [%]"
    )
    # below 10 ms no vehicle body settles, and 4 / Ts (above 400 1/s) leaves the
    # range any actuator reaches; the bound keeps the spec region finite
    settling_time_s: float = Field(
        ge=0.01, le=60, description="2 % settling time Ts [s] (at least 10 ms)"
    )
    steady_state_error_pct: float = Field(
        ge=0, le=100, description="Steady-state error of the body position [%]"
    )
    rms_body_accel_m_s2: float = Field(
        gt=0,
        le=100,
        description="RMS body acceleration limit (0.315: the ISO 2631 'not uncomfortable' band "
        "edge, stated for the Wk-weighted RMS) [m/s^2]",
    )
    working_space_m: float = Field(gt=0, le=5, description="Peak suspension working space [m]")
    max_force_n: float = Field(
        default=MAX_FORCE_N,
        gt=0,
        le=1e7,
        description="Peak actuator force on the 1 m road step [N]",
    )


class CostWeights(_Params):
    """Fixed evaluation weights of the quadratic cost J of eq. (11).

    ``J = int q1 fa^2 + q2 (Z2 - Z2_final)^2 + q3 (dZ2/dt)^2 dt``. These are
    *evaluation* weights, separate from the LQR design weights (paper-notes
    7). The defaults normalise by 10 kN, 1 m (the paper's unit step) and
    1 m/s (Bryson's rule), so J is in seconds.
    """

    q1_force: float = Field(default=1e-8, ge=0, le=1e6, description="Weight on fa^2 [1/N^2]")
    q2_position: float = Field(
        default=1.0, ge=0, le=1e12, description="Weight on the body position deviation [1/m^2]"
    )
    q3_velocity: float = Field(
        default=1.0, ge=0, le=1e12, description="Weight on the body velocity^2 [s^2/m^2]"
    )

    @model_validator(mode="after")
    def _not_all_zero(self) -> CostWeights:
        if self.q1_force == self.q2_position == self.q3_velocity == 0:
            raise ValueError("at least one of q1_force, q2_position, q3_velocity must be > 0")
        return self
