"""Faults: a worker killed mid-generation, a database that refuses writes, bad WebSocket clients.

What is simulated, and how:

- a worker process killed: ``os.kill(pid, SIGKILL)`` of the real spawn-context
  pool's processes (found in /proc as children of this process);
- a worker that dies twice in the same generation: an executor whose
  ``submit`` raises ``BrokenProcessPool``, as a broken pool does;
- a read-only database: SQLite's ``PRAGMA query_only`` on every connection
  checked out of the pool (SQLite then answers "attempt to write a readonly
  database", SQLITE_READONLY, as for a read-only file; root ignores file
  permissions, so chmod cannot simulate it here);
- a full disk: ``PRAGMA max_page_count`` set to the file's current size
  ("database or disk is full", SQLITE_FULL, as on a full file system);
- a locked database: another connection holding ``BEGIN EXCLUSIVE``;
- a failure between the two halves of a transaction: a trigger that aborts
  the checkpoint insert after the generation insert ran;
- a slow consumer: a WebSocket client (raw ASGI, in the app's event loop)
  whose sends never complete, as when its TCP window is full;
- a vanished client: a real socket closed with a TCP reset, no close frame.
"""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import sqlite3
import struct
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from sqlalchemy import event

from app import worker
from app.main import create_app
from app.settings import Settings
from app.store import Store
from core.optimisation.ga.algorithm import run_ga
from core.optimisation.ga.config import GAConfig

from .conftest import Server

Factory = Callable[..., TestClient]


