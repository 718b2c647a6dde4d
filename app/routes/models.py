"""State-space models and controller design."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Body

from app import services
from app.errors import error_responses
from app.schemas import FSFBSpec, LQRRequest, LQRSpec, ModelRequest, PlaceRequest

router = APIRouter(tags=["models"], responses=error_responses(400, 401, 403, 413, 422))


@router.post("/models/{vehicle}")
def model(
    vehicle: Literal["quarter-car", "half-car"],
    req: Annotated[ModelRequest | None, Body()] = None,
) -> dict[str, Any]:
    """A, B, C, D with state/input/output names, poles, modes, controllability."""
    params = services.resolve_params(vehicle, req.params if req else None)
    return services.model_info(services.build_model(vehicle, params), params)


@router.post("/design/place")
def design_place(req: PlaceRequest) -> dict[str, Any]:
    """Full-state feedback by pole placement, from explicit poles or from the specs."""
    params = services.resolve_params(req.vehicle, req.params)
    m = services.build_model(req.vehicle, params)
    c = services.design_fsfb(m, FSFBSpec(poles=req.poles, specs=req.specs))
    return services.controller_json(c)


@router.post("/design/lqr")
def design_lqr(req: LQRRequest) -> dict[str, Any]:
    """LQR from Q (or its diagonal) and R; with the Riccati residual."""
    import numpy as np

    params = services.resolve_params(req.vehicle, req.params)
    m = services.build_model(req.vehicle, params)
    c = services.design_lqr_spec(m, LQRSpec(Q=req.Q, Q_diag=req.Q_diag, R=req.R))
    out = services.controller_json(c)
    assert c.P is not None and c.Q is not None and c.R is not None
    P, Q, R = c.P, c.Q, c.R
    with services.numerics():
        res = m.A.T @ P + P @ m.A - P @ m.B_u @ np.linalg.solve(R, m.B_u.T) @ P + Q
        scale = float(np.linalg.norm(m.A.T @ P, 2) + np.linalg.norm(Q, 2))
        rel = float(np.linalg.norm(res, 2) / scale) if scale else 0.0
    services.require_finite("P", P)
    out["riccati_relative_residual"] = rel if np.isfinite(rel) else None
    out["P"] = P.tolist()
    return out
