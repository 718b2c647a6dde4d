"""Parameter validation: nonphysical input is refused, naming the field and the limit."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import ValidationError

from core.models.params import (
    BumpRoad,
    CostWeights,
    HalfCarParams,
    QuarterCarParams,
    StepRoad,
    TimeGrid,
)
from core.models.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR


def _q(**kw: Any) -> QuarterCarParams:
    return QuarterCarParams.model_validate({**PAPER_QUARTER_CAR.model_dump(), **kw})


@pytest.mark.parametrize(
    ("field", "value", "limit"),
    [
        # the plausibility floors of core.models.params: 1 kg, 1 N/m, 1 cm, 0.01 kg m^2
        ("sprung_mass", 0.0, "greater than or equal to 1"),
        ("sprung_mass", -4500.0, "greater than or equal to 1"),
        ("unsprung_mass", float("nan"), "finite number"),
        ("suspension_stiffness", float("inf"), "finite number"),
        ("suspension_stiffness", 0.0, "greater than or equal to 1"),
        ("tyre_stiffness", -1.0, "greater than or equal to 1"),
        ("suspension_damping", -1.0, "greater than or equal to 0"),
        ("tyre_damping", -0.1, "greater than or equal to 0"),
        ("sprung_mass", 1e300, "less than or equal to 1000000"),
        ("tyre_stiffness", 1e308, "less than or equal to 10000000000"),
        ("sprung_mass", "heavy", "valid number"),
    ],
)
def test_quarter_car_nonphysical_is_refused(field: str, value: object, limit: str) -> None:
    with pytest.raises(ValidationError, match=f"(?s){field}.*{limit}"):
        _q(**{field: value})


@pytest.mark.parametrize(
    ("field", "value", "limit"),
    [
        ("chassis_mass", 0.0, "greater than or equal to 1"),
        ("bogie_pitch_inertia", -66.0, "greater than or equal to 0.01"),
        ("pivot_stiffness", float("nan"), "finite number"),
        ("rear_tyre_damping", -5.0, "greater than or equal to 0"),
        ("a1", 0.0, "greater than or equal to 0.01"),
        ("a2", 1e6, "less than or equal to 50"),
    ],
)
def test_half_car_nonphysical_is_refused(field: str, value: object, limit: str) -> None:
    with pytest.raises(ValidationError, match=f"(?s){field}.*{limit}"):
        HalfCarParams.model_validate({**PAPER_HALF_CAR.model_dump(), field: value})


def test_unknown_field_is_refused() -> None:
    with pytest.raises(ValidationError, match="(?s)sprung_mas.*Extra inputs are not permitted"):
        _q(sprung_mas=10.0)


def test_grid_limits() -> None:
    with pytest.raises(ValidationError, match="more than the limit 2000000"):
        TimeGrid(duration_s=600, dt_s=1e-4)
    with pytest.raises(ValidationError, match="(?s)duration_s.*greater than 0"):
        TimeGrid(duration_s=0, dt_s=1e-3)
    with pytest.raises(ValidationError, match="(?s)duration_s.*less than or equal to 600"):
        TimeGrid(duration_s=3.15e7, dt_s=1.0)


def test_road_limits() -> None:
    with pytest.raises(ValidationError, match=r"amplitude_m\n.*must be non-zero"):
        StepRoad(amplitude_m=0.0)
    with pytest.raises(ValidationError, match="(?s)height_m.*less than or equal to 1"):
        BumpRoad(height_m=3.0, wavelength_m=7, speed_m_s=10, start_m=50)
    with pytest.raises(ValidationError, match="at least one of"):
        CostWeights(q1_force=0, q2_position=0, q3_velocity=0)


def test_presets_are_consistent() -> None:
    # reference: paper-notes 12: 18 135 + 200 + 490 + 1 700 + 1 700 = 22 225 kg (m_v, Table 4)
    assert PAPER_HALF_CAR.total_mass == pytest.approx(22_225.0, abs=1e-9)
