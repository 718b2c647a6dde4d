"""Every endpoint through TestClient: success and failure, one error shape."""

from __future__ import annotations

import base64
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

PAPER_POLES = [[-2.31, 2.938], [-2.31, -2.938], [-23.233, 31.343], [-23.233, -31.343]]


def _err(r: Any, status: int) -> dict[str, Any]:
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error"}
    e = body["error"]
    assert e["status"] == status and e["message"] and isinstance(e["details"], list)
    return e


def test_health_and_presets(client: TestClient) -> None:
    assert client.get("/api/health").json()["status"] == "ok"
    p = client.get("/api/presets").json()
    f = p["quarter_car"]["fields"]["sprung_mass"]
    assert f["value"] == 4500.0 and f["unit"] == "kg" and f["exclusive_minimum"]
    assert p["half_car"]["fields"]["bogie_pitch_inertia"]["value"] == pytest.approx(66.08)
    assert "pivot_stiffness, pivot_damping" in p["half_car"]["assumptions"]
    assert p["ga"]["defaults"]["population"] == 100
    assert p["fsfb_poles"][0] == [-2.31, 2.938]


def test_openapi_docs(client: TestClient) -> None:
    assert client.get("/docs").status_code == 200
    paths = client.get("/openapi.json").json()["paths"]
    for path in (
        "/api/simulate",
        "/api/ga/jobs",
        "/api/designs/{design_id}",
        "/api/models/{vehicle}",
    ):
        assert path in paths


def test_model_endpoint(client: TestClient) -> None:
    r = client.post("/api/models/quarter-car")
    assert r.status_code == 200
    m = r.json()
    assert np.array(m["A"]).shape == (4, 4) and np.array(m["B"]).shape == (4, 2)
    assert m["state_names"] == ["Z2", "dZ2/dt", "Z2-Z1", "dZ2/dt-dZ1/dt"]
    assert m["controllability"]["rank"] == 4
    # reference: paper eq. (20)
    assert m["transfer_function_road_to_body"]["num"][0] == pytest.approx(24.127, abs=1e-3)
    h = client.post("/api/models/half-car", json={"params": {"pivot_stiffness": 5e7}}).json()
    assert np.array(h["A"]).shape == (14, 14) and h["params"]["pivot_stiffness"] == 5e7
    assert len(h["modes"]) == 7


@pytest.mark.parametrize(
    ("body", "field"),
    [
        ({"params": {"sprung_mass": 0}}, "sprung_mass"),
        ({"params": {"tyre_damping": -1}}, "tyre_damping"),
        ({"params": {"sprung_mas": 1}}, "sprung_mas"),
        ({"params": {"sprung_mass": 1e300}}, "sprung_mass"),
    ],
)
def test_model_bad_params_name_the_field(
    client: TestClient, body: dict[str, Any], field: str
) -> None:
    e = _err(client.post("/api/models/quarter-car", json=body), 422)
    assert field in e["message"]
    assert e["details"][0]["loc"] == ["body", "params", field]


def test_unknown_vehicle(client: TestClient) -> None:
    e = _err(client.post("/api/models/bicycle"), 422)
    assert "vehicle" in e["message"]


def test_design_place(client: TestClient) -> None:
    r = client.post("/api/design/place", json={"poles": PAPER_POLES})
    assert r.status_code == 200
    got = sorted(
        (complex(*p) for p in r.json()["closed_loop_poles"]), key=lambda z: (z.real, z.imag)
    )
    want = sorted((complex(*p) for p in PAPER_POLES), key=lambda z: (z.real, z.imag))
    np.testing.assert_allclose(got, want, rtol=1e-8)
    specs = client.post(
        "/api/design/place",
        json={
            "specs": {
                "overshoot_pct": 25,
                "settling_time_s": 1.8,
                "steady_state_error_pct": 2,
                "rms_body_accel_m_s2": 0.315,
                "working_space_m": 0.127,
            }
        },
    ).json()
    # reference: eqs. (7)-(8): Re = -4/Ts
    assert specs["closed_loop_poles"][0][0] == pytest.approx(-4 / 1.8, rel=1e-8)
    e = _err(
        client.post("/api/design/place", json={"poles": [[-1, 0], [-1, 0], [-2, 0], [-3, 0]]}), 422
    )
    assert "repeated" in e["message"]
    e = _err(
        client.post("/api/design/place", json={"poles": [[1, 0], [-1, 0], [-2, 0], [-3, 0]]}), 422
    )
    assert "left half-plane" in e["message"]
    _err(client.post("/api/design/place", json={"poles": [[1, 0, 3]]}), 422)


def test_design_lqr(client: TestClient) -> None:
    r = client.post("/api/design/lqr", json={"Q_diag": [1e4, 1e2, 1e3, 1], "R": 1e-8})
    assert r.status_code == 200 and r.json()["riccati_relative_residual"] < 1e-8
    assert r.json()["stable"]
    e = _err(client.post("/api/design/lqr", json={"Q_diag": [1, -1, 1, 1], "R": 1}), 422)
    assert "positive semidefinite" in e["message"]
    e = _err(client.post("/api/design/lqr", json={"Q_diag": [1, 1, 1, 1], "R": 0}), 422)
    assert "R" in e["message"]
    e = _err(client.post("/api/design/lqr", json={"Q": [[1, 2], [3, 4]], "R": 1}), 422)
    assert "Q has shape (2, 2)" in e["message"]
    _err(client.post("/api/design/lqr", json={"R": 1}), 422)


