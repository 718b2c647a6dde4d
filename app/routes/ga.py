"""Jobs: submit (GA-LQR), list, inspect, cancel, resume, stream (every job kind).

The job routes answer for jobs of any kind (``kind`` in every answer) and
on any replica: a job running on another replica is cancelled through the
store and streamed from it.
"""

from __future__ import annotations

import asyncio
import contextlib
from typing import Annotated, Any

from fastapi import APIRouter, Body, Query, Request, WebSocket, WebSocketDisconnect
from pydantic import BaseModel

from app import limits
from app.close_codes import (
    WS_INTERNAL,
    WS_POLICY,
    WS_SERVICE_RESTART,
    WS_TRY_LATER,
    WS_UNKNOWN_JOB,
)
from app.deps import RunnerDep, SettingsDep, StoreDep
from app.errors import ApiError, error_responses
from app.job_status import JobStatus
from app.kinds import DEFAULT_KIND, UnknownKindError, get_kind
from app.runner import JobNotResumableError, JobRunner, QueueFullError, SubscriberLimitError
from app.schemas import CancelOut, JobDetailOut, JobListOut, JobOut
from app.settings import Settings
from app.store import Store, StoreError
from core.optimisation.ga import GAConfig

router = APIRouter(tags=["ga"], responses=error_responses(400, 401, 403, 413, 422, 503))


class _SlowClientError(Exception):
    """The client took no message within ``ws_send_timeout_s``."""


def _urls(request: Request, job_id: str) -> dict[str, str]:
    base = f"/api/ga/jobs/{job_id}"
    return {
        "self": base,
        "stream": f"{base}/stream",
        "cancel": f"{base}/cancel",
        "resume": f"{base}/resume",
    }


def _public(job: dict[str, Any], request: Request, runner: JobRunner) -> dict[str, Any]:
    job = runner.view(job)
    return {
        "id": job["id"],
        "kind": job.get("kind") or DEFAULT_KIND,
        "status": job["status"],
        "vehicle": job["vehicle"],
        "seed": job["seed"],
        "created_at": job["created_at"],
        "updated_at": job["updated_at"],
        "generations_done": job["generations_done"],
        "generations_total": (job["config"] or {}).get("generations"),
        "stop_reason": job["stop_reason"],
        "error": job["error"],
        "result": job["result"],
        "urls": _urls(request, job["id"]),
    }


def _get(store: Store, job_id: str) -> dict[str, Any]:
    job = store.get_job(job_id)
    if job is None:
        raise ApiError(404, f"no GA job {job_id}")
    return job


def _job_link(path: str, method: str) -> dict[str, Any]:
    ref = "#/paths/" + path.replace("/", "~1") + "/" + method
    return {"operationRef": ref, "parameters": {"job_id": "$response.body#/id"}}


#: OpenAPI links: a submitted job (of any kind) is read, cancelled and resumed by its id.
JOB_LINKS = {
    "GetJob": _job_link("/api/ga/jobs/{job_id}", "get"),
    "CancelJob": _job_link("/api/ga/jobs/{job_id}/cancel", "post"),
    "ResumeJob": _job_link("/api/ga/jobs/{job_id}/resume", "post"),
}


@router.post(
    "/ga/jobs",
    status_code=202,
    response_model=JobOut,
    responses={**error_responses(429), 202: {"description": "Queued", "links": JOB_LINKS}},
)
async def submit(
    request: Request,
    runner: RunnerDep,
    store: StoreDep,
    settings: SettingsDep,
    config: Annotated[GAConfig | None, Body()] = None,
) -> dict[str, Any]:
    """Start a GA run; an empty body runs the paper's quarter-car GA (Table 1)."""
    cfg = config or GAConfig()
    limits.check_ga_config(settings, cfg)
    return await queue_job(request, runner, store, cfg)


async def queue_job(
    request: Request, runner: JobRunner, store: Store, cfg: BaseModel, kind: str = DEFAULT_KIND
) -> dict[str, Any]:
    """Queue a checked config as a job of ``kind``: its answer, or 429 when the queue is full."""
    try:
        job_id = await runner.submit(cfg, kind=kind)
    except QueueFullError as exc:
        raise ApiError(
            429,
            f"{exc}; retry after {exc.retry_after} s",
            headers={"Retry-After": str(exc.retry_after)},
        ) from None
    job = await asyncio.to_thread(_get, store, job_id)
    return _public(job, request, runner)


