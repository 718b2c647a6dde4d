"""Load: many clients mixing simulations, designs and streamed GA jobs against a real server.

Run from the repository root::

    python -m bench.load --json [--seconds 60] [--clients 20]

Starts ``suspension-studio serve`` on a free loopback port with a temporary
database (``--workers`` GA processes, a job queue of ``--max-queued``), then
runs the same mix of actions twice: with one client (the baseline) and with
``--clients`` concurrent clients for ``--seconds``. Every client cycles
through :data:`CYCLE` (out of phase with the others):

- ``simulate``: ``POST /api/simulate`` (quarter-car road step, 5 s on 1 ms,
  passive or the paper's FSFB);
- ``place`` / ``lqr``: ``POST /api/design/place``, ``POST /api/design/lqr``;
- ``design``: save a design, read it back, delete it (3 requests);
- ``ga``: submit a small GA job; if accepted (202) stream it over the
  WebSocket to its terminal message, then read the stored history; a full
  queue answers 429, which counts as a refusal, not an error.

Reported per phase: requests per second, p50/p99 latency (all requests and
per kind), errors (5xx, transport errors, unexpected statuses, streams that
lose or repeat a generation), GA jobs accepted and refused, the server's
RSS (from /proc), and the ratios of the loaded phase to the baseline. All
traffic goes to 127.0.0.1; every loop is bounded in time and count.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from websockets.sync.client import connect

__all__ = ["CYCLE", "MixResult", "RssSampler", "ServerProcess", "rss_mib", "run_mix"]

PAPER_POLES = [[-2.31, 2.938], [-2.31, -2.938], [-23.233, 31.343], [-23.233, -31.343]]
#: The actions of one client, in order.
CYCLE = ("simulate", "place", "simulate", "lqr", "design", "simulate", "ga")
GA_JOB = {"population": 30, "generations": 10}
MAX_ACTIONS_PER_CLIENT = 100_000  # a bound on every loop besides the deadline


def rss_mib(pid: int) -> float:
    """Resident set size of a process [MiB], from /proc/<pid>/status."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for {pid}")


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, round(q * (len(s) - 1)))] if s else float("nan")


@dataclass
class MixResult:
    """What one phase of the mix saw."""

    clients: int
    seconds: float = 0.0
    latencies: dict[str, list[float]] = field(default_factory=dict)  # kind -> ms
    statuses: dict[int, int] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)
    jobs_accepted: int = 0
    jobs_refused: int = 0
    retry_after: list[int] = field(default_factory=list)
    generations_streamed: int = 0
    jobs_checked: int = 0
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def record(self, kind: str, status: int, ms: float) -> None:
        """One HTTP answer."""
        with self.lock:
            self.latencies.setdefault(kind, []).append(ms)
            self.statuses[status] = self.statuses.get(status, 0) + 1

    def error(self, what: str) -> None:
        """Something that should not happen."""
        with self.lock:
            self.errors.append(what)

    @property
    def requests(self) -> int:
        """HTTP requests answered."""
        return sum(len(v) for v in self.latencies.values())

    def summary(self) -> dict[str, Any]:
        """JSON-able figures."""
        every = [x for v in self.latencies.values() for x in v]
        return {
            "clients": self.clients,
            "seconds": round(self.seconds, 2),
            "requests": self.requests,
            "rps": self.requests / self.seconds if self.seconds else 0.0,
            "p50_ms": statistics.median(every) if every else None,
            "p99_ms": _pct(every, 0.99) if every else None,
            "errors": len(self.errors),
            "error_samples": self.errors[:5],
            "statuses": {str(k): v for k, v in sorted(self.statuses.items())},
            "by_kind": {
                k: {"n": len(v), "p50_ms": statistics.median(v), "p99_ms": _pct(v, 0.99)}
                for k, v in sorted(self.latencies.items())
            },
            "ga_jobs": {
                "accepted": self.jobs_accepted,
                "refused_429": self.jobs_refused,
                "checked": self.jobs_checked,
                "generations_streamed": self.generations_streamed,
            },
        }