def test_simulate_controllers_and_roads(client: TestClient) -> None:
    r = client.post("/api/simulate", json={})
    assert r.status_code == 200
    b = r.json()
    assert len(b["t"]) == 5001 and b["metrics"]["overshoot_pct"] == pytest.approx(29.43, abs=0.01)
    r = client.post(
        "/api/simulate",
        json={
            "controller": {"kind": "fsfb", "poles": PAPER_POLES},
            "outputs": ["body_position", "actuator_force"],
            "figure": True,
        },
    )
    b = r.json()
    assert set(b["outputs"]) == {"body_position", "actuator_force"}
    y = b["figure"]["data"][0]["y"]  # Plotly's typed array: base64 float64
    y = np.frombuffer(base64.b64decode(y["bdata"]), dtype=y["dtype"]) if isinstance(y, dict) else y
    np.testing.assert_array_equal(y, b["outputs"]["body_position"])
    lqr = client.post(
        "/api/simulate", json={"controller": {"kind": "lqr", "Q_diag": [1, 1, 1, 1], "R": 1e-8}}
    )
    assert lqr.status_code == 200
    bumps = client.post(
        "/api/simulate",
        json={
            "vehicle": "half-car",
            "scenario": {
                "road": {
                    "kind": "bumps",
                    "height_m": 0.3,
                    "wavelength_m": 7,
                    "speed_m_s": 10,
                    "start_m": 50,
                },
                "duration_s": 20,
                "dt_s": 0.005,
            },
            "outputs": ["pitch", "body_velocity"],
        },
    ).json()
    assert bumps["metrics"]["overshoot_pct"] is None  # no step metrics on a road
    assert 8 < bumps["metrics"]["pitch_deg_peak"] < 11
    cos = client.post(
        "/api/simulate",
        json={
            "scenario": {
                "road": {
                    "kind": "half_cosine",
                    "height_m": 0.1,
                    "length_m": 3,
                    "speed_m_s": 10,
                    "start_m": 5,
                }
            }
        },
    )
    assert cos.status_code == 200 and max(cos.json()["road"]["road"]) == pytest.approx(
        0.1, abs=1e-3
    )


@pytest.mark.parametrize(
    ("body", "needle"),
    [
        ({"outputs": ["pitch"]}, "unknown output 'pitch'"),
        ({"scenario": {"duration_s": 0}}, "duration_s"),
        ({"scenario": {"duration_s": 600, "dt_s": 1e-4}}, "limit"),
        ({"scenario": {"road": {"kind": "step", "amplitude_m": float("nan")}}}, "amplitude_m"),
        ({"controller": {"kind": "gain", "K": [1, 2]}}, "K has 2 entries"),
        ({"controller": {"kind": "design", "design_id": "nope"}}, "no design nope"),
        ({"controller": {"kind": "warp"}}, "controller"),
        ({"vehicle": "half-car", "controller": {"kind": "fsfb", "poles": PAPER_POLES}}, "4 given"),
    ],
)
def test_simulate_bad_input(client: TestClient, body: dict[str, Any], needle: str) -> None:
    r = (
        client.post("/api/simulate", json=body)
        if "nan" not in str(body)
        else client.post(
            "/api/simulate",
            content=b'{"scenario": {"road": {"kind": "step", "amplitude_m": NaN}}}',
            headers={"content-type": "application/json"},
        )
    )
    assert r.status_code in (404, 422), r.text
    assert needle in r.json()["error"]["message"] or needle in str(r.json()["error"]["details"])


def test_designs_crud(client: TestClient) -> None:
    r = client.post(
        "/api/designs",
        json={"name": "paper FSFB", "controller": {"kind": "fsfb", "poles": PAPER_POLES}},
    )
    assert r.status_code == 201
    d = r.json()
    assert d["name"] == "paper FSFB" and len(d["controller"]["K"]) == 4
    assert d["metrics"]["overshoot_pct"] == pytest.approx(20.47, abs=0.01)  # our Table 3 FSFB row
    assert client.get(f"/api/designs/{d['id']}").json()["controller"]["K"] == d["controller"]["K"]
    sim = client.post(
        "/api/simulate", json={"controller": {"kind": "design", "design_id": d["id"]}}
    ).json()
    assert sim["metrics"]["overshoot_pct"] == pytest.approx(
        d["metrics"]["overshoot_pct"], rel=1e-12
    )
    page = client.get("/api/designs?limit=1").json()
    assert page["total"] == 1 and page["items"][0]["id"] == d["id"]
    assert client.delete(f"/api/designs/{d['id']}").status_code == 204
    _err(client.get(f"/api/designs/{d['id']}"), 404)
    _err(client.delete(f"/api/designs/{d['id']}"), 404)
    _err(client.post("/api/designs", json={"name": "", "controller": {"kind": "passive"}}), 422)
    _err(client.get("/api/designs?limit=0"), 422)


def test_wrong_vehicle_design(client: TestClient) -> None:
    d = client.post("/api/designs", json={"name": "q", "controller": {"kind": "passive"}}).json()
    e = _err(
        client.post(
            "/api/simulate",
            json={"vehicle": "half-car", "controller": {"kind": "design", "design_id": d["id"]}},
        ),
        422,
    )
    assert "quarter-car" in e["message"]
