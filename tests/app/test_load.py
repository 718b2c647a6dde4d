"""Load: 20 concurrent clients against a real server, for a bounded time.

The mix (bench.load: simulations, designs, GA jobs streamed over WebSockets)
runs for ``LOAD_SECONDS`` against ``suspension-studio serve`` with 2 GA
workers and a queue of 2. No 5xx, no transport error, every accepted job
streamed with each generation exactly once and equal to its stored history,
the queue refusing beyond its bound with 429, and the server's RSS (from
/proc) bounded. Speed is not asserted here: ``python -m bench.load`` measures it.
"""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request
from typing import Any

import pytest

from bench.load import RssSampler, rss_mib, run_mix

from .conftest import Server

LOAD_SECONDS = 20
CLIENTS = 20
MAX_QUEUED = 2
WORKERS = 2
RSS_LIMIT_MIB = 1024


def _call(method: str, url: str, body: Any = None) -> tuple[int, dict[str, str], Any]:
    data = None if body is None else json.dumps(body).encode()
    req = urllib.request.Request(
        url, data=data, method=method, headers={"content-type": "application/json"}
    )
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, _lower(r.headers), json.loads(r.read() or b"null")
    except urllib.error.HTTPError as exc:
        return exc.code, _lower(exc.headers), json.loads(exc.read() or b"null")


def _lower(headers: Any) -> dict[str, str]:
    return {k.lower(): v for k, v in headers.items()}


@pytest.mark.long  # make test-long (CI)
@pytest.mark.timeout(300)
def test_twenty_clients_lose_nothing_and_stay_bounded(
    server_factory: type[Server], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("STUDIO_MAX_QUEUED_JOBS", str(MAX_QUEUED))
    srv = server_factory(workers=WORKERS)
    time.sleep(2.0)  # the workers warm up
    rss_start = rss_mib(srv.proc.pid)

    # the queue bound: long jobs until the server refuses one
    burst, refused = [], None
    for i in range(WORKERS + MAX_QUEUED + 3):
        st, headers, body = _call(
            "POST", f"{srv.url}/api/ga/jobs", {"generations": 1000, "seed": i}
        )
        if st == 429:
            refused = (headers, body)
            break
        assert st == 202, body
        burst.append(body["id"])
    assert refused is not None and len(burst) <= WORKERS + MAX_QUEUED
    headers, body = refused
    assert int(headers["retry-after"]) >= 1
    assert body["error"]["status"] == 429 and "queue is full" in body["error"]["message"]
    assert _call("GET", f"{srv.url}/api/health")[2]["jobs_queued"] == MAX_QUEUED
    for job_id in burst:
        _call("POST", f"{srv.url}/api/ga/jobs/{job_id}/cancel", {})
    deadline = time.monotonic() + 60
    while any(
        _call("GET", f"{srv.url}/api/ga/jobs/{j}")[2]["status"] != "cancelled" for j in burst
    ):
        assert time.monotonic() < deadline, "the burst jobs did not stop"
        time.sleep(0.1)

    # the mix
    sampler = RssSampler(srv.proc.pid, every=0.25)
    res = run_mix(srv.port, clients=CLIENTS, seconds=LOAD_SECONDS)
    samples = sampler.stop()

    assert res.errors == [], res.errors[:10]
    assert all(s < 500 for s in res.statuses), res.statuses
    assert set(res.statuses) <= {200, 201, 202, 204, 429}, res.statuses
    assert res.requests > 100 and set(res.latencies) == {"simulate", "place", "lqr", "design", "ga"}
    # every accepted job was streamed whole (0..10, once each, same as stored) and checked
    assert res.jobs_accepted >= 1 and res.jobs_checked == res.jobs_accepted
    assert res.generations_streamed == res.jobs_accepted * 11
    assert all(r >= 1 for r in res.retry_after)
    # no job lost or duplicated in the store
    _, _, page = _call("GET", f"{srv.url}/api/ga/jobs?limit=200")
    assert page["total"] == len(burst) + res.jobs_accepted
    done = [j for j in page["items"] if j["id"] not in burst]
    assert all(j["status"] == "done" and j["generations_done"] == 10 for j in done)
    # memory: bounded, and back to idle when the load is gone
    assert samples and max(samples) < RSS_LIMIT_MIB, (rss_start, max(samples))
    assert max(samples) - rss_start < RSS_LIMIT_MIB / 2, (rss_start, max(samples))
    health = _call("GET", f"{srv.url}/api/health")[2]
    assert health["status"] == "ok" and health["jobs_queued"] == 0
    deadline = time.monotonic() + 30
    while _call("GET", f"{srv.url}/api/health")[2]["subscribers"]:
        assert time.monotonic() < deadline, "streams were not released"
        time.sleep(0.1)
    output = srv.output()  # the server logs to a file (conftest.Server)
    assert "Traceback" not in output, output[-4000:]
