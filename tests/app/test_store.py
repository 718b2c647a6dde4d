"""The store on SQLite and on a real PostgreSQL server: the same tests on both.

Covers designs (and their cap), jobs, generations and checkpoints, leases
(atomic take-over under a race, fencing, renewal, remote cancel), pruning,
the migrations (the schema they build is the one the code queries, and a
database of the pre-migration schema upgrades with its rows intact), and
PostgreSQL NOTIFY.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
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
    text,
)

from app.job_status import JobStatus
from app.migrate import HEAD
from app.store import LeaseLostError, Store, StoreLimitError, metadata

BACKENDS = ["sqlite", "postgresql"]


@pytest.fixture(params=BACKENDS)
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """A fresh database URL of each backend."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path}/store.db"
    url: str = request.getfixturevalue("pg_url")
    return url


@pytest.fixture
def store(db_url: str) -> Iterator[Store]:
    s = Store(db_url, max_designs=3, max_kept_jobs=None)
    yield s
    s.close()


def _job(store: Store, **kw: Any) -> str:
    return store.create_job({"population": 4}, seed=1, vehicle="quarter-car", **kw)


# designs ------------------------------------------------------------------------
def test_designs_round_trip_page_and_cap(store: Store) -> None:
    made = [store.create_design(f"d{i}", "quarter-car", {"params": {"k": i}}) for i in range(3)]
    page, total = store.list_designs(limit=2, offset=0)
    assert total == 3 and [d["name"] for d in page] == ["d2", "d1"]  # newest first
    got = store.get_design(made[0]["id"])
    assert got is not None and got["params"] == {"k": 0} and got["vehicle"] == "quarter-car"
    with pytest.raises(StoreLimitError, match=r"limit is 3 \(setting max_designs\)"):
        store.create_design("one too many", "quarter-car", {})
    assert store.delete_design(made[0]["id"]) and not store.delete_design(made[0]["id"])
    store.create_design("room again", "half-car", {})
    assert store.list_designs(limit=10, offset=0)[1] == 3


# jobs ---------------------------------------------------------------------------
def test_generations_checkpoints_and_statuses(store: Store) -> None:
    j = _job(store)
    row = store.get_job(j)
    assert row is not None
    assert (row["status"], row["kind"], row["generations_done"]) == ("queued", "ga", -1)
    for g in range(3):
        store.save_generation(j, {"generation": g, "best": float(g)}, {"state": g})
    assert [s["generation"] for s in store.generations_since(j, 1)] == [1, 2]
    times = [t for _, t in store.generations_with_times(j, 0)]
    assert all(t is not None for t in times) and times == sorted(times)  # type: ignore[type-var]
    assert store.checkpoint(j) == {"generation": 2, "state": {"state": 2}}  # only the last kept
    with pytest.raises(Exception, match="refused"):  # unique (job, generation)
        store.save_generation(j, {"generation": 2}, {"state": "again"})
    assert store.checkpoint(j) == {"generation": 2, "state": {"state": 2}}  # rolled back whole
    store.set_status(j, JobStatus.done, stop_reason="generations", result={"best": {"x": 1}})
    row = store.get_job(j)
    assert row is not None and row["status"] == "done" and row["result"] == {"best": {"x": 1}}
    assert store.progress([j, "nope"]) == {j: (2, "done")}
    other = _job(store, kind="nsga2")
    assert store.mark_interrupted() == [other]
    got = store.get_job(other)
    assert got is not None and got["status"] == "interrupted" and got["kind"] == "nsga2"
    items, total = store.list_jobs(limit=1, offset=1)
    assert total == 2 and [i["id"] for i in items] == [j]


