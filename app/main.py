"""The FastAPI application factory."""

from __future__ import annotations

import asyncio
import copy
import functools
import gzip
import hashlib
import threading
from collections.abc import AsyncIterator, Callable
from concurrent.futures import Executor
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import Depends, FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.routing import Match, Route
from starlette.types import Scope

from app import limits
from app.body_limits import BodyLimitMiddleware
from app.compression import GZipWhenAccepted
from app.errors import error_body, error_responses, install_error_handlers
from app.executors import limit_blas_threads, make_executor
from app.routes import analysis, controllers, designs, ga, meta, models, pareto, simulate
from app.runner import JobRunner
from app.security import OPEN_API_PATHS, SecurityMiddleware, TrustedHostMiddleware
from app.settings import Settings
from app.store import Store, StoreLimitError
from app.strict_body import strict_json_body
from core import __version__
from core.warmup import warm_up

__all__ = ["STATIC_DIR", "create_app"]

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


def _plotly_js() -> Path:
    import plotly

    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


def create_app(
    settings: Settings | None = None, *, executor_factory: Callable[[], Executor] | None = None
) -> FastAPI:
    """Build the app: API routers under ``/api``, the dashboard at ``/``.

    Middleware, outermost first: :class:`~app.security.TrustedHostMiddleware`
    (400 / close 4400 for a Host not in ``allowed_hosts``), CORS (only if
    ``cors_origins`` is set), then :class:`~app.security.SecurityMiddleware`
    (headers, Origin, token), then :class:`~app.body_limits.BodyLimitMiddleware`
    (413 / 400 / 408 before parsing).

    Shutdown (SIGTERM, Ctrl-C): uvicorn closes the WebSockets with 1012,
    then running jobs get ``shutdown_timeout_s`` to store the generation they
    are computing and end ``interrupted``.

    Parameters
    ----------
    settings : Settings, optional
    executor_factory : callable, optional
        Any ``concurrent.futures.Executor`` factory for the generations
        (default: ``settings.executor``: a spawn-context process pool of
        ``settings.workers``, or Dask).
    """
    settings = settings or Settings()

    def default_factory() -> Executor:
        return make_executor(
            settings.executor,
            settings.workers,
            dask_scheduler=settings.dask_scheduler,
            dask_timeout_s=settings.dask_connect_timeout_s,
            dask_chunk_min=settings.dask_chunk_min,
        )

    factory = executor_factory or default_factory
    bundle = _VendoredFile(_plotly_js())

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        limit_blas_threads()  # the requests' products are small: one BLAS thread
        store = Store(
            settings.db,
            busy_timeout_s=settings.db_busy_timeout_s,
            max_designs=settings.max_designs,
            max_kept_jobs=settings.max_kept_jobs,
        )
        runner = JobRunner(
            store,
            factory,
            max_running=settings.running_jobs,
            max_queued=settings.max_queued_jobs,
            max_subscribers_per_job=settings.max_subscribers_per_job,
            max_subscribers=settings.max_subscribers,
            max_job_seconds=settings.max_job_seconds,
            replica_id=settings.replica_id,
            shared=settings.shared,
            lease_s=settings.lease_s,
            heartbeat_s=settings.heartbeat,
            poll_s=settings.stream_poll_s,
            max_kept_jobs=settings.max_kept_jobs,
        )
        app.state.store = store
        app.state.runner = runner
        try:
            app.state.interrupted_on_start = await runner.start()
        except BaseException:
            await runner.stop()
            store.close()
            raise
        # the kernel's compiled loops (numba's disk cache, ~0.2 s; a first
        # install compiles them) load in the background, not in the first request
        warm = threading.Thread(target=warm_up, name="warm-kernel", daemon=True)
        warm.start()
        # likewise Plotly.js's hash and gzip (~0.5 s once per process)
        threading.Thread(target=bundle.prepare, name="gzip-plotly", daemon=True).start()
        # the OpenAPI document is built before the first request, not by it (about 2 s
        # once per process: the per-vehicle bodies are large)
        await asyncio.to_thread(app.openapi)
        try:
            yield
        finally:
            await runner.stop(grace_s=settings.shutdown_timeout_s)
            store.close()

    app = FastAPI(
        title="Suspension Studio",
        version=__version__,
        description="Active suspension design for heavy vehicles: models, FSFB, LQR, GA-LQR.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    install_error_handlers(app)

    @app.exception_handler(StoreLimitError)
    async def _store_full(_: Request, exc: StoreLimitError) -> JSONResponse:
        return JSONResponse(error_body(409, str(exc), code="store_limit"), status_code=409)

    # every operation documents the error shape for what any of them may answer: body
    # limits (400, 413), the token (401), the Origin check (403), validation (422), the
    # database (503), a controller or job reference (404, 409); routes add their own.
    # Every body is also validated strictly (JSON types as the schema says).
    strict = [Depends(strict_json_body)]
    app.include_router(
        meta.router, prefix="/api", responses=error_responses(400, 413), dependencies=strict
    )
    for r in (
        models.router,
        simulate.router,
        ga.router,
        designs.router,
        analysis.router,
        pareto.router,
    ):
        app.include_router(
            r,
            prefix="/api",
            responses=error_responses(400, 401, 403, 404, 409, 413, 422, 503),
            dependencies=strict,
        )
    app.include_router(controllers.router, prefix="/api", dependencies=strict)

    # answers of 1 kB or more go out gzip-compressed to a client that accepts it (JSON shrinks
    # about 3x); an answer already encoded (the pre-compressed Plotly.js) passes unchanged
    app.add_middleware(GZipWhenAccepted, minimum_size=1024, compresslevel=GZIP_LEVEL)
    app.add_middleware(
        BodyLimitMiddleware,
        max_bytes=settings.max_body_bytes,
        max_depth=settings.max_json_depth,
        timeout_s=settings.body_timeout_s,
    )
    app.add_middleware(SecurityMiddleware, token=settings.token, cors_origins=settings.cors_origins)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "DELETE"],
            allow_headers=["authorization", "content-type"],
            max_age=600,
        )
    app.add_middleware(TrustedHostMiddleware, allowed=settings.trusted_hosts)
    _document(app, settings)

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_bundle(request: Request) -> Response:
        """Plotly.js from the installed plotly package: the dashboard works offline."""
        return bundle.response(request)

    if STATIC_DIR.is_dir():
        # a GET/HEAD route, not a mount: a mount at "/" would answer every other method on
        # every API path itself (405 with "Allow: GET, HEAD"); as a route, a wrong method on
        # an API path gets that path's own 405 and Allow header
        files = _RevalidatedFiles(directory=STATIC_DIR, html=True)
        app.router.routes.append(_StaticRoute("/{path:path}", files, methods=["GET", "HEAD"]))
    return app


