"""Output-feedback design: sensors, LQG, discrete LQG, margins at the plant input (issue 13).

Two design operations, one per kind, like ``/design/place`` and
``/design/lqr``: ``POST /api/design/lqg`` (continuous) and
``POST /api/design/discrete`` (sample rate, delay, method). Each body is
exact in the OpenAPI document (the discrete one alone has timing fields; a
single operation with a ``kind`` would have to document both in one
schema), and each answer has its own model. ``/api/simulate`` takes the same
designs as controller specs (``kind`` ``lqg``, ``static_output``,
``discrete``).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from fastapi.responses import Response

from app import limits, services
from app.deps import SettingsDep, StoreDep
from app.errors import error_responses
from app.schemas import (
    DiscreteOut,
    DiscreteRequest,
    LQGOut,
    LQGRequest,
    MarginsOut,
    SensorsOut,
)
from app.settings import Settings
from app.vehicle_schemas import DiscreteBody, LQGBody, MarginsBody, overrides
from core.base import EngineError
from core.design import (
    DiscreteSpec,
    OutputFeedbackSpec,
    PassiveSpec,
    design_controller,
    spec_scenarios,
)
from core.engine import resolve
from core.models import VehicleName, default_sensors, grid_points, road_noise, sensor_catalog
from core.models import vehicle as vehicle_of_name
from core.output_feedback import (
    DEFAULT_DELAY_SAMPLES,
    DEFAULT_SAMPLE_RATE_HZ,
    design_output_feedback,
    design_report,
    margins_of,
    sampled_dt,
)

router = APIRouter(tags=["controllers"], responses=error_responses(400, 401, 403, 413, 422))


def _json(body: Any) -> Response:
    """orjson, with numpy arrays; NaN and inf become null."""
    return Response(services.dumps(body), media_type="application/json")


def _answer(model: type) -> dict[int | str, dict[str, Any]]:
    return {200: {"model": model, "description": model.__doc__ or "The design"}}


@router.get("/sensors/{vehicle}", response_model=SensorsOut)
def sensors(vehicle: VehicleName) -> dict[str, Any]:
    """The sensors a truck can carry on this vehicle, their noise densities and sources.

    Also the default set, the ideal state sensors (analysis only) and the
    defaults of the process noise (ISO 8608 road) and of a discrete design.
    """
    v = vehicle_of_name(vehicle)
    model = v.model()
    noise = road_noise(model)
    return {
        "vehicle": v.name,
        "sensors": sensor_catalog(model),
        "default": [s.name for s in default_sensors(model)],
        "ideal": [f"state:{s}" for s in model.state_names],
        "noise": {
            **noise.to_json(),
            "classes": ["A", "B", "C", "D", "E", "F", "G", "H"],
            "density_convention": "one-sided rho [unit/sqrt(Hz)]: RMS in a band B is rho "
            "sqrt(B); the filter's two-sided intensity is V = rho^2 / 2",
        },
        "discrete": {
            "sample_rate_hz": DEFAULT_SAMPLE_RATE_HZ,
            "delay_samples": DEFAULT_DELAY_SAMPLES,
            "methods": ["dlqr", "tustin", "zoh"],
        },
        "notes": [
            "an accelerometer on an axle sees the road velocity through the tyre damper: a "
            "static output feedback leaves it out, the Kalman filter treats it as a "
            "cross-covariance",
            "no sensor sees the absolute height: the LQG's gain on it acts on the height "
            "relative to the road",
        ],
    }


def _check_rate(settings: Settings, vehicle: str, spec: OutputFeedbackSpec) -> None:
    """Refuse a sample rate whose spec scenarios need more grid points than the settings allow."""
    if not isinstance(spec, DiscreteSpec):
        return
    for s in spec_scenarios(vehicle).values():
        dt = sampled_dt(spec, s.grid.dt_s, given=False)
        n = grid_points(s.grid.duration_s, dt)
        if n > settings.max_sim_points:
            raise limits.limit_error(
                ("sample_rate_hz",),
                f"{spec.sample_rate_hz:g} Hz needs a grid step of {dt:.3g} s, {n} points on the "
                f"{s.name} scenario ({s.description}), more than the limit "
                f"{settings.max_sim_points} (setting max_sim_points)",
            )


def _design(req: LQGRequest | DiscreteRequest, settings: Settings) -> dict[str, Any]:
    v, _, model = resolve(req.vehicle, overrides(req.params))
    spec = req.spec()
    _check_rate(settings, v.name, spec)
    with services.numerics():
        design = design_output_feedback(model, spec)
        c = design.controller
        services.require_finite("controller", c.Ac, c.Bc, c.Cc, c.Dc, design.closed_loop_poles)
        out = design_report(model, v.name, design, max_force_n=req.max_force_n, seed=req.noise_seed)
    return out


@router.post("/design/lqg", response_class=Response, responses=_answer(LQGOut))
def design_lqg(body: LQGBody, settings: SettingsDep) -> Response:
    """LQG: the LQR of Q and R with a Kalman filter on the chosen sensors, as one controller.

    The answer has the controller's state space, K (the LQR gain) and L (the
    Kalman gain), the closed-loop poles (separation: those of A - B K and of
    the estimator), the margins at the plant input with Bode and Nyquist
    data (LQG has no guaranteed margins), the LQR's beside them, the static
    output feedback u = -F y for comparison, the step metrics and the
    feasibility verdict (force and tyre lift-off on the simulated response,
    noise included).
    """
    return _json(_design(body.root, settings))


@router.post("/design/discrete", response_class=Response, responses=_answer(DiscreteOut))
def design_discrete(body: DiscreteBody, settings: SettingsDep) -> Response:
    """A discrete LQG at a sample rate with a computation delay (default 200 Hz, 1 sample).

    ``dlqr``: designed in discrete time on the zero-order-hold plant (dlqr,
    dlqe, the delay compensated by prediction); ``tustin`` / ``zoh``: the
    continuous LQG discretised. Simulated as the sampled-data loop (the
    continuous plant with the held, delayed force). The answer adds the
    z-plane poles and the degradation of each step metric against the
    continuous LQG.
    """
    return _json(_design(body.root, settings))


@router.post(
    "/design/margins",
    response_class=Response,
    responses={**_answer(MarginsOut), **error_responses(404, 409, 503)},
)
def margins(body: MarginsBody, store: StoreDep) -> Response:
    """Gain, phase and delay margins at the plant input, with Bode and Nyquist data.

    The loop is broken at the actuator force: L = -K(s) P(s) (state feedback
    K (sI - A)^-1 B; a discrete controller's L(z) with the held, delayed
    force, up to the Nyquist frequency). A passive suspension has no loop.
    """
    req = body.root
    v, _, model = resolve(req.vehicle, overrides(req.params))
    loops: dict[str, dict[str, Any]] = {}
    for label, api_spec in req.controllers.items():
        try:
            spec, _ = services.resolve_controller_spec(api_spec, vehicle=v.name, store=store)
            if isinstance(spec, PassiveSpec):
                loops[label] = {"kind": "passive", "time": None, "margins": None}
                continue
            with services.numerics("controllers"):
                design = (
                    design_output_feedback(model, spec)
                    if isinstance(spec, OutputFeedbackSpec)
                    else design_controller(model, spec)
                )
                mg = margins_of(model, design, n_bode=req.n_bode)
        except EngineError as exc:
            raise exc.at("controllers", label) from None
        discrete = getattr(design, "discrete", None) is not None
        loops[label] = {
            "kind": design.kind,
            "time": "discrete" if discrete else "continuous",
            "margins": mg,
        }
    return _json(
        {
            "vehicle": v.name,
            "loops": loops,
            "notes": [
                "loop broken at the actuator force: L = -K(s) P(s), negative feedback on L "
                "(control.stability_margins' convention); gain margin 1/|L| at the phase "
                "crossovers, phase margin 180 deg + angle L at |L| = 1, delay margin "
                "PM / crossover frequency",
                "LQR guarantees a phase margin >= 60 deg and a gain margin [1/2, inf) at the "
                "plant input (Kalman's return difference); LQG guarantees none (Doyle 1978)",
                "a passive suspension has no loop",
            ],
        }
    )
