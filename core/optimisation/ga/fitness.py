"""Fitness of GA-LQR chromosomes, batched over a population.

``fitness = J + sum_i a_i max(0, F_i)`` (eqs. 18-19) with

- J: the fixed-weight evaluation cost of eq. (11) (:class:`CostWeights`),
  not the design weights the GA chooses (paper-notes 7);
- F1 = RMS body acceleration - limit (eq. 14); plain RMS as in the paper, or
  the ISO 2631-1 Wk-weighted RMS (``ConstraintSettings.comfort_measure``);
- F2 = peak suspension working space - limit (eq. 15);
- F3 = Re(dominant closed-loop pole) - bound (eq. 16 as meant, paper-notes 5);
  modes the actuator cannot move are left out;
- F4 = steady-state error of the body position - limit (eq. 17), exact
  from the DC gain.

Every term is a metric of the kernel (:func:`core.simulation.evaluation.evaluate`) on
the GA's scenario. A candidate whose Riccati solve fails or whose loop is
unstable gets the finite ``failure_fitness`` and its terms are reported as
missing.

:func:`ga_fitness_reference` computes the same terms the slow way, one
candidate at a time with ``control.lqr`` and ``control.forced_response``
(the kernel with python-control's simulator); tests hold the batched path to
it and the benchmark times it.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import control
import numpy as np
import numpy.typing as npt

from core.models.loop import stack_closed_loops
from core.models.model import StateSpaceModel
from core.models.params import StepRoad, TimeGrid
from core.models.roads import Road
from core.models.vehicles import vehicle
from core.numerics.batch_lqr import lqr_batch
from core.numerics.foh import foh_trajectories
from core.optimisation.ga.config import GAConfig
from core.simulation.evaluation import EvalPath, Simulator, evaluate
from core.simulation.scenario import GAScenario

__all__ = [
    "CONSTRAINT_NAMES",
    "FORCE_CONSTRAINT",
    "GAFitness",
    "Problem",
    "constraint_info",
    "evaluate_genes",
    "fitness_of_gains",
    "ga_fitness_reference",
    "ga_problem",
]

Array = npt.NDArray[np.float64]

CONSTRAINT_NAMES = ("F1_rms_accel", "F2_working_space", "F3_dominant_pole", "F4_steady_state_error")
#: The optional fifth constraint: the actuator force (``ConstraintSettings.max_force_n``).
FORCE_CONSTRAINT = "F5_force"

#: The kernel metrics the fitness needs, besides the comfort measure.
_FITNESS_METRICS = (
    "cost_j_s",
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "body_position_steady_state_error_pct",
    "dominant_pole_re_1_s",
    "working_space_peak_m",
    "force_peak_n",
)


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything about a configuration that does not depend on the genes."""

    config: GAConfig
    model: StateSpaceModel
    scenario: GAScenario
    road: Road  # the simulated road
    grid: TimeGrid
    Cs: Array  # (4, n) design rows
    q_scale: Array  # (4,)
    r_scale: float
    comfort_factor: float  # F1, F2 scale from the simulated response
    comfort_key: str  # the kernel metric of F1
    lo: Array
    hi: Array

    @property
    def metric_keys(self) -> tuple[str, ...]:
        """The kernel metrics each candidate is evaluated on."""
        return (*_FITNESS_METRICS, self.comfort_key)


@lru_cache(maxsize=32)
def _problem_cached(config_json: str) -> Problem:
    config = GAConfig.model_validate_json(config_json)
    v = vehicle(config.vehicle)
    model = v.model(config.params)
    sc = config.effective_scenario
    Cs = model.C[[model.output_index(n) for n in v.design_outputs]]
    if config.scaling.kind == "bryson":
        q_scale = 1.0 / np.square(np.array(config.scaling.state_max))
        r_scale = 1.0 / config.scaling.force_max_n**2
    else:
        q_scale, r_scale = np.ones(4), 1.0
    road: Road
    if sc.kind == "step":
        road = StepRoad(amplitude_m=sc.step_amplitude_m)
        comfort = sc.comfort_amplitude_m / sc.step_amplitude_m
    else:
        road = sc.road
        comfort = 1.0
    measure = config.effective_constraints.comfort_measure
    return Problem(
        config=config,
        model=model,
        scenario=sc,
        road=road,
        grid=sc.grid,
        Cs=Cs,
        q_scale=q_scale,
        r_scale=r_scale,
        comfort_factor=comfort,
        comfort_key="body_accel_wk_rms_m_s2" if measure == "wk_rms" else "body_accel_rms_m_s2",
        lo=np.array(config.gene_bounds[0]),
        hi=np.array(config.gene_bounds[1]),
    )


