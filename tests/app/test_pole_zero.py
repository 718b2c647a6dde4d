"""POST /api/design/pole-zero: the pole-zero map's poles, zeros and spec region (issue 11)."""

from __future__ import annotations

import math

import numpy as np
from fastapi.testclient import TestClient

from core.design.controllers import LQRSpec, design_controller
from core.models.loop import close_loops
from core.models.vehicles import vehicle

SPECS = {
    "overshoot_pct": 25.0,
    "settling_time_s": 1.8,
    "steady_state_error_pct": 2.0,
    "rms_body_accel_m_s2": 0.315,
    "working_space_m": 0.1,
}


def test_spec_region_is_the_specs_own(client: TestClient) -> None:
    r = client.post("/api/design/pole-zero", json={"vehicle": "half-car", "specs": SPECS})
    assert r.status_code == 200, r.text
    region = r.json()["spec_region"]
    # reference: sigma = 4 / Ts (eq. 8); zeta = -ln(Mp) / sqrt(pi^2 + ln^2 Mp) (eq. 7 inverted)
    lnm = math.log(0.25)
    assert abs(region["sigma_1_s"] - 4 / 1.8) < 1e-12
    assert abs(region["zeta"] - (-lnm / math.sqrt(math.pi**2 + lnm**2))) < 1e-12
    assert abs(region["zeta"] - 0.404) < 5e-4  # the expected value, to its 3 digits
    # 14 open-loop poles of the half-car, all listed
    assert len(r.json()["open_loop"]["poles"]) == 14


def test_loop_zeros_vanish_the_closed_loop_transfer(client: TestClient) -> None:
    spec = {"kind": "lqr", "Q_diag": [1.0] * 14, "R": 1e-8}
    r = client.post(
        "/api/design/pole-zero", json={"vehicle": "half-car", "controllers": {"LQR": spec}}
    )
    assert r.status_code == 200, r.text
    a = r.json()
    assert a["road"] == "road_front"
    assert a["spec_region"] is None
    m = vehicle("half-car").model()
    K = design_controller(m, LQRSpec(kind="lqr", Q_diag=[1.0] * 14, R=1e-8)).K
    cl = close_loops(m, K)
    i = m.output_index("pitch")
    zeros = [complex(*z) for z in a["loops"]["LQR"]["zeros"]["pitch"]]
    assert zeros

    # reference: G(s) = c (sI - A)^-1 b + d of the closed loop, evaluated directly
    def g(s: complex) -> complex:
        return complex(cl.C[i] @ np.linalg.solve(s * np.eye(14) - cl.A, cl.B[:, 0]) + cl.D[i, 0])

    poles = np.linalg.eigvals(cl.A)
    for z in zeros:
        if np.min(np.abs(poles - z)) < 1e-6 * max(1.0, abs(z)):
            continue  # cancels a pole
        assert abs(g(z)) < 1e-6 * abs(g(1.01 * z + 0.5))


def test_bad_gain_and_unknown_design_are_4xx(client: TestClient) -> None:
    bad = {"vehicle": "quarter-car", "controllers": {"x": {"kind": "gain", "K": [1, 2, 3]}}}
    assert client.post("/api/design/pole-zero", json=bad).status_code == 422
    ref = {"vehicle": "quarter-car", "controllers": {"x": {"kind": "design", "design_id": "nope"}}}
    assert client.post("/api/design/pole-zero", json=ref).status_code == 404


def test_specs_that_put_the_pair_at_infinity_are_a_422(client: TestClient) -> None:
    specs = {**SPECS, "settling_time_s": 5e-324}  # 4 / Ts overflows
    r = client.post("/api/design/pole-zero", json={"vehicle": "half-car", "specs": specs})
    assert r.status_code == 422, r.text
    assert "specs" in r.json()["error"]["message"]
