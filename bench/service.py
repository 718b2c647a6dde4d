"""Benchmark the service: latency of simulate and health, idle and under GA load.

Run from the repository root::

    python -m bench.service --json

Starts ``suspension-studio serve`` on a free loopback port with a temporary
database, then measures (medians and 99th percentiles over ``--requests``):

- ``POST /api/simulate`` (quarter-car, unit road step, 5 s on 1 ms, every
  output) with no job running, and with 4 GA jobs running: the same design
  asked for again, as the dashboard does when a spec or a tab changes (the
  spec check's rows of a design are kept, :mod:`core.design.spec_check`);
- ``simulate_new_design_idle``: the same request for designs never asked for
  before (each its own sprung mass), so that nothing kept is reused;
- ``GET /api/health`` under the same load (and idle, the baseline);
- generation-to-client latency on the WebSocket: from the moment a worker
  returns a generation (``completed_at``) to its arrival at the client.

Ratios against the idle baseline of the same run are printed beside.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

from websockets.sync.client import connect


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, round(q * (len(xs) - 1)))]


def _time(conn: http.client.HTTPConnection, method: str, path: str, body: bytes | None) -> float:
    t0 = time.perf_counter()
    conn.request(method, path, body=body, headers={"content-type": "application/json"})
    r = conn.getresponse()
    r.read()
    if r.status >= 400:
        raise RuntimeError(f"{method} {path}: {r.status}")
    return (time.perf_counter() - t0) * 1e3


def _series(port: int, method: str, path: str, body: bytes | None, n: int) -> list[float]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    for _ in range(3):
        _time(conn, method, path, body)  # warm
    out = [_time(conn, method, path, body) for _ in range(n)]
    conn.close()
    return out


def _new_designs(port: int, n: int) -> list[float]:
    """``POST /api/simulate`` of ``n`` designs never asked for before (each its own sprung
    mass), so nothing the service keeps per design (the spec check's rows) is reused."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    out = []
    for i in range(n):
        body = json.dumps({"params": {"sprung_mass": 4000.0 + 0.37 * i}}).encode()
        out.append(_time(conn, "POST", "/api/simulate", body))
    conn.close()
    return out


def _post(port: int, path: str, body: dict[str, Any]) -> dict[str, Any]:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    conn.request("POST", path, body=json.dumps(body), headers={"content-type": "application/json"})
    r = conn.getresponse()
    out: dict[str, Any] = json.loads(r.read())
    conn.close()
    return out


def _stats(xs: list[float]) -> dict[str, float]:
    return {"p50_ms": statistics.median(xs), "p99_ms": _pct(xs, 0.99), "n": len(xs)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    ap.add_argument("--requests", type=int, default=200)
    args = ap.parse_args()
    port = _free_port()
    tmp = tempfile.mkdtemp(prefix="studio-bench-")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "app.cli",
            "serve",
            "--port",
            str(port),
            "--db",
            f"sqlite:///{tmp}/bench.db",
            "--workers",
            str(os.cpu_count() or 2),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                _series(port, "GET", "/api/health", None, 1)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        time.sleep(2.0)  # let the workers finish warming up
        sim = json.dumps({}).encode()
        n = args.requests
        idle_sim = _series(port, "POST", "/api/simulate", sim, n)
        idle_health = _series(port, "GET", "/api/health", None, n)
        idle_new = _new_designs(port, n)

        # generation-to-client latency on a job of its own
        job = _post(port, "/api/ga/jobs", {"generations": 60})
        lat = []
        with connect(f"ws://127.0.0.1:{port}/api/ga/jobs/{job['id']}/stream") as ws:
            while True:
                m = json.loads(ws.recv(timeout=120))
                if m["type"] == "terminal":
                    break
                if "completed_at" in m:
                    lat.append((time.time() - m["completed_at"]) * 1e3)

        # load: 4 long GA jobs
        load = [_post(port, "/api/ga/jobs", {"generations": 1000, "seed": i}) for i in range(4)]
        time.sleep(1.0)
        busy_sim = _series(port, "POST", "/api/simulate", sim, n)
        busy_health = _series(port, "GET", "/api/health", None, n)
        for j in load:
            _post(port, f"/api/ga/jobs/{j['id']}/cancel", {})
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)

    out = {
        "simulate_idle": _stats(idle_sim),
        "simulate_new_design_idle": _stats(idle_new),
        "simulate_with_4_jobs": _stats(busy_sim),
        "health_idle": _stats(idle_health),
        "health_with_4_jobs": _stats(busy_health),
        "generation_to_client": _stats(lat),
        "simulate_p50_loaded_over_idle": statistics.median(busy_sim) / statistics.median(idle_sim),
        "health_p99_loaded_over_idle": _pct(busy_health, 0.99) / _pct(idle_health, 0.99),
        "cores": os.cpu_count(),
        "targets": {
            "simulate_idle_p50_ms": 20,
            "health_with_4_jobs_p99_ms": 50,
            "generation_to_client_p50_ms": 20,
        },
    }
    if not args.json:
        print("Service benchmark (ms):")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
