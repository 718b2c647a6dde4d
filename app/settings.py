"""Service settings: one type, from arguments or ``STUDIO_*`` environment variables."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

__all__ = ["Settings"]


class Settings(BaseSettings):
    """Settings of the service (environment prefix ``STUDIO_``)."""

    model_config = SettingsConfigDict(env_prefix="STUDIO_", extra="ignore")

    host: str = Field(default="127.0.0.1", description="Address to bind")
    port: int = Field(default=8000, ge=1, le=65535, description="TCP port")
