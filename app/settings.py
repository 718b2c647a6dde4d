"""Service settings: one type, from arguments or ``STUDIO_*`` environment variables."""

from __future__ import annotations

import os
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

__all__ = ["Settings"]


class Settings(BaseSettings):
    """Settings of the service (environment prefix ``STUDIO_``, e.g. ``STUDIO_DB``)."""

    model_config = SettingsConfigDict(env_prefix="STUDIO_", extra="ignore")

    host: str = Field(default="127.0.0.1", description="Address to bind")
    port: int = Field(default=8000, ge=1, le=65535, description="TCP port")
    db: str = Field(default="sqlite:///var/studio.db", description="SQLAlchemy database URL")
    workers: int = Field(
        default_factory=lambda: os.cpu_count() or 1, ge=1, le=256, description="GA worker processes"
    )
    executor: Literal["process", "thread"] = Field(
        default="process", description="GA executor: spawn-context processes, or threads (tests)"
    )
    max_queued_jobs: int = Field(default=16, ge=0, le=10_000, description="Jobs allowed to wait")
