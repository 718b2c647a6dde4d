"""Keyword-only service functions behind the routes: stored references, numerics guard, JSON.

The engine does the work (:mod:`core.engine`); the service validates the
request, resolves what only it stores (a saved design, a GA job) into a
plain engine spec, guards the engine against hostile numbers and shapes the
answer.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any

import numpy as np
import orjson

from app.errors import ApiError
from app.kinds import DEFAULT_KIND
from app.schemas import ApiAnyControllerSpec, ApiControllerSpec, DesignRef, JobRef
from app.store import Store
from core.design import OUTPUT_FEEDBACK_KINDS, GainSpec, parse_controller_spec

__all__ = ["dumps", "numerics", "require_finite", "resolve_controller_spec"]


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
            msg = f"the model is numerically degenerate ({exc})"
            where = loc or "params"
            raise ApiError(
                422,
                f"{where}: {msg}",
                code="numerical_error",
                details=[{"loc": ["body", where], "msg": msg, "type": "numerical"}],
            ) from None


def require_finite(name: str, *arrays: Any) -> None:
    """422 naming ``name`` when any of ``arrays`` holds inf or NaN."""
    for a in arrays:
        arr = np.asarray(a)
        if arr.size and arr.dtype.kind in "fc" and not np.all(np.isfinite(arr)):
            raise ApiError(
                422,
                f"{name}: the computation gave non-finite values (overflow); the input is "
                "numerically ill-conditioned",
                code="numerical_error",
                details=[{"loc": ["body", name], "msg": "non-finite result", "type": "numerical"}],
            )


def _referenced(row: dict[str, Any] | None, what: str, vehicle: str) -> dict[str, Any]:
    """A stored design or job: 404 if missing, 409 if it belongs to the other vehicle.

    409 (conflict with the stored resource's state), not 422: the request
    itself is valid, and becomes acceptable for another stored design or job.
    """
    if row is None:
        raise ApiError(404, f"no {what}")
    if row["vehicle"] != vehicle:
        raise ApiError(409, f"{what} is for the {row['vehicle']}, not the {vehicle}")
    return row


def _output_feedback(d: dict[str, Any], design_id: str, allowed: bool) -> Any:
    """The engine spec of a stored output-feedback design (409 where it is not allowed)."""
    kind = d["controller"]["kind"]
    saved = d.get("controller_spec") or {}
    if not allowed:
        msg = (
            f"design {design_id} is an output-feedback controller ({kind}); this operation "
            "measures state-feedback gains: use a state-feedback design, or its LQR weights"
        )
    elif saved.get("kind") != kind:
        msg = f"design {design_id} ({kind}) was saved without its spec: save it again"
    else:
        return parse_controller_spec(saved)
    raise ApiError(409, msg, details=[{"loc": ["body", "design_id"], "msg": msg, "type": kind}])


def resolve_controller_spec(
    spec: ApiControllerSpec | ApiAnyControllerSpec,
    *,
    vehicle: str,
    store: Store,
    output_feedback: bool = True,
) -> tuple[Any, dict[str, Any]]:
    """The engine spec of an API controller spec, and its provenance.

    A stored state-feedback design or a GA job becomes a
    :class:`core.design.controllers.GainSpec` with its gain. A stored output-feedback
    design (LQG, static output, discrete) becomes its own spec, designed
    again on the request's model (the same controller on the same
    parameters); provenance ``resolved_as`` says which. Every other spec is
    the engine's own.

    Parameters
    ----------
    output_feedback : bool
        Whether the caller takes output-feedback controllers (the Pareto
        evaluation measures state-feedback gains only).

    Raises
    ------
    ApiError
        404 for an unknown design or job, 409 for one of another vehicle,
        for a job with no generation yet, or for an output-feedback design
        where it is not taken.
    """
    if isinstance(spec, DesignRef):
        d = _referenced(store.get_design(spec.design_id), f"design {spec.design_id}", vehicle)
        c = d["controller"]
        prov = {"source": "design", "design_id": spec.design_id, **(d["provenance"] or {})}
        if c["kind"] not in OUTPUT_FEEDBACK_KINDS:
            gain = GainSpec(kind="gain", K=c["K"], origin=c["kind"])
            return gain, {**prov, "resolved_as": "gain"}
        return _output_feedback(d, spec.design_id, output_feedback), {**prov, "resolved_as": "spec"}
    if isinstance(spec, JobRef):
        job = _referenced(store.get_job(spec.job_id), f"GA job {spec.job_id}", vehicle)
        if (job.get("kind") or DEFAULT_KIND) != DEFAULT_KIND:  # an nsga2 run has a front, no best
            msg = (
                f"job {spec.job_id} is of kind {job['kind']!r}, not a GA: it has no single best "
                "gain; use one of its designs (its gain, {'kind': 'gain', 'K': [...]})"
            )
            raise ApiError(  # 409 as for another vehicle's job: the stored job does not fit
                409, msg, details=[{"loc": ["body", "job_id"], "msg": msg, "type": "job_kind"}]
            )
        best = (job.get("result") or {}).get("best")
        if best is None:
            rows = store.generations_since(spec.job_id, 0)
            if not rows:
                raise ApiError(409, f"job {spec.job_id} has no generation yet")
            best = rows[-1]
        gain = GainSpec(kind="gain", K=best["best_gain"], origin="ga_lqr")
        return gain, {
            "source": "job",
            "job_id": spec.job_id,
            "seed": job["seed"],
            "generation": best["generation"],
        }
    return spec, {"source": spec.kind}


def _default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):  # a strided view orjson will not take directly
        return np.ascontiguousarray(obj)
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def dumps(body: Any) -> bytes:
    """JSON with numpy arrays, fast (orjson); NaN and inf become null."""
    return orjson.dumps(body, default=_default, option=orjson.OPT_SERIALIZE_NUMPY)
