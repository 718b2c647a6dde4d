"""The minimal service answers."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings


def test_health() -> None:
    with TestClient(create_app()) as client:
        r = client.get("/api/health")
        assert r.status_code == 200
        assert r.json()["status"] == "ok"
        assert client.get("/").status_code == 200


def test_default_bind_is_loopback() -> None:
    assert Settings().host == "127.0.0.1"
