"""Multi-objective runs (job kind nsga2) through the service: submit, stream, recompute, resume.

References: ``POST /api/simulate`` with a front point's gain on the run's scenario
(the service's single-simulation path: the objectives must match to 1e-9
relative), :func:`core.optimisation.pareto.run.run_pareto` in this process (the same seed gives the
same summaries bit for bit), Pareto dominance by definition, and a real server
killed with SIGKILL (tests/app/conftest.py ``Server``).
"""

from __future__ import annotations

import itertools
import json
import time
import urllib.request
from typing import Any

import pytest
from fastapi.testclient import TestClient
from websockets.sync.client import connect

from core.optimisation.pareto.config import ParetoConfig
from core.optimisation.pareto.run import run_pareto

from .conftest import Server

SMALL = {"population": 16, "generations": 5, "seed": 2}


def _stream(client: TestClient, job_id: str, since: int = 0) -> list[dict[str, Any]]:
    out = []
    with client.websocket_connect(f"/api/ga/jobs/{job_id}/stream?since={since}") as ws:
        while True:
            m = ws.receive_json()
            out.append(m)
            if m["type"] == "terminal":
                return out


def _dominates(a: list[float], b: list[float]) -> bool:
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(
        x < y for x, y in zip(a, b, strict=True)
    )


def _canon(x: Any) -> str:
    return json.dumps(x, sort_keys=True)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """One small run (three objectives), finished, with its client."""
    from app.main import create_app
    from app.settings import Settings

    db = tmp_path_factory.mktemp("pareto") / "studio.db"
    app = create_app(Settings(db=f"sqlite:///{db}", executor="thread", workers=2))
    cfg = {**SMALL, "objectives": ["comfort", "road_holding", "travel"]}
    with TestClient(app) as c:
        r = c.post("/api/pareto/jobs", json=cfg)
        assert r.status_code == 202, r.text
        job = r.json()
        events = _stream(c, job["id"])
        yield c, job, cfg, events


@pytest.mark.timeout(120)
def test_a_run_streams_every_generation_and_ends_with_the_front(finished: Any) -> None:
    c, job, cfg, events = finished
    assert job["kind"] == "nsga2" and job["generations_total"] == 5
    gens = [e["generation"] for e in events if e["type"] == "generation"]
    assert gens == list(range(6))
    term = events[-1]
    assert term["status"] == "done" and term["stop_reason"] == "generations"
    last = events[-2]["summary"]
    assert term["result"]["best"] == last  # the terminal message carries the final front
    p = last["front"][0]
    assert set(p) >= {"index", "eval_id", "genes", "gain", "objectives", "metrics", "feasibility"}
    assert set(p["feasibility"]) == {"ok", "issues"} and len(p["gain"]) == 4
    detail = c.get(f"/api/ga/jobs/{job['id']}").json()
    assert detail["kind"] == "nsga2" and [h["generation"] for h in detail["history"]] == gens
    assert c.get("/api/ga/jobs").json()["items"][0]["kind"] == "nsga2"
    # the same seed in this process: the same summaries, bit for bit
    ref = run_pareto(ParetoConfig(**cfg))
    assert _canon(detail["history"]) == _canon(ref.history)


@pytest.mark.timeout(120)
def test_every_stored_front_is_non_dominated_and_the_hypervolume_never_drops(
    finished: Any,
) -> None:
    c, job, _, _ = finished
    history = c.get(f"/api/ga/jobs/{job['id']}").json()["history"]
    hv = [h["hypervolume"] for h in history]
    assert all(b >= a for a, b in itertools.pairwise(hv)) and hv[-1] > 0
    for h in history:
        F = [p["objectives"] for p in h["front"]]
        assert F
        for i, a in enumerate(F):
            assert not any(_dominates(b, a) for j, b in enumerate(F) if j != i)


@pytest.mark.timeout(180)
def test_front_objectives_recomputed_through_simulate_match(finished: Any) -> None:
    """POST /api/simulate with each final point's gain on the run's scenario: within 1e-9."""
    c, job, _cfg, events = finished
    config = c.get(f"/api/ga/jobs/{job['id']}").json()["config"]
    keys = [o["key"] for o in events[-2]["summary"]["objectives"]]
    checked = 0
    for gen in (0, 5):
        summ = next(e["summary"] for e in events if e.get("generation") == gen)
        for p in summ["front"]:
            body = {
                "vehicle": config["vehicle"],
                "controller": {"kind": "gain", "K": p["gain"]},
                "scenario": config["scenario"],
                "outputs": [],
            }
            r = c.post("/api/simulate", json=body)
            assert r.status_code == 200, r.text
            m = r.json()["metrics"]
            for k, v in zip(keys, p["objectives"], strict=True):
                assert abs(v - m[k]) <= 1e-9 * abs(m[k]), (gen, p["index"], k, v, m[k])
            checked += 1
    assert checked >= 10


