"""Saved designs."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query
from fastapi.responses import Response

from app import services
from app.deps import StoreDep
from app.errors import ApiError, error_responses
from app.schemas import DesignCreate
from core.params import CostWeights, StepRoad, TimeGrid

router = APIRouter(tags=["designs"], responses=error_responses(400, 401, 403, 413, 422, 503))

#: Metrics of a saved design come from the paper's test: a unit road step, 5 s on 1 ms.
DESIGN_GRID = TimeGrid(duration_s=5.0, dt_s=1e-3)


@router.post("/designs", status_code=201, responses=error_responses(404, 409))
def create(req: DesignCreate, store: StoreDep) -> dict[str, Any]:
    """Save a design: the controller resolved to its gain, with step metrics and provenance."""
    params = services.resolve_params(req.vehicle, req.params)
    model = services.build_model(req.vehicle, params)
    controller, provenance = services.resolve_controller(req.controller, model, store=store)
    _, body = services.run_simulation(
        model,
        controller,
        StepRoad(amplitude_m=1.0),
        DESIGN_GRID,
        outputs=["body_position"],
        weights=CostWeights(),
    )
    return store.create_design(
        req.name,
        req.vehicle,
        {
            "params": params.model_dump(),
            "controller": services.controller_json(controller),
            "controller_spec": req.controller.model_dump(),
            "metrics": body["metrics"],
            "metrics_scenario": "unit road step, 5 s on a 1 ms grid",
            "provenance": {**provenance, **(req.provenance or {})},
        },
    )


@router.get("/designs")
def list_designs(
    store: StoreDep,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> dict[str, Any]:
    """A page of designs, newest first."""
    items, total = store.list_designs(limit=limit, offset=offset)
    return {"items": items, "total": total, "limit": limit, "offset": offset}


@router.get("/designs/{design_id}", responses=error_responses(404))
def get(design_id: str, store: StoreDep) -> dict[str, Any]:
    """One design."""
    d = store.get_design(design_id)
    if d is None:
        raise ApiError(404, f"no design {design_id}")
    return d


@router.delete("/designs/{design_id}", status_code=204, responses=error_responses(404))
def delete(design_id: str, store: StoreDep) -> Response:
    """Delete a design."""
    if not store.delete_design(design_id):
        raise ApiError(404, f"no design {design_id}")
    return Response(status_code=204)
