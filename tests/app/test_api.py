"""Every endpoint through TestClient: success and failure, one error shape."""

from __future__ import annotations

import base64
import json
import subprocess
import sys
from pathlib import Path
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
    assert f["value"] == 4500.0 and f["unit"] == "kg" and f["minimum"] == 1.0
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
        "/api/models/quarter-car",
        "/api/models/half-car",
    ):
        assert path in paths
    # every answer's schema says what comes back (issue 14)
    for path, ops in paths.items():
        for method, op in ops.items():
            for status, resp in op["responses"].items():
                if status.startswith("2") and status != "204":
                    schema = resp["content"]["application/json"]["schema"]
                    assert "$ref" in schema or "properties" in schema, (method, path, status)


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
    _err(client.post("/api/models/bicycle"), 404)  # one path per vehicle
    e = _err(client.post("/api/simulate", json={"vehicle": "bicycle"}), 422)
    assert "vehicle" in e["message"] or "bicycle" in e["message"]


def test_metrics_registry(client: TestClient) -> None:
    # reference: core.simulation.metric_registry, served as is; every key is <signal>_<stat>_<unit>
    m = client.get("/api/metrics").json()["metrics"]
    wk = m["body_accel_wk_rms_m_s2"]
    assert (wk["signal"], wk["stat"], wk["unit_token"]) == ("body_accel", "wk_rms", "m_s2")
    for key, info in m.items():
        assert key == f"{info['signal']}_{info['stat']}_{info['unit_token']}"
        assert info["label"] and info["description"]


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
            "method": "formula",
            "specs": {
                "overshoot_pct": 25,
                "settling_time_s": 1.8,
                "steady_state_error_pct": 2,
                "rms_body_accel_m_s2": 0.315,
                "working_space_m": 0.127,
            },
        },
    ).json()
    # reference: eqs. (7)-(8) as printed: Re = -4/Ts for the dominant pair
    assert specs["closed_loop_poles"][0][0] == pytest.approx(-4 / 1.8, rel=1e-8)
    assert specs["method"] == "formula" and specs["meets_specs"] is False  # it misses them
    e = _err(
        client.post("/api/design/place", json={"poles": [[-1, 0], [-1, 0], [-2, 0], [-3, 0]]}), 422
    )
    assert "repeated" in e["message"]
    e = _err(
        client.post("/api/design/place", json={"poles": [[1, 0], [-1, 0], [-2, 0], [-3, 0]]}), 422
    )
    assert "poles" in e["message"] and "less than 0" in e["message"]  # the schema: Re < 0
    _err(client.post("/api/design/place", json={"poles": [[1, 0, 3]]}), 422)


