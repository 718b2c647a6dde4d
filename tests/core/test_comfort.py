"""ISO 2631-1 Wk weighting and comfort metrics."""

from __future__ import annotations

import json
import math

import control
import numpy as np
import pytest

from core.base.errors import ScenarioError
from core.design.methods import design_place
from core.models.model import StateSpaceModel
from core.models.params import TimeGrid
from core.models.presets import PAPER_BUMP_ROAD, PAPER_FSFB_POLES
from core.numerics.foh import foh_trajectories
from core.simulation.comfort import (
    COMFORT_BANDS,
    comfort_bands,
    comfort_metrics,
    crest_factor,
    mtvv,
    running_rms,
    vdv,
    weight_wk,
    weighted_rms,
    wk_magnitude,
    wk_response,
    wk_state_space,
    wk_weighted_output,
)
from core.simulation.response import simulate

DT = 1e-3


def _sine(f_hz: float, duration_s: float, amplitude: float = 1.0) -> np.ndarray:
    t = np.arange(round(duration_s / DT) + 1) * DT
    out: np.ndarray = amplitude * np.sin(2 * np.pi * f_hz * t)
    return out


@pytest.mark.parametrize(("f_hz", "expected"), [(1.0, 0.482), (6.31, 1.054), (19.95, 0.636)])
def test_wk_check_values(f_hz: float, expected: float) -> None:
    # reference: ISO 2631-1 Table 3 check values, quoted in paper-notes ("Reference formulas")
    assert wk_magnitude(f_hz) == pytest.approx(expected, rel=0.01)


def test_state_space_realisation_is_wk() -> None:
    # reference: the analogue formulas of wk_response, evaluated by python-control at s = j w
    A, B, C, D = wk_state_space()
    sys = control.ss(A, B, C, D)
    f = np.array([0.1, 0.5, 1.0, 2.37, 6.31, 12.5, 19.95, 80.0, 400.0])
    ref = np.array([complex(np.squeeze(sys(2j * np.pi * x))) for x in f])
    assert np.max(np.abs(ref - wk_response(f)) / np.abs(ref)) <= 1e-12


def test_modal_filter_equals_state_space_simulation() -> None:
    # reference: foh_trajectories (exact first-order hold) of the 8-state realisation
    rng = np.random.default_rng(3)
    a = rng.standard_normal(20001)
    A, B, C, D = wk_state_space()
    ref = foh_trajectories(A[None], B[None], C[None], D[None], a[:, None], DT)[0, 0]
    got = weight_wk(a, DT, interpolation="linear")
    assert np.max(np.abs(got - ref)) / np.max(np.abs(ref)) <= 1e-12


def test_one_hertz_sine_weighted_rms() -> None:
    # reference: a_w = |Wk(1 Hz)| / sqrt(2) = 0.482 / sqrt(2) for a unit sine (ISO 2631-1)
    aw = weight_wk(_sine(1.0, 40.0), DT)
    tail = aw[20000:]  # 20 whole periods after the filter's transient (time constants < 1 s)
    assert weighted_rms(tail, DT) == pytest.approx(0.482 / math.sqrt(2), rel=0.01)
    # the plain RMS is a different number (1/sqrt(2)), and labelled as such
    rep = comfort_metrics(_sine(1.0, 40.0), DT)
    assert rep.rms_m_s2 == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    js = rep.to_json()
    assert js["body_accel_wk_rms_m_s2"] == rep.weighted_rms_m_s2
    assert js["body_accel_rms_m_s2"] == rep.rms_m_s2


@pytest.mark.parametrize("f_hz", [0.5, 2.0, 6.31, 19.95, 80.0])
def test_digital_filter_accurate_over_band(f_hz: float) -> None:
    # reference: the analogue |Wk(f)| (steady-state amplitude of a sine) on the 1 ms grid
    aw = weight_wk(_sine(f_hz, 30.0), DT)
    tail = aw[20000:]
    assert np.max(np.abs(tail)) == pytest.approx(float(wk_magnitude(f_hz)), rel=2e-3)


def test_linear_interpolation_droop_is_sinc_squared() -> None:
    # reference: linear interpolation between samples scales a sine by sinc^2(f dt)
    f = 80.0
    aw = weight_wk(_sine(f, 30.0), DT, interpolation="linear")
    expect = float(wk_magnitude(f)) * np.sinc(f * DT) ** 2
    assert np.max(np.abs(aw[20000:])) == pytest.approx(expect, rel=2e-3)


