"""Analysis tools: frequency response, sensitivity, Monte Carlo, comfort, roads, saturation."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter
from fastapi.responses import Response
from pydantic import Field, ValidationError

from app import limits, services
from app.deps import SettingsDep, StoreDep
from app.errors import ApiError, validation_details
from app.schemas import ControllerSpec, PassiveSpec, ScenarioSpec, VehicleSpec, _Strict
from core.actuator import saturation_study
from core.comfort import comfort_metrics, wk_weighted_output
from core.frequency import DEFAULT_OUTPUTS, frequency_response
from core.iso8608 import ISO8608Road, synthesize
from core.params import StepRoad, TimeGrid
from core.response import simulate
from core.robustness import Uncertainty, monte_carlo
from core.sensitivity import SensitivitySettings, sensitivity_study

router = APIRouter(prefix="/analysis", tags=["analysis"])


def _json(body: Any) -> Response:
    """orjson, with numpy arrays; NaN and inf become null."""
    return Response(services.dumps(body), media_type="application/json")


class FrequencyRequest(VehicleSpec):
    """Magnitude of road -> output per unit road input, passive and each controller."""

    controllers: dict[Annotated[str, Field(min_length=1, max_length=40)], ControllerSpec] = Field(
        default_factory=dict, max_length=8, description="Label -> controller"
    )
    outputs: list[str] = Field(default_factory=lambda: list(DEFAULT_OUTPUTS), max_length=16)
    f_min_hz: float = Field(default=0.1, gt=0, le=1e3)
    f_max_hz: float = Field(default=30.0, gt=0, le=1e3)
    n_points: int = Field(default=400, ge=2, le=5000)
    speed_m_s: float | None = Field(
        default=None, gt=0.1, le=60, description="Half-car: delay the rear axles at this speed"
    )


class StudyRequest(VehicleSpec):
    """A study of one controller (default passive) on a scenario (default: the unit step)."""

    controller: ControllerSpec = Field(default_factory=PassiveSpec)
    scenario: ScenarioSpec | None = None


class SensitivityRequest(StudyRequest):
    settings: SensitivitySettings = Field(default_factory=SensitivitySettings)


class MonteCarloRequest(StudyRequest):
    uncertainty: Uncertainty = Field(default_factory=Uncertainty)


class ComfortRequest(StudyRequest):
    """ISO 2631-1 comfort of the body acceleration; default road: ISO 8608 class C."""

    iso_road: ISO8608Road | None = Field(
        default_factory=ISO8608Road, description="Used when scenario is not given"
    )
    dt_s: float = Field(default=2e-3, ge=1e-4, le=0.01, description="Grid step [s]")


class SaturationRequest(StudyRequest):
    force_limit_n: float = Field(gt=0, le=1e8, description="Actuator force limit [N]")


class RoadRequest(_Strict):
    road: ISO8608Road = Field(default_factory=ISO8608Road)
    n_points: int = Field(default=2000, ge=10, le=20_000)


def _setup(req: VehicleSpec, store: Any, controller: ControllerSpec) -> tuple[Any, Any, Any]:
    params = services.resolve_params(req.vehicle, req.params)
    model = services.build_model(req.vehicle, params)
    c, _ = services.resolve_controller(controller, model, store=store)
    return params, model, c


def _scenario(sc: ScenarioSpec | None, settings: Any) -> tuple[Any, TimeGrid | None]:
    if sc is None:
        return None, None
    limits.check_grid(settings, sc.duration_s, sc.dt_s, loc=("body", "scenario"))
    try:
        return sc.road, TimeGrid(duration_s=sc.duration_s, dt_s=sc.dt_s)
    except ValidationError as exc:
        details = validation_details(exc.errors(), ("body", "scenario"))
        raise ApiError(422, "scenario: " + details[0]["msg"], details=details) from None


@router.post("/frequency", response_class=Response)
def frequency(req: FrequencyRequest, store: StoreDep) -> Response:
    """Bode magnitudes (0.1-30 Hz by default) with the closed-loop modes."""
    if req.f_min_hz >= req.f_max_hz:
        raise ApiError(422, "f_min_hz must be below f_max_hz")
    params = services.resolve_params(req.vehicle, req.params)
    model = services.build_model(req.vehicle, params)
    ctrl = {
        label: services.resolve_controller(spec, model, store=store)[0]
        for label, spec in req.controllers.items()
    }
    unknown = [o for o in req.outputs if o not in model.output_names]
    if unknown:
        raise ApiError(
            422, f"unknown output {unknown[0]!r}; the {model.name} has {list(model.output_names)}"
        )
    fr = frequency_response(
        model,
        ctrl,
        outputs=req.outputs,
        f_min_hz=req.f_min_hz,
        f_max_hz=req.f_max_hz,
        n_points=req.n_points,
        speed_m_s=req.speed_m_s,
    )
    return _json(fr.to_json())


@router.post("/sensitivity", response_class=Response)
def sensitivity(req: SensitivityRequest, store: StoreDep, settings: SettingsDep) -> Response:
    """One-at-a-time sensitivity of the metrics to each plant parameter and gain entry."""
    params, _, c = _setup(req, store, req.controller)
    n_cases = len(req.settings.changes_pct) * (len(type(params).model_fields) + 14)
    limits.check_sweep(settings, n_cases, loc=("body", "settings", "changes_pct"))
    road, grid = _scenario(req.scenario, settings)
    return _json(
        sensitivity_study(params, c, settings=req.settings, road=road, grid=grid).to_json()
    )


@router.post("/montecarlo", response_class=Response)
def robustness(req: MonteCarloRequest, store: StoreDep, settings: SettingsDep) -> Response:
    """Monte Carlo over parameter uncertainty for the controller's fixed gain."""
    params, _, c = _setup(req, store, req.controller)
    limits.check_monte_carlo(
        settings, req.uncertainty.n_samples, loc=("body", "uncertainty", "n_samples")
    )
    road, grid = _scenario(req.scenario, settings)
    study = monte_carlo(params, c, uncertainty=req.uncertainty, road=road, grid=grid)
    return _json(study.to_json())


