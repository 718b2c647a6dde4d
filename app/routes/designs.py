"""Saved designs."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query
from fastapi.responses import Response

from app import services
from app.deps import StoreDep
from app.errors import ApiError, error_responses
from app.schemas import DesignListOut, DesignOut, ExportOut
from app.vehicle_schemas import DesignBody, overrides
from core.engine import SimulationSpec, run_simulation
from core.exports import DESIGN_SCENARIO, describe_saved, export_design
from core.models import DesignSpecs

router = APIRouter(tags=["designs"], responses=error_responses(400, 401, 403, 413, 422, 503))


#: OpenAPI links: a created design is read and deleted by its id (clients, stateful tests).
_DESIGN_LINKS = {
    "GetDesign": {
        "operationRef": "#/paths/~1api~1designs~1{design_id}/get",
        "parameters": {"design_id": "$response.body#/id"},
    },
    "DeleteDesign": {
        "operationRef": "#/paths/~1api~1designs~1{design_id}/delete",
        "parameters": {"design_id": "$response.body#/id"},
    },
}


@router.post(
    "/designs",
    status_code=201,
    response_model=DesignOut,
    responses={**error_responses(404, 409), 201: {"description": "Saved", "links": _DESIGN_LINKS}},
)
def create(body: DesignBody, store: StoreDep) -> dict[str, Any]:
    """Save a design: the controller resolved to its gain, with step metrics and provenance.

    The metrics are those of a 1 m road step on the vehicle's step grid.
    """
    req = body.root
    controller, provenance = services.resolve_controller_spec(
        req.controller, vehicle=req.vehicle, store=store
    )
    spec = SimulationSpec(
        vehicle=req.vehicle,
        params=overrides(req.params),
        controller=controller,
        outputs=["body_position"],
    )
    with services.numerics("params"):
        result = run_simulation(spec)
    services.require_finite("controller", result.controller.K)
    grid = result.grid
    return store.create_design(
        req.name,
        req.vehicle,
        {
            "params": result.params.model_dump(),
            "controller": result.controller.to_json(),
            # a reference to an output-feedback design is kept as the spec it resolved
            # to: the saved design rebuilds without the one it came from
            "controller_spec": (
                controller.model_dump()
                if provenance.get("resolved_as") == "spec"
                else req.controller.model_dump()
            ),
            "metrics": result.response.metrics,
            "metrics_scenario": (
                f"1 m road step, {grid.duration_s:g} s on a {grid.dt_s * 1e3:g} ms grid"
            ),
            "provenance": {**provenance, **(req.provenance or {})},
            "feasibility": result.report["feasibility"],
            "spec_check": {
                k: result.report[k]
                for k in ("achieved", "meets_specs", "violations", "spec_scenarios")
            },
        },
    )


@router.get("/designs", response_model=DesignListOut)
def list_designs(
    store: StoreDep,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> dict[str, Any]:
    """A page of designs, newest first."""
    items, total = store.list_designs(limit=limit, offset=offset)
    return {"items": items, "total": total, "limit": limit, "offset": offset}


@router.get("/designs/{design_id}", response_model=DesignOut, responses=error_responses(404))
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


_MEDIA = {
    ".py": "text/x-python",
    ".m": "text/x-matlab",
    ".h": "text/x-c",
    ".c": "text/x-c",
    ".json": "application/json",
}


@router.get("/designs/{design_id}/export", response_model=ExportOut, responses=error_responses(404))
def export(
    design_id: str,
    store: StoreDep,
    fmt: Annotated[
        Literal["python", "matlab", "c", "json"],
        Query(alias="format", description="python | matlab | c | json"),
    ] = "json",
    max_force_n: Annotated[
        float, Query(gt=0, le=1e8, description="Actuator limit the C code saturates at [N]")
    ] = DesignSpecs.model_fields["max_force_n"].default,
) -> dict[str, Any]:
    """A saved design as code: a python-control script, a MATLAB script, C99, or JSON.

    Each simulates the design's scenario (a 1 m road step on the vehicle's
    step grid, the sensor noise of seed 0 for output feedback) and prints the
    metrics the design shows. C needs a controller an ECU can run: a discrete
    one, or a static gain; JSON has everything needed to rebuild the design
    (``design.request`` is the body of ``POST /api/designs`` that does).
    """
    d = store.get_design(design_id)
    if d is None:
        raise ApiError(404, f"no design {design_id}")
    with services.numerics():
        desc = describe_saved(
            name=d["name"],
            vehicle=d["vehicle"],
            params=d["params"],
            controller_spec=d.get("controller_spec") or {},
            controller=d["controller"],
            max_force_n=max_force_n,
            extra={"design_id": design_id, "provenance": d.get("provenance") or {}},
        )
        c = desc.controller
        if fmt == "c" and c.kind == "continuous" and c.Ac is not None and c.Ac.size:
            raise ApiError(
                422,
                "format=c: this design's controller is continuous and an ECU runs a discrete "
                "one; design it as discrete (POST /api/design/discrete, or controller kind "
                "'discrete') and save that",
                details=[
                    {
                        "loc": ["query", "format"],
                        "msg": "continuous controller",
                        "type": "value_error",
                    }
                ],
            )
        files = export_design(desc, fmt)
    return {
        "design_id": design_id,
        "name": d["name"],
        "format": fmt,
        "files": [
            {"name": n, "media_type": _MEDIA.get(Path(n).suffix, "text/plain"), "text": t}
            for n, t in files.items()
        ],
        "notes": [f"scenario: {DESIGN_SCENARIO}"]
        + (
            ["MATLAB: checked by MISS_HIT's parser (MATLAB is not available)"]
            if fmt == "matlab"
            else []
        ),
    }