@router.get("/ga/jobs", response_model=JobListOut)
def list_jobs(
    request: Request,
    store: StoreDep,
    runner: RunnerDep,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> dict[str, Any]:
    """A page of jobs, newest first."""
    items, total = store.list_jobs(limit=limit, offset=offset)
    return {
        "items": [_public(j, request, runner) for j in items],
        "total": total,
        "limit": limit,
        "offset": offset,
    }


@router.get("/ga/jobs/{job_id}", response_model=JobDetailOut, responses=error_responses(404))
def get_job(request: Request, job_id: str, store: StoreDep, runner: RunnerDep) -> dict[str, Any]:
    """Status, config, the history so far and the result."""
    job = _get(store, job_id)
    out = _public(job, request, runner)
    out["config"] = job["config"]
    out["history"] = store.generations_since(job_id, 0)
    return out


@router.post(
    "/ga/jobs/{job_id}/cancel",
    status_code=202,
    response_model=CancelOut,
    responses=error_responses(404, 409),
)
async def cancel(job_id: str, runner: RunnerDep, store: StoreDep) -> dict[str, Any]:
    """Stop a queued or running job (it ends as ``cancelled``), on whichever replica runs it."""
    job = await asyncio.to_thread(_get, store, job_id)
    if not await runner.cancel_anywhere(job_id):
        raise ApiError(409, f"job {job_id} is {job['status']}: nothing to cancel")
    return {"id": job_id, "status": "cancelling"}


@router.post(
    "/ga/jobs/{job_id}/resume",
    status_code=202,
    response_model=JobOut,
    responses=error_responses(404, 409, 429),
)
async def resume(
    request: Request, job_id: str, runner: RunnerDep, store: StoreDep, settings: SettingsDep
) -> dict[str, Any]:
    """Continue an interrupted job from its last checkpoint."""
    job = await asyncio.to_thread(_get, store, job_id)
    try:
        kind = get_kind(job.get("kind"))
    except UnknownKindError as exc:
        raise ApiError(409, str(exc)) from None
    if kind.check is not None:
        kind.check(settings, kind.config_model.model_validate(job["config"]))
    try:
        await runner.resume(job_id)
    except JobNotResumableError as exc:
        raise ApiError(409, str(exc)) from None
    except QueueFullError as exc:
        raise ApiError(429, str(exc), headers={"Retry-After": str(exc.retry_after)}) from None
    return _public(await asyncio.to_thread(_get, store, job_id), request, runner)


def _event(summary: dict[str, Any]) -> dict[str, Any]:
    return {"type": "generation", "generation": summary["generation"], "summary": summary}


@router.websocket("/ga/jobs/{job_id}/stream")
async def stream(websocket: WebSocket, job_id: str) -> None:
    """Stored generations from ``since`` on, then live ones, then one terminal message.

    Close codes: 1008 for a malformed ``since``, 4404 for an unknown job, 1013
    when the subscriber limits are reached, 1011 when the database fails,
    1012 when the server is shutting down (reconnect with ``since``)
    (4400 / 4401 / 4403 for a foreign Host / a missing token / a foreign
    Origin: app.security). A client that takes no message for
    ``ws_send_timeout_s`` is dropped. A job that runs on another replica is
    followed through the store (woken by PostgreSQL NOTIFY, or every
    ``stream_poll_s``); those generation messages also carry ``stored_at``.
    """
    app = websocket.app
    store: Store = app.state.store
    runner: JobRunner = app.state.runner
    settings: Settings = app.state.settings
    timeout = settings.ws_send_timeout_s
    await websocket.accept()
    raw = websocket.query_params.get("since", "0")
    if not raw.isdigit() or len(raw) > 9:
        await websocket.close(WS_POLICY, "since must be a non-negative integer")
        return
    since = int(raw)
    try:
        job = await asyncio.to_thread(store.get_job, job_id)
    except StoreError as exc:
        await websocket.close(WS_INTERNAL, _reason(f"database unavailable: {exc}"))
        return
    if job is None:
        await websocket.close(WS_UNKNOWN_JOB, _reason(f"unknown job {job_id}"))
        return
    try:
        queue = runner.subscribe(job_id)  # before reading the store: nothing falls in between
    except SubscriberLimitError as exc:
        await websocket.close(WS_TRY_LATER, _reason(str(exc)))
        return
    receiver = asyncio.create_task(_drain(websocket))
    try:
        await _serve_stream(
            websocket, store, runner, job_id, since, queue, receiver, timeout, settings
        )
    except (WebSocketDisconnect, RuntimeError, _SlowClientError):
        return
    except StoreError as exc:
        with contextlib.suppress(Exception):
            await asyncio.wait_for(
                websocket.close(WS_INTERNAL, _reason(f"database unavailable: {exc}")), timeout
            )
    finally:
        runner.unsubscribe(job_id, queue)
        receiver.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await receiver


async def _serve_stream(
    websocket: WebSocket,
    store: Store,
    runner: JobRunner,
    job_id: str,
    since: int,
    queue: asyncio.Queue[dict[str, Any]],
    receiver: asyncio.Task[None],
    timeout: float,
    settings: Settings,
) -> None:
    async def send(data: dict[str, Any]) -> None:
        try:
            await asyncio.wait_for(websocket.send_json(data), timeout)
        except TimeoutError:
            raise _SlowClientError from None

    last = since - 1
    for summ in await asyncio.to_thread(store.generations_since, job_id, since):
        await send(_event(summ))
        last = summ["generation"]
    row = await asyncio.to_thread(store.get_job, job_id)
    assert row is not None
    job = runner.view(row)
    if job["status"] in JobStatus.terminal() and not runner.is_live(job_id):
        await send(_terminal(job))
        await websocket.close()
        return

    async def from_store() -> bool:
        """Send what the store has beyond ``last``; True once the job is over."""
        nonlocal last
        for summ, stored_at in await asyncio.to_thread(
            store.generations_with_times, job_id, last + 1
        ):
            await send({**_event(summ), "stored_at": stored_at})
            last = summ["generation"]
        row = await asyncio.to_thread(store.get_job, job_id)
        if row is None:  # pruned meanwhile
            return True
        job = runner.view(row)
        if job["status"] in JobStatus.terminal() and not runner.is_live(job_id):
            await send(_terminal(job))
            return True
        return False

    stopping = asyncio.create_task(runner.stopping.wait())
    try:
        while True:
            get = asyncio.create_task(queue.get())
            # a job held by another replica (or by none, awaiting take-over) is followed
            # through the store: woken by NOTIFY, and polled as a safety net
            wait_s = None if runner.is_live(job_id) else settings.stream_poll_s
            done, _ = await asyncio.wait(
                {get, receiver, stopping}, timeout=wait_s, return_when=asyncio.FIRST_COMPLETED
            )
            if receiver in done:  # the client went away
                get.cancel()
                return
            if stopping in done:  # the server is going down: reconnect later / elsewhere
                get.cancel()
                await asyncio.wait_for(
                    websocket.close(WS_SERVICE_RESTART, "server restarting"), timeout
                )
                return
            if get not in done:
                get.cancel()
                if await from_store():
                    await websocket.close()
                    return
                continue
            ev = get.result()
            g = ev.get("generation")
            if ev["type"] == "wake":
                if await from_store():
                    await websocket.close()
                    return
            elif ev["type"] == "generation":
                assert isinstance(g, int)
                if g <= last:
                    continue
                if g > last + 1:  # events were dropped for a slow reader: replay
                    for summ in await asyncio.to_thread(store.generations_since, job_id, last + 1):
                        if summ["generation"] >= g:
                            break
                        await send(_event(summ))
                await send(ev)
                last = g
            else:
                for summ in await asyncio.to_thread(store.generations_since, job_id, last + 1):
                    await send(_event(summ))
                await send(ev)
                await websocket.close()
                return
    finally:
        stopping.cancel()


def _reason(text: str) -> str:
    """A close reason within the protocol's 123 bytes."""
    raw = text.encode()
    return text if len(raw) <= 123 else raw[:120].decode(errors="ignore") + "..."


async def _drain(websocket: WebSocket) -> None:
    """Read (and ignore) client messages until it disconnects."""
    with contextlib.suppress(WebSocketDisconnect, RuntimeError):
        while True:
            msg = await websocket.receive()
            if msg["type"] == "websocket.disconnect":
                return


def _terminal(job: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "terminal",
        "status": job["status"],
        "stop_reason": job["stop_reason"],
        "error": job["error"],
        "result": job["result"],
    }
