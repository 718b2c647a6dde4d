"""Every limit is a setting; lowered, it refuses with a clear 4xx (or 429, or a close code)."""

from __future__ import annotations

import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError
from starlette.websockets import WebSocketDisconnect

from app import limits, worker
from app.errors import ApiError
from app.settings import Settings
from core.models.params import MAX_HORIZON, MAX_POINTS
from core.optimisation.ga.config import MAX_GENERATIONS, MAX_POPULATION, GAConfig

Factory = Callable[..., TestClient]
LONG = {"population": 200, "generations": 1000}


def _err(r: Any, status: int, *needles: str) -> dict[str, Any]:
    assert r.status_code == status, r.text
    e: dict[str, Any] = r.json()["error"]
    assert e["status"] == status
    for n in needles:
        assert n in e["message"], f"{n!r} not in {e['message']!r}"
    return e


def test_defaults_are_safe_and_within_the_engine() -> None:
    s = Settings()
    assert s.max_population == MAX_POPULATION and s.max_generations == MAX_GENERATIONS
    assert s.max_horizon_s == MAX_HORIZON and s.max_sim_points < MAX_POINTS
    assert s.max_gene_bound == 1e4 and s.max_ga_samples == 1_000_000_000
    assert s.max_body_bytes == 1_048_576 and s.max_json_depth == 32
    assert s.max_sweep_points == 2_000 and s.max_monte_carlo_samples == 1_000
    assert s.max_subscribers_per_job == 16 and s.max_subscribers == 256
    assert s.running_jobs == s.workers and s.max_queued_jobs == 16
    # a setting lowers the engine's ceiling, it cannot raise it
    for field, value in (
        ("max_population", MAX_POPULATION + 1),
        ("max_generations", MAX_GENERATIONS + 1),
        ("max_horizon_s", MAX_HORIZON * 2),
        ("max_sim_points", MAX_POINTS + 1),
        ("max_gene_bound", 1e7),
    ):
        with pytest.raises(ValidationError, match=field):
            Settings(**{field: value})


def test_settings_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("STUDIO_MAX_POPULATION", "10")
    monkeypatch.setenv("STUDIO_MAX_BODY_BYTES", "4096")
    monkeypatch.setenv("STUDIO_CORS_ORIGINS", '["https://a.example"]')
    s = Settings()
    assert (s.max_population, s.max_body_bytes, s.cors_origins) == (10, 4096, ["https://a.example"])


def test_ga_limits(client_factory: Factory) -> None:
    c = client_factory(max_population=50, max_generations=5, max_gene_bound=100)
    _err(
        c.post("/api/ga/jobs", json={"population": 60}),
        422,
        "population: 60 is more than the limit 50 (setting max_population)",
    )
    _err(
        c.post("/api/ga/jobs", json={"population": 20, "generations": 6}),
        422,
        "generations: 6 is more than the limit 5 (setting max_generations)",
    )
    e = _err(
        c.post(
            "/api/ga/jobs",
            json={"population": 20, "generations": 5, "gene_upper": [100, 100, 150, 100, 100]},
        ),
        422,
        "gene_upper.2: 150 is more than the limit 100 (setting max_gene_bound)",
    )
    assert e["details"][0]["loc"] == ["body", "gene_upper", 2]
    assert e["code"] == "limit_exceeded"
    ok = c.post("/api/ga/jobs", json={"population": 50, "generations": 5})
    assert ok.status_code == 202
    assert c.get("/api/ga/jobs").json()["total"] == 1  # nothing was created for the refusals


def test_ga_cost_per_generation_is_bounded(client_factory: Factory) -> None:
    c = client_factory(max_ga_samples=5_000_000)
    # the half-car's default scenario has 12001 points: 500 x 12001 > 5e6
    _err(
        c.post("/api/ga/jobs", json={"vehicle": "half-car", "population": 500}),
        422,
        "500 x 12001 = 6000500",
        "limit 5000000 (setting max_ga_samples)",
    )
    _err(
        c.post("/api/ga/jobs", json={"scenario": {"duration_s": 700}}),
        422,
        "duration_s",
    )
    c2 = client_factory(max_horizon_s=10)
    _err(
        c2.post("/api/ga/jobs", json={"scenario": {"duration_s": 20, "dt_s": 0.01}}),
        422,
        "scenario.duration_s: 20 s is more than the limit 10 s (setting max_horizon_s)",
    )