def constraint_info(p: Problem) -> list[dict[str, Any]]:
    """Each constraint of the run: name, what it limits, unit, limit and the scenario it is on."""
    cons, sc = p.config.effective_constraints, p.scenario
    if sc.kind == "step":
        j_on = f"a {sc.step_amplitude_m:g} m road step, {sc.duration_s:g} s"
        c_on = f"a {sc.comfort_amplitude_m * 100:g} cm road step, {sc.duration_s:g} s"
    else:
        j_on = c_on = f"the bump road, {sc.duration_s:g} s"
    comfort = "Wk-weighted RMS" if cons.comfort_measure == "wk_rms" else "RMS"
    out: list[dict[str, Any]] = [
        {"name": CONSTRAINT_NAMES[0], "label": f"{comfort} body acceleration", "unit": "m/s^2",
         "limit": cons.rms_accel_limit_m_s2, "scenario": c_on},
        {"name": CONSTRAINT_NAMES[1], "label": "peak working space", "unit": "m",
         "limit": cons.working_space_limit_m, "scenario": c_on},
        {"name": CONSTRAINT_NAMES[2], "label": "real part of the dominant pole", "unit": "1/s",
         "limit": cons.dominant_real_max, "scenario": "the closed-loop poles"},
        {"name": CONSTRAINT_NAMES[3], "label": "steady-state error", "unit": "fraction",
         "limit": cons.steady_state_error_limit, "scenario": "the exact DC gain of a road step"},
    ]  # fmt: skip
    if cons.max_force_n is not None:
        out.append(
            {"name": FORCE_CONSTRAINT, "label": "peak actuator force / max_force_n - 1",
             "unit": "N", "limit": cons.max_force_n, "scenario": j_on}
        )  # fmt: skip
    return out


#: The last configurations asked for, by identity: a run asks for its problem several
#: times a generation, and writing the configuration's JSON for the key each time cost
#: more than the lookup (GAConfig is frozen: the same object keeps its problem).
_BY_IDENTITY: OrderedDict[int, tuple[GAConfig, Problem]] = OrderedDict()
_IDENTITY_LOCK = threading.Lock()


def ga_problem(config: GAConfig) -> Problem:
    """The prepared problem of a configuration (cached by its JSON, and by identity)."""
    with _IDENTITY_LOCK:
        hit = _BY_IDENTITY.get(id(config))
        if hit is not None and hit[0] is config:
            _BY_IDENTITY.move_to_end(id(config))
            return hit[1]
    p = _problem_cached(config.model_dump_json())
    with _IDENTITY_LOCK:
        _BY_IDENTITY[id(config)] = (config, p)  # holding the config keeps its id unique
        while len(_BY_IDENTITY) > 32:
            _BY_IDENTITY.popitem(last=False)
    return p


def weights_from_genes(p: Problem, genes: Array) -> tuple[Array, Array]:
    """``Q`` (N, n, n) and ``R`` (N,) of chromosomes ``genes`` (N, 5)."""
    q = genes[:, :4] * p.q_scale
    Q = np.einsum("ki,nk,kj->nij", p.Cs, q, p.Cs)
    R = genes[:, 4] * p.r_scale
    return Q, R


@dataclass(frozen=True)
class GAFitness:
    """Fitness and its parts for a batch of chromosomes (leading axis N).

    ``F`` holds F1..F4 (NaN where ``ok`` is False; never in ``fitness``).
    ``metrics`` holds the kernel's metrics of each candidate on the GA's
    scenario (keys of :mod:`core.simulation.metric_registry`), unscaled: F1 and F2 are
    the comfort metrics times :attr:`Problem.comfort_factor`.
    """

    fitness: Array
    F: Array
    ok: npt.NDArray[np.bool_]
    K: Array
    poles: npt.NDArray[np.complex128]
    metrics: dict[str, Array]

    def take(self, k: int) -> GAFitness:
        """Member ``k`` as a batch of one."""
        s = slice(k, k + 1)
        return GAFitness(
            fitness=self.fitness[s],
            F=self.F[s],
            ok=self.ok[s],
            K=self.K[s],
            poles=self.poles[s],
            metrics={key: v[s] for key, v in self.metrics.items()},
        )


def _terms(
    p: Problem,
    good: npt.NDArray[np.bool_],
    K: Array,
    poles: npt.NDArray[np.complex128],
    values: dict[str, Array],
) -> GAFitness:
    """Fitness terms from the kernel's metrics of the good (ok and stable) members."""
    cons = p.config.effective_constraints
    nan = np.full(good.size, np.nan)

    def m(key: str) -> Array:
        return np.where(good, values[key], nan)

    cols = [
        m(p.comfort_key) * p.comfort_factor - cons.rms_accel_limit_m_s2,
        m("working_space_peak_m") * p.comfort_factor - cons.working_space_limit_m,
        m("dominant_pole_re_1_s") - cons.dominant_real_max,
        m("body_position_steady_state_error_pct") / 100.0 - cons.steady_state_error_limit,
    ]
    pens = list(cons.penalties)
    if cons.max_force_n is not None:
        cols.append(m("force_peak_n") / cons.max_force_n - 1.0)
        pens.append(cons.force_penalty)
    F = np.stack(cols, axis=1)
    pen = np.array(pens)
    with np.errstate(invalid="ignore"):
        fit = m("cost_j_s") + np.sum(pen * np.maximum(0.0, F), axis=1)
    bad = ~good | ~np.isfinite(fit)
    fit = np.where(bad, cons.failure_fitness, fit)
    return GAFitness(
        fitness=fit,
        F=F,
        ok=good & ~bad,
        K=K,
        poles=poles,
        metrics={k: m(k) for k in p.metric_keys},
    )


