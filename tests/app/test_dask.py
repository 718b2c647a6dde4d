"""Dask as the executor: the same results as the process pool, through faults.

- a GA job and a Monte Carlo study on a two-worker ``LocalCluster`` are
  bit-identical to the spawn process pool's, and so is an NSGA-II job, each
  generation's population split in chunks across the two workers;
- a Dask worker process SIGKILLed mid-generation: the scheduler reruns the
  task elsewhere and the job ends with the same result;
- the GA's and NSGA-II's population evaluation does not depend on the batch
  it is in, and the chunks' results join to the whole batch's bit for bit
  (what makes splitting a generation exact);
- a scheduler that does not answer at start: a clear error and exit code 3;
- a scheduler lost mid-run: the job ends ``interrupted``, and resumes to the
  same result on a new scheduler.
"""

from __future__ import annotations

import asyncio
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from pydantic import BaseModel

from app.executors import DaskExecutor, ExecutorUnavailableError, make_executor
from app.main import create_app
from app.runner import JobRunner
from app.settings import Settings
from app.store import Store
from core.models.presets import PAPER_QUARTER_CAR
from core.optimisation.chunking import concat_rows, split_rows
from core.optimisation.ga.algorithm import run_ga
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import evaluate_genes, ga_problem
from core.optimisation.pareto.config import ParetoConfig
from core.optimisation.pareto.problem import pareto_problem as pareto_problem
from core.studies.robustness import Uncertainty, monte_carlo

from .conftest import free_port, run_coroutine


class _Kept(Executor):
    """An executor whose shutdown leaves the wrapped one running (shared by tests)."""

    def __init__(self, inner: Executor) -> None:
        self.inner = inner

    def submit(self, fn: Any, /, *args: Any, **kwargs: Any) -> Any:
        return self.inner.submit(fn, *args, **kwargs)

    def __getattr__(self, name: str) -> Any:  # splits_generations, fan_out of a DaskExecutor
        return getattr(self.inner, name)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        pass


@pytest.fixture(scope="module")
def cluster() -> Iterator[DaskExecutor]:
    """A two-worker LocalCluster on loopback (single-threaded workers).

    Generations are split across both workers in chunks of at least 16
    candidates (``dask_chunk_min``).
    """
    ex = make_executor("dask-local", 2, dask_chunk_min=16)
    assert isinstance(ex, DaskExecutor)
    yield ex
    ex.shutdown()


@pytest.fixture(scope="module")
def pool() -> Iterator[ProcessPoolExecutor]:
    ex = make_executor("process", 2)
    assert isinstance(ex, ProcessPoolExecutor)
    yield ex
    ex.shutdown()


def _run_job(
    tmp: Path, executor: Executor, cfg: BaseModel, kind: str = "ga"
) -> list[dict[str, Any]]:
    """One job through the runner on ``executor``; its stored history."""

    async def go() -> list[dict[str, Any]]:
        store = Store(f"sqlite:///{tmp}/{time.monotonic_ns()}.db")
        runner = JobRunner(store, lambda: _Kept(executor), max_running=1, max_queued=4)
        await runner.start()
        try:
            job_id = await runner.submit(cfg, kind=kind)
            row = store.get_job(job_id)
            while row is not None and row["status"] in ("queued", "running"):
                await asyncio.sleep(0.05)
                row = store.get_job(job_id)
            assert row is not None and row["status"] == "done", row
            return store.generations_since(job_id, 0)
        finally:
            await runner.stop()
            store.close()

    return run_coroutine(go())


@pytest.mark.timeout(180)
def test_ga_and_monte_carlo_on_dask_equal_the_process_pool(
    cluster: DaskExecutor, pool: ProcessPoolExecutor, tmp_path: Path
) -> None:
    cfg = GAConfig(population=60, generations=12, seed=5)
    on_pool = _run_job(tmp_path, pool, cfg)
    sent = cluster.chunks_sent
    on_dask = _run_job(tmp_path, cluster, cfg)
    # every generation (60 candidates, then the 60 - elites new ones) went out in two chunks
    assert cluster.chunks_sent - sent == 2 * 13
    assert [g["generation"] for g in on_dask] == list(range(13))
    assert on_dask == on_pool  # bit for bit: the same worker functions on the same states
    # both worked on other processes than this one: the engine here agrees too
    assert on_pool == [h.to_json() for h in run_ga(cfg).history]
    # Monte Carlo (the request path's heaviest study) through either executor
    K = np.array([[1e3, 5e2, -2e3, 1e2]])
    u = Uncertainty(n_samples=300, seed=9)
    a = cluster.submit(monte_carlo, PAPER_QUARTER_CAR, K, uncertainty=u).result(120)
    b = pool.submit(monte_carlo, PAPER_QUARTER_CAR, K, uncertainty=u).result(120)
    assert a.to_json(samples=True) == b.to_json(samples=True)
    for k in a.values:
        np.testing.assert_array_equal(a.values[k], b.values[k])  # nan in the same places
    assert a.fraction_stable == b.fraction_stable > 0


