"""Multi-objective suspension design: the problem on the kernel, fronts, resume, references.

References: the kernel's own single-loop path (:func:`core.engine.run_simulation`
with the front point's gain, the code behind ``POST /api/simulate``), python-
control (``control.lqr`` + ``control.forced_response`` one candidate at a time,
:func:`core.optimisation.pareto.problem.pareto_reference`), Pareto dominance by definition
(pairwise comparison), the spec check of :mod:`core.design.spec_check`, and
``numpy.random.Generator`` determinism for bit-for-bit equality.
"""

from __future__ import annotations

import itertools
import json
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from pydantic import ValidationError

from core.design.controllers import GainSpec
from core.design.spec_check import check_design, check_specs
from core.engine import SimulationSpec, run_simulation
from core.optimisation.nsga2.space import StateError
from core.optimisation.pareto.config import OBJECTIVES, SCENARIOS, ParetoConfig
from core.optimisation.pareto.problem import (
    UNMET_VIOLATION,
    evaluate_designs,
    pareto_problem,
    pareto_reference,
    reference_gains,
)
from core.optimisation.pareto.run import ParetoState, run_pareto, start_pareto, step_pareto
from core.simulation.metric_registry import METRICS

Array = npt.NDArray[np.float64]

#: Small runs: cheap, but long enough for the front to move.
SMALL = {"population": 16, "generations": 4, "seed": 3}


def _dominates(a: list[float], b: list[float]) -> bool:
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(
        x < y for x, y in zip(a, b, strict=True)
    )


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(abs(b), 1e-300)


def _as_json(x: Any) -> str:
    return json.dumps(x, sort_keys=True)


@pytest.fixture(scope="module")
def small_run() -> Any:
    return run_pareto(ParetoConfig(**SMALL, objectives=("comfort", "travel", "road_holding")))


def test_every_front_is_non_dominated_feasible_and_sorted(small_run: Any) -> None:
    for summ in small_run.history:
        F = [p["objectives"] for p in summ["front"]]
        assert F, summ["generation"]
        for i, a in enumerate(F):
            for j, b in enumerate(F):
                assert i == j or not _dominates(a, b), (summ["generation"], a, b)
        assert all(p["feasible"] for p in summ["front"])
        assert all(all(g <= 0 for g in p["constraints"].values()) for p in summ["front"])
        assert [p["index"] for p in summ["front"]] == list(range(len(F)))
        assert [f[0] for f in F] == sorted(f[0] for f in F)
        # what the infeasible list holds violates a constraint
        assert all(p["violated"] for p in summ["infeasible"])


