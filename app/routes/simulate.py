"""Simulation."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import Response

from app import limits, services
from app.deps import SettingsDep, StoreDep
from app.errors import error_responses
from app.figures import response_figure
from app.schemas import SimulateOut
from app.vehicle_schemas import SimulateBody, overrides
from core.engine import SimulationSpec, planned_grid, run_simulation
from core.simulation import minmax_indices

router = APIRouter(
    tags=["simulate"], responses=error_responses(400, 401, 403, 404, 409, 413, 422, 503)
)

#: The outputs of the server-side figure when none are asked for.
FIGURE_OUTPUTS = ["body_position", "body_acceleration", "working_space", "actuator_force"]


@router.post(
    "/simulate",
    response_class=Response,
    responses={200: {"model": SimulateOut, "description": "Time series and metrics"}},
)
def simulate(body: SimulateBody, store: StoreDep, settings: SettingsDep) -> Response:
    """Time series of the requested outputs and every metric.

    The controller is passive, FSFB, LQR, an explicit gain, a stored design or
    a GA job's best; the road a step, sinusoidal bumps, a half-cosine bump or
    an ISO 8608 road. An unset grid is the vehicle's default for the road.
    """
    req = body.root
    # the figure's outputs (the asked ones, else FIGURE_OUTPUTS) are simulated even when
    # the answer's time series are fewer (outputs=[]: metrics only, plus the figure)
    figure_names = list(req.outputs) if req.outputs else FIGURE_OUTPUTS
    simulated = req.outputs
    if req.figure and req.outputs is not None:
        simulated = list(dict.fromkeys([*req.outputs, *figure_names]))
    controller, provenance = services.resolve_controller_spec(
        req.controller, vehicle=req.vehicle, store=store
    )
    spec = SimulationSpec(
        vehicle=req.vehicle,
        params=overrides(req.params),
        controller=controller,
        scenario=req.scenario,
        outputs=simulated,
        cost_weights=req.cost_weights,
        specs=req.specs,
    )
    with services.numerics("params"):
        duration_s, dt_s = planned_grid(spec)
    limits.check_grid(settings, duration_s, dt_s, loc=("scenario",))
    with services.numerics("scenario"):
        result = run_simulation(spec)
    r = result.response
    services.require_finite("controller", result.controller.K)
    services.require_finite("scenario", r.road, *r.outputs.values())
    body = result.to_json()
    if req.outputs is not None:
        body["outputs"] = {k: v for k, v in body["outputs"].items() if k in req.outputs}
    if req.max_points is not None:
        _decimate(body, req.max_points)
    body["provenance"] = provenance
    if req.figure:
        with services.numerics():
            body["figure"] = response_figure(
                r, figure_names, title=f"{req.vehicle}, {result.controller.kind}"
            )
    return Response(services.dumps(body), media_type="application/json")


def _decimate(body: dict[str, Any], max_points: int) -> None:
    """Keep at most ``max_points`` samples of ``t``, ``road`` and ``outputs`` (peaks kept).

    The kept instants are shared by every series of the answer (one time column); the
    metrics, the figure and the output-feedback samples are those of the full grid.
    """
    series = [*body["road"].values(), *body["outputs"].values()]
    keep = minmax_indices(series, max_points)
    total = len(body["t"])
    body["samples"] = {"returned": int(keep.size), "of": total}
    if keep.size == total:
        return
    body["t"] = body["t"][keep]
    for part in ("road", "outputs"):
        body[part] = {k: v[keep] for k, v in body[part].items()}