def test_vdv_of_a_sine_matches_closed_form() -> None:
    # reference: int_0^T (A sin)^4 dt = 3 A^4 T / 8 over whole periods -> VDV = A (3T/8)^(1/4)
    f, periods = 1.0, 20
    aw = weight_wk(_sine(f, 20.0 + periods / f, amplitude=2.0), DT)
    tail = aw[20000:]
    A = 2.0 * float(wk_magnitude(f))
    assert vdv(tail, DT) == pytest.approx(A * (3 * (periods / f) / 8) ** 0.25, rel=5e-3)


def test_mtvv_and_crest_factor_of_a_sine() -> None:
    # reference: the 1 s running RMS of a 1 Hz sine over whole periods is A / sqrt(2);
    # the crest factor of a sine is sqrt(2)
    x = _sine(1.0, 10.0, amplitude=3.0)
    assert mtvv(x, DT) == pytest.approx(3.0 / math.sqrt(2), rel=1e-6)
    assert np.ptp(running_rms(x, DT)) <= 1e-6
    assert crest_factor(x, DT) == pytest.approx(math.sqrt(2), rel=1e-6)


def test_comfort_bands_overlap() -> None:
    # reference: ISO 2631-1 Annex C.2.3 (paper-notes): the bands overlap by design
    assert [b.label for b in comfort_bands(0.2)] == ["not uncomfortable"]
    assert [b.label for b in comfort_bands(0.55)] == [
        "a little uncomfortable",
        "fairly uncomfortable",
    ]
    assert [b.label for b in comfort_bands(0.9)] == ["fairly uncomfortable", "uncomfortable"]
    assert [b.label for b in comfort_bands(2.2)] == [
        "very uncomfortable",
        "extremely uncomfortable",
    ]
    assert [b.label for b in comfort_bands(3.0)] == ["extremely uncomfortable"]
    assert [b.label for b in comfort_bands(0.315)] == ["a little uncomfortable"]
    # every value belongs to at least one band
    for v in np.linspace(0, 4, 401):
        assert comfort_bands(float(v))
    assert len(COMFORT_BANDS) == 6


def test_exact_vehicle_weighting_matches_signal_weighting(qcar: StateSpaceModel) -> None:
    # reference: weighting the simulated acceleration samples on a 1 ms grid (two methods
    # of the same analogue filter); agreement to 1e-4 in a_w
    c = design_place(qcar, PAPER_FSFB_POLES)
    road = PAPER_BUMP_ROAD.model_copy(update={"start_m": 5.0, "height_m": 0.05})
    r = simulate(qcar, c, road, TimeGrid(duration_s=10.0, dt_s=DT))
    exact = wk_weighted_output(qcar, c.K, r.road, DT)
    approx = weight_wk(r.outputs["body_acceleration"], DT)
    assert weighted_rms(approx, DT) == pytest.approx(weighted_rms(exact, DT), rel=1e-4)
    rep = comfort_metrics(r.outputs["body_acceleration"], DT, a_w=exact)
    assert rep.weighted_rms_m_s2 == pytest.approx(weighted_rms(exact, DT), rel=1e-12)
    assert rep.accurate_to_hz is None
    assert rep.bands == comfort_bands(rep.weighted_rms_m_s2)


def test_batch_of_signals() -> None:
    # reference: the same filter applied to each row alone
    rng = np.random.default_rng(0)
    a = rng.standard_normal((3, 2000))
    batch = weight_wk(a, DT)
    for i in range(3):
        assert np.max(np.abs(batch[i] - weight_wk(a[i], DT))) <= 1e-14


def test_report_is_json_friendly_and_short_records() -> None:
    rep = comfort_metrics(_sine(2.0, 0.5), DT)
    json.dumps(rep.to_json(), allow_nan=False)
    assert rep.mtvv_m_s2 is None and any("MTVV" in n for n in rep.notes)
    js = rep.to_json()
    assert js["body_accel_wk_mtvv_m_s2"] is None
    coarse = comfort_metrics(_sine(2.0, 5.0)[::5], 5 * DT)
    assert coarse.accurate_to_hz is not None and coarse.accurate_to_hz < 80.0
    assert any("accurate" in n for n in coarse.notes)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ScenarioError, match="non-finite"):
        weight_wk(np.array([0.0, np.nan, 1.0]), DT)
    with pytest.raises(ScenarioError, match="dt"):
        weight_wk(np.zeros(10), 0.0)
    with pytest.raises(ScenarioError, match="T >= 2"):
        weight_wk(np.zeros(1), DT)
    with pytest.raises(ScenarioError, match="window_s"):
        mtvv(np.zeros(100), DT)
    with pytest.raises(ScenarioError, match="frequency"):
        wk_response(0.0)
    with pytest.raises(ScenarioError, match="a_w_rms"):
        comfort_bands(-1.0)