@pytest.mark.timeout(180)
def test_a_generation_of_the_largest_population_needs_little_memory() -> None:
    """Memory of a generation grows with the population only (issue 16: the fused path).

    The largest population on the half-car's 60 s bump road: before the fused
    evaluation this stored 2000 x 12001 x 5 outputs (~1 GB); now only the
    candidates' states and statistics (tracemalloc: numpy's allocations).
    """
    s = Settings()
    biggest = GAConfig(vehicle="half-car", population=s.max_population)
    limits.check_ga_config(s, biggest)  # accepted
    small = Settings(max_ga_samples=biggest.population * 12001 - 1)
    with pytest.raises(ApiError, match="max_ga_samples"):
        limits.check_ga_config(small, biggest)
    tracemalloc.start()
    try:
        state, _, _ = worker.ga_initial(biggest.model_dump_json())
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(state["population"]) == s.max_population
    assert peak < 200 * 1024**2, f"{peak / 1024**2:.0f} MiB"


def test_simulation_limits(client_factory: Factory) -> None:
    c = client_factory(max_horizon_s=10, max_sim_points=2001)
    e = _err(
        c.post("/api/simulate", json={"scenario": {"duration_s": 20, "dt_s": 0.1}}),
        422,
        "scenario.duration_s: 20 s is more than the limit 10 s (setting max_horizon_s)",
    )
    assert e["details"][0]["loc"] == ["body", "scenario", "duration_s"]
    _err(
        c.post("/api/simulate", json={"scenario": {"duration_s": 5, "dt_s": 1e-3}}),
        422,
        "scenario: duration_s / dt_s gives 5001 points, more than the limit 2001",
        "max_sim_points",
    )
    assert c.post("/api/simulate", json={"scenario": {"duration_s": 2}}).status_code == 200


@pytest.mark.timeout(120)
def test_the_largest_accepted_simulation_fits_in_a_gigabyte(client: TestClient) -> None:
    """What ``max_sim_points`` protects: the half-car, every output, with a figure."""
    n = Settings().max_sim_points
    body = {
        "vehicle": "half-car",
        "scenario": {
            "duration_s": (n - 1) * 1e-3,
            "dt_s": 1e-3,
            "road": {
                "kind": "bumps",
                "height_m": 0.1,
                "wavelength_m": 7,
                "speed_m_s": 10,
                "start_m": 5,
            },
        },
        "figure": True,
    }
    tracemalloc.start()
    try:
        r = client.post("/api/simulate", json=body)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert r.status_code == 200 and len(r.json()["t"]) == n
    assert peak < 1024**3, f"{peak / 1024**2:.0f} MiB"
    body["scenario"]["duration_s"] = n * 1e-3  # one point more
    _err(client.post("/api/simulate", json=body), 422, "max_sim_points")


def test_sweep_and_monte_carlo_limits_are_ready() -> None:
    s = Settings(max_sweep_points=10, max_monte_carlo_samples=20)
    limits.check_sweep(s, 10, loc=("sweep", "values"))
    limits.check_monte_carlo(s, 20, loc=("samples",))
    with pytest.raises(ApiError) as exc:
        limits.check_sweep(s, 11, loc=("sweep", "values"))
    assert exc.value.status == 422
    assert exc.value.message == (
        "sweep.values: 11 sweep points is more than the limit 10 (setting max_sweep_points)"
    )
    with pytest.raises(ApiError, match="21 Monte Carlo samples .* limit 20 .*max_monte_carlo"):
        limits.check_monte_carlo(s, 21, loc=("samples",))


def test_body_limits_are_settings(client_factory: Factory) -> None:
    c = client_factory(max_body_bytes=2048, max_json_depth=4)
    body = {"name": "x", "controller": {"kind": "passive"}, "provenance": {"s": "y" * 3000}}
    _err(c.post("/api/designs", json=body), 413, "limit 2048 bytes (setting max_body_bytes)")
    deep = {
        "name": "x",
        "controller": {"kind": "passive"},
        "provenance": {"a": {"b": {"c": {"d": 1}}}},
    }
    _err(c.post("/api/designs", json=deep), 400, "5 levels deep, more than the limit 4")
    assert (
        c.post("/api/designs", json={"name": "x", "controller": {"kind": "passive"}}).status_code
        == 201
    )


