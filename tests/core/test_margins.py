"""Margins at the plant input: state feedback, LQG, static and discrete loops."""

from __future__ import annotations

import json
import math
import warnings

import control
import numpy as np
import pytest

from core.design.methods import design_lqr
from core.models.model import StateSpaceModel
from core.output_feedback.discrete import design_discrete
from core.output_feedback.lqg import design_lqg, static_output_feedback
from core.output_feedback.margins import (
    LoopTransfer,
    continuous_loop,
    discrete_loop_transfer,
    discrete_state_feedback_loop,
    loop_margins,
    state_feedback_loop,
)

Q_STIFF = np.diag([1e5, 1e3, 1e4, 10.0])


def _ref(L: LoopTransfer) -> tuple[np.ndarray, ...]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # python-control warns when it picks its method
        gm, pm, _, wpc, wgc, _ = control.stability_margins(L.to_control(), returnall=True)
    return np.atleast_1d(gm), np.atleast_1d(pm), np.atleast_1d(wpc), np.atleast_1d(wgc)


def _check_against_control(L: LoopTransfer) -> None:
    mg = loop_margins(L)
    gm, pm, _, wgc = _ref(L)
    up = [g for g in gm if g > 1]
    lo = [g for g in gm if g < 1]
    if up:
        assert mg.gain_margin == pytest.approx(min(up), rel=1e-9)
    else:
        assert math.isinf(mg.gain_margin)
    if lo:
        assert mg.lower_gain_margin == pytest.approx(max(lo), rel=1e-9)
    if pm.size:
        k = int(np.argmin(np.abs(pm)))
        assert mg.phase_margin_deg == pytest.approx(pm[k], rel=1e-9)
        assert mg.crossover_rad_s == pytest.approx(wgc[k], rel=1e-9)
    else:
        assert math.isinf(mg.phase_margin_deg)


def test_margins_match_control_on_continuous_loops(qcar: StateSpaceModel) -> None:
    # reference: control.stability_margins on the same loop transfer (state feedback,
    # LQG and static output feedback of the quarter-car)
    lqr = design_lqr(qcar, Q_STIFF, 1e-8)
    for L in (
        state_feedback_loop(qcar, lqr.K),
        continuous_loop(qcar, design_lqg(qcar, lqr)),
        continuous_loop(qcar, static_output_feedback(qcar, lqr)),
    ):
        _check_against_control(L)


def test_margins_match_control_on_a_discrete_state_feedback_loop(qcar: StateSpaceModel) -> None:
    # reference: control.stability_margins on the sampled state feedback with one sample
    # of delay (low order, where python-control's polynomial method is accurate)
    lqr = design_lqr(qcar, Q_STIFF, 1e-8)
    _check_against_control(discrete_state_feedback_loop(qcar, lqr.K, 1 / 200, 1))


def test_lqr_guaranteed_margins(qcar: StateSpaceModel, hcar: StateSpaceModel) -> None:
    # reference: Kalman's return-difference inequality |1 + L(jw)| >= 1 for LQR
    # (Safonov and Athans 1977): phase margin >= 60 deg, gain margin [1/2, inf)
    for model, Q, R in ((qcar, Q_STIFF, 1e-8), (hcar, np.eye(14) * 1e3, 1e-7)):
        L = state_feedback_loop(model, design_lqr(model, Q, R).K)
        mg = loop_margins(L)
        assert abs(mg.phase_margin_deg) >= 60.0 - 1e-9
        assert (mg.lower_gain_margin <= 0.5 and mg.gain_margin > 1e6) or math.isinf(mg.gain_margin)
        w = np.logspace(-3, 4, 2000)
        assert np.min(np.abs(1 + L(w))) >= 1 - 1e-9


def test_lqg_has_no_guaranteed_margin(qcar: StateSpaceModel) -> None:
    # reference: Doyle 1978; here the LQG's loop is close to -1 at low frequency: the
    # estimator integrates the force model into the barely observable heave velocity.
    # Checked independently by closing the loop with a gain just below/above the margin.
    lqr = design_lqr(qcar, np.diag([1.0, 1.0, 1.0, 0.1]), 1e-8)
    L = continuous_loop(qcar, design_lqg(qcar, lqr))
    mg = loop_margins(L)
    assert 1.0 < mg.gain_margin < 1.01
    for k, stable in ((mg.gain_margin * (1 - 1e-6), True), (mg.gain_margin * (1 + 1e-6), False)):
        Acl = L.A - k * L.B @ L.C / (1 + k * float(L.D[0, 0]))
        assert bool(np.all(np.linalg.eigvals(Acl).real < 0)) == stable
    # a fictitious force noise (loop-transfer recovery) restores it
    robust = continuous_loop(qcar, design_lqg(qcar, lqr, force_noise_density=100.0))
    assert loop_margins(robust).gain_margin > 2.0


def test_discrete_lqg_margins_by_closing_the_loop(qcar: StateSpaceModel) -> None:
    # reference: the sampled loop closed with the gain just inside/outside the margin,
    # and with the delay margin in whole samples added (an independent check of the
    # z-domain crossings)
    lqr = design_lqr(qcar, Q_STIFF, 1e-8)
    c = design_lqg(qcar, lqr)
    d = design_discrete(qcar, lqr, continuous=c)
    L = discrete_loop_transfer(qcar, d)
    mg = loop_margins(L)
    assert mg.closed_loop_stable == d.stable
    g = mg.gain_margin
    for k, stable in ((g * (1 - 1e-6), True), (g * (1 + 1e-6), False)):
        Acl = L.A - k * L.B @ L.C / (1 + k * float(L.D[0, 0]))
        assert bool(np.all(np.abs(np.linalg.eigvals(Acl)) < 1)) == stable
    extra = mg.delay_margin_samples
    assert extra is not None
    for add, stable in ((extra, True), (extra + 1, False)):
        # the same controller behind a longer pipe (its prediction is for one sample)
        ctrl = type(d)(**{**d.__dict__, "delay_samples": 1 + add})
        assert discrete_loop_transfer(qcar, ctrl).closed_loop_stable == stable


def test_bode_data_is_json(qcar: StateSpaceModel) -> None:
    lqr = design_lqr(qcar, Q_STIFF, 1e-8)
    mg = loop_margins(state_feedback_loop(qcar, lqr.K), n_bode=50)
    data = json.loads(json.dumps(mg.to_json(), allow_nan=False))
    assert len(data["bode"]["frequency_hz"]) == 50 == len(data["bode"]["im"])
    assert data["gain_margin"] is None  # infinite
