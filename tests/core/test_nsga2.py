"""NSGA-II engine: pymoo's NSGA2 as oracle, resume bit for bit, archive, constraints, log scale."""

from __future__ import annotations

import itertools
import json
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.problem import Problem
from pymoo.optimize import minimize
from pymoo.problems import get_problem
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

from core.optimisation.nsga2.algorithm import (
    Archive,
    NSGA2Config,
    NSGA2GenerationSummary,
    NSGA2State,
    ProblemOutputError,
    StateError,
    VariableBoundsError,
    VariableSpace,
    hypervolume,
    reference_point,
    run_nsga2,
    start_nsga2,
    step_nsga2,
    update_archive,
)
from core.optimisation.nsga2.space import decode_floats, encode_floats

Array = npt.NDArray[np.float64]


class Pymoo:
    """A pymoo problem seen through our batched protocol (what the problem returns, unchanged)."""

    def __init__(self, p: Problem) -> None:
        self.p = p
        self.n_var, self.n_obj, self.n_constr = p.n_var, p.n_obj, p.n_ieq_constr
        self.xl, self.xu = p.xl, p.xu

    def evaluate(self, X: Array) -> tuple[Array, Array]:
        out = self.p.evaluate(X, return_values_of=["F", "G"], return_as_dictionary=True)
        G = out.get("G") if self.n_constr else None
        return out["F"], np.zeros((len(X), 0)) if G is None else G


class Box:
    """min (x1, x2) on [0, 1]^2 subject to x1 + x2 >= s (g = s - x1 - x2 <= 0).

    Analytic front: the segment f1 + f2 = s; with s = 1 its hypervolume up to
    (1.1, 1.1) is 1.21 - 1/2 = 0.71. Without the constraint the front is the
    single point (0, 0), hypervolume 1.21.
    """

    n_var, n_obj, n_constr = 2, 2, 1

    def __init__(self, s: float = 1.0) -> None:
        self.s = s
        self.xl, self.xu = np.zeros(2), np.ones(2)

    def evaluate(self, X: Array) -> tuple[Array, Array]:
        return X.copy(), (self.s - X[:, 0] - X[:, 1])[:, None]


