"""Where the heavy work runs: a spawn process pool (default), threads, or Dask.

Every executor is a ``concurrent.futures.Executor`` that runs the worker
functions of :mod:`app.worker` (and, through :func:`offload`, any importable
engine function):

- ``process``: a spawn-context ``ProcessPoolExecutor`` of ``workers``
  processes on this machine (the embedded default);
- ``thread``: a thread pool (tests);
- ``dask``: a Dask cluster at ``dask_scheduler`` (``tcp://host:8786``);
  the same functions, pickled by name, run on its workers;
- ``dask-local``: a ``LocalCluster`` of ``workers`` single-threaded worker
  processes on loopback, its dashboard on 127.0.0.1 only.

Dask moves a task whose worker died to another worker (up to
``distributed.scheduler.allowed-failures`` deaths, then ``KilledWorker``);
a task is a pure function of its arguments, so the result is unchanged.
When the scheduler connection is lost, pending calls fail with
:class:`ExecutorLostError`, which the runner turns into ``interrupted``
(resumable) jobs.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import threading
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from typing import TYPE_CHECKING, Any, TypeVar

if TYPE_CHECKING:
    from fastapi import Request

__all__ = [
    "WORKER_BLAS_THREADS",
    "DaskExecutor",
    "ExecutorLostError",
    "ExecutorUnavailableError",
    "is_killed_worker",
    "make_executor",
    "offload",
]

T = TypeVar("T")

#: BLAS threads in each worker process. The engine's products are many small
#: matrices; with one worker per core, more BLAS threads only oversubscribe
#: the cores (measured: half-car GA 4.1 s -> 3.1 s with one thread).
WORKER_BLAS_THREADS = "1"
_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


class ExecutorUnavailableError(RuntimeError):
    """The executor cannot be built (a Dask scheduler that does not answer...)."""


class ExecutorLostError(RuntimeError):
    """The executor went away while a call was pending (the Dask scheduler was lost)."""


def _single_blas() -> None:
    for var in _BLAS_VARS:
        os.environ.setdefault(var, WORKER_BLAS_THREADS)


def limit_blas_threads() -> int:
    """One BLAS thread in this process (the API's), unless ``OPENBLAS_NUM_THREADS`` says more.

    The environment variables act only before a BLAS library is loaded, and this
    process loaded numpy's and scipy's OpenBLAS on import; threadpoolctl sets
    the limit of the loaded libraries at run time. A request's products are tiny
    (a 14 x 14 matrix exponential): a second thread only wakes and waits, and
    on a busy machine it waits for a core. Measured in process on the default
    simulate request: 15.9-22.6 ms p50 with two threads, 8.7 ms with one, while
    the machine ran other work.

    Returns
    -------
    int
        The thread limit now in force.
    """
    from threadpoolctl import threadpool_limits

    n = int(os.environ.get("OPENBLAS_NUM_THREADS", WORKER_BLAS_THREADS))
    threadpool_limits(limits=n, user_api="blas")
    return n


def is_killed_worker(exc: BaseException) -> bool:
    """Dask gave up on a task whose workers kept dying (``distributed.KilledWorker``)."""
    return type(exc).__name__ == "KilledWorker"


class DaskExecutor(Executor):
    """A ``concurrent.futures.Executor`` on a Dask ``Client``.

    Unlike ``Client.get_executor()``, a call whose Dask future is cancelled
    or lost (the scheduler went away) fails with :class:`ExecutorLostError`
    instead of being cancelled, so an awaiting coroutine can tell it from
    its own cancellation.

    Parameters
    ----------
    client : distributed.Client
    cluster : distributed.LocalCluster, optional
        Closed with the executor (``dask-local``).
    chunk_min : int
        A generation is split across the workers in chunks of at least this
        many candidates (:meth:`fan_out`); 0: each generation goes to one
        worker whole.
    """

    def __init__(self, client: Any, cluster: Any | None = None, *, chunk_min: int = 0) -> None:
        self.client = client
        self.cluster = cluster
        self.chunk_min = chunk_min
        self.chunks_sent = 0
        self._pending: set[Any] = set()
        self._lock = threading.Lock()
        self._closed = False

    @property
    def scheduler_address(self) -> str:
        """The scheduler's address (``tcp://127.0.0.1:PORT``)."""
        return str(self.client.scheduler.address)

    @property
    def dashboard_link(self) -> str | None:
        """The Dask dashboard's URL, if it is served (needs bokeh)."""
        try:
            return str(self.client.dashboard_link)
        except Exception:
            return None

    @property
    def splits_generations(self) -> bool:
        """Whether a generation's candidates are spread over the workers in chunks."""
        return self.chunk_min > 0

    def n_workers(self) -> int:
        """Workers the scheduler knows of now (at least 1)."""
        try:
            return max(1, len(self.client.scheduler_info().get("workers", {})))
        except Exception:
            return 1

    def fan_out(self, fn: Callable[[str, Any], T], config_json: str, rows: Any) -> list[T]:
        """``fn(config_json, chunk)`` for consecutive chunks of ``rows``, one per worker.

        As many chunks as workers, each of at least ``chunk_min`` rows (one
        chunk, run on one worker, for a small generation); blocks until all
        are done and returns their results in order. A chunk whose worker
        dies is rerun by Dask elsewhere; a lost scheduler raises
        :class:`ExecutorLostError`, as :meth:`submit` does.
        """
        from core.optimisation import split_rows

        n = int(getattr(rows, "shape", (len(rows),))[0])
        k = max(1, min(self.n_workers(), n // max(self.chunk_min, 1)))
        futures = [self.submit(fn, config_json, part) for part in split_rows(rows, k)]
        self.chunks_sent += len(futures)
        return [f.result() for f in futures]

    def submit(self, fn: Callable[..., T], /, *args: Any, **kwargs: Any) -> cf.Future[T]:
        """Run ``fn(*args, **kwargs)`` on a Dask worker."""
        if self._closed:
            raise RuntimeError("cannot schedule new futures after shutdown")
        out: cf.Future[T] = cf.Future()
        try:
            dfut = self.client.submit(fn, *args, pure=False, **kwargs)
        except Exception as exc:  # the client is closed or disconnected
            out.set_exception(ExecutorLostError(f"the Dask scheduler is unavailable: {exc}"))
            return out
        with self._lock:
            self._pending.add(dfut)  # a released Dask future cancels its task

        def done(f: Any) -> None:
            with self._lock:
                self._pending.discard(f)
            if out.done():
                return
            try:
                status = f.status
                if status == "finished":
                    out.set_result(f.result())
                elif status == "error":
                    exc = f.exception()
                    out.set_exception(exc if exc is not None else RuntimeError("task failed"))
                else:  # cancelled / lost: the scheduler connection went away
                    out.set_exception(
                        ExecutorLostError(f"the Dask scheduler lost the task ({status})")
                    )
            except BaseException as exc:  # CancelledError and friends
                if not out.done():
                    out.set_exception(ExecutorLostError(f"the Dask task was lost: {exc!r}"))

        dfut.add_done_callback(done)
        return out

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Close the client (and the local cluster)."""
        if self._closed:
            return
        self._closed = True
        with self._lock:
            pending = list(self._pending)
            self._pending.clear()
        if cancel_futures and pending:
            with contextlib.suppress(Exception):
                self.client.cancel(pending)
        with contextlib.suppress(Exception):
            self.client.close(timeout=5 if wait else 2)
        if self.cluster is not None:
            with contextlib.suppress(Exception):
                self.cluster.close(timeout=10 if wait else 5)


def _dask_client(address: str, timeout_s: float) -> Any:
    try:
        from distributed import Client
    except ImportError as exc:  # pragma: no cover - distributed is a dependency
        raise ExecutorUnavailableError(f"Dask is not installed: {exc}") from exc
    try:
        return Client(address, timeout=f"{timeout_s}s", set_as_default=False)  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError) as exc:
        raise ExecutorUnavailableError(
            f"cannot reach the Dask scheduler at {address} within {timeout_s:g} s "
            f"(setting dask_scheduler): {exc}"
        ) from exc


def _local_cluster(workers: int, chunk_min: int) -> DaskExecutor:
    from distributed import Client, LocalCluster

    _single_blas()  # the nanny spawns workers with this process's environment
    cluster = LocalCluster(  # type: ignore[no-untyped-call]
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        scheduler_port=0,
        dashboard_address="127.0.0.1:0",
        worker_dashboard_address="127.0.0.1:0",
    )
    client = Client(cluster, set_as_default=False)  # type: ignore[no-untyped-call]
    return DaskExecutor(client, cluster, chunk_min=chunk_min)


def make_executor(
    kind: str,
    workers: int,
    *,
    dask_scheduler: str | None = None,
    dask_timeout_s: float = 10.0,
    dask_chunk_min: int = 0,
) -> Executor:
    """The executor named ``kind`` (``process``, ``thread``, ``dask``, ``dask-local``).

    Spawned workers start a fresh interpreter with this process's
    environment, so the BLAS thread count is set here, before they import
    numpy (a variable the user set explicitly wins). ``dask_chunk_min``: see
    :class:`DaskExecutor` ``chunk_min``.

    Raises
    ------
    ExecutorUnavailableError
        ``dask`` without a scheduler, or one that does not answer in ``dask_timeout_s``.
    """
    if kind == "thread":
        return ThreadPoolExecutor(max_workers=workers, thread_name_prefix="ga")
    if kind == "dask":
        if not dask_scheduler:
            raise ExecutorUnavailableError(
                "executor dask needs a scheduler address (setting dask_scheduler)"
            )
        return DaskExecutor(_dask_client(dask_scheduler, dask_timeout_s), chunk_min=dask_chunk_min)
    if kind == "dask-local":
        return _local_cluster(workers, dask_chunk_min)
    _single_blas()
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


def offload(request: Request, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Run an engine function on the service's executor and wait for its result.

    For the request path's heavy studies (Monte Carlo, sensitivity) from a
    *sync* route (it blocks its thread-pool thread, never the event loop):
    ``study = offload(request, monte_carlo, params, K, uncertainty=u, road=r, grid=g)``.
    ``fn`` must be importable by name (a module-level function) and its
    arguments and result picklable. On the embedded default this is the
    spawn process pool of the GA; with ``--executor dask`` the Dask cluster.
    """
    runner = request.app.state.runner
    result: T = runner.call_blocking(fn, *args, **kwargs)
    return result
