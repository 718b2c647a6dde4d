"""Service settings: one type, from arguments or ``STUDIO_*`` environment variables.

Every limit of the service is a setting with a safe default. The engine's
own limits (``core.models.params``, ``core.optimisation.ga.config``) are the ceilings: a setting
may lower them, never raise them.
"""

from __future__ import annotations

import ipaddress
import os
from typing import Any, Literal

from pydantic import Field, SecretStr, field_validator, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from core.models import MAX_HORIZON, MAX_POINTS
from core.optimisation.ga import MAX_GENERATIONS, MAX_POPULATION

__all__ = ["LOOPBACK_HOSTS", "MIN_TOKEN_LENGTH", "Settings", "is_loopback"]

#: Host names a loopback-bound server answers to by default (DNS rebinding defence).
LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")

#: An access token shorter than this is refused (it could be guessed).
MIN_TOKEN_LENGTH = 16

#: The engine's bound on a gene (``core.optimisation.ga.config.Gene``).
ENGINE_MAX_GENE = 1e6


def is_loopback(host: str) -> bool:
    """``host`` is ``localhost`` or a loopback address (127.0.0.0/8, ::1).

    Examples
    --------
    >>> is_loopback("127.0.0.1"), is_loopback("localhost"), is_loopback("0.0.0.0")
    (True, True, False)
    """
    name = host.strip().strip("[]").lower()
    if name == "localhost":
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False  # a host name other than localhost may resolve anywhere


