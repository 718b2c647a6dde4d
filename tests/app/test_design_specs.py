"""Issue 10: designs that meet their specs on the simulated response, and say when they cannot."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.design.feasibility import MAX_EIGENVECTOR_CONDITION
from core.models.presets import PAPER_SPECS

SPECS = PAPER_SPECS.model_dump()


def _simulated(client: TestClient, vehicle: str, K: list[float]) -> dict[str, Any]:
    """The metrics of a gain on the 1 m step, through /api/simulate: an independent route."""
    r = client.post(
        "/api/simulate",
        json={"vehicle": vehicle, "controller": {"kind": "gain", "K": K}, "outputs": []},
    )
    assert r.status_code == 200, r.text
    m: dict[str, Any] = r.json()["metrics"]
    return m


def test_quarter_car_meet_specs_meets_them_on_the_simulated_step(client: TestClient) -> None:
    r = client.post("/api/design/place", json={"specs": SPECS})
    assert r.status_code == 200, r.text
    b = r.json()
    assert b["method"] == "meet_specs" and b["meets_specs"] is True and b["violations"] == []
    assert b["feasibility"] == {"ok": True, "issues": []}
    # the response itself, re-simulated from the returned gain (not the predicted poles)
    m = _simulated(client, "quarter-car", b["K"])
    assert m["body_position_overshoot_pct"] <= SPECS["overshoot_pct"]
    assert m["body_position_settling_time_s"] <= SPECS["settling_time_s"]
    assert m["body_position_steady_state_error_pct"] <= SPECS["steady_state_error_pct"]
    assert m["force_peak_n"] <= SPECS["max_force_n"]
    # and the answer's "achieved" is that response's (same kernel, same scenario)
    assert b["achieved"]["overshoot_pct"] == pytest.approx(
        m["body_position_overshoot_pct"], rel=1e-9
    )
    assert b["achieved"]["settling_time_s"] == pytest.approx(
        m["body_position_settling_time_s"], rel=1e-9
    )
    assert b["achieved"]["max_force_n"] == pytest.approx(m["force_peak_n"], rel=1e-9)


def test_quarter_car_tight_specs_are_met_or_named(client: TestClient) -> None:
    tight = {**SPECS, "overshoot_pct": 10.0, "settling_time_s": 1.0}
    b = client.post("/api/design/place", json={"specs": tight}).json()
    if b["meets_specs"]:
        m = _simulated(client, "quarter-car", b["K"])
        assert m["body_position_overshoot_pct"] <= 10.0
        assert m["body_position_settling_time_s"] <= 1.0
    else:
        assert b["violations"] and all(v["spec"] in tight for v in b["violations"])


def test_half_car_default_specs_within_force_or_infeasible(client: TestClient) -> None:
    b = client.post("/api/design/place", json={"vehicle": "half-car", "specs": SPECS}).json()
    assert b["method"] == "meet_specs"
    force = b["achieved"]["max_force_n"]
    within = force is not None and force <= SPECS["max_force_n"]
    codes = {i["code"] for i in b["feasibility"]["issues"]}
    assert within or (b["feasibility"]["ok"] is False and "force_limit" in codes)
    assert b["meets_specs"] is False  # the 2.03 Hz mode: the answer says why
    assert any("modal controllability" in n for n in b["notes"])
    for v in b["violations"]:
        assert v["reason"] and v["limit"] == pytest.approx(SPECS[v["spec"]])
    # no ill-conditioned gain is ever called feasible: check the conditioning independently
    from core.models.vehicles import VEHICLES

    m = VEHICLES["half-car"].model()
    _, V = np.linalg.eig(m.A - m.B_u @ np.array([b["K"]]))
    if np.linalg.cond(V) > MAX_EIGENVECTOR_CONDITION:
        assert "ill_conditioned" in codes


def test_formula_is_a_labelled_choice_and_modes_can_be_chosen(client: TestClient) -> None:
    f = client.post("/api/design/place", json={"specs": SPECS, "method": "formula"}).json()
    assert f["method"] == "formula"
    # reference: eqs. (7)-(8) as printed for Mp 25 %, Ts 1.8 s: -2.222 +/- 5.036j
    pair = [p for p in f["closed_loop_poles"] if abs(p[0] + 4 / 1.8) < 1e-6]
    assert len(pair) == 2 and abs(abs(pair[0][1]) - 5.0360) < 1e-3
    # modes: moving the quarter-car's wheel-hop pair only leaves the body pair in place
    model = client.post("/api/models/quarter-car", json={}).json()
    hop = max(model["modes"], key=lambda md: md["frequency_hz"])
    body = min(model["modes"], key=lambda md: md["frequency_hz"])
    r = client.post(
        "/api/design/place",
        json={"specs": SPECS, "modes": [hop["pole"], [hop["pole"][0], -hop["pole"][1]]]},
    ).json()
    got = [complex(*p) for p in r["closed_loop_poles"]]
    want = complex(*body["pole"])
    assert min(abs(z - want) for z in got) <= 1e-8 * abs(want)
    assert r["moved_modes"] == [hop["pole"]]
    # a mode the actuator cannot reach is refused, with a message that says so
    hc = client.post("/api/models/half-car", json={}).json()
    dead = min(hc["modes"], key=lambda md: md["controllability"])
    e = client.post(
        "/api/design/place",
        json={
            "vehicle": "half-car",
            "specs": SPECS,
            "modes": [dead["pole"], [dead["pole"][0], -dead["pole"][1]]],
        },
    )
    assert e.status_code == 422 and "reach" in e.json()["error"]["message"]


def test_every_controller_answer_carries_the_verdict(client: TestClient) -> None:
    lqr = client.post("/api/design/lqr", json={"Q_diag": [1e4, 1e2, 1e3, 1], "R": 1e-8}).json()
    assert set(lqr["feasibility"]) == {"ok", "issues"} and "achieved" in lqr
    sim = client.post("/api/simulate", json={"controller": {"kind": "fsfb"}}).json()
    assert sim["feasibility"]["ok"] is True and sim["controller"]["feasibility"]["ok"] is True
    assert sim["spec_check"]["meets_specs"] is True
    d = client.post("/api/designs", json={"name": "fsfb", "controller": {"kind": "fsfb"}}).json()
    assert d["feasibility"]["ok"] is True and d["spec_check"]["meets_specs"] is True


def test_simulate_judges_against_the_given_specs(client: TestClient) -> None:
    loose = {**SPECS, "max_force_n": 5000.0}  # the paper's FSFB peaks at 7.3 kN on the 1 m step
    body = {"controller": {"kind": "fsfb", "poles": [[-2.31, 2.938], [-2.31, -2.938],
            [-23.233, 31.343], [-23.233, -31.343]]}, "outputs": [], "specs": loose}  # fmt: skip
    b = client.post("/api/simulate", json=body).json()
    codes = [i["code"] for i in b["feasibility"]["issues"]]
    assert "force_limit" in codes and b["feasibility"]["ok"] is False
    assert any(v["spec"] == "max_force_n" for v in b["spec_check"]["violations"])
    # the same design against the default 20 kN: within the limit
    body.pop("specs")
    assert "force_limit" not in [
        i["code"] for i in client.post("/api/simulate", json=body).json()["feasibility"]["issues"]
    ]


def test_ga_job_carries_the_specs_it_was_started_with(client: TestClient) -> None:
    specs = {**SPECS, "rms_body_accel_m_s2": 0.2, "settling_time_s": 1.0, "max_force_n": 15000.0}
    r = client.post("/api/ga/jobs", json={"population": 10, "generations": 1, "specs": specs})
    assert r.status_code == 202, r.text
    job = client.get(f"/api/ga/jobs/{r.json()['id']}").json()
    assert job["config"]["specs"]["rms_body_accel_m_s2"] == 0.2
    assert job["config"]["specs"]["max_force_n"] == 15000.0
    client.post(f"/api/ga/jobs/{r.json()['id']}/cancel")


def test_ga_constraints_follow_the_specs() -> None:
    # reference: the mapping documented on GAConfig.specs
    from core.models.params import DesignSpecs
    from core.optimisation.ga.algorithm import start_ga
    from core.optimisation.ga.config import GAConfig

    specs = DesignSpecs(**{**SPECS, "rms_body_accel_m_s2": 0.2, "settling_time_s": 1.0,
                           "max_force_n": 15000.0})  # fmt: skip
    _, summ = start_ga(GAConfig(population=8, seed=3, specs=specs))
    by = {c["name"]: c for c in summ.constraints}
    assert by["F1_rms_accel"]["limit"] == 0.2
    assert by["F3_dominant_pole"]["limit"] == pytest.approx(-4.0)
    assert by["F5_force"]["limit"] == 15000.0
    assert "cm road step" in by["F1_rms_accel"]["scenario"]
    assert by["F1_rms_accel"]["unit"] == "m/s^2"
