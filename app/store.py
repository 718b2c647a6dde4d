"""The store: designs, GA jobs, their generations and checkpoints (SQLAlchemy Core).

SQLite by default (WAL journal, a busy timeout), any SQLAlchemy URL works
(Postgres unchanged). The app process is the only writer. A generation's
summary and the checkpoint after it are written in one transaction, before
anything is streamed, so a client can always replay what it was sent.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import orjson
from sqlalchemy import (
    Column,
    Float,
    ForeignKey,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    UniqueConstraint,
    create_engine,
    event,
    func,
    select,
    update,
)
from sqlalchemy.engine import Connection, Engine
from sqlalchemy.exc import SQLAlchemyError

__all__ = ["Store", "StoreError"]

metadata = MetaData()

designs = Table(
    "designs",
    metadata,
    Column("id", String(36), primary_key=True),
    Column("name", String(200), nullable=False),
    Column("vehicle", String(20), nullable=False),
    Column("body", Text, nullable=False),  # JSON: params, controller, gain, metrics, provenance
    Column("created_at", Float, nullable=False),
)

jobs = Table(
    "jobs",
    metadata,
    Column("id", String(36), primary_key=True),
    Column("status", String(20), nullable=False, index=True),
    Column("config", Text, nullable=False),
    Column("seed", Integer, nullable=False),
    Column("vehicle", String(20), nullable=False),
    Column("created_at", Float, nullable=False),
    Column("updated_at", Float, nullable=False),
    Column("heartbeat", Float, nullable=True),
    Column("generations_done", Integer, nullable=False, default=-1),
    Column("stop_reason", String(40), nullable=True),
    Column("error", Text, nullable=True),
    Column("result", Text, nullable=True),
)

generations = Table(
    "generations",
    metadata,
    Column("job_id", String(36), ForeignKey("jobs.id", ondelete="CASCADE"), nullable=False),
    Column("generation", Integer, nullable=False),
    Column("summary", Text, nullable=False),
    UniqueConstraint("job_id", "generation", name="uq_job_generation"),
)

checkpoints = Table(
    "checkpoints",
    metadata,
    Column("job_id", String(36), ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True),
    Column("generation", Integer, nullable=False),
    Column("state", Text, nullable=False),
)

#: Jobs in these states were alive in a process; after a restart they are interrupted.
LIVE_STATUSES = ("queued", "running")
TERMINAL_STATUSES = ("done", "cancelled", "failed", "interrupted")


class StoreError(RuntimeError):
    """The database refused an operation (read-only, locked, full disk...)."""


def _dumps(obj: Any) -> str:
    return orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def _loads(s: str | None) -> Any:
    return None if s is None else orjson.loads(s)


def _sqlite_pragmas(busy_timeout_ms: int) -> Callable[[Any, Any], None]:
    def on_connect(dbapi_conn: Any, _record: Any) -> None:
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute(f"PRAGMA busy_timeout={int(busy_timeout_ms)}")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.close()

    return on_connect


class Store:
    """Persistence of designs and GA jobs.

    Parameters
    ----------
    url : str
        SQLAlchemy database URL, e.g. ``sqlite:///var/studio.db``.
    busy_timeout_s : float
        How long a write waits for a lock held by another connection (SQLite);
        then it fails with :class:`StoreError` ("database is locked").
    """

    def __init__(self, url: str, *, busy_timeout_s: float = 5.0) -> None:
        self.url = url
        kwargs: dict[str, Any] = {}
        if url.startswith("sqlite"):
            path = url.split("///", 1)[1] if "///" in url else ""
            if path and path != ":memory:":
                Path(path).parent.mkdir(parents=True, exist_ok=True)
            kwargs["connect_args"] = {"check_same_thread": False, "timeout": busy_timeout_s}
        self.engine: Engine = create_engine(url, **kwargs)
        if url.startswith("sqlite"):
            event.listen(self.engine, "connect", _sqlite_pragmas(round(busy_timeout_s * 1000)))
        try:
            metadata.create_all(self.engine)
        except SQLAlchemyError as exc:
            raise StoreError(f"cannot open the database {url!r}: {exc.__class__.__name__}") from exc

    def close(self) -> None:
        """Release the connection pool."""
        self.engine.dispose()

    @contextmanager
    def _tx(self) -> Iterator[Connection]:
        try:
            with self.engine.begin() as conn:
                yield conn
        except SQLAlchemyError as exc:
            orig = getattr(exc, "orig", None)
            msg = str(orig) if orig is not None else str(exc)
            raise StoreError(f"the database refused the operation: {msg}") from exc

    # designs -----------------------------------------------------------------
    def create_design(self, name: str, vehicle: str, body: dict[str, Any]) -> dict[str, Any]:
        """Store a design; returns it with its id and creation time."""
        row = {
            "id": str(uuid.uuid4()),
            "name": name,
            "vehicle": vehicle,
            "body": _dumps(body),
            "created_at": time.time(),
        }
        with self._tx() as c:
            c.execute(designs.insert().values(**row))
        return self._design(row)

    @staticmethod
    def _design(row: Any) -> dict[str, Any]:
        m = dict(row._mapping) if hasattr(row, "_mapping") else dict(row)
        body = _loads(m.pop("body"))
        return {**m, **body}

    def get_design(self, design_id: str) -> dict[str, Any] | None:
        """One design, or None."""
        with self._tx() as c:
            row = c.execute(select(designs).where(designs.c.id == design_id)).first()
        return None if row is None else self._design(row)

    def list_designs(self, *, limit: int, offset: int) -> tuple[list[dict[str, Any]], int]:
        """A page of designs (newest first) and the total count."""
        with self._tx() as c:
            total = c.execute(select(func.count()).select_from(designs)).scalar_one()
            rows = c.execute(
                select(designs).order_by(designs.c.created_at.desc()).limit(limit).offset(offset)
            ).all()
        return [self._design(r) for r in rows], int(total)

    def delete_design(self, design_id: str) -> bool:
        """Delete; False if there was no such design."""
        with self._tx() as c:
            res = c.execute(designs.delete().where(designs.c.id == design_id))
        return bool(res.rowcount)

    # jobs --------------------------------------------------------------------
    def create_job(self, config: dict[str, Any], *, seed: int, vehicle: str) -> str:
        """A new queued job; returns its id."""
        now = time.time()
        job_id = str(uuid.uuid4())
        with self._tx() as c:
            c.execute(
                jobs.insert().values(
                    id=job_id,
                    status="queued",
                    config=_dumps(config),
                    seed=seed,
                    vehicle=vehicle,
                    created_at=now,
                    updated_at=now,
                    generations_done=-1,
                )
            )
        return job_id

    def set_status(
        self,
        job_id: str,
        status: str,
        *,
        stop_reason: str | None = None,
        error: str | None = None,
        result: dict[str, Any] | None = None,
    ) -> None:
        """Change a job's status (and its outcome fields)."""
        values: dict[str, Any] = {"status": status, "updated_at": time.time()}
        if stop_reason is not None:
            values["stop_reason"] = stop_reason
        if error is not None:
            values["error"] = error
        if result is not None:
            values["result"] = _dumps(result)
        with self._tx() as c:
            c.execute(update(jobs).where(jobs.c.id == job_id).values(**values))

    def save_generation(self, job_id: str, summary: dict[str, Any], state: dict[str, Any]) -> None:
        """Store a generation summary and the checkpoint after it, atomically."""
        g = int(summary["generation"])
        now = time.time()
        with self._tx() as c:
            c.execute(
                generations.insert().values(job_id=job_id, generation=g, summary=_dumps(summary))
            )
            c.execute(checkpoints.delete().where(checkpoints.c.job_id == job_id))
            c.execute(checkpoints.insert().values(job_id=job_id, generation=g, state=_dumps(state)))
            c.execute(
                update(jobs)
                .where(jobs.c.id == job_id)
                .values(generations_done=g, heartbeat=now, updated_at=now)
            )

    @staticmethod
    def _job(row: Any) -> dict[str, Any]:
        m = dict(row._mapping)
        m["config"] = _loads(m["config"])
        m["result"] = _loads(m["result"])
        return m

    def get_job(self, job_id: str) -> dict[str, Any] | None:
        """One job's row (config and result decoded), or None."""
        with self._tx() as c:
            row = c.execute(select(jobs).where(jobs.c.id == job_id)).first()
        return None if row is None else self._job(row)

    def list_jobs(self, *, limit: int, offset: int) -> tuple[list[dict[str, Any]], int]:
        """A page of jobs (newest first) and the total count."""
        with self._tx() as c:
            total = c.execute(select(func.count()).select_from(jobs)).scalar_one()
            rows = c.execute(
                select(jobs).order_by(jobs.c.created_at.desc()).limit(limit).offset(offset)
            ).all()
        return [self._job(r) for r in rows], int(total)

    def generations_since(self, job_id: str, since: int) -> list[dict[str, Any]]:
        """Stored summaries with ``generation >= since``, in order."""
        with self._tx() as c:
            rows = c.execute(
                select(generations.c.summary)
                .where(generations.c.job_id == job_id, generations.c.generation >= since)
                .order_by(generations.c.generation)
            ).all()
        return [_loads(r[0]) for r in rows]

    def checkpoint(self, job_id: str) -> dict[str, Any] | None:
        """The latest checkpoint ``{"generation", "state"}``, or None."""
        with self._tx() as c:
            row = c.execute(select(checkpoints).where(checkpoints.c.job_id == job_id)).first()
        if row is None:
            return None
        return {"generation": row.generation, "state": _loads(row.state)}

    def mark_interrupted(self) -> list[str]:
        """On start: jobs left queued or running become ``interrupted``."""
        with self._tx() as c:
            ids = [
                r[0]
                for r in c.execute(select(jobs.c.id).where(jobs.c.status.in_(LIVE_STATUSES))).all()
            ]
            if ids:
                c.execute(
                    update(jobs)
                    .where(jobs.c.id.in_(ids))
                    .values(
                        status="interrupted", stop_reason="server restart", updated_at=time.time()
                    )
                )
        return ids