@pytest.mark.timeout(240)
def test_nsga2_generations_split_across_dask_workers_equal_the_process_pool(
    cluster: DaskExecutor, pool: ProcessPoolExecutor, tmp_path: Path
) -> None:
    cfg = ParetoConfig(population=40, generations=3, seed=2)
    on_pool = _run_job(tmp_path, pool, cfg, kind="nsga2")
    sent = cluster.chunks_sent
    on_dask = _run_job(tmp_path, cluster, cfg, kind="nsga2")
    assert cluster.chunks_sent - sent == 2 * 4  # 40 candidates a generation, 2 chunks
    assert on_dask == on_pool  # bit for bit
    assert on_pool[-1]["front"], "a front"


def test_chunks_join_to_the_whole_batch() -> None:
    """concat_rows of the chunks' evaluations is the whole batch's, bit for bit (GA, NSGA-II)."""
    cfg = GAConfig(population=40, seed=1)
    p = ga_problem(cfg)
    genes = np.random.default_rng(3).uniform(p.lo, p.hi, size=(40, p.lo.size))
    whole = evaluate_genes(p, genes)
    joined = concat_rows([evaluate_genes(p, c) for c in split_rows(genes, 3)])
    for f in ("fitness", "F", "ok", "K", "poles"):
        np.testing.assert_array_equal(getattr(joined, f), getattr(whole, f))
    assert whole.metrics.keys() == joined.metrics.keys()
    for k, v in whole.metrics.items():
        np.testing.assert_array_equal(joined.metrics[k], v)
    mo = pareto_problem(ParetoConfig(population=12))
    X = np.random.default_rng(4).uniform(mo.xl, mo.xu, size=(12, mo.n_var))
    b, j = mo.evaluate_batch(X), concat_rows([mo.evaluate_batch(c) for c in split_rows(X, 2)])
    for f in ("K", "F", "G", "metrics", "ok", "stable"):
        np.testing.assert_array_equal(getattr(j, f), getattr(b, f))


def test_population_evaluation_is_independent_of_the_batch() -> None:
    """Splitting a population into chunks changes no bit of any candidate's result."""
    cfg = GAConfig(population=40, seed=1)
    p = ga_problem(cfg)
    genes = np.random.default_rng(3).uniform(p.lo, p.hi, size=(40, p.lo.size))
    whole = evaluate_genes(p, genes)
    parts = [evaluate_genes(p, genes[i : i + 13]) for i in range(0, 40, 13)]
    np.testing.assert_array_equal(np.concatenate([e.fitness for e in parts]), whole.fitness)
    np.testing.assert_array_equal(np.concatenate([e.F for e in parts]), whole.F)
    for k, v in whole.metrics.items():
        np.testing.assert_array_equal(np.concatenate([e.metrics[k] for e in parts]), v)


def _worker_pids(ex: DaskExecutor) -> dict[str, int]:
    pids: dict[str, int] = ex.client.run(os.getpid)
    return pids


@pytest.mark.timeout(240)
def test_a_dask_worker_killed_mid_generation_changes_nothing(
    cluster: DaskExecutor, tmp_path: Path
) -> None:
    cfg = {"population": 900, "generations": 12, "seed": 17}
    app = create_app(
        Settings(db=f"sqlite:///{tmp_path}/k.db", executor="thread", workers=1),
        executor_factory=lambda: _Kept(cluster),
    )
    with TestClient(app) as c:
        job = c.post("/api/ga/jobs", json=cfg).json()
        deadline = time.monotonic() + 120
        while c.get(f"/api/ga/jobs/{job['id']}").json()["generations_done"] < 2:
            assert time.monotonic() < deadline
            time.sleep(0.02)
        pids = _worker_pids(cluster)
        victim = None
        while victim is None:  # the worker computing the job's generation right now
            assert time.monotonic() < deadline
            busy = [w for w, keys in cluster.client.processing().items() if keys]
            victim = busy[0] if busy else None
        os.kill(pids[victim], signal.SIGKILL)
        while c.get(f"/api/ga/jobs/{job['id']}").json()["status"] in ("queued", "running"):
            assert time.monotonic() < deadline + 60
            time.sleep(0.1)
        got = c.get(f"/api/ga/jobs/{job['id']}").json()
        assert got["status"] == "done", got
        assert got["history"] == [h.to_json() for h in run_ga(GAConfig(**cfg)).history]
    assert pids[victim] not in _worker_pids(cluster).values()  # the nanny started a new one


