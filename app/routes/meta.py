"""Health, presets, the vehicles, the metric registry and the controller kinds."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel

from app.deps import RunnerDep
from app.errors import error_responses
from app.schemas import ControllerKindsOut, HealthOut, MetricsOut, PresetsOut
from core import __version__
from core.design import controller_kinds_json
from core.models import (
    HALF_CAR,
    PAPER_BUMP_ROAD,
    PAPER_FSFB_POLES,
    PAPER_ROAD_DURATION_S,
    PAPER_SPECS,
    QUARTER_CAR,
    VEHICLES,
    CostWeights,
    HalfCosineBump,
)
from core.optimisation.ga import GAConfig
from core.simulation import METRICS, vehicle_scenario

router = APIRouter(tags=["meta"])


@router.get("/health", response_model=HealthOut, responses=error_responses(400, 413))
async def health(runner: RunnerDep) -> dict[str, Any]:
    """Liveness, version, and the job runner's load.

    A coroutine: it reads two counters, and a plain function would wait for a thread of
    the pool (and the interpreter lock) first, which under GA load is most of its time.
    """
    return {
        "status": "ok",
        "version": __version__,
        "jobs_queued": runner.queued,
        "subscribers": runner.subscriber_count(),
    }


def _fields(model: BaseModel) -> dict[str, Any]:
    """Each numeric field of a parameter set: value, description, unit, limits."""
    schema = type(model).model_json_schema()
    out = {}
    for name, prop in schema.get("properties", {}).items():
        value = getattr(model, name)
        if isinstance(value, bool) or not isinstance(value, int | float):
            continue
        desc = prop.get("description", "")
        unit = desc[desc.rfind("[") + 1 : desc.rfind("]")] if "[" in desc else ""
        out[name] = {
            "value": value,
            "description": desc,
            "unit": unit,
            "minimum": prop.get("minimum", prop.get("exclusiveMinimum")),
            "maximum": prop.get("maximum", prop.get("exclusiveMaximum")),
            "exclusive_minimum": "exclusiveMinimum" in prop,
        }
    return out


def _vehicles() -> dict[str, Any]:
    out: dict[str, Any] = {}
    for v in VEHICLES.values():
        m = v.model()
        out[v.name] = {
            "name": v.name,
            "key": v.key,
            "label": v.label,
            "source": v.source,
            "n_states": m.n_states,
            "state_names": list(m.state_names),
            "output_names": list(m.output_names),
            "output_units": list(m.output_units),
            "step_grid": v.step_grid.model_dump(),
            "road_grid": v.road_grid.model_dump(),
            "fields": _fields(v.preset),
            "assumptions": dict(v.assumptions),
        }
    return out


@router.get("/presets", response_model=PresetsOut, responses=error_responses(400, 401, 413))
def presets() -> dict[str, Any]:
    """The vehicles, the paper's parameter sets with units and limits, and the defaults."""
    quarter, half = VEHICLES[QUARTER_CAR], VEHICLES[HALF_CAR]
    vehicles = _vehicles()

    def preset(name: str) -> dict[str, Any]:
        v = vehicles[name]
        keys = ("source", "fields", "state_names", "output_names", "assumptions")
        return {k: v[k] for k in keys}

    return {
        "vehicles": vehicles,
        quarter.key: preset(quarter.name),
        half.key: preset(half.name),
        "bump_road": {
            "source": "paper Table 5, eqs. (22)-(24)",
            "fields": _fields(PAPER_BUMP_ROAD),
            "duration_s": PAPER_ROAD_DURATION_S,
        },
        "half_cosine_bump": {
            "fields": _fields(HalfCosineBump(height_m=0.1, length_m=3.0, speed_m_s=10, start_m=10))
        },
        "step_grid": quarter.step_grid.model_dump(),
        "specs": {"source": "paper, GA-LQR section III", "fields": _fields(PAPER_SPECS)},
        "fsfb_poles": [[p.real, p.imag] for p in PAPER_FSFB_POLES],
        "cost_weights": {"fields": _fields(CostWeights())},
        "ga": {
            "defaults": GAConfig().model_dump(mode="json"),
            "fields": _fields(GAConfig()),
            "half_car_scenario": vehicle_scenario(HALF_CAR).model_dump(mode="json"),
        },
    }


@router.get("/metrics", response_model=MetricsOut, responses=error_responses(400, 401, 413))
def metrics() -> dict[str, Any]:
    """Every metric the engine computes: key (``<signal>_<stat>_<unit>``), unit, label."""
    return {"metrics": {k: m.to_json() for k, m in METRICS.items()}}


@router.get(
    "/controller-kinds", response_model=ControllerKindsOut, responses=error_responses(400, 401, 413)
)
def controller_kinds() -> dict[str, Any]:
    """Every controller kind: the ``kind`` of its spec, its label, line colour and family."""
    return {"kinds": controller_kinds_json()}
