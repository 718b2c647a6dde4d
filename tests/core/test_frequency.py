"""Frequency response of the closed loops per unit road input."""

from __future__ import annotations

import json

import control
import numpy as np
import pytest

from core.base.errors import GainError, ScenarioError
from core.design.methods import design_lqr, design_place, passive
from core.models.loop import closed_loop
from core.models.model import StateSpaceModel, modes, transfer_function
from core.models.presets import PAPER_FSFB_POLES, PAPER_QUARTER_CAR
from core.models.vehicles import quarter_car
from core.studies.frequency import frequency_grid, frequency_response, road_input_vector

OUTPUTS = ("body_position", "body_acceleration", "working_space", "tyre_deflection")


def test_passive_body_position_is_eq20(qcar: StateSpaceModel) -> None:
    # reference: paper eq. (20), printed to 4 significant digits, and the exact
    # transfer_function of core.models.model (ss2tf of the same model)
    fr = frequency_response(qcar)
    s = 2j * np.pi * fr.frequencies_hz
    H = fr.response["passive"][0]
    eq20 = np.polyval([24.13, 7062, 20830], s) / np.polyval([1, 50.69, 1732, 7062, 20830], s)
    assert np.max(np.abs(H - eq20) / np.abs(eq20)) <= 2e-3
    num, den = transfer_function(qcar)
    exact = np.polyval(num, s) / np.polyval(den, s)
    assert np.max(np.abs(H - exact) / np.abs(exact)) <= 1e-10


@pytest.mark.parametrize("f_hz", [0.1, 0.59, 1.7, 6.2, 13.0, 30.0])
def test_every_output_equals_the_transfer_function(qcar: StateSpaceModel, f_hz: float) -> None:
    # reference: control.ss of the closed loop evaluated at s = j w
    c = design_place(qcar, PAPER_FSFB_POLES)
    fr = frequency_response(qcar, {"fsfb": c}, f_min_hz=f_hz / 2, f_max_hz=f_hz, n_points=2)
    cl = closed_loop(qcar, c.K)
    rows = [qcar.output_index(o) for o in OUTPUTS]
    for name, K in (("passive", np.zeros((1, 4))), ("fsfb", c.K)):
        cli = closed_loop(qcar, K)
        sys = control.ss(cli.A, cli.B, cli.C[rows], cli.D[rows])
        ref = np.asarray(sys(2j * np.pi * f_hz)).reshape(len(rows))
        got = fr.response[name][:, -1]
        assert np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-12)) <= 1e-10, name
    assert cl.A.shape == (4, 4)


def test_dc_gain(qcar: StateSpaceModel) -> None:
    # reference: a road step is followed exactly by the passive body (DC gain 1, no working
    # space or tyre deflection at rest); the FSFB settles 11.29 % high (README, Table 3 note)
    c = design_place(qcar, PAPER_FSFB_POLES)
    fr = frequency_response(qcar, {"fsfb": c}, f_min_hz=1e-4, f_max_hz=1e-3, n_points=2)
    dc = fr.dc_gain
    assert dc["passive"]["body_position"] == pytest.approx(1.0, abs=1e-12)
    assert dc["passive"]["working_space"] == pytest.approx(0.0, abs=1e-12)
    assert dc["passive"]["tyre_deflection"] == pytest.approx(0.0, abs=1e-12)
    assert dc["fsfb"]["body_position"] == pytest.approx(1.11295, abs=1e-4)
    # the lowest frequency approaches the DC gain
    for name in ("passive", "fsfb"):
        for o in ("body_position", "working_space"):
            mag = fr.magnitude(name, o)[0]
            assert mag == pytest.approx(abs(dc[name][o] or 0.0), abs=1e-5)


