"""A multi-objective suspension design run: pure NSGA-II steps with what each design is.

The search is :mod:`core.optimisation.nsga2.algorithm` on
:class:`core.optimisation.pareto.problem.SuspensionProblem`.
:class:`ParetoState` wraps the engine's state with, for every member of the
population, the gain its genes gave and the kernel's metrics (as evaluated:
nothing is recomputed), and the feasibility verdicts of the members shown so
far; it serialises to JSON and resumes bit for bit.

Every generation's summary (:func:`summary_of`) publishes

- ``front``: the population's non-dominated feasible members (pymoo's
  ``opt``: what ``minimize(...).F`` returns), sorted by the first objective,
  each with its genes, gain, objectives, metrics, constraints and
  feasibility verdict ``{"ok", "issues"}``; ``index`` is its place in this
  list (a design's provenance is job, generation, index);
- ``infeasible``: the members that violate a constraint, with their
  objectives where finite (drawn greyed);
- ``hypervolume``: of the archive of every feasible non-dominated design found
  so far (never decreases; the engine's), ``front_hypervolume`` of ``front``,
  both against the same fixed reference point.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from core.optimisation.generations import drive
from core.optimisation.nsga2 import algorithm as nsga2
from core.optimisation.nsga2.space import StateError, decode_floats, encode_floats
from core.optimisation.nsga2.state import NSGA2State, hypervolume
from core.optimisation.pareto.config import ParetoConfig
from core.optimisation.pareto.problem import (
    Batch,
    SuspensionProblem,
    feasibility_of,
    objective_info,
    pareto_design_json,
    pareto_problem,
)

__all__ = [
    "BatchEvaluator",
    "ParetoResult",
    "ParetoState",
    "pareto_finished",
    "run_pareto",
    "start_pareto",
    "step_pareto",
    "summary_of",
]

Array = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass
class ParetoState:
    """The engine's state and what each member of its population is.

    Attributes
    ----------
    nsga2 : NSGA2State
    K : ndarray, shape (N, n)
        Each member's gain (row-aligned with ``nsga2``).
    metrics : ndarray, shape (N, M)
        Each member's metrics on the scenario (columns ``problem.metric_keys``).
    feasibility : dict of int to dict
        Verdicts of the members assessed so far (by ``eval_id``), pruned to the population.
    """

    nsga2: NSGA2State
    K: Array
    metrics: Array
    feasibility: dict[int, dict[str, Any]] = field(default_factory=dict)

    @property
    def generation(self) -> int:
        """The generation this state is after."""
        return self.nsga2.generation

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types; every float round-trips exactly."""
        return {
            "nsga2": self.nsga2.to_json(),
            "K": encode_floats(self.K),
            "metrics": encode_floats(self.metrics),
            "feasibility": [[int(k), v] for k, v in self.feasibility.items()],
        }

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> ParetoState:
        """Inverse of :meth:`to_json`.

        Raises
        ------
        StateError
            Not a state of this kind, or rows that do not match the population.
        """
        try:
            s = NSGA2State.from_json(d["nsga2"])
            N = s.Z.shape[0]
            K = decode_floats(d["K"])
            metrics = decode_floats(d["metrics"])
            K = K.reshape(N, -1) if N else K.reshape(0, 0)
            metrics = metrics.reshape(N, -1) if N else metrics.reshape(0, 0)
            feas = {int(k): dict(v) for k, v in d["feasibility"]}
        except StateError:
            raise
        except (KeyError, TypeError, ValueError) as exc:
            raise StateError(f"not a Pareto state: {type(exc).__name__}: {exc}") from exc
        return cls(nsga2=s, K=K, metrics=metrics, feasibility=feas)


#: Evaluates a batch of weightings (N, 5) on the run's problem:
#: :meth:`core.optimisation.pareto.problem.SuspensionProblem.evaluate_batch` by default; a service
#: may evaluate chunks on several workers and join them (:mod:`core.optimisation.chunking`).
BatchEvaluator = Callable[[Array], Batch]


