"""Dependencies shared by the routes.

They only read ``app.state``, so they are coroutines: FastAPI runs a plain
function dependency in its thread pool, a hop of 0.05-0.1 ms a dependency
on every request.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from app.runner import JobRunner
from app.settings import Settings
from app.store import Store

__all__ = ["RunnerDep", "SettingsDep", "StoreDep"]


async def _store(request: Request) -> Store:
    store: Store = request.app.state.store
    return store


async def _runner(request: Request) -> JobRunner:
    runner: JobRunner = request.app.state.runner
    return runner


async def _settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


StoreDep = Annotated[Store, Depends(_store)]
RunnerDep = Annotated[JobRunner, Depends(_runner)]
SettingsDep = Annotated[Settings, Depends(_settings)]
