"""``python -m bench.scale --json``: the same code on one machine and distributed.

Measures, in one run (medians over ``--repeats``):

- GA generations per second for 1, 2 and 4 concurrent jobs (the paper's GA,
  quarter-car, 100 x 30) through the job runner, on the spawn process pool
  of 2 workers and on a two-worker Dask ``LocalCluster``;
- the per-generation overhead of Dask against the process pool: the
  difference of the single-job seconds per generation, and the round trip
  of an empty call through each executor;
- the live-stream latency across replicas: a job submitted on replica A and
  streamed on replica B's WebSocket, from the moment a generation is stored
  (its ``stored_at``, the database clock) to its arrival at B's client
  (p50, p99), on PostgreSQL with LISTEN/NOTIFY and, for comparison, on a
  shared SQLite file with polling every 0.5 s.

On a 2-core machine no speedup is expected: the figures show the overhead,
and that the same code runs distributed.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from app import worker
from app.executors import make_executor
from app.pgtemp import TempPostgres
from app.runner import JobRunner
from app.store import Store
from core.optimisation.ga.config import GAConfig

__all__ = ["main"]

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")


class _Kept(Executor):
    """Shares one executor between runners (their stop leaves it running)."""

    def __init__(self, inner: Executor) -> None:
        self.inner = inner

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Any:
        return self.inner.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass


def _throughput(executor: Executor, jobs: int, tmp: Path, cfg: GAConfig) -> float:
    """Generations per second of ``jobs`` concurrent GA jobs (all generations stored)."""

    async def go() -> float:
        store = Store(f"sqlite:///{tmp}/{time.monotonic_ns()}.db")
        runner = JobRunner(store, lambda: _Kept(executor), max_running=jobs, max_queued=jobs)
        await runner.start()
        try:
            t0 = time.perf_counter()
            ids = [await runner.submit(cfg.model_copy(update={"seed": s})) for s in range(jobs)]
            while any(
                (r := store.get_job(j)) is not None and r["status"] in ("queued", "running")
                for j in ids
            ):
                await asyncio.sleep(0.01)
            dt = time.perf_counter() - t0
            gens = sum(len(store.generations_since(j, 0)) for j in ids)
            return gens / dt
        finally:
            await runner.stop()
            store.close()

    return asyncio.run(go())


def _round_trip(executor: Executor, n: int = 40) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        executor.submit(worker.ping).result()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# replicas -----------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Server:
    def __init__(self, db: str, env: dict[str, str]) -> None:
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 (closed with the process)
        cmd = [sys.executable, "-m", "app.cli", "serve", "--port", str(self.port)]
        self.proc = subprocess.Popen(
            [*cmd, "--db", db, "--workers", "1"],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env={**os.environ, **env},
            start_new_session=True,
        )
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"{self.url}/api/health", timeout=1):
                    return
            except OSError:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    self.log.seek(0)
                    raise RuntimeError(self.log.read().decode(errors="replace")) from None
                time.sleep(0.2)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _latencies(db: str, env: dict[str, str], jobs: int, cfg: dict[str, Any]) -> list[float]:
    from websockets.sync.client import connect

    a, b = _Server(db, {**env, "STUDIO_REPLICA_ID": "A"}), None
    try:
        b = _Server(db, {**env, "STUDIO_REPLICA_ID": "B"})
        out: list[float] = []
        for seed in range(jobs):
            req = urllib.request.Request(
                f"{a.url}/api/ga/jobs",
                data=json.dumps({**cfg, "seed": seed}).encode(),
                method="POST",
                headers={"content-type": "application/json"},
            )
            with urllib.request.urlopen(req, timeout=30) as r:
                job_id = json.loads(r.read())["id"]
            url = f"ws://127.0.0.1:{b.port}/api/ga/jobs/{job_id}/stream"
            seen = []
            with connect(url, open_timeout=30) as ws:
                while True:
                    m = json.loads(ws.recv(timeout=120))
                    now = time.time()
                    if m["type"] == "terminal":
                        break
                    seen.append(m["generation"])
                    if m.get("stored_at") is not None:
                        out.append(now - m["stored_at"])
            if seen != list(range(cfg["generations"] + 1)):
                raise RuntimeError(f"stream on B was not gap-free: {seen}")
        return out
    finally:
        a.stop()
        if b is not None:
            b.stop()


def _pct(x: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(x), q)) if x else float("nan")


def main(argv: list[str] | None = None) -> int:
    """Run the measurements; print JSON (``--json``) or a short table."""
    p = argparse.ArgumentParser(prog="python -m bench.scale", description=__doc__)
    p.add_argument("--json", action="store_true")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--stream-jobs", type=int, default=3)
    args = p.parse_args(argv)
    cfg = GAConfig()  # the paper's GA: quarter-car, 100 x 30
    out: dict[str, Any] = {
        "machine": {"cores": os.cpu_count()},
        "ga": {"population": cfg.population, "generations": cfg.generations},
    }
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        pool = make_executor("process", 2)
        dask = make_executor("dask-local", 2)
        try:
            for ex in (pool, dask):  # warm: imports, caches
                _throughput(ex, 2, tmp, cfg)
            rates: dict[str, dict[str, float]] = {"process_pool": {}, "dask_local_cluster": {}}
            for name, ex in (("process_pool", pool), ("dask_local_cluster", dask)):
                for jobs in (1, 2, 4):
                    runs = [_throughput(ex, jobs, tmp, cfg) for _ in range(args.repeats)]
                    rates[name][f"{jobs}_jobs"] = statistics.median(runs)
            out["generations_per_s"] = rates
            per_gen = {k: 1.0 / v["1_jobs"] for k, v in rates.items()}
            rt = {"process_pool": _round_trip(pool), "dask_local_cluster": _round_trip(dask)}
            out["per_generation_s"] = per_gen
            out["dask_overhead_per_generation_ms"] = 1e3 * (
                per_gen["dask_local_cluster"] - per_gen["process_pool"]
            )
            out["empty_call_round_trip_ms"] = {k: 1e3 * v for k, v in rt.items()}
            out["ratio_dask_to_pool_1_job"] = (
                rates["dask_local_cluster"]["1_jobs"] / rates["process_pool"]["1_jobs"]
            )
        finally:
            pool.shutdown()
            dask.shutdown()
        stream_cfg = {"population": 100, "generations": 40}
        env = {"STUDIO_LEASE_S": "5", "STUDIO_STREAM_POLL_S": "0.5"}
        with TempPostgres() as pg:
            lat = _latencies(pg.url, env, args.stream_jobs, stream_cfg)
        out["stream_latency_across_replicas_ms"] = {
            "postgresql_listen_notify": {
                "p50": 1e3 * _pct(lat, 50),
                "p99": 1e3 * _pct(lat, 99),
                "n": len(lat),
            }
        }
        lat = _latencies(
            f"sqlite:///{tmp}/shared.db",
            {**env, "STUDIO_SHARED_STORE": "true"},
            args.stream_jobs,
            stream_cfg,
        )
        out["stream_latency_across_replicas_ms"]["sqlite_polling_0.5s"] = {
            "p50": 1e3 * _pct(lat, 50),
            "p99": 1e3 * _pct(lat, 99),
            "n": len(lat),
        }
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