class _Recording:
    """The problem, remembering the last batch it evaluated (gains and metrics)."""

    def __init__(self, problem: SuspensionProblem, evaluate: BatchEvaluator | None = None) -> None:
        self.problem = problem
        self._evaluate = problem.evaluate_batch if evaluate is None else evaluate
        self.batch: Batch | None = None
        self.n_var, self.n_obj, self.n_constr = problem.n_var, problem.n_obj, problem.n_constr
        self.xl, self.xu = problem.xl, problem.xu

    def evaluate(self, X: Array) -> tuple[Array, Array]:
        self.batch = self._evaluate(X)
        return self.batch.F, self.batch.G


def _rows(eval_id: IntArray, known: dict[int, tuple[Array, Array]]) -> tuple[Array, Array]:
    K = np.stack([known[int(e)][0] for e in eval_id])
    M = np.stack([known[int(e)][1] for e in eval_id])
    return K, M


def _known(ids: IntArray, K: Array, M: Array) -> dict[int, tuple[Array, Array]]:
    return {int(e): (K[i], M[i]) for i, e in enumerate(ids)}


def _front_rows(s: NSGA2State) -> IntArray:
    rows = np.flatnonzero((s.rank == 0) & (s.cv <= 0.0))
    order = np.lexsort((s.eval_id[rows], s.F[rows, 0]))
    return rows[order]


def _assessed(problem: SuspensionProblem, state: ParetoState) -> ParetoState:
    """The state with a verdict for every member of the front (new ones in one batch)."""
    s = state.nsga2
    rows = _front_rows(s)
    todo = [int(r) for r in rows if int(s.eval_id[r]) not in state.feasibility]
    members = {int(e) for e in s.eval_id}
    feas = {k: v for k, v in state.feasibility.items() if k in members}
    if todo:
        verdicts = feasibility_of(problem, state.K[todo], state.metrics[todo])
        for r, v in zip(todo, verdicts, strict=True):
            feas[int(s.eval_id[r])] = v
    return replace(state, feasibility=feas)


def summary_of(problem: SuspensionProblem, state: ParetoState, n_offspring: int) -> dict[str, Any]:
    """The generation's summary (see the module docstring); ``state`` must be assessed."""
    s = state.nsga2
    rows = _front_rows(s)
    front = []
    for i, r in enumerate(rows):
        verdict = state.feasibility[int(s.eval_id[r])]
        d = pareto_design_json(problem, state.K[r], s.F[r], s.G[r], state.metrics[r], verdict)
        front.append(
            {
                "index": i,
                "eval_id": int(s.eval_id[r]),
                "born": int(s.born[r]),
                "genes": [float(x) for x in s.X[r]],
                **d,
            }
        )
    infeasible = []
    names = problem.constraint_names
    for r in np.flatnonzero(s.cv > 0.0):
        F = s.F[r]
        G = s.G[r]
        infeasible.append(
            {
                "eval_id": int(s.eval_id[r]),
                "objectives": [float(f) for f in F] if bool(np.all(np.isfinite(F))) else None,
                "violation": float(s.cv[r]) if math.isfinite(s.cv[r]) else None,
                "violated": [n for n, g in zip(names, G, strict=True) if not g <= 0.0],
            }
        )
    ref = s.ref_point
    front_hv = 0.0
    if ref is not None and rows.size:
        front_hv = hypervolume(s.F[rows], ref)
    box = s.box_lower
    hv_norm = None
    if ref is not None and box is not None:
        vol = float(np.prod(ref - box))
        hv_norm = s.hypervolume / vol if vol > 0 and math.isfinite(vol) else None
    return {
        "generation": s.generation,
        "evaluations": s.evaluations,
        "population_size": int(s.Z.shape[0]),
        "n_offspring": n_offspring,
        "n_feasible": int(np.sum(s.feasible)),
        "objectives": objective_info(problem.config),
        "constraint_names": list(names),
        "front": front,
        "infeasible": infeasible,
        "hypervolume": s.hypervolume,
        "hypervolume_normalised": hv_norm,
        "front_hypervolume": front_hv,
        "ref_point": None if ref is None else [float(x) for x in ref],
        "archive_size": len(s.archive),
    }


