"""Compression, cache headers and decimated simulation answers (issue 11, finding 13)."""

from __future__ import annotations

import gzip

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import _plotly_js

GZIP = {"Accept-Encoding": "gzip"}
IDENTITY = {"Accept-Encoding": "identity"}

STEP_OUTPUTS = ["body_position", "body_acceleration", "working_space", "actuator_force"]


def test_plotly_is_served_gzipped_with_cache_headers(client: TestClient) -> None:
    raw = _plotly_js().read_bytes()  # the reference: the installed plotly package's file
    r = client.get("/vendor/plotly.min.js", headers=GZIP)
    assert r.status_code == 200
    assert r.headers["content-encoding"] == "gzip"
    assert "accept-encoding" in r.headers["vary"].lower()
    assert r.content == raw  # httpx decoded it: the same bytes
    # a 4.8 MB minified bundle compresses to well under a third (measured ~1.4 MB)
    assert r.num_bytes_downloaded < len(raw) / 3
    cache = r.headers["cache-control"]
    assert "public" in cache
    assert int(cache.split("max-age=")[1].split(",")[0]) >= 24 * 3600
    etag = r.headers["etag"]
    again = client.get("/vendor/plotly.min.js", headers={**GZIP, "If-None-Match": etag})
    assert again.status_code == 304
    assert again.content == b""


def test_plotly_without_gzip_is_the_plain_file(client: TestClient) -> None:
    r = client.get("/vendor/plotly.min.js", headers=IDENTITY)
    assert r.status_code == 200
    assert "content-encoding" not in r.headers
    assert r.num_bytes_downloaded == len(r.content) == _plotly_js().stat().st_size
    assert r.headers["etag"]


def test_simulate_is_gzipped_when_accepted(client: TestClient) -> None:
    lqr = {"kind": "lqr", "Q_diag": [1.0, 1.0, 1.0, 1.0], "R": 1e-8}
    body = {"vehicle": "quarter-car", "controller": lqr}
    z = client.post("/api/simulate", json=body, headers=GZIP)
    plain = client.post("/api/simulate", json=body, headers=IDENTITY)
    assert z.status_code == plain.status_code == 200
    assert z.headers["content-encoding"] == "gzip"
    assert "content-encoding" not in plain.headers
    assert z.json() == plain.json()
    # JSON of floats compresses at least 2x (measured ~2.6x on this answer)
    assert z.num_bytes_downloaded < plain.num_bytes_downloaded / 2


def test_dashboard_files_are_gzipped_and_revalidated(client: TestClient) -> None:
    r = client.get("/js/plots.js", headers=GZIP)
    assert r.status_code == 200
    assert r.headers["content-encoding"] == "gzip"
    assert r.headers["cache-control"] == "no-cache"
    again = client.get("/js/plots.js", headers={**GZIP, "If-None-Match": r.headers["etag"]})
    assert again.status_code == 304


def test_small_answers_are_not_compressed(client: TestClient) -> None:
    r = client.get("/api/health", headers=GZIP)
    assert r.status_code == 200
    assert "content-encoding" not in r.headers


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
def test_max_points_keeps_metrics_and_peaks(client: TestClient, vehicle: str) -> None:
    n = 4 if vehicle == "quarter-car" else 14
    body = {
        "vehicle": vehicle,
        "controller": {"kind": "lqr", "Q_diag": [1.0] * n, "R": 1e-8},
        "outputs": STEP_OUTPUTS,
    }
    full = client.post("/api/simulate", json=body).json()
    small = client.post("/api/simulate", json={**body, "max_points": 1500}).json()
    assert "samples" not in full  # the default answer is unchanged: every sample
    assert small["samples"] == {"returned": len(small["t"]), "of": len(full["t"])}
    assert len(small["t"]) <= 1500 < len(full["t"])
    # the kept instants are instants of the full grid, in order, the ends included
    t_full = np.asarray(full["t"])
    idx = np.searchsorted(t_full, small["t"])
    assert np.array_equal(t_full[idx], small["t"])
    assert idx[0] == 0 and idx[-1] == t_full.size - 1
    assert np.all(np.diff(idx) > 0)
    for part in ("outputs", "road"):
        for k, v in full[part].items():
            kept = np.asarray(small[part][k])
            assert np.array_equal(kept, np.asarray(v)[idx])  # samples, not interpolation
            assert kept.max() == max(v) and kept.min() == min(v)  # every peak survives
    # the metrics are those of the full grid, bit for bit
    assert small["metrics"] == full["metrics"]
    assert small["spec_check"] == full["spec_check"]


def test_max_points_at_least_the_grid_returns_everything(client: TestClient) -> None:
    full = client.post("/api/simulate", json={}).json()
    same = client.post("/api/simulate", json={"max_points": len(full["t"])}).json()
    assert same["t"] == full["t"]
    assert same["samples"] == {"returned": len(full["t"]), "of": len(full["t"])}


def test_max_points_below_the_minimum_is_a_422(client: TestClient) -> None:
    r = client.post("/api/simulate", json={"max_points": 10})
    assert r.status_code == 422
    err = r.json()["error"]
    assert "max_points" in err["message"]
    assert "100" in err["message"]


def test_gzip_round_trip_is_standard(client: TestClient) -> None:
    """The compressed bytes are plain gzip (RFC 1952): any client can read them."""
    with client.stream("GET", "/vendor/plotly.min.js", headers=GZIP) as r:
        wire = b"".join(r.iter_raw())
    assert gzip.decompress(wire) == _plotly_js().read_bytes()


def test_a_client_without_gzip_gets_the_plain_answer_with_vary_once(client: TestClient) -> None:
    # the answer of a client that does not accept gzip passes by the compressor (app.compression)
    # and still says that it varies with Accept-Encoding, once, as Starlette's wrapper said it
    r = client.post("/api/simulate", json={}, headers=IDENTITY)
    assert r.status_code == 200 and "content-encoding" not in r.headers
    assert r.headers["vary"].lower().count("accept-encoding") == 1
    assert r.num_bytes_downloaded == len(r.content) > 100_000
    r = client.get("/vendor/plotly.min.js", headers=IDENTITY)  # sets Vary itself
    assert r.headers["vary"].lower().count("accept-encoding") == 1
    zipped = client.post("/api/simulate", json={}, headers=GZIP)
    assert zipped.headers["content-encoding"] == "gzip"
    assert zipped.headers["vary"].lower().count("accept-encoding") == 1