def test_resonance_peaks_sit_at_the_modes() -> None:
    # reference: a lightly damped mode (zeta < 0.05) peaks within zeta^2 of its natural
    # frequency; here the body mode in body position and wheel hop in tyre deflection
    p = PAPER_QUARTER_CAR.model_copy(update={"suspension_damping": 500.0, "tyre_damping": 0.0})
    m = quarter_car(p)
    fr = frequency_response(m, f_min_hz=0.2, f_max_hz=20.0, n_points=20001, spacing="linear")
    body, hop = (md for md in fr.modes["passive"])
    assert body.damping_ratio < 0.05 and hop.damping_ratio < 0.05
    f = fr.frequencies_hz
    lo = f < 3.0
    f_body = f[lo][np.argmax(fr.magnitude("passive", "body_position")[lo])]
    f_hop = f[~lo][np.argmax(fr.magnitude("passive", "tyre_deflection")[~lo])]
    assert f_body == pytest.approx(body.frequency_hz, rel=5e-3)
    assert f_hop == pytest.approx(hop.frequency_hz, rel=5e-3)
    assert body.label == "body" and hop.label == "axle"


def test_modes_are_the_closed_loop_modes(qcar: StateSpaceModel) -> None:
    # reference: core.models.model.modes of A - B K
    c = design_lqr(qcar, np.diag([1e5, 1e3, 1e4, 10.0]), 1e-8)
    fr = frequency_response(qcar, {"lqr": c})
    ref = modes(qcar, qcar.A - qcar.B_u @ c.K)
    got = fr.modes["lqr"]
    assert [g.frequency_hz for g in got] == pytest.approx([r.frequency_hz for r in ref])
    assert [g.label for g in got] == [r.label for r in ref]
    assert fr.stable["lqr"]


def test_half_car_in_phase_and_delayed(hcar: StateSpaceModel) -> None:
    # reference: control.ss of the passive half-car per road input, combined by hand:
    # in phase sum_i H_i; delayed sum_i H_i exp(-j w (x_front - x_i) / v)
    v = 10.0
    f = np.array([0.3, 1.43, 4.7])
    cl = closed_loop(hcar, passive(hcar).K)
    rows = [hcar.output_index(o) for o in OUTPUTS]
    sys = control.ss(cl.A, cl.B, cl.C[rows], cl.D[rows])
    x = np.array(hcar.axle_positions_m)
    tau = (x.max() - x) / v
    for k, fk in enumerate(f):
        H = np.asarray(sys(2j * np.pi * fk))  # (p, m)
        in_phase = frequency_response(hcar, f_min_hz=fk / 2, f_max_hz=fk, n_points=2)
        delayed = frequency_response(hcar, f_min_hz=fk / 2, f_max_hz=fk, n_points=2, speed_m_s=v)
        ref_ip = H.sum(axis=1)
        ref_d = H @ np.exp(-2j * np.pi * fk * tau)
        got_ip = in_phase.response["passive"][:, -1]
        got_d = delayed.response["passive"][:, -1]
        assert np.max(np.abs(got_ip - ref_ip) / np.abs(ref_ip)) <= 1e-9, k
        assert np.max(np.abs(got_d - ref_d) / np.abs(ref_d)) <= 1e-9, k
        assert delayed.dc_gain == in_phase.dc_gain
    u = road_input_vector(hcar, [1.0], speed_m_s=v)
    assert u[0, 0] == 1.0 and abs(u[0, 2]) == pytest.approx(1.0)


def test_json_and_bad_grids(qcar: StateSpaceModel) -> None:
    fr = frequency_response(qcar, n_points=10)
    js = fr.to_json()
    json.dumps(js, allow_nan=False)
    assert js["units"]["body_acceleration"] == "(m/s^2)/m"  # type: ignore[index]
    assert len(js["controllers"]["passive"]["magnitude"]["working_space"]) == 10  # type: ignore[index]
    with pytest.raises(ScenarioError, match="f_min_hz"):
        frequency_grid(f_min_hz=0.0)
    with pytest.raises(ScenarioError, match="f_max_hz"):
        frequency_grid(f_min_hz=10.0, f_max_hz=5.0)
    with pytest.raises(ScenarioError, match="n_points"):
        frequency_grid(n_points=1)
    with pytest.raises(ScenarioError, match="speed_m_s"):
        frequency_response(qcar, speed_m_s=-1.0)
    with pytest.raises(GainError, match="K must be finite"):
        frequency_response(qcar, {"bad": np.full((1, 4), np.nan)})