@router.post("/comfort", response_class=Response)
def comfort(req: ComfortRequest, store: StoreDep, settings: SettingsDep) -> Response:
    """ISO 2631-1 comfort (Wk a_w, VDV, MTVV, crest factor, band) beside the plain RMS."""
    from core.iso8608 import road_duration_s
    from core.roads import road_profile

    _, model, c = _setup(req, store, req.controller)
    road, grid = _scenario(req.scenario, settings)
    if road is None:
        road = req.iso_road or ISO8608Road()
        duration = min(600.0, road_duration_s(road, model.axle_positions_m))
        limits.check_grid(settings, duration, req.dt_s, loc=("body", "iso_road"))
        grid = TimeGrid(duration_s=duration, dt_s=req.dt_s)
    assert grid is not None
    t = np.arange(grid.n_points, dtype=np.float64) * np.float64(grid.dt_s)
    w = road_profile(road, t, model.axle_positions_m)
    a_w = wk_weighted_output(model, c.K, w, grid.dt_s)
    r = simulate(model, c, road, grid)
    report = comfort_metrics(r.outputs["body_acceleration"], grid.dt_s, a_w=a_w)
    step = max(1, grid.n_points // 2000)
    return _json(
        {
            "comfort": report.to_json(),
            "controller": services.controller_json(c),
            "t": t[::step],
            "a": r.outputs["body_acceleration"][::step],
            "a_w": a_w[::step],
            "road": w[::step, 0],
            "scenario": {"road": road.model_dump(), "grid": grid.model_dump()},
        }
    )


@router.post("/saturation", response_class=Response)
def saturation(req: SaturationRequest, store: StoreDep, settings: SettingsDep) -> Response:
    """The controller with an actuator force limit: what the saturation costs."""
    _, model, c = _setup(req, store, req.controller)
    road, grid = _scenario(req.scenario, settings)
    road = road or StepRoad(amplitude_m=1.0)
    grid = grid or TimeGrid(duration_s=5.0, dt_s=1e-3)
    out: dict[str, Any] = saturation_study(
        model, c, road, grid, force_limit_n=req.force_limit_n
    ).to_json()
    return _json(out)


@router.post("/road", response_class=Response)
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
