"""Deployment defaults: trusted hosts, slow bodies, store caps, graceful shutdown, kinds."""

from __future__ import annotations

import asyncio
import json
import signal
import time
import urllib.request
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from app import worker
from app.kinds import KINDS, JobKind, get_kind, register
from app.main import create_app
from app.settings import Settings
from core.optimisation.ga.algorithm import run_ga
from core.optimisation.ga.config import GAConfig

from .conftest import Server, run_coroutine

Factory = Callable[..., TestClient]


def test_loopback_bind_refuses_a_foreign_host(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("STUDIO_ALLOWED_HOSTS")  # the real default of a loopback bind
    settings = Settings(db=f"sqlite:///{tmp_path}/h.db", executor="thread", workers=1)
    assert settings.trusted_hosts == ("localhost", "127.0.0.1", "::1")
    with TestClient(create_app(settings), base_url="http://127.0.0.1:8000") as c:
        assert c.get("/api/presets").status_code == 200
        assert c.get("/api/health", headers={"host": "localhost:8000"}).status_code == 200
        assert c.get("/", headers={"host": "[::1]:8000"}).status_code == 200
        for host in ("evil.example", "evil.example:8000", "127.0.0.1.evil.example"):
            r = c.get("/api/presets", headers={"host": host})
            assert r.status_code == 400, host
            err = r.json()["error"]
            assert err["code"] == "host_not_allowed" and "setting allowed_hosts" in err["message"]
        with (
            pytest.raises(WebSocketDisconnect) as closed,
            c.websocket_connect("/api/ga/jobs/x/stream", headers={"host": "evil.example"}) as ws,
        ):
            ws.receive_json()
        assert closed.value.code == 4400
    # a public bind (with its token) accepts any host unless allowed_hosts is set
    public = Settings(host="0.0.0.0", access_token="t" * 20)
    assert public.trusted_hosts == ("*",)
    named = Settings(host="0.0.0.0", access_token="t" * 20, allowed_hosts=["*.example.com"])
    assert named.trusted_hosts == ("*.example.com",)


def test_a_slow_body_gets_408_naming_the_setting(tmp_path: Path) -> None:
    app = create_app(
        Settings(db=f"sqlite:///{tmp_path}/b.db", executor="thread", workers=1, body_timeout_s=0.3)
    )
    sent: list[dict[str, Any]] = []

    async def go() -> None:
        calls = 0

        async def receive() -> dict[str, Any]:
            nonlocal calls
            calls += 1
            if calls == 1:
                return {"type": "http.request", "body": b'{"params"', "more_body": True}
            await asyncio.sleep(30)  # the rest never comes
            return {"type": "http.disconnect"}

        async def send(m: dict[str, Any]) -> None:
            sent.append(m)

        scope = {
            "type": "http",
            "asgi": {"version": "3.0"},
            "http_version": "1.1",
            "method": "POST",
            "scheme": "http",
            "path": "/api/models/quarter-car",
            "raw_path": b"/api/models/quarter-car",
            "query_string": b"",
            "headers": [(b"host", b"127.0.0.1:8000"), (b"content-type", b"application/json")],
            "client": ("127.0.0.1", 5000),
            "server": ("127.0.0.1", 8000),
        }
        t0 = time.monotonic()
        await asyncio.wait_for(app(scope, receive, send), 5)
        assert time.monotonic() - t0 < 2

    run_coroutine(go())
    start = next(m for m in sent if m["type"] == "http.response.start")
    body = json.loads(
        b"".join(m.get("body", b"") for m in sent if m["type"] == "http.response.body")
    )
    assert start["status"] == 408
    assert "0.3 s (setting body_timeout_s)" in body["error"]["message"]


def _wait_done(c: TestClient, job_id: str, within: float = 60) -> dict[str, Any]:
    deadline = time.monotonic() + within
    while True:
        job: dict[str, Any] = c.get(f"/api/ga/jobs/{job_id}").json()
        if job["status"] not in ("queued", "running"):
            return job
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_caps_on_designs_and_kept_jobs(client_factory: Factory) -> None:
    c = client_factory(max_designs=2, max_kept_jobs=3)
    body = {"name": "d", "controller": {"kind": "passive"}}
    assert [c.post("/api/designs", json=body).status_code for _ in range(2)] == [201, 201]
    r = c.post("/api/designs", json=body)
    assert (
        r.status_code == 409 and "limit is 2 (setting max_designs)" in r.json()["error"]["message"]
    )
    ids = []
    for seed in range(5):
        ids.append(c.post("/api/ga/jobs", json={"population": 8, "generations": 2, "seed": seed}))
        _wait_done(c, ids[-1].json()["id"])
    listed = c.get("/api/ga/jobs").json()
    # pruned after each submission to 3: the newest survive, the oldest finished ones go
    assert listed["total"] == 3
    assert [j["id"] for j in listed["items"]] == [r.json()["id"] for r in ids[:1:-1]]
    assert c.get(f"/api/ga/jobs/{ids[0].json()['id']}").status_code == 404


def test_a_registered_kind_runs_through_the_same_runner(client_factory: Factory) -> None:
    """Registering a kind is one call; its jobs carry the kind everywhere."""
    register(JobKind("ga-copy", GAConfig, worker.ga_initial, worker.ga_step))
    try:
        c = client_factory()
        runner = c.app.state.runner  # type: ignore[attr-defined]
        cfg = GAConfig(population=10, generations=3, seed=8)
        job_id = c.portal.call(lambda: runner.submit(cfg, kind="ga-copy"))  # type: ignore[union-attr]
        got = _wait_done(c, job_id)
        assert (got["kind"], got["status"]) == ("ga-copy", "done")
        assert got["history"] == [h.to_json() for h in run_ga(cfg).history]
        assert c.get("/api/ga/jobs").json()["items"][0]["kind"] == "ga-copy"
        assert (
            c.post("/api/ga/jobs", json={"population": 8, "generations": 1}).json()["kind"] == "ga"
        )
    finally:
        KINDS.pop("ga-copy")
    with pytest.raises(KeyError, match="not known to this server"):
        get_kind("ga-copy")


@pytest.mark.timeout(180)
def test_sigterm_closes_streams_1012_and_interrupts_jobs_resumably(
    server_factory: type[Server], tmp_path: Path
) -> None:
    db = f"sqlite:///{tmp_path}/g.db"
    a = server_factory(db, workers=1)
    cfg = {"population": 300, "generations": 400, "seed": 31}
    req = urllib.request.Request(
        f"{a.url}/api/ga/jobs",
        data=json.dumps(cfg).encode(),
        method="POST",
        headers={"content-type": "application/json"},
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        job = json.loads(r.read())
    with connect(f"{a.ws}/api/ga/jobs/{job['id']}/stream", open_timeout=30) as ws:
        for _ in range(4):
            assert json.loads(ws.recv(timeout=60))["type"] == "generation"
        t0 = time.monotonic()
        a.proc.send_signal(signal.SIGTERM)
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                ws.recv(timeout=30)
        assert closed.value.rcvd is not None and closed.value.rcvd.code == 1012
    # uvicorn re-raises the signal it handled once it has shut down: -15 is its clean exit;
    # "server stopped" below (not "server restart") shows the lifespan shutdown ran
    assert a.proc.wait(timeout=30) in (0, -signal.SIGTERM)
    assert time.monotonic() - t0 < 15
    b = server_factory(db, workers=1)
    with urllib.request.urlopen(f"{b.url}/api/ga/jobs/{job['id']}", timeout=30) as r:
        got = json.loads(r.read())
    assert (got["status"], got["stop_reason"]) == ("interrupted", "server stopped")
    k = len(got["history"])
    # the same run stopped after k - 1 generations has the first k summaries (the
    # generation count only decides when to stop)
    ref = [h.to_json() for h in run_ga(GAConfig(**{**cfg, "generations": k - 1})).history]
    assert k >= 4 and got["history"] == ref  # the checkpoints are intact


def test_offload_runs_a_study_on_the_service_executor(client: TestClient) -> None:
    """The lead's hook for the request path's studies: same numbers as in-process."""
    from types import SimpleNamespace

    import numpy as np

    from app.executors import offload
    from core.models.presets import PAPER_QUARTER_CAR
    from core.studies.robustness import Uncertainty, monte_carlo

    K, u = np.zeros((1, 4)), Uncertainty(n_samples=20, seed=4)
    request: Any = SimpleNamespace(app=client.app)
    got = offload(request, monte_carlo, PAPER_QUARTER_CAR, K, uncertainty=u)
    want = monte_carlo(PAPER_QUARTER_CAR, K, uncertainty=u)  # the engine, this thread
    assert got.to_json(samples=True) == want.to_json(samples=True)
