"""Health and presets."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel

from app.deps import RunnerDep
from app.errors import error_responses
from core import __version__
from core.ga_config import GAConfig, default_scenario
from core.params import CostWeights, HalfCosineBump, TimeGrid
from core.presets import (
    HALF_CAR_ASSUMPTIONS,
    PAPER_BUMP_ROAD,
    PAPER_FSFB_POLES,
    PAPER_HALF_CAR,
    PAPER_QUARTER_CAR,
    PAPER_ROAD_DURATION_S,
    PAPER_SPECS,
)

router = APIRouter(tags=["meta"])


@router.get("/health", responses=error_responses(400, 413))
def health(runner: RunnerDep) -> dict[str, Any]:
    """Liveness, version, and the job runner's load."""
    return {
        "status": "ok",
        "version": __version__,
        "jobs_queued": runner.queued,
        "subscribers": runner.subscriber_count(),
    }


def _fields(model: BaseModel) -> dict[str, Any]:
    schema = type(model).model_json_schema()
    out = {}
    for name, prop in schema.get("properties", {}).items():
        desc = prop.get("description", "")
        unit = desc[desc.rfind("[") + 1 : desc.rfind("]")] if "[" in desc else ""
        out[name] = {
            "value": getattr(model, name),
            "description": desc,
            "unit": unit,
            "minimum": prop.get("minimum", prop.get("exclusiveMinimum")),
            "maximum": prop.get("maximum", prop.get("exclusiveMaximum")),
            "exclusive_minimum": "exclusiveMinimum" in prop,
        }
    return out


@router.get("/presets", responses=error_responses(400, 401, 413))
def presets() -> dict[str, Any]:
    """The paper's parameter sets with descriptions, units, limits and the assumptions."""
    return {
        "quarter_car": {"source": "paper Table 2", "fields": _fields(PAPER_QUARTER_CAR)},
        "half_car": {
            "source": "paper Table 4 (decoded, paper-notes 12) + assumptions",
            "fields": _fields(PAPER_HALF_CAR),
            "assumptions": HALF_CAR_ASSUMPTIONS,
        },
        "bump_road": {
            "source": "paper Table 5, eqs. (22)-(24)",
            "fields": _fields(PAPER_BUMP_ROAD),
            "duration_s": PAPER_ROAD_DURATION_S,
        },
        "half_cosine_bump": {
            "fields": _fields(HalfCosineBump(height_m=0.1, length_m=3.0, speed_m_s=10, start_m=10))
        },
        "step_grid": TimeGrid(duration_s=5.0, dt_s=1e-3).model_dump(),
        "specs": {"source": "paper, GA-LQR section III", "fields": _fields(PAPER_SPECS)},
        "fsfb_poles": [[p.real, p.imag] for p in PAPER_FSFB_POLES],
        "cost_weights": {"fields": _fields(CostWeights())},
        "ga": {
            "defaults": GAConfig().model_dump(mode="json"),
            "half_car_scenario": default_scenario("half-car").model_dump(mode="json"),
        },
    }
