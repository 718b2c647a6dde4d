"""The FastAPI application factory."""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from concurrent.futures import Executor
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import Depends, FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app.body_limits import BodyLimitMiddleware
from app.errors import error_responses, install_error_handlers
from app.routes import analysis, designs, ga, meta, models, simulate
from app.runner import JobRunner, make_executor
from app.security import OPEN_API_PATHS, SecurityMiddleware
from app.settings import Settings
from app.store import Store
from app.strict_body import strict_json_body
from core import __version__

__all__ = ["STATIC_DIR", "create_app"]

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


def _plotly_js() -> Path:
    import plotly

    return Path(plotly.__file__).parent / "package_data" / "plotly.min.js"


def create_app(
    settings: Settings | None = None, *, executor_factory: Callable[[], Executor] | None = None
) -> FastAPI:
    """Build the app: API routers under ``/api``, the dashboard at ``/``.

    Middleware, outermost first: CORS (only if ``cors_origins`` is set), then
    :class:`~app.security.SecurityMiddleware` (headers, Origin, token), then
    :class:`~app.body_limits.BodyLimitMiddleware` (413 / 400 before parsing).

    Parameters
    ----------
    settings : Settings, optional
    executor_factory : callable, optional
        Any ``concurrent.futures.Executor`` factory for the GA generations
        (default: a spawn-context process pool of ``settings.workers``).
    """
    settings = settings or Settings()
    factory = executor_factory or (lambda: make_executor(settings.executor, settings.workers))

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store(settings.db, busy_timeout_s=settings.db_busy_timeout_s)
        runner = JobRunner(
            store,
            factory,
            max_running=settings.running_jobs,
            max_queued=settings.max_queued_jobs,
            max_subscribers_per_job=settings.max_subscribers_per_job,
            max_subscribers=settings.max_subscribers,
            max_job_seconds=settings.max_job_seconds,
        )
        app.state.store = store
        app.state.runner = runner
        app.state.interrupted_on_start = await runner.start()
        try:
            yield
        finally:
            await runner.stop()
            store.close()

    app = FastAPI(
        title="Suspension Studio",
        version=__version__,
        description="Active suspension design for heavy vehicles: models, FSFB, LQR, GA-LQR.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    install_error_handlers(app)
    # every operation documents the error shape for what any of them may answer: body
    # limits (400, 413), the token (401), the Origin check (403), validation (422), the
    # database (503), a controller or job reference (404, 409); routes add their own.
    # Every body is also validated strictly (JSON types as the schema says).
    strict = [Depends(strict_json_body)]
    app.include_router(
        meta.router, prefix="/api", responses=error_responses(400, 413), dependencies=strict
    )
    for r in (models.router, simulate.router, ga.router, designs.router, analysis.router):
        app.include_router(
            r,
            prefix="/api",
            responses=error_responses(400, 401, 403, 404, 409, 413, 422, 503),
            dependencies=strict,
        )

    app.add_middleware(
        BodyLimitMiddleware, max_bytes=settings.max_body_bytes, max_depth=settings.max_json_depth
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
    if settings.token is not None:
        _document_bearer(app)

    plotly_js = _plotly_js()

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_bundle() -> FileResponse:
        """Plotly.js from the installed plotly package: the dashboard works offline."""
        return FileResponse(plotly_js, media_type="text/javascript")

    if STATIC_DIR.is_dir():
        app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="static")
    return app


def _document_bearer(app: FastAPI) -> None:
    """Declare the bearer token in the OpenAPI schema (the /docs "Authorize" button)."""

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(
                title=app.title,
                version=app.version,
                description=app.description,
                routes=app.routes,
            )
            schema.setdefault("components", {})["securitySchemes"] = {
                "bearer": {"type": "http", "scheme": "bearer"}
            }
            for path, ops in schema.get("paths", {}).items():
                for op in ops.values():
                    op["security"] = [] if path in OPEN_API_PATHS else [{"bearer": []}]
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
