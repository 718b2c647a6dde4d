"""The FastAPI application factory."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from app.settings import Settings
from core import __version__

__all__ = ["STATIC_DIR", "create_app"]

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


def create_app(settings: Settings | None = None) -> FastAPI:
    """Build the app: API routers under ``/api``, the dashboard at ``/``."""
    settings = settings or Settings()
    app = FastAPI(title="Suspension Studio", version=__version__)
    app.state.settings = settings

    @app.get("/api/health", tags=["meta"])
    def health() -> dict[str, str]:
        """Liveness: the service answers and reports its version."""
        return {"status": "ok", "version": __version__}

    if STATIC_DIR.is_dir():
        app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="static")
    return app