@pytest.mark.timeout(120)
def test_evaluate_puts_references_and_saved_designs_on_the_same_axes(finished: Any) -> None:
    c, job, cfg, events = finished
    point = events[-2]["summary"]["front"][0]
    saved = c.post(
        "/api/designs",
        json={
            "name": "front point",
            "controller": {"kind": "gain", "K": point["gain"]},
            "provenance": {
                "source": "nsga2",
                "job_id": job["id"],
                "generation": 5,
                "index": point["index"],
            },
        },
    )
    assert saved.status_code == 201, saved.text
    d = saved.json()
    assert d["provenance"]["job_id"] == job["id"] and d["provenance"]["index"] == point["index"]
    problem = {"objectives": cfg["objectives"]}
    r = c.post(
        "/api/pareto/evaluate",
        json={
            "problem": problem,
            "references": True,
            "controllers": {"saved": {"kind": "design", "design_id": d["id"]}},
        },
    )
    assert r.status_code == 200, r.text
    out = r.json()
    assert [o["name"] for o in out["objectives"]] == cfg["objectives"]
    assert list(out["designs"]) == ["passive", "fsfb", "lqr", "saved"]
    got = out["designs"]["saved"]
    for a, b in zip(got["objectives"], point["objectives"], strict=True):
        assert abs(a - b) <= 1e-9 * abs(b)
    assert got["provenance"]["design_id"] == d["id"] and got["provenance"]["index"] == 0
    assert out["designs"]["passive"]["constraints"]["force"] == -1.0
    assert out["grid"] == {"duration_s": 15.0, "dt_s": 0.005}
    # the scenario as /api/simulate takes it
    sim = c.post(
        "/api/simulate", json={"controller": {"kind": "passive"}, "scenario": out["scenario"]}
    )
    assert sim.status_code == 200
    k0 = out["objectives"][0]["key"]
    assert abs(sim.json()["metrics"][k0] - out["designs"]["passive"]["objectives"][0]) <= 1e-12


@pytest.mark.timeout(60)
def test_an_nsga2_job_is_no_ga_controller(finished: Any) -> None:
    c, job, _, _ = finished
    r = c.post("/api/simulate", json={"controller": {"kind": "job", "job_id": job["id"]}})
    assert r.status_code == 409  # a valid request; the stored job does not fit it
    assert "not a GA" in r.json()["error"]["message"]


@pytest.mark.timeout(60)
def test_evaluate_errors_name_the_field(client: TestClient) -> None:
    r = client.post("/api/pareto/evaluate", json={"controllers": {"k": {"kind": "gain", "K": [1]}}})
    assert r.status_code == 422
    assert r.json()["error"]["details"][0]["loc"][:3] == ["body", "controllers", "k"]
    r = client.post(
        "/api/pareto/evaluate",
        json={"controllers": {"d": {"kind": "design", "design_id": "nope"}}},
    )
    assert r.status_code == 404


@pytest.mark.timeout(60)
@pytest.mark.parametrize(
    ("body", "field", "setting"),
    [
        ({"population": 41}, "population", "max_population"),
        ({"population": 20, "generations": 4}, "generations", "max_generations"),
        (
            {"population": 20, "generations": 2, "variables": {"upper": [1e5, 1, 1, 1, 1]}},
            "variables.upper.0",
            "max_gene_bound",
        ),
        (
            {"population": 40, "generations": 2, "scenario": {"dt_s": 1e-3}},
            "population",
            "max_ga_samples",
        ),
        (
            {"population": 20, "generations": 2, "scenario": {"duration_s": 500.0}},
            "scenario",
            "max_sim_points",
        ),
    ],
)
def test_limits_are_refused_naming_the_field_and_the_setting(
    client_factory: Any, body: dict[str, Any], field: str, setting: str
) -> None:
    c = client_factory(
        max_population=40, max_generations=3, max_ga_samples=200_000, max_sim_points=20_001
    )
    r = c.post("/api/pareto/jobs", json=body)
    assert r.status_code == 422, r.text
    e = r.json()["error"]
    assert e["message"].startswith(field) and setting in e["message"], e["message"]
    assert e["details"][0]["loc"][0] == "body"


