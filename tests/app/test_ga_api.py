"""GA jobs and their WebSocket stream through TestClient."""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from core.optimisation.ga.algorithm import run_ga
from core.optimisation.ga.config import GAConfig

SMALL = {"population": 20, "generations": 8, "seed": 4}


def _stream(client: TestClient, job_id: str, since: int = 0) -> list[dict[str, Any]]:
    out = []
    with client.websocket_connect(f"/api/ga/jobs/{job_id}/stream?since={since}") as ws:
        while True:
            m = ws.receive_json()
            out.append(m)
            if m["type"] == "terminal":
                return out


@pytest.mark.timeout(60)
def test_job_runs_streams_and_matches_the_engine(client: TestClient) -> None:
    r = client.post("/api/ga/jobs", json=SMALL)
    assert r.status_code == 202
    job = r.json()
    assert job["status"] in ("queued", "running") and job["urls"]["stream"].endswith("/stream")
    events = _stream(client, job["id"])
    gens = [e["generation"] for e in events if e["type"] == "generation"]
    assert gens == list(range(9))  # ordered, each once
    term = events[-1]
    assert term["status"] == "done" and term["stop_reason"] == "generations"
    ref = run_ga(GAConfig(**SMALL))
    assert term["result"]["best"]["best_genes"] == ref.best.best_genes
    full = client.get(f"/api/ga/jobs/{job['id']}").json()
    assert full["status"] == "done" and len(full["history"]) == 9
    assert full["config"]["population"] == 20
    # replay from the store after the end: since=5 gives 5..8 then the terminal message
    tail = _stream(client, job["id"], since=5)
    assert [e.get("generation") for e in tail[:-1]] == [5, 6, 7, 8] and tail[-1][
        "type"
    ] == "terminal"
    listed = client.get("/api/ga/jobs?limit=10").json()
    assert listed["total"] == 1 and listed["items"][0]["id"] == job["id"]


@pytest.mark.timeout(60)
def test_empty_body_runs_the_papers_ga(client: TestClient) -> None:
    r = client.post("/api/ga/jobs")
    assert r.status_code == 202
    events = _stream(client, r.json()["id"])
    assert events[-1]["status"] == "done"
    assert len([e for e in events if e["type"] == "generation"]) == 31


@pytest.mark.timeout(60)
def test_two_subscribers_see_the_same_events(client: TestClient) -> None:
    job = client.post("/api/ga/jobs", json={**SMALL, "generations": 20}).json()
    with (
        client.websocket_connect(f"/api/ga/jobs/{job['id']}/stream") as a,
        client.websocket_connect(f"/api/ga/jobs/{job['id']}/stream") as b,
    ):
        seen: list[list[Any]] = [[], []]
        for i, ws in enumerate((a, b)):
            while True:
                m = ws.receive_json()
                seen[i].append(m.get("generation", m["type"]))
                if m["type"] == "terminal":
                    break
    assert seen[0] == seen[1] == [*range(21), "terminal"]


@pytest.mark.timeout(60)
def test_cancel_ends_the_stream_with_a_terminal_message(client: TestClient) -> None:
    job = client.post(
        "/api/ga/jobs", json={"population": 200, "generations": 1000, "seed": 1}
    ).json()
    with client.websocket_connect(f"/api/ga/jobs/{job['id']}/stream") as ws:
        first = ws.receive_json()
        assert first["type"] == "generation"
        assert client.post(f"/api/ga/jobs/{job['id']}/cancel").status_code == 202
        while True:
            m = ws.receive_json()
            if m["type"] == "terminal":
                break
    assert m["status"] == "cancelled" and m["result"]["best"]["generation"] < 1000
    assert client.get(f"/api/ga/jobs/{job['id']}").json()["status"] == "cancelled"
    e = client.post(f"/api/ga/jobs/{job['id']}/cancel")
    assert e.status_code == 409 and "nothing to cancel" in e.json()["error"]["message"]
    e = client.post(f"/api/ga/jobs/{job['id']}/resume")
    assert e.status_code == 409 and "only an interrupted job" in e.json()["error"]["message"]


def test_unknown_job(client: TestClient) -> None:
    for method, url in (
        ("get", "/api/ga/jobs/nope"),
        ("post", "/api/ga/jobs/nope/cancel"),
        ("post", "/api/ga/jobs/nope/resume"),
    ):
        r = getattr(client, method)(url)
        assert r.status_code == 404 and "no GA job nope" in r.json()["error"]["message"]
    with (
        pytest.raises(WebSocketDisconnect) as exc,
        client.websocket_connect("/api/ga/jobs/nope/stream") as ws,
    ):
        ws.receive_json()
    assert exc.value.code == 4404 and "unknown job" in exc.value.reason


def test_malformed_since_closes_with_a_reason(client: TestClient) -> None:
    job = client.post("/api/ga/jobs", json=SMALL).json()
    for bad in ("-1", "abc", "1e3"):
        with (
            pytest.raises(WebSocketDisconnect) as exc,
            client.websocket_connect(f"/api/ga/jobs/{job['id']}/stream?since={bad}") as ws,
        ):
            ws.receive_json()
        assert exc.value.code == 1008 and "since" in exc.value.reason
    _stream(client, job["id"])


def test_bad_config_is_refused(client: TestClient) -> None:
    r = client.post("/api/ga/jobs", json={"population": 10**7})
    assert r.status_code == 422 and "population" in r.json()["error"]["message"]
    r = client.post("/api/ga/jobs", json={"elite_fraction": 1.5})
    assert r.status_code == 422 and "elite_fraction" in r.json()["error"]["message"]


@pytest.mark.timeout(60)
def test_queue_bound_gives_429(tmp_path: Any) -> None:
    from app.main import create_app
    from app.settings import Settings

    app = create_app(
        Settings(db=f"sqlite:///{tmp_path}/q.db", executor="thread", workers=1, max_queued_jobs=1)
    )
    with TestClient(app) as c:
        long = {"population": 200, "generations": 1000}
        a = c.post("/api/ga/jobs", json=long).json()  # takes the only slot
        b = c.post("/api/ga/jobs", json=long).json()  # waits
        r = c.post("/api/ga/jobs", json=long)
        assert r.status_code == 429 and int(r.headers["Retry-After"]) >= 1
        assert "queue is full" in r.json()["error"]["message"]
        # cancelling the queued job frees the queue at once
        assert c.post(f"/api/ga/jobs/{b['id']}/cancel").status_code == 202
        assert _stream(c, b["id"])[-1]["status"] == "cancelled"
        c.post(f"/api/ga/jobs/{a['id']}/cancel")
        assert _stream(c, a["id"])[-1]["status"] == "cancelled"
