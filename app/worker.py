"""Functions run in the worker processes: one GA generation per call.

Top-level and argument-only (JSON-compatible dicts), so any
``concurrent.futures.Executor`` can run them, a spawn-context process pool
included. That pool pickles the arguments and the results: a config string
the service produced from a validated ``GAConfig`` (``model_dump_json``) and
GA states and summaries the engine built (JSON dicts, the same ones stored
in the database). Nothing a client sends is ever unpickled, evaluated or
loaded as YAML; client input reaches the service as JSON only.
"""

from __future__ import annotations

import os
from typing import Any

from core.ga import GAState, finished, initial_state, step
from core.ga_config import GAConfig

__all__ = ["ga_initial", "ga_step", "warm_up"]


def warm_up() -> int:
    """Import the engine and build the default problem; returns the pid."""
    from core.ga_eval import problem_for

    problem_for(GAConfig())
    return os.getpid()


def ga_initial(config_json: str) -> tuple[dict[str, Any], dict[str, Any], str | None]:
    """Generation 0 of a run: (state, summary, stop reason or None)."""
    cfg = GAConfig.model_validate_json(config_json)
    state, summary = initial_state(cfg)
    return state.to_json(), summary.to_json(), finished(state, cfg)


def ga_step(
    config_json: str, state: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any], str | None]:
    """One generation from a saved state: (next state, summary, stop reason or None)."""
    cfg = GAConfig.model_validate_json(config_json)
    nxt, summary = step(GAState.from_json(state), cfg)
    return nxt.to_json(), summary.to_json(), finished(nxt, cfg)
