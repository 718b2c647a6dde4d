"""State-space models and controller design."""

from __future__ import annotations

import inspect
from typing import Annotated, Any, cast

from fastapi import APIRouter, Body
from pydantic import create_model

from app import services
from app.deps import StoreDep
from app.errors import error_responses
from app.schemas import DesignAnswerOut, LQROut, ModelOut, ModelRequest, PoleZeroOut
from app.vehicle_schemas import LQRBody, PlaceBody, PoleZeroBody, overrides, overrides_model
from core.base import EngineError
from core.design import (
    FSFBSpec,
    damping_from_overshoot,
    design_controller,
    dominant_poles_from_specs,
    passive,
    place_fsfb,
)
from core.engine import controller_report, describe_model, resolve
from core.models import VEHICLES, StateSpaceModel, Vehicle, loop_zeros

router = APIRouter(tags=["models"], responses=error_responses(400, 401, 403, 413, 422))


def _model_route(v: Vehicle) -> None:
    """``POST /api/models/<vehicle>``, its body typed with the vehicle's own parameters."""
    body: type[ModelRequest] = create_model(
        f"ModelRequest{v.key.title().replace('_', '')}",
        __base__=ModelRequest,
        params=(cast(Any, overrides_model(v) | None), None),
    )

    def model(req: ModelRequest | None = None) -> dict[str, Any]:
        with services.numerics("params"):
            out = describe_model(v.name, overrides(req.params) if req else None)
        services.require_finite("params", out["A"], out["B"], out["C"], out["D"])
        return out

    # FastAPI reads the body's type from the signature: the vehicle's own request model
    param = inspect.Parameter(
        "req",
        inspect.Parameter.POSITIONAL_OR_KEYWORD,
        default=None,
        annotation=Annotated[body | None, Body()],
    )
    model.__signature__ = inspect.Signature([param], return_annotation=dict[str, Any])  # type: ignore[attr-defined]
    model.__doc__ = f"The {v.name}: A, B, C, D with names, poles, modes, controllability."
    router.add_api_route(
        f"/models/{v.name}",
        model,
        methods=["POST"],
        response_model=ModelOut,
        name=f"model_{v.key}",
        summary=f"Model of the {v.name}",
    )


for _v in VEHICLES.values():
    _model_route(_v)


@router.post("/design/place", response_model=DesignAnswerOut)
def design_place(body: PlaceBody) -> dict[str, Any]:
    """Full-state feedback by pole placement, from explicit poles or from the specs.

    From specs, ``method`` ``meet_specs`` (default) searches placements of
    ``modes`` (default: the dominant reachable body mode) until the simulated
    1 m step meets Mp, Ts, the steady-state error and ``max_force_n``;
    ``formula`` places the pair of eqs. (7)-(8) as printed. Either way the
    answer says what the design achieves beside each spec (``achieved``),
    which it misses and why (``violations``), and its ``feasibility``.
    """
    req = body.root
    _, _, m = resolve(req.vehicle, overrides(req.params))
    spec = FSFBSpec(
        kind="fsfb", poles=req.poles, specs=req.specs, method=req.method, modes=req.modes
    )
    with services.numerics():
        if req.poles is None:
            placement = place_fsfb(m, spec)
            c = placement.feedback
        else:
            placement, c = None, design_controller(m, spec)
        report = controller_report(m, c, req.specs, placement=placement)
    services.require_finite("controller", c.K, c.closed_loop_poles)
    return {**c.to_json(), **report}


@router.post("/design/lqr", response_model=LQROut)
def design_lqr(body: LQRBody) -> dict[str, Any]:
    """LQR from Q (or its diagonal) and R; with the Riccati residual."""
    req = body.root
    _, _, m = resolve(req.vehicle, overrides(req.params))
    with services.numerics():
        c = design_controller(m, req.spec())
        report = controller_report(m, c)
    assert c.P is not None
    services.require_finite("controller", c.K, c.closed_loop_poles)
    services.require_finite("P", c.P)
    return {
        **c.to_json(),
        **report,
        "riccati_relative_residual": c.riccati_residual,
        "P": c.P.tolist(),
    }


def _pairs(z: Any) -> list[list[float]]:
    return [[float(p.real), float(p.imag)] for p in z]


def _pole_zero(m: StateSpaceModel, K: Any, poles: Any) -> dict[str, Any]:
    zeros = loop_zeros(m, K)
    services.require_finite("controller", poles, *zeros.values())
    return {"poles": _pairs(poles), "zeros": {o: _pairs(z) for o, z in zeros.items()}}


@router.post(
    "/design/pole-zero",
    response_model=PoleZeroOut,
    responses=error_responses(404, 409),
)
def pole_zero(body: PoleZeroBody, store: StoreDep) -> dict[str, Any]:
    """Poles and zeros of the open loop and of each state-feedback loop, and the specs' region.

    The zeros are those of the road under the front axle -> each output
    (the shifted road input, as simulated), open loop and closed by each
    controller's ``u = -K x``. ``spec_region`` is what the specs ask of a
    dominant pole: left of ``-sigma = -4/Ts`` and inside the rays of the
    damping ratio ``zeta`` of Mp (eqs. 7-8), with the pair they give.
    """
    req = body.root
    v, _, m = resolve(req.vehicle, overrides(req.params))
    region = None
    if req.specs is not None:
        with services.numerics("specs"):
            zeta = damping_from_overshoot(req.specs.overshoot_pct)
            pair = dominant_poles_from_specs(req.specs)
        # a settling time near 0 puts the pair at infinity: a 422 naming the specs
        services.require_finite("specs", [4.0 / req.specs.settling_time_s, zeta], list(pair))
        region = {
            "sigma_1_s": 4.0 / req.specs.settling_time_s,
            "zeta": zeta,
            "dominant_poles": _pairs(pair),
        }
    with services.numerics():
        ol = passive(m)
        loops: dict[str, Any] = {}
        for label, spec in req.controllers.items():
            engine_spec, _ = services.resolve_controller_spec(spec, vehicle=v.name, store=store)
            try:
                c = design_controller(m, engine_spec)
            except EngineError as exc:
                raise exc.at("controllers", label) from None
            loops[label] = _pole_zero(m, c.K, c.closed_loop_poles)
        open_loop = _pole_zero(m, None, ol.closed_loop_poles)
    return {
        "vehicle": m.name,
        "road": m.road_names[0],
        "outputs": list(m.output_names),
        "output_units": list(m.output_units),
        "spec_region": region,
        "open_loop": open_loop,
        "loops": loops,
    }