def test_front_objectives_equal_the_single_simulation_of_their_gain(small_run: Any) -> None:
    """Each point's objectives are the kernel's metrics of its gain on the same scenario.

    Reference: :func:`core.engine.run_simulation` (what POST /api/simulate runs), one
    loop with every output kept: another batch composition and the kept-trajectory
    bookkeeping, the same definitions.
    """
    cfg = ParetoConfig(**SMALL, objectives=("comfort", "travel", "road_holding"))
    front = small_run.last["front"]
    keys = [o["key"] for o in small_run.last["objectives"]]
    assert keys == [OBJECTIVES[o].key for o in cfg.objectives]
    for p in front[:: max(1, len(front) // 4)]:
        spec = SimulationSpec(
            vehicle=cfg.vehicle,
            controller=GainSpec(kind="gain", K=p["gain"]),
            scenario=cfg.scenario,
        )
        sim = run_simulation(spec).response.metrics
        for k, v in zip(keys, p["objectives"], strict=True):
            assert sim[k] is not None
            assert _rel(v, sim[k]) < 1e-9, (k, v, sim[k])
        for k, v in p["metrics"].items():
            if v is not None and sim.get(k) is not None:
                assert _rel(v, sim[k]) < 1e-9, (k, v, sim[k])


def test_archive_hypervolume_never_decreases(small_run: Any) -> None:
    hv = [s["hypervolume"] for s in small_run.history]
    assert all(b >= a for a, b in itertools.pairwise(hv)), hv
    assert hv[-1] > hv[0] > 0  # the search improves on the random start
    # the front's own hypervolume is at most the archive's (same reference point)
    assert all(s["front_hypervolume"] <= s["hypervolume"] + 1e-15 for s in small_run.history)


def test_same_seed_same_front_bit_for_bit_other_seed_differs() -> None:
    a = run_pareto(ParetoConfig(**SMALL))
    b = run_pareto(ParetoConfig(**SMALL))
    assert _as_json(a.history) == _as_json(b.history)
    assert _as_json(a.state.to_json()) == _as_json(b.state.to_json())
    c = run_pareto(ParetoConfig(**{**SMALL, "seed": 4}))
    assert _as_json(c.last["front"]) != _as_json(a.last["front"])


@pytest.mark.parametrize("k", [0, 2])
def test_resume_through_json_is_bit_for_bit(k: int) -> None:
    cfg = ParetoConfig(**SMALL)
    full = run_pareto(cfg)
    part = run_pareto(cfg.model_copy(update={"generations": k}))
    saved = json.loads(json.dumps(part.state.to_json()))
    rest = run_pareto(cfg, state=ParetoState.from_json(saved))
    assert _as_json(rest.history) == _as_json(full.history[k + 1 :])
    assert _as_json(rest.state.to_json()) == _as_json(full.state.to_json())


def test_step_is_pure_and_a_foreign_state_is_refused() -> None:
    cfg = ParetoConfig(**SMALL)
    s0, _ = start_pareto(cfg)
    before = _as_json(s0.to_json())
    _, sa = step_pareto(s0, cfg)
    _, sb = step_pareto(s0, cfg)
    assert _as_json(s0.to_json()) == before
    assert _as_json(sa) == _as_json(sb)
    with pytest.raises(StateError, match="states"):
        step_pareto(s0, ParetoConfig(**SMALL, vehicle="half-car"))
    with pytest.raises(StateError):
        ParetoState.from_json({"nsga2": {"version": 99}})


def test_batched_problem_equals_python_control_one_candidate_at_a_time() -> None:
    """The batched LQR + fused kernel against control.lqr + control.forced_response."""
    for vehicle in ("quarter-car", "half-car"):
        p = pareto_problem(ParetoConfig(vehicle=vehicle, objectives=("comfort", "force", "cost")))
        X = 10 ** np.random.default_rng(7).uniform(-3, 3, (4, 5))
        fast = p.evaluate_batch(X)
        slow = pareto_reference(p, X)
        assert np.array_equal(np.isfinite(fast.metrics), np.isfinite(slow.metrics))
        fin = np.isfinite(slow.metrics)
        rel = np.abs(fast.metrics[fin] - slow.metrics[fin]) / np.maximum(
            np.abs(slow.metrics[fin]), 1e-12
        )
        assert float(rel.max()) < 1e-9, vehicle
        np.testing.assert_allclose(fast.F, slow.F, rtol=1e-9)
        np.testing.assert_allclose(fast.G, slow.G, rtol=1e-9, atol=1e-12)


def test_quarter_car_front_beats_passive_on_comfort_at_no_more_travel() -> None:
    """Default run (100 x 50, ISO 8608 C at 20 m/s): active control pays off somewhere."""
    cfg = ParetoConfig()
    res = run_pareto(cfg)
    p = pareto_problem(cfg)
    passive = evaluate_designs(p, {"passive": np.zeros(4)})["passive"]
    c0, t0 = passive["objectives"]
    better = [
        q
        for q in res.last["front"]
        if q["feasible"] and q["feasibility"]["ok"] and q["objectives"][0] < c0
        if q["objectives"][1] <= t0
    ]
    assert better, (c0, t0)
    best = min(q["objectives"][0] for q in better)
    assert best < 0.9 * c0  # at least 10 % better comfort at no more travel (measured: ~25 %)
    # the front spans the trade-off: far more comfort at more travel, less travel at less comfort
    F = np.array([q["objectives"] for q in res.last["front"]])
    assert F[:, 0].min() < 0.5 * c0 and F[:, 1].min() < 0.7 * t0


def test_force_constraint_and_step_spec_constraints() -> None:
    """G from the kernel's force peak and from core.design.spec_check's margins, as documented."""
    cfg = ParetoConfig(
        **SMALL,
        constraints={"step_specs": ["overshoot_pct", "steady_state_error_pct", "settling_time_s"]},
    )
    p = pareto_problem(cfg)
    assert p.constraint_names == (
        "stability",
        "force",
        "overshoot_pct",
        "steady_state_error_pct",
        "settling_time_s",
    )
    X = 10 ** np.random.default_rng(1).uniform(-3, 3, (12, 5))
    b = p.evaluate_batch(X)
    limit = cfg.constraints.specs.max_force_n
    np.testing.assert_allclose(
        b.G[:, 1], b.metrics[:, p.column("force_peak_n")] / limit - 1.0, rtol=1e-14
    )
    _, margin, _ = check_specs(p.model, cfg.vehicle, b.K, cfg.constraints.specs, comfort=False)
    for j, spec in enumerate(cfg.constraints.step_specs):
        np.testing.assert_array_equal(b.G[:, 2 + j], np.minimum(margin[spec], UNMET_VIOLATION))
    res = run_pareto(cfg)
    for q in res.last["front"]:  # every front design meets the chosen specs (spec_check's verdict)
        chk = check_design(p.model, cfg.vehicle, np.array([q["gain"]]), cfg.constraints.specs)
        missed = {v.spec for v in chk.violations}
        assert not missed & set(cfg.constraints.step_specs), missed
        assert q["metrics"]["force_peak_n"] <= limit


def test_a_force_limit_below_every_design_leaves_only_the_near_passive_ones() -> None:
    cfg = ParetoConfig(**SMALL, constraints={"specs": {**_specs(), "max_force_n": 50.0}})
    res = run_pareto(cfg)
    for q in res.last["front"]:
        assert q["metrics"]["force_peak_n"] <= 50.0
    assert res.last["front"]  # weak weightings (near passive) stay within 50 N
    over = [q for q in res.history[0]["infeasible"] if "force" in q["violated"]]
    assert len(over) > SMALL["population"] // 2  # most random weightings ask for more


def _specs() -> dict[str, float]:
    return ParetoConfig().constraints.specs.model_dump()


def test_feasibility_is_assess_on_the_scenario_with_lift_off() -> None:
    """Half-car on class C at 20 m/s: passive lifts the rear tyres (the model's truth)."""
    p = pareto_problem(ParetoConfig(vehicle="half-car"))
    d = evaluate_designs(p, {"passive": np.zeros(14)})["passive"]
    assert d["feasible"]  # the run's constraints hold
    codes = [i["code"] for i in d["feasibility"]["issues"]]
    assert codes and set(codes) == {"tyre_lift_off"}
    assert all("lift off at t =" in i["message"] for i in d["feasibility"]["issues"])
    # reference: the kernel's own unloading peak of some tyre is above 1 (static load)
    peaks = [v for k, v in d["metrics"].items() if k.endswith("_max_rel")]
    assert max(peaks) > 1.0


def test_references_are_the_documented_designs() -> None:
    p = pareto_problem(ParetoConfig(**SMALL))
    gains = reference_gains(p, ga=False)
    assert list(gains) == ["passive", "fsfb", "lqr"]
    assert not np.any(gains["passive"])
    K, _ = p.gains(np.ones((1, 5)))
    np.testing.assert_array_equal(gains["lqr"], K[0])
    d = evaluate_designs(p, gains)
    assert all(v["feasible"] and v["feasibility"]["ok"] for v in d.values())
    # the FSFB row: the paper's poles, placed (closed-loop poles of A - B K)
    A = p.model.A - p.model.B_u @ gains["fsfb"][None, :]
    got = np.sort_complex(np.linalg.eigvals(A))
    want = np.sort_complex(
        np.array([-2.31 + 2.938j, -2.31 - 2.938j, -23.233 + 31.343j, -23.233 - 31.343j])
    )
    np.testing.assert_allclose(got, want, rtol=1e-6)


@pytest.mark.parametrize("name", ["bumps", "step"])
def test_alternative_scenarios_run(name: str) -> None:
    cfg = ParetoConfig(
        population=8, generations=1, scenario=SCENARIOS[name], objectives=("comfort", "cost")
    )
    res = run_pareto(cfg)
    assert res.last["front"] and res.last["hypervolume"] >= res.history[0]["hypervolume"] > 0
    p = pareto_problem(cfg)
    assert p.grid.dt_s == (5e-3 if name == "bumps" else 1e-3)


@pytest.mark.parametrize(
    ("update", "msg"),
    [
        ({"objectives": ["comfort"]}, "at least 2"),
        ({"objectives": ["comfort", "comfort"]}, "repeats"),
        ({"objectives": ["comfort", "travel", "force", "cost"]}, "at most 3"),
        ({"objectives": ["comfort", "speed"]}, "comfort"),
        ({"variables": {"lower": [0, 1e-3, 1e-3, 1e-3, 1e-3]}}, "log-scaled bound must be > 0"),
        ({"variables": {"lower": [10, 1, 1, 1, 1], "upper": [1, 1, 1, 1, 1]}}, "above upper"),
        ({"ref_point": [1.0]}, "one per objective"),
        ({"log": [True] * 5}, "log"),
        ({"constraints": {"step_specs": ["overshoot_pct", "overshoot_pct"]}}, "repeats"),
    ],
)
def test_bad_configs_name_the_field(update: dict[str, Any], msg: str) -> None:
    with pytest.raises(ValidationError, match=msg):
        ParetoConfig(**update)


def test_linear_scale_and_zero_q_bounds_are_allowed() -> None:
    cfg = ParetoConfig(
        **SMALL, variables={"lower": [0, 0, 0, 0, 1e-3], "upper": [100] * 5, "log_scale": False}
    )
    assert cfg.engine_config().log == (False,) * 5
    _, summ = start_pareto(cfg)
    X = np.array([p["genes"] for p in summ["front"]])
    assert np.all((X >= 0) & (X <= 100))
    assert summ["objectives"][0]["key"] in METRICS


def test_summary_is_plain_json() -> None:
    _, summ = start_pareto(ParetoConfig(**SMALL))
    text = json.dumps(summ, allow_nan=False)  # no NaN or inf anywhere
    assert json.loads(text) == summ
    assert set(summ) >= {"front", "infeasible", "hypervolume", "objectives", "ref_point"}
