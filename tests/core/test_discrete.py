"""Discrete controllers and the sampled-data loop."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from core.base.errors import DesignError, ScenarioError
from core.design.methods import design_lqr
from core.models.model import StateSpaceModel
from core.models.params import StepRoad, TimeGrid
from core.output_feedback.discrete import (
    design_discrete,
    discrete_cost,
    discrete_loop,
    sampled_data_response,
    sampled_steady_state,
    zoh,
)
from core.output_feedback.lqg import OutputFeedback, design_lqg
from core.output_feedback.noisy_response import noisy_output_feedback_response

Q_MILD = np.diag([1.0, 1.0, 1.0, 0.1])
STEP = StepRoad(amplitude_m=0.1)
GRID = TimeGrid(duration_s=6.0, dt_s=1e-3)
STEP_KEYS = ("body_position_overshoot_pct", "body_position_settling_time_s")


@pytest.fixture(scope="module")
def designs(qcar: StateSpaceModel) -> tuple[object, OutputFeedback]:
    lqr = design_lqr(qcar, Q_MILD, 1e-8)
    return lqr, design_lqg(qcar, lqr)


def test_1_khz_without_delay_approaches_the_continuous_loop(
    qcar: StateSpaceModel, designs: tuple[object, OutputFeedback]
) -> None:
    # reference: the continuous LQG (core.output_feedback.noisy_response, no noise); a sampled-data
    # loop
    # tends to it as dt -> 0: step metrics within 1 % for the discrete design (dlqr),
    # 2 % for the emulations (Tustin, ZOH), whose sample sees the force one period late
    lqr, c = designs
    cont = noisy_output_feedback_response(qcar, c, STEP, GRID, seed=None).metrics
    for method, tol in (("dlqr", 0.01), ("tustin", 0.02), ("zoh", 0.02)):
        d = design_discrete(
            qcar, lqr, continuous=c, sample_rate_hz=1000.0, delay_samples=0, method=method
        )
        m = sampled_data_response(qcar, d, STEP, GRID, seed=None).metrics
        for k in STEP_KEYS:
            assert m[k] == pytest.approx(cont[k], rel=tol), (method, k)
        assert (
            abs(
                m["body_position_steady_state_error_pct"]
                - cont["body_position_steady_state_error_pct"]
            )
            < 1e-6
        )


def test_200_hz_with_one_sample_delay_reports_its_cost(
    qcar: StateSpaceModel, designs: tuple[object, OutputFeedback], record_property: object
) -> None:
    # reference: the continuous LQG; the degradation is reported (record_property) and
    # the delay-compensated dlqr degrades no more than 2 % on these step metrics
    lqr, c = designs
    cont = noisy_output_feedback_response(qcar, c, STEP, GRID, seed=None).metrics
    for method in ("dlqr", "tustin"):
        d = design_discrete(qcar, lqr, continuous=c, method=method)
        assert d.sample_rate_hz == 200.0 and d.delay_samples == 1
        m = sampled_data_response(qcar, d, STEP, GRID, seed=None).metrics
        cost = {
            k: m[k] / cont[k] - 1.0 for k in (*STEP_KEYS, "force_peak_n", "body_accel_peak_m_s2")
        }
        record_property(f"degradation_{method}", cost)  # type: ignore[operator]
        assert d.stable
        if method == "dlqr":
            assert all(abs(v) < 0.02 for k, v in cost.items() if k in STEP_KEYS)


def test_discrete_lqr_tends_to_the_continuous_gain(qcar: StateSpaceModel) -> None:
    # reference: control.lqr; the exactly sampled cost (Van Loan) makes dlqr converge
    # to the continuous gain as O(dt)
    lqr = design_lqr(qcar, Q_MILD, 1e-8)
    import control

    errs = []
    for dt in (1e-3, 1e-4):
        Phi, Gam = zoh(qcar.A, qcar.B_u, dt)
        Qd, Rd, Nd = discrete_cost(qcar.A, qcar.B_u, lqr.Q, lqr.R, dt)  # type: ignore[arg-type]
        Kd, _, _ = control.dlqr(Phi, Gam, Qd, Rd, Nd, method="scipy")
        errs.append(float(np.max(np.abs(Kd - lqr.K)) / np.max(np.abs(lqr.K))))
    assert errs[1] < 2e-3 and 5 < errs[0] / errs[1] < 20


@pytest.mark.parametrize("delay", [0, 1, 2])
def test_discrete_separation(
    qcar: StateSpaceModel, designs: tuple[object, OutputFeedback], delay: int
) -> None:
    # reference: separation in discrete time: the sampled loop's nonzero poles are
    # eig(Phi - Gamma K_d) and eig(Phi_z - L C_z); the delay line adds poles at 0
    lqr, c = designs
    d = design_discrete(qcar, lqr, continuous=c, delay_samples=delay)
    A, _, _ = discrete_loop(qcar, c.measurement, d.law)
    got = np.linalg.eigvals(A)
    Phi, Gam = zoh(qcar.A, qcar.B_u, d.dt)
    assert d.kalman is not None
    want = np.concatenate([np.linalg.eigvals(Phi - Gam @ d.K), d.kalman.error_poles])
    big = got[np.abs(got) > 1e-3]
    assert big.size == want.size
    D = np.abs(big[:, None] - want[None, :])
    i, j = linear_sum_assignment(D)
    assert np.max(D[i, j]) < 1e-8


def test_steady_state_and_run_are_consistent(
    qcar: StateSpaceModel, designs: tuple[object, OutputFeedback]
) -> None:
    # reference: the fixed point of the loop at the sample instants (discrete_loop:
    # plant, delay line and controller states), an independent formulation; and the
    # controller run on the simulation's own measurements gives the same forces
    lqr, c = designs
    d = design_discrete(qcar, lqr, continuous=c)
    r = sampled_data_response(qcar, d, STEP, TimeGrid(duration_s=3.0, dt_s=1e-3), seed=4)
    yss = sampled_steady_state(qcar, c.measurement, d.law, r.road[0])
    A, Bw, _ = discrete_loop(qcar, c.measurement, d.law)
    s = np.linalg.solve(np.eye(A.shape[0]) - A, Bw @ r.road[0])
    n = qcar.n_states
    y = qcar.C @ s[:n] + qcar.D_w_shifted @ r.road[0] + qcar.D_u[:, 0] * s[n + 1]
    # (the force is ~0 N at rest; the near-1 estimator pole leaves ~1e-8 N of rounding)
    np.testing.assert_allclose(yss, y, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(d.run(r.measurements), r.forces, rtol=0, atol=1e-9)


def test_timing_errors(qcar: StateSpaceModel, designs: tuple[object, OutputFeedback]) -> None:
    lqr, c = designs
    with pytest.raises(DesignError, match="delay_samples"):
        design_discrete(qcar, lqr, continuous=c, delay_samples=-1)
    with pytest.raises(DesignError, match="sample_rate_hz"):
        design_discrete(qcar, lqr, continuous=c, sample_rate_hz=0.0)
    d = design_discrete(qcar, lqr, continuous=c, sample_rate_hz=300.0)
    with pytest.raises(ScenarioError, match="whole multiple"):
        sampled_data_response(qcar, d, STEP, TimeGrid(duration_s=1.0, dt_s=1e-3))
    with pytest.raises(DesignError, match="needs the LQR weights"):
        from core.models.loop import StateFeedback

        g = StateFeedback("fsfb", lqr.K, lqr.closed_loop_poles)  # type: ignore[attr-defined]
        design_discrete(qcar, g, continuous=c)