def _stream_until_terminal(c: TestClient, job_id: str) -> dict[str, Any]:
    with c.websocket_connect(f"/api/ga/jobs/{job_id}/stream") as ws:
        while True:
            m: dict[str, Any] = ws.receive_json()
            if m["type"] == "terminal":
                return m


@pytest.mark.timeout(120)
def test_running_and_queued_jobs(client_factory: Factory) -> None:
    c = client_factory(workers=2, max_running_jobs=1, max_queued_jobs=1)
    a = c.post("/api/ga/jobs", json=LONG).json()
    deadline = time.monotonic() + 60
    while c.get(f"/api/ga/jobs/{a['id']}").json()["status"] != "running":
        assert time.monotonic() < deadline
        time.sleep(0.02)
    b = c.post("/api/ga/jobs", json=LONG).json()
    time.sleep(0.3)  # two workers, but only one job may compute: b waits
    assert c.get(f"/api/ga/jobs/{b['id']}").json()["status"] == "queued"
    assert c.get("/api/health").json()["jobs_queued"] == 1
    r = c.post("/api/ga/jobs", json=LONG)
    _err(r, 429, "queue is full (1 waiting jobs)")
    assert int(r.headers["Retry-After"]) >= 1
    for j in (b, a):
        c.post(f"/api/ga/jobs/{j['id']}/cancel")
        assert _stream_until_terminal(c, j["id"])["status"] == "cancelled"


@pytest.mark.timeout(120)
def test_job_wall_time_is_capped(client_factory: Factory) -> None:
    c = client_factory(max_job_seconds=0.5)
    job = c.post("/api/ga/jobs", json=LONG).json()
    term = _stream_until_terminal(c, job["id"])
    assert term["status"] == "done" and term["stop_reason"] == "max_job_seconds"
    assert term["result"]["best"]["generation"] < 1000


def _refused(c: TestClient, url: str) -> WebSocketDisconnect:
    with pytest.raises(WebSocketDisconnect) as exc, c.websocket_connect(url) as ws:
        ws.receive_json()
    return exc.value


@pytest.mark.timeout(120)
def test_websocket_subscribers_per_job_and_in_all(client_factory: Factory) -> None:
    c = client_factory(max_subscribers_per_job=2, max_subscribers=3)
    a = c.post("/api/ga/jobs", json=LONG).json()
    b = c.post("/api/ga/jobs", json=LONG).json()
    url_a, url_b = (f"/api/ga/jobs/{j['id']}/stream" for j in (a, b))
    with c.websocket_connect(url_a) as w1, c.websocket_connect(url_a) as w2:
        for w in (w1, w2):
            assert w.receive_json()["type"] == "generation"
        exc = _refused(c, url_a)
        assert exc.code == 1013 and "max_subscribers_per_job" in exc.reason
        with c.websocket_connect(url_b) as w3:
            assert w3.receive_json()["type"] == "generation"
            assert c.get("/api/health").json()["subscribers"] == 3
            exc = _refused(c, url_b)
            assert exc.code == 1013 and "max_subscribers" in exc.reason
    deadline = time.monotonic() + 30
    while c.get("/api/health").json()["subscribers"]:
        assert time.monotonic() < deadline, "subscribers were not released"
        time.sleep(0.02)
    with c.websocket_connect(url_a) as w:  # room again
        assert w.receive_json()["type"] == "generation"
    for j in (a, b):
        c.post(f"/api/ga/jobs/{j['id']}/cancel")


def test_monte_carlo_over_the_service_limit_names_the_field(client_factory: Factory) -> None:
    # issue 14: the limit check, not pydantic, refuses it (50 is within the engine's own bound)
    c = client_factory(max_monte_carlo_samples=20)
    e = _err(
        c.post("/api/analysis/montecarlo", json={"uncertainty": {"n_samples": 50}}),
        422,
        "limit 20 (setting max_monte_carlo_samples)",
    )
    assert e["details"][0]["loc"] == ["body", "uncertainty", "n_samples"]
    assert e["code"] == "limit_exceeded"
    ok = c.post("/api/analysis/montecarlo", json={"uncertainty": {"n_samples": 20}})
    assert ok.status_code == 200, ok.text
