"""Plain, keyword-only service functions behind the routes.

Routes parse and answer; these functions resolve parameters and controllers
and call the engine. Every number comes from ``core``.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from functools import lru_cache
from typing import Any

import numpy as np
import orjson
from pydantic import BaseModel, ValidationError

from app.errors import ApiError, validation_details
from app.schemas import ControllerSpec, DesignRef, FSFBSpec, GainSpec, JobRef, LQRSpec, PassiveSpec
from app.store import Store
from core.design import (
    ControllerKind,
    StateFeedback,
    design_lqr,
    design_place,
    passive,
    poles_from_specs,
)
from core.errors import PolePlacementError
from core.model import (
    StateSpaceModel,
    controllability,
    half_car,
    modes,
    observability,
    quarter_car,
    transfer_function,
)
from core.params import CostWeights, HalfCarParams, QuarterCarParams, TimeGrid
from core.presets import PAPER_HALF_CAR, PAPER_QUARTER_CAR, PAPER_SPECS
from core.response import Response, simulate
from core.roads import Road

__all__ = [
    "build_model",
    "controller_json",
    "model_info",
    "numerics",
    "require_finite",
    "resolve_controller",
    "resolve_params",
    "run_simulation",
]

Params = QuarterCarParams | HalfCarParams

#: An explicit gain whose closed loop is worse conditioned than this is refused as singular.
MAX_CLOSED_LOOP_CONDITION = 1e13


@contextlib.contextmanager
def numerics(loc: str | None = None) -> Iterator[None]:
    """Engine calls on hostile input: floating-point errors stay silent (no warning escapes).

    What they produce is checked instead (:func:`require_finite`): an answer
    with a non-finite number is a 422, never a 500 and never a NaN sent as data.
    With ``loc``, a linear-algebra failure (a singular or non-finite matrix)
    becomes a 422 naming that field.
    """
    with np.errstate(all="ignore"):
        try:
            yield
        except np.linalg.LinAlgError as exc:
            if loc is None:
                raise
            msg = f"the model is numerically degenerate ({exc})"
            raise ApiError(
                422,
                f"{loc}: {msg}",
                code="numerical_error",
                details=[{"loc": ["body", loc], "msg": msg, "type": "numerical"}],
            ) from None


def require_finite(name: str, *arrays: Any) -> None:
    """422 naming ``name`` when any of ``arrays`` holds inf or NaN."""
    for a in arrays:
        arr = np.asarray(a)
        if arr.size and not np.all(np.isfinite(arr)):
            raise ApiError(
                422,
                f"{name}: the computation gave non-finite values (overflow); the input is "
                "numerically ill-conditioned",
                code="numerical_error",
                details=[{"loc": ["body", name], "msg": "non-finite result", "type": "numerical"}],
            )


def _finite_tree(x: Any) -> Any:
    """``x`` with every non-finite float replaced by None (JSON has no NaN)."""
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _finite_tree(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite_tree(v) for v in x]
    return x


def resolve_params(vehicle: str, overrides: dict[str, float] | None) -> Params:
    """The vehicle's preset with ``overrides`` applied, validated (422 naming the field)."""
    base: BaseModel = PAPER_QUARTER_CAR if vehicle == "quarter-car" else PAPER_HALF_CAR
    cls = type(base)
    try:
        return cls.model_validate({**base.model_dump(), **(overrides or {})})  # type: ignore[return-value]
    except ValidationError as exc:
        details = validation_details(exc.errors(), ("body", "params"))
        msg = "; ".join(f"params.{d['loc'][-1]}: {d['msg']}" for d in details[:5])
        raise ApiError(422, msg, details=details) from None


@lru_cache(maxsize=64)
def _model_cached(vehicle: str, params_json: str) -> StateSpaceModel:
    if vehicle == "quarter-car":
        return quarter_car(QuarterCarParams.model_validate_json(params_json))
    return half_car(HalfCarParams.model_validate_json(params_json))


def build_model(vehicle: str, params: Params) -> StateSpaceModel:
    """The state-space model (cached by its parameters: models are immutable)."""
    with numerics("params"):
        m = _model_cached(vehicle, params.model_dump_json())
    require_finite("params", m.A, m.B_u, m.B_w, m.B_wd, m.C, m.D_u, m.D_w)
    return m


def _poles(pairs: list[list[float]]) -> list[complex]:
    return [complex(re, im) for re, im in pairs]


def _cplx(z: complex) -> list[float]:
    return [float(z.real), float(z.imag)]


def model_info(model: StateSpaceModel, params: Params) -> dict[str, Any]:
    """Matrices, names, poles, modes, controllability and observability."""
    with numerics("params"):
        return _finite_tree(_model_info(model, params))  # type: ignore[no-any-return]