# leases -------------------------------------------------------------------------
def test_lease_take_fence_renew_cancel(store: Store) -> None:
    j = _job(store, owner="A", lease_s=0.3)
    assert store.take_lease(j, "B", 10) is None  # A's lease runs
    store.save_generation(j, {"generation": 0}, {"s": 0}, owner="A", epoch=1)
    time.sleep(0.5)
    assert store.take_lease(j, "B", 10) == 2  # expired: B takes it, epoch 2
    with pytest.raises(LeaseLostError):  # A is fenced out, nothing written
        store.save_generation(j, {"generation": 1}, {"s": "A"}, owner="A", epoch=1)
    assert store.generations_since(j, 0) == [{"generation": 0}]
    assert not store.set_status(j, "done", owner="A", epoch=1)
    store.save_generation(j, {"generation": 1}, {"s": "B"}, owner="B", epoch=2)
    assert store.renew_leases("B", 10, {j: 2}) == ({j}, set())
    assert store.renew_leases("A", 10, {j: 1}) == (set(), set())
    assert store.request_cancel(j)
    assert store.renew_leases("B", 10, {j: 2}) == ({j}, {j})
    assert store.expired_leases(limit=5) == []
    assert store.set_status(j, "interrupted", owner="B", epoch=2)  # terminal: lease released
    assert not store.request_cancel(j)
    row = store.get_job(j)
    assert row is not None and row["lease_owner"] is None and not row["cancel_requested"]
    assert store.resume_job(j, "C", 10) == 3
    assert store.resume_job(j, "D", 10) is None  # queued now: a second resume loses
    legacy = _job(store)  # a live job without a lease (a row from before leases)
    assert legacy in store.expired_leases(limit=5)


def test_ten_replicas_race_for_one_expired_lease(db_url: str) -> None:
    """Exactly one of 10 concurrent take-over attempts wins, round after round."""
    replicas = [Store(db_url) for _ in range(10)]
    try:
        jobs = [_job(replicas[0], owner="dead", lease_s=0.05) for _ in range(5)]
        time.sleep(0.2)
        for j in jobs:
            barrier = threading.Barrier(10)
            won: list[tuple[int, int | None]] = []

            def attempt(
                i: int,
                job_id: str = j,
                gate: threading.Barrier = barrier,
                out: list[tuple[int, int | None]] = won,
            ) -> None:
                gate.wait()
                out.append((i, replicas[i].take_lease(job_id, f"r{i}", 30)))

            threads = [threading.Thread(target=attempt, args=(i,)) for i in range(10)]
            for t in threads:
                t.start()
            for t in threads:
                t.join(30)
            winners = [(i, e) for i, e in won if e is not None]
            assert len(won) == 10 and len(winners) == 1, won
            i, epoch = winners[0]
            row = replicas[0].get_job(j)
            assert row is not None and row["lease_owner"] == f"r{i}" and epoch == 2
            assert row["lease_epoch"] == 2  # taken once: one increment
    finally:
        for r in replicas:
            r.close()


# caps ---------------------------------------------------------------------------
def test_prune_keeps_the_newest_and_never_live_jobs(store: Store) -> None:
    ids = []
    for i, status in enumerate(["done", "interrupted", "failed", "queued", "done", "cancelled"]):
        j = _job(store)
        if status != "queued":
            store.set_status(j, status)
        ids.append(j)
        time.sleep(0.01 * (i + 1) / (i + 1))  # distinct update times
    gone = store.prune_jobs(3)
    # 6 jobs, keep 3: the three oldest finished ones go, interrupted last, queued never
    assert gone == [ids[0], ids[2], ids[4]]
    left = {j["id"] for j in store.list_jobs(limit=10, offset=0)[0]}
    assert left == {ids[1], ids[3], ids[5]}
    assert store.prune_jobs(1) == [ids[5], ids[1]]
    assert store.prune_jobs(0) == []  # the queued job stays


# migrations ---------------------------------------------------------------------
def test_migrations_build_exactly_the_schema_the_code_uses(store: Store) -> None:
    with store.engine.connect() as c:
        diffs = compare_metadata(MigrationContext.configure(c), metadata)
    assert diffs == []
    assert store.revision == HEAD and store.migrated_from is None  # created from empty


