"""Validated parameter types, in SI units.

Every field carries its unit in its description and a physical range;
out-of-range, NaN and infinite values are refused by pydantic with a message
that names the field and the limit (``pydantic.ValidationError`` is a
``ValueError``). The paper's values live in :mod:`core.presets`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = [
    "BumpRoad",
    "CostWeights",
    "DesignSpecs",
    "HalfCarParams",
    "HalfCosineBump",
    "QuarterCarParams",
    "StepRoad",
    "TimeGrid",
]

# Physical plausibility limits shared by all parameter types.
MAX_MASS = 1e6  # kg: 1000 t
MAX_INERTIA = 1e8  # kg m^2
MAX_STIFFNESS = 1e10  # N/m
MAX_DAMPING = 1e8  # N s/m
MAX_LENGTH = 50.0  # m
MAX_HORIZON = 600.0  # s
MIN_DT = 1e-5  # s
MAX_POINTS = 2_000_000  # samples on one time grid

Mass = Annotated[float, Field(gt=0, le=MAX_MASS)]
Inertia = Annotated[float, Field(gt=0, le=MAX_INERTIA)]
Stiffness = Annotated[float, Field(gt=0, le=MAX_STIFFNESS)]
Damping = Annotated[float, Field(ge=0, le=MAX_DAMPING)]
Length = Annotated[float, Field(gt=0, le=MAX_LENGTH)]


class _Params(BaseModel):
    """Base: immutable, no unknown fields, no NaN or inf."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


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
        return round(self.duration_s / self.dt_s) + 1


class StepRoad(_Params):
    """A road step of ``amplitude_m`` at t = 0 on every axle (the paper's unit step)."""

    kind: Literal["step"] = "step"
    amplitude_m: float = Field(
        default=1.0, ge=-1.0, le=1.0, description="Step height [m] (|h| <= 1 m)"
    )

    @model_validator(mode="after")
    def _nonzero(self) -> StepRoad:
        if self.amplitude_m == 0:
            raise ValueError("amplitude_m must be non-zero (step metrics are relative to it)")
        return self


class BumpRoad(_Params):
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


class HalfCosineBump(_Params):
    """One half-cosine (haversine) bump ``h/2 (1 - cos(2 pi s / L))`` over 0 <= s <= L."""

    kind: Literal["half_cosine"] = "half_cosine"
    height_m: float = Field(gt=0, le=1.0, description="Bump height h [m]")
    length_m: float = Field(gt=0.05, le=1000.0, description="Bump length L [m]")
    speed_m_s: float = Field(gt=0.1, le=60.0, description="Longitudinal speed v_x [m/s]")
    start_m: float = Field(ge=0, le=10_000.0, description="Bump start position d [m]")


class DesignSpecs(_Params):
    """Design requirements (paper section GA-LQR III and the FSFB specs)."""

    overshoot_pct: float = Field(
        gt=0, lt=100, description="Maximum overshoot Mp of the body position step [%]"
    )
    settling_time_s: float = Field(gt=0, le=60, description="2 % settling time Ts [s]")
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
