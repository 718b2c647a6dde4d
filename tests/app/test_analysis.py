"""The analysis endpoints: each answers with the engine's numbers, bad input is a 4xx."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.design.methods import design_place
from core.models.presets import PAPER_FSFB_POLES, PAPER_QUARTER_CAR
from core.models.vehicles import quarter_car
from core.simulation.comfort import wk_magnitude
from core.studies.sensitivity import sensitivity_study

POLES = [[p.real, p.imag] for p in PAPER_FSFB_POLES]
FSFB = {"kind": "fsfb", "poles": POLES}


def test_frequency_response(client: TestClient) -> None:
    r = client.post("/api/analysis/frequency", json={"controllers": {"fsfb": FSFB}, "n_points": 50})
    assert r.status_code == 200, r.text
    fr = r.json()
    assert set(fr["controllers"]) == {"passive", "fsfb"}
    mag = np.array(fr["controllers"]["passive"]["magnitude"]["body_position"])
    # reference: eq. (20) has DC gain 1 (K1 K2 / (M1 M2) over itself)
    assert mag[0] == pytest.approx(1.0, rel=0.05)
    assert [m["label"] for m in fr["controllers"]["passive"]["modes"]] == ["body", "axle"]
    # a band given the wrong way round is the same band (documented in the schema)
    swapped = client.post("/api/analysis/frequency", json={"f_min_hz": 10, "f_max_hz": 1})
    assert swapped.status_code == 200, swapped.text
    f = swapped.json()["frequencies_hz"]
    assert f[0] == pytest.approx(1.0) and f[-1] == pytest.approx(10.0)


def test_sensitivity_matches_the_engine(client: TestClient) -> None:
    r = client.post("/api/analysis/sensitivity", json={"controller": FSFB})
    assert r.status_code == 200, r.text
    s = r.json()
    ref = sensitivity_study(
        PAPER_QUARTER_CAR, design_place(quarter_car(PAPER_QUARTER_CAR), PAPER_FSFB_POLES)
    )
    mp = "body_position_overshoot_pct"
    assert s["nominal"][mp] == pytest.approx(ref.to_json()["nominal"][mp], rel=1e-12)  # type: ignore[index]
    assert mp in s["tornado"] and s["tornado"][mp]
    bad = client.post("/api/analysis/sensitivity", json={"settings": {"changes_pct": [-150]}})
    assert bad.status_code == 422 and "changes_pct" in str(bad.json()["error"])


def test_sensitivity_with_a_numerically_diverging_case_answers(client: TestClient) -> None:
    # schemathesis (seed 7, ST202): this schema-valid body was a 422 "the response diverged";
    # the extreme case is now reported as not stable, with a note (tests/core/test_sensitivity)
    body = {
        "params": None,
        "scenario": {},
        "settings": {
            "include_gains": True,
            "parameters": None,
            "changes_pct": [1e-13, -1.686524400229981e-200, -99.99999999999997],
        },
        "vehicle": "quarter-car",
        "controller": {"modes": None, "method": "formula", "kind": "fsfb"},
    }
    r = client.post("/api/analysis/sensitivity", json=body)
    assert r.status_code == 200, r.text
    s = r.json()
    assert s["nominal_stable"] is True
    unstable = {c["parameter"] for c in s["cases"] if not c["stable"]}
    assert "unsprung_mass" in unstable
    assert any("diverged numerically" in n for n in s["notes"])


def test_monte_carlo_zero_spread_is_nominal(client: TestClient) -> None:
    unc = {"sprung_mass_pct": 0, "stiffness_pct": 0, "damping_pct": 0, "n_samples": 20, "seed": 1}
    m = client.post(
        "/api/analysis/montecarlo", json={"controller": FSFB, "uncertainty": unc}
    ).json()
    assert m["fraction_stable"] == 1.0
    # reference: zero spread -> every sample is the nominal design
    mp = "body_position_overshoot_pct"
    assert m["stats"][mp]["median"] == pytest.approx(m["nominal"][mp], rel=1e-12)
    bad = client.post("/api/analysis/montecarlo", json={"uncertainty": {"n_samples": 10**9}})
    assert bad.status_code == 422 and "n_samples" in str(bad.json()["error"])


def test_comfort_and_road(client: TestClient) -> None:
    r = client.post(
        "/api/analysis/comfort", json={"iso_road": {"road_class": "B", "length_m": 100}}
    )
    assert r.status_code == 200, r.text
    c = r.json()["comfort"]
    assert 0 < c["body_accel_wk_rms_m_s2"] < c["body_accel_rms_m_s2"] * 2 and c["band_labels"]
    road = client.post(
        "/api/analysis/road", json={"road": {"road_class": "C", "length_m": 50}, "n_points": 100}
    ).json()
    assert len(road["z_m"]) == 100 and road["rms_m"] > 0
    # reference: |Wk(6.31 Hz)| = 1.054 (ISO 2631-1; paper-notes)
    assert float(wk_magnitude(6.31)) == pytest.approx(1.054, rel=0.01)
    bad = client.post("/api/analysis/comfort", json={"iso_road": {"road_class": "Z"}})
    assert bad.status_code == 422


def test_saturation(client: TestClient) -> None:
    high = client.post(
        "/api/analysis/saturation", json={"controller": FSFB, "force_limit_n": 1e7}
    ).json()
    # reference: a limit above the peak force changes nothing
    assert high["fraction_saturated"] == 0.0
    assert all(v in (0.0, None) for v in high["change"].values())
    low = client.post(
        "/api/analysis/saturation", json={"controller": FSFB, "force_limit_n": 2000}
    ).json()
    assert low["fraction_saturated"] > 0 and low["limited"]["force_peak_n"] <= 2000 + 1e-6
    bad = client.post("/api/analysis/saturation", json={"force_limit_n": -1})
    assert bad.status_code == 422 and "force_limit_n" in bad.json()["error"]["message"]
