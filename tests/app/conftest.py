"""App fixtures: a TestClient on a fresh database, and a real server process."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings


@pytest.fixture
def client(tmp_path: Path) -> Iterator[TestClient]:
    """The app with a thread executor (fast to start) on a temporary SQLite file."""
    app = create_app(Settings(db=f"sqlite:///{tmp_path}/studio.db", executor="thread", workers=2))
    with TestClient(app) as c:
        yield c


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    """``suspension-studio serve`` in its own process group, on a free loopback port."""

    def __init__(self, db: str, *, workers: int = 2) -> None:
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
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                out = self.proc.stdout.read().decode() if self.proc.stdout else ""
                raise RuntimeError(f"server exited: {out}")
            try:
                with urllib.request.urlopen(f"{self.url}/api/health", timeout=1) as r:
                    if r.status == 200:
                        return
            except (urllib.error.URLError, OSError):
                time.sleep(0.2)
        self.kill()
        raise RuntimeError("server did not start in 60 s")

    def kill(self, sig: int = signal.SIGKILL) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
            self.proc.wait(timeout=30)


@pytest.fixture
def server_factory(tmp_path: Path) -> Iterator[type[Server]]:
    started: list[Server] = []

    class Tracked(Server):
        def __init__(self, db: str | None = None, **kw: int) -> None:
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
