"""Functions run in the worker processes (or on Dask workers): one generation per call.

Top-level and argument-only (JSON-compatible dicts), so any
``concurrent.futures.Executor`` can run them, a spawn-context process pool
included. That pool pickles the arguments and the results: a config string
the service produced from a validated ``GAConfig`` (``model_dump_json``) and
GA states and summaries the engine built (JSON dicts, the same ones stored
in the database). Nothing a client sends is ever unpickled, evaluated or
loaded as YAML; client input reaches the service as JSON only.

The chunk functions (:func:`ga_evaluate`, :func:`nsga2_evaluate`) take a
chunk of a generation's candidates as a numpy array the engine drew and
return the engine's evaluation of it; Dask pickles both between the service
and its workers, never anything a client sent.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from core.optimisation import concat_rows
from core.optimisation.ga import (
    GAConfig,
    GAFitness,
    GAState,
    evaluate_genes,
    ga_finished,
    ga_problem,
    start_ga,
    step_ga,
)

__all__ = [
    "FanOut",
    "WorkerResult",
    "ga_evaluate",
    "ga_initial",
    "ga_step",
    "nsga2_evaluate",
    "nsga2_initial",
    "nsga2_step",
    "ping",
    "warm_up",
]

#: What a worker function returns: (state, summary, stop reason or None), all JSON-able.
WorkerResult = tuple[dict[str, Any], dict[str, Any], str | None]

Rows = npt.NDArray[np.float64]

#: ``fan_out(fn, config_json, rows)``: ``fn(config_json, chunk)`` for consecutive
#: chunks of ``rows`` on several workers, the results in order
#: (:meth:`app.executors.DaskExecutor.fan_out`).
FanOut = Callable[[Callable[[str, Rows], Any], str, Rows], list[Any]]


def _fanned(fan_out: FanOut | None, fn: Callable[[str, Rows], Any], config_json: str) -> Any:
    """An evaluator that fans the rows out in chunks and joins the results (or None)."""
    if fan_out is None:
        return None
    return lambda rows: concat_rows(fan_out(fn, config_json, rows))


def ga_evaluate(config_json: str, genes: Rows) -> GAFitness:
    """A chunk of a GA generation: the fitness of chromosomes ``genes`` (n, 5)."""
    cfg = GAConfig.model_validate_json(config_json)
    return evaluate_genes(ga_problem(cfg), genes)


def nsga2_evaluate(config_json: str, X: Rows) -> Any:
    """A chunk of a multi-objective generation: :class:`core.optimisation.pareto.problem.Batch` of
    weightings ``X``."""
    from core.optimisation.pareto import ParetoConfig
    from core.optimisation.pareto import pareto_problem as pareto_problem

    cfg = ParetoConfig.model_validate_json(config_json)
    return pareto_problem(cfg).evaluate_batch(X)


def warm_up() -> int:
    """Import the engine, build the default problem, load the compiled loops; returns the pid."""
    from core.warmup import warm_up as warm_up_kernels

    ga_problem(GAConfig())
    warm_up_kernels()
    return os.getpid()


def ping() -> int:
    """Nothing: the round trip of a call through an executor (benchmarks); returns the pid."""
    return os.getpid()


def ga_initial(config_json: str, fan_out: FanOut | None = None) -> WorkerResult:
    """Generation 0 of a run: (state, summary, stop reason or None).

    With ``fan_out`` (a service on a Dask cluster, calling from its own
    thread) the population is evaluated in chunks on the workers; the result
    is the same to the bit.
    """
    cfg = GAConfig.model_validate_json(config_json)
    state, summary = start_ga(cfg, evaluate=_fanned(fan_out, ga_evaluate, config_json))
    return state.to_json(), summary.to_json(), ga_finished(state, cfg)


def ga_step(config_json: str, state: dict[str, Any], fan_out: FanOut | None = None) -> WorkerResult:
    """One generation from a saved state: (next state, summary, stop reason or None)."""
    cfg = GAConfig.model_validate_json(config_json)
    evaluate = _fanned(fan_out, ga_evaluate, config_json)
    nxt, summary = step_ga(GAState.from_json(state), cfg, evaluate=evaluate)
    return nxt.to_json(), summary.to_json(), ga_finished(nxt, cfg)


def nsga2_initial(config_json: str, fan_out: FanOut | None = None) -> WorkerResult:
    """Generation 0 of a multi-objective run (:mod:`core.optimisation.pareto.run`): (state,
    summary, stop)."""
    from core.optimisation import pareto
    from core.optimisation.pareto import ParetoConfig

    cfg = ParetoConfig.model_validate_json(config_json)
    evaluate = _fanned(fan_out, nsga2_evaluate, config_json)
    state, summary = pareto.start_pareto(cfg, evaluate=evaluate)
    return state.to_json(), summary, pareto.pareto_finished(state, cfg)


def nsga2_step(
    config_json: str, state: dict[str, Any], fan_out: FanOut | None = None
) -> WorkerResult:
    """One multi-objective generation from a saved state: (next state, summary, stop)."""
    from core.optimisation import pareto
    from core.optimisation.pareto import ParetoConfig

    cfg = ParetoConfig.model_validate_json(config_json)
    evaluate = _fanned(fan_out, nsga2_evaluate, config_json)
    nxt, summary = pareto.step_pareto(pareto.ParetoState.from_json(state), cfg, evaluate=evaluate)
    return nxt.to_json(), summary, pareto.pareto_finished(nxt, cfg)