#: gzip level of the answers compressed on the fly. Measured on the default simulate
#: answer (806 kB of JSON): level 1 takes 6.8 ms to 335 kB, level 6 39 ms to 316 kB,
#: level 9 75 ms. The 6 % it leaves costs 2 ms more on a 100 Mbit/s link; level 6
#: made every simulate answer to a browser 5x slower than the simulation itself.
GZIP_LEVEL = 1

#: How long a browser may keep the vendored Plotly.js without asking (a week); it then
#: revalidates with the ETag (a 304 while the installed plotly is the same).
VENDOR_MAX_AGE_S = 7 * 24 * 3600


@functools.cache
def _encoded(path: Path) -> tuple[str, bytes]:
    """A file's strong ETag (its content's hash) and its gzip, computed once per process."""
    raw = path.read_bytes()
    etag = '"' + hashlib.sha256(raw).hexdigest()[:32] + '"'
    return etag, gzip.compress(raw, compresslevel=9, mtime=0)


class _VendoredFile:
    """A large file that never changes while the server runs: hashed and gzipped once.

    Its answer carries a strong ETag, a week's ``max-age`` and ``Vary: Accept-Encoding``;
    ``If-None-Match`` with the ETag is a 304.
    """

    def __init__(self, path: Path) -> None:
        self.path = path

    def prepare(self) -> None:
        """Hash and compress now (the server's start does it in the background)."""
        _encoded(self.path)

    def response(self, request: Request) -> Response:
        """The file, gzipped when the client accepts it; 304 for a matching ETag."""
        etag, gzipped = _encoded(self.path)
        headers = {
            "ETag": etag,
            "Cache-Control": f"public, max-age={VENDOR_MAX_AGE_S}",
            "Vary": "Accept-Encoding",
        }
        if etag in request.headers.get("if-none-match", ""):
            return Response(status_code=304, headers=headers)
        if "gzip" in request.headers.get("accept-encoding", ""):
            return Response(
                gzipped,
                media_type="text/javascript",
                headers={**headers, "Content-Encoding": "gzip"},
            )
        return FileResponse(self.path, media_type="text/javascript", headers=headers)


class _RevalidatedFiles(StaticFiles):
    """The dashboard's own files: cached, but revalidated on every use (``no-cache``).

    They change with every update of the code; a browser's heuristic freshness would
    otherwise mix new and old modules. The ETag makes the revalidation a 304.
    """

    def file_response(self, *args: Any, **kwargs: Any) -> Response:
        """The file (or a 304) with ``Cache-Control: no-cache``."""
        res = super().file_response(*args, **kwargs)
        res.headers["Cache-Control"] = "no-cache"
        return res


class _StaticRoute(Route):
    """The dashboard's files: every GET/HEAD path outside ``/api``."""

    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        """No match under ``/api``: an API path's wrong method is that path's 405."""
        path = scope.get("path", "")
        if path == "/api" or path.startswith("/api/"):
            return Match.NONE, {}
        return super().matches(scope)


def _document(app: FastAPI, settings: Settings) -> None:
    """The OpenAPI document: the service's limits, and the bearer token when one is set.

    The token shows as the /docs "Authorize" button.
    """

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = _route_schema(app)
            if settings.token is not None:
                schema.setdefault("components", {})["securitySchemes"] = {
                    "bearer": {"type": "http", "scheme": "bearer"}
                }
                for path, ops in schema.get("paths", {}).items():
                    for op in ops.values():
                        op["security"] = [] if path in OPEN_API_PATHS else [{"bearer": []}]
            limits.publish_limits(schema, settings)
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


_SCHEMA_LOCK = threading.Lock()
_ROUTE_SCHEMAS: dict[tuple[Any, ...], dict[str, Any]] = {}


def _route_schema(app: FastAPI) -> dict[str, Any]:
    """The OpenAPI document of the app's routes: built once per process and route set.

    Every app this process creates has the same routes, so the document (the
    expensive part) is shared; each app gets its own copy to add its token
    scheme and limits to.
    """
    key = (
        app.title,
        app.version,
        app.description,
        tuple(
            (getattr(r, "path", ""), tuple(sorted(getattr(r, "methods", None) or ())))
            for r in app.routes
        ),
    )
    with _SCHEMA_LOCK:
        if key not in _ROUTE_SCHEMAS:
            _ROUTE_SCHEMAS[key] = get_openapi(
                title=app.title, version=app.version, description=app.description, routes=app.routes
            )
        return copy.deepcopy(_ROUTE_SCHEMAS[key])
