"""Multi-objective design (NSGA-II over LQR weights): start a run, measure designs on it.

A run is a job of kind ``nsga2``: it is read, listed, cancelled, resumed and
streamed through the job routes (``/api/ga/jobs/{id}``, the same for every
kind). Each generation's summary carries the front (genes, gain, objectives,
metrics, constraints, feasibility) and the hypervolume; the terminal
message's ``result.best`` is the last summary, so it carries the final front.
"""

from __future__ import annotations

import asyncio
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Body, Request
from fastapi.responses import Response

from app import limits, services
from app.deps import RunnerDep, SettingsDep, StoreDep
from app.errors import error_responses
from app.kinds import NSGA2_KIND
from app.routes.ga import JOB_LINKS, queue_job
from app.routes.meta import _fields
from app.schemas import JobOut, ParetoEvaluateOut, ParetoEvaluateRequest, ParetoOptionsOut
from core.base import EngineError
from core.design import SPEC_METRICS, design_controller
from core.optimisation.pareto import (
    OBJECTIVES,
    SCENARIO_LABELS,
    SCENARIOS,
    STEP_SPECS,
    ParetoConfig,
    evaluate_designs,
    objective_info,
    pareto_problem,
    reference_gains,
)

router = APIRouter(tags=["pareto"], responses=error_responses(400, 401, 403, 413, 422, 503))


@router.post(
    "/pareto/jobs",
    status_code=202,
    response_model=JobOut,
    responses={**error_responses(429), 202: {"description": "Queued", "links": JOB_LINKS}},
)
async def submit(
    request: Request,
    runner: RunnerDep,
    store: StoreDep,
    settings: SettingsDep,
    config: Annotated[ParetoConfig | None, Body()] = None,
) -> dict[str, Any]:
    """Start an NSGA-II run; an empty body: comfort against travel on the quarter-car.

    Defaults: population 100, 50 generations, genes ``[q1..q4, r1]`` in
    ``[1e-3, 1e3]`` searched in log10, an ISO 8608 class C road at 20 m/s
    (300 m, seed 0, 5 ms grid), stability and the peak force (20 kN) as
    constraints. Follow it on ``/api/ga/jobs/{id}/stream``.
    """
    cfg = config or ParetoConfig()
    with services.numerics("params"):
        await asyncio.to_thread(limits.check_nsga2_config, settings, cfg)
    return await queue_job(request, runner, store, cfg, NSGA2_KIND)


@router.post(
    "/pareto/evaluate",
    response_class=Response,
    responses={200: {"model": ParetoEvaluateOut, "description": "The designs' objectives"}},
)
def evaluate(body: ParetoEvaluateRequest, store: StoreDep, settings: SettingsDep) -> Response:
    """Measure designs on a problem's objectives and constraints, as a run measures its own.

    Every number comes from the same batched kernel call a generation makes,
    so these points and a run's front share their axes: the dashboard draws
    passive, FSFB, LQR, GA-LQR and the saved designs beside the front with it.
    """
    cfg = body.problem
    n = len(body.controllers) + (3 if body.references else 0)
    with services.numerics("problem"):
        limits.check_pareto_scenario(
            settings, cfg, max(n, 1), loc=("problem",), count_loc=("controllers",)
        )
        problem = pareto_problem(cfg)
    gains: dict[str, Any] = {}
    provenance: dict[str, dict[str, Any]] = {}
    if body.references:
        with services.numerics("problem"):
            refs = reference_gains(problem, ga=False)
        for name, K in refs.items():
            gains[name] = K
            provenance[name] = {"source": "reference", "reference": name}
    for name, spec in body.controllers.items():
        engine_spec, prov = services.resolve_controller_spec(
            spec, vehicle=cfg.vehicle, store=store, output_feedback=False
        )
        try:
            with services.numerics(f"controllers.{name}"):
                ctrl = design_controller(problem.model, engine_spec)
        except EngineError as exc:
            raise exc.at("controllers", name) from None
        services.require_finite(f"controllers.{name}", ctrl.K)
        gains[name] = np.asarray(ctrl.K, dtype=float).reshape(-1)
        provenance[name] = prov
    with services.numerics("controllers"):
        designs = evaluate_designs(problem, gains)
    for name, d in designs.items():
        d["provenance"] = provenance[name]
    out = {
        "objectives": objective_info(cfg),
        "constraint_names": list(problem.constraint_names),
        "scenario": cfg.scenario.model_dump(mode="json"),
        "grid": {"duration_s": problem.grid.duration_s, "dt_s": problem.grid.dt_s},
        "designs": designs,
    }
    return Response(services.dumps(out), media_type="application/json")


@router.get("/pareto/options", response_model=ParetoOptionsOut)
def options() -> dict[str, Any]:
    """What a run can be asked for: objectives, named scenarios, step specs, defaults."""
    cfg = ParetoConfig()
    return {
        "objectives": [o.to_json() for o in OBJECTIVES.values()],
        "scenarios": {
            name: {"label": SCENARIO_LABELS[name], "scenario": sc.model_dump(mode="json")}
            for name, sc in SCENARIOS.items()
        },
        "step_specs": {
            s: {"label": SPEC_METRICS[s][3], "metric": SPEC_METRICS[s][0]} for s in STEP_SPECS
        },
        "defaults": cfg.model_dump(mode="json"),
        "fields": _fields(cfg),
    }
