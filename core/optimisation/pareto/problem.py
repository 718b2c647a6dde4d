"""The suspension as a multi-objective problem on the evaluation kernel (NSGA-II).

:class:`SuspensionProblem` implements :class:`core.optimisation.nsga2.config.MOProblem`:
a population of LQR weightings ``X`` (N, 5) in, objectives ``F`` and
constraints ``G`` out, in one batch per generation:

1. genes -> ``Q, R`` exactly as the GA (:func:`core.optimisation.ga.fitness.weights_from_genes`),
   -> gains by the batched Riccati solver (:func:`core.numerics.batch_lqr.lqr_batch`);
2. one call of the kernel (:func:`core.simulation.evaluation.evaluate`, the fused
   path) on the scenario gives every objective, the peak force and the
   published metrics of the whole batch; no metric is computed here;
3. ``G`` (feasible where every entry is <= 0), normalised:

   - ``stability``: ``max Re(p) / max(|p|, 1) + STABILITY_MARGIN`` over the
     closed-loop poles (<= 0 exactly when :func:`core.numerics.stability.is_stable` holds);
   - ``force``: ``force_peak_n / max_force_n - 1`` on the scenario;
   - each chosen step spec: ``value / limit - 1`` on the 1 m road step of the
     vehicle's step grid (:func:`core.design.spec_check.check_specs`); a spec that is
     never reached (a response that does not settle within the horizon)
     counts as :data:`UNMET_VIOLATION`.

A weighting whose Riccati solve fails has ``F`` and ``G`` NaN (the engine
ranks it infeasible with violation ``inf``); an unstable loop is not
simulated, its objectives are NaN.

Each design also gets the feasibility verdict every design answer carries
(:func:`core.design.feasibility.assess`, ``{"ok", "issues"}``), judged on the
scenario's metrics: stability, conditioning, the force limit, tyre lift-off.
Lift-off needs the time a tyre first unloads past its static load, a metric
of whole trajectories; it is computed (again by the kernel) only for the
designs whose peak unloading exceeds the static load.

:func:`reference_gains` gives the designs drawn beside the front (passive,
FSFB, an LQR, GA-LQR) and :func:`evaluate_designs` measures any gains on the
same objectives.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import numpy.typing as npt

from core.design.feasibility import assess
from core.design.methods import design_place, poles_from_specs
from core.design.spec_check import check_specs
from core.models.loop import stack_closed_loops
from core.models.model import StateSpaceModel
from core.models.params import TimeGrid
from core.models.presets import PAPER_FSFB_POLES
from core.models.roads import Road
from core.models.vehicles import vehicle
from core.numerics.batch_lqr import lqr_batch
from core.numerics.foh import foh_trajectories
from core.numerics.stability import STABILITY_MARGIN
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import Problem as GAProblem
from core.optimisation.ga.fitness import ga_problem as ga_problem_for
from core.optimisation.ga.fitness import weights_from_genes
from core.optimisation.pareto.config import OBJECTIVES, ParetoConfig
from core.simulation.evaluation import Simulator, evaluate, finite_or_none

__all__ = [
    "FUSED_METRICS",
    "REFERENCE_NAMES",
    "UNMET_VIOLATION",
    "Batch",
    "SuspensionProblem",
    "evaluate_designs",
    "feasibility_of",
    "ga_config_of",
    "objective_info",
    "pareto_design_json",
    "pareto_problem",
    "pareto_reference",
    "reference_gains",
]

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: The violation of a step spec that is never reached (``inf`` from the kernel): large,
#: finite, so that such designs still rank by their other violations.
UNMET_VIOLATION = 1e3

#: Metrics computed and published for every design whatever the objectives (all are
#: accumulated by the fused pass): the objectives one may choose, and the peak force.
FUSED_METRICS = (
    "body_accel_wk_rms_m_s2",
    "body_accel_rms_m_s2",
    "tyre_load_worst_rms_rel",
    "working_space_peak_m",
    "working_space_rms_m",
    "force_rms_n",
    "force_peak_n",
    "cost_j_s",
)

#: The reference designs, in drawing order (their names are the dashboard's controller kinds).
REFERENCE_NAMES = ("passive", "fsfb", "lqr", "ga_lqr")


def ga_config_of(config: ParetoConfig, **update: Any) -> GAConfig:
    """The GA configuration with the same vehicle, parameters, gene scaling and J weights."""
    return GAConfig(
        vehicle=config.vehicle,
        quarter_car=config.quarter_car,
        half_car=config.half_car,
        scaling=config.variables.scaling,
        cost_weights=config.cost_weights,
        **update,
    )


@dataclass(frozen=True)
class Batch:
    """A batch of designs evaluated on the problem (leading axis N).

    Attributes
    ----------
    K : ndarray, shape (N, n)
        Gains (NaN rows where the Riccati solve failed).
    F : ndarray, shape (N, n_obj)
    G : ndarray, shape (N, n_constr)
    metrics : ndarray, shape (N, len(problem.metric_keys))
        The kernel's metrics (NaN where not computed).
    ok : ndarray of bool, shape (N,)
        A finite gain.
    stable : ndarray of bool, shape (N,)
    """

    K: Array
    F: Array
    G: Array
    metrics: Array
    ok: BoolArray
    stable: BoolArray


@dataclass(frozen=True, eq=False)
class SuspensionProblem:
    """The multi-objective problem of a :class:`ParetoConfig` (an ``MOProblem``).

    Built once per configuration (:func:`pareto_problem`); holds nothing that
    depends on the genes.
    """

    config: ParetoConfig
    ga: GAProblem
    model: StateSpaceModel
    road: Road
    grid: TimeGrid
    metric_keys: tuple[str, ...]
    objective_keys: tuple[str, ...]
    constraint_names: tuple[str, ...]
    tyre_suffixes: tuple[str, ...]

    @property
    def n_var(self) -> int:
        """Five genes ``[q1, q2, q3, q4, r1]``."""
        return len(self.config.variables.lower)

    @property
    def n_obj(self) -> int:
        """Number of objectives (2 or 3)."""
        return len(self.objective_keys)

    @property
    def n_constr(self) -> int:
        """Stability, force and the chosen step specs."""
        return len(self.constraint_names)

    @property
    def xl(self) -> Array:
        """Lower gene bounds."""
        return np.array(self.config.variables.lower, dtype=float)

    @property
    def xu(self) -> Array:
        """Upper gene bounds."""
        return np.array(self.config.variables.upper, dtype=float)

    @property
    def liftoff_keys(self) -> tuple[str, ...]:
        """Per tyre: peak unloading and the time it first exceeds the static load."""
        return tuple(
            k
            for s in self.tyre_suffixes
            for k in (f"tyre_load{s}_max_rel", f"tyre_load{s}_liftoff_time_s")
        )

    def column(self, key: str) -> int:
        """Index of a metric in :attr:`metric_keys`."""
        return self.metric_keys.index(key)

    def gains(self, X: npt.ArrayLike) -> tuple[Array, BoolArray]:
        """Gains (N, n) of weightings ``X`` (N, 5), NaN rows where the Riccati solve failed."""
        genes = np.atleast_2d(np.asarray(X, dtype=float))
        m = self.model
        with np.errstate(all="ignore"):
            Q, R = weights_from_genes(self.ga, genes)
            sol = lqr_batch(m.A, m.B_u, Q, R)
        K = sol.K.reshape(genes.shape[0], m.n_states).copy()
        ok = sol.ok & np.all(np.isfinite(K), axis=1)
        K[~ok] = np.nan
        return K, ok

    def evaluate(self, X: Array) -> tuple[Array, Array]:
        """``F`` (N, n_obj) and ``G`` (N, n_constr) of weightings ``X`` (N, 5)."""
        b = self.evaluate_batch(X)
        return b.F, b.G

    def evaluate_batch(self, X: npt.ArrayLike) -> Batch:
        """Gains, objectives, constraints and metrics of weightings ``X`` (N, 5)."""
        K, ok = self.gains(X)
        return self.evaluate_gains(K, ok=ok)

    def evaluate_gains(
        self,
        K: npt.ArrayLike,
        *,
        ok: BoolArray | None = None,
        simulator: Simulator = foh_trajectories,
    ) -> Batch:
        """Objectives, constraints and metrics of state-feedback gains ``K`` (N, n).

        One call of the kernel for the batch (plus one on the step scenario
        when step specs are constraints). Rows that are not finite, or that
        ``ok`` marks as failed, get NaN. ``simulator`` is the kernel's (the
        reference passes python-control's ``forced_response``).
        """
        m = self.model
        Kb = np.asarray(K, dtype=float).reshape(-1, m.n_states)
        N = Kb.shape[0]
        good = np.all(np.isfinite(Kb), axis=1) & (np.ones(N, dtype=bool) if ok is None else ok)
        idx = np.flatnonzero(good)
        metrics = np.full((N, len(self.metric_keys)), np.nan)
        stable = np.zeros(N, dtype=bool)
        G = np.full((N, self.n_constr), np.nan)
        if idx.size:
            cl = stack_closed_loops(m, Kb[idx])
            with np.errstate(all="ignore"):
                ev = evaluate(
                    m,
                    cl,
                    self.road,
                    self.grid,
                    weights=self.config.cost_weights,
                    metrics=self.metric_keys,
                    simulator=simulator,
                )
            for j, key in enumerate(self.metric_keys):
                metrics[idx, j] = ev.column(key)
            stable[idx] = ev.stable
            p = ev.poles
            with np.errstate(all="ignore"):
                rel = np.where(np.isfinite(p), p.real / np.maximum(np.abs(p), 1.0), np.inf)
            G[idx, 0] = np.max(rel, axis=1) + STABILITY_MARGIN
            limit = self.config.constraints.specs.max_force_n
            G[idx, 1] = metrics[idx, self.column("force_peak_n")] / limit - 1.0
            steps = self.config.constraints.step_specs
            if steps:
                v = self.config.vehicle
                specs = self.config.constraints.specs
                with np.errstate(all="ignore"):
                    _, margin, _ = check_specs(
                        m, v, Kb[idx], specs, weights=self.config.cost_weights, comfort=False
                    )
                for j, spec in enumerate(steps):
                    G[idx, 2 + j] = np.minimum(margin[spec], UNMET_VIOLATION)
        F = np.stack([metrics[:, self.column(k)] for k in self.objective_keys], axis=1)
        K_out = np.where(good[:, None], Kb, np.nan)
        return Batch(K=K_out, F=F, G=G, metrics=metrics, ok=good, stable=stable)


@lru_cache(maxsize=16)
def _problem_cached(config_json: str) -> SuspensionProblem:
    config = ParetoConfig.model_validate_json(config_json)
    ga = ga_problem_for(ga_config_of(config))
    model = ga.model
    v = vehicle(config.vehicle)
    grid = config.scenario.grid(v, model)
    tyres = [n for n in model.output_names if n.startswith("tyre_deflection")]
    suffixes = tuple(n.removeprefix("tyre_deflection") for n in tyres)
    keys = list(FUSED_METRICS)
    keys += [k for k in config.objective_keys if k not in keys]
    keys += [f"tyre_load{s}_max_rel" for s in suffixes]
    return SuspensionProblem(
        config=config,
        ga=ga,
        model=model,
        road=config.scenario.road,
        grid=grid,
        metric_keys=tuple(keys),
        objective_keys=config.objective_keys,
        constraint_names=config.constraints.names,
        tyre_suffixes=suffixes,
    )


def pareto_problem(config: ParetoConfig) -> SuspensionProblem:
    """The prepared problem of a configuration (cached by its JSON).

    Raises
    ------
    ScenarioError
        A scenario grid that cannot be built (too many points, ``dt_s`` above
        the horizon).

    Examples
    --------
    >>> p = pareto_problem(ParetoConfig())
    >>> p.n_var, p.n_obj, p.constraint_names, p.grid.dt_s
    (5, 2, ('stability', 'force'), 0.005)
    """
    return _problem_cached(config.model_dump_json())


def feasibility_of(problem: SuspensionProblem, K: Array, metrics: Array) -> list[dict[str, Any]]:
    """The feasibility verdict (``{"ok", "issues"}``) of each design, on the scenario.

    ``K`` (N, n) and ``metrics`` (N, len(metric_keys)) as in a :class:`Batch`.
    Designs whose peak tyre unloading exceeds the static load are simulated
    once more (one batch) for the lift-off time the verdict quotes.
    """
    N = K.shape[0]
    rows = [_row(problem, metrics[i]) for i in range(N)]
    peak_cols = [problem.column(f"tyre_load{s}_max_rel") for s in problem.tyre_suffixes]
    with np.errstate(invalid="ignore"):
        lifts = np.any(metrics[:, peak_cols] > 1.0, axis=1) & np.all(np.isfinite(K), axis=1)
    road_rows: list[dict[str, float | None]] = [dict(r) for r in rows]
    lift_idx = np.flatnonzero(lifts)
    if lift_idx.size:
        with np.errstate(all="ignore"):
            ev = evaluate(
                problem.model,
                stack_closed_loops(problem.model, K[lift_idx]),
                problem.road,
                problem.grid,
                weights=problem.config.cost_weights,
                metrics=problem.liftoff_keys,
            )
        for j, r in enumerate(lift_idx.tolist()):
            road_rows[r].update(ev.row(j, problem.liftoff_keys))
    out: list[dict[str, Any]] = []
    limit = problem.config.constraints.specs.max_force_n
    for i in range(N):
        Ki = K[i]
        if not np.all(np.isfinite(Ki)):
            out.append(
                {
                    "ok": False,
                    "issues": [
                        {"code": "unstable", "message": "the Riccati solve failed: no gain"}
                    ],
                }
            )
            continue
        with np.errstate(all="ignore"):
            verdict = assess(
                problem.model,
                Ki[None, :],
                rows[i],
                max_force_n=limit,
                road_metrics=road_rows[i],
            )
        out.append(verdict.to_json())
    return out


def _row(problem: SuspensionProblem, values: Array) -> dict[str, float | None]:
    return {k: finite_or_none(values[j]) for j, k in enumerate(problem.metric_keys)}


def pareto_design_json(
    problem: SuspensionProblem,
    K: Array,
    F: Array,
    G: Array,
    metrics: Array,
    feasibility: dict[str, Any],
) -> dict[str, Any]:
    """One design as JSON: gain, objectives, metrics, constraints, feasibility.

    ``feasible`` is constraint feasibility (every ``G <= 0``, finite
    objectives); ``feasibility`` the verdict of :func:`feasibility_of`.
    """
    feasible = bool(np.all(np.isfinite(F)) and np.all(np.isfinite(G)) and np.all(G <= 0.0))
    return {
        "gain": [finite_or_none(k) for k in K],
        "objectives": [finite_or_none(f) for f in F],
        "metrics": _row(problem, metrics),
        "constraints": {
            n: finite_or_none(g) for n, g in zip(problem.constraint_names, G, strict=True)
        },
        "feasible": feasible,
        "feasibility": feasibility,
    }


def evaluate_designs(
    problem: SuspensionProblem, gains: Mapping[str, npt.ArrayLike]
) -> dict[str, dict[str, Any]]:
    """Designs given by their gains, measured on the problem's objectives (one batch).

    Returns ``{name: pareto_design_json(...) + {"name"}}``, in the order given.

    Examples
    --------
    >>> p = pareto_problem(ParetoConfig())
    >>> d = evaluate_designs(p, {"passive": np.zeros(4)})["passive"]
    >>> d["feasible"], d["feasibility"]["ok"], d["constraints"]["force"]  # K = 0: no force
    (True, True, -1.0)
    """
    names = list(gains)
    if not names:
        return {}
    n = problem.model.n_states
    K = np.stack([np.asarray(gains[k], dtype=float).reshape(n) for k in names])
    b = problem.evaluate_gains(K)
    feas = feasibility_of(problem, b.K, b.metrics)
    return {
        name: {
            "name": name,
            **pareto_design_json(problem, b.K[i], b.F[i], b.G[i], b.metrics[i], feas[i]),
        }
        for i, name in enumerate(names)
    }


def reference_gains(problem: SuspensionProblem, *, ga: bool = True) -> dict[str, Array]:
    """The gains of the designs drawn beside the front.

    - ``passive``: ``K = 0``;
    - ``fsfb``: the paper's poles on a 4-state model (the quarter-car), else
      the poles from the step specs (eqs. 7-8; ``constraints.specs``);
    - ``lqr``: the GA's weighting with every gene 1 (Bryson's rule: each
      weighted quantity at its maximum costs as much as the maximum force);
    - ``ga_lqr``: the best of the paper's GA (Table 1, same vehicle, gene
      scaling, J weights and seed), when ``ga`` is true.

    A design that cannot be made for this model is left out.
    """
    from core.base.errors import DesignError
    from core.optimisation.ga.algorithm import run_ga

    m = problem.model
    out: dict[str, Array] = {"passive": np.zeros(m.n_states)}
    try:
        if m.n_states == len(PAPER_FSFB_POLES):
            fsfb = design_place(m, PAPER_FSFB_POLES)
        else:
            fsfb = design_place(m, poles_from_specs(m, problem.config.constraints.specs))
        out["fsfb"] = fsfb.K.reshape(-1)
    except DesignError:
        pass
    K, ok = problem.gains(np.ones((1, problem.n_var)))
    if bool(ok[0]):
        out["lqr"] = K[0]
    if ga:
        res = run_ga(ga_config_of(problem.config, seed=problem.config.seed))
        out["ga_lqr"] = np.asarray(res.best.best_gain, dtype=float)
    return out


def objective_info(config: ParetoConfig) -> list[dict[str, str]]:
    """The objectives of a run as JSON (name, metric key, what)."""
    return [OBJECTIVES[o].to_json() for o in config.objectives]


def pareto_reference(problem: SuspensionProblem, X: npt.ArrayLike) -> Batch:
    """The same evaluation one candidate at a time with python-control: the slow path.

    ``control.lqr`` (scipy's solver, as :func:`core.optimisation.ga.fitness.ga_fitness_reference`)
    for each gain and ``control.forced_response`` for each simulation (the
    kernel's trajectory path with python-control's simulator), one call per
    candidate: what the batched problem is checked and timed against. The
    step-spec constraints, when asked for, use the batched step evaluation.
    """
    import control

    from core.optimisation.ga.fitness import _forced_response

    genes = np.atleast_2d(np.asarray(X, dtype=float))
    m = problem.model
    Q, R = weights_from_genes(problem.ga, genes)
    rows: list[Batch] = []
    for i in range(genes.shape[0]):
        try:
            Ki, _, _ = control.lqr(m.A, m.B_u, Q[i], np.array([[R[i]]]), method="scipy")
            K = np.asarray(Ki, dtype=float).reshape(1, m.n_states)
            ok = np.ones(1, dtype=bool)
        except Exception:  # python-control raises several types for a failed solve
            K, ok = np.full((1, m.n_states), np.nan), np.zeros(1, dtype=bool)
        rows.append(problem.evaluate_gains(K, ok=ok, simulator=_forced_response))
    return Batch(
        K=np.concatenate([b.K for b in rows]),
        F=np.concatenate([b.F for b in rows]),
        G=np.concatenate([b.G for b in rows]),
        metrics=np.concatenate([b.metrics for b in rows]),
        ok=np.concatenate([b.ok for b in rows]),
        stable=np.concatenate([b.stable for b in rows]),
    )