def _model_info(model: StateSpaceModel, params: Params) -> dict[str, Any]:
    ctrb = controllability(model)
    obsv = observability(model)
    num, den = transfer_function(model)
    return {
        "vehicle": model.name,
        "params": params.model_dump(),
        "state_names": list(model.state_names),
        "input_names": ["actuator_force", *model.road_names],
        "road_names": list(model.road_names),
        "output_names": list(model.output_names),
        "output_units": list(model.output_units),
        "A": model.A.tolist(),
        "B": np.hstack([model.B_u, model.B_w]).tolist(),
        "B_u": model.B_u.tolist(),
        "B_w": model.B_w.tolist(),
        "B_wd": model.B_wd.tolist(),
        "C": model.C.tolist(),
        "D": np.hstack([model.D_u, model.D_w]).tolist(),
        "realization": (
            "x' = A x + B_u u + B_w w + B_wd w' (physical state); simulate in x~ = x - B_wd w"
        ),
        "open_loop_poles": [_cplx(p) for p in np.linalg.eigvals(model.A)],
        "modes": [
            {
                "frequency_hz": md.frequency_hz,
                "damping_ratio": md.damping_ratio,
                "label": md.label,
                "pole": _cplx(md.pole),
                "energy_share": md.energy_share,
            }
            for md in modes(model)
        ],
        "controllability": _rank(ctrb),
        "observability_from_body_position": _rank(obsv),
        "transfer_function_road_to_body": {"num": num.tolist(), "den": den.tolist()},
        "axle_positions_m": list(model.axle_positions_m),
        "static_tyre_loads_n": list(model.static_tyre_loads_n),
    }


def _rank(r: Any) -> dict[str, Any]:
    return {
        "full_rank": r.full_rank,
        "rank": r.rank,
        "margin": r.margin,
        "tolerance": r.tolerance,
        "defective_modes": [_cplx(z) for z in r.defective_modes],
        "stable_defects": r.stable_defects,
    }


def _q_matrix(Q: list[list[float]] | None, Q_diag: list[float] | None, n: int) -> np.ndarray:
    if (Q is None) == (Q_diag is None):
        raise ApiError(
            422,
            "give exactly one of Q (n x n) and Q_diag (n values)",
            details=[
                {"loc": ["body", "Q"], "msg": "exactly one of Q, Q_diag", "type": "value_error"}
            ],
        )
    if Q_diag is not None:
        if len(Q_diag) != n:
            raise ApiError(
                422,
                f"Q_diag has {len(Q_diag)} values but the model has {n} states",
                details=[
                    {"loc": ["body", "Q_diag"], "msg": f"needs {n} values", "type": "value_error"}
                ],
            )
        return np.diag(np.asarray(Q_diag, dtype=float))
    assert Q is not None
    if any(len(row) != len(Q) for row in Q):
        raise ApiError(422, "Q must be a square matrix (every row as long as the number of rows)")
    return np.asarray(Q, dtype=float).reshape(len(Q), len(Q))


def controller_json(c: StateFeedback) -> dict[str, Any]:
    """A controller as JSON: kind, gain, poles, diagnostics."""
    return {
        "kind": c.kind,
        "K": c.K[0].tolist(),
        "closed_loop_poles": [_cplx(p) for p in c.closed_loop_poles],
        "requested_poles": None
        if c.requested_poles is None
        else [_cplx(p) for p in c.requested_poles],
        "stable": c.stable,
        "notes": list(c.notes),
        "sign_convention": "u = -K x on the physical state",
    }


def _checked(c: StateFeedback) -> StateFeedback:
    require_finite("controller", c.K, c.closed_loop_poles)
    return c


def design_fsfb(model: StateSpaceModel, spec: FSFBSpec) -> StateFeedback:
    """Pole placement from explicit poles or from the specs (eqs. 7-8)."""
    with numerics():
        if spec.poles is not None:
            return _checked(design_place(model, _poles(spec.poles)))
        return _checked(design_place(model, poles_from_specs(model, spec.specs or PAPER_SPECS)))


def design_lqr_spec(model: StateSpaceModel, spec: LQRSpec) -> StateFeedback:
    """LQR from the spec's weights."""
    Q = _q_matrix(spec.Q, spec.Q_diag, model.n_states)
    with numerics():
        return _checked(design_lqr(model, Q, spec.R))


_KINDS: dict[str, ControllerKind] = {
    "passive": "passive",
    "fsfb": "fsfb",
    "lqr": "lqr",
    "ga_lqr": "ga_lqr",
}


