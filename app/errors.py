"""One JSON error shape for every error response.

``{"error": {"status": 422, "code": "validation_error", "message": "...",
"details": [{"loc": ["body", "params", "sprung_mass"], "msg": "..."}]}}``
"""

from __future__ import annotations

import logging
import re
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field, ValidationError
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import Receive, Scope, Send

from app.store import StoreError
from core.base import EngineError
from core.models import VEHICLES

__all__ = [
    "ApiError",
    "ErrorResponse",
    "engine_error_details",
    "error_body",
    "error_responses",
    "install_error_handlers",
    "refuse",
    "validation_details",
]

log = logging.getLogger("suspension_studio.api")

_CODES = {
    400: "bad_request",
    401: "unauthorized",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "payload_too_large",
    415: "unsupported_media_type",
    422: "validation_error",
    429: "too_many_requests",
    500: "internal_error",
    503: "service_unavailable",
}


_DESCRIPTIONS = {
    400: "Malformed request (body not JSON, or nested deeper than max_json_depth)",
    401: "Missing or wrong access token",
    403: "Cross-origin request refused",
    404: "No such resource",
    409: "The resource is not in a state that allows this",
    413: "Request body larger than max_body_bytes",
    422: "Invalid input or a limit exceeded; the message names the field and the limit",
    429: "The job queue is full; retry after Retry-After seconds",
    503: "The database is unavailable (read-only, locked or full)",
}


class ErrorDetail(BaseModel):
    """One field error."""

    loc: list[str | int] = Field(description="Where: ['body', 'params', 'sprung_mass']")
    msg: str
    type: str


class ErrorInfo(BaseModel):
    """The error itself."""

    status: int
    code: str = Field(description="Machine-readable: validation_error, limit_exceeded, ...")
    message: str = Field(description="Readable; names the field and the limit")
    details: list[ErrorDetail]


class ErrorResponse(BaseModel):
    """The one error shape of every 4xx and 5xx answer."""

    error: ErrorInfo