class Settings(BaseSettings):
    """Settings of the service (environment prefix ``STUDIO_``, e.g. ``STUDIO_DB``)."""

    model_config = SettingsConfigDict(env_prefix="STUDIO_", extra="ignore")

    # where and how ---------------------------------------------------------
    host: str = Field(default="127.0.0.1", description="Address to bind")
    port: int = Field(default=8000, ge=1, le=65535, description="TCP port")
    db: str = Field(default="sqlite:///var/studio.db", description="SQLAlchemy database URL")
    db_busy_timeout_s: float = Field(
        default=5.0, gt=0, le=120, description="How long a write waits for a locked database [s]"
    )
    workers: int = Field(
        default_factory=lambda: os.cpu_count() or 1, ge=1, le=256, description="GA worker processes"
    )
    executor: Literal["process", "thread", "dask", "dask-local"] = Field(
        default="process",
        description="Where generations run: spawn-context processes (default), threads (tests), "
        "a Dask cluster at dask_scheduler, or a loopback Dask LocalCluster of `workers` workers",
    )
    dask_scheduler: str | None = Field(
        default=None,
        max_length=500,
        pattern=r"^(tcp|tls|inproc|ucx)://\S+$",
        description="Address of the Dask scheduler (tcp://HOST:PORT); implies executor dask",
    )
    dask_connect_timeout_s: float = Field(
        default=10.0, gt=0, le=300, description="How long to wait for the Dask scheduler at start"
    )
    dask_chunk_min: int = Field(
        default=32,
        ge=0,
        le=1_000_000,
        description="On Dask, a GA or NSGA-II generation is split across the workers in chunks "
        "of at least this many candidates, gathered in order (same result to the bit); "
        "0: each generation runs on one worker whole",
    )

    # replicas --------------------------------------------------------------
    shared_store: bool | None = Field(
        default=None,
        description="Other replicas share the database: take over jobs whose lease expired, "
        "stream their jobs (default: true for every database but SQLite)",
    )
    replica_id: str | None = Field(
        default=None,
        max_length=100,
        pattern=r"^[A-Za-z0-9_.:@-]+$",
        description="Name of this replica in job leases (default host:pid:random)",
    )
    lease_s: float = Field(
        default=15.0,
        ge=0.5,
        le=3600,
        description="A job's lease: another replica takes a job over this long after its "
        "replica's last heartbeat [s]",
    )
    heartbeat_s: float | None = Field(
        default=None, gt=0, le=1200, description="Lease renewal period (default lease_s / 3) [s]"
    )
    stream_poll_s: float = Field(
        default=0.5,
        gt=0,
        le=60,
        description="How often a stream of another replica's job looks at the store (a safety "
        "net on PostgreSQL, which notifies at once) [s]",
    )
    shutdown_timeout_s: float = Field(
        default=10.0,
        gt=0,
        le=600,
        description="Graceful shutdown: how long running jobs may take to store their current "
        "generation, and connections to close [s]",
    )

    # security --------------------------------------------------------------
    access_token: SecretStr | None = Field(
        default=None,
        description="Bearer token every /api call and WebSocket must present (required to bind "
        "a non-loopback address)",
    )
    allowed_hosts: list[str] | None = Field(
        default=None,
        max_length=256,
        description="Host header values accepted (JSON list; '*.example.com' wildcards, '*' any); "
        "default: localhost, 127.0.0.1 and ::1 on a loopback bind, any host otherwise",
    )
    cors_origins: list[str] = Field(
        default_factory=list,
        max_length=64,
        description="Origins allowed by CORS (JSON list); empty = no CORS middleware",
    )

    # requests --------------------------------------------------------------
    max_body_bytes: int = Field(
        default=1_048_576, ge=1024, le=64 * 1_048_576, description="Largest request body [bytes]"
    )
    max_json_depth: int = Field(
        default=32, ge=4, le=512, description="Deepest nesting of a JSON request body"
    )
    body_timeout_s: float = Field(
        default=30.0,
        gt=0,
        le=3600,
        description="Longest time a client may take to send a request body [s] (408 after)",
    )

    # the store -------------------------------------------------------------
    max_designs: int = Field(
        default=10_000, ge=1, le=10_000_000, description="Designs kept in the database"
    )
    max_kept_jobs: int = Field(
        default=1_000,
        ge=1,
        le=10_000_000,
        description="Jobs kept in the database; beyond it the oldest finished ones are deleted",
    )

    # simulations -----------------------------------------------------------
    max_horizon_s: float = Field(
        default=MAX_HORIZON, gt=0, le=MAX_HORIZON, description="Longest simulation horizon [s]"
    )
    max_sim_points: int = Field(
        default=100_001, ge=11, le=MAX_POINTS, description="Most samples on a simulation grid"
    )
    max_sweep_points: int = Field(
        default=2_000,
        ge=1,
        le=1_000_000,
        description="Most cases of a sensitivity study (the largest the schema allows, "
        "half-car 1 751, is within the default)",
    )
    max_monte_carlo_samples: int = Field(
        default=1_000, ge=1, le=1_000_000, description="Most samples of a Monte Carlo run"
    )

    # GA jobs ---------------------------------------------------------------
    max_population: int = Field(
        default=MAX_POPULATION, ge=4, le=MAX_POPULATION, description="Largest GA population"
    )
    max_generations: int = Field(
        default=MAX_GENERATIONS, ge=1, le=MAX_GENERATIONS, description="Most GA generations"
    )
    max_gene_bound: float = Field(
        default=1e4, gt=0, le=ENGINE_MAX_GENE, description="Largest gene bound (q1..q4, r1)"
    )
    max_ga_samples: int = Field(
        default=1_000_000_000,
        ge=1_000,
        le=10**12,
        description="Most candidate-samples per generation (population x scenario time points): "
        "bounds the time of one generation (~30 s for the half-car at the default on 2 cores); "
        "memory no longer grows with it (the fused evaluation keeps no trajectories)",
    )
    max_job_seconds: float = Field(
        default=3_600.0, gt=0, le=86_400, description="Wall time of one GA job [s]"
    )
    max_running_jobs: int | None = Field(
        default=None, ge=1, le=256, description="GA jobs computing at once (default: workers)"
    )
    max_queued_jobs: int = Field(default=16, ge=0, le=10_000, description="Jobs allowed to wait")

    # WebSockets ------------------------------------------------------------
    max_subscribers_per_job: int = Field(
        default=16, ge=1, le=10_000, description="WebSocket streams of one job"
    )
    max_subscribers: int = Field(
        default=256, ge=1, le=100_000, description="WebSocket streams in all"
    )
    ws_send_timeout_s: float = Field(
        default=10.0,
        gt=0,
        le=600,
        description="A stream whose client takes no message for this long is dropped [s]",
    )
    ws_ping_interval_s: float = Field(
        default=20.0, gt=0, le=3600, description="Keep-alive ping of WebSockets [s]"
    )
    ws_ping_timeout_s: float = Field(
        default=20.0, gt=0, le=3600, description="A WebSocket with no pong for this long is closed"
    )
    max_ws_message_bytes: int = Field(
        default=65_536, ge=1024, le=16 * 1_048_576, description="Largest message a client may send"
    )

    @field_validator("access_token", mode="before")
    @classmethod
    def _empty_is_unset(cls, v: Any) -> Any:
        if isinstance(v, str) and not v.strip():
            return None  # STUDIO_ACCESS_TOKEN= (empty) means no token
        return v

    @model_validator(mode="after")
    def _check(self) -> Settings:
        token = self.access_token.get_secret_value() if self.access_token is not None else None
        if token is not None and len(token) < MIN_TOKEN_LENGTH:
            raise ValueError(
                f"access_token (STUDIO_ACCESS_TOKEN) has {len(token)} characters, fewer than the "
                f"minimum {MIN_TOKEN_LENGTH}"
            )
        if self.dask_scheduler is not None:
            if "executor" not in self.model_fields_set:
                self.executor = "dask"
            elif self.executor != "dask":
                raise ValueError(
                    f"dask_scheduler (STUDIO_DASK_SCHEDULER) is set but executor is "
                    f"{self.executor!r}: use executor dask, or unset dask_scheduler"
                )
        if self.executor == "dask" and self.dask_scheduler is None:
            raise ValueError(
                "executor dask needs the scheduler's address: set dask_scheduler "
                "(--dask-scheduler tcp://HOST:PORT or STUDIO_DASK_SCHEDULER)"
            )
        if self.heartbeat_s is not None and self.heartbeat_s >= self.lease_s:
            raise ValueError(
                f"heartbeat_s {self.heartbeat_s:g} must be shorter than lease_s {self.lease_s:g}"
            )
        if not is_loopback(self.host) and token is None:
            raise ValueError(
                f"binding {self.host!r}, which is not a loopback address, needs an access token: "
                "set STUDIO_ACCESS_TOKEN (at least "
                f"{MIN_TOKEN_LENGTH} characters), or bind 127.0.0.1"
            )
        return self

    @property
    def shared(self) -> bool:
        """Other replicas may share the database (lease take-over, cross-replica streams)."""
        if self.shared_store is not None:
            return self.shared_store
        return not self.db.startswith("sqlite")

    @property
    def heartbeat(self) -> float:
        """Lease renewal period [s]."""
        return self.heartbeat_s if self.heartbeat_s is not None else self.lease_s / 3.0

    @property
    def trusted_hosts(self) -> tuple[str, ...]:
        """Accepted Host header names (lower case, no port); ``("*",)`` is any."""
        if self.allowed_hosts is not None:
            return tuple(h.strip().lower() for h in self.allowed_hosts if h.strip())
        if is_loopback(self.host):
            return LOOPBACK_HOSTS
        return ("*",)

    @property
    def running_jobs(self) -> int:
        """GA jobs computing at once."""
        return self.max_running_jobs or self.workers

    @property
    def token(self) -> str | None:
        """The access token in clear, or None."""
        return None if self.access_token is None else self.access_token.get_secret_value()
