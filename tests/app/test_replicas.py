"""Two real ``serve`` processes sharing one PostgreSQL database.

- a job submitted on replica A streams live on replica B: every generation
  exactly once, in order, the last within 1 s of being stored;
- a cancel asked on B stops a job running on A;
- A SIGKILLed mid-job: B takes the job over once A's lease expires and
  finishes it, to the result of an uninterrupted run, each generation stored
  once;
- a ``Host: evil.example`` request to a loopback-bound server is refused.
"""

from __future__ import annotations

import http.client
import json
import time
import urllib.request
from typing import Any

import pytest
from websockets.sync.client import connect

from core.optimisation.ga.algorithm import run_ga
from core.optimisation.ga.config import GAConfig

from .conftest import Server

#: Short leases so that a take-over happens within seconds.
LEASES = {"STUDIO_LEASE_S": "2", "STUDIO_HEARTBEAT_S": "0.4", "STUDIO_STREAM_POLL_S": "0.5"}


def _post(url: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
    req = urllib.request.Request(
        url,
        data=json.dumps(body or {}).encode(),
        method="POST",
        headers={"content-type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        out: dict[str, Any] = json.loads(r.read())
        return out


def _get(url: str) -> dict[str, Any]:
    with urllib.request.urlopen(url, timeout=30) as r:
        out: dict[str, Any] = json.loads(r.read())
        return out


def _stream(server: Server, job_id: str, since: int = 0) -> list[tuple[float, dict[str, Any]]]:
    """(arrival wall time, message) until the terminal message."""
    out = []
    with connect(f"{server.ws}/api/ga/jobs/{job_id}/stream?since={since}", open_timeout=30) as ws:
        while True:
            m = json.loads(ws.recv(timeout=120))
            out.append((time.time(), m))
            if m["type"] == "terminal":
                return out


def _wait_gens(server: Server, job_id: str, n: int, within: float = 120) -> None:
    deadline = time.monotonic() + within
    while _get(f"{server.url}/api/ga/jobs/{job_id}")["generations_done"] < n:
        assert time.monotonic() < deadline, f"fewer than {n} generations in {within} s"
        time.sleep(0.05)


def _pair(factory: type[Server], db: str) -> tuple[Server, Server]:
    return factory(db, workers=1, env={**LEASES, "STUDIO_REPLICA_ID": "A"}), factory(
        db, workers=1, env={**LEASES, "STUDIO_REPLICA_ID": "B"}
    )


@pytest.mark.timeout(240)
def test_a_job_on_a_streams_on_b_once_in_order_and_cancels_from_b(
    server_factory: type[Server], pg_url: str
) -> None:
    a, b = _pair(server_factory, pg_url)
    cfg = {"population": 300, "generations": 25, "seed": 21}
    job = _post(f"{a.url}/api/ga/jobs", cfg)
    assert job["kind"] == "ga"
    events = _stream(b, job["id"])
    msgs = [m for _, m in events]
    gens = [m["generation"] for m in msgs if m["type"] == "generation"]
    assert gens == list(range(26))  # every generation exactly once, in order
    assert msgs[-1]["status"] == "done"
    ref = run_ga(GAConfig(**cfg))  # the engine in this process, same seed
    assert [m["summary"] for m in msgs[:-1]] == [h.to_json() for h in ref.history]
    # live ones (after the stored tail) carry stored_at: the last arrived within 1 s of it
    live = [(t, m) for t, m in events if m.get("stored_at") is not None]
    assert live, "no generation was streamed live from the store"
    t_last, m_last = live[-1]
    assert m_last["generation"] == 25
    assert 0 <= t_last - m_last["stored_at"] < 1.0
    # a cancel asked on B stops a job A runs
    long = _post(f"{a.url}/api/ga/jobs", {"population": 200, "generations": 1000, "seed": 2})
    _wait_gens(a, long["id"], 2)
    assert _post(f"{b.url}/api/ga/jobs/{long['id']}/cancel") == {
        "id": long["id"],
        "status": "cancelling",
    }
    end = _stream(b, long["id"])[-1][1]
    assert end["status"] == "cancelled"
    # DNS rebinding: a foreign Host header is refused by a loopback-bound server
    conn = http.client.HTTPConnection("127.0.0.1", a.port, timeout=10)
    conn.request("GET", "/api/presets", headers={"Host": "evil.example"})
    r = conn.getresponse()
    body = json.loads(r.read())
    assert r.status == 400 and "allowed_hosts" in body["error"]["message"]
    conn.request("GET", "/api/health", headers={"Host": f"127.0.0.1:{a.port}"})
    assert conn.getresponse().status == 200


@pytest.mark.timeout(300)
def test_a_sigkilled_replica_is_taken_over_and_its_job_ends_identically(
    server_factory: type[Server], pg_url: str
) -> None:
    a, b = _pair(server_factory, pg_url)
    cfg = {"population": 600, "generations": 40, "seed": 3}
    job = _post(f"{a.url}/api/ga/jobs", cfg)
    _wait_gens(a, job["id"], 5)
    a.kill()  # SIGKILL mid-run: no status written, the lease just stops being renewed
    killed_at = time.monotonic()
    events = _stream(b, job["id"])
    msgs = [m for _, m in events]
    assert msgs[-1]["status"] == "done", msgs[-1]
    assert [m["generation"] for m in msgs[:-1]] == list(range(41))
    ref = run_ga(GAConfig(**cfg))
    assert msgs[-1]["result"]["best"] == ref.history[-1].to_json()
    final = _get(f"{b.url}/api/ga/jobs/{job['id']}")
    assert [s["generation"] for s in final["history"]] == list(range(41))  # each stored once
    assert final["history"] == [h.to_json() for h in ref.history]
    assert time.monotonic() - killed_at >= 2.0 - 0.5  # not before the lease expired
