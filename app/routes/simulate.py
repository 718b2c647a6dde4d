"""Simulation."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response
from pydantic import ValidationError

from app import limits, services
from app.deps import SettingsDep, StoreDep
from app.errors import ApiError, error_responses, validation_details
from app.figures import response_figure
from app.schemas import SimulateRequest
from core.params import TimeGrid

router = APIRouter(
    tags=["simulate"], responses=error_responses(400, 401, 403, 404, 409, 413, 422, 503)
)


@router.post("/simulate", response_class=Response)
def simulate(req: SimulateRequest, store: StoreDep, settings: SettingsDep) -> Response:
    """Time series of the requested outputs and every metric.

    The controller is passive, FSFB, LQR, an explicit gain, a stored design or
    a GA job's best; the road a step, sinusoidal bumps or a half-cosine bump.
    """
    limits.check_grid(settings, req.scenario.duration_s, req.scenario.dt_s, loc=("scenario",))
    params = services.resolve_params(req.vehicle, req.params)
    model = services.build_model(req.vehicle, params)
    try:
        grid = TimeGrid(duration_s=req.scenario.duration_s, dt_s=req.scenario.dt_s)
    except ValidationError as exc:
        details = validation_details(exc.errors(), ("body", "scenario"))
        raise ApiError(422, "scenario: " + details[0]["msg"], details=details) from None
    controller, provenance = services.resolve_controller(req.controller, model, store=store)
    r, body = services.run_simulation(
        model, controller, req.scenario.road, grid, outputs=req.outputs, weights=req.cost_weights
    )
    body["provenance"] = provenance
    body["vehicle"] = req.vehicle
    if req.figure:
        names = req.outputs or [
            "body_position",
            "body_acceleration",
            "working_space",
            "actuator_force",
        ]
        with services.numerics():
            body["figure"] = response_figure(r, names, title=f"{req.vehicle}, {controller.kind}")
    return Response(services.dumps(body), media_type="application/json")
