"""Security: the access token, binding, CORS, Origin checks, headers, logs, no unsafe loads."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import urllib.error
import urllib.request
from collections.abc import Callable
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from pydantic import ValidationError
from starlette.websockets import WebSocketDisconnect
from websockets.sync.client import connect

from app import worker
from app.main import STATIC_DIR
from app.security import RedactTokenFilter, origin_allowed, redact, requires_token
from app.settings import Settings, is_loopback
from core.optimisation.ga.config import GAConfig

from .conftest import Server, free_port

Factory = Callable[..., TestClient]
TOKEN = "s3cret-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
APP_DIR = Path(__file__).resolve().parents[2] / "app"
SMALL = {"population": 20, "generations": 3}


def _err(r: Any, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    e: dict[str, Any] = r.json()["error"]
    assert e["status"] == status and e["message"] and isinstance(e["details"], list)
    return e


# binding ------------------------------------------------------------------------
def test_loopback_by_default_and_other_addresses_need_a_token() -> None:
    assert Settings().host == "127.0.0.1" and Settings().access_token is None
    for host in ("127.0.0.1", "127.8.9.10", "localhost", "::1", "[::1]"):
        assert is_loopback(host), host
    for host in ("0.0.0.0", "::", "", "192.168.1.5", "example.com"):
        assert not is_loopback(host), host
        with pytest.raises(ValidationError, match="needs an access token"):
            Settings(host=host)
        assert Settings(host=host, access_token=TOKEN).token == TOKEN
    with pytest.raises(ValidationError, match="fewer than the minimum 16"):
        Settings(access_token="short")
    assert Settings(access_token="  ").access_token is None  # STUDIO_ACCESS_TOKEN= means unset
    assert TOKEN not in repr(Settings(access_token=TOKEN))


def test_serve_on_all_interfaces_without_a_token_refuses_to_start(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "STUDIO_ACCESS_TOKEN"}
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "app.cli",
            "serve",
            "--host",
            "0.0.0.0",
            "--port",
            str(free_port()),
            "--db",
            f"sqlite:///{tmp_path}/s.db",
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert p.returncode == 2
    assert "refusing to start" in p.stderr and "STUDIO_ACCESS_TOKEN" in p.stderr
    assert "0.0.0.0" in p.stderr and "Suspension Studio on" not in p.stdout


# the token ----------------------------------------------------------------------
def _api_operations(c: TestClient) -> list[tuple[str, str]]:
    ops = []
    for path, methods in c.get("/openapi.json").json()["paths"].items():
        concrete = path.replace("{vehicle}", "quarter-car").replace("{design_id}", "x")
        concrete = concrete.replace("{job_id}", "x")
        ops += [(m.upper(), concrete) for m in methods]
    return ops


def test_every_api_call_needs_the_token(client_factory: Factory) -> None:
    c = client_factory(access_token=TOKEN)
    ops = _api_operations(c)
    assert len(ops) >= 15
    for method, path in ops:
        if path == "/api/health":
            continue
        for headers in (
            {},
            {"Authorization": "Bearer wrong-token-0123456789"},
            {"Authorization": f"Basic {TOKEN}"},
            {"Authorization": TOKEN},
        ):
            r = c.request(method, path, headers=headers)
            e = _err(r, 401)
            assert "access token" in e["message"] and TOKEN not in r.text
            assert r.headers["www-authenticate"] == "Bearer"
        # the query parameter is for WebSockets only
        _err(c.request(method, f"{path}?token={TOKEN}"), 401)
    # with the token: through to the routes
    assert c.get("/api/presets", headers=AUTH).status_code == 200
    assert c.get("/api/presets", headers={"authorization": f"bearer {TOKEN}"}).status_code == 200
    assert (
        c.post("/api/simulate", json={"outputs": ["body_position"]}, headers=AUTH).status_code
        == 200
    )
    assert c.get("/api/ga/jobs/x", headers=AUTH).status_code == 404


def test_what_stays_open_with_a_token(client_factory: Factory) -> None:
    c = client_factory(access_token=TOKEN)
    assert c.get("/api/health").json()["status"] == "ok"  # liveness probes
    assert c.get("/").status_code == 200  # the dashboard page asks for the token itself
    assert c.get("/vendor/plotly.min.js").status_code == 200
    assert c.get("/js/main.js").status_code == 200
    assert c.get("/docs").status_code == 200 and c.get("/openapi.json").status_code == 200
    _err(c.get("/api/presets"), 401)  # the presets are API data: token required
    schema = c.get("/openapi.json").json()
    assert schema["components"]["securitySchemes"]["bearer"]["scheme"] == "bearer"
    assert schema["paths"]["/api/health"]["get"]["security"] == []
    assert schema["paths"]["/api/presets"]["get"]["security"] == [{"bearer": []}]


def _ws_refused(c: TestClient, url: str, **kw: Any) -> WebSocketDisconnect:
    with pytest.raises(WebSocketDisconnect) as exc, c.websocket_connect(url, **kw) as ws:
        ws.receive_json()
    return exc.value


@pytest.mark.timeout(60)
def test_every_websocket_needs_the_token(client_factory: Factory) -> None:
    c = client_factory(access_token=TOKEN)
    job = c.post("/api/ga/jobs", json=SMALL, headers=AUTH).json()
    url = f"/api/ga/jobs/{job['id']}/stream"
    for bad in (url, f"{url}?token=wrong", f"{url}?since=0&token="):
        exc = _ws_refused(c, bad)
        assert exc.code == 4401 and "access token" in exc.reason
    assert _ws_refused(c, "/api/ga/jobs/nope/stream").code == 4401  # before the job lookup
    for kw in ({"headers": AUTH}, {}):
        target = url if kw else f"{url}?since=0&token={TOKEN}"
        with c.websocket_connect(target, **kw) as ws:
            while (m := ws.receive_json())["type"] != "terminal":
                pass
        assert m["status"] == "done"


# Origin and CORS -----------------------------------------------------------------
def test_origin_rule() -> None:
    assert origin_allowed("http://127.0.0.1:8000", "127.0.0.1:8000")
    assert origin_allowed("http://LOCALHOST:8000/", "localhost:8000")
    assert not origin_allowed("http://127.0.0.1:9000", "127.0.0.1:8000")  # other port
    assert not origin_allowed("https://evil.example", "127.0.0.1:8000")
    assert not origin_allowed("null", "127.0.0.1:8000")
    assert origin_allowed("https://app.example", "127.0.0.1:8000", ["https://app.example"])
    assert requires_token("/api") and requires_token("/api/health/") and not requires_token("/")


@pytest.mark.timeout(60)
def test_websocket_origin_is_checked(client_factory: Factory) -> None:
    c = client_factory(cors_origins=["https://app.example"])
    job = c.post("/api/ga/jobs", json=SMALL).json()
    url = f"/api/ga/jobs/{job['id']}/stream"
    for origin in ("https://evil.example", "http://testserver:9999", "null"):
        exc = _ws_refused(c, url, headers={"origin": origin})
        assert exc.code == 4403 and "origin" in exc.reason
    for headers in ({}, {"origin": "http://testserver"}, {"origin": "https://app.example"}):
        with c.websocket_connect(url, headers=headers) as ws:
            assert ws.receive_json()["type"] in ("generation", "terminal")


def test_cors_is_closed_by_default(client: TestClient) -> None:
    evil = {"origin": "https://evil.example"}
    r = client.get("/api/health", headers=evil)
    assert r.status_code == 200 and "access-control-allow-origin" not in r.headers
    pre = client.options("/api/simulate", headers={**evil, "access-control-request-method": "POST"})
    assert "access-control-allow-origin" not in pre.headers
    # a state-changing call from a foreign page is refused outright (no CSRF on loopback)
    e = _err(client.post("/api/ga/jobs", headers=evil), 403)
    assert "cross-origin" in e["message"]
    _err(
        client.post(
            "/api/designs", json={"name": "x", "controller": {"kind": "passive"}}, headers=evil
        ),
        403,
    )
    assert client.get("/api/ga/jobs").json()["total"] == 0  # nothing was started
    same = client.post(
        "/api/simulate",
        json={"outputs": ["body_position"]},
        headers={"origin": "http://testserver"},
    )
    assert same.status_code == 200


def test_cors_origins_open_exactly_those(client_factory: Factory) -> None:
    c = client_factory(cors_origins=["https://app.example"])
    ok = {"origin": "https://app.example"}
    r = c.get("/api/health", headers=ok)
    assert r.headers["access-control-allow-origin"] == "https://app.example"
    pre = c.options(
        "/api/simulate",
        headers={
            **ok,
            "access-control-request-method": "POST",
            "access-control-request-headers": "authorization",
        },
    )
    assert pre.status_code == 200 and "authorization" in pre.headers["access-control-allow-headers"]
    assert (
        c.post("/api/simulate", json={"outputs": ["body_position"]}, headers=ok).status_code == 200
    )
    other = c.get("/api/health", headers={"origin": "https://evil.example"})
    assert "access-control-allow-origin" not in other.headers


# headers -------------------------------------------------------------------------
class _Scripts(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.scripts: list[dict[str, str | None]] = []
        self.inline_handlers: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "script":
            self.scripts.append(dict(attrs))
        self.inline_handlers += [k for k, _ in attrs if k.startswith("on")]


def test_security_headers_on_every_answer(client_factory: Factory) -> None:
    c = client_factory(max_body_bytes=2048, access_token=TOKEN)
    answers = {
        "page": c.get("/"),
        "plotly": c.get("/vendor/plotly.min.js"),
        "module": c.get("/js/main.js"),
        "health": c.get("/api/health"),
        "presets": c.get("/api/presets", headers=AUTH),
        "401": c.get("/api/presets"),
        "404": c.get("/api/designs/nope", headers=AUTH),
        "413": c.post("/api/designs", content=b"x" * 5000, headers=AUTH),
        "422": c.post("/api/simulate", json={"x": 1}, headers=AUTH),
        "static 404": c.get("/no/such/file"),
    }
    for name, r in answers.items():
        h = r.headers
        assert h["x-content-type-options"] == "nosniff", name
        assert h["x-frame-options"] == "DENY", name
        assert h["referrer-policy"] == "no-referrer", name
        csp = h["content-security-policy"]
        for d in (
            "default-src 'self'",
            "style-src 'self' 'unsafe-inline'",
            "object-src 'none'",
            "frame-ancestors 'none'",
            "base-uri 'none'",
            "connect-src 'self'",
        ):
            assert d in csp, (name, d)
        script_src = next(p for p in csp.split(";") if p.strip().startswith("script-src"))
        assert "'unsafe-inline'" not in script_src and "http" not in script_src, name
    assert answers["presets"].headers["cache-control"] == "no-store"
    assert answers["page"].headers["content-type"].startswith("text/html")
    assert "ws://testserver" in answers["page"].headers["content-security-policy"]
    # /docs loads Swagger UI from its CDN: its own policy, still no framing
    docs = c.get("/docs").headers["content-security-policy"]
    assert "https://cdn.jsdelivr.net" in docs and "frame-ancestors 'none'" in docs


def test_the_dashboard_fits_its_policy() -> None:
    """Same-origin scripts only, no inline script or handler: 'self' is enough."""
    page = _Scripts()
    page.feed((STATIC_DIR / "index.html").read_text())
    assert page.scripts and all(s.get("src", "").startswith("/") for s in page.scripts)
    assert {"/vendor/plotly.min.js", "/js/main.js"} <= {s["src"] for s in page.scripts}
    assert not page.inline_handlers


# logs ----------------------------------------------------------------------------
def test_redaction() -> None:
    assert (
        redact('"GET /x?since=2&token=abc HTTP/1.1"')
        == '"GET /x?since=2&token=[redacted] HTTP/1.1"'
    )
    assert redact("Authorization: Bearer abc.def") == "Authorization: Bearer [redacted]"
    assert redact(f"the token {TOKEN} leaked", TOKEN) == "the token [redacted] leaked"
    import logging

    rec = logging.LogRecord("x", 20, "f", 1, '%s - "%s %s"', ("a", "GET", "/p?token=q"), None)
    assert RedactTokenFilter().filter(rec) and rec.getMessage() == 'a - "GET /p?token=[redacted]"'


@pytest.mark.timeout(180)
def test_the_token_never_reaches_the_logs(
    server_factory: type[Server], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("STUDIO_ACCESS_TOKEN", TOKEN)
    srv = server_factory()
    req = urllib.request.Request(f"{srv.url}/api/presets", headers=AUTH)
    with urllib.request.urlopen(req, timeout=30) as r:
        assert r.status == 200
    for url in (f"{srv.url}/api/presets?token={TOKEN}", f"{srv.url}/api/presets"):
        with pytest.raises(urllib.error.HTTPError) as exc:
            urllib.request.urlopen(url, timeout=30)
        assert exc.value.code == 401
    body = json.dumps(SMALL).encode()
    post = urllib.request.Request(
        f"{srv.url}/api/ga/jobs",
        data=body,
        method="POST",
        headers={**AUTH, "content-type": "application/json"},
    )
    with urllib.request.urlopen(post, timeout=30) as r:
        job = json.loads(r.read())
    with connect(
        f"{srv.ws}/api/ga/jobs/{job['id']}/stream?since=0&token={TOKEN}", open_timeout=30
    ) as ws:
        while json.loads(ws.recv(timeout=120))["type"] != "terminal":
            pass
    with connect(f"{srv.ws}/api/ga/jobs/{job['id']}/stream?token={TOKEN}x", open_timeout=30) as ws:
        with pytest.raises(Exception):  # noqa: B017 - closed 4401
            ws.recv(timeout=30)
        assert ws.close_code == 4401
    srv.kill()
    out = srv.output()  # the server logs to a file (conftest.Server)
    assert "token=[redacted]" in out and "WebSocket /api/ga/jobs" in out  # the lines are there
    assert TOKEN not in out and TOKEN[:12] not in out


# no unsafe loads -------------------------------------------------------------------
UNSAFE_CALLS = {"eval", "exec", "compile", "__import__"}
UNSAFE_MODULES = {"pickle", "cPickle", "dill", "marshal", "shelve", "yaml", "jsonpickle"}


def test_no_eval_pickle_or_yaml_in_the_app() -> None:
    for path in sorted(APP_DIR.rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
                assert node.func.id not in UNSAFE_CALLS, f"{path}:{node.lineno}"
            if isinstance(node, ast.Import):
                assert not {a.name.split(".")[0] for a in node.names} & UNSAFE_MODULES, path
            if isinstance(node, ast.ImportFrom):
                assert (node.module or "").split(".")[0] not in UNSAFE_MODULES, path


def test_the_process_pool_pickles_only_json() -> None:
    """What crosses to the spawn workers (and back) is our own JSON: a str and JSON dicts."""
    cfg = GAConfig(population=8, generations=2).model_dump_json()
    state, summary, _ = worker.ga_initial(cfg)
    for payload in (state, summary):
        assert json.loads(json.dumps(payload)) == payload
    nxt, summary, _ = worker.ga_step(cfg, json.loads(json.dumps(state)))
    assert json.loads(json.dumps(nxt)) == nxt and json.loads(json.dumps(summary)) == summary