def _gain(model: StateSpaceModel, K: list[float], kind: str = "lqr") -> StateFeedback:
    """A controller from an explicit gain (kind kept for display)."""
    Ka = np.asarray(K, dtype=float).reshape(1, -1)
    if Ka.shape[1] != model.n_states:
        raise PolePlacementError(
            f"K has {Ka.shape[1]} entries but the {model.name} has {model.n_states} states"
        )
    with numerics():
        closed = model.A - model.B_u @ Ka
        cond = float(np.linalg.cond(closed)) if np.all(np.isfinite(closed)) else math.inf
    if not cond <= MAX_CLOSED_LOOP_CONDITION:
        msg = (
            f"the closed loop A - B K is singular (condition number {cond:.3g}, more than the "
            f"limit {MAX_CLOSED_LOOP_CONDITION:g}): a pole at the origin, no steady state"
        )
        raise ApiError(
            422,
            f"controller.K: {msg}",
            code="singular_system",
            details=[{"loc": ["body", "controller", "K"], "msg": msg, "type": "singular_system"}],
        )
    with numerics():
        poles = np.linalg.eigvals(closed)
    poles = poles[np.lexsort((poles.imag, -poles.real))]
    return _checked(StateFeedback(_KINDS.get(kind, "lqr"), Ka, poles))


def _referenced(row: dict[str, Any] | None, what: str, model: StateSpaceModel) -> dict[str, Any]:
    """A stored design or job: 404 if missing, 422 if it belongs to the other vehicle."""
    if row is None:
        raise ApiError(404, f"no {what}")
    if row["vehicle"] != model.name:
        raise ApiError(422, f"{what} is for the {row['vehicle']}, not the {model.name}")
    return row


def resolve_controller(
    spec: ControllerSpec, model: StateSpaceModel, *, store: Store
) -> tuple[StateFeedback, dict[str, Any]]:
    """The controller a spec names, and its provenance."""
    if isinstance(spec, PassiveSpec):
        return passive(model), {"source": "passive"}
    if isinstance(spec, FSFBSpec):
        return design_fsfb(model, spec), {"source": "fsfb"}
    if isinstance(spec, LQRSpec):
        return design_lqr_spec(model, spec), {"source": "lqr"}
    if isinstance(spec, GainSpec):
        return _gain(model, spec.K), {"source": "gain"}
    if isinstance(spec, DesignRef):
        d = _referenced(store.get_design(spec.design_id), f"design {spec.design_id}", model)
        return _gain(model, d["controller"]["K"], d["controller"]["kind"]), {
            "source": "design",
            "design_id": spec.design_id,
            **(d.get("provenance") or {}),
        }
    if isinstance(spec, JobRef):
        job = _referenced(store.get_job(spec.job_id), f"GA job {spec.job_id}", model)
        best = (job.get("result") or {}).get("best")
        if best is None:
            rows = store.generations_since(spec.job_id, 0)
            if not rows:
                raise ApiError(409, f"job {spec.job_id} has no generation yet")
            best = rows[-1]
        return _gain(model, best["best_gain"], "ga_lqr"), {
            "source": "job",
            "job_id": spec.job_id,
            "seed": job["seed"],
            "generation": best["generation"],
        }
    raise ApiError(422, "unknown controller kind")  # pragma: no cover - union is closed


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def run_simulation(
    model: StateSpaceModel,
    controller: StateFeedback,
    road: Road,
    grid: TimeGrid,
    *,
    outputs: list[str] | None,
    weights: CostWeights,
) -> tuple[Response, dict[str, Any]]:
    """Simulate and shape the JSON answer (time series of the requested outputs)."""
    names = outputs or list(model.output_names)
    unknown = [n for n in names if n not in model.output_names]
    if unknown:
        raise ApiError(
            422,
            f"unknown output {unknown[0]!r}; the {model.name} has {list(model.output_names)}",
            details=[
                {
                    "loc": ["body", "outputs"],
                    "msg": f"unknown output {unknown[0]}",
                    "type": "value_error",
                }
            ],
        )
    with numerics("scenario"):
        r = simulate(model, controller, road, grid, weights=weights)
    require_finite("scenario", r.road, *(r.outputs[n] for n in names))
    body = {
        "t": r.t,
        "road": {n: r.road[:, i] for i, n in enumerate(model.road_names)},
        "outputs": {n: r.outputs[n] for n in names},
        "units": {n: r.units[n] for n in names},
        "metrics": {k: _clean(v) for k, v in r.metrics.items()},
        "warnings": r.warnings,
        "controller": controller_json(controller),
    }
    return r, body


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):  # a strided view orjson will not take directly
        return np.ascontiguousarray(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def dumps(body: Any) -> bytes:
    """JSON with numpy arrays, fast (orjson); NaN and inf become null."""
    return orjson.dumps(body, default=_default, option=orjson.OPT_SERIALIZE_NUMPY)
