"""Monte Carlo robustness of a fixed gain."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydantic import ValidationError

from core.design.methods import design_place
from core.models.loop import StateFeedback
from core.models.model import StateSpaceModel
from core.models.presets import PAPER_FSFB_POLES, PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.models.vehicles import build_model
from core.simulation.evaluation import finite_or_none
from core.simulation.metric_registry import STUDY_METRICS as METRICS
from core.simulation.response import simulate
from core.studies.robustness import (
    Uncertainty,
    monte_carlo,
    percentile_with_inf,
    uncertain_parameters,
)
from core.studies.sensitivity import sensitivity_scenario

ZERO = {"sprung_mass_pct": 0.0, "stiffness_pct": 0.0, "damping_pct": 0.0}


def _same(a: float | None, b: float | None, rel: float = 1e-9) -> bool:
    """Equal within ``rel``, or both undefined (None: not settled, not applicable)."""
    if a is None or b is None:
        return a is b
    return abs(a - b) <= rel * max(abs(b), 1e-12)


def test_zero_spread_equals_the_nominal(qcar: StateSpaceModel) -> None:
    # reference: core.simulation.response.simulate of the nominal design; zero spread must be the
    # nominal exactly (every sample's matrices are the nominal ones bit for bit)
    c = design_place(qcar, PAPER_FSFB_POLES)
    mc = monte_carlo(PAPER_QUARTER_CAR, c, uncertainty=Uncertainty(n_samples=25, **ZERO))
    assert np.all(mc.factors == 1.0)
    for k in METRICS:
        assert all(finite_or_none(x) == mc.nominal[k] for x in mc.values[k]), k
        st = mc.stats[k]
        assert finite_or_none(st.median) == finite_or_none(st.p05) == mc.nominal[k]
        assert finite_or_none(st.p95) == mc.nominal[k]
    road, grid = sensitivity_scenario(PAPER_QUARTER_CAR)
    ref = simulate(qcar, c, road, grid).metrics
    for k in METRICS:
        assert _same(mc.nominal[k], ref[k]), k
    assert mc.fraction_stable == 1.0


def test_same_seed_same_study(qcar: StateSpaceModel) -> None:
    # reference: one PCG64 generator per study from the seed
    c = design_place(qcar, PAPER_FSFB_POLES)
    u = Uncertainty(n_samples=40, seed=11)
    a, b = (
        monte_carlo(PAPER_QUARTER_CAR, c, uncertainty=u),
        monte_carlo(PAPER_QUARTER_CAR, c, uncertainty=u),
    )
    assert np.array_equal(a.factors, b.factors)
    for k in METRICS:
        assert np.array_equal(a.values[k], b.values[k])
    other = monte_carlo(PAPER_QUARTER_CAR, c, uncertainty=u.model_copy(update={"seed": 12}))
    assert not np.array_equal(a.factors, other.factors)


def test_samples_follow_the_spreads_and_match_direct_simulation(qcar: StateSpaceModel) -> None:
    # reference: uniform on nominal * (1 +/- spread) (documented default: load +/-20 %,
    # stiffness and damping +/-10 %, unsprung mass exact); one sample re-simulated with
    # core.simulation.response.simulate on the directly built model
    c = design_place(qcar, PAPER_FSFB_POLES)
    mc = monte_carlo(PAPER_QUARTER_CAR, c)
    cols = {n: i for i, n in enumerate(mc.parameters)}
    f = mc.factors
    assert f.shape == (1000, 6)
    sm = f[:, cols["sprung_mass"]]
    assert sm.min() >= 0.8 and sm.max() <= 1.2 and abs(sm.mean() - 1.0) < 0.02
    for n in ("suspension_stiffness", "tyre_stiffness", "suspension_damping", "tyre_damping"):
        assert f[:, cols[n]].min() >= 0.9 and f[:, cols[n]].max() <= 1.1
    assert np.all(f[:, cols["unsprung_mass"]] == 1.0)
    i = 17
    upd = {n: f[i, j] * getattr(PAPER_QUARTER_CAR, n) for n, j in cols.items()}
    m = build_model(PAPER_QUARTER_CAR.model_copy(update=upd))
    road, grid = sensitivity_scenario(PAPER_QUARTER_CAR)
    fb = StateFeedback("fsfb", c.K, np.asarray(np.linalg.eigvals(m.A - m.B_u @ c.K), complex))
    ref = simulate(m, fb, road, grid).metrics
    for k in METRICS:
        assert _same(finite_or_none(mc.values[k][i]), ref[k]), k
    # statistics are numpy's percentiles of the per-sample values
    v = mc.values["cost_j_s"]
    assert mc.stats["cost_j_s"].median == pytest.approx(float(np.percentile(v, 50)), rel=1e-14)
    assert mc.stats["cost_j_s"].p05 == pytest.approx(float(np.percentile(v, 5)), rel=1e-14)
    assert mc.stats["cost_j_s"].p95 == pytest.approx(float(np.percentile(v, 95)), rel=1e-14)
    assert sum(mc.histograms["cost_j_s"].counts) == 1000


def test_stability_fraction(qcar: StateSpaceModel) -> None:
    # reference: statics of a spring in series with the tyre. The gain u = K2 (Z2 - Z1)
    # cancels the suspension spring exactly, so the loop is stable iff the sampled
    # suspension stiffness exceeds its nominal value
    K = np.array([[0.0, 0.0, -PAPER_QUARTER_CAR.suspension_stiffness, 0.0]])
    u = Uncertainty(n_samples=400, sprung_mass_pct=0.0, damping_pct=0.0, seed=3)
    mc = monte_carlo(PAPER_QUARTER_CAR, K, uncertainty=u)
    k2 = mc.factors[:, mc.parameters.index("suspension_stiffness")]
    assert np.array_equal(mc.stable, k2 > 1.0)
    assert mc.fraction_stable == pytest.approx(float(np.mean(k2 > 1.0)))
    assert 0.35 < mc.fraction_stable < 0.65
    assert mc.stats["cost_j_s"].n == int(np.sum(mc.stable))
    assert np.all(np.isnan(mc.values["cost_j_s"][~mc.stable]))
    js = mc.to_json(samples=True)
    json.dumps(js, allow_nan=False)
    assert js["n_stable"] == int(np.sum(mc.stable))
    assert None in js["samples"]["metrics"]["cost_j_s"]  # type: ignore[index]


def test_half_car_load_scales_mass_and_inertia_together() -> None:
    groups = uncertain_parameters(PAPER_HALF_CAR)
    assert groups["sprung"] == ("chassis_mass", "chassis_pitch_inertia")
    assert len(groups["stiffness"]) == 7 and len(groups["damping"]) == 7
    mc = monte_carlo(
        PAPER_HALF_CAR,
        np.zeros((1, 14)),
        uncertainty=Uncertainty(n_samples=8),
    )
    i, j = mc.parameters.index("chassis_mass"), mc.parameters.index("chassis_pitch_inertia")
    assert np.array_equal(mc.factors[:, i], mc.factors[:, j])
    assert mc.fraction_stable == 1.0  # the passive half-car is stable for any positive values


def test_percentile_with_inf() -> None:
    # reference: numpy.percentile (linear) on finite values; inf where it takes part
    x = np.array([3.0, 1.0, 2.0, 4.0])
    for q in (0, 5, 50, 95, 100):
        assert percentile_with_inf(x, q) == pytest.approx(float(np.percentile(x, q)))
    y = np.array([1.0, 2.0, np.inf])
    assert percentile_with_inf(y, 50) == 2.0
    assert percentile_with_inf(y, 75) == np.inf
    assert percentile_with_inf(y, 0) == 1.0


def test_bad_uncertainty() -> None:
    with pytest.raises(ValidationError, match="sprung_mass_pct"):
        Uncertainty(sprung_mass_pct=100.0)
    with pytest.raises(ValidationError, match="n_samples"):
        Uncertainty(n_samples=0)
    with pytest.raises(ValidationError, match="damping_pct"):
        Uncertainty(damping_pct=float("nan"))
