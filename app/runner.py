"""The asynchronous job runner, generic over the job kind (:mod:`app.kinds`).

One asyncio task per job awaits ``loop.run_in_executor(executor, step, ...)``
generation by generation, so the event loop stays free while the numbers are
crunched in worker processes (or on a Dask cluster). Each generation is
written to the store (summary and checkpoint, one transaction) and only then
published to the job's subscribers. Cancellation is a flag checked between
generations.

Replicas: every job this runner holds has a lease in the store, renewed by
one heartbeat task every ``heartbeat_s``. With ``shared`` (several replicas
on one database) a second task takes over live jobs whose lease expired (a
replica died) and resumes them from their last checkpoint; a job's writes
are fenced by its lease, so it never runs on two replicas at once. A cancel
asked on another replica reaches the holder through the store at its next
heartbeat. Subscribers of a job that runs elsewhere are woken by PostgreSQL
``NOTIFY`` (:mod:`app.notify`) and by a poll of the store every ``poll_s``;
the stream then reads the new generations from the store.

Faults:

- a worker process that dies (killed, out of memory) breaks the pool: the
  pool is rebuilt and the generation that was lost is run once more from the
  same state (a generation is a pure function of it, so the result is the
  same); if the pool breaks again during that retry, the job fails. Every
  generation stored before stays intact. On Dask, the scheduler itself moves
  the task of a dead worker to another one.
- a Dask scheduler lost mid-run: the job ends ``interrupted``, resumable.
- a database that refuses a write (read-only, locked, full): nothing of that
  generation is stored (one transaction), the job ends ``interrupted`` with
  the error, resumable from its last checkpoint. If even that status cannot
  be written, it is kept in memory (:meth:`JobRunner.view` shows it) and
  written again every few seconds until the database takes it.
- graceful stop (:meth:`JobRunner.stop`): running jobs store the generation
  they are computing (within the grace period) and end ``interrupted``.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import os
import secrets
import socket
import time
from collections.abc import Callable
from concurrent.futures import Executor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, TypeVar

from pydantic import BaseModel

from app import worker
from app.executors import ExecutorLostError, is_killed_worker, make_executor
from app.job_status import JobStatus
from app.kinds import DEFAULT_KIND, JobKind, UnknownKindError, get_kind
from app.store import LeaseLostError, Store, StoreError
from core.optimisation import GenerationLoop

__all__ = [
    "JobNotResumableError",
    "JobRunner",
    "QueueFullError",
    "SubscriberLimitError",
    "default_replica_id",
    "make_executor",
]

log = logging.getLogger("suspension_studio.runner")

T = TypeVar("T")


#: The loop's stop reason when the server stops: the job stays resumable (interrupted).
_SERVER_STOPPED = "server stopped"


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


def default_replica_id() -> str:
    """``host:pid:random``: unique among the replicas sharing a database."""
    return f"{socket.gethostname()[:60]}:{os.getpid()}:{secrets.token_hex(3)}"


@dataclass
class _Live:
    """In-memory state of a job that has a task in this process."""

    kind: JobKind
    epoch: int | None
    task: asyncio.Task[None] | None = None
    cancel: bool = False
    stop: bool = False  # graceful shutdown: end interrupted after the current generation
    lost: bool = False  # another replica holds the lease now: write nothing more
    running: bool = False
    started: float = field(default_factory=time.monotonic)


class JobRunner:
    """Runs jobs of every registered kind, persists every generation, fans events out.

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
    replica_id : str, optional
        This runner's name in the leases (default :func:`default_replica_id`).
    shared : bool
        Other replicas share the store: take over expired leases, watch
        their jobs for our subscribers. Without it, jobs left live by a
        previous process are marked interrupted on start (one server).
    lease_s, heartbeat_s : float
        Lease length and renewal period.
    poll_s : float
        Period of the store poll for jobs that run on other replicas.
    max_kept_jobs : int, optional
        Prune the oldest finished jobs beyond it after each submission.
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
        replica_id: str | None = None,
        shared: bool = False,
        lease_s: float = 15.0,
        heartbeat_s: float | None = None,
        poll_s: float = 0.5,
        max_kept_jobs: int | None = None,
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
        self.replica_id = replica_id or default_replica_id()
        self.shared = shared
        self.lease_s = lease_s
        self.heartbeat_s = heartbeat_s if heartbeat_s is not None else lease_s / 3.0
        self.poll_s = poll_s
        self.max_kept_jobs = max_kept_jobs
        self._queue_len = subscriber_queue
        self._retry_s = status_retry_s
        self._live: dict[str, _Live] = {}
        self._subs: dict[str, set[asyncio.Queue[dict[str, Any]]]] = {}
        self._queued = 0
        self._mean_job_s = 5.0
        self._unsaved: dict[str, dict[str, Any]] = {}  # outcomes the store refused, retried
        self._retries: dict[str, asyncio.Task[None]] = {}
        self._status_lock = asyncio.Lock()
        self._background: list[asyncio.Task[None]] = []
        self._seen: dict[str, tuple[int, str]] = {}  # remote jobs' progress last looked at
        self._listener: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.stopping = asyncio.Event()
        self.pool_restarts = 0
        self.takeovers = 0
        self._stopping = False

    # lifecycle ---------------------------------------------------------------
    async def start(self) -> list[str]:
        """Start the pool and the lease tasks; on a single server, interrupt leftovers.

        Returns the ids of the jobs marked interrupted (none when ``shared``:
        other replicas' jobs are theirs; expired ones are taken over).
        """
        self._loop = asyncio.get_running_loop()
        interrupted: list[str] = []
        if not self.shared:
            interrupted = await asyncio.to_thread(self.store.mark_interrupted)
        self._executor = await asyncio.to_thread(self._factory)
        self._warm(self._executor)
        self._spawn(self._heartbeat_loop())
        if self.shared:
            self._spawn(self._takeover_loop())
            self._spawn(self._poll_loop())
            self._start_listener()
        return interrupted

    def _spawn(self, coro: Any) -> None:
        self._background.append(asyncio.get_running_loop().create_task(coro))

    def _start_listener(self) -> None:
        url = self.store.listen_url()
        if url is None:
            return
        from app.notify import PgListener

        loop = asyncio.get_running_loop()

        def on_event(job_id: str | None) -> None:
            with contextlib.suppress(RuntimeError):  # the loop closed meanwhile
                loop.call_soon_threadsafe(self._wake, job_id)

        self._listener = PgListener(url, on_event)
        self._listener.start()

    def _warm(self, executor: Executor) -> None:
        """Warm the workers in the background: imports and caches take a second."""
        loop = asyncio.get_running_loop()
        for _ in range(self.max_running):
            fut = loop.run_in_executor(executor, worker.warm_up)
            fut.add_done_callback(lambda f: f.cancelled() or f.exception())

    async def stop(self, grace_s: float = 0.0) -> None:
        """Stop: jobs end ``interrupted`` (resumable), the pool shuts down.

        Parameters
        ----------
        grace_s : float
            How long running jobs may take to finish and store the generation
            they are computing; then they are cancelled (the last stored
            generation is their checkpoint).
        """
        self._stopping = True
        self.stopping.set()  # streams close with 1012: reconnect elsewhere or later
        tasks = [lv.task for lv in self._live.values() if lv.task is not None]
        for lv in self._live.values():
            lv.stop = True
            if not lv.running and lv.task is not None:
                lv.task.cancel()
        if tasks and grace_s > 0:
            await asyncio.wait(tasks, timeout=grace_s)
        tasks += list(self._retries.values()) + self._background
        for t in tasks:
            t.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        if self._listener is not None:
            await asyncio.to_thread(self._listener.stop)
        if self._executor is not None:
            ex, self._executor = self._executor, None
            await asyncio.to_thread(ex.shutdown, wait=False, cancel_futures=True)

    @property
    def queued(self) -> int:
        """Jobs waiting for a slot."""
        return self._queued

    @property
    def executor(self) -> Executor | None:
        """The current executor (None before start and after stop)."""
        return self._executor

    # API ---------------------------------------------------------------------
    async def submit(self, config: BaseModel, *, kind: str = DEFAULT_KIND) -> str:
        """Queue a new job of ``kind``; returns its id."""
        k = get_kind(kind)
        if not isinstance(config, k.config_model):
            raise TypeError(f"a {kind} job needs a {k.config_model.__name__}")
        self._check_queue()
        job_id = await asyncio.to_thread(
            self.store.create_job,
            config.model_dump(mode="json"),
            seed=k.seed(config),
            vehicle=k.vehicle(config),
            kind=k.name,
            owner=self.replica_id,
            lease_s=self.lease_s,
        )
        self._launch(job_id, k, config, state=None, epoch=1)
        if self.max_kept_jobs is not None:
            try:
                pruned = await asyncio.to_thread(self.store.prune_jobs, self.max_kept_jobs)
            except StoreError as exc:
                log.warning("pruning old jobs failed: %s", exc)
            else:
                if pruned:
                    log.info("pruned %d old jobs (setting max_kept_jobs)", len(pruned))
        return job_id

    def _check_queue(self) -> None:
        if self._queued >= self.max_queued:
            wait = max(1, round(self._mean_job_s * (self._queued / self.max_running)))
            raise QueueFullError(wait, self.max_queued)

    async def resume(self, job_id: str) -> None:
        """Continue an interrupted job from its last checkpoint (on this replica)."""
        async with self._status_lock:  # one resume at a time; no status retry in between
            row = await asyncio.to_thread(self.store.get_job, job_id)
            if row is None:
                raise KeyError(job_id)
            job = self.view(row)
            if job["status"] != JobStatus.interrupted or job_id in self._live:
                raise JobNotResumableError(
                    f"job {job_id} is {job['status']}; only an interrupted job can be resumed"
                )
            self._check_queue()
            k = get_kind(job.get("kind"))
            config = k.config_model.model_validate(job["config"])
            ck = await asyncio.to_thread(self.store.checkpoint, job_id)
            if job_id in self._unsaved:  # the row is behind: bring it to interrupted first
                await asyncio.to_thread(self.store.set_status, job_id, JobStatus.interrupted)
                self._unsaved.pop(job_id, None)
            epoch = await asyncio.to_thread(
                self.store.resume_job, job_id, self.replica_id, self.lease_s
            )
            if epoch is None:  # another replica resumed it first
                raise JobNotResumableError(f"job {job_id} is no longer interrupted")
            self._launch(job_id, k, config, state=None if ck is None else ck["state"], epoch=epoch)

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

    async def cancel_anywhere(self, job_id: str) -> bool:
        """Cancel a job live here, or flag it for the replica that holds it.

        False when the job is live nowhere. The holder sees the flag at its
        next heartbeat (within ``heartbeat_s``).
        """
        if self.cancel(job_id):
            return True
        if not self.shared:
            return False
        return await asyncio.to_thread(self.store.request_cancel, job_id)

    def call_blocking(self, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """Run ``fn`` on the executor from a worker thread (sync routes); its result.

        Never call it on the event loop: it blocks until the call returns.
        """
        executor = self._executor
        if executor is None:
            raise RuntimeError("the runner is not started")
        return executor.submit(fn, *args, **kwargs).result()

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
                self._seen.pop(job_id, None)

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

    def _wake(self, job_id: str | None) -> None:
        """Another replica stored progress of ``job_id`` (None: maybe of any job)."""
        ids = list(self._subs) if job_id is None else [job_id]
        for j in ids:
            if j in self._subs:
                self._publish(j, {"type": "wake"})

    def _launch(
        self,
        job_id: str,
        kind: JobKind,
        config: BaseModel,
        state: dict[str, Any] | None,
        *,
        epoch: int | None,
    ) -> None:
        live = _Live(kind=kind, epoch=epoch)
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
            executor = self._executor = await asyncio.to_thread(self._factory)
        try:
            if getattr(executor, "splits_generations", False):
                # a Dask executor (DaskExecutor.fan_out): the generation's own steps run
                # here, its population's evaluation in chunks on the workers
                return await asyncio.to_thread(fn, *args, executor.fan_out)  # type: ignore[attr-defined]
            return await loop.run_in_executor(executor, fn, *args)
        except BrokenProcessPool:
            self._replace(executor)
            raise
        except ExecutorLostError:
            self._drop(executor)
            raise

    def _replace(self, broken: Executor) -> None:
        """A new pool for a broken one (once, however many jobs saw it break)."""
        if self._executor is not broken:
            return  # another job already replaced it
        broken.shutdown(wait=False, cancel_futures=True)
        self._executor = self._factory()
        self.pool_restarts += 1
        self._warm(self._executor)

    def _drop(self, lost: Executor) -> None:
        """Forget a lost executor; the next call builds a new one (reconnects)."""
        if self._executor is lost:
            self._executor = None
            loop = asyncio.get_running_loop()
            loop.run_in_executor(None, lambda: lost.shutdown(wait=False, cancel_futures=True))

    async def _run(
        self, job_id: str, config: BaseModel, state: dict[str, Any] | None, live: _Live
    ) -> None:
        kind = live.kind
        cfg_json = config.model_dump_json()
        status, reason, error, last = JobStatus.failed, None, None, None
        acquired = False
        owner = self.replica_id if live.epoch is not None else None
        fence: dict[str, Any] = {"owner": owner, "epoch": live.epoch}
        try:
            await self._slots.acquire()
            acquired = True
            self._queued -= 1
            live.running = True
            if live.cancel:
                status, reason = JobStatus.cancelled, "cancelled"
                return
            if live.stop:
                raise asyncio.CancelledError
            if not await asyncio.to_thread(
                self.store.set_status, job_id, JobStatus.running, **fence
            ):
                raise LeaseLostError(job_id)
            limit = kind.time_limit_s(config)
            # the one generation loop (core.optimisation.generations): this runner only
            # awaits each generation in the executor and stores it before the next
            loop: GenerationLoop[dict[str, Any], dict[str, Any]] = GenerationLoop(
                state=state,
                checks=(
                    lambda: "cancelled" if live.cancel else None,
                    lambda: _SERVER_STOPPED if live.stop else None,
                ),
                limits=(
                    (math.inf if limit is None else limit, "time_limit"),
                    (self.max_job_seconds, "max_job_seconds"),
                ),
            )
            while (what := loop.next()) is not None:
                if what == "start":
                    nxt, summary, why = await self._call(kind.initial, cfg_json)
                else:
                    nxt, summary, why = await self._call(kind.step, cfg_json, loop.state)
                await self._record(job_id, summary, nxt, live)
                loop.done(nxt, summary, why)  # only what is stored counts
                last = summary
            reason = loop.reason
            if reason == _SERVER_STOPPED:
                status = JobStatus.interrupted
                return
            status = JobStatus.cancelled if reason == "cancelled" else JobStatus.done
            self._mean_job_s = 0.8 * self._mean_job_s + 0.2 * loop.seconds
        except asyncio.CancelledError:
            if live.lost:
                pass
            elif live.cancel:  # cancelled by the user while queued
                status, reason = JobStatus.cancelled, "cancelled"
            else:  # the server is stopping: the job stays resumable
                status, reason = JobStatus.interrupted, "server stopped"
                raise
        except LeaseLostError:
            live.lost = True
            log.warning("job %s: lost its lease to another replica; stopped here", job_id)
        except BrokenProcessPool:
            status, error = (
                JobStatus.failed,
                "a worker process died twice during the same generation",
            )
        except ExecutorLostError as exc:
            log.error("job %s: the executor was lost: %s", job_id, exc)
            status, reason, error = JobStatus.interrupted, "executor lost", str(exc)
        except StoreError as exc:  # nothing half-written: resumable from the last checkpoint
            log.error("job %s: the database refused a write: %s", job_id, exc)
            status, reason, error = JobStatus.interrupted, "database error", str(exc)
        except Exception as exc:
            if is_killed_worker(exc):
                status, error = JobStatus.failed, f"Dask workers kept dying on this job: {exc}"
            else:
                log.exception("job %s failed", job_id)
                status, error = JobStatus.failed, f"{exc.__class__.__name__}: {exc}"
        finally:
            if not acquired:
                self._queued -= 1
            else:
                self._slots.release()
            self._live.pop(job_id, None)
            if live.lost:
                self._wake(job_id)  # its subscribers follow the new holder through the store
            else:
                await self._finish(job_id, status, reason, error, last, live)

    async def _record(
        self, job_id: str, summary: dict[str, Any], state: dict[str, Any], live: _Live
    ) -> None:
        completed = time.time()
        owner = self.replica_id if live.epoch is not None else None
        await asyncio.to_thread(
            self.store.save_generation, job_id, summary, state, owner=owner, epoch=live.epoch
        )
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
        status: JobStatus,
        reason: str | None,
        error: str | None,
        last: dict[str, Any] | None,
        live: _Live,
    ) -> None:
        if last is None:
            try:
                stored = await asyncio.to_thread(self.store.generations_since, job_id, 0)
            except StoreError:
                stored = []
            last = stored[-1] if stored else None
        result = None if last is None else {"best": last}
        outcome = {"status": status, "stop_reason": reason, "error": error, "result": result}
        fence: dict[str, Any] = {
            "owner": self.replica_id if live.epoch is not None else None,
            "epoch": live.epoch,
        }
        try:
            written = await asyncio.shield(
                asyncio.to_thread(
                    self.store.set_status,
                    job_id,
                    status,
                    stop_reason=reason,
                    error=error,
                    result=result,
                    **fence,
                )
            )
            if not written:
                log.warning("job %s: the lease moved on; outcome %s not recorded", job_id, status)
                self._wake(job_id)
                return
        except StoreError as exc:  # keep the server up; remember it and write it later
            log.error("job %s: cannot record status %s yet: %s", job_id, status, exc)
            self._unsaved[job_id] = {**outcome, "_fence": fence}
            if job_id not in self._retries and not self._stopping:
                task = asyncio.get_running_loop().create_task(self._persist_later(job_id))
                self._retries[job_id] = task
        if not self._stopping:  # when stopping, streams close with 1012 instead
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
                    values = {k: v for k, v in pending.items() if k not in ("status", "_fence")}
                    try:
                        await asyncio.to_thread(
                            self.store.set_status,
                            job_id,
                            pending["status"],
                            **values,
                            **pending["_fence"],
                        )
                    except StoreError:
                        continue
                    self._unsaved.pop(job_id, None)
                    log.info("job %s: status %s recorded", job_id, pending["status"])
                    return
        finally:
            self._retries.pop(job_id, None)

    # leases ------------------------------------------------------------------
    async def _heartbeat_loop(self) -> None:
        """Renew the leases of the jobs held here; act on lost leases and remote cancels."""
        while True:
            await asyncio.sleep(self.heartbeat_s)
            held = {j: lv.epoch for j, lv in self._live.items() if lv.epoch is not None}
            if not held:
                continue
            try:
                still, cancels = await asyncio.to_thread(
                    self.store.renew_leases, self.replica_id, self.lease_s, held
                )
            except StoreError as exc:
                log.warning("lease heartbeat refused by the database: %s", exc)
                continue
            for job_id, epoch in held.items():
                lv = self._live.get(job_id)
                if lv is None or lv.epoch != epoch:
                    continue  # ended or relaunched meanwhile
                if job_id not in still:
                    if not self.shared:
                        continue  # a single server: nobody else can hold it
                    log.warning("job %s: the lease was taken over by another replica", job_id)
                    lv.lost = True
                    if lv.task is not None:
                        lv.task.cancel()
                elif job_id in cancels:
                    self.cancel(job_id)

    async def _takeover_loop(self) -> None:
        """Adopt live jobs whose lease expired (their replica died) as slots allow."""
        while True:
            await asyncio.sleep(self.heartbeat_s * (0.75 + 0.5 * secrets.randbelow(1000) / 1000))
            if self._stopping:
                return
            free = self.max_running - len(self._live)
            if free <= 0:
                continue
            try:
                await self._take_over(free)
            except StoreError as exc:
                log.warning("lease sweep refused by the database: %s", exc)

    async def _take_over(self, free: int) -> list[str]:
        """One sweep: take up to ``free`` expired leases; the ids taken."""
        taken: list[str] = []
        for job_id in await asyncio.to_thread(self.store.expired_leases, limit=free):
            if job_id in self._live:
                continue
            row = await asyncio.to_thread(self.store.get_job, job_id)
            if row is None:
                continue
            try:
                kind = get_kind(row.get("kind"))
            except UnknownKindError:
                continue  # a newer replica's kind: leave it to one that knows it
            epoch = await asyncio.to_thread(
                self.store.take_lease, job_id, self.replica_id, self.lease_s
            )
            if epoch is None:
                continue  # another replica was faster
            ck = await asyncio.to_thread(self.store.checkpoint, job_id)
            try:
                config = kind.config_model.model_validate(row["config"])
            except ValueError as exc:
                await asyncio.to_thread(
                    self.store.set_status,
                    job_id,
                    JobStatus.failed,
                    error=f"stored config is invalid: {exc}",
                    owner=self.replica_id,
                    epoch=epoch,
                )
                continue
            log.warning(
                "job %s: lease of %s expired; taken over (epoch %d), resuming after generation %s",
                job_id,
                row.get("lease_owner"),
                epoch,
                None if ck is None else ck["generation"],
            )
            self.takeovers += 1
            self._launch(job_id, kind, config, None if ck is None else ck["state"], epoch=epoch)
            taken.append(job_id)
        return taken

    async def _poll_loop(self) -> None:
        """Wake subscribers of jobs running elsewhere when the store shows progress."""
        while True:
            await asyncio.sleep(self.poll_s)
            ids = [j for j in self._subs if j not in self._live]
            if not ids:
                continue
            try:
                progress = await asyncio.to_thread(self.store.progress, ids)
            except StoreError:
                continue
            for job_id, p in progress.items():
                if self._seen.get(job_id) != p:
                    self._seen[job_id] = p
                    self._wake(job_id)
