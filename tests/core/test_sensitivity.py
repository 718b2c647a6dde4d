"""One-at-a-time sensitivity with the gain held fixed."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pydantic import ValidationError

from core.base.errors import GainError, ScenarioError
from core.design.controllers import FSFBSpec, design_controller
from core.design.methods import design_lqr, design_place, passive
from core.models.loop import StateFeedback
from core.models.model import StateSpaceModel
from core.models.params import TimeGrid
from core.models.presets import (
    PAPER_BUMP_ROAD,
    PAPER_FSFB_POLES,
    PAPER_HALF_CAR,
    PAPER_QUARTER_CAR,
)
from core.models.vehicles import build_model
from core.simulation.metric_registry import STUDY_METRICS as METRICS
from core.simulation.response import simulate
from core.studies.sensitivity import SensitivitySettings, sensitivity_scenario, sensitivity_study

MATRICES = ("A", "B_u", "B_w", "B_wd", "C", "D_u", "D_w")

# the keys of core.simulation.response.simulate's metrics that the study reports
SAME_KEYS = METRICS


def _close(a: float | None, b: float | None, rel: float) -> bool:
    if a is None or b is None:
        return a is b
    return abs(a - b) <= rel * max(abs(b), 1e-12)


def _fsfb(qcar: StateSpaceModel) -> StateFeedback:
    return design_place(qcar, PAPER_FSFB_POLES)


@pytest.mark.parametrize("params", [PAPER_QUARTER_CAR, PAPER_HALF_CAR])
def test_family_equals_direct_builds(params: object) -> None:
    # reference: the vehicle builders (core.models.vehicles) run on the changed parameters
    assert not isinstance(params, str)
    model = build_model(params)  # type: ignore[arg-type]
    names = model.structure.parameters
    rng = np.random.default_rng(7)
    f = rng.uniform(0.6, 1.4, size=(4, len(names)))
    batch = model.scaled({n: f[:, j] for j, n in enumerate(names)}, 4)
    for i in range(f.shape[0]):
        upd = {n: fi * getattr(params, n) for n, fi in zip(names, f[i], strict=True)}
        direct = build_model(params.model_copy(update=upd))  # type: ignore[attr-defined]
        for key in MATRICES:
            ref = getattr(direct, key)
            err = float(np.linalg.norm(getattr(batch, key)[i] - ref)) / max(
                float(np.linalg.norm(ref)), 1e-300
            )
            assert err <= 1e-10, (i, key)
    nominal = model.scaled({}, 1)
    for key in MATRICES:  # nominal factors: the nominal matrices bit for bit
        assert np.array_equal(getattr(nominal, key)[0], getattr(model, key))


def test_zero_change_equals_the_nominal_design(qcar: StateSpaceModel) -> None:
    # reference: core.simulation.response.simulate of the nominal design (the engine's main path)
    c = _fsfb(qcar)
    s = sensitivity_study(
        PAPER_QUARTER_CAR, c, settings=SensitivitySettings(changes_pct=(-10.0, 0.0, 10.0))
    )
    road, grid = sensitivity_scenario(PAPER_QUARTER_CAR)
    ref = simulate(qcar, c, road, grid).metrics
    for k in SAME_KEYS:
        assert _close(s.nominal[k], ref[k], 1e-9), k  # type: ignore[arg-type]
    zero = [case for case in s.cases if case.change_pct == 0.0]
    assert len(zero) == 6 + 4
    for case in zero:
        assert case.metrics == s.nominal, case.parameter
    # the paper's FSFB poles: 34.08 % above the road step (20.47 % over its own final value)
    assert s.nominal["body_position_overshoot_pct"] == pytest.approx(34.08, abs=0.01)


def test_a_changed_case_equals_a_direct_simulation(qcar: StateSpaceModel) -> None:
    # reference: core.simulation.response.simulate on the model rebuilt with M2 + 20 %, K unchanged,
    # and with K[Z2-Z1] - 10 % on the nominal model
    c = _fsfb(qcar)
    s = sensitivity_study(PAPER_QUARTER_CAR, c)
    road, grid = sensitivity_scenario(PAPER_QUARTER_CAR)
    heavy = build_model(PAPER_QUARTER_CAR.model_copy(update={"sprung_mass": 4500.0 * 1.2}))
    case = next(x for x in s.cases if x.parameter == "sprung_mass" and x.change_pct == 20.0)
    assert case.value == pytest.approx(5400.0)
    K = StateFeedback(
        "fsfb", c.K, np.asarray(np.linalg.eigvals(heavy.A - heavy.B_u @ c.K), dtype=complex)
    )
    ref = simulate(heavy, K, road, grid).metrics
    for k in SAME_KEYS:
        assert _close(case.metrics[k], ref[k], 1e-9), k  # type: ignore[arg-type]
    Kg = c.K.copy()
    Kg[0, 2] *= 0.9
    case = next(x for x in s.cases if x.parameter == "K[Z2-Z1]" and x.change_pct == -10.0)
    ref = simulate(
        qcar,
        StateFeedback("fsfb", Kg, np.asarray(np.linalg.eigvals(qcar.A - qcar.B_u @ Kg), complex)),
        road,
        grid,
    ).metrics
    for k in SAME_KEYS:
        assert _close(case.metrics[k], ref[k], 1e-9), k  # type: ignore[arg-type]


def test_road_scenario_and_half_car(hcar: StateSpaceModel) -> None:
    # reference: core.simulation.response.simulate of the nominal half-car on the bump road
    c = design_lqr(hcar, np.eye(14) * 1e3, 1e-7)
    grid = TimeGrid(duration_s=8.0, dt_s=5e-3)
    road = PAPER_BUMP_ROAD.model_copy(update={"start_m": 5.0})
    s = sensitivity_study(
        PAPER_HALF_CAR,
        c,
        settings=SensitivitySettings(
            changes_pct=(-10.0, 10.0),
            parameters=("chassis_mass", "rear_tyre_stiffness"),
            include_gains=False,
        ),
        road=road,
        grid=grid,
    )
    ref = simulate(hcar, c, road, grid).metrics
    for k in ("cost_j_s", "body_accel_rms_m_s2", "working_space_peak_m", "force_peak_n"):
        assert _close(s.nominal[k], ref[k], 1e-9), k  # type: ignore[arg-type]
    assert s.nominal["body_position_overshoot_pct"] is None  # no step metric on a road
    json.dumps(s.to_json(), allow_nan=False)
    assert len(s.cases) == 4
    params = build_model(PAPER_HALF_CAR).structure.parameters
    assert "yaw_inertia" not in params
    assert len(params) == 21


def test_tornado_and_table(qcar: StateSpaceModel) -> None:
    s = sensitivity_study(PAPER_QUARTER_CAR, _fsfb(qcar))
    bars = s.tornado("cost_j_s")
    assert len(bars) == 6 + 4
    spans = [b.span for b in bars]
    assert spans == sorted(spans, reverse=True)
    for b in bars:
        vals = [c.metrics["cost_j_s"] for c in s.cases if c.parameter == b.parameter]
        known = [v for v in vals if v is not None]
        nominal = s.nominal["cost_j_s"]
        assert b.low == min(known) and b.high == max(known)
        assert nominal is not None and b.low is not None
        assert b.low_change == pytest.approx(b.low - nominal)
    table = s.table()
    assert len(table) == 40 and set(METRICS) <= set(table[0])
    json.dumps(s.to_json(), allow_nan=False)
    tornado = s.to_json()["tornado"]
    assert isinstance(tornado, dict) and set(tornado) == set(METRICS)


def test_passive_gain_entries_change_nothing(qcar: StateSpaceModel) -> None:
    s = sensitivity_study(PAPER_QUARTER_CAR, passive(qcar))
    for case in s.cases:
        if case.group == "gain":
            assert case.metrics == s.nominal
    assert any("passive" in n for n in s.notes)
    # the passive overshoot is the paper's open-loop Table 3 row (29.43 %)
    assert s.nominal["body_position_overshoot_pct"] == pytest.approx(29.43, abs=0.01)


def test_bad_settings() -> None:
    with pytest.raises(ValidationError, match="-100"):
        SensitivitySettings(changes_pct=(-100.0,))
    with pytest.raises(ValidationError, match="changes_pct"):
        SensitivitySettings(changes_pct=())
    model = build_model(PAPER_QUARTER_CAR)
    with pytest.raises(ScenarioError, match="not masses"):
        model.scaled({"a1": np.ones(1)}, 1)
    with pytest.raises(ScenarioError, match="factors"):
        model.scaled({"sprung_mass": np.zeros(1)}, 1)
    with pytest.raises(ScenarioError, match="not masses"):
        sensitivity_study(
            PAPER_QUARTER_CAR, passive(model), settings=SensitivitySettings(parameters=("a1",))
        )
    with pytest.raises(GainError, match="shape"):
        sensitivity_study(PAPER_QUARTER_CAR, np.zeros((1, 3)))


def test_a_case_that_diverges_numerically_is_reported_not_fatal(qcar: StateSpaceModel) -> None:
    # Found by schemathesis: FSFB by eqs. (7)-(8) and -99.99999999999997 % of the unsprung
    # mass leave stable poles but a plant far too stiff for the 1 ms grid, whose response
    # overflowed and failed the whole study (422). That case is now not stable, with a note;
    # the other cases are those of a study without the extreme change (1e-12 relative).
    K = design_controller(qcar, FSFBSpec(kind="fsfb", method="formula"))
    extreme = -99.99999999999997
    s = sensitivity_study(
        PAPER_QUARTER_CAR, K, settings=SensitivitySettings(changes_pct=[-10.0, extreme])
    )
    bad = {c.parameter for c in s.cases if c.change_pct == extreme and not c.stable}
    assert "unsprung_mass" in bad
    assert all(v is None for c in s.cases if not c.stable for v in c.metrics.values())
    assert any("diverged numerically" in n and "unsprung_mass" in n for n in s.notes)
    ref = sensitivity_study(PAPER_QUARTER_CAR, K, settings=SensitivitySettings(changes_pct=[-10.0]))
    for a, b in zip([c for c in s.cases if c.change_pct == -10.0], ref.cases, strict=True):
        assert a.parameter == b.parameter and a.stable and b.stable
        for k in METRICS:
            assert _close(a.metrics[k], b.metrics[k], 1e-12), (a.parameter, k)
