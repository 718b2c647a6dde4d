"""App fixtures: a TestClient on a fresh database, and a real server process."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Coroutine, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

from .pg import pg_url, postgres_server  # fixtures shared by the app tests

__all__ = ["pg_url", "postgres_server"]


#: Starlette's TestClient sends ``Host: testserver``; the trusted-hosts check (on by
#: default for loopback binds) would refuse it. Set when this conftest loads, before any
#: test module builds an app at import or in a module fixture; tests of the default
#: remove it (``monkeypatch.delenv``), and so does :class:`Server` for real servers.
TEST_HOSTS = '["localhost", "127.0.0.1", "::1", "testserver"]'
os.environ["STUDIO_ALLOWED_HOSTS"] = TEST_HOSTS


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    """The app with a thread executor (fast to start) on a temporary SQLite file."""
    app = create_app(Settings(db=f"sqlite:///{tmp_path}/studio.db", executor="thread", workers=2))
    with TestClient(app) as c:
        yield c


def run_coroutine(coro: Coroutine[Any, Any, Any]) -> Any:
    """``asyncio.run(coro)`` in a thread of its own.

    With pytest-xdist a worker may have run the browser tests first, whose
    session-wide Playwright (sync API) keeps an event loop running in the main
    thread; ``asyncio.run`` refuses to start there.
    """
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coro).result()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """``suspension-studio serve`` in its own process group, on a free loopback port.

    ``env`` adds ``STUDIO_*`` settings; the trusted-hosts default of a loopback
    bind applies (the tests' ``testserver`` exception is removed).
    """

    def __init__(self, db: str, *, workers: int = 2, env: dict[str, str] | None = None) -> None:
        environ = {k: v for k, v in os.environ.items() if k != "STUDIO_ALLOWED_HOSTS"}
        environ.update(env or {})
        # a file, not a pipe: a pipe nobody reads fills up and blocks the server's logging
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 (closed with the process)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}"
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "app.cli",
                "serve",
                "--port",
                str(self.port),
                "--db",
                db,
                "--workers",
                str(workers),
            ],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env=environ,
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited: {self.output()}")
            try:
                with urllib.request.urlopen(f"{self.url}/api/health", timeout=1) as r:
                    if r.status == 200:
                        return
            except (urllib.error.URLError, OSError):
                time.sleep(0.2)
        self.kill()
        raise RuntimeError("server did not start in 60 s")

    def output(self) -> str:
        """What the server printed so far."""
        self.log.seek(0)
        return self.log.read().decode(errors="replace")

    def kill(self, sig: int = signal.SIGKILL) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
            self.proc.wait(timeout=30)


@pytest.fixture
def server_factory(tmp_path: Path) -> Iterator[type[Server]]:
    started: list[Server] = []

    class Tracked(Server):
        def __init__(self, db: str | None = None, **kw: Any) -> None:
            super().__init__(db or f"sqlite:///{tmp_path}/studio.db", **kw)
            started.append(self)

    yield Tracked
    for s in started:
        s.kill()


@pytest.fixture
def client_factory(tmp_path: Path) -> Iterator[Callable[..., TestClient]]:
    """``client_factory(**settings)``: TestClients (thread executor) with settings of their own.

    Each gets its own SQLite file unless ``db`` is given; all are closed at the end.
    """
    opened: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
        n = len(opened)
        kw: dict[str, Any] = {
            "db": f"sqlite:///{tmp_path}/studio-{n}.db",
            "executor": "thread",
            "workers": 2,
            **overrides,
        }
        c = TestClient(create_app(Settings(**kw)))
        c.__enter__()
        opened.append(c)
        return c

    yield make
    for c in reversed(opened):
        c.__exit__(None, None, None)