def _old_schema() -> MetaData:
    """The tables exactly as ``metadata.create_all`` made them before migrations."""
    md = MetaData()
    Table(
        "designs",
        md,
        Column("id", String(36), primary_key=True),
        Column("name", String(200), nullable=False),
        Column("vehicle", String(20), nullable=False),
        Column("body", Text, nullable=False),
        Column("created_at", Float, nullable=False),
    )
    Table(
        "jobs",
        md,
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
    Table(
        "generations",
        md,
        Column("job_id", String(36), ForeignKey("jobs.id", ondelete="CASCADE"), nullable=False),
        Column("generation", Integer, nullable=False),
        Column("summary", Text, nullable=False),
        UniqueConstraint("job_id", "generation", name="uq_job_generation"),
    )
    Table(
        "checkpoints",
        md,
        Column("job_id", String(36), ForeignKey("jobs.id", ondelete="CASCADE"), primary_key=True),
        Column("generation", Integer, nullable=False),
        Column("state", Text, nullable=False),
    )
    return md


def test_a_database_of_the_previous_schema_upgrades_with_its_rows(db_url: str) -> None:
    engine = create_engine(db_url)
    _old_schema().create_all(engine)
    with engine.begin() as c:
        c.execute(
            text(
                "INSERT INTO jobs (id, status, config, seed, vehicle, created_at, updated_at, "
                "generations_done) VALUES ('j1', 'running', '{\"seed\": 3}', 3, 'half-car', "
                "1.0, 2.0, 0)"
            )
        )
        c.execute(text("INSERT INTO generations VALUES ('j1', 0, '{\"generation\": 0}')"))
        c.execute(text("INSERT INTO checkpoints VALUES ('j1', 0, '{\"pop\": [1]}')"))
        c.execute(
            text("INSERT INTO designs VALUES ('d1', 'old', 'quarter-car', '{\"params\": {}}', 1.0)")
        )
    engine.dispose()
    store = Store(db_url)
    try:
        assert store.migrated_from == "0001 (unversioned)" and store.revision == HEAD
        job = store.get_job("j1")
        assert job is not None
        assert (job["kind"], job["status"], job["config"], job["lease_epoch"]) == (
            "ga",
            "running",
            {"seed": 3},
            0,
        )
        assert store.generations_with_times("j1", 0) == [({"generation": 0}, None)]
        assert store.checkpoint("j1") == {"generation": 0, "state": {"pop": [1]}}
        d = store.get_design("d1")
        assert d is not None and d["name"] == "old"
        # the upgraded database works as a new one, and reopening migrates nothing
        store.save_generation("j1", {"generation": 1}, {"pop": [2]})
        with store.engine.connect() as c:
            assert compare_metadata(MigrationContext.configure(c), metadata) == []
    finally:
        store.close()
    again = Store(db_url)
    assert again.migrated_from == HEAD
    again.close()


# PostgreSQL NOTIFY ----------------------------------------------------------------
def test_postgres_notifies_each_stored_generation(pg_url: str) -> None:
    from app.notify import PgListener

    store = Store(pg_url)
    got: list[str | None] = []
    arrived = threading.Event()

    def on_event(job_id: str | None) -> None:
        got.append(job_id)
        if job_id is not None:
            arrived.set()

    listen_url = store.listen_url()
    assert listen_url is not None
    listener = PgListener(listen_url, on_event)
    listener.start()
    try:
        assert listener.connected.wait(10)
        j = _job(store)
        store.save_generation(j, {"generation": 0}, {"s": 0})
        assert arrived.wait(5)
        assert got[0] is None and j in got  # a wake-all on connect, then the job's id
    finally:
        listener.stop()
        store.close()


def test_a_database_without_a_sql_clock_stores_generations_with_this_process_s(
    tmp_path: Path,
) -> None:
    # the prepared statements of save_generation bind this process's clock where the
    # dialect has none that _now() reads in SQL (neither SQLite nor PostgreSQL); posed
    # here as SQLite that says it is another database
    class OtherDialect(Store):
        @property
        def dialect(self) -> str:
            return "other"

    store = OtherDialect(f"sqlite:///{tmp_path}/other.db")
    try:
        j = _job(store)
        before = time.time()
        store.save_generation(j, {"generation": 0, "best": 1.0}, {"s": 0})
        store.save_generation(j, {"generation": 1, "best": 0.5}, {"s": 1})
        got = store.generations_since(j, 0)
        assert [g["generation"] for g in got] == [0, 1]
        assert store.get_job(j)["generations_done"] == 1
        assert store.get_job(j)["updated_at"] >= before
    finally:
        store.close()
