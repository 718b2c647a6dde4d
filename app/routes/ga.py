"""GA-LQR jobs: submit, list, inspect, cancel, resume, stream."""

from __future__ import annotations

import asyncio
import contextlib
from typing import Annotated, Any

from fastapi import APIRouter, Body, Query, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import JSONResponse

from app.deps import RunnerDep, StoreDep
from app.errors import ApiError
from app.runner import JobNotResumableError, JobRunner, QueueFullError
from app.store import TERMINAL_STATUSES, Store
from core.ga_config import GAConfig

router = APIRouter(tags=["ga"])

#: WebSocket close codes (4000-4999 are the application's).
WS_POLICY = 1008
WS_UNKNOWN_JOB = 4404


def _urls(request: Request, job_id: str) -> dict[str, str]:
    base = f"/api/ga/jobs/{job_id}"
    return {
        "self": base,
        "stream": f"{base}/stream",
        "cancel": f"{base}/cancel",
        "resume": f"{base}/resume",
    }


def _public(job: dict[str, Any], request: Request) -> dict[str, Any]:
    return {
        "id": job["id"],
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


@router.post("/ga/jobs", status_code=202)
async def submit(
    request: Request,
    runner: RunnerDep,
    store: StoreDep,
    config: Annotated[GAConfig | None, Body()] = None,
) -> JSONResponse:
    """Start a GA run; an empty body runs the paper's quarter-car GA (Table 1)."""
    cfg = config or GAConfig()
    try:
        job_id = await runner.submit(cfg)
    except QueueFullError as exc:
        raise ApiError(
            429,
            f"{exc}; retry after {exc.retry_after} s",
            headers={"Retry-After": str(exc.retry_after)},
        ) from None
    job = await asyncio.to_thread(_get, store, job_id)
    return JSONResponse(_public(job, request), status_code=202)


@router.get("/ga/jobs")
def list_jobs(
    request: Request,
    store: StoreDep,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    offset: Annotated[int, Query(ge=0, le=10**9)] = 0,
) -> dict[str, Any]:
    """A page of jobs, newest first."""
    items, total = store.list_jobs(limit=limit, offset=offset)
    return {
        "items": [_public(j, request) for j in items],
        "total": total,
        "limit": limit,
        "offset": offset,
    }


@router.get("/ga/jobs/{job_id}")
def get_job(request: Request, job_id: str, store: StoreDep) -> dict[str, Any]:
    """Status, config, the history so far and the result."""
    job = _get(store, job_id)
    out = _public(job, request)
    out["config"] = job["config"]
    out["history"] = store.generations_since(job_id, 0)
    return out


@router.post("/ga/jobs/{job_id}/cancel", status_code=202)
async def cancel(job_id: str, runner: RunnerDep, store: StoreDep) -> dict[str, Any]:
    """Stop a queued or running job (it ends as ``cancelled``)."""
    job = await asyncio.to_thread(_get, store, job_id)
    if not runner.cancel(job_id):
        raise ApiError(409, f"job {job_id} is {job['status']}: nothing to cancel")
    return {"id": job_id, "status": "cancelling"}


@router.post("/ga/jobs/{job_id}/resume", status_code=202)
async def resume(
    request: Request, job_id: str, runner: RunnerDep, store: StoreDep
) -> dict[str, Any]:
    """Continue an interrupted job from its last checkpoint."""
    await asyncio.to_thread(_get, store, job_id)
    try:
        await runner.resume(job_id)
    except JobNotResumableError as exc:
        raise ApiError(409, str(exc)) from None
    except QueueFullError as exc:
        raise ApiError(429, str(exc), headers={"Retry-After": str(exc.retry_after)}) from None
    return _public(await asyncio.to_thread(_get, store, job_id), request)


def _event(summary: dict[str, Any]) -> dict[str, Any]:
    return {"type": "generation", "generation": summary["generation"], "summary": summary}


@router.websocket("/ga/jobs/{job_id}/stream")
async def stream(websocket: WebSocket, job_id: str) -> None:
    """Stored generations from ``since`` on, then live ones, then one terminal message.

    Close codes: 1008 for a malformed ``since``, 4404 for an unknown job.
    """
    app = websocket.app
    store: Store = app.state.store
    runner: JobRunner = app.state.runner
    await websocket.accept()
    raw = websocket.query_params.get("since", "0")
    if not raw.isdigit() or len(raw) > 9:
        await websocket.close(WS_POLICY, "since must be a non-negative integer")
        return
    since = int(raw)
    job = await asyncio.to_thread(store.get_job, job_id)
    if job is None:
        await websocket.close(WS_UNKNOWN_JOB, f"unknown job {job_id}")
        return
    queue = runner.subscribe(job_id)  # before reading the store: nothing falls in between
    receiver = asyncio.create_task(_drain(websocket))
    last = since - 1
    try:
        for summ in await asyncio.to_thread(store.generations_since, job_id, since):
            await websocket.send_json(_event(summ))
            last = summ["generation"]
        job = await asyncio.to_thread(store.get_job, job_id)
        assert job is not None
        if job["status"] in TERMINAL_STATUSES and not runner.is_live(job_id):
            await websocket.send_json(_terminal(job))
            await websocket.close()
            return
        while True:
            get = asyncio.create_task(queue.get())
            done, _ = await asyncio.wait({get, receiver}, return_when=asyncio.FIRST_COMPLETED)
            if receiver in done:  # the client went away
                get.cancel()
                return
            ev = get.result()
            g = ev.get("generation")
            if ev["type"] == "generation":
                assert isinstance(g, int)
                if g <= last:
                    continue
                if g > last + 1:  # events were dropped for a slow reader: replay
                    for summ in await asyncio.to_thread(store.generations_since, job_id, last + 1):
                        if summ["generation"] >= g:
                            break
                        await websocket.send_json(_event(summ))
                await websocket.send_json(ev)
                last = g
            else:
                for summ in await asyncio.to_thread(store.generations_since, job_id, last + 1):
                    await websocket.send_json(_event(summ))
                await websocket.send_json(ev)
                await websocket.close()
                return
    except (WebSocketDisconnect, RuntimeError):
        return
    finally:
        runner.unsubscribe(job_id, queue)
        receiver.cancel()
        with contextlib.suppress(asyncio.CancelledError, Exception):
            await receiver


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