def test_an_unreachable_scheduler_is_a_clear_error_and_exit_3(tmp_path: Path) -> None:
    port = free_port()
    with pytest.raises(ExecutorUnavailableError, match="setting dask_scheduler"):
        make_executor("dask", 1, dask_scheduler=f"tcp://127.0.0.1:{port}", dask_timeout_s=0.5)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "app.cli",
            "serve",
            "--port",
            str(free_port()),
            "--db",
            f"sqlite:///{tmp_path}/x.db",
            "--dask-scheduler",
            f"tcp://127.0.0.1:{port}",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "STUDIO_DASK_CONNECT_TIMEOUT_S": "1"},
    )
    assert proc.returncode == 3, proc.stderr
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in proc.stderr


def _dask_cli() -> str:
    exe = Path(sys.executable).with_name("dask")
    return str(exe) if exe.exists() else (shutil.which("dask") or "dask")


_NO_DASHBOARD = ("--dashboard-address", "127.0.0.1:0")
_LOOPBACK = ("--host", "127.0.0.1", "--dashboard-address", "127.0.0.1:0")


def _scheduler(port: int) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [
            _dask_cli(),
            "scheduler",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--dashboard-address",
            "127.0.0.1:0",
            "--no-show",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )


def _worker(port: int) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [
            _dask_cli(),
            "worker",
            f"tcp://127.0.0.1:{port}",
            "--nthreads",
            "1",
            "--host",
            "127.0.0.1",
            "--dashboard-address",
            "127.0.0.1:0",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )


def _stop(*procs: subprocess.Popen[bytes]) -> None:
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(30)


@pytest.mark.timeout(240)
def test_a_lost_scheduler_interrupts_the_job_and_it_resumes_identically(tmp_path: Path) -> None:
    port = free_port()
    procs = [_scheduler(port), _worker(port)]
    try:
        settings = Settings(
            db=f"sqlite:///{tmp_path}/l.db",
            dask_scheduler=f"tcp://127.0.0.1:{port}",
            dask_connect_timeout_s=30,
            workers=1,
        )
        cfg = {"population": 400, "generations": 60, "seed": 23}
        with TestClient(create_app(settings)) as c:
            job = c.post("/api/ga/jobs", json=cfg).json()
            deadline = time.monotonic() + 120
            while c.get(f"/api/ga/jobs/{job['id']}").json()["generations_done"] < 3:
                assert time.monotonic() < deadline
                time.sleep(0.05)
            _stop(procs[0])  # the scheduler dies mid-run
            while c.get(f"/api/ga/jobs/{job['id']}").json()["status"] == "running":
                assert time.monotonic() < deadline
                time.sleep(0.1)
            got = c.get(f"/api/ga/jobs/{job['id']}").json()
            assert (got["status"], got["stop_reason"]) == ("interrupted", "executor lost"), got
            k = got["generations_done"] + 1
            ref = [h.to_json() for h in run_ga(GAConfig(**cfg)).history]
            assert got["history"] == ref[:k]  # nothing half-stored
            _stop(procs[1])
            procs = [_scheduler(port), _worker(port)]  # a new cluster at the same address
            assert c.post(f"/api/ga/jobs/{job['id']}/resume").status_code == 202
            while c.get(f"/api/ga/jobs/{job['id']}").json()["status"] in ("queued", "running"):
                assert time.monotonic() < deadline + 60
                time.sleep(0.1)
            final = c.get(f"/api/ga/jobs/{job['id']}").json()
            assert final["status"] == "done", final
            assert final["history"] == ref
    finally:
        _stop(*procs)


def test_spawn_pool_is_what_the_default_builds() -> None:
    ex = make_executor("process", 1)
    try:
        assert isinstance(ex, ProcessPoolExecutor)
        assert ex._mp_context is get_context("spawn")  # type: ignore[attr-defined]
    finally:
        ex.shutdown()
