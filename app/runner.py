"""The asynchronous GA job runner.

One asyncio task per job awaits ``loop.run_in_executor(executor, ga_step,
...)`` generation by generation, so the event loop stays free while the
numbers are crunched in worker processes. Each generation is written to the
store (summary and checkpoint, one transaction) and only then published to
the job's subscribers. Cancellation is a flag checked between generations.

Faults:

- a worker process that dies (killed, out of memory) breaks the pool: the
  pool is rebuilt and the generation that was lost is run once more from the
  same state (a generation is a pure function of it, so the result is the
  same); if the pool breaks again during that retry, the job fails. Every
  generation stored before stays intact.
- a database that refuses a write (read-only, locked, full): nothing of that
  generation is stored (one transaction), the job ends ``interrupted`` with
  the error, resumable from its last checkpoint. If even that status cannot
  be written, it is kept in memory (:meth:`JobRunner.view` shows it) and
  written again every few seconds until the database takes it.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from app import worker
from app.store import Store, StoreError
from core.ga_config import GAConfig

__all__ = [
    "JobNotResumableError",
    "JobRunner",
    "QueueFullError",
    "SubscriberLimitError",
    "make_executor",
]

log = logging.getLogger("suspension_studio.runner")


class QueueFullError(RuntimeError):
    """Too many jobs are waiting; retry after ``retry_after`` seconds."""

    def __init__(self, retry_after: int, limit: int) -> None:
        super().__init__(f"the job queue is full ({limit} waiting jobs)")
        self.retry_after = retry_after
        self.limit = limit


class JobNotResumableError(RuntimeError):
    """Resume was asked of a job that is not interrupted."""


class SubscriberLimitError(RuntimeError):
    """Too many WebSocket subscribers, on this job or in all."""


#: BLAS threads in each worker process. The engine's products are many small
#: matrices; with one worker per core, more BLAS threads only oversubscribe
#: the cores (measured: half-car GA 4.1 s -> 3.1 s with one thread).
WORKER_BLAS_THREADS = "1"
_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def make_executor(kind: str, workers: int) -> Executor:
    """A process pool with the spawn context (default) or a thread pool.

    Spawned workers start a fresh interpreter with this process's
    environment, so the BLAS thread count is set here, before they import
    numpy (a variable the user set explicitly wins).
    """
    if kind == "thread":
        return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ga")
    for var in _BLAS_VARS:
        os.environ.setdefault(var, WORKER_BLAS_THREADS)
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


@dataclass
class _Live:
    """In-memory state of a job that has a task in this process."""

    task: asyncio.Task[None] | None = None
    cancel: bool = False
    running: bool = False
    started: float = field(default_factory=time.monotonic)


class JobRunner:
    """Runs GA jobs, persists every generation, fans events out to subscribers.

    Parameters
    ----------
    store : Store
    executor_factory : callable
        Builds the executor (again, if a worker process dies).
    max_running : int
        Jobs computing at once.
    max_queued : int
        Jobs allowed to wait; beyond it :meth:`submit` raises :class:`QueueFullError`.
    max_subscribers_per_job, max_subscribers : int
        Subscribers of one job, and in all; beyond them :meth:`subscribe`
        raises :class:`SubscriberLimitError`.
    max_job_seconds : float
        Wall time of a job (its own ``time_limit_s`` is capped at it).
    subscriber_queue : int
        Events buffered per subscriber (drop-oldest; the store is the replay log).
    status_retry_s : float
        Pause between attempts to write a status the database refused.
    """

    def __init__(
        self,
        store: Store,
        executor_factory: Callable[[], Executor],
        *,
        max_running: int,
        max_queued: int,
        max_subscribers_per_job: int = 16,
        max_subscribers: int = 256,
        max_job_seconds: float = 86_400.0,
        subscriber_queue: int = 256,
        status_retry_s: float = 2.0,
    ) -> None:
        self.store = store
        self._factory = executor_factory
        self._executor: Executor | None = None
        self._slots = asyncio.Semaphore(max_running)
        self.max_running = max_running
        self.max_queued = max_queued
        self.max_subscribers_per_job = max_subscribers_per_job
        self.max_subscribers = max_subscribers
        self.max_job_seconds = max_job_seconds
        self._queue_len = subscriber_queue
        self._retry_s = status_retry_s
        self._live: dict[str, _Live] = {}
        self._subs: dict[str, set[asyncio.Queue[dict[str, Any]]]] = {}
        self._queued = 0
        self._mean_job_s = 5.0
        self._unsaved: dict[str, dict[str, Any]] = {}  # outcomes the store refused, retried
        self._retries: dict[str, asyncio.Task[None]] = {}
        self._status_lock = asyncio.Lock()
        self.pool_restarts = 0
        self._stopping = False

    # lifecycle ---------------------------------------------------------------
    async def start(self) -> list[str]:
        """Mark jobs left from a previous process interrupted; start the pool."""
        interrupted = await asyncio.to_thread(self.store.mark_interrupted)
        self._executor = self._factory()
        self._warm(self._executor)
        return interrupted

    def _warm(self, executor: Executor) -> None:
        """Warm the workers in the background: imports and caches take a second."""
        loop = asyncio.get_running_loop()
        for _ in range(self.max_running):
            fut = loop.run_in_executor(executor, worker.warm_up)
            fut.add_done_callback(lambda f: f.cancelled() or f.exception())

    async def stop(self) -> None:
        """Cancel job tasks (they stay resumable) and shut the pool down."""
        self._stopping = True
        tasks = [lv.task for lv in self._live.values() if lv.task is not None]
        tasks += list(self._retries.values())
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
            self._executor = None

    @property
    def queued(self) -> int:
        """Jobs waiting for a slot."""
        return self._queued

    # API ---------------------------------------------------------------------
    async def submit(self, config: GAConfig) -> str:
        """Queue a new job; returns its id."""
        self._check_queue()
        job_id = await asyncio.to_thread(
            self.store.create_job,
            config.model_dump(mode="json"),
            seed=config.seed,
            vehicle=config.vehicle,
        )
        self._launch(job_id, config, state=None)
        return job_id

    def _check_queue(self) -> None:
        if self._queued >= self.max_queued:
            wait = max(1, round(self._mean_job_s * (self._queued / self.max_running)))
            raise QueueFullError(wait, self.max_queued)

    async def resume(self, job_id: str) -> None:
        """Continue an interrupted job from its last checkpoint."""
        async with self._status_lock:  # one resume at a time; no status retry in between
            row = await asyncio.to_thread(self.store.get_job, job_id)
            if row is None:
                raise KeyError(job_id)
            job = self.view(row)
            if job["status"] != "interrupted" or job_id in self._live:
                raise JobNotResumableError(
                    f"job {job_id} is {job['status']}; only an interrupted job can be resumed"
                )
            self._check_queue()
            config = GAConfig.model_validate(job["config"])
            ck = await asyncio.to_thread(self.store.checkpoint, job_id)
            await asyncio.to_thread(self.store.set_status, job_id, "queued")
            self._unsaved.pop(job_id, None)  # the row is current again
            self._launch(job_id, config, state=None if ck is None else ck["state"])

    def view(self, job: dict[str, Any]) -> dict[str, Any]:
        """A job's row with the outcome the store has not taken yet, if any."""
        pending = self._unsaved.get(job["id"])
        return job if pending is None else {**job, **pending}

    def cancel(self, job_id: str) -> bool:
        """Ask a queued or running job to stop; False if it is not live here."""
        live = self._live.get(job_id)
        if live is None:
            return False
        live.cancel = True
        if not live.running and live.task is not None:
            live.task.cancel()  # still waiting for a slot: stop now
        return True

    def subscribe(self, job_id: str) -> asyncio.Queue[dict[str, Any]]:
        """A bounded queue of this job's future events.

        Raises
        ------
        SubscriberLimitError
            The job has ``max_subscribers_per_job`` subscribers, or the runner
            ``max_subscribers``.
        """
        total = self.subscriber_count()
        if total >= self.max_subscribers:
            raise SubscriberLimitError(
                f"too many streams: {total} open, the limit is {self.max_subscribers} "
                "(setting max_subscribers)"
            )
        mine = self.subscriber_count(job_id)
        if mine >= self.max_subscribers_per_job:
            raise SubscriberLimitError(
                f"too many streams of this job: {mine} open, the limit is "
                f"{self.max_subscribers_per_job} (setting max_subscribers_per_job)"
            )
        q: asyncio.Queue[dict[str, Any]] = asyncio.Queue(self._queue_len)
        self._subs.setdefault(job_id, set()).add(q)
        return q

    def unsubscribe(self, job_id: str, q: asyncio.Queue[dict[str, Any]]) -> None:
        """Forget a subscriber."""
        subs = self._subs.get(job_id)
        if subs is not None:
            subs.discard(q)
            if not subs:
                del self._subs[job_id]

    def subscriber_count(self, job_id: str | None = None) -> int:
        """Subscribers of one job, or of all jobs."""
        if job_id is not None:
            return len(self._subs.get(job_id, ()))
        return sum(len(s) for s in self._subs.values())

    def is_live(self, job_id: str) -> bool:
        """The job has a task in this process (queued or running)."""
        return job_id in self._live

    # internals ---------------------------------------------------------------
    def _publish(self, job_id: str, event: dict[str, Any]) -> None:
        for q in list(self._subs.get(job_id, ())):
            if q.full():
                # drop the oldest: the subscriber replays what it missed from the store
                with contextlib.suppress(asyncio.QueueEmpty):
                    q.get_nowait()
            q.put_nowait(event)

    def _launch(self, job_id: str, config: GAConfig, state: dict[str, Any] | None) -> None:
        live = _Live()
        self._live[job_id] = live
        self._queued += 1
        live.task = asyncio.get_running_loop().create_task(self._run(job_id, config, state, live))

    async def _call(self, fn: Callable[..., Any], *args: Any) -> Any:
        """Run ``fn`` in the pool; once more on a fresh pool if a worker died."""
        try:
            return await self._submit(fn, *args)
        except BrokenProcessPool:
            log.warning("a worker process died; running the generation again on a fresh pool")
            return await self._submit(fn, *args)  # a second death fails the job

    async def _submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        loop = asyncio.get_running_loop()
        executor = self._executor
        if executor is None:
            executor = self._executor = self._factory()
        try:
            return await loop.run_in_executor(executor, fn, *args)
        except BrokenProcessPool:
            self._replace(executor)
            raise

    def _replace(self, broken: Executor) -> None:
        """A new pool for a broken one (once, however many jobs saw it break)."""
        if self._executor is not broken:
            return  # another job already replaced it
        broken.shutdown(wait=False, cancel_futures=True)
        self._executor = self._factory()
        self.pool_restarts += 1
        self._warm(self._executor)

    async def _run(
        self, job_id: str, config: GAConfig, state: dict[str, Any] | None, live: _Live
    ) -> None:
        cfg_json = config.model_dump_json()
        status, reason, error, last = "failed", None, None, None
        acquired = False
        try:
            await self._slots.acquire()
            acquired = True
            self._queued -= 1
            live.running = True
            if live.cancel:
                status, reason = "cancelled", "cancelled"
                return
            await asyncio.to_thread(self.store.set_status, job_id, "running")
            t0 = time.monotonic()
            own_limit = math.inf if config.time_limit_s is None else config.time_limit_s
            if state is None:
                nxt, summary, reason = await self._call(worker.ga_initial, cfg_json)
                await self._record(job_id, summary, nxt)
                state, last = nxt, summary  # only what is stored counts
            while reason is None:
                if live.cancel:
                    reason = "cancelled"
                    break
                elapsed = time.monotonic() - t0
                if elapsed > own_limit:
                    reason = "time_limit"
                    break
                if elapsed > self.max_job_seconds:
                    reason = "max_job_seconds"
                    break
                nxt, summary, reason = await self._call(worker.ga_step, cfg_json, state)
                await self._record(job_id, summary, nxt)
                state, last = nxt, summary
            status = "cancelled" if reason == "cancelled" else "done"
            self._mean_job_s = 0.8 * self._mean_job_s + 0.2 * (time.monotonic() - t0)
        except asyncio.CancelledError:
            if live.cancel:  # cancelled by the user while queued
                status, reason = "cancelled", "cancelled"
            else:  # the server is stopping: the job stays resumable
                status, reason = "interrupted", "server stopped"
                raise
        except BrokenProcessPool:
            status, error = "failed", "a worker process died twice during the same generation"
        except StoreError as exc:  # nothing half-written: resumable from the last checkpoint
            log.error("job %s: the database refused a write: %s", job_id, exc)
            status, reason, error = "interrupted", "database error", str(exc)
        except Exception as exc:
            log.exception("job %s failed", job_id)
            status, error = "failed", f"{exc.__class__.__name__}: {exc}"
        finally:
            if not acquired:
                self._queued -= 1
            else:
                self._slots.release()
            self._live.pop(job_id, None)
            await self._finish(job_id, status, reason, error, last)

    async def _record(self, job_id: str, summary: dict[str, Any], state: dict[str, Any]) -> None:
        completed = time.time()
        await asyncio.to_thread(self.store.save_generation, job_id, summary, state)
        self._publish(
            job_id,
            {
                "type": "generation",
                "generation": summary["generation"],
                "summary": summary,
                "completed_at": completed,  # wall clock when the worker returned (live only)
            },
        )

    async def _finish(
        self,
        job_id: str,
        status: str,
        reason: str | None,
        error: str | None,
        last: dict[str, Any] | None,
    ) -> None:
        if last is None:
            try:
                stored = await asyncio.to_thread(self.store.generations_since, job_id, 0)
            except StoreError:
                stored = []
            last = stored[-1] if stored else None
        result = None if last is None else {"best": last}
        outcome = {"status": status, "stop_reason": reason, "error": error, "result": result}
        try:
            await asyncio.shield(
                asyncio.to_thread(
                    self.store.set_status,
                    job_id,
                    status,
                    stop_reason=reason,
                    error=error,
                    result=result,
                )
            )
        except StoreError as exc:  # keep the server up; remember it and write it later
            log.error("job %s: cannot record status %s yet: %s", job_id, status, exc)
            self._unsaved[job_id] = outcome
            if job_id not in self._retries and not self._stopping:
                task = asyncio.get_running_loop().create_task(self._persist_later(job_id))
                self._retries[job_id] = task
        self._publish(job_id, {"type": "terminal", **outcome})

    async def _persist_later(self, job_id: str, attempts: int = 1_000) -> None:
        """Write a refused outcome again until the store takes it (or ``attempts`` run out)."""
        try:
            for _ in range(attempts):
                await asyncio.sleep(self._retry_s)
                async with self._status_lock:
                    pending = self._unsaved.get(job_id)
                    if pending is None:
                        return  # resumed meanwhile
                    values = {k: v for k, v in pending.items() if k != "status"}
                    try:
                        await asyncio.to_thread(
                            self.store.set_status, job_id, pending["status"], **values
                        )
                    except StoreError:
                        continue
                    self._unsaved.pop(job_id, None)
                    log.info("job %s: status %s recorded", job_id, pending["status"])
                    return
        finally:
            self._retries.pop(job_id, None)