def start_pareto(
    config: ParetoConfig, *, evaluate: BatchEvaluator | None = None
) -> tuple[ParetoState, dict[str, Any]]:
    """Generation 0: the initial population evaluated, ranked and summarised.

    ``evaluate``: what evaluates the population (default: in this process, in
    one batch).

    Examples
    --------
    >>> cfg = ParetoConfig(population=8, generations=1, seed=1)
    >>> s, summ = start_pareto(cfg)
    >>> summ["generation"], summ["evaluations"], len(summ["front"]) >= 1
    (0, 8, True)
    """
    problem = pareto_problem(config)
    rec = _Recording(problem, evaluate)
    s, _ = nsga2.start_nsga2(rec, config.engine_config())
    assert rec.batch is not None
    b = rec.batch
    K, M = _rows(s.eval_id, _known(np.arange(b.K.shape[0], dtype=np.int64), b.K, b.metrics))
    state = _assessed(problem, ParetoState(nsga2=s, K=K, metrics=M))
    return state, summary_of(problem, state, int(b.K.shape[0]))


def step_pareto(
    state: ParetoState, config: ParetoConfig, *, evaluate: BatchEvaluator | None = None
) -> tuple[ParetoState, dict[str, Any]]:
    """One generation (pure: ``state`` is not modified); ``evaluate`` as for :func:`start_pareto`.

    Raises
    ------
    StateError
        The state does not fit the configuration.
    """
    problem = pareto_problem(config)
    if state.K.shape[1:] != (problem.model.n_states,) and state.K.size:
        raise StateError(
            f"state gains have {state.K.shape[1]} entries, the {config.vehicle} "
            f"{problem.model.n_states} states"
        )
    rec = _Recording(problem, evaluate)
    prev = state.nsga2
    s, summ = nsga2.step_nsga2(prev, rec, config.engine_config())
    known = _known(prev.eval_id, state.K, state.metrics)
    if rec.batch is not None:
        b = rec.batch
        ids = prev.evaluations + np.arange(b.K.shape[0], dtype=np.int64)
        known.update(_known(ids, b.K, b.metrics))
    K, M = _rows(s.eval_id, known)
    nxt = _assessed(problem, ParetoState(nsga2=s, K=K, metrics=M, feasibility=state.feasibility))
    return nxt, summary_of(problem, nxt, summ.n_offspring)


def pareto_finished(state: ParetoState, config: ParetoConfig) -> str | None:
    """Why the run stops after ``state`` ("generations", "no_offspring"), or None."""
    return nsga2.nsga2_finished(state.nsga2, config.engine_config())


@dataclass
class ParetoResult:
    """A finished run: the final state, the summaries of this call, why it stopped."""

    state: ParetoState
    history: list[dict[str, Any]]
    stop_reason: str
    seconds: float

    @property
    def last(self) -> dict[str, Any]:
        """The last generation's summary (its ``front`` is the final front)."""
        return self.history[-1]


def run_pareto(
    config: ParetoConfig,
    *,
    on_generation: Callable[[dict[str, Any]], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    state: ParetoState | None = None,
) -> ParetoResult:
    """Run (or resume from ``state``) until a stop criterion holds.

    ``stop_reason`` is "generations", "no_offspring", "cancelled" or "time_limit".
    """
    r = drive(
        lambda: start_pareto(config),
        lambda s: step_pareto(s, config),
        lambda s: pareto_finished(s, config),
        state=state,
        on_generation=on_generation,
        should_stop=should_stop,
        time_limit_s=config.time_limit_s,
    )
    return ParetoResult(
        state=r.state, history=r.history, stop_reason=r.stop_reason, seconds=r.seconds
    )