class _Client:
    """One keep-alive HTTP connection and the mix's actions."""

    def __init__(self, port: int, res: MixResult, index: int, headers: dict[str, str]) -> None:
        self.port = port
        self.res = res
        self.index = index
        self.headers = {"content-type": "application/json", **headers}
        self.conn: http.client.HTTPConnection | None = None
        self.n = 0

    def _request(
        self, kind: str, method: str, path: str, body: Any = None
    ) -> tuple[int, dict[str, str], Any]:
        data = None if body is None else json.dumps(body).encode()
        for attempt in (0, 1):
            if self.conn is None:
                self.conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=120)
            t0 = time.perf_counter()
            try:
                self.conn.request(method, path, body=data, headers=self.headers)
                r = self.conn.getresponse()
                raw = r.read()
            except (OSError, http.client.HTTPException) as exc:
                self.conn.close()
                self.conn = None
                if attempt:  # a kept-alive connection the server closed: retry once
                    self.res.error(f"{method} {path}: {exc.__class__.__name__}: {exc}")
                    return 0, {}, None
                continue
            ms = (time.perf_counter() - t0) * 1e3
            self.res.record(kind, r.status, ms)
            if r.status >= 500:
                self.res.error(f"{method} {path}: {r.status} {raw[:200]!r}")
            hdrs = {k.lower(): v for k, v in r.getheaders()}
            return r.status, hdrs, json.loads(raw) if raw else None
        return 0, {}, None

    def _expect(self, what: str, status: int, want: tuple[int, ...]) -> bool:
        if status not in want:
            if status:  # transport errors are already counted
                self.res.error(f"{what}: status {status}, expected {want}")
            return False
        return True

    def act(self, action: str) -> None:
        """Run one action of the mix."""
        self.n += 1
        if action == "simulate":
            body: dict[str, Any] = {"outputs": ["body_position", "body_acceleration"]}
            if self.n % 2:
                body["controller"] = {"kind": "fsfb", "poles": PAPER_POLES}
            st, _, _ = self._request("simulate", "POST", "/api/simulate", body)
            self._expect("simulate", st, (200,))
        elif action == "place":
            st, _, _ = self._request("place", "POST", "/api/design/place", {"poles": PAPER_POLES})
            self._expect("place", st, (200,))
        elif action == "lqr":
            body = {"Q_diag": [1e4, 1e2, 1e3, 1], "R": 1e-8}
            st, _, _ = self._request("lqr", "POST", "/api/design/lqr", body)
            self._expect("lqr", st, (200,))
        elif action == "design":
            body = {"name": f"load {self.index}-{self.n}", "controller": {"kind": "passive"}}
            st, _, d = self._request("design", "POST", "/api/designs", body)
            if self._expect("save design", st, (201,)):
                st, _, got = self._request("design", "GET", f"/api/designs/{d['id']}")
                if self._expect("get design", st, (200,)) and got["id"] != d["id"]:
                    self.res.error("a design read back differs")
                st, _, _ = self._request("design", "DELETE", f"/api/designs/{d['id']}")
                self._expect("delete design", st, (204,))
        elif action == "ga":
            self._ga()

    def _ga(self) -> None:
        cfg = {**GA_JOB, "seed": self.index * 1000 + self.n}
        st, hdrs, job = self._request("ga", "POST", "/api/ga/jobs", cfg)
        if st == 429:
            with self.res.lock:
                self.res.jobs_refused += 1
                self.res.retry_after.append(int(hdrs.get("retry-after", "0")))
            return
        if not self._expect("submit GA", st, (202,)):
            return
        with self.res.lock:
            self.res.jobs_accepted += 1
        gens: list[int] = []
        summaries: list[dict[str, Any]] = []
        terminal: dict[str, Any] | None = None
        token = self.headers.get("authorization", "").removeprefix("Bearer ")
        query = f"?since=0&token={token}" if token else "?since=0"
        url = f"ws://127.0.0.1:{self.port}/api/ga/jobs/{job['id']}/stream{query}"
        try:
            with connect(url, open_timeout=60, max_size=2**22) as ws:
                for _ in range(10 * (GA_JOB["generations"] + 2)):
                    m = json.loads(ws.recv(timeout=180))
                    if m["type"] == "generation":
                        gens.append(m["generation"])
                        summaries.append(m["summary"])
                    else:
                        terminal = m
                        break
        except Exception as exc:  # the stream must not break
            self.res.error(f"stream {job['id']}: {exc.__class__.__name__}: {exc}")
            return
        want = list(range(GA_JOB["generations"] + 1))
        if terminal is None or terminal["status"] != "done":
            self.res.error(f"stream {job['id']}: ended {terminal}")
        if gens != want:
            self.res.error(f"stream {job['id']}: generations {gens}, expected {want}")
        st, _, full = self._request("ga", "GET", f"/api/ga/jobs/{job['id']}")
        if self._expect("get GA job", st, (200,)) and full["history"] != summaries:
            self.res.error(f"job {job['id']}: the stored history differs from the stream")
        with self.res.lock:
            self.res.generations_streamed += len(gens)
            self.res.jobs_checked += 1

    def close(self) -> None:
        """Close the connection."""
        if self.conn is not None:
            self.conn.close()


