"""Analysis tools: frequency response, sensitivity, Monte Carlo, comfort, roads, saturation."""

from __future__ import annotations

from typing import Any

import numpy as np
from fastapi import APIRouter
from fastapi.responses import Response

from app import limits, services
from app.deps import SettingsDep, StoreDep
from app.errors import ApiError
from app.schemas import (
    ApiControllerSpec,
    ComfortOut,
    FrequencyOut,
    MonteCarloOut,
    RoadOut,
    RoadRequest,
    SaturationOut,
    SensitivityOut,
    StudyRequest,
)
from app.vehicle_schemas import (
    ComfortBody,
    FrequencyBody,
    MonteCarloBody,
    SaturationBody,
    SensitivityBody,
    overrides,
)
from core.base import EngineError
from core.design import design_controller
from core.engine import resolve
from core.models import (
    ISO8608Road,
    Params,
    Road,
    StateFeedback,
    StateSpaceModel,
    StepRoad,
    TimeGrid,
    Vehicle,
    synthesize,
)
from core.studies import (
    comfort_study,
    frequency_response,
    iso_road_grid,
    monte_carlo,
    saturation_study,
    sensitivity_study,
)

router = APIRouter(prefix="/analysis", tags=["analysis"])


def _json(body: Any) -> Response:
    """orjson, with numpy arrays; NaN and inf become null."""
    return Response(services.dumps(body), media_type="application/json")


def _answer(model: type) -> dict[int | str, dict[str, Any]]:
    return {200: {"model": model, "description": model.__doc__ or "The study"}}


def _controller(
    spec: ApiControllerSpec, v: Vehicle, model: StateSpaceModel, store: Any, loc: str
) -> StateFeedback:
    engine_spec, _ = services.resolve_controller_spec(spec, vehicle=v.name, store=store)
    with services.numerics():
        try:
            return design_controller(model, engine_spec)
        except EngineError as exc:
            raise exc.at(loc) from None


def _setup(req: StudyRequest, store: Any) -> tuple[Vehicle, Params, StateSpaceModel, Any]:
    v, params, model = resolve(req.vehicle, overrides(req.params))
    return v, params, model, _controller(req.controller, v, model, store, "controller")


def _scenario(
    req: StudyRequest, v: Vehicle, model: StateSpaceModel, settings: Any
) -> tuple[Road | None, TimeGrid | None]:
    if req.scenario is None:
        return None, None
    limits.check_grid(settings, *req.scenario.values(v, model), loc=("scenario",))
    return req.scenario.road, req.scenario.grid(v, model)


@router.post("/frequency", response_class=Response, responses=_answer(FrequencyOut))
def frequency(body: FrequencyBody, store: StoreDep) -> Response:
    """Bode magnitudes (0.1-30 Hz by default) with the closed-loop modes."""
    req = body.root
    v, _, model = resolve(req.vehicle, overrides(req.params))
    ctrl = {
        label: _controller(spec, v, model, store, "controllers")
        for label, spec in req.controllers.items()
    }
    unknown = [o for o in req.outputs if not model.has_output(o)]
    if unknown:
        raise ApiError(
            422,
            f"outputs: unknown output {unknown[0]!r}; the {model.name} has "
            f"{list(model.output_names)}",
            details=[{"loc": ["body", "outputs"], "msg": "unknown output", "type": "value_error"}],
        )
    lo, hi = req.band()
    with services.numerics():
        fr = frequency_response(
            model,
            ctrl,
            outputs=req.outputs,
            f_min_hz=lo,
            f_max_hz=hi,
            n_points=req.n_points,
            speed_m_s=req.speed_m_s,
        )
    return _json(fr.to_json())


@router.post("/sensitivity", response_class=Response, responses=_answer(SensitivityOut))
def sensitivity(body: SensitivityBody, store: StoreDep, settings: SettingsDep) -> Response:
    """One-at-a-time sensitivity of the metrics to each plant parameter and gain entry."""
    req = body.root
    v, params, model, c = _setup(req, store)
    names = req.settings.parameters or model.structure.parameters
    gains = model.n_states if req.settings.include_gains else 0
    n_cases = 1 + len(req.settings.changes_pct) * (len(names) + gains)
    limits.check_sweep(settings, n_cases, loc=("settings", "changes_pct"))
    road, grid = _scenario(req, v, model, settings)
    with services.numerics("scenario"):
        study = sensitivity_study(params, c, settings=req.settings, road=road, grid=grid)
    return _json(study.to_json())


@router.post("/montecarlo", response_class=Response, responses=_answer(MonteCarloOut))
def robustness(body: MonteCarloBody, store: StoreDep, settings: SettingsDep) -> Response:
    """Monte Carlo over parameter uncertainty for the controller's fixed gain."""
    req = body.root
    v, params, model, c = _setup(req, store)
    limits.check_monte_carlo(settings, req.uncertainty.n_samples, loc=("uncertainty", "n_samples"))
    road, grid = _scenario(req, v, model, settings)
    with services.numerics("scenario"):
        study = monte_carlo(params, c, uncertainty=req.uncertainty, road=road, grid=grid)
    return _json(study.to_json())


@router.post("/comfort", response_class=Response, responses=_answer(ComfortOut))
def comfort(body: ComfortBody, store: StoreDep, settings: SettingsDep) -> Response:
    """ISO 2631-1 comfort (Wk a_w, VDV, MTVV, crest factor, band) beside the plain RMS."""
    req = body.root
    v, _, model, c = _setup(req, store)
    road, grid = _scenario(req, v, model, settings)
    if road is None or grid is None:
        road = req.iso_road or ISO8608Road()
        grid = iso_road_grid(road, model, req.dt_s)
        limits.check_grid(settings, grid.duration_s, grid.dt_s, loc=("iso_road",))
    with services.numerics("scenario"):
        study = comfort_study(model, c, road, grid)
    services.require_finite("scenario", study.a, study.a_w)
    return _json({**study.to_json(), "controller": c.to_json()})


@router.post("/saturation", response_class=Response, responses=_answer(SaturationOut))
def saturation(body: SaturationBody, store: StoreDep, settings: SettingsDep) -> Response:
    """The controller with an actuator force limit: what the saturation costs."""
    req = body.root
    v, _, model, c = _setup(req, store)
    road, grid = _scenario(req, v, model, settings)
    with services.numerics("scenario"):
        report = saturation_study(
            model,
            c,
            road or StepRoad(amplitude_m=1.0),
            grid or v.step_grid,
            force_limit_n=req.force_limit_n,
        )
    return _json(report.to_json())


@router.post("/road", response_class=Response, responses=_answer(RoadOut))
def iso_road(req: RoadRequest) -> Response:
    """An ISO 8608 profile (elevation along the road) for plotting."""
    prof = synthesize(req.road)
    x = np.linspace(0.0, req.road.length_m, req.n_points)
    return _json(
        {
            "x_m": x,
            "z_m": prof.elevation(x),
            "rms_m": float(np.sqrt(prof.variance_m2)),
            "road": req.road.model_dump(),
            "profile": prof.to_json(),
        }
    )
