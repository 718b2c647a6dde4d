"""NSGA-II as a sequence of pure steps over a saveable state.

The algorithm is pymoo 0.6.2's ``NSGA2`` with its default operators, driven
step by step from :class:`~core.optimisation.nsga2.state.NSGA2State` instead of pymoo's
live objects:

- initial population uniform in the gene bounds (``FloatRandomSampling``),
  duplicates removed;
- mating: binary tournament (constraint violation first, then Pareto
  dominance, then crowding distance, ties at random: pymoo's
  ``binary_tournament`` with ``comp_by_dom_and_crowding``), SBX crossover
  (``eta=15, prob=0.9``), polynomial mutation (``eta=20``, per-variable
  probability ``min(0.5, 1/n_var)``), offspring that duplicate a member
  redrawn;
- survival: pymoo's ``RankAndCrowding`` on parents + offspring, with Deb's
  constraint domination (feasible members first by non-dominated sorting
  and crowding distance, then infeasible ones by total violation).

pymoo's operators take a ``random_state`` (a ``numpy.random.Generator``);
they all get the run's one PCG64 generator, seeded from the config, whose
state is saved after every generation. A run resumed from any saved state
(through JSON) therefore continues bit for bit, and a run of ``G``
generations equals pymoo's ``minimize(problem, NSGA2(pop_size=N),
("n_gen", G + 1), seed=seed)`` (generation 0 here is pymoo's ``n_gen`` 1).

Operators work on genes ``Z``; log-scaled variables have ``Z = log10(X)``
(see :class:`~core.optimisation.nsga2.space.VariableSpace`). The problem sees ``X``.

A point is feasible when every ``G <= 0``; its violation is
``sum(max(G, 0))`` (pymoo's). A point whose objectives are not all finite,
or whose constraints hold NaN, counts as infeasible with violation ``inf``.

Archive and hypervolume
-----------------------
Every feasible point with finite objectives ever evaluated is offered to the
archive, which keeps the non-dominated ones (:func:`update_archive`). Its
hypervolume (pymoo's ``HV``, computed by moocore) is reported per
generation. The reference point is ``config.ref_point`` when given;
otherwise it is fixed at the first generation whose archive is not empty
(generation 0 unless no initial point is feasible) as
``nadir + ref_margin * (nadir - ideal)`` of that archive (``ideal`` and
``nadir`` its per-objective minimum and maximum; where they coincide the
span is ``|nadir|``, or 1 when that is 0). Once fixed it never changes, so
the hypervolume can only grow: the archive of the next generation weakly
dominates every point of the previous one. Archive points outside the
reference box stay in the archive but add nothing to the hypervolume. While
the archive is empty the hypervolume is 0. The reference point is saved in
the state: a resumed run keeps it whatever ``config.ref_point`` says then.
The normalised hypervolume
divides by the volume of the box between the archive's ideal point when the
reference was fixed and the reference point (None where that box is empty).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from types import SimpleNamespace
from typing import Any

import numpy as np
import numpy.typing as npt
from pymoo.algorithms.moo.nsga2 import binary_tournament  # type: ignore[import-untyped]
from pymoo.core.duplicate import (  # type: ignore[import-untyped]
    DefaultDuplicateElimination,
    NoDuplicateElimination,
)
from pymoo.core.individual import Individual  # type: ignore[import-untyped]
from pymoo.core.initialization import Initialization  # type: ignore[import-untyped]
from pymoo.core.mating import Mating  # type: ignore[import-untyped]
from pymoo.core.population import Population  # type: ignore[import-untyped]
from pymoo.core.problem import Problem  # type: ignore[import-untyped]
from pymoo.operators.crossover.sbx import SBX  # type: ignore[import-untyped]
from pymoo.operators.mutation.pm import PM  # type: ignore[import-untyped]
from pymoo.operators.sampling.rnd import FloatRandomSampling  # type: ignore[import-untyped]
from pymoo.operators.selection.tournament import (  # type: ignore[import-untyped]
    TournamentSelection,
)
from pymoo.operators.survival.rank_and_crowding import (  # type: ignore[import-untyped]
    RankAndCrowding,
)

from core.optimisation.generations import drive
from core.optimisation.nsga2.config import MAX_GENERATIONS, MAX_POPULATION, MOProblem, NSGA2Config
from core.optimisation.nsga2.space import (
    NSGA2Error,
    ProblemOutputError,
    StateError,
    VariableBoundsError,
    VariableSpace,
    rng_from_state,
)
from core.optimisation.nsga2.state import (
    Archive,
    NSGA2State,
    hypervolume,
    reference_point,
    update_archive,
)
from core.optimisation.nsga2.summary import NSGA2GenerationSummary, PointSet

__all__ = [
    "MAX_GENERATIONS",
    "MAX_POPULATION",
    "Archive",
    "MOProblem",
    "NSGA2Config",
    "NSGA2Error",
    "NSGA2GenerationSummary",
    "NSGA2Result",
    "NSGA2State",
    "PointSet",
    "ProblemOutputError",
    "StateError",
    "VariableBoundsError",
    "VariableSpace",
    "hypervolume",
    "nsga2_finished",
    "reference_point",
    "run_nsga2",
    "space_for",
    "start_nsga2",
    "step_nsga2",
    "update_archive",
]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


# --------------------------------------------------------------------------- problem glue


def space_for(problem: MOProblem, config: NSGA2Config) -> VariableSpace:
    """The problem's variable space with the config's log flags and names, validated.

    Raises
    ------
    VariableBoundsError
        See :meth:`VariableSpace.of`; also when the bounds do not have ``n_var`` entries.
    """
    space = VariableSpace.of(problem.xl, problem.xu, log=config.log, names=config.var_names)
    if space.n_var != int(problem.n_var):
        raise VariableBoundsError(
            f"bounds have {space.n_var} entries, problem.n_var is {problem.n_var}"
        )
    return space


def _check_problem(problem: MOProblem, config: NSGA2Config) -> None:
    if int(problem.n_obj) < 1:
        raise ProblemOutputError(f"problem.n_obj must be >= 1, got {problem.n_obj}")
    if int(problem.n_constr) < 0:
        raise ProblemOutputError(f"problem.n_constr must be >= 0, got {problem.n_constr}")
    if config.ref_point is not None and len(config.ref_point) != int(problem.n_obj):
        raise VariableBoundsError(
            f"ref_point has {len(config.ref_point)} entries, problem.n_obj is {problem.n_obj}"
        )


def _pymoo_problem(space: VariableSpace, n_obj: int, n_constr: int) -> Any:
    """pymoo's view of the problem: gene bounds, and always >= 1 constraint.

    Declaring a constraint even when the problem has none makes pymoo's
    survival split feasible from infeasible members, so members with
    non-finite objectives (violation inf) never reach the crowding distance.
    With every member feasible the split changes nothing.
    """
    return Problem(
        n_var=space.n_var,
        n_obj=n_obj,
        n_ieq_constr=max(1, n_constr),
        xl=space.zl,
        xu=space.zu,
    )


def _evaluate(problem: MOProblem, X: Array) -> tuple[Array, Array, Array]:
    """F, G and the total violation of a batch; shapes checked."""
    n = X.shape[0]
    n_obj, n_constr = int(problem.n_obj), int(problem.n_constr)
    F_raw, G_raw = problem.evaluate(X)
    F = np.array(F_raw, dtype=float)
    G = np.zeros((n, 0)) if G_raw is None and n_constr == 0 else np.array(G_raw, dtype=float)
    if n_constr == 0 and G.size == 0:
        G = G.reshape(n, 0)
    if F.shape != (n, n_obj):
        raise ProblemOutputError(f"evaluate returned F of shape {F.shape}, expected {(n, n_obj)}")
    if G.shape != (n, n_constr):
        raise ProblemOutputError(
            f"evaluate returned G of shape {G.shape}, expected {(n, n_constr)}"
        )
    Gc = np.where(np.isnan(G), np.inf, G)
    cv = np.sum(np.maximum(0.0, Gc), axis=1) if n_constr else np.zeros(n)
    cv = np.where(np.all(np.isfinite(F), axis=1), cv, np.inf)
    return F, G, cv


def _population(
    Z: Array,
    F: Array,
    G: Array,
    cv: Array,
    rank: IntArray | None,
    crowding: Array | None,
    first: int = 0,
) -> Any:
    """A pymoo Population of copies of the members, tagged ``idx = first + row``.

    Offspring (``rank`` None) carry no rank or crowding, as in pymoo.
    """
    n = Z.shape[0]
    Zc, Fc = Z.copy(), F.copy()
    Gc = G.copy() if G.shape[1] else np.zeros((n, 1))
    CV = cv.reshape(n, 1).copy()
    if rank is None or crowding is None:
        inds = [Individual(X=Zc[i], F=Fc[i], G=Gc[i], CV=CV[i], idx=first + i) for i in range(n)]
    else:
        inds = [
            Individual(
                X=Zc[i],
                F=Fc[i],
                G=Gc[i],
                CV=CV[i],
                rank=int(rank[i]),
                crowding=crowding[i],
                idx=first + i,
            )
            for i in range(n)
        ]
    return Population.create(*inds)


def _mating(config: NSGA2Config) -> Any:
    dup = DefaultDuplicateElimination() if config.eliminate_duplicates else NoDuplicateElimination()
    return Mating(
        TournamentSelection(func_comp=binary_tournament),
        SBX(
            eta=config.crossover_eta, prob=config.crossover_prob, prob_var=config.crossover_prob_var
        ),
        PM(eta=config.mutation_eta, prob=config.mutation_prob, prob_var=config.mutation_prob_var),
        eliminate_duplicates=dup,
        n_max_iterations=100,
    )


def _ranks(merged: Any, idx: IntArray, cv: Array) -> tuple[IntArray, Array]:
    """Rank and crowding of the survivors ``idx`` of ``merged``.

    Feasible survivors: as pymoo's survival set them. Infeasible ones: after
    the last feasible front, one front per distinct violation (ascending);
    crowding NaN.
    """
    n = idx.size
    rank = np.zeros(n, dtype=np.int64)
    crowd = np.full(n, np.nan)
    feas = cv[idx] <= 0.0
    for j in np.flatnonzero(feas):
        ind = merged[int(idx[j])]
        rank[j] = int(ind.get("rank"))
        crowd[j] = float(ind.get("crowding"))
    inf_j = np.flatnonzero(~feas)
    if inf_j.size:
        base = int(rank[feas].max()) + 1 if bool(feas.any()) else 0
        _, levels = np.unique(cv[idx[inf_j]], return_inverse=True)
        rank[inf_j] = base + levels.reshape(-1)
    return rank, crowd


# --------------------------------------------------------------------------- hypervolume


def _hv_fields(
    archive: Archive, ref: Array | None, box: Array | None, config: NSGA2Config
) -> tuple[Array | None, Array | None, float]:
    if ref is None and config.ref_point is not None:
        ref = np.array(config.ref_point, dtype=float)
    if len(archive) and box is None:
        box = archive.F.min(axis=0)
        if ref is None:
            ref = reference_point(archive.F, config.ref_margin)
    hv = hypervolume(archive.F, ref) if ref is not None else 0.0
    return ref, box, hv


def _hv_normalised(hv: float, ref: Array | None, box: Array | None) -> float | None:
    if ref is None or box is None:
        return None
    vol = float(np.prod(ref - box))
    return hv / vol if vol > 0 and math.isfinite(vol) else None


# --------------------------------------------------------------------------- steps


def _summary(
    state: NSGA2State, n_offspring: int, added: IntArray, removed: IntArray
) -> NSGA2GenerationSummary:
    front = np.flatnonzero(state.rank == 0)
    a = state.archive
    pos = {int(e): i for i, e in enumerate(a.eval_id)}
    ai = np.array([pos[int(e)] for e in added], dtype=np.int64)
    ac = np.zeros(ai.size)  # archive members are feasible
    return NSGA2GenerationSummary(
        generation=state.generation,
        evaluations=state.evaluations,
        population_size=int(state.Z.shape[0]),
        n_offspring=n_offspring,
        n_feasible=int(np.sum(state.feasible)),
        front_index=front.tolist(),
        front=PointSet(
            eval_id=state.eval_id[front],
            born=state.born[front],
            X=state.X[front],
            F=state.F[front],
            G=state.G[front],
            cv=state.cv[front],
        ),
        archive_size=len(a),
        archive_added=PointSet(
            eval_id=a.eval_id[ai], born=a.born[ai], X=a.X[ai], F=a.F[ai], G=a.G[ai], cv=ac
        ),
        archive_removed=removed.tolist(),
        hypervolume=state.hypervolume,
        hypervolume_normalised=_hv_normalised(state.hypervolume, state.ref_point, state.box_lower),
        ref_point=None if state.ref_point is None else state.ref_point.tolist(),
    )


def _offer(
    archive: Archive,
    Z: Array,
    X: Array,
    F: Array,
    G: Array,
    cv: Array,
    eval_id: IntArray,
    generation: int,
) -> tuple[Archive, IntArray, IntArray]:
    ok = cv <= 0.0
    cand = Archive(
        Z=Z[ok],
        X=X[ok],
        F=F[ok],
        G=G[ok],
        eval_id=eval_id[ok],
        born=np.full(int(ok.sum()), generation, dtype=np.int64),
    )
    return update_archive(archive, cand)


def start_nsga2(
    problem: MOProblem, config: NSGA2Config
) -> tuple[NSGA2State, NSGA2GenerationSummary]:
    """Generation 0: a uniform random population (in gene space), evaluated and ranked.

    Parameters
    ----------
    problem : MOProblem
    config : NSGA2Config

    Returns
    -------
    state : NSGA2State
    summary : NSGA2GenerationSummary

    Raises
    ------
    VariableBoundsError
        Bounds not admissible (see :meth:`VariableSpace.of`) or ``ref_point``
        of the wrong length.
    ProblemOutputError
        ``evaluate`` returned arrays of the wrong shape.

    Examples
    --------
    >>> class Sch:  # Schaffer's problem: F = (x^2, (x-2)^2), front x in [0, 2]
    ...     n_var, n_obj, n_constr = 1, 2, 0
    ...     xl, xu = np.array([-5.0]), np.array([5.0])
    ...     def evaluate(self, X):
    ...         return np.column_stack([X[:, 0] ** 2, (X[:, 0] - 2) ** 2]), np.zeros((len(X), 0))
    >>> s, summ = start_nsga2(Sch(), NSGA2Config(population=20, seed=1))
    >>> s.generation, s.evaluations, summ.archive_size == len(summ.front_index)
    (0, 20, True)
    """
    _check_problem(problem, config)
    space = space_for(problem, config)
    n_obj, n_constr = int(problem.n_obj), int(problem.n_constr)
    pp = _pymoo_problem(space, n_obj, n_constr)
    rng = np.random.default_rng(config.seed)
    dup = DefaultDuplicateElimination() if config.eliminate_duplicates else NoDuplicateElimination()
    init = Initialization(FloatRandomSampling(), eliminate_duplicates=dup)
    pop0 = init.do(pp, config.population, random_state=rng)
    Z = np.array(pop0.get("X"), dtype=float)
    X = space.to_real(Z)
    F, G, cv = _evaluate(problem, X)
    n = Z.shape[0]
    eval_id = np.arange(n, dtype=np.int64)
    pop = _population(Z, F, G, cv, np.zeros(n, dtype=np.int64), np.full(n, np.nan))
    surv = RankAndCrowding().do(pp, pop, n_survive=n, random_state=rng)
    idx = np.array(surv.get("idx"), dtype=np.int64)
    rank, crowd = _ranks(pop, idx, cv)
    archive, added, removed = _offer(
        Archive.empty(space.n_var, n_obj, n_constr), Z, X, F, G, cv, eval_id, 0
    )
    ref, box, hv = _hv_fields(archive, None, None, config)
    state = NSGA2State(
        generation=0,
        evaluations=n,
        Z=Z[idx],
        X=X[idx],
        F=F[idx],
        G=G[idx],
        cv=cv[idx],
        rank=rank,
        crowding=crowd,
        eval_id=eval_id[idx],
        born=np.zeros(n, dtype=np.int64),
        archive=archive,
        ref_point=ref,
        box_lower=box,
        hv_history=[hv],
        rng_state=dict(rng.bit_generator.state),
        last_offspring=n,
        log=tuple(bool(b) for b in space.log),
    )
    return state, _summary(state, n, added, removed)


def _check_state(state: NSGA2State, problem: MOProblem, space: VariableSpace) -> None:
    want = (space.n_var, int(problem.n_obj), int(problem.n_constr))
    have = (state.n_var, state.n_obj, state.n_constr)
    if want != have:
        raise StateError(f"state has (n_var, n_obj, n_constr) = {have}, the problem {want}")
    if state.log != tuple(bool(b) for b in space.log):
        raise StateError(f"state was run with log={state.log}, the config has {tuple(space.log)}")


def step_nsga2(
    state: NSGA2State, problem: MOProblem, config: NSGA2Config
) -> tuple[NSGA2State, NSGA2GenerationSummary]:
    """One generation: mating, one batch evaluation, survival, archive (pure).

    ``state`` is not modified. The offspring are evaluated in one call of
    ``problem.evaluate``.

    Raises
    ------
    StateError
        The state does not fit the problem or the config's log flags.
    ProblemOutputError
        ``evaluate`` returned arrays of the wrong shape.

    Examples
    --------
    >>> class Sch:
    ...     n_var, n_obj, n_constr = 1, 2, 0
    ...     xl, xu = np.array([-5.0]), np.array([5.0])
    ...     def evaluate(self, X):
    ...         return np.column_stack([X[:, 0] ** 2, (X[:, 0] - 2) ** 2]), np.zeros((len(X), 0))
    >>> cfg = NSGA2Config(population=20, seed=1)
    >>> s0, _ = start_nsga2(Sch(), cfg)
    >>> s1, summ = step_nsga2(s0, Sch(), cfg)
    >>> summ.generation, summ.evaluations, summ.hypervolume >= s0.hypervolume
    (1, 40, True)
    """
    space = space_for(problem, config)
    _check_state(state, problem, space)
    n_obj, n_constr = state.n_obj, state.n_constr
    pp = _pymoo_problem(space, n_obj, n_constr)
    rng = rng_from_state(state.rng_state)
    N = state.Z.shape[0]  # below config.population only if the initial sampling had duplicates
    pop = _population(state.Z, state.F, state.G, state.cv, state.rank, state.crowding)
    algo = SimpleNamespace(tournament_type="comp_by_dom_and_crowding", random_state=rng)
    off = _mating(config).do(pp, pop, config.population, algorithm=algo, random_state=rng)
    n_off = len(off)
    gen = state.generation + 1
    if n_off == 0:  # mating could not produce one new member: keep the population
        nxt = replace(
            state,
            generation=gen,
            hv_history=[*state.hv_history, state.hypervolume],
            rng_state=dict(rng.bit_generator.state),
            last_offspring=0,
            extras={},
        )
        empty = np.zeros(0, dtype=np.int64)
        return nxt, _summary(nxt, 0, empty, empty)
    Zo = np.array(off.get("X"), dtype=float)
    Xo = space.to_real(Zo)
    Fo, Go, cvo = _evaluate(problem, Xo)
    ido = state.evaluations + np.arange(n_off, dtype=np.int64)
    Z = np.concatenate([state.Z, Zo])
    X = np.concatenate([state.X, Xo])
    F = np.concatenate([state.F, Fo])
    G = np.concatenate([state.G, Go])
    cv = np.concatenate([state.cv, cvo])
    eval_id = np.concatenate([state.eval_id, ido])
    born = np.concatenate([state.born, np.full(n_off, gen, dtype=np.int64)])
    merged = Population.merge(pop, _population(Zo, Fo, Go, cvo, None, None, first=N))
    surv = RankAndCrowding().do(pp, merged, n_survive=config.population, random_state=rng)
    idx = np.array(surv.get("idx"), dtype=np.int64)
    rank, crowd = _ranks(merged, idx, cv)
    archive, added, removed = _offer(state.archive, Zo, Xo, Fo, Go, cvo, ido, gen)
    ref, box, hv = _hv_fields(archive, state.ref_point, state.box_lower, config)
    nxt = NSGA2State(
        generation=gen,
        evaluations=state.evaluations + n_off,
        Z=Z[idx],
        X=X[idx],
        F=F[idx],
        G=G[idx],
        cv=cv[idx],
        rank=rank,
        crowding=crowd,
        eval_id=eval_id[idx],
        born=born[idx],
        archive=archive,
        ref_point=ref,
        box_lower=box,
        hv_history=[*state.hv_history, hv],
        rng_state=dict(rng.bit_generator.state),
        last_offspring=n_off,
        log=state.log,
    )
    return nxt, _summary(nxt, n_off, added, removed)


def nsga2_finished(state: NSGA2State, config: NSGA2Config) -> str | None:
    """Why the run stops after ``state`` ("generations", "no_offspring"), or None."""
    if state.generation >= config.generations:
        return "generations"
    if state.last_offspring == 0:
        return "no_offspring"
    return None


@dataclass
class NSGA2Result:
    """A finished run: final state, the summaries of this call, why it stopped."""

    state: NSGA2State
    history: list[NSGA2GenerationSummary]
    stop_reason: str
    seconds: float


def run_nsga2(
    problem: MOProblem,
    config: NSGA2Config,
    *,
    on_generation: Callable[[NSGA2GenerationSummary], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    state: NSGA2State | None = None,
) -> NSGA2Result:
    """Run (or resume from ``state``) until a stop criterion holds.

    Parameters
    ----------
    problem : MOProblem
    config : NSGA2Config
    on_generation : callable, optional
        Called with each summary as it completes (progress, streaming).
    should_stop : callable, optional
        Checked between generations: cancellation ("cancelled").
    state : NSGA2State, optional
        Resume from this state instead of starting at generation 0.

    Returns
    -------
    NSGA2Result
        ``stop_reason`` is one of "generations", "no_offspring", "cancelled",
        "time_limit".

    Examples
    --------
    >>> class Sch:
    ...     n_var, n_obj, n_constr = 1, 2, 0
    ...     xl, xu = np.array([-5.0]), np.array([5.0])
    ...     def evaluate(self, X):
    ...         return np.column_stack([X[:, 0] ** 2, (X[:, 0] - 2) ** 2]), np.zeros((len(X), 0))
    >>> res = run_nsga2(Sch(), NSGA2Config(population=20, generations=5, seed=1))
    >>> res.stop_reason, len(res.history), res.state.evaluations
    ('generations', 6, 120)
    """
    r = drive(
        lambda: start_nsga2(problem, config),
        lambda s: step_nsga2(s, problem, config),
        lambda s: nsga2_finished(s, config),
        state=state,
        on_generation=on_generation,
        should_stop=should_stop,
        time_limit_s=config.time_limit_s,
    )
    return NSGA2Result(
        state=r.state, history=r.history, stop_reason=r.stop_reason, seconds=r.seconds
    )
