"""The reproduce command's numbers and its JSON shape."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from core.studies.paper_tables import reproduce


def test_reproduction_values() -> None:
    rep = reproduce().to_json()
    # reference: eq. (20) and Table 3 open-loop (paper-notes)
    assert rep["transfer_function"]["den"][0] == 1.0
    assert rep["transfer_function"]["num"][0] == pytest.approx(24.13, abs=0.005)
    ol = rep["quarter_car"]["open_loop"]
    assert ol["body_position_overshoot_final_pct"] == pytest.approx(29.43, abs=0.005)
    assert ol["body_position_settling_time_final_s"] == pytest.approx(1.977, abs=1.5e-3)
    fsfb = rep["quarter_car"]["fsfb"]
    poles = [complex(*p) for p in fsfb["closed_loop_poles"]]
    # reference: the paper's explicit FSFB poles (after eq. 20)
    assert min(abs(p - complex(-2.31, 2.938)) for p in poles) < 1e-8
    # reference: paper-notes "Half-car": passive pitch peak ~10 deg, V_CG rms ~0.5 m/s
    hp = rep["half_car"]["passive"]
    assert 8.0 <= hp["pitch_peak_deg"] <= 11.0
    assert 0.4 <= hp["body_velocity_rms_m_s"] <= 0.6
    for key in ("body_velocity_peak_m_s", "pitch_rms_deg", "cost_j_s"):
        assert hp[key] > 0
    for key in (
        "body_position_overshoot_pct",
        "body_position_overshoot_final_pct",
        "body_position_settling_time_s",
        "body_position_rise_time_s",
        "body_position_peak_m",
        "body_position_steady_state_error_pct",
        "cost_j_s",
        "closed_loop_poles",
    ):
        assert key in ol and key in fsfb


def test_cli_json() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "reproduce", "--json"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    data = json.loads(out.stdout)
    assert set(data) >= {"transfer_function", "quarter_car", "half_car"}
    assert data["transfer_function"]["den"][0] == 1.0


def test_cli_ga_json() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "ga", "--seed", "1", "--json"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    data = json.loads(out.stdout)
    assert data["evaluations"] == 2500 and len(data["history"]) == 31
    assert data["best"]["best_fitness"] == data["history"][-1]["best"]
    assert "30/30" in out.stderr  # the progress bar


def test_cli_text_explains_differences() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "app.cli", "reproduce"],
        capture_output=True,
        text=True,
        check=True,
        timeout=120,
    )
    assert "Table 3" in out.stdout and "Table 6" in out.stdout
    assert "Why ours differ" in out.stdout