@pytest.mark.timeout(60)
def test_bad_config_is_422_and_the_schema_publishes_the_limits(client_factory: Any) -> None:
    c = client_factory(max_population=40)
    r = c.post("/api/pareto/jobs", json={"objectives": ["comfort", "comfort"]})
    assert r.status_code == 422 and "repeats" in r.json()["error"]["message"]
    r = c.post("/api/pareto/jobs", json={"objectives": ["comfort"], "population": 10})
    assert r.status_code == 422 and "objectives" in r.json()["error"]["message"]
    schema = c.get("/openapi.json").json()
    pop = schema["components"]["schemas"]["ParetoConfig"]["properties"]["population"]
    assert pop["maximum"] == 40
    assert "/api/pareto/jobs" in schema["paths"] and "/api/pareto/evaluate" in schema["paths"]


@pytest.mark.timeout(120)
def test_cancel_and_resume_go_through_the_job_routes(client: TestClient) -> None:
    job = client.post("/api/pareto/jobs", json={**SMALL, "generations": 200}).json()
    with client.websocket_connect(f"/api/ga/jobs/{job['id']}/stream") as ws:
        first = ws.receive_json()
        assert first["type"] == "generation"
        assert client.post(f"/api/ga/jobs/{job['id']}/cancel").status_code == 202
        while (m := ws.receive_json())["type"] != "terminal":
            pass
    assert m["status"] == "cancelled" and m["result"]["best"]["front"]
    r = client.post(f"/api/ga/jobs/{job['id']}/resume")
    assert r.status_code == 409  # only an interrupted job resumes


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


def _server_stream(server: Server, job_id: str, since: int) -> list[dict[str, Any]]:
    events = []
    with connect(f"{server.ws}/api/ga/jobs/{job_id}/stream?since={since}", open_timeout=30) as ws:
        while True:
            m = json.loads(ws.recv(timeout=120))
            events.append(m)
            if m["type"] == "terminal":
                return events


def _worker_history(cfg: dict[str, Any]) -> list[dict[str, Any]]:
    """The uninterrupted run through the worker functions, on the server's kind of pool.

    Spawned processes with one BLAS thread, as the server's: the ISO 8608 road
    synthesis is a BLAS product whose last bits depend on the thread count, so
    a run in this process may differ from the server's in the last digit.
    """
    from app import worker
    from app.executors import make_executor

    pool = make_executor("process", 1)
    try:
        cj = ParetoConfig(**cfg).model_dump_json()
        state, summ, stop = pool.submit(worker.nsga2_initial, cj).result()
        out = [summ]
        while stop is None:
            state, summ, stop = pool.submit(worker.nsga2_step, cj, state).result()
            out.append(summ)
    finally:
        pool.shutdown()
    return out


@pytest.mark.timeout(400)
def test_sigkill_then_resume_gives_the_uninterrupted_front(server_factory: type[Server]) -> None:
    cfg = {"population": 200, "generations": 30, "seed": 5}
    a = server_factory()
    job = _post(f"{a.url}/api/pareto/jobs", cfg)
    deadline = time.monotonic() + 180
    while _get(f"{a.url}/api/ga/jobs/{job['id']}")["generations_done"] < 3:
        assert time.monotonic() < deadline, "the run did not progress"
        time.sleep(0.05)
    a.kill()  # SIGKILL, mid-run
    b = server_factory()
    after = _get(f"{b.url}/api/ga/jobs/{job['id']}")
    assert after["status"] == "interrupted" and after["kind"] == "nsga2"
    k = len(after["history"])
    assert 3 <= k < 31, k
    ref = _worker_history(cfg)
    # every stored generation is intact: equal to the uninterrupted run's
    assert _canon(after["history"]) == _canon(ref[:k])
    assert _post(f"{b.url}/api/ga/jobs/{job['id']}/resume")["status"] in ("queued", "running")
    events = _server_stream(b, job["id"], since=k)
    assert [e["generation"] for e in events if e["type"] == "generation"] == list(range(k, 31))
    assert events[-1]["status"] == "done"
    assert _canon(events[-1]["result"]["best"]["front"]) == _canon(ref[-1]["front"])
    assert _canon(events[-1]["result"]["best"]) == _canon(ref[-1])
