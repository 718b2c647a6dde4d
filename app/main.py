"""The FastAPI application factory."""

from __future__ import annotations

from collections.abc import AsyncIterator, Callable
from concurrent.futures import Executor
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app.errors import install_error_handlers
from app.routes import designs, ga, meta, models, simulate
from app.runner import JobRunner, make_executor
from app.settings import Settings
from app.store import Store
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
        store = Store(settings.db)
        runner = JobRunner(
            store, factory, max_running=settings.workers, max_queued=settings.max_queued_jobs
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
    for r in (meta.router, models.router, simulate.router, ga.router, designs.router):
        app.include_router(r, prefix="/api")

    plotly_js = _plotly_js()

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_bundle() -> FileResponse:
        """Plotly.js from the installed plotly package: the dashboard works offline."""
        return FileResponse(plotly_js, media_type="text/javascript")

    if STATIC_DIR.is_dir():
        app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="static")
    return app
