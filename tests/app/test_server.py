"""Against a real server process: a WebSocket stream, and a SIGKILL restart."""

from __future__ import annotations

import json
import time
import urllib.request
from typing import Any

import pytest
from websockets.sync.client import connect

from core.optimisation.ga.algorithm import run_ga
from core.optimisation.ga.config import GAConfig

from .conftest import Server


def _post(url: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
    data = json.dumps(body or {}).encode()
    req = urllib.request.Request(
        url, data=data, method="POST", headers={"content-type": "application/json"}
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        out: dict[str, Any] = json.loads(r.read())
        return out


def _get(url: str) -> dict[str, Any]:
    with urllib.request.urlopen(url, timeout=30) as r:
        out: dict[str, Any] = json.loads(r.read())
        return out


def _stream(server: Server, job_id: str, since: int = 0) -> list[dict[str, Any]]:
    events = []
    with connect(f"{server.ws}/api/ga/jobs/{job_id}/stream?since={since}", open_timeout=30) as ws:
        while True:
            m = json.loads(ws.recv(timeout=120))
            events.append(m)
            if m["type"] == "terminal":
                return events


@pytest.mark.timeout(180)
def test_real_server_streams_a_whole_ga(server_factory: type[Server]) -> None:
    srv = server_factory()
    job = _post(f"{srv.url}/api/ga/jobs")  # the paper's GA, in spawn-context worker processes
    events = _stream(srv, job["id"])
    gens = [e["generation"] for e in events if e["type"] == "generation"]
    assert gens == list(range(31))
    assert events[-1]["status"] == "done"
    # the same numbers as the engine in this process (same seed)
    assert events[-1]["result"]["best"]["best_genes"] == run_ga(GAConfig()).best.best_genes


@pytest.mark.timeout(300)
def test_sigkill_restart_loses_nothing_and_resumes_identically(
    server_factory: type[Server],
) -> None:
    cfg = {"population": 600, "generations": 40, "seed": 3}
    a = server_factory()
    job = _post(f"{a.url}/api/ga/jobs", cfg)
    deadline = time.monotonic() + 120
    while _get(f"{a.url}/api/ga/jobs/{job['id']}")["generations_done"] < 5:
        assert time.monotonic() < deadline, "the GA did not progress"
        time.sleep(0.05)
    a.kill()  # SIGKILL, mid-run
    b = server_factory()
    after = _get(f"{b.url}/api/ga/jobs/{job['id']}")
    assert after["status"] == "interrupted"
    stored = after["history"]
    k = len(stored)
    assert 5 <= k < 41 and [s["generation"] for s in stored] == list(range(k))
    ref = run_ga(GAConfig(**cfg))
    # every stored generation is intact: equal to the uninterrupted run's
    assert stored == [h.to_json() for h in ref.history[:k]]
    # resume finishes with the same result as the uninterrupted run
    assert _post(f"{b.url}/api/ga/jobs/{job['id']}/resume")["status"] in ("queued", "running")
    events = _stream(b, job["id"], since=k)
    assert [e["generation"] for e in events if e["type"] == "generation"] == list(range(k, 41))
    assert events[-1]["status"] == "done"
    assert events[-1]["result"]["best"] == ref.history[-1].to_json()
    final = _get(f"{b.url}/api/ga/jobs/{job['id']}")
    assert [s["generation"] for s in final["history"]] == list(range(41))
