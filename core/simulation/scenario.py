"""Scenarios: what a design is simulated on (a road and a time grid).

:class:`Scenario` is a resolved one (a road, a grid, a sensor-noise seed, and a
name where it has one: the spec check's "step" and "comfort", an export's);
:class:`ScenarioSpec` is a simulation request's scenario (any road, the vehicle's
default grid where none is given); :class:`GAScenario` is the scenario on
which an optimiser judges the fitness terms of a candidate, and
:func:`vehicle_scenario` a vehicle's documented default of it (also the
comfort scenario of the spec check).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from core.base.errors import ScenarioError
from core.models.iso8608 import ISO8608Road, ISO8608RoadTagged, road_duration_s
from core.models.model import StateSpaceModel
from core.models.params import (
    MAX_POINTS,
    BumpRoad,
    BumpRoadTagged,
    HalfCosineBumpTagged,
    StepRoad,
    StepRoadTagged,
    TimeGrid,
    grid_points,
)
from core.models.presets import PAPER_BUMP_ROAD
from core.models.roads import Road
from core.models.sensors import DEFAULT_NOISE_SEED
from core.models.vehicles import Vehicle, vehicle

__all__ = ["GAScenario", "RoadSpec", "Scenario", "ScenarioSpec", "vehicle_scenario"]

RoadSpec = Annotated[
    StepRoadTagged | BumpRoadTagged | HalfCosineBumpTagged | ISO8608RoadTagged,
    Field(discriminator="kind"),
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


@dataclass(frozen=True)
class Scenario:
    """A resolved scenario: a road, a time grid and a sensor-noise seed, named where it is.

    Attributes
    ----------
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
    noise_seed : int or None
        Seed of the sensor noise of an output-feedback controller (None: none).
    name, description : str
        For a named scenario (the spec check's ``"step"`` and ``"comfort"``).
    """

    road: Road
    grid: TimeGrid
    noise_seed: int | None = 0
    name: str = ""
    description: str = ""

    def to_json(self) -> dict[str, object]:
        """Name, description, road and grid."""
        return {
            "name": self.name,
            "description": self.description,
            "road": self.road.model_dump(),
            "duration_s": self.grid.duration_s,
            "dt_s": self.grid.dt_s,
        }


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


def _step_road() -> StepRoadTagged:
    return StepRoadTagged(kind="step")


class ScenarioSpec(_Strict):
    """A road, a time grid and a sensor-noise seed; an unset grid is the vehicle's default."""

    road: RoadSpec = Field(default_factory=_step_road)
    duration_s: float | None = Field(
        default=None,
        ge=0.1,
        le=600,
        description="Horizon [s]; default: the vehicle's step grid (quarter-car 5 s, half-car "
        "20 s) for a step, 60 s for bumps, the whole profile for an ISO 8608 road",
    )
    dt_s: float | None = Field(
        default=None,
        ge=1e-4,
        le=0.1,
        description="Grid step [s]; default: the vehicle's (step 1 ms / 2 ms, roads 5 ms)",
    )
    noise_seed: int | None = Field(
        default=DEFAULT_NOISE_SEED,
        ge=0,
        le=2**53,
        description="Seed of the sensor noise of an output-feedback controller (lqg, "
        "static_output, discrete); null: no noise. State feedback reads no sensor.",
    )

    def values(self, v: Vehicle, model: StateSpaceModel) -> tuple[float, float]:
        """``(duration_s, dt_s)``: the given ones, or the vehicle's defaults for this road."""
        base = v.step_grid if isinstance(self.road, StepRoad) else v.road_grid
        duration = self.duration_s
        if duration is None and isinstance(self.road, ISO8608Road):
            duration = min(600.0, road_duration_s(self.road, model.axle_positions_m))
        return (
            base.duration_s if duration is None else duration,
            base.dt_s if self.dt_s is None else self.dt_s,
        )

    def grid(self, v: Vehicle, model: StateSpaceModel) -> TimeGrid:
        """The time grid of this scenario for a vehicle.

        Raises
        ------
        ScenarioError
            An inconsistent grid (``dt_s`` above ``duration_s``, too many points),
            located at ``scenario``.
        """
        duration, dt = self.values(v, model)
        try:
            return TimeGrid(duration_s=duration, dt_s=dt)
        except ValidationError as exc:
            msg = "; ".join(
                str(e.get("msg", "")).removeprefix("Value error, ") for e in exc.errors()
            )
            raise ScenarioError(f"scenario: {msg}", loc=("scenario",)) from None


class GAScenario(_Frozen):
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
    duration_s: float = Field(default=5.0, ge=1.0, le=600, description="Horizon [s]")
    dt_s: float = Field(default=1e-3, ge=1e-4, le=0.1, description="Grid step [s]")

    @model_validator(mode="after")
    def _points(self) -> GAScenario:
        # the one limit of a time grid (core.models.params.MAX_POINTS): the fused kernel's memory
        # does not grow with the horizon, so a GA grid needs no lower cap of its own (the
        # service bounds population x points by max_ga_samples)
        n = grid_points(self.duration_s, self.dt_s)
        if n > MAX_POINTS:
            raise ValueError(
                f"duration_s / dt_s gives {n} points, more than the limit {MAX_POINTS}"
            )
        return self

    @property
    def grid(self) -> TimeGrid:
        """The time grid of the scenario."""
        return TimeGrid(duration_s=self.duration_s, dt_s=self.dt_s)


def vehicle_scenario(vehicle_name: str) -> GAScenario:
    """The documented default scenario of a vehicle
    (:attr:`core.models.vehicles.Vehicle.ga_scenario`)."""
    return GAScenario(**vehicle(vehicle_name).ga_scenario)
