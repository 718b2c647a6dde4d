"""Idle latency of the service here against another checkout, request by request.

Run from the repository root, with a checkout of the earlier commit::

    git worktree add /tmp/base <commit>
    python -m bench.service_ab --base /tmp/base --requests 1000

``python -m bench.against --bench service`` alternates whole runs of
``bench.service``; on this shared machine its idle medians move by 10-20 %
from one run to the next, more than the difference it is asked about. Here
both trees' servers run at once (``suspension-studio serve`` from each tree,
the same interpreter, one worker and a database each) and the requests
alternate between them, the order swapped every pair, so both answer on the
same machine at the same moment. Idle requests only: under GA load each
server's jobs would slow the other's answers (``bench.against`` measures
those, where the differences are large).

The requests are ``bench.service``'s idle ones: ``POST /api/simulate`` of the
same design again (quarter-car, unit road step, 5 s on 1 ms, every output),
of designs never asked for before (each its own sprung mass) and
``GET /api/health``. Printed (JSON), for each: both medians, their ratio
``base / here`` (above 1: this tree is faster) and the median of the ratios
of the pairs.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench.service import _free_port, _time

HERE = Path(__file__).resolve().parents[1]

#: A request: method, path and the body of the i-th request (None: no body).
Request = tuple[str, str, Callable[[int], bytes | None]]

REQUESTS: dict[str, Request] = {
    "simulate_idle": ("POST", "/api/simulate", lambda i: b"{}"),
    "simulate_new_design_idle": (
        "POST",
        "/api/simulate",
        lambda i: json.dumps({"params": {"sprung_mass": 4000.0 + 0.37 * i}}).encode(),
    ),
    "health_idle": ("GET", "/api/health", lambda i: None),
}


def _serve(tree: Path, db_dir: str) -> tuple[subprocess.Popen[bytes], int]:
    """``suspension-studio serve`` from ``tree`` on a free port, answering."""
    port = _free_port()
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "app.cli", "serve", "--port", str(port)),
            *("--db", f"sqlite:///{db_dir}/{port}.db", "--workers", "1"),
        ],
        cwd=tree,
        env={**os.environ, "PYTHONPATH": str(tree)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while True:
        try:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=5)
            _time(conn, "GET", "/api/health", None)
            conn.close()
            return proc, port
        except OSError:
            if time.monotonic() > deadline or proc.poll() is not None:
                if proc.poll() is None:
                    os.killpg(proc.pid, signal.SIGTERM)
                raise SystemExit(f"the server of {tree} did not start") from None
            time.sleep(0.2)


def paired(ports: dict[str, int], request: Request, n: int) -> dict[str, Any]:
    """``n`` requests to each server, alternating (the order swapped every pair)."""
    method, path, body = request
    conns = {k: http.client.HTTPConnection("127.0.0.1", p, timeout=60) for k, p in ports.items()}
    for c in conns.values():
        for i in range(3):
            _time(c, method, path, body(-1 - i))  # warm (other designs than the timed ones)
    times: dict[str, list[float]] = {k: [] for k in conns}
    order = list(conns)
    for i in range(n):
        for k in order if i % 2 == 0 else order[::-1]:
            times[k].append(_time(conns[k], method, path, body(i)))
    for c in conns.values():
        c.close()
    here, base = statistics.median(times["here"]), statistics.median(times["base"])
    pairs = [b / h for h, b in zip(times["here"], times["base"], strict=True)]
    return {
        "here_p50_ms": here,
        "base_p50_ms": base,
        "ratio_base_over_here": base / here,
        "paired_ratio_median": statistics.median(pairs),
        "n": n,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--base", type=Path, required=True, help="checkout of the earlier commit")
    ap.add_argument("--requests", type=int, default=1000, help="requests to each server, per kind")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="studio-ab-")
    procs = []
    t0 = time.perf_counter()
    try:
        ports = {}
        for name, tree in (("here", HERE), ("base", a.base.resolve())):
            proc, ports[name] = _serve(tree, tmp)
            procs.append(proc)
        time.sleep(2.0)  # let the workers finish warming up
        out: dict[str, Any] = {k: paired(ports, r, a.requests) for k, r in REQUESTS.items()}
    finally:
        for proc in procs:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)
    out["base"] = str(a.base)
    out["wall_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
