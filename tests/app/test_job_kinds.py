"""How to add a job kind (docs/contributing.md): a ``JobKind`` in ``app.kinds`` and its
worker functions, run here in a temporary registry by the service's own runner."""

from __future__ import annotations

import functools
import json
import time
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import BaseModel, ConfigDict, Field


class CountConfig(BaseModel):
    """A test job: count to ``generations`` (the seed is stored like a GA's)."""

    model_config = ConfigDict(extra="forbid")
    generations: int = Field(default=3, ge=1, le=10)
    seed: int = 0


def count_initial(config_json: str) -> tuple[dict[str, Any], dict[str, Any], str | None]:
    """Worker function: generation 0."""
    return {"n": 0}, {"generation": 0, "best_fitness": 0.0}, None


def count_step(
    config_json: str, state: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any], str | None]:
    """Worker function: one more; stops at the configured count."""
    cfg = CountConfig.model_validate_json(config_json)
    n = state["n"] + 1
    stop = "generations" if n >= cfg.generations else None
    return {"n": n}, {"generation": n, "best_fitness": float(n)}, stop


def test_a_job_kind_is_a_registry_entry_and_its_worker_functions(
    client: TestClient, monkeypatch: pytest.MonkeyPatch
) -> None:
    # reference: the count itself; the job is run, stored and answered by the same runner,
    # store and job routes as a GA's
    from app import kinds

    monkeypatch.setitem(
        kinds.KINDS, "count", kinds.JobKind("count", CountConfig, count_initial, count_step)
    )
    runner = client.app.state.runner  # type: ignore[attr-defined]
    job_id = client.portal.call(
        functools.partial(runner.submit, CountConfig(generations=3), kind="count")
    )  # type: ignore[union-attr]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        job = client.get(f"/api/ga/jobs/{job_id}").json()
        if job["status"] not in ("queued", "running"):
            break
        time.sleep(0.05)
    assert job["status"] == "done", json.dumps(job)[:500]
    assert job["kind"] == "count"