class Recorder:
    """Wraps a problem and keeps every evaluated batch."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.n_var, self.n_obj, self.n_constr = inner.n_var, inner.n_obj, inner.n_constr
        self.xl, self.xu = inner.xl, inner.xu
        self.F: list[Array] = []
        self.G: list[Array] = []

    def evaluate(self, X: Array) -> tuple[Array, Array]:
        F, G = self.inner.evaluate(X)
        self.F.append(np.asarray(F, dtype=float))
        self.G.append(np.asarray(G, dtype=float))
        return F, G


def _front(F: Array) -> Array:
    """Unique rows of the first non-dominated front (pymoo's sorting), sorted."""
    if len(F) == 0:
        return F
    first = NonDominatedSorting().do(F, only_non_dominated_front=True)
    return np.unique(F[first], axis=0)


def _roundtrip(state: NSGA2State) -> NSGA2State:
    return NSGA2State.from_json(json.loads(json.dumps(state.to_json(), allow_nan=False)))


# --------------------------------------------------------------------------- pymoo as oracle

ZDT_REF = np.array([1.1, 1.1])  # both ZDT1 and ZDT2 fronts lie in [0, 1]^2 (pymoo.problems)
# Analytic optimum against ZDT_REF: 1.21 minus the area under the front in [0, 1]:
# ZDT1 f2 = 1 - sqrt(f1) (area 1/3), ZDT2 f2 = 1 - f1^2 (area 2/3).
ZDT_HV_OPT = {"zdt1": 1.21 - 1 / 3, "zdt2": 1.21 - 2 / 3}


@pytest.mark.parametrize("name", ["zdt1", "zdt2"])
def test_zdt_hypervolume_within_2pct_of_pymoo(name: str) -> None:
    # Issue 12: population 100, 100 generations (pymoo's n_gen counts the initial
    # population: n_gen=100 is our generation 0 + 99), median over 5 seeds.
    p = get_problem(name)
    ours, theirs = [], []
    for seed in range(5):
        res = run_nsga2(Pymoo(p), NSGA2Config(population=100, generations=99, seed=seed))
        front = res.state.F[res.state.rank == 0]
        ours.append(hypervolume(front, ZDT_REF))
        ref = minimize(p, NSGA2(pop_size=100), ("n_gen", 100), seed=seed)
        theirs.append(hypervolume(ref.opt.get("F"), ZDT_REF))
    m_ours, m_theirs = float(np.median(ours)), float(np.median(theirs))
    # no finite set of points beats the true front; pymoo gets within 15 % of it
    assert max(ours) <= ZDT_HV_OPT[name] and m_theirs > 0.85 * ZDT_HV_OPT[name]
    assert abs(m_ours - m_theirs) <= 0.02 * m_theirs


@pytest.mark.parametrize(("name", "seed"), [("zdt1", 3), ("bnh", 5)])
def test_same_seed_is_pymoo_nsga2_bit_for_bit(name: str, seed: int) -> None:
    # The same operators driven by the same PCG64 stream: pymoo's own NSGA2 run
    # with that seed is reproduced exactly, unconstrained (ZDT1) and with
    # constraint domination (BNH, two inequality constraints).
    p = get_problem(name)
    res = run_nsga2(Pymoo(p), NSGA2Config(population=40, generations=15, seed=seed))
    ref = minimize(p, NSGA2(pop_size=40), ("n_gen", 16), seed=seed)
    np.testing.assert_array_equal(res.state.Z, ref.pop.get("X"))
    np.testing.assert_array_equal(res.state.F, ref.pop.get("F"))
    np.testing.assert_array_equal(res.state.cv, ref.pop.get("CV")[:, 0])
    feas = res.state.feasible
    np.testing.assert_array_equal(res.state.rank[feas], ref.pop.get("rank")[feas].astype(int))
    np.testing.assert_array_equal(
        res.state.crowding[feas], ref.pop.get("crowding")[feas].astype(float)
    )
    assert res.state.evaluations == ref.algorithm.evaluator.n_eval


# --------------------------------------------------------------------------- reproducibility


def test_same_seed_same_front_and_other_seed_differs() -> None:
    prob = Pymoo(get_problem("zdt2"))
    cfg = NSGA2Config(population=30, generations=10, seed=11)
    a, b = run_nsga2(prob, cfg), run_nsga2(prob, cfg)
    assert [s.to_json() for s in a.history] == [s.to_json() for s in b.history]
    np.testing.assert_array_equal(a.state.X, b.state.X)
    np.testing.assert_array_equal(a.state.archive.F, b.state.archive.F)
    c = run_nsga2(prob, cfg.model_copy(update={"seed": 12}))
    assert not np.array_equal(a.state.X, c.state.X)


@pytest.mark.parametrize("k", [0, 7])
def test_resume_through_json_is_bit_for_bit(k: int) -> None:
    prob = Pymoo(get_problem("zdt1"))
    cfg = NSGA2Config(population=40, generations=20, seed=2)
    straight = run_nsga2(prob, cfg)
    first = run_nsga2(prob, cfg.model_copy(update={"generations": k}))
    assert first.state.generation == k
    resumed = run_nsga2(prob, cfg, state=_roundtrip(first.state))
    a, b = straight.state, resumed.state
    for name in ("Z", "X", "F", "G", "cv", "rank", "crowding", "eval_id", "born"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.archive.to_json() == b.archive.to_json()
    assert a.hv_history == b.hv_history
    assert a.rng_state == b.rng_state
    tail = [s.to_json() for s in straight.history[k + 1 :]]
    assert tail == [s.to_json() for s in resumed.history]


def test_step_is_pure() -> None:
    prob = Pymoo(get_problem("zdt1"))
    cfg = NSGA2Config(population=20, seed=4)
    s0, _ = start_nsga2(prob, cfg)
    before = json.dumps(s0.to_json())
    s1, _ = step_nsga2(s0, prob, cfg)
    s1b, _ = step_nsga2(s0, prob, cfg)
    assert json.dumps(s0.to_json()) == before
    assert json.dumps(s1.to_json()) == json.dumps(s1b.to_json())


# --------------------------------------------------------------------------- archive


def test_archive_is_the_front_of_everything_evaluated_and_hv_never_decreases() -> None:
    rec = Recorder(Box(1.0))
    cfg = NSGA2Config(population=24, generations=25, seed=9)
    state, _ = start_nsga2(rec, cfg)
    for _ in range(cfg.generations + 1):
        F, G = np.concatenate(rec.F), np.concatenate(rec.G)
        feasible = np.all(G <= 0, axis=1)
        # reference: pymoo's non-dominated sorting of every feasible point so far
        np.testing.assert_array_equal(np.unique(state.archive.F, axis=0), _front(F[feasible]))
        assert len(np.unique(state.archive.F, axis=0)) == len(state.archive)
        prev = state
        state, summ = step_nsga2(state, rec, cfg)
        # every old archive point is weakly dominated by a new one: the
        # dominated region only grows
        A, B = prev.archive.F, state.archive.F
        assert np.all(np.any(np.all(B[:, None, :] <= A[None, :, :], axis=2), axis=0))
        assert set(summ.archive_removed) <= set(prev.archive.eval_id.tolist())
    hv = state.hv_history
    assert len(hv) == cfg.generations + 2
    assert len(rec.F) == state.generation + 1  # one batch per generation
    assert all(h2 >= h1 for h1, h2 in itertools.pairwise(hv))
    assert hv[-1] > hv[0]


def test_zdt1_archive_hypervolume_never_decreases() -> None:
    res = run_nsga2(Pymoo(get_problem("zdt1")), NSGA2Config(population=50, generations=40, seed=1))
    hv = res.state.hv_history
    assert all(h2 >= h1 for h1, h2 in itertools.pairwise(hv))
    assert [s.hypervolume for s in res.history] == hv
    # recomputed from scratch against the stored reference point
    assert hv[-1] == hypervolume(res.state.archive.F, res.state.ref_point)  # type: ignore[arg-type]


def test_archive_replayed_from_summaries() -> None:
    # the dashboard can keep the archive from the per-generation deltas alone
    res = run_nsga2(Pymoo(get_problem("zdt2")), NSGA2Config(population=20, generations=8, seed=3))
    live: dict[int, list[float]] = {}
    for s in res.history:
        d = json.loads(json.dumps(s.to_json(), allow_nan=False))
        for i in d["archive_removed"]:
            del live[i]
        for i, f in zip(d["archive_added"]["eval_id"], d["archive_added"]["F"], strict=True):
            live[i] = f
        assert len(live) == d["archive_size"]
    a = res.state.archive
    assert live == {int(i): f for i, f in zip(a.eval_id, a.F.tolist(), strict=True)}


def test_update_archive_matches_pymoo_sorting_with_ties_and_duplicates() -> None:
    rng = np.random.default_rng(0)
    pts = rng.integers(0, 6, size=(300, 3)).astype(float)  # many ties and repeats
    arch = Archive.empty(1, 3, 0)
    for lo in range(0, 300, 37):
        F = pts[lo : lo + 37]
        n = len(F)
        cand = Archive(
            Z=np.zeros((n, 1)),
            X=np.zeros((n, 1)),
            F=F,
            G=np.zeros((n, 0)),
            eval_id=np.arange(lo, lo + n),
            born=np.zeros(n, dtype=np.int64),
        )
        arch, _, _ = update_archive(arch, cand)
        np.testing.assert_array_equal(np.unique(arch.F, axis=0), _front(pts[: lo + n]))
        assert len(np.unique(arch.F, axis=0)) == len(arch)


def test_reference_point_rule_and_user_reference() -> None:
    # automatic: fixed from generation 0's archive, nadir + 10 % of the span
    prob = Pymoo(get_problem("zdt1"))
    cfg = NSGA2Config(population=30, generations=5, seed=0)
    res = run_nsga2(prob, cfg)
    s0 = res.history[0]
    F0 = np.array(s0.archive_added.F)
    np.testing.assert_array_equal(res.state.ref_point, reference_point(F0, 0.1))
    assert all(s.ref_point == s0.ref_point for s in res.history)
    np.testing.assert_allclose(
        res.state.ref_point, F0.max(0) + 0.1 * (F0.max(0) - F0.min(0)), rtol=1e-15
    )
    box = float(np.prod(res.state.ref_point - F0.min(0)))
    assert res.history[-1].hypervolume_normalised == pytest.approx(
        res.history[-1].hypervolume / box, rel=1e-15
    )
    # user-given: used as is; points outside the box stay archived but add nothing
    user = run_nsga2(prob, cfg.model_copy(update={"ref_point": (0.5, 3.0)}))
    assert user.state.ref_point is not None
    assert user.state.ref_point.tolist() == [0.5, 3.0]
    arch = user.state.archive.F
    inside = np.all(arch < np.array([0.5, 3.0]), axis=1)
    assert not inside.all()  # some archive points lie outside the box
    assert user.state.hypervolume == hypervolume(arch[inside], np.array([0.5, 3.0]))
    assert reference_point(np.array([[2.0, 0.0]]), 0.5).tolist() == [3.0, 0.5]  # span 0 rules


def test_hypervolume_matches_analytic_staircase() -> None:
    # two points (0, 1), (1, 0) against (2, 2): 2*2 - 1*1 = 3; a point on the box edge adds 0
    F = np.array([[0.0, 1.0], [1.0, 0.0], [2.0, 0.5]])
    assert hypervolume(F, np.array([2.0, 2.0])) == pytest.approx(3.0, rel=1e-15)
    assert hypervolume(np.zeros((0, 2)), np.array([1.0, 1.0])) == 0.0
    # 3 objectives: unit cube corner at the origin against (1, 1, 1)
    assert hypervolume(np.zeros((1, 3)), np.ones(3)) == pytest.approx(1.0, rel=1e-15)


# --------------------------------------------------------------------------- constraints


def test_constraint_domination_finds_the_analytic_front() -> None:
    res = run_nsga2(Box(1.0), NSGA2Config(population=40, generations=60, seed=1))
    st = res.state
    front = st.F[st.rank == 0]
    assert st.feasible[st.rank == 0].all()
    # analytic front f1 + f2 = 1 (feasible points have f1 + f2 >= 1)
    np.testing.assert_allclose(front.sum(axis=1), 1.0, atol=2e-2)
    assert front[:, 0].min() < 0.05 and front[:, 0].max() > 0.95
    # hypervolume of the exact front up to (1.1, 1.1) is 0.71; a finite set of
    # feasible points stays below it (here ~90 points up to 0.02 above the line:
    # a deficit of about 0.02 * 1 + 0.5 / 90, under 5 %), while an infeasible
    # point (the unconstrained optimum (0, 0)) in the archive would give 1.21
    hv = hypervolume(st.archive.F, ZDT_REF)
    assert 0.71 * 0.95 < hv <= 0.71
    assert np.all(st.archive.G <= 0)


def test_infeasible_members_rank_after_feasible_by_violation() -> None:
    st, _ = start_nsga2(Box(1.5), NSGA2Config(population=60, seed=2))
    feas = st.feasible
    assert 0 < feas.sum() < len(feas)
    assert st.rank[~feas].min() == st.rank[feas].max() + 1
    # among the infeasible, a smaller violation has a smaller rank (Deb's rule 2)
    order = np.argsort(st.cv[~feas], kind="stable")
    assert np.all(np.diff(st.rank[~feas][order]) >= 0)
    assert np.isnan(st.crowding[~feas]).all()
    assert np.isinf(st.crowding[feas]).any()  # front extremes
    # survivors keep the feasible ones first (pymoo's survival order)
    assert np.all(np.diff(st.feasible.astype(int)) <= 0)
    # pymoo's violation: sum(max(G, 0)), G as the problem computes it
    np.testing.assert_array_equal(st.cv, np.maximum(0.0, 1.5 - st.X[:, 0] - st.X[:, 1]))


def test_no_feasible_point_yet_means_no_reference_and_zero_hypervolume() -> None:
    # x1 + x2 >= 1.9 on [0, 1]^2: 0.5 % of the square is feasible
    cfg = NSGA2Config(population=20, generations=30, seed=2)  # seed 2: none feasible at first
    res = run_nsga2(Box(1.9), cfg)
    s0 = res.history[0]
    assert s0.n_feasible == 0 and s0.archive_size == 0
    assert s0.hypervolume == 0.0 and s0.ref_point is None and s0.hypervolume_normalised is None
    # with no feasible member the front is the least-violating members
    assert len(s0.front_index) >= 1 and not any(s0.front.feasible)
    first = next(s for s in res.history if s.archive_size > 0)
    assert first.generation > 0 and first.ref_point is not None and first.hypervolume > 0
    later = res.history[first.generation :]
    assert all(s.ref_point == first.ref_point for s in later)
    assert res.history[-1].n_feasible > 0


class WithNonFinite:
    """Schaffer's problem (F = (x^2, (x - 2)^2)) that returns inf or NaN for x > 3."""

    n_var, n_obj, n_constr = 1, 2, 0
    xl, xu = np.array([-5.0]), np.array([5.0])

    def evaluate(self, X: Array) -> tuple[Array, Array]:
        x = X[:, 0]
        F = np.column_stack([x**2, (x - 2) ** 2])
        F[x > 3, 0] = np.inf
        F[x > 4, 1] = np.nan
        return F, np.zeros((len(X), 0))


def test_non_finite_objectives_are_infeasible_and_round_trip() -> None:
    cfg = NSGA2Config(population=30, generations=4, seed=5)
    first = run_nsga2(WithNonFinite(), cfg.model_copy(update={"generations": 2}))
    st = first.state
    d = st.to_json()
    text = json.dumps(d, allow_nan=False)  # strict JSON: no Infinity/NaN literals
    assert '"inf"' in text
    back = _roundtrip(st)
    bad = ~np.all(np.isfinite(st.F), axis=1)
    s0, _ = start_nsga2(WithNonFinite(), cfg)
    assert (~np.all(np.isfinite(s0.F), axis=1)).any()  # the initial population has some
    assert np.all(np.isinf(st.cv[bad]))
    assert np.all(np.isfinite(st.archive.F))
    np.testing.assert_array_equal(back.F, st.F)  # NaN == NaN positions, inf kept
    np.testing.assert_array_equal(back.crowding, st.crowding)
    straight = run_nsga2(WithNonFinite(), cfg)
    resumed = run_nsga2(WithNonFinite(), cfg, state=back)
    np.testing.assert_array_equal(straight.state.X, resumed.state.X)


# --------------------------------------------------------------------------- log scaling


def test_log_space_round_trips_and_snaps_bounds() -> None:
    sp = VariableSpace.of([1e-3, -2.0, 0.5], [1e4, 3.0, 7.0], log=[True, False, True])
    np.testing.assert_array_equal(sp.zl, [-3.0, -2.0, np.log10(0.5)])
    np.testing.assert_array_equal(sp.to_real(sp.zl[None, :])[0], sp.xl)  # exact bounds
    np.testing.assert_array_equal(sp.to_real(sp.zu[None, :])[0], sp.xu)
    rng = np.random.default_rng(1)
    Z = sp.zl + (sp.zu - sp.zl) * rng.random((500, 3))
    X = sp.to_real(Z)
    lo, hi = sp.xl, sp.xu
    real = X
    assert bool(np.all(real >= lo)) and bool(np.all(real <= hi))
    np.testing.assert_array_equal(X[:, 1], Z[:, 1])  # linear: unchanged, bit for bit
    np.testing.assert_allclose(X[:, [0, 2]], 10.0 ** Z[:, [0, 2]], rtol=1e-15)
    np.testing.assert_allclose(sp.to_genes(X), Z, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(sp.to_genes(sp.xl[None, :])[0], sp.zl)


@pytest.mark.parametrize(
    ("xl", "xu", "msg"),
    [
        ([1.0, 0.0], [2.0, 1.0], "'r1' (index 1) needs positive bounds"),
        ([1.0, -1.0], [2.0, 1.0], "'r1' (index 1) needs positive bounds"),
        ([2.0, 1.0], [1.0, 2.0], "'q1' (index 0) has xl=2.0 > xu=1.0"),
        ([1.0, 1.0], [np.inf, 2.0], "'q1' (index 0) needs finite bounds"),
    ],
)
def test_bad_bounds_raise_naming_the_variable(xl: Any, xu: Any, msg: str) -> None:
    with pytest.raises(VariableBoundsError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        VariableSpace.of(xl, xu, log=[False, True], names=["q1", "r1"])


class LogProblem:
    """Weights over six decades: F = ((log10 x - 1)^2, (log10 x + 1)^2), front x in [0.1, 10]."""

    n_var, n_obj, n_constr = 1, 2, 0
    xl, xu = np.array([1e-3]), np.array([1e3])

    def __init__(self) -> None:
        self.seen: list[Array] = []

    def evaluate(self, X: Array) -> tuple[Array, Array]:
        self.seen.append(X.copy())
        t = np.log10(X[:, 0])
        return np.column_stack([(t - 1) ** 2, (t + 1) ** 2]), np.zeros((len(X), 0))


def test_log_scaled_run_searches_decades_and_resumes() -> None:
    p = LogProblem()
    cfg = NSGA2Config(population=100, generations=20, seed=3, log=(True,), var_names=("q1",))
    res = run_nsga2(p, cfg)
    x0 = p.seen[0][:, 0]
    # uniform in log10 over [-3, 3]: half the initial points below 1 (binomial sd 0.05);
    # uniform in x would put 0.1 % there
    assert 0.35 < np.mean(x0 < 1.0) < 0.65
    st = res.state
    np.testing.assert_allclose(st.X, 10.0**st.Z, rtol=1e-15)
    seen = np.concatenate(p.seen)
    assert seen.min() >= 1e-3 and seen.max() <= 1e3  # the problem sees real values in bounds
    assert np.isin(st.X[:, 0], seen[:, 0]).all()
    front = st.X[st.rank == 0, 0]
    assert front.min() >= 0.1 * (1 - 1e-9) - 1e-3 and front.max() <= 10.0 * 1.1
    assert front.min() < 0.2 and front.max() > 5.0  # spread over the two decades
    half = run_nsga2(LogProblem(), cfg.model_copy(update={"generations": 9}))
    resumed = run_nsga2(LogProblem(), cfg, state=_roundtrip(half.state))
    np.testing.assert_array_equal(resumed.state.X, st.X)
    with pytest.raises(StateError, match="log"):
        step_nsga2(half.state, LogProblem(), cfg.model_copy(update={"log": (False,)}))
    with pytest.raises(VariableBoundsError, match="'q1'"):
        start_nsga2(Box(), cfg.model_copy(update={"log": (True, True), "var_names": ("q1", "r1")}))


# --------------------------------------------------------------------------- JSON and errors


def test_floats_round_trip_exactly_through_json() -> None:
    vals = [0.1, -0.0, 5e-324, 1.7976931348623157e308, np.inf, -np.inf, np.nan, 1 / 3]
    back = decode_floats(json.loads(json.dumps(encode_floats(vals), allow_nan=False)))
    np.testing.assert_array_equal(back, vals)
    assert np.signbit(back[1])
    with pytest.raises(StateError, match="'Infinity'"):
        decode_floats(["Infinity"])


def test_summary_json_round_trip() -> None:
    res = run_nsga2(Box(1.0), NSGA2Config(population=16, generations=3, seed=8))
    for s in res.history:
        d = json.loads(json.dumps(s.to_json(), allow_nan=False))
        back = NSGA2GenerationSummary.from_json(d)
        assert back.to_json() == s.to_json()
        assert set(d) >= {"generation", "evaluations", "front", "hypervolume", "n_feasible"}
        assert d["front"]["feasible"] == [c == 0 for c in d["front"]["cv"]]
    assert res.history[-1].evaluations == res.state.evaluations


class WrongShape(Box):
    def evaluate(self, X: Array) -> tuple[Array, Array]:
        F, G = super().evaluate(X)
        return F[:, :1], G


def test_bad_problem_output_and_mismatched_state_raise() -> None:
    cfg = NSGA2Config(population=10, seed=0)
    with pytest.raises(ProblemOutputError, match=r"F of shape \(10, 1\), expected \(10, 2\)"):
        start_nsga2(WrongShape(), cfg)
    st, _ = start_nsga2(Box(), cfg)
    with pytest.raises(StateError, match="n_var, n_obj, n_constr"):
        step_nsga2(st, Pymoo(get_problem("zdt1")), cfg)
    with pytest.raises(VariableBoundsError, match="ref_point has 3 entries"):
        start_nsga2(Box(), cfg.model_copy(update={"ref_point": (1.0, 1.0, 1.0)}))
    with pytest.raises(StateError):
        NSGA2State.from_json({"version": 1})
    with pytest.raises(StateError, match="version"):
        NSGA2State.from_json({**st.to_json(), "version": 99})