def error_responses(*statuses: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI ``responses`` documenting ``statuses`` with the error shape."""
    return {
        s: {"model": ErrorResponse, "description": _DESCRIPTIONS.get(s, "Error")} for s in statuses
    }


class ApiError(Exception):
    """An error with a status, a code and a message for the client."""

    def __init__(
        self,
        status: int,
        message: str,
        *,
        code: str | None = None,
        details: list[dict[str, Any]] | None = None,
        headers: dict[str, str] | None = None,
    ) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.code = code or _CODES.get(status, "error")
        self.details = details or []
        self.headers = headers or {}


def error_body(
    status: int, message: str, code: str | None = None, details: list[dict[str, Any]] | None = None
) -> dict[str, Any]:
    """The error shape."""
    return {
        "error": {
            "status": status,
            "code": code or _CODES.get(status, "error"),
            "message": message,
            "details": details or [],
        }
    }


#: Field errors listed in one answer at most (the message counts the rest).
MAX_DETAILS = 50


def validation_details(errors: Any, prefix: tuple[str | int, ...] = ()) -> list[dict[str, Any]]:
    """pydantic errors as ``[{"loc", "msg", "type"}]`` with a location prefix."""
    out = []
    for e in list(errors)[:MAX_DETAILS]:
        loc = [*prefix, *e.get("loc", ())]
        # a body is one of the vehicles' (app.vehicle_schemas): the union's tag is no field
        if len(loc) > 1 and loc[0] == "body" and loc[1] in VEHICLES:
            del loc[1]
        out.append(
            {
                "loc": [str(x) if not isinstance(x, int) else x for x in loc],
                "msg": str(e.get("msg", "")),
                "type": str(e.get("type", "")),
            }
        )
    return out


def _summary(details: list[dict[str, Any]], total: int | None = None) -> str:
    parts = []
    for d in details[:5]:
        where = ".".join(str(x) for x in d["loc"] if x not in ("body", "query", "path"))
        parts.append(f"{where}: {d['msg']}" if where else d["msg"])
    n = len(details) if total is None else total
    more = f" (+{n - 5} more)" if n > 5 else ""
    return "; ".join(parts) + more


async def refuse(
    scope: Scope,
    receive: Receive,
    send: Send,
    status: int,
    message: str,
    *,
    code: str | None = None,
    details: list[dict[str, Any]] | None = None,
    headers: dict[str, str] | None = None,
) -> None:
    """Answer a raw ASGI request with the one error shape (for middleware)."""
    response = JSONResponse(
        error_body(status, message, code, details), status_code=status, headers=headers
    )
    await response(scope, receive, send)


def engine_error_details(exc: EngineError) -> list[dict[str, Any]]:
    """An engine error's field errors, located under ``body``."""
    if exc.details:
        return [
            {
                "loc": ["body", *d.get("loc", [])],  # type: ignore[misc]
                "msg": str(d.get("msg", "")),
                "type": str(d.get("type", "")),
            }
            for d in exc.details
        ]
    kind = type(exc).__name__
    return [{"loc": ["body", *exc.loc], "msg": str(exc), "type": kind}]


def _allowed_methods(app: FastAPI, scope: Scope) -> list[str]:
    """The methods the OpenAPI document declares for this path (what a 405's Allow lists)."""
    table = getattr(app.state, "allow_table", None)
    if table is None:
        table = []
        for template, ops in app.openapi().get("paths", {}).items():
            pattern = re.sub(r"\\{[^/]+?\\}", "[^/]+", re.escape(template))
            table.append((re.compile(f"^{pattern}$"), [m.upper() for m in ops]))
        app.state.allow_table = table
    path = scope.get("path", "")
    methods: set[str] = set()
    for rx, ms in table:
        if rx.match(path):
            methods |= set(ms)
    order = ["GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"]
    return [m for m in order if m in methods]


def install_error_handlers(app: FastAPI) -> None:
    """Route every error through the one shape."""

    @app.exception_handler(ApiError)
    async def _api(_: Request, exc: ApiError) -> JSONResponse:
        return JSONResponse(
            error_body(exc.status, exc.message, exc.code, exc.details),
            status_code=exc.status,
            headers=exc.headers,
        )

    @app.exception_handler(RequestValidationError)
    async def _validation(_: Request, exc: RequestValidationError) -> JSONResponse:
        details = validation_details(exc.errors())
        msg = _summary(details, len(exc.errors()))
        return JSONResponse(error_body(422, msg, details=details), status_code=422)

    @app.exception_handler(ValidationError)
    async def _pyd(_: Request, exc: ValidationError) -> JSONResponse:
        details = validation_details(exc.errors(), ("body",))
        msg = _summary(details, len(exc.errors()))
        return JSONResponse(error_body(422, msg, details=details), status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        headers = dict(getattr(exc, "headers", None) or {})
        if exc.status_code == 405:
            headers["Allow"] = ", ".join(_allowed_methods(app, request.scope))
        return JSONResponse(
            error_body(exc.status_code, str(exc.detail)),
            status_code=exc.status_code,
            headers=headers,
        )

    @app.exception_handler(StoreError)
    async def _store(_: Request, exc: StoreError) -> JSONResponse:
        log.error("store error: %s", exc)
        return JSONResponse(error_body(503, str(exc)), status_code=503)

    @app.exception_handler(EngineError)
    async def _located(_: Request, exc: EngineError) -> JSONResponse:
        details = engine_error_details(exc)
        where = ".".join(str(x) for x in exc.loc)
        msg = str(exc)
        if where and not msg.startswith(where) and not exc.details:
            msg = f"{where}: {msg}"
        return JSONResponse(
            error_body(422, msg, code="model_error", details=details), status_code=422
        )

    @app.exception_handler(ValueError)
    async def _engine(_: Request, exc: ValueError) -> JSONResponse:
        # the engine's typed errors (ModelError, DesignError, ...) are ValueErrors
        return JSONResponse(error_body(422, str(exc), code="model_error"), status_code=422)

    @app.exception_handler(Exception)
    async def _unexpected(_: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error")
        return JSONResponse(
            error_body(500, "internal error; the server log has the details"), status_code=500
        )
