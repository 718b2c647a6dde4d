"""The LRU map, model fingerprints, and the spec check's kept rows (core.base.memo and its
users)."""

from __future__ import annotations

import numpy as np
import pytest

from core.base.memo import LRU, digest
from core.design import spec_check
from core.models.model import StateSpaceModel
from core.models.presets import PAPER_QUARTER_CAR, PAPER_SPECS
from core.models.vehicles import quarter_car
from core.numerics.batch_lqr import lqr_batch
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import (
    evaluate_genes,
    fitness_of_gains,
    ga_problem,
    weights_from_genes,
)


def test_lru_keeps_the_most_recent_and_computes_once() -> None:
    calls: list[str] = []
    memo: LRU[str, int] = LRU(2)

    def value(k: str, v: int) -> int:
        calls.append(k)
        return v

    assert memo.get_or_compute("a", lambda: value("a", 1)) == 1
    assert memo.get_or_compute("b", lambda: value("b", 2)) == 2
    assert memo.get_or_compute("a", lambda: value("a", 9)) == 1  # kept: not recomputed
    assert memo.get_or_compute("c", lambda: value("c", 3)) == 3  # evicts b, the least recent
    assert len(memo) == 2
    assert memo.get_or_compute("b", lambda: value("b", 4)) == 4
    assert calls == ["a", "b", "c", "b"]
    with pytest.raises(ValueError, match="maxsize"):
        LRU(0)


def test_digest_tells_dtype_shape_and_values_apart() -> None:
    a = np.arange(4.0)
    assert digest([a]) == digest([a.copy()])
    assert digest([a]) != digest([a.reshape(2, 2)])
    assert digest([a]) != digest([a.astype(np.float32)])
    assert digest([a, "x"]) != digest([a, "y"])


def test_model_fingerprint_follows_every_parameter() -> None:
    base = quarter_car(PAPER_QUARTER_CAR)
    assert base.fingerprint == quarter_car(PAPER_QUARTER_CAR).fingerprint
    heavier = quarter_car(PAPER_QUARTER_CAR.model_copy(update={"sprung_mass": 4501.0}))
    softer_tyre = quarter_car(PAPER_QUARTER_CAR.model_copy(update={"tyre_damping": 2661.0}))
    assert len({base.fingerprint, heavier.fingerprint, softer_tyre.fingerprint}) == 3


def test_spec_check_kept_rows_equal_fresh_ones_and_follow_the_specs(qcar: StateSpaceModel) -> None:
    K = np.zeros((1, 4))  # passive: Mp 29.43 % on the 1 m step (Table 3)
    spec_check._ROWS.clear()
    fresh = spec_check.check_design(qcar, "quarter-car", K, PAPER_SPECS)
    kept = spec_check.check_design(qcar, "quarter-car", K, PAPER_SPECS)
    assert len(spec_check._ROWS) == 1
    assert kept.to_json() == fresh.to_json()
    # the rows do not depend on the specs; the verdict does: a looser Mp limit is met
    mp = fresh.achieved["overshoot_pct"]
    assert mp == pytest.approx(29.43, abs=0.01)
    loose = spec_check.check_design(
        qcar, "quarter-car", K, PAPER_SPECS.model_copy(update={"overshoot_pct": mp + 1})
    )
    tight = spec_check.check_design(
        qcar, "quarter-car", K, PAPER_SPECS.model_copy(update={"overshoot_pct": mp / 2})
    )
    assert len(spec_check._ROWS) == 1
    assert "overshoot_pct" not in {v.spec for v in loose.violations}
    assert "overshoot_pct" in {v.spec for v in tight.violations}
    # another gain is simulated anew
    K2 = np.array([[2e4, 1.5e4, -1e4, 1e3]])
    other = spec_check.check_design(qcar, "quarter-car", K2, PAPER_SPECS)
    assert len(spec_check._ROWS) == 2 and other.achieved != fresh.achieved


def test_given_poles_give_the_same_fitness() -> None:
    # evaluate(poles=...) (the batched LQR's) against poles computed by evaluate itself
    p = ga_problem(GAConfig())
    genes = np.random.default_rng(2).uniform(p.lo, p.hi, (40, 5))
    with_lqr_poles = evaluate_genes(p, genes)
    Q, R = weights_from_genes(p, genes)
    sol = lqr_batch(p.model.A, p.model.B_u, Q, R)
    computed = fitness_of_gains(p, sol.K, ok=sol.ok)
    np.testing.assert_allclose(with_lqr_poles.fitness, computed.fitness, rtol=1e-12)
    np.testing.assert_array_equal(with_lqr_poles.ok, computed.ok)


def test_a_response_on_the_step_scenario_is_the_verdict_s_step_row(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # reference: the spec check simulating its step scenario itself (check_design with
    # nothing known); a request on that very scenario (1 m step, the vehicle's step grid)
    # lends it its own metrics, so one scenario fewer is simulated and the verdict reads
    # the numbers of the answer's table
    from core import engine
    from core.models.presets import PAPER_BUMP_ROAD
    from core.simulation.scenario import ScenarioSpec

    calls: list[str] = []
    real = spec_check.evaluate

    def counting(*args: object, **kw: object) -> object:
        calls.append(type(args[2]).__name__)
        return real(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(spec_check, "evaluate", counting)
    spec = engine.SimulationSpec()  # the passive suspension on the 1 m step
    spec_check._ROWS.clear()
    r = engine.run_simulation(spec)
    assert len(calls) == 1  # the comfort scenario only
    step_keys = ["overshoot_pct", "settling_time_s", "steady_state_error_pct", "max_force_n"]
    metric = {k: spec_check.SPEC_METRICS[k][0] for k in step_keys}
    assert {k: r.report["achieved"][k] for k in step_keys} == {
        k: r.response.metrics[metric[k]] for k in step_keys
    }
    spec_check._ROWS.clear()
    fresh = engine.controller_report(r.model, r.controller, spec.specs)
    assert len(calls) == 3  # both scenarios, simulated by the spec check
    for k in step_keys:
        assert fresh["achieved"][k] == pytest.approx(r.report["achieved"][k], rel=1e-12), k
    # another road: nothing is lent, both scenarios are simulated
    spec_check._ROWS.clear()
    calls.clear()
    engine.run_simulation(
        engine.SimulationSpec(scenario=ScenarioSpec(road=PAPER_BUMP_ROAD.model_dump()))
    )
    assert len(calls) == 2
