"""The GA-LQR search as a sequence of pure steps over a saveable state.

Operators (paper Table 1, "GA-LQR Methodology"), one fixed partition of
each new population:

- elitist selection: the best ``n_elite`` chromosomes are carried over
  with their fitness (so the best fitness never rises);
- crossover: each child takes genes 1..split (default 1-3) from one elite
  and the rest (4-5) from another, the two drawn uniformly without
  replacement from the elites (the paper recombines "the best
  representatives"; the draw is our documented choice);
- mutation: copies of members drawn uniformly from the whole population,
  each with exactly one gene (drawn like MATLAB's ``randi(5)``) redrawn
  uniformly within its bounds.

The initial population (generation 0) is uniform within the bounds. One
``numpy.random.Generator`` (PCG64) per run, seeded from the config; its
state is part of :class:`GAState`, so a run resumed from any saved state
continues bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import (
    FORCE_CONSTRAINT,
    GAFitness,
    constraint_info,
    evaluate_genes,
    ga_problem,
)
from core.optimisation.generations import drive
from core.simulation.evaluation import EvalPath, finite_or_none

__all__ = [
    "GAGenerationSummary",
    "GAResult",
    "GAState",
    "GenesEvaluator",
    "Offspring",
    "ga_finished",
    "next_population",
    "run_ga",
    "start_ga",
    "step_ga",
]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class GAGenerationSummary:
    """What one generation produced; JSON-serialisable through :meth:`to_json`."""

    generation: int
    best_fitness: float
    mean_fitness: float
    worst_fitness: float
    best_genes: list[float]
    best_gain: list[float]
    best_poles: list[list[float]]
    constraints: list[dict[str, Any]]
    best_metrics: dict[str, float | None]
    n_failed: int
    evaluations: int

    def to_json(self) -> dict[str, Any]:
        """A plain dict (floats, lists, None)."""
        return {
            "generation": self.generation,
            "best_fitness": self.best_fitness,
            "mean_fitness": self.mean_fitness,
            "worst_fitness": self.worst_fitness,
            "best_genes": self.best_genes,
            "best_gain": self.best_gain,
            "best_poles": self.best_poles,
            "constraints": self.constraints,
            "best_metrics": self.best_metrics,
            "n_failed": self.n_failed,
            "evaluations": self.evaluations,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> GAGenerationSummary:
        """Inverse of :meth:`to_json`."""
        return cls(**d)


@dataclass
class GAState:
    """The whole state of a run after a generation.

    Attributes
    ----------
    generation : int
        Index of the population held (0 = initial).
    population : ndarray, shape (N, 5)
    fitness : ndarray, shape (N,)
    rng_state : dict
        ``Generator.bit_generator.state`` (PCG64); :meth:`to_json` writes its
        128-bit integers as decimal strings.
    evaluations : int
        Fitness evaluations so far.
    best_so_far : float
        For the stall criterion.
    stall : int
        Generations without a relative gain of ``stall_tolerance``.
    """

    generation: int
    population: Array
    fitness: Array
    rng_state: dict[str, Any]
    evaluations: int
    best_so_far: float
    stall: int = 0
    extras: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types; floats round-trip exactly through ``json``."""
        return {
            "generation": self.generation,
            "population": self.population.tolist(),
            "fitness": self.fitness.tolist(),
            "rng_state": _rng_to_json(self.rng_state),
            "evaluations": self.evaluations,
            "best_so_far": self.best_so_far,
            "stall": self.stall,
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> GAState:
        """Inverse of :meth:`to_json`."""
        return cls(
            generation=int(d["generation"]),
            population=np.array(d["population"], dtype=float),
            fitness=np.array(d["fitness"], dtype=float),
            rng_state=_rng_from_json(d["rng_state"]),
            evaluations=int(d["evaluations"]),
            best_so_far=float(d["best_so_far"]),
            stall=int(d["stall"]),
        )


def _rng_to_json(state: dict[str, Any]) -> dict[str, Any]:
    """PCG64's 128-bit integers as decimal strings: exact in any JSON reader."""
    inner = state["state"]
    return {
        **state,
        "state": {"state": str(inner["state"]), "inc": str(inner["inc"])},
    }


def _rng_from_json(state: dict[str, Any]) -> dict[str, Any]:
    inner = state["state"]
    return {**state, "state": {"state": int(inner["state"]), "inc": int(inner["inc"])}}


def _rng(state: dict[str, Any]) -> np.random.Generator:
    bg = np.random.PCG64()
    bg.state = cast("Any", state)
    return np.random.Generator(bg)


def _summary(
    config: GAConfig,
    gen: int,
    pop: Array,
    fit: Array,
    ev_best: GAFitness,
    evaluations: int,
    F_evaluated: Array | None = None,
) -> GAGenerationSummary:
    cons = config.effective_constraints
    F = ev_best.F[0]
    # the best each constraint reached over the candidates evaluated in this generation
    with np.errstate(all="ignore"):
        F_min = (
            F
            if F_evaluated is None or not F_evaluated.size
            else np.nanmin(np.vstack([F_evaluated, F[None]]), axis=0)
        )
    pens = [*cons.penalties, cons.force_penalty]
    constraints: list[dict[str, Any]] = []
    for i, info in enumerate(constraint_info(ga_problem(config))):
        f = F[i]
        c = {
            **info,
            "value": finite_or_none(f),
            "holds": bool(np.isfinite(f) and f <= 0),
            "penalty": float(pens[i] * max(0.0, f)) if np.isfinite(f) else None,
        }
        # the measured quantity next to F: F + limit (F5 is relative: (F + 1) x limit)
        lim = float(info["limit"])
        scale = (c["value"] + 1.0) * lim if info["name"] == FORCE_CONSTRAINT else None
        c["measured"] = None if c["value"] is None else (scale if scale is not None else f + lim)
        fm = F_min[i]
        reach = (fm + 1.0) * lim if info["name"] == FORCE_CONSTRAINT else fm + lim
        c["best_reached"] = finite_or_none(reach)
        if np.isfinite(fm) and fm > 0:
            c["note"] = (
                f"no candidate of this generation meets it: the best reached {reach:.4g} "
                f"{info['unit']} against the limit {lim:.4g}"
            )
        constraints.append(c)
    b = int(np.argmin(fit))
    poles = ev_best.poles[0]
    poles = poles[np.lexsort((poles.imag, -poles.real))]
    return GAGenerationSummary(
        generation=gen,
        best_fitness=float(fit[b]),
        mean_fitness=float(np.mean(fit)),
        worst_fitness=float(np.max(fit)),
        best_genes=[float(x) for x in pop[b]],
        best_gain=[float(x) for x in ev_best.K[0, 0]],
        best_poles=[[float(p.real), float(p.imag)] for p in poles],
        constraints=constraints,
        best_metrics={k: finite_or_none(v[0]) for k, v in ev_best.metrics.items()},
        n_failed=int(np.sum(fit >= cons.failure_fitness)),
        evaluations=evaluations,
    )


#: Evaluates a population's chromosomes (N, 5): :func:`core.optimisation.ga.fitness.evaluate_genes`
#: on the run's problem by default; a service may evaluate chunks on several
#: workers and join them (:mod:`core.optimisation.chunking`), to the same bits.
GenesEvaluator = Callable[[Array], GAFitness]


def _evaluator(config: GAConfig, path: EvalPath, evaluate: GenesEvaluator | None) -> GenesEvaluator:
    if evaluate is not None:
        return evaluate
    p = ga_problem(config)
    return lambda genes: evaluate_genes(p, genes, path=path)


def start_ga(
    config: GAConfig, *, path: EvalPath = "fused", evaluate: GenesEvaluator | None = None
) -> tuple[GAState, GAGenerationSummary]:
    """Generation 0: a uniform random population, evaluated.

    ``path``: the kernel's evaluation path (:func:`core.optimisation.ga.fitness.evaluate_genes`).
    ``evaluate``: what evaluates the population (default: in this process,
    in one batch).

    Examples
    --------
    >>> s, summ = start_ga(GAConfig(population=10, seed=1))
    >>> s.generation, len(s.population), summ.evaluations
    (0, 10, 10)
    """
    p = ga_problem(config)
    rng = np.random.default_rng(config.seed)
    pop = rng.uniform(p.lo, p.hi, size=(config.population, p.lo.size))
    ev = _evaluator(config, path, evaluate)(pop)
    fit = ev.fitness
    state = GAState(
        generation=0,
        population=pop,
        fitness=fit,
        rng_state=dict(rng.bit_generator.state),
        evaluations=config.population,
        best_so_far=float(np.min(fit)),
    )
    best = ev.take(int(np.argmin(fit)))
    state.extras["best_eval"] = best
    return state, _summary(config, 0, pop, fit, best, state.evaluations, ev.F)


@dataclass(frozen=True)
class Offspring:
    """A new population and where each member came from.

    Attributes
    ----------
    population : ndarray, shape (N, g)
        Elites, then crossover children, then mutants.
    elite_fitness : ndarray
        Fitness of the elites (carried over, not recomputed).
    parents : ndarray of int, shape (n_children, 2)
        Indices into the elites of each child's two parents.
    mutant_source : ndarray of int
        Index into the old population of each mutant's original.
    mutant_gene : ndarray of int
        The gene each mutant had redrawn.
    """

    population: Array
    elite_fitness: Array
    parents: npt.NDArray[np.int64]
    mutant_source: npt.NDArray[np.int64]
    mutant_gene: npt.NDArray[np.int64]

    @property
    def n_elite(self) -> int:
        """Number of elites at the head of the population."""
        return int(self.elite_fitness.size)


def next_population(
    config: GAConfig, pop: Array, fit: Array, rng: np.random.Generator
) -> Offspring:
    """Elites, crossover children and one-gene mutants of one generation."""
    p = ga_problem(config)
    order = np.argsort(fit, kind="stable")
    ne, nc, nm = config.n_elite, config.n_children, config.n_mutants
    elites = pop[order[:ne]]
    g = pop.shape[1]
    split = config.crossover_split
    children = np.empty((nc, g))
    i1 = rng.integers(0, ne, size=nc)
    i2 = rng.integers(0, max(ne - 1, 1), size=nc)
    i2 = i2 + (i2 >= i1)  # two distinct elites: the second draw skips the first
    children[:, :split] = elites[i1, :split]
    children[:, split:] = elites[i2, split:]
    src = rng.integers(0, pop.shape[0], size=nm)
    genes = rng.integers(0, g, size=nm)
    mutants = pop[src].copy()
    mutants[np.arange(nm), genes] = rng.uniform(p.lo[genes], p.hi[genes])
    return Offspring(
        population=np.concatenate([elites, children, mutants]),
        elite_fitness=fit[order[:ne]],
        parents=np.stack([i1, i2], axis=1),
        mutant_source=src,
        mutant_gene=genes,
    )


def step_ga(
    state: GAState,
    config: GAConfig,
    *,
    path: EvalPath = "fused",
    evaluate: GenesEvaluator | None = None,
) -> tuple[GAState, GAGenerationSummary]:
    """One generation: ``state`` -> next state and its summary (pure).

    ``path`` and ``evaluate`` as for :func:`start_ga`.

    Examples
    --------
    >>> cfg = GAConfig(population=10, seed=1)
    >>> s0, _ = start_ga(cfg)
    >>> s1, summ = step_ga(s0, cfg)
    >>> summ.generation, bool(summ.best_fitness <= s0.fitness.min())
    (1, True)
    """
    rng = _rng(state.rng_state)
    off = next_population(config, state.population, state.fitness, rng)
    new, ne = off.population, off.n_elite
    ev = _evaluator(config, path, evaluate)(new[ne:])
    fit = np.concatenate([off.elite_fitness, ev.fitness])
    best = float(np.min(fit))
    gain = state.best_so_far - best
    improved = gain > config.stall_tolerance * max(abs(state.best_so_far), 1e-300)
    nxt = GAState(
        generation=state.generation + 1,
        population=new,
        fitness=fit,
        rng_state=dict(rng.bit_generator.state),
        evaluations=state.evaluations + new.shape[0] - ne,
        best_so_far=min(best, state.best_so_far),
        stall=0 if improved else state.stall + 1,
    )
    b = int(np.argmin(fit))
    if b >= ne:
        best_ev = ev.take(b - ne)
    elif isinstance(state.extras.get("best_eval"), GAFitness):
        best_ev = state.extras["best_eval"]  # the best is an elite: unchanged
    else:  # resumed from a saved state: recompute once
        best_ev = evaluate_genes(ga_problem(config), new[b : b + 1], path=path)
    nxt.extras["best_eval"] = best_ev
    return nxt, _summary(config, nxt.generation, new, fit, best_ev, nxt.evaluations, ev.F)


def ga_finished(state: GAState, config: GAConfig) -> str | None:
    """Why the run stops after ``state`` ("generations", "stall"), or None."""
    if state.generation >= config.generations:
        return "generations"
    if config.stall_generations is not None and state.stall >= config.stall_generations:
        return "stall"
    return None


@dataclass
class GAResult:
    """A finished run: final state, every generation's summary, why it stopped."""

    state: GAState
    history: list[GAGenerationSummary]
    stop_reason: str
    seconds: float

    @property
    def best(self) -> GAGenerationSummary:
        """The last summary (its best is the best of the run, by elitism)."""
        return self.history[-1]


def run_ga(
    config: GAConfig,
    *,
    on_generation: Callable[[GAGenerationSummary], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    state: GAState | None = None,
    path: EvalPath = "fused",
) -> GAResult:
    """Run (or resume from ``state``) until a stop criterion holds.

    Parameters
    ----------
    config : GAConfig
    on_generation : callable, optional
        Called with each summary as it completes (progress, streaming).
    should_stop : callable, optional
        Checked between generations: cancellation.
    state : GAState, optional
        Resume from this state instead of starting at generation 0.
    path : {"fused", "trajectory"}
        The kernel's evaluation path; the results agree within 1e-9.
    """
    r = drive(
        lambda: start_ga(config, path=path),
        lambda s: step_ga(s, config, path=path),
        lambda s: ga_finished(s, config),
        state=state,
        on_generation=on_generation,
        should_stop=should_stop,
        time_limit_s=config.time_limit_s,
    )
    return GAResult(state=r.state, history=r.history, stop_reason=r.stop_reason, seconds=r.seconds)