def test_design_lqr(client: TestClient) -> None:
    r = client.post("/api/design/lqr", json={"Q_diag": [1e4, 1e2, 1e3, 1], "R": 1e-8})
    assert r.status_code == 200 and r.json()["riccati_relative_residual"] < 1e-8
    assert r.json()["stable"]
    e = _err(client.post("/api/design/lqr", json={"Q_diag": [1, -1, 1, 1], "R": 1}), 422)
    assert "Q_diag" in e["message"] and "greater than or equal to 0" in e["message"]
    e = _err(
        client.post(
            "/api/design/lqr",
            json={"Q": [[1, 2, 0, 0], [2, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "R": 1},
        ),
        422,
    )
    assert "positive semidefinite" in e["message"]
    e = _err(client.post("/api/design/lqr", json={"Q_diag": [1, 1, 1, 1], "R": 0}), 422)
    assert "R" in e["message"]
    e = _err(client.post("/api/design/lqr", json={"Q": [[1, 2], [3, 4]], "R": 1}), 422)
    assert "Q" in e["message"] and "at least 4 items" in e["message"]
    _err(client.post("/api/design/lqr", json={"R": 1}), 422)


def test_simulate_controllers_and_roads(client: TestClient) -> None:
    r = client.post("/api/simulate", json={})
    assert r.status_code == 200
    b = r.json()
    mp = "body_position_overshoot_pct"
    assert len(b["t"]) == 5001 and b["metrics"][mp] == pytest.approx(29.43, abs=0.01)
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
    # metrics only (outputs=[]) with the figure: the figure's default outputs are plotted
    r = client.post(
        "/api/simulate", json={"controller": {"kind": "passive"}, "figure": True, "outputs": []}
    )
    assert r.status_code == 200, r.text
    b = r.json()
    assert b["outputs"] == {} and len(b["figure"]["data"]) == 4
    assert b["metrics"][mp] == pytest.approx(29.43, abs=0.01)  # as the first request above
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
    assert "body_position_overshoot_pct" not in bumps["metrics"]  # no step metrics on a road
    assert 8 < bumps["metrics"]["pitch_peak_deg"] < 11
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
        ({"outputs": ["pitch"]}, "outputs"),
        ({"scenario": {"duration_s": 0}}, "duration_s"),
        ({"scenario": {"duration_s": 600, "dt_s": 1e-4}}, "limit"),
        ({"scenario": {"road": {"kind": "step", "amplitude_m": float("nan")}}}, "amplitude_m"),
        ({"controller": {"kind": "gain", "K": [1, 2]}}, "at least 4 items"),
        ({"controller": {"kind": "design", "design_id": "nope"}}, "no design nope"),
        ({"controller": {"kind": "warp"}}, "controller"),
        (
            {"vehicle": "half-car", "controller": {"kind": "fsfb", "poles": PAPER_POLES}},
            "at least 14 items",
        ),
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
    # our Table 3 FSFB row: 20.47 % over its final value, 34.08 % above the road step
    assert d["metrics"]["body_position_overshoot_final_pct"] == pytest.approx(20.47, abs=0.01)
    assert d["metrics"]["body_position_overshoot_pct"] == pytest.approx(34.08, abs=0.01)
    assert client.get(f"/api/designs/{d['id']}").json()["controller"]["K"] == d["controller"]["K"]
    sim = client.post(
        "/api/simulate", json={"controller": {"kind": "design", "design_id": d["id"]}}
    ).json()
    mp = "body_position_overshoot_pct"
    assert sim["metrics"][mp] == pytest.approx(d["metrics"][mp], rel=1e-12)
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
        409,  # a valid request; the stored design does not fit it (README "API rules")
    )
    assert "quarter-car" in e["message"]


#: A fuzzed request whose answer made orjson 3.12.0 and 3.13.0 corrupt the heap while
#: serialising its numpy arrays ("realloc(): invalid next size", the process aborted).
_HEAP_CASE = {
    "vehicle": "quarter-car",
    "params": {
        "sprung_mass": 34176.712270146716,
        "unsprung_mass": 123059.43646136492,
        "suspension_stiffness": 4694900776.581989,
        "suspension_damping": 2.1068890852812968e-262,
        "tyre_stiffness": 9264817094.289005,
        "tyre_damping": 88032405.22374132,
    },
    "controller": {
        "kind": "lqr",
        "Q_diag": [0.9, 564368243382.1711, 2.2250738585072014e-308, 0.315],
        "R": 291657178611.91425,
    },
    "scenario": {
        "road": {"kind": "step", "amplitude_m": 1.0},
        "duration_s": 4.7014433746476625,
        "dt_s": 0.001,
    },
    "outputs": ["body_position", "actuator_force"],
    "cost_weights": {"q1_force": 1e-8, "q2_position": 1.0, "q3_velocity": 1.0},
}


def test_numpy_answers_serialise_without_crashing_the_process(tmp_path: Path) -> None:
    # in a child process: a heap corruption aborts it, and the test then fails with its output
    script = (
        "import json, sys\n"
        "from fastapi.testclient import TestClient\n"
        "from app.main import create_app\n"
        "from app.settings import Settings\n"
        f"s = Settings(db='sqlite:///{tmp_path / 'h.db'}', executor='thread',"
        " allowed_hosts=['testserver'])\n"
        "with TestClient(create_app(s)) as c:\n"
        "    r = c.post('/api/simulate', json=json.loads(sys.argv[1]))\n"
        "    print(r.status_code, len(r.json()['outputs']['actuator_force']))\n"
    )
    run = subprocess.run(
        [sys.executable, "-c", script, json.dumps(_HEAP_CASE)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr[-2000:]
    # reference: the grid, round(4.7014 / 0.001) + 1 samples
    assert run.stdout.split() == ["200", str(round(4.7014433746476625 / 0.001) + 1)]


def test_the_openapi_document_is_built_at_start_up(client: TestClient) -> None:
    # the first GET /openapi.json must not build it (about 2 s): the lifespan did
    app = client.app
    assert app.openapi_schema is not None  # type: ignore[attr-defined]
    first = client.get("/openapi.json").json()
    assert first == client.get("/openapi.json").json()
    assert "/api/controller-kinds" in first["paths"]


def test_controller_kinds_are_served_from_the_one_registry(client: TestClient) -> None:
    # reference: core.design.kinds.CONTROLLER_KINDS, and the kinds the specs accept
    from typing import get_args

    from core.design import OUTPUT_FEEDBACK_KINDS
    from core.models import ControllerKind

    kinds = client.get("/api/controller-kinds").json()["kinds"]
    keys = [k["key"] for k in kinds]
    assert keys == [*get_args(ControllerKind), *OUTPUT_FEEDBACK_KINDS]
    assert {k["family"] for k in kinds if k["key"] in OUTPUT_FEEDBACK_KINDS} == {"output_feedback"}
    assert all(k["colour"].startswith("#") and len(k["colour"]) == 7 for k in kinds)