def evaluate_genes(p: Problem, genes: Array, *, path: EvalPath = "fused") -> GAFitness:
    """Fitness of a population ``genes`` (N, 5), batched.

    ``path`` is the kernel's (:func:`core.simulation.evaluation.evaluate`): the fused
    simulate-and-accumulate pass, or the stored trajectories it is checked
    and benchmarked against.

    Examples
    --------
    >>> import numpy as np
    >>> from core.optimisation.ga.config import GAConfig
    >>> ev = evaluate_genes(ga_problem(GAConfig()), np.array([[1.0, 1.0, 1.0, 1.0, 1.0]]))
    >>> bool(ev.ok[0]) and bool(np.isfinite(ev.fitness[0]))
    True
    """
    genes = np.asarray(genes, dtype=float)
    m = p.model
    with np.errstate(all="ignore"):
        Q, R = weights_from_genes(p, genes)
        sol = lqr_batch(m.A, m.B_u, Q, R)
    return fitness_of_gains(p, sol.K, ok=sol.ok, path=path, poles=sol.poles)


def fitness_of_gains(
    p: Problem,
    K: Array,
    *,
    ok: npt.NDArray[np.bool_] | None = None,
    simulator: Simulator = foh_trajectories,
    path: EvalPath = "fused",
    poles: npt.NDArray[np.complex128] | None = None,
) -> GAFitness:
    """Fitness terms of arbitrary state-feedback gains ``K`` (N, 1, n).

    The same terms as for GA candidates, so any design (FSFB, a typed LQR)
    can be scored on the GA's scale. A gain whose loop is unstable, or that
    ``ok`` marks as failed, gets ``failure_fitness``. ``poles`` (N, n): the
    loops' closed-loop poles when known (the batched LQR's), else computed.
    """
    m = p.model
    K = np.asarray(K, dtype=float).reshape(-1, 1, m.n_states)
    finite = np.all(np.isfinite(K), axis=(1, 2))
    good = finite if ok is None else finite & ok
    Ks = np.where(good[:, None, None], K, 0.0)
    idx = np.flatnonzero(good)
    N = K.shape[0]
    with np.errstate(all="ignore"):
        ev = evaluate(
            m,
            stack_closed_loops(m, Ks[idx]),
            p.road,
            p.grid,
            weights=p.config.cost_weights,
            metrics=p.metric_keys,
            simulator=simulator,
            path=path,
            poles=None if poles is None else poles[idx],
        )
    stable = np.zeros(N, dtype=bool)
    stable[idx] = ev.stable
    poles = np.full((N, m.n_states), np.nan + 0j)
    poles[idx] = ev.poles
    values = {}
    for key in p.metric_keys:  # step metrics are absent on a road: NaN
        full = np.full(N, np.nan)
        full[idx] = ev.column(key)
        values[key] = full
    return _terms(p, good & stable, Ks, poles, values)


def _forced_response(A: Array, B: Array, C: Array, D: Array, w: Array, dt: float) -> Array:
    """python-control's ``forced_response``, one system at a time: the reference simulator."""
    t = np.arange(w.shape[0]) * dt
    return np.array(
        [
            control.forced_response(control.ss(A[i], B[i], C[i], D[i]), t, w.T).outputs
            for i in range(A.shape[0])
        ]
    ).reshape(A.shape[0], C.shape[1], t.size)


def ga_fitness_reference(p: Problem, genes: Array) -> GAFitness:
    """The same fitness, one candidate at a time with python-control.

    ``control.lqr`` for the gain and ``control.forced_response`` for the
    simulation: the slow path the batched engine is checked and timed against.
    ``control.lqr`` runs with ``method="scipy"``: slycot's SB02MD leaves a
    relative Riccati residual of ~1e-8 on the stiff half-car, scipy's
    solver ~1e-12 (ours ~1e-10), so only the latter is a 1e-9 reference.
    """
    genes = np.atleast_2d(np.asarray(genes, dtype=float))
    m = p.model
    Q, R = weights_from_genes(p, genes)
    N, n = genes.shape[0], m.n_states
    K = np.zeros((N, 1, n))
    ok = np.zeros(N, dtype=bool)
    for i in range(N):
        try:
            Ki, _, _ = control.lqr(m.A, m.B_u, Q[i], np.array([[R[i]]]), method="scipy")
        except Exception:  # python-control raises several types for a failed solve
            continue
        K[i] = Ki
        ok[i] = True
    return fitness_of_gains(p, K, ok=ok, simulator=_forced_response)
