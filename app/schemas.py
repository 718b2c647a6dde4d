"""Request and response schemas of the API (pydantic), grouped by area.

Vehicle parameters are sent as *overrides* of the paper's preset: every
field optional, with the same limits as the engine's parameter types, so a
client sends only what it changes and the OpenAPI schema still states each
field's unit and range.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, cast

import orjson
from pydantic import BaseModel, ConfigDict, Field, create_model, field_validator
from pydantic.fields import FieldInfo

from core.params import (
    BumpRoad,
    CostWeights,
    DesignSpecs,
    HalfCarParams,
    HalfCosineBump,
    QuarterCarParams,
    StepRoad,
)

__all__ = [
    "ControllerSpec",
    "DesignCreate",
    "HalfCarOverrides",
    "LQRRequest",
    "ModelRequest",
    "PlaceRequest",
    "QuarterCarOverrides",
    "ScenarioSpec",
    "SimulateRequest",
]

Vehicle = Literal["quarter-car", "half-car"]
MAX_STATES = 14


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


def _partial(model: type[BaseModel], name: str) -> type[BaseModel]:
    """``model`` with every field optional (default None), limits kept."""
    fields: dict[str, Any] = {}
    for fname, info in model.model_fields.items():
        new = FieldInfo.merge_field_infos(info, default=None)
        fields[fname] = (cast(Any, info.annotation) | None, new)
    partial: type[BaseModel] = create_model(
        name,
        __config__=ConfigDict(extra="forbid", allow_inf_nan=False),
        __doc__=f"Overrides of the paper's {model.__name__}; unset fields keep the preset.",
        **fields,
    )
    return partial


QuarterCarOverrides = _partial(QuarterCarParams, "QuarterCarOverrides")
HalfCarOverrides = _partial(HalfCarParams, "HalfCarOverrides")

#: A weight of Q: bounded like R, so that no Riccati solve overflows.
Weight = Annotated[float, Field(ge=-1e12, le=1e12)]
QRow = Annotated[list[Weight], Field(max_length=MAX_STATES)]
QField = Field(
    default=None,
    max_length=MAX_STATES,
    description="State weight matrix (n x n), entries in +-1e12",
)
QDiagField = Field(default=None, max_length=MAX_STATES, description="Diagonal of Q (n values)")

#: Free-form provenance of a design: bounded in size and depth, finite numbers only.
MAX_PROVENANCE_KEYS = 64
MAX_PROVENANCE_BYTES = 16_384

Pole = Annotated[
    list[Annotated[float, Field(ge=-1e6, le=1e6)]],
    Field(min_length=2, max_length=2, description="[re, im] [1/s]"),
]


class VehicleSpec(_Strict):
    """A vehicle and its parameter overrides."""

    vehicle: Vehicle = "quarter-car"
    params: dict[str, float] | None = Field(
        default=None,
        description="Overrides of the vehicle's preset parameters (see /api/presets for the "
        "names, units and limits); validated against QuarterCarParams / HalfCarParams",
        max_length=64,
    )


class ModelRequest(_Strict):
    """Parameters of ``POST /api/models/{vehicle}``."""

    params: dict[str, float] | None = Field(default=None, max_length=64)


class PlaceRequest(VehicleSpec):
    """Pole placement: explicit poles, or the specs' dominant pair (eqs. 7-8)."""

    poles: list[Pole] | None = Field(
        default=None, max_length=MAX_STATES, description="One pole per state as [re, im]"
    )
    specs: DesignSpecs | None = Field(
        default=None, description="Mp and Ts (used when poles is null)"
    )


class LQRRequest(VehicleSpec):
    """LQR from ``Q`` (full matrix or diagonal) and ``R``."""

    Q: list[QRow] | None = QField
    Q_diag: list[Weight] | None = QDiagField
    R: float = Field(gt=0, le=1e12, description="Force weight [1/N^2]")


class PassiveSpec(_Strict):
    """No control force."""

    kind: Literal["passive"] = "passive"


