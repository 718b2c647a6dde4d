"""The store: designs, jobs, their generations and checkpoints, leases (SQLAlchemy Core).

SQLite by default (WAL journal, a busy timeout); PostgreSQL
(``postgresql+psycopg://``) for several replicas, tested against a real
server. The schema is migrated with Alembic on open (:mod:`app.migrate`).
The service's processes are the only writers. A generation's summary and the
checkpoint after it are written in one transaction, before anything is
streamed, so a client can always replay what it was sent.

Leases: every queued or running job is held by one replica
(``lease_owner``) until ``lease_expires`` (the database's clock, so the
replicas' clocks do not matter), renewed by a heartbeat. Taking a lease is
one conditional ``UPDATE`` (``... WHERE lease_expires < now``): of any
number of replicas racing for an expired lease exactly one gets it, and its
``lease_epoch`` goes up. Every write of a job's progress is fenced by
(owner, epoch): a replica that lost its lease can store nothing more.
On PostgreSQL each progress write also sends ``NOTIFY studio_jobs`` (delivered
on commit) so that other replicas stream the generation at once.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import orjson
from sqlalchemy import (
    Boolean,
    Column,
    ColumnElement,
    Float,
    ForeignKey,
    Index,
    Integer,
    MetaData,
    String,
    Table,
    Text,
    UniqueConstraint,
    bindparam,
    case,
    cast,
    create_engine,
    delete,
    event,
    false,
    func,
    literal,
    or_,
    select,
    true,
    update,
)
from sqlalchemy.engine import Connection, Engine, make_url
from sqlalchemy.exc import SQLAlchemyError

from app import migrate
from app.job_status import JobStatus

__all__ = [
    "NOTIFY_CHANNEL",
    "LeaseLostError",
    "Store",
    "StoreError",
    "StoreLimitError",
    "metadata",
]

metadata = MetaData()

#: The schema at the newest migration (``app/migrations``); a test checks that the
#: migrations build exactly this.
designs = Table(
    "designs",
    metadata,
    Column("id", String(36), primary_key=True),
    Column("name", String(200), nullable=False),
    Column("vehicle", String(20), nullable=False),
    Column("body", Text, nullable=False),  # JSON: params, controller, gain, metrics, provenance
    Column("created_at", Float, nullable=False, index=True),
)

jobs = Table(
    "jobs",
    metadata,
    Column("id", String(36), primary_key=True),
    Column("status", String(20), nullable=False, index=True),
    Column("config", Text, nullable=False),
    Column("seed", Integer, nullable=False),
    Column("vehicle", String(20), nullable=False),
    Column("created_at", Float, nullable=False, index=True),
    Column("updated_at", Float, nullable=False, index=True),
    Column("heartbeat", Float, nullable=True),  # database clock of the last lease renewal
    Column("generations_done", Integer, nullable=False, default=-1),
    Column("stop_reason", String(40), nullable=True),
    Column("error", Text, nullable=True),
    Column("result", Text, nullable=True),
    Column("kind", String(20), nullable=False, server_default="ga"),
    Column("lease_owner", String(120), nullable=True),
    Column("lease_expires", Float, nullable=True),  # database clock
    Column("lease_epoch", Integer, nullable=False, server_default="0"),
    Column("cancel_requested", Boolean, nullable=False, server_default=false()),
    Index("ix_jobs_lease", "status", "lease_expires"),
)

generations = Table(
    "generations",
    metadata,
    Column("job_id", String(36), ForeignKey("jobs.id", ondelete="CASCADE"), nullable=False),
    Column("generation", Integer, nullable=False),
    Column("summary", Text, nullable=False),
    Column("stored_at", Float, nullable=True),  # database clock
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
LIVE_STATUSES = tuple(s.value for s in JobStatus.live())
TERMINAL_STATUSES = tuple(s.value for s in JobStatus.terminal())

#: PostgreSQL NOTIFY channel: the payload is a job id whose generations or status changed.
NOTIFY_CHANNEL = "studio_jobs"


class StoreError(RuntimeError):
    """The database refused an operation (read-only, locked, full disk...)."""


class StoreLimitError(RuntimeError):
    """A cap on what the store keeps was reached; ``setting`` names it."""

    def __init__(self, message: str, *, setting: str, limit: int) -> None:
        super().__init__(message)
        self.setting = setting
        self.limit = limit


class LeaseLostError(RuntimeError):
    """This replica no longer holds the job's lease: another one runs it."""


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
    """Persistence of designs and jobs.

    Parameters
    ----------
    url : str
        SQLAlchemy database URL, e.g. ``sqlite:///var/studio.db`` or
        ``postgresql+psycopg://user:password@host:5432/studio``.
    busy_timeout_s : float
        How long a write waits for a lock held by another connection;
        then it fails with :class:`StoreError` ("database is locked").
    max_designs : int, optional
        Designs kept; saving one more raises :class:`StoreLimitError`.
    max_kept_jobs : int, optional
        Jobs kept; :meth:`prune_jobs` deletes the oldest finished ones beyond it.
    """

    def __init__(
        self,
        url: str,
        *,
        busy_timeout_s: float = 5.0,
        max_designs: int | None = None,
        max_kept_jobs: int | None = None,
    ) -> None:
        self.url = url
        self._prepared: dict[tuple[bool, bool], tuple[Any, Any, Any, Any]] = {}
        self.max_designs = max_designs
        self.max_kept_jobs = max_kept_jobs
        kwargs: dict[str, Any] = {}
        if url.startswith("sqlite"):
            path = url.split("///", 1)[1] if "///" in url else ""
            if path and path != ":memory:":
                Path(path).parent.mkdir(parents=True, exist_ok=True)
            kwargs["connect_args"] = {"check_same_thread": False, "timeout": busy_timeout_s}
        elif url.startswith("postgresql"):
            ms = round(busy_timeout_s * 1000)
            kwargs["connect_args"] = {
                "connect_timeout": max(1, round(busy_timeout_s)),
                "options": f"-c lock_timeout={ms} -c statement_timeout={max(ms, 30_000)}",
            }
            kwargs["pool_pre_ping"] = True
        try:
            self.engine: Engine = create_engine(url, **kwargs)
        except (SQLAlchemyError, ImportError, ValueError) as exc:
            raise StoreError(f"cannot open the database {_safe(url)}: {exc}") from exc
        if url.startswith("sqlite"):
            event.listen(self.engine, "connect", _sqlite_pragmas(round(busy_timeout_s * 1000)))
        try:
            self.migrated_from, self.revision = migrate.upgrade(self.engine)
        except SQLAlchemyError as exc:
            orig = getattr(exc, "orig", None)
            raise StoreError(
                f"cannot open the database {_safe(url)}: {orig if orig is not None else exc}"
            ) from exc

    @property
    def dialect(self) -> str:
        """``sqlite``, ``postgresql``..."""
        return str(self.engine.dialect.name)

    @property
    def notifies(self) -> bool:
        """Progress writes send PostgreSQL NOTIFY (other replicas need not poll)."""
        return self.dialect == "postgresql"

    def listen_url(self) -> str | None:
        """A libpq connection URI for LISTEN (PostgreSQL only), or None."""
        if not self.notifies:
            return None
        u = make_url(self.url).set(drivername="postgresql")
        return u.render_as_string(hide_password=False)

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
            msg = str(orig).strip() if orig is not None else str(exc)
            raise StoreError(f"the database refused the operation: {msg}") from exc

    def _now(self) -> ColumnElement[float]:
        """The database's clock in seconds since the epoch (one clock for every replica)."""
        if self.dialect == "postgresql":
            return cast(func.extract("epoch", func.clock_timestamp()), Float)
        if self.dialect == "sqlite":
            return (func.julianday("now") - 2440587.5) * 86400.0
        return cast(literal(time.time()), Float)

    def db_time(self) -> float:
        """The database's clock now [s since the epoch]."""
        with self._tx() as c:
            return float(c.execute(select(self._now())).scalar_one())

    def _notify(self, c: Connection, job_id: str) -> None:
        if self.notifies:
            c.execute(select(func.pg_notify(NOTIFY_CHANNEL, job_id)))

    # designs -----------------------------------------------------------------
    def create_design(self, name: str, vehicle: str, body: dict[str, Any]) -> dict[str, Any]:
        """Store a design; returns it with its id and creation time.

        Raises
        ------
        StoreLimitError
            ``max_designs`` designs are stored already.
        """
        row = {
            "id": str(uuid.uuid4()),
            "name": name,
            "vehicle": vehicle,
            "body": _dumps(body),
            "created_at": time.time(),
        }
        with self._tx() as c:
            if self.max_designs is not None:
                n = c.execute(select(func.count()).select_from(designs)).scalar_one()
                if n >= self.max_designs:
                    raise StoreLimitError(
                        f"the store holds {n} designs, the limit is {self.max_designs} "
                        "(setting max_designs): delete some first",
                        setting="max_designs",
                        limit=self.max_designs,
                    )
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
                select(designs)
                .order_by(designs.c.created_at.desc(), designs.c.id)
                .limit(limit)
                .offset(offset)
            ).all()
        return [self._design(r) for r in rows], int(total)

    def delete_design(self, design_id: str) -> bool:
        """Delete; False if there was no such design."""
        with self._tx() as c:
            res = c.execute(designs.delete().where(designs.c.id == design_id))
        return bool(res.rowcount)

    # jobs --------------------------------------------------------------------
    def create_job(
        self,
        config: dict[str, Any],
        *,
        seed: int,
        vehicle: str,
        kind: str = "ga",
        owner: str | None = None,
        lease_s: float = 30.0,
    ) -> str:
        """A new queued job; returns its id.

        With ``owner`` the job is created holding its lease (epoch 1) for ``lease_s``.
        """
        now = time.time()
        job_id = str(uuid.uuid4())
        values: dict[str, Any] = {
            "id": job_id,
            "status": JobStatus.queued.value,
            "config": _dumps(config),
            "seed": seed,
            "vehicle": vehicle,
            "kind": kind,
            "created_at": now,
            "updated_at": now,
            "generations_done": -1,
            "lease_epoch": 0,
            "cancel_requested": False,
        }
        if owner is not None:
            values.update(lease_owner=owner, lease_expires=self._now() + lease_s, lease_epoch=1)
        with self._tx() as c:
            c.execute(jobs.insert().values(**values))
        return job_id

    def _fenced(self, job_id: str, owner: str | None, epoch: int | None) -> Any:
        cond = jobs.c.id == job_id
        if owner is not None:
            cond = cond & (jobs.c.lease_owner == owner)
        if epoch is not None:
            cond = cond & (jobs.c.lease_epoch == epoch)
        return cond

    def set_status(
        self,
        job_id: str,
        status: JobStatus | str,
        *,
        stop_reason: str | None = None,
        error: str | None = None,
        result: dict[str, Any] | None = None,
        owner: str | None = None,
        epoch: int | None = None,
    ) -> bool:
        """Change a job's status (and its outcome fields); False if fenced out.

        With ``owner`` / ``epoch`` the write happens only while that lease is
        held. A terminal status releases the lease.
        """
        st = JobStatus(status)
        values: dict[str, Any] = {"status": st.value, "updated_at": time.time()}
        if stop_reason is not None:
            values["stop_reason"] = stop_reason
        if error is not None:
            values["error"] = error
        if result is not None:
            values["result"] = _dumps(result)
        if st in JobStatus.terminal():
            values.update(lease_owner=None, lease_expires=None, cancel_requested=False)
        with self._tx() as c:
            res = c.execute(update(jobs).where(self._fenced(job_id, owner, epoch)).values(**values))
            self._notify(c, job_id)
        return bool(res.rowcount)

    def save_generation(
        self,
        job_id: str,
        summary: dict[str, Any],
        state: dict[str, Any],
        *,
        owner: str | None = None,
        epoch: int | None = None,
    ) -> None:
        """Store a generation summary and the checkpoint after it, atomically.

        Raises
        ------
        LeaseLostError
            ``owner`` / ``epoch`` no longer hold the job's lease (nothing is written).
        StoreError
            The database refused the write (nothing is written).
        """
        g = int(summary["generation"])
        fenced, add, drop, keep = self._generation_statements(owner is not None, epoch is not None)
        lease = {"p_id": job_id, "p_gen": g, "p_now": time.time()}
        if owner is not None:
            lease["p_owner"] = owner
        if epoch is not None:
            lease["p_epoch"] = epoch
        with self._tx() as c:
            res = c.execute(fenced, lease)
            if res.rowcount != 1:
                raise LeaseLostError(f"job {job_id}: the lease is held by another replica")
            row = {"p_id": job_id, "p_gen": g, "p_summary": _dumps(summary)}
            if not self._sql_clock:
                row["p_now"] = lease["p_now"]  # the stored_at of a database without a SQL clock
            c.execute(add, row)
            c.execute(drop, {"p_id": job_id})
            c.execute(keep, {"p_id": job_id, "p_gen": g, "p_state": _dumps(state)})
            self._notify(c, job_id)

    @property
    def _sql_clock(self) -> bool:
        """The database has a clock :meth:`_now` reads in SQL (SQLite, PostgreSQL)."""
        return self.dialect in ("sqlite", "postgresql")

    def _generation_statements(self, owned: bool, fenced: bool) -> tuple[Any, Any, Any, Any]:
        """The four statements of :meth:`save_generation`, built once per lease shape.

        A generation is written every few milliseconds while a job runs; building the
        statements anew each time (SQLAlchemy's coercions and cache keys) cost about as
        much as the database's own work.
        """
        key = (owned, fenced)
        hit = self._prepared.get(key)
        if hit is None:
            # the database's clock as SQL; on other dialects this process's, bound per call
            clock = self._now() if self._sql_clock else bindparam("p_now")
            cond = jobs.c.id == bindparam("p_id")
            if owned:
                cond = cond & (jobs.c.lease_owner == bindparam("p_owner"))
            if fenced:
                cond = cond & (jobs.c.lease_epoch == bindparam("p_epoch"))
            hit = (
                update(jobs)
                .where(cond)
                .values(
                    generations_done=bindparam("p_gen"),
                    heartbeat=clock,
                    updated_at=bindparam("p_now"),
                ),
                generations.insert().values(
                    job_id=bindparam("p_id"),
                    generation=bindparam("p_gen"),
                    summary=bindparam("p_summary"),
                    stored_at=clock,
                ),
                checkpoints.delete().where(checkpoints.c.job_id == bindparam("p_id")),
                checkpoints.insert().values(
                    job_id=bindparam("p_id"),
                    generation=bindparam("p_gen"),
                    state=bindparam("p_state"),
                ),
            )
            self._prepared[key] = hit
        return hit

    @staticmethod
    def _job(row: Any) -> dict[str, Any]:
        m = dict(row._mapping)
        m["config"] = _loads(m["config"])
        m["result"] = _loads(m["result"])
        m["cancel_requested"] = bool(m.get("cancel_requested"))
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
                select(jobs)
                .order_by(jobs.c.created_at.desc(), jobs.c.id)
                .limit(limit)
                .offset(offset)
            ).all()
        return [self._job(r) for r in rows], int(total)

    def generations_since(self, job_id: str, since: int) -> list[dict[str, Any]]:
        """Stored summaries with ``generation >= since``, in order."""
        return [s for s, _ in self.generations_with_times(job_id, since)]

    def generations_with_times(
        self, job_id: str, since: int
    ) -> list[tuple[dict[str, Any], float | None]]:
        """Stored (summary, stored_at) with ``generation >= since``, in order."""
        with self._tx() as c:
            rows = c.execute(
                select(generations.c.summary, generations.c.stored_at)
                .where(generations.c.job_id == job_id, generations.c.generation >= since)
                .order_by(generations.c.generation)
            ).all()
        return [(_loads(r[0]), r[1]) for r in rows]

    def checkpoint(self, job_id: str) -> dict[str, Any] | None:
        """The latest checkpoint ``{"generation", "state"}``, or None."""
        with self._tx() as c:
            row = c.execute(select(checkpoints).where(checkpoints.c.job_id == job_id)).first()
        if row is None:
            return None
        return {"generation": row.generation, "state": _loads(row.state)}

    def progress(self, job_ids: Iterable[str]) -> dict[str, tuple[int, str]]:
        """``{job id: (generations_done, status)}`` of the given jobs (one query)."""
        ids = list(job_ids)
        if not ids:
            return {}
        with self._tx() as c:
            rows = c.execute(
                select(jobs.c.id, jobs.c.generations_done, jobs.c.status).where(jobs.c.id.in_(ids))
            ).all()
        return {r[0]: (int(r[1]), str(r[2])) for r in rows}

    def mark_interrupted(self) -> list[str]:
        """On start of a single server: jobs left queued or running become ``interrupted``."""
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
                        status=JobStatus.interrupted.value,
                        stop_reason="server restart",
                        updated_at=time.time(),
                        lease_owner=None,
                        lease_expires=None,
                    )
                )
        return ids

    # leases ------------------------------------------------------------------
    def take_lease(self, job_id: str, owner: str, lease_s: float) -> int | None:
        """Take the expired (or never held) lease of a live job; the new epoch, or None.

        One conditional ``UPDATE``: of replicas racing for the same lease,
        exactly one sees its row updated.
        """
        now = self._now()
        with self._tx() as c:
            res = c.execute(
                update(jobs)
                .where(
                    jobs.c.id == job_id,
                    jobs.c.status.in_(LIVE_STATUSES),
                    or_(jobs.c.lease_expires.is_(None), jobs.c.lease_expires < now),
                )
                .values(
                    lease_owner=owner,
                    lease_expires=now + lease_s,
                    lease_epoch=jobs.c.lease_epoch + 1,
                    heartbeat=now,
                )
            )
            if res.rowcount != 1:
                return None
            epoch = c.execute(select(jobs.c.lease_epoch).where(jobs.c.id == job_id)).scalar_one()
        return int(epoch)

    def resume_job(self, job_id: str, owner: str, lease_s: float) -> int | None:
        """An interrupted job becomes queued under ``owner``'s lease; the epoch, or None.

        Conditional on the status, so two replicas resuming at once cannot both run it.
        """
        now = self._now()
        with self._tx() as c:
            res = c.execute(
                update(jobs)
                .where(jobs.c.id == job_id, jobs.c.status == JobStatus.interrupted.value)
                .values(
                    status=JobStatus.queued.value,
                    updated_at=time.time(),
                    lease_owner=owner,
                    lease_expires=now + lease_s,
                    lease_epoch=jobs.c.lease_epoch + 1,
                    heartbeat=now,
                    cancel_requested=False,
                )
            )
            if res.rowcount != 1:
                return None
            epoch = c.execute(select(jobs.c.lease_epoch).where(jobs.c.id == job_id)).scalar_one()
            self._notify(c, job_id)
        return int(epoch)

    def renew_leases(
        self, owner: str, lease_s: float, held: dict[str, int]
    ) -> tuple[set[str], set[str]]:
        """Renew ``owner``'s leases ``{job id: epoch}``; (still held, cancel requested)."""
        if not held:
            return set(), set()
        now = self._now()
        ids = list(held)
        with self._tx() as c:
            c.execute(
                update(jobs)
                .where(
                    jobs.c.id.in_(ids),
                    jobs.c.lease_owner == owner,
                    jobs.c.status.in_(LIVE_STATUSES),
                )
                .values(lease_expires=now + lease_s, heartbeat=now)
            )
            rows = c.execute(
                select(jobs.c.id, jobs.c.lease_epoch, jobs.c.cancel_requested).where(
                    jobs.c.id.in_(ids),
                    jobs.c.lease_owner == owner,
                    jobs.c.status.in_(LIVE_STATUSES),
                )
            ).all()
        still = {r[0] for r in rows if int(r[1]) == held[r[0]]}
        return still, {r[0] for r in rows if r[0] in still and r[2]}

    def expired_leases(self, *, limit: int) -> list[str]:
        """Live jobs whose lease expired (or was never taken), oldest first."""
        with self._tx() as c:
            rows = c.execute(
                select(jobs.c.id)
                .where(
                    jobs.c.status.in_(LIVE_STATUSES),
                    or_(jobs.c.lease_expires.is_(None), jobs.c.lease_expires < self._now()),
                )
                .order_by(jobs.c.created_at)
                .limit(limit)
            ).all()
        return [r[0] for r in rows]

    def request_cancel(self, job_id: str) -> bool:
        """Flag a live job for cancellation by whichever replica holds it; False if not live."""
        with self._tx() as c:
            res = c.execute(
                update(jobs)
                .where(jobs.c.id == job_id, jobs.c.status.in_(LIVE_STATUSES))
                .values(cancel_requested=true())
            )
        return bool(res.rowcount)

    # caps --------------------------------------------------------------------
    def prune_jobs(self, keep: int | None = None) -> list[str]:
        """Delete the oldest finished jobs beyond ``keep`` (default ``max_kept_jobs``).

        Done, cancelled and failed jobs go first (oldest update first), then
        interrupted ones; queued and running jobs are never deleted. Returns
        the deleted ids.
        """
        keep = self.max_kept_jobs if keep is None else keep
        if keep is None:
            return []
        with self._tx() as c:
            total = int(c.execute(select(func.count()).select_from(jobs)).scalar_one())
            excess = total - keep
            if excess <= 0:
                return []
            interrupted_last = case((jobs.c.status == JobStatus.interrupted.value, 1), else_=0)
            ids = [
                r[0]
                for r in c.execute(
                    select(jobs.c.id)
                    .where(jobs.c.status.in_(TERMINAL_STATUSES))
                    .order_by(interrupted_last, jobs.c.updated_at, jobs.c.id)
                    .limit(excess)
                ).all()
            ]
            if ids:
                c.execute(delete(generations).where(generations.c.job_id.in_(ids)))
                c.execute(delete(checkpoints).where(checkpoints.c.job_id.in_(ids)))
                c.execute(delete(jobs).where(jobs.c.id.in_(ids)))
        return ids


def _safe(url: str) -> str:
    """The URL without its password, for messages."""
    try:
        return repr(make_url(url).render_as_string(hide_password=True))
    except Exception:
        return "(unparsable URL)"
