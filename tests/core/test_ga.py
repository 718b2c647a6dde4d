"""GA-LQR: operators, reproducibility, fitness terms, batched == reference."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from pydantic import ValidationError

from core.design.methods import design_lqr, design_place
from core.models.params import StepRoad, TimeGrid
from core.models.presets import PAPER_FSFB_POLES, PAPER_QUARTER_CAR
from core.models.vehicles import quarter_car
from core.optimisation.ga.algorithm import GAState, next_population, run_ga, start_ga, step_ga
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import evaluate_genes as evaluate
from core.optimisation.ga.fitness import (
    fitness_of_gains,
    ga_fitness_reference,
    ga_problem,
    weights_from_genes,
)
from core.simulation.response import simulate
from core.simulation.scenario import GAScenario

SMALL = GAConfig(population=20, generations=6, seed=7)


def test_same_seed_same_history() -> None:
    a = run_ga(SMALL)
    b = run_ga(SMALL)
    assert [s.to_json() for s in a.history] == [s.to_json() for s in b.history]
    np.testing.assert_array_equal(a.state.population, b.state.population)
    c = run_ga(SMALL.model_copy(update={"seed": 8}))
    assert c.history[-1].best_genes != a.history[-1].best_genes


def test_elitism_never_loses_the_best() -> None:
    res = run_ga(GAConfig(population=30, generations=15, seed=3))
    best = [s.best_fitness for s in res.history]
    assert all(b2 <= b1 for b1, b2 in itertools.pairwise(best))
    assert len(res.history) == 16 and res.stop_reason == "generations"


def test_operators_partition_the_population() -> None:
    cfg = GAConfig(population=100, seed=11)
    s0, _ = start_ga(cfg)
    rng = np.random.default_rng(5)
    off = next_population(cfg, s0.population, s0.fitness, rng)
    ne, nc = cfg.n_elite, cfg.n_children
    assert (ne, nc, cfg.n_mutants) == (20, 50, 30)  # Table 1: 20 %, 50 %, 30 %
    order = np.argsort(s0.fitness, kind="stable")
    elites = s0.population[order[:ne]]
    np.testing.assert_array_equal(off.population[:ne], elites)
    # crossover: genes 1-3 from one elite, 4-5 from another (paper, section II)
    kids = off.population[ne : ne + nc]
    i1, i2 = off.parents[:, 0], off.parents[:, 1]
    assert np.all(i1 != i2)
    np.testing.assert_array_equal(kids[:, :3], elites[i1, :3])
    np.testing.assert_array_equal(kids[:, 3:], elites[i2, 3:])
    # mutation: exactly one gene differs from the original, the one drawn
    muts = off.population[ne + nc :]
    orig = s0.population[off.mutant_source]
    diff = muts != orig
    assert np.all(diff.sum(axis=1) == 1)
    np.testing.assert_array_equal(np.argmax(diff, axis=1), off.mutant_gene)


def test_genes_stay_in_bounds() -> None:
    cfg = GAConfig(
        population=40,
        generations=10,
        seed=2,
        gene_lower=(1, 2, 3, 4, 5),
        gene_upper=(6, 7, 8, 9, 10),
    )
    res = run_ga(cfg)
    pop = res.state.population
    assert np.all(pop >= np.array(cfg.gene_lower)) and np.all(pop <= np.array(cfg.gene_upper))


def test_fitness_of_one_chromosome_by_hand() -> None:
    # reference: eqs. (18)-(19) term by term, each from the single-design path
    # (design_lqr + simulate), which shares no code with the batched evaluator
    cfg = GAConfig()
    p = ga_problem(cfg)
    genes = np.array([[10.0, 2.0, 5.0, 0.5, 20.0]])
    ev = evaluate(p, genes)
    Q, R = weights_from_genes(p, genes)
    np.testing.assert_allclose(np.diag(Q[0]), genes[0, :4] / np.square(cfg.scaling.state_max))
    m = quarter_car(PAPER_QUARTER_CAR)
    c = design_lqr(m, Q[0], R[0])
    r = simulate(m, c, StepRoad(amplitude_m=1.0), TimeGrid(duration_s=5.0, dt_s=1e-3))
    k = 0.03  # comfort_amplitude_m / step_amplitude_m: the response is linear
    F1 = r.metrics["body_accel_rms_m_s2"] * k - 0.315
    F2 = r.metrics["working_space_peak_m"] * k - 0.127
    F3 = max(p.real for p in c.closed_loop_poles) + 2.31
    F4 = r.metrics["body_position_steady_state_error_pct"] / 100 - 0.02
    J = r.metrics["cost_j_s"]
    fit = J + 1 * max(0, F1) + 100 * max(0, F2) + 10 * max(0, F3) + 1 * max(0, F4)
    np.testing.assert_allclose(ev.F[0], [F1, F2, F3, F4], rtol=1e-8, atol=1e-12)
    assert ev.metrics["cost_j_s"][0] == pytest.approx(J, rel=1e-9)
    assert ev.fitness[0] == pytest.approx(fit, rel=1e-9)
    mp = "body_position_overshoot_pct"
    assert ev.metrics[mp][0] == pytest.approx(r.metrics[mp], rel=1e-9)


def test_unstable_or_failed_candidates_get_the_finite_penalty() -> None:
    cfg = GAConfig()
    p = ga_problem(cfg)
    unstable = -np.array([[[1e6, 0.0, 0.0, 0.0]]])  # positive feedback on body position
    ev = fitness_of_gains(p, unstable)
    assert not ev.ok[0]
    assert ev.fitness[0] == cfg.constraints.failure_fitness
    bad = evaluate(p, np.array([[np.nan, 1.0, 1.0, 1.0, 1.0]]))
    assert bad.fitness[0] == cfg.constraints.failure_fitness and np.isfinite(bad.fitness).all()


def test_fsfb_scores_on_the_same_scale() -> None:
    p = ga_problem(GAConfig())
    m = quarter_car(PAPER_QUARTER_CAR)
    ev = fitness_of_gains(p, design_place(m, PAPER_FSFB_POLES).K[None])
    assert ev.ok[0]
    assert ev.F[0, 2] == pytest.approx(0.0, abs=1e-9)  # its dominant pole is -2.31 exactly


def test_resume_from_saved_state_is_bit_identical() -> None:
    cfg = GAConfig(population=30, generations=8, seed=5)
    full = run_ga(cfg)
    s, _ = start_ga(cfg)
    for _ in range(3):
        s, _ = step_ga(s, cfg)
    saved = json.loads(json.dumps(s.to_json()))  # through JSON, as the store keeps it
    resumed = run_ga(cfg, state=GAState.from_json(saved))
    np.testing.assert_array_equal(resumed.state.population, full.state.population)
    np.testing.assert_array_equal(resumed.state.fitness, full.state.fitness)
    assert [h.to_json() for h in resumed.history] == [h.to_json() for h in full.history[4:]]


def test_stall_and_cancel() -> None:
    res = run_ga(GAConfig(population=10, generations=200, seed=1, stall_generations=3))
    assert res.stop_reason == "stall" and res.state.generation < 200
    calls = []
    res = run_ga(
        GAConfig(population=10, generations=50),
        should_stop=lambda: len(calls) > 0,
        on_generation=calls.append,
    )
    assert res.stop_reason == "cancelled" and len(res.history) == 1


@pytest.mark.parametrize("vehicle", ["quarter-car", "half-car"])
def test_batched_equals_python_control_reference(vehicle: str) -> None:
    # reference: control.lqr + control.forced_response per candidate (issue 3: 1e-9 relative)
    scenario = (
        None if vehicle == "quarter-car" else GAScenario(kind="bumps", duration_s=12, dt_s=5e-3)
    )
    cfg = GAConfig(vehicle=vehicle, scenario=scenario)
    p = ga_problem(cfg)
    genes = np.random.default_rng(4).uniform(
        np.array(cfg.gene_lower), np.array(cfg.gene_upper), (6, 5)
    )
    ev = evaluate(p, genes)
    ref = ga_fitness_reference(p, genes)
    assert ev.ok.all() and ref.ok.all()
    np.testing.assert_allclose(ev.K, ref.K, rtol=1e-9, atol=1e-9 * np.abs(ref.K).max())
    np.testing.assert_allclose(ev.fitness, ref.fitness, rtol=1e-9, err_msg="fitness")
    np.testing.assert_allclose(ev.F[:, :2], ref.F[:, :2], rtol=1e-9, err_msg="F1, F2")
    for name in ("cost_j_s", "body_accel_rms_m_s2", "working_space_peak_m", "force_peak_n"):
        np.testing.assert_allclose(ev.metrics[name], ref.metrics[name], rtol=1e-9, err_msg=name)
    ess = "body_position_steady_state_error_pct"
    np.testing.assert_allclose(ev.metrics[ess], ref.metrics[ess], atol=1e-9)
    if vehicle == "quarter-car":
        for name in ("body_position_overshoot_pct", "body_position_settling_time_s"):
            np.testing.assert_allclose(ev.metrics[name], ref.metrics[name], rtol=1e-9, err_msg=name)


def test_paper_ga_meets_the_specs_and_beats_fsfb() -> None:
    # reference: issue 3 "Results"; FSFB from the paper's poles, scored identically
    res = run_ga(GAConfig(seed=0))
    best = res.best.best_metrics
    m = quarter_car(PAPER_QUARTER_CAR)
    fsfb = fitness_of_gains(ga_problem(GAConfig()), design_place(m, PAPER_FSFB_POLES).K[None])
    assert all(c["holds"] for c in res.best.constraints)
    # the paper's specs in the paper's (MATLAB stepinfo) sense: relative to the final value
    Q, R = weights_from_genes(ga_problem(GAConfig()), np.array([res.best.best_genes]))
    grid = TimeGrid(duration_s=5.0, dt_s=1e-3)
    r = simulate(m, design_lqr(m, Q[0], R[0]), StepRoad(amplitude_m=1.0), grid)
    mp, ts = (
        r.metrics["body_position_overshoot_final_pct"],
        r.metrics["body_position_settling_time_final_s"],
    )
    ess, j = best["body_position_steady_state_error_pct"], best["cost_j_s"]
    assert mp is not None and mp <= 25.0
    assert ts is not None and ts <= 1.8
    assert ess is not None and ess <= 2.0
    assert j is not None and j < fsfb.metrics["cost_j_s"][0]
    # FSFB with the paper's poles settles 11 % high: never within 2 % of the road step
    assert not np.isfinite(fsfb.metrics["body_position_settling_time_s"][0])
    assert all(pr < 0 for pr, _ in res.best.best_poles)


def test_config_validation_names_the_field() -> None:
    with pytest.raises(ValidationError, match="(?s)population.*less than or equal to 2000"):
        GAConfig(population=10**6)
    with pytest.raises(ValidationError, match="(?s)gene_lower.4.*greater than 0"):
        GAConfig(gene_lower=(0, 0, 0, 0, 0))  # r1 weighs the force: LQR needs R > 0


def test_shares_and_bounds_are_read_as_given() -> None:
    # documented relaxations (README "GA-LQR"): the three fractions are shares of the
    # population, normalised; a gene's bounds are the interval between them, either order
    cfg = GAConfig(elite_fraction=0.5, crossover_fraction=0.5, mutation_fraction=0.0)
    assert (cfg.n_elite, cfg.n_children, cfg.n_mutants) == (50, 50, 0)
    paper = GAConfig()
    assert (paper.n_elite, paper.n_children, paper.n_mutants) == (20, 50, 30)  # Table 1
    few = GAConfig(
        population=10, elite_fraction=0.01, crossover_fraction=0.6, mutation_fraction=0.39
    )
    assert few.n_elite == 2  # crossover needs two distinct elites
    swapped = GAConfig(gene_lower=(0, 5, 0, 0, 1), gene_upper=(1, 1, 1, 1, 1))
    assert swapped.gene_bounds == ((0, 1, 0, 0, 1), (1, 5, 1, 1, 1))
    res = run_ga(swapped.model_copy(update={"population": 10, "generations": 2}))
    assert np.all(res.state.population[:, 1] >= 1) and np.all(res.state.population[:, 1] <= 5)


def test_comfort_constraint_on_the_wk_weighted_rms() -> None:
    # reference: core.simulation.comfort.wk_weighted_output (vehicle and Wk filter simulated as one
    # system, tested against the ISO check values) on the single-design path's gain
    from core.models.roads import road_profile
    from core.optimisation.ga.config import ConstraintSettings
    from core.simulation.comfort import weighted_rms, wk_weighted_output

    cfg = GAConfig(constraints=ConstraintSettings(comfort_measure="wk_rms"))
    p = ga_problem(cfg)
    genes = np.array([[10.0, 2.0, 5.0, 0.5, 20.0]])
    ev = evaluate(p, genes)
    Q, R = weights_from_genes(p, genes)
    m = quarter_car(PAPER_QUARTER_CAR)
    c = design_lqr(m, Q[0], R[0])
    t = np.arange(5001) * 1e-3
    a_w = wk_weighted_output(m, c.K, road_profile(StepRoad(amplitude_m=1.0), t, (0.0,)), 1e-3)
    measured = ev.F[0, 0] + cfg.constraints.rms_accel_limit_m_s2
    assert measured == pytest.approx(weighted_rms(a_w, 1e-3) * 0.03, rel=1e-9)
    plain = evaluate(ga_problem(GAConfig()), genes).F[0, 0] + 0.315
    assert measured < plain  # Wk attenuates the wheel-hop and impulse content