class FSFBSpec(_Strict):
    """Pole placement; explicit ``poles`` or ``specs``."""

    kind: Literal["fsfb"] = "fsfb"
    poles: list[Pole] | None = Field(default=None, max_length=MAX_STATES)
    specs: DesignSpecs | None = None


class LQRSpec(_Strict):
    """LQR from weights."""

    kind: Literal["lqr"] = "lqr"
    Q: list[QRow] | None = QField
    Q_diag: list[Weight] | None = QDiagField
    R: float = Field(gt=0, le=1e12)


class GainSpec(_Strict):
    """An explicit gain ``u = -K x`` on the physical state."""

    kind: Literal["gain"] = "gain"
    K: list[Annotated[float, Field(ge=-1e12, le=1e12)]] = Field(max_length=MAX_STATES)


class DesignRef(_Strict):
    """A stored design's gain."""

    kind: Literal["design"] = "design"
    design_id: str = Field(max_length=64)


class JobRef(_Strict):
    """The best gain of a GA job (done, or the best so far)."""

    kind: Literal["job"] = "job"
    job_id: str = Field(max_length=64)


ControllerSpec = Annotated[
    PassiveSpec | FSFBSpec | LQRSpec | GainSpec | DesignRef | JobRef,
    Field(discriminator="kind"),
]
Road = Annotated[StepRoad | BumpRoad | HalfCosineBump, Field(discriminator="kind")]


class ScenarioSpec(_Strict):
    """Road input and time grid."""

    road: Road = Field(default_factory=StepRoad)
    duration_s: float = Field(default=5.0, gt=0, le=600, description="Horizon [s]")
    dt_s: float = Field(default=1e-3, ge=1e-4, le=1.0, description="Grid step [s]")


class SimulateRequest(VehicleSpec):
    """A simulation: vehicle, controller, scenario, what to return."""

    controller: ControllerSpec = Field(default_factory=PassiveSpec)
    scenario: ScenarioSpec = Field(default_factory=ScenarioSpec)
    outputs: list[str] | None = Field(
        default=None, max_length=32, description="Outputs to return (default: all)"
    )
    cost_weights: CostWeights = Field(default_factory=CostWeights)
    figure: bool = Field(default=False, description="Also return a Plotly figure (JSON)")


class DesignCreate(VehicleSpec):
    """A design to store: the controller is resolved to an explicit gain."""

    name: str = Field(min_length=1, max_length=200)
    controller: ControllerSpec
    provenance: dict[str, Any] | None = Field(
        default=None,
        max_length=MAX_PROVENANCE_KEYS,
        description="Free-form origin (job id and seed are filled in for job refs); at most "
        f"{MAX_PROVENANCE_KEYS} keys and {MAX_PROVENANCE_BYTES} bytes as JSON, finite numbers",
    )

    @field_validator("provenance")
    @classmethod
    def _bounded(cls, v: dict[str, Any] | None) -> dict[str, Any] | None:
        if v is None:
            return v
        bad = _first_unstorable(v)
        if bad is not None:
            raise ValueError(bad)
        size = len(orjson.dumps(v))
        if size > MAX_PROVENANCE_BYTES:
            raise ValueError(f"{size} bytes as JSON, more than the limit {MAX_PROVENANCE_BYTES}")
        return v


def _first_unstorable(x: Any) -> str | None:
    """Why ``x`` cannot be stored as JSON (NaN, inf, an integer beyond 64 bits), or None."""
    if isinstance(x, float) and not math.isfinite(x):
        return "numbers must be finite (no NaN or Infinity)"
    if isinstance(x, int) and not isinstance(x, bool) and not -(2**63) <= x < 2**64:
        return "integers must fit in 64 bits"
    values = x.values() if isinstance(x, dict) else x if isinstance(x, list) else ()
    for item in values:
        why = _first_unstorable(item)
        if why is not None:
            return why
    return None