def _wait(cond: Callable[[], bool], what: str, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def _stream(c: TestClient, job_id: str, since: int = 0) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    with c.websocket_connect(f"/api/ga/jobs/{job_id}/stream?since={since}") as ws:
        while True:
            m: dict[str, Any] = ws.receive_json()
            out.append(m)
            if m["type"] == "terminal":
                return out


def _history(c: TestClient, job_id: str) -> list[dict[str, Any]]:
    h: list[dict[str, Any]] = c.get(f"/api/ga/jobs/{job_id}").json()["history"]
    return h


def _reference(cfg: dict[str, Any]) -> list[dict[str, Any]]:
    return [h.to_json() for h in run_ga(GAConfig(**cfg)).history]


def _err(r: Any, status: int, *needles: str) -> dict[str, Any]:
    assert r.status_code == status, r.text
    e: dict[str, Any] = r.json()["error"]
    assert e["status"] == status and e["message"] and isinstance(e["details"], list)
    for n in needles:
        assert n in e["message"], f"{n!r} not in {e['message']!r}"
    return e


# worker processes ---------------------------------------------------------------
def _pool_workers() -> list[int]:
    """Pids of this process's spawn-context children (pool workers), from /proc."""
    me, out = os.getpid(), []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
            cmd = (d / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == me and b"spawn_main" in cmd:
            out.append(int(d.name))
    return out


@pytest.mark.timeout(240)
def test_a_killed_worker_costs_one_retry_and_loses_nothing(tmp_path: Path) -> None:
    """Policy: the generation a dead worker took is run once more on a fresh pool."""
    cfgs = [{"population": 300, "generations": 25, "seed": s} for s in (11, 12)]
    app = create_app(Settings(db=f"sqlite:///{tmp_path}/k.db", executor="process", workers=2))
    with TestClient(app) as c:
        jobs = [c.post("/api/ga/jobs", json=cfg).json() for cfg in cfgs]
        _wait(
            lambda: all(
                c.get(f"/api/ga/jobs/{j['id']}").json()["generations_done"] >= 3 for j in jobs
            ),
            "three generations of both jobs",
            120,
        )
        victims = _pool_workers()
        assert victims, "no pool worker found"
        for pid in victims:
            os.kill(pid, signal.SIGKILL)  # mid-generation: both jobs are computing
        ends = [_stream(c, j["id"])[-1] for j in jobs]
        assert [e["status"] for e in ends] == ["done", "done"], ends
        assert app.state.runner.pool_restarts >= 1
        assert not set(victims) & set(_pool_workers())  # a fresh pool took over
        for job, cfg in zip(jobs, cfgs, strict=True):
            # every generation stored once, in order, equal to an undisturbed run's
            assert _history(c, job["id"]) == _reference(cfg)
        assert c.get("/api/health").json()["status"] == "ok"
        assert c.post("/api/simulate", json={"outputs": ["body_position"]}).status_code == 200


class _DyingPool(ThreadPoolExecutor):
    """A pool whose workers "die" on the ``ga_step`` calls numbered in ``deaths``."""

    calls = 0
    deaths: frozenset[int] = frozenset()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        if fn is worker.ga_step:
            type(self).calls += 1
            if type(self).calls in self.deaths:
                raise BrokenProcessPool("a child process terminated abruptly (simulated)")
        return super().submit(fn, *args, **kwargs)


@pytest.mark.timeout(120)
def test_a_worker_that_dies_twice_fails_the_job_and_nothing_else(tmp_path: Path) -> None:
    class Pool(_DyingPool):
        deaths = frozenset({4, 5})  # the 4th step dies, and so does its retry

    app = create_app(
        Settings(db=f"sqlite:///{tmp_path}/d.db", executor="thread", workers=1),
        executor_factory=lambda: Pool(max_workers=1),
    )
    cfg = {"population": 20, "generations": 8, "seed": 4}
    with TestClient(app) as c:
        job = c.post("/api/ga/jobs", json=cfg).json()
        term = _stream(c, job["id"])[-1]
        assert term["status"] == "failed"
        assert term["error"] == "a worker process died twice during the same generation"
        stored = _history(c, job["id"])
        assert stored == _reference(cfg)[:4]  # generations 0..3, intact; 4 was never stored
        assert term["result"]["best"] == stored[-1]
        # the server goes on: the next job runs to the end on the rebuilt pool
        again = c.post("/api/ga/jobs", json=cfg).json()
        assert _stream(c, again["id"])[-1]["status"] == "done"
        assert _history(c, again["id"]) == _reference(cfg)


@pytest.mark.timeout(120)
def test_a_worker_that_dies_once_is_retried_transparently(tmp_path: Path) -> None:
    class Pool(_DyingPool):
        deaths = frozenset({3})

    app = create_app(
        Settings(db=f"sqlite:///{tmp_path}/o.db", executor="thread", workers=1),
        executor_factory=lambda: Pool(max_workers=1),
    )
    cfg = {"population": 20, "generations": 8, "seed": 5}
    with TestClient(app) as c:
        job = c.post("/api/ga/jobs", json=cfg).json()
        events = _stream(c, job["id"])
        assert events[-1]["status"] == "done"
        assert [e["generation"] for e in events[:-1]] == list(range(9))
        assert _history(c, job["id"]) == _reference(cfg)
        assert app.state.runner.pool_restarts == 1


# the database ---------------------------------------------------------------------
@contextmanager
def _sqlite_faults(store: Store) -> Iterator[dict[str, Any]]:
    """Flags applied by PRAGMAs to every connection the store checks out."""
    flags: dict[str, Any] = {"read_only": False, "max_pages": None}

    def on_checkout(dbapi_conn: Any, _rec: Any, _proxy: Any) -> None:
        cur = dbapi_conn.cursor()
        cur.execute(f"PRAGMA query_only={'ON' if flags['read_only'] else 'OFF'}")
        if flags["max_pages"] is not None:
            cur.execute(f"PRAGMA max_page_count={int(flags['max_pages'])}")
        else:
            cur.execute("PRAGMA max_page_count=1073741823")
        cur.close()

    event.listen(store.engine, "checkout", on_checkout)
    try:
        yield flags
    finally:
        event.remove(store.engine, "checkout", on_checkout)
        store.engine.dispose()  # the PRAGMAs stay on pooled connections: start afresh


def _page_count(path: Path) -> int:
    with sqlite3.connect(path) as con:
        n: int = con.execute("PRAGMA page_count").fetchone()[0]
    return n


def _row(store: Store, job_id: str) -> dict[str, Any]:
    job = store.get_job(job_id)
    assert job is not None
    return job


def _assert_no_half_records(store: Store, job_id: str) -> int:
    """Generations 0..k stored, the checkpoint at k: the two halves always agree."""
    gens = [g["generation"] for g in store.generations_since(job_id, 0)]
    assert gens == list(range(len(gens)))
    ck = store.checkpoint(job_id)
    assert ck is not None and ck["generation"] == gens[-1]
    assert _row(store, job_id)["generations_done"] == gens[-1]
    return len(gens)


@pytest.mark.timeout(180)
def test_read_only_database_503_interrupts_and_resumes(client_factory: Factory) -> None:
    c = client_factory(workers=1)
    store: Store = c.app.state.store  # type: ignore[attr-defined]
    cfg = {"population": 40, "generations": 200, "seed": 7}
    with _sqlite_faults(store) as flags:
        job = c.post("/api/ga/jobs", json=cfg).json()
        _wait(lambda: c.get(f"/api/ga/jobs/{job['id']}").json()["generations_done"] >= 3, "3 gens")
        flags["read_only"] = True
        # the job stops at the next generation: interrupted, with the reason
        _wait(lambda: c.get(f"/api/ga/jobs/{job['id']}").json()["status"] == "interrupted", "stop")
        got = c.get(f"/api/ga/jobs/{job['id']}").json()
        assert got["stop_reason"] == "database error" and "readonly" in got["error"]
        # writes: 503 in the error shape; reads and the server go on
        e = _err(
            c.post("/api/designs", json={"name": "d", "controller": {"kind": "passive"}}),
            503,
            "attempt to write a readonly database",
        )
        assert e["code"] == "service_unavailable"
        _err(c.post("/api/ga/jobs", json=cfg), 503, "readonly")
        assert c.get("/api/health").json()["status"] == "ok"
        assert c.get("/api/designs").json()["total"] == 0
        assert c.post("/api/simulate", json={"outputs": ["body_position"]}).status_code == 200
        assert c.get("/api/ga/jobs").json()["total"] == 1  # the refused job was not half-created
        # the stream of the stopped job ends with its terminal message
        assert _stream(c, job["id"])[-1]["status"] == "interrupted"
        flags["read_only"] = False
    # the database takes the status again, then the job resumes where it stopped
    _wait(lambda: _row(store, job["id"])["status"] == "interrupted", "the status written", 30)
    k = _assert_no_half_records(store, job["id"])
    assert _history(c, job["id"]) == _reference(cfg)[:k]
    assert c.post(f"/api/ga/jobs/{job['id']}/resume").status_code == 202
    assert _stream(c, job["id"], since=k)[-1]["status"] == "done"
    assert _history(c, job["id"]) == _reference(cfg)


@pytest.mark.timeout(180)
def test_full_disk_503_and_nothing_half_written(client_factory: Factory, tmp_path: Path) -> None:
    c = client_factory(workers=1, db=f"sqlite:///{tmp_path}/full.db")
    store: Store = c.app.state.store  # type: ignore[attr-defined]
    cfg = {"population": 300, "generations": 200, "seed": 8}
    with _sqlite_faults(store) as flags:
        job = c.post("/api/ga/jobs", json=cfg).json()
        _wait(lambda: c.get(f"/api/ga/jobs/{job['id']}").json()["generations_done"] >= 2, "2 gens")
        with sqlite3.connect(tmp_path / "full.db") as con:
            con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        flags["max_pages"] = _page_count(tmp_path / "full.db")
        big = {"name": "big", "controller": {"kind": "passive"}, "provenance": {"s": "x" * 16_000}}
        _err(c.post("/api/designs", json=big), 503, "database or disk is full")
        _wait(lambda: c.get(f"/api/ga/jobs/{job['id']}").json()["status"] == "interrupted", "stop")
        assert "full" in c.get(f"/api/ga/jobs/{job['id']}").json()["error"]
        assert c.get("/api/health").json()["status"] == "ok"
        flags["max_pages"] = None
    _wait(lambda: _row(store, job["id"])["status"] == "interrupted", "the status written", 30)
    k = _assert_no_half_records(store, job["id"])
    assert _history(c, job["id"]) == _reference(cfg)[:k]
    assert c.post("/api/designs", json=big).status_code == 201  # room again


def test_locked_database_503_then_recovers(client_factory: Factory, tmp_path: Path) -> None:
    c = client_factory(db=f"sqlite:///{tmp_path}/locked.db", db_busy_timeout_s=0.2)
    body = {"name": "d", "controller": {"kind": "passive"}}
    assert c.post("/api/designs", json=body).status_code == 201
    other = sqlite3.connect(tmp_path / "locked.db", isolation_level=None, timeout=0.1)
    try:
        other.execute("BEGIN EXCLUSIVE")
        _err(c.post("/api/designs", json=body), 503, "database is locked")
        assert c.get("/api/health").json()["status"] == "ok"
        assert c.get("/api/designs").json()["total"] == 1  # WAL: reads go on
    finally:
        other.execute("ROLLBACK")
        other.close()
    assert c.post("/api/designs", json=body).status_code == 201
    assert c.get("/api/designs").json()["total"] == 2


@pytest.mark.timeout(120)
def test_generation_and_checkpoint_are_one_transaction(
    client_factory: Factory, tmp_path: Path
) -> None:
    c = client_factory(workers=1, db=f"sqlite:///{tmp_path}/tx.db")
    store: Store = c.app.state.store  # type: ignore[attr-defined]
    with sqlite3.connect(tmp_path / "tx.db") as con:  # the checkpoint of generation 3 fails
        con.execute(
            "CREATE TRIGGER fail_ck BEFORE INSERT ON checkpoints WHEN "
            "(SELECT count(*) FROM generations WHERE job_id = NEW.job_id) > 3 "
            "BEGIN SELECT RAISE(ABORT, 'disk I/O error (simulated)'); END"
        )
    cfg = {"population": 20, "generations": 10, "seed": 9}
    job = c.post("/api/ga/jobs", json=cfg).json()
    term = _stream(c, job["id"])[-1]
    assert term["status"] == "interrupted" and "simulated" in term["error"]
    # generation 3 was inserted, then its checkpoint failed: both rolled back
    assert _assert_no_half_records(store, job["id"]) == 3
    with sqlite3.connect(tmp_path / "tx.db") as con:
        con.execute("DROP TRIGGER fail_ck")
    assert c.post(f"/api/ga/jobs/{job['id']}/resume").status_code == 202
    events = _stream(c, job["id"], since=3)
    assert [e["generation"] for e in events[:-1]] == list(range(3, 11))
    assert events[-1]["status"] == "done"
    assert _history(c, job["id"]) == _reference(cfg)


# WebSocket clients --------------------------------------------------------------
async def _stalled_client(app: FastAPI, path: str, log: list[str]) -> None:
    """A WebSocket client whose every send blocks forever (its TCP window is full)."""
    never = asyncio.Event()
    connected = False

    async def receive() -> dict[str, Any]:
        nonlocal connected
        if not connected:
            connected = True
            return {"type": "websocket.connect"}
        await never.wait()  # it does not close either
        raise AssertionError("unreachable")

    async def send(message: dict[str, Any]) -> None:
        log.append(message["type"])
        if message["type"] == "websocket.send":
            await never.wait()

    scope = {
        "type": "websocket",
        "asgi": {"version": "3.0"},
        "scheme": "ws",
        "path": path,
        "raw_path": path.encode(),
        "query_string": b"since=0",
        "headers": [(b"host", b"testserver")],
        "client": ("127.0.0.1", 50000),
        "server": ("testserver", 80),
        "subprotocols": [],
    }
    await app(scope, receive, send)


@pytest.mark.timeout(120)
def test_a_slow_consumer_stalls_nothing_and_is_dropped(client_factory: Factory) -> None:
    c = client_factory(ws_send_timeout_s=0.5)
    runner = c.app.state.runner  # type: ignore[attr-defined]
    cfg = {"population": 20, "generations": 60, "seed": 2}
    job = c.post("/api/ga/jobs", json=cfg).json()
    log: list[str] = []
    assert c.portal is not None
    stalled = c.portal.start_task_soon(
        _stalled_client, c.app, f"/api/ga/jobs/{job['id']}/stream", log
    )
    try:
        _wait(lambda: "websocket.send" in log, "the stalled client's first message")
        # the job and another client go on at full speed
        events = _stream(c, job["id"])
        assert [e["generation"] for e in events[:-1]] == list(range(61))
        assert events[-1]["status"] == "done"
        # the stalled client was dropped after ws_send_timeout_s: its handler ended
        stalled.result(timeout=30)
    finally:
        stalled.cancel()  # no-op when it ended; otherwise do not hang the app's shutdown
    assert runner.subscriber_count(job["id"]) == 0
    assert c.get("/api/health").json()["subscribers"] == 0


def _raw_ws_connect(port: int, path: str) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=30)
    s.sendall(
        (
            f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
            "Sec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        chunk = s.recv(4096)
        assert chunk, "connection closed during the handshake"
        head += chunk
    assert head.startswith(b"HTTP/1.1 101"), head[:200]
    return s


def _get_json(url: str) -> dict[str, Any]:
    import json
    import urllib.request

    with urllib.request.urlopen(url, timeout=30) as r:
        out: dict[str, Any] = json.loads(r.read())
        return out


def _post_json(url: str, body: dict[str, Any]) -> dict[str, Any]:
    import json
    import urllib.request

    req = urllib.request.Request(
        url, data=json.dumps(body).encode(), headers={"content-type": "application/json"}
    )
    with urllib.request.urlopen(req, timeout=30) as r:
        out: dict[str, Any] = json.loads(r.read())
        return out


@pytest.mark.timeout(180)
def test_a_vanished_client_is_noticed_and_cleaned_up(server_factory: type[Server]) -> None:
    srv = server_factory()
    job = _post_json(f"{srv.url}/api/ga/jobs", {"population": 100, "generations": 1000})
    socks = [_raw_ws_connect(srv.port, f"/api/ga/jobs/{job['id']}/stream") for _ in range(3)]
    _wait(lambda: _get_json(f"{srv.url}/api/health")["subscribers"] == 3, "3 subscribers", 60)
    for s in socks:  # gone without a close frame: a TCP reset
        s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        s.close()
    _wait(lambda: _get_json(f"{srv.url}/api/health")["subscribers"] == 0, "cleanup", 60)
    done = _get_json(f"{srv.url}/api/ga/jobs/{job['id']}")["generations_done"]
    _wait(
        lambda: _get_json(f"{srv.url}/api/ga/jobs/{job['id']}")["generations_done"] > done,
        "the job going on",
    )
    _post_json(f"{srv.url}/api/ga/jobs/{job['id']}/cancel", {})