def run_mix(
    port: int, *, clients: int, seconds: float, headers: dict[str, str] | None = None
) -> MixResult:
    """Run the mix with ``clients`` threads for ``seconds`` against 127.0.0.1:``port``.

    Each client finishes the action it is in when the time is up (a GA job
    is streamed to its end), so the phase lasts a little longer than ``seconds``.
    """
    res = MixResult(clients=clients)
    deadline = time.monotonic() + seconds

    def loop(i: int) -> None:
        c = _Client(port, res, i, headers or {})
        try:
            for k in range(MAX_ACTIONS_PER_CLIENT):
                if time.monotonic() >= deadline:
                    break
                c.act(CYCLE[(i + k) % len(CYCLE)])
        except Exception as exc:
            res.error(f"client {i}: {exc.__class__.__name__}: {exc}")
        finally:
            c.close()

    t0 = time.monotonic()
    threads = [threading.Thread(target=loop, args=(i,), daemon=True) for i in range(clients)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=seconds + 600)
        if t.is_alive():
            res.error("a client did not finish")
    res.seconds = time.monotonic() - t0
    return res


class ServerProcess:
    """``suspension-studio serve`` on a free loopback port, its output in a file.

    Parameters
    ----------
    workers : int
        GA worker processes.
    env : dict, optional
        Extra ``STUDIO_*`` variables (e.g. ``STUDIO_MAX_QUEUED_JOBS``).
    """

    def __init__(self, *, workers: int = 2, env: dict[str, str] | None = None) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = int(s.getsockname()[1])
        self.dir = tempfile.mkdtemp(prefix="studio-load-")
        self.log = Path(self.dir) / "server.log"
        out = self.log.open("wb")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port),
             "--db", f"sqlite:///{self.dir}/load.db", "--workers", str(workers)],
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, **(env or {})},
        )  # fmt: skip
        out.close()
        deadline = time.monotonic() + 60
        while True:
            try:
                c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=2)
                c.request("GET", "/api/health")
                if c.getresponse().status == 200:
                    c.close()
                    break
            except OSError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    log = self.log.read_text()
                    self.stop()
                    raise RuntimeError(f"server did not start: {log}") from None
                time.sleep(0.2)

    @property
    def pid(self) -> int:
        """The server's process id."""
        return self.proc.pid

    def stop(self) -> None:
        """Stop the server (its whole process group) and remove its database and log."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=30)
        shutil.rmtree(self.dir, ignore_errors=True)


class RssSampler:
    """Samples a process's RSS every ``every`` seconds in a thread, until stopped."""

    def __init__(self, pid: int, every: float = 0.5) -> None:
        self.pid = pid
        self.samples: list[float] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(every,), daemon=True)
        self._thread.start()

    def _run(self, every: float) -> None:
        while not self._stop.wait(every):
            try:
                self.samples.append(rss_mib(self.pid))
            except (OSError, RuntimeError):
                return

    def stop(self) -> list[float]:
        """Stop sampling; the samples [MiB]."""
        self._stop.set()
        self._thread.join(timeout=10)
        return self.samples


def main() -> None:
    """Command line: print the figures (``--json``: only the JSON)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    ap.add_argument("--seconds", type=float, default=60.0, help="loaded phase [s] (default 60)")
    ap.add_argument("--clients", type=int, default=20, help="concurrent clients (default 20)")
    ap.add_argument(
        "--baseline-seconds",
        type=float,
        default=None,
        help="one-client phase [s] (default: a quarter of --seconds, at least 5)",
    )
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2, help="GA workers")
    ap.add_argument("--max-queued", type=int, default=4, help="the job queue bound")
    args = ap.parse_args()  # fmt: skip
    if not 1 <= args.clients <= 200 or not 1 <= args.seconds <= 3600:
        ap.error("--clients must be in [1, 200] and --seconds in [1, 3600]")
    base_s = args.baseline_seconds or max(5.0, args.seconds / 4)
    srv = ServerProcess(workers=args.workers, env={"STUDIO_MAX_QUEUED_JOBS": str(args.max_queued)})
    try:
        time.sleep(2.0)  # the workers warm up
        rss0 = rss_mib(srv.pid)
        sampler = RssSampler(srv.pid)
        base = run_mix(srv.port, clients=1, seconds=base_s)
        load = run_mix(srv.port, clients=args.clients, seconds=args.seconds)
        samples = sampler.stop()
        rss1 = rss_mib(srv.pid)
    finally:
        srv.stop()
    b, lo = base.summary(), load.summary()

    def ratio(key: str) -> float | None:
        x, y = lo[key], b[key]
        return None if x is None or not y else x / y

    out = {
        "baseline_1_client": b,
        "load": lo,
        "ratios_load_over_baseline": {"rps": ratio("rps"), "p50": ratio("p50_ms"),
                                      "p99": ratio("p99_ms")},
        "server_rss_mib": {"start": rss0, "max": max(samples, default=rss1), "end": rss1},
        "workers": args.workers,
        "max_queued_jobs": args.max_queued,
        "cores": os.cpu_count(),
    }  # fmt: skip
    if not args.json:
        print("Load benchmark (mix: " + ", ".join(CYCLE) + "):")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
