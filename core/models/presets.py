"""The paper's parameter sets as named presets.

Quarter-car: Table 2. Half-car: Table 4 decoded as in paper-notes 12, with
the values the paper leaves out (paper-notes 13) filled by documented
assumptions, listed in :data:`HALF_CAR_ASSUMPTIONS` and the README section
"Model assumptions". Road: Table 5. Specs: the paper's design requirements.
"""

from __future__ import annotations

from core.models.params import BumpRoad, DesignSpecs, HalfCarParams, QuarterCarParams

__all__ = [
    "HALF_CAR_ASSUMPTIONS",
    "PAPER_BUMP_ROAD",
    "PAPER_FSFB_POLES",
    "PAPER_HALF_CAR",
    "PAPER_QUARTER_CAR",
    "PAPER_ROAD_DURATION_S",
    "PAPER_SPECS",
]

PAPER_QUARTER_CAR = QuarterCarParams(
    sprung_mass=4500.0,
    unsprung_mass=490.0,
    suspension_stiffness=59_600.0,
    suspension_damping=20_000.0,
    tyre_stiffness=770_700.0,
    tyre_damping=2_660.0,
)

_Q = PAPER_QUARTER_CAR

PAPER_HALF_CAR = HalfCarParams(
    a1=2.990,
    a2=1.988,
    b1=0.675,
    b2=0.675,
    cg_height=1.359,
    chassis_mass=18_135.0,
    bogie_mass=200.0,
    front_axle_mass=490.0,
    intermediate_axle_mass=1_700.0,
    rear_axle_mass=1_700.0,
    chassis_pitch_inertia=1.040e5,
    bogie_pitch_inertia=66.080,
    yaw_inertia=727_390.0,
    front_suspension_stiffness=_Q.suspension_stiffness,
    front_suspension_damping=_Q.suspension_damping,
    front_tyre_stiffness=_Q.tyre_stiffness,
    front_tyre_damping=_Q.tyre_damping,
    intermediate_suspension_stiffness=3_220_000.0,
    intermediate_suspension_damping=10_000.0,
    rear_suspension_stiffness=3_220_000.0,
    rear_suspension_damping=8_000.0,
    intermediate_tyre_stiffness=2 * _Q.tyre_stiffness,
    intermediate_tyre_damping=2 * _Q.tyre_damping,
    rear_tyre_stiffness=2 * _Q.tyre_stiffness,
    rear_tyre_damping=2 * _Q.tyre_damping,
    pivot_stiffness=1.0e8,
    pivot_damping=1.0e4,
)

#: What the paper does not give and we assume, field by field, with the reason.
HALF_CAR_ASSUMPTIONS: dict[str, str] = {
    "front_suspension_*, front_tyre_*": (
        "The paper gives no front values for the half-car; the quarter-car of Table 2 "
        "models the same front suspension, so its K2, C2, K1, C1 are used."
    ),
    "intermediate_tyre_*, rear_tyre_*": (
        "Not given. Twin tyres on each bogie axle: 2 K1 and 2 C1 per axle. With single "
        "tyres (K1) a mode at 1.54 Hz meets the 1.43 Hz bump frequency and the linear "
        "response explodes (pitch ~32 deg), which is implausible (paper-notes 13)."
    ),
    "pivot_stiffness, pivot_damping": (
        "Not given. The bogie hangs on a trunnion pin: modelled as a stiff vertical "
        "spring-damper (1e8 N/m, 1e4 N s/m) at a2 behind the CG, free in rotation, so "
        "the bogie keeps its own bounce and pitch DOFs (7-DOF model)."
    ),
    "bogie_pitch_inertia": (
        "Table 4 prints 66,080 kg m^2: read as 66.08 kg m^2 (66 080 would be absurd for a "
        "200 kg beam; paper-notes 12)."
    ),
    "cg_height, yaw_inertia": (
        "Listed in Table 4 but not used: the linear pitch-plane model has no longitudinal "
        "load transfer and no yaw."
    ),
}

PAPER_SPECS = DesignSpecs(
    overshoot_pct=25.0,
    settling_time_s=1.8,
    steady_state_error_pct=2.0,
    rms_body_accel_m_s2=0.315,
    working_space_m=0.127,
)

#: The paper's explicit FSFB poles (after eq. 20): dominant pair, and the
#: open-loop wheel-hop pair kept in place (paper-notes 4).
PAPER_FSFB_POLES: tuple[complex, ...] = (
    complex(-2.31, 2.938),
    complex(-2.31, -2.938),
    complex(-23.233, 31.343),
    complex(-23.233, -31.343),
)

PAPER_BUMP_ROAD = BumpRoad(height_m=0.3, wavelength_m=7.0, speed_m_s=10.0, start_m=50.0, n_bumps=3)
#: Table 5: simulation time t = 60 s.
PAPER_ROAD_DURATION_S = 60.0
