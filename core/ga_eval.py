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

A candidate whose Riccati solve fails or whose loop is unstable gets the
finite ``failure_fitness`` and its terms are reported as missing.

:func:`evaluate_reference` computes the same terms the slow way, one
candidate at a time with ``control.lqr`` and ``control.forced_response``;
tests hold the batched path to it and the benchmark times it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import control
import numpy as np
import numpy.typing as npt

from core.batch_lqr import lqr_batch
from core.comfort import weight_wk
from core.design import stack_closed_loops
from core.ga_config import GAConfig, GAScenario
from core.metrics import quadratic_cost_from_state, rms, step_metrics
from core.model import StateSpaceModel, controllability, half_car, quarter_car
from core.params import StepRoad
from core.response import COST_OUTPUTS, cost_weight_vector
from core.roads import road_profile
from core.simulate import simulate_batch

__all__ = [
    "CONSTRAINT_NAMES",
    "Evaluation",
    "Problem",
    "evaluate",
    "evaluate_reference",
    "problem_for",
]

Array = npt.NDArray[np.float64]

CONSTRAINT_NAMES = ("F1_rms_accel", "F2_working_space", "F3_dominant_pole", "F4_steady_state_error")

#: Design quantities weighted by the genes q1..q4, per vehicle (see GeneScaling).
DESIGN_OUTPUTS = {
    "quarter-car": ("body_position", "body_velocity", "working_space", "working_space_rate"),
    "half-car": (
        "front_body_position",
        "front_body_velocity",
        "working_space",
        "working_space_rate",
    ),
}
#: Outputs the fitness needs from the simulation: the constraint signals,
#: then (on a road, where J is integrated) the weighted outputs of J.
SIM_OUTPUTS = ("body_position", "body_acceleration", "working_space")
ROAD_OUTPUTS = (*SIM_OUTPUTS, "actuator_force", "body_velocity")


def _sim_rows(p: Problem) -> list[int]:
    names = SIM_OUTPUTS if p.scenario.kind == "step" else ROAD_OUTPUTS
    return [p.model.output_index(n) for n in names]


def _cost_rows_in_sim(p: Problem) -> list[int]:
    """Where COST_OUTPUTS sit among the simulated rows (road scenarios)."""
    return [ROAD_OUTPUTS.index(n) for n in COST_OUTPUTS]


@dataclass(frozen=True, eq=False)
class Problem:
    """Everything about a configuration that does not depend on the genes."""

    config: GAConfig
    model: StateSpaceModel
    scenario: GAScenario
    Cs: Array  # (4, n) design rows
    q_scale: Array  # (4,)
    r_scale: float
    t: Array
    w: Array  # (T, m) road of the simulated scenario
    sim_amplitude: float  # amplitude of the simulated step (1.0 for bumps: unscaled)
    comfort_factor: float  # F1, F2 scale from the simulated response
    uncontrollable: npt.NDArray[np.complex128]
    lo: Array
    hi: Array


@lru_cache(maxsize=32)
def _problem_cached(config_json: str) -> Problem:
    config = GAConfig.model_validate_json(config_json)
    model = (
        quarter_car(config.quarter_car)
        if config.vehicle == "quarter-car"
        else half_car(config.half_car)
    )
    sc = config.effective_scenario
    Cs = model.C[[model.output_index(n) for n in DESIGN_OUTPUTS[config.vehicle]]]
    if config.scaling.kind == "bryson":
        q_scale = 1.0 / np.square(np.array(config.scaling.state_max))
        r_scale = 1.0 / config.scaling.force_max_n**2
    else:
        q_scale, r_scale = np.ones(4), 1.0
    n_pts = round(sc.duration_s / sc.dt_s) + 1
    t = np.arange(n_pts, dtype=np.float64) * np.float64(sc.dt_s)
    if sc.kind == "step":
        road: StepRoad | GAScenario = StepRoad(amplitude_m=sc.step_amplitude_m)
        w = road_profile(StepRoad(amplitude_m=sc.step_amplitude_m), t, model.axle_positions_m)
        amp, comfort = sc.step_amplitude_m, sc.comfort_amplitude_m / sc.step_amplitude_m
    else:
        road = sc
        w = road_profile(sc.road, t, model.axle_positions_m)
        amp, comfort = 1.0, 1.0
    del road
    unc = np.array(controllability(model).defective_modes, dtype=complex)
    return Problem(
        config=config,
        model=model,
        scenario=sc,
        Cs=Cs,
        q_scale=q_scale,
        r_scale=r_scale,
        t=t,
        w=w,
        sim_amplitude=amp,
        comfort_factor=comfort,
        uncontrollable=unc,
        lo=np.array(config.gene_lower),
        hi=np.array(config.gene_upper),
    )


def problem_for(config: GAConfig) -> Problem:
    """The prepared problem of a configuration (cached by its JSON)."""
    return _problem_cached(config.model_dump_json())


def weights_from_genes(p: Problem, genes: Array) -> tuple[Array, Array]:
    """``Q`` (N, n, n) and ``R`` (N,) of chromosomes ``genes`` (N, 5)."""
    q = genes[:, :4] * p.q_scale
    Q = np.einsum("ki,nk,kj->nij", p.Cs, q, p.Cs)
    R = genes[:, 4] * p.r_scale
    return Q, R


@dataclass(frozen=True)
class Evaluation:
    """Fitness and its parts for a batch of chromosomes (leading axis N).

    ``F`` holds F1..F4 (NaN where ``ok`` is False; never in ``fitness``).
    """

    fitness: Array
    cost_j: Array
    F: Array
    ok: npt.NDArray[np.bool_]
    K: Array
    poles: npt.NDArray[np.complex128]
    overshoot_pct: Array
    settling_time_s: Array
    steady_state_error_pct: Array
    rms_accel: Array
    working_space_peak: Array


def _dominant_real(p: Problem, poles: npt.NDArray[np.complex128]) -> Array:
    """Largest real part over the poles, leaving out the uncontrollable modes."""
    re = poles.real.copy()
    for s in p.uncontrollable:
        hit = np.abs(poles - s) <= 1e-6 * max(abs(s), 1.0)
        re[hit] = -np.inf
    out: Array = np.max(re, axis=1)
    return out


def _terms(
    p: Problem,
    ok: npt.NDArray[np.bool_],
    K: Array,
    poles: npt.NDArray[np.complex128],
    Y: Array,
    A_cl: Array,
    B_cl: Array,
    C_cl: Array,
    D_cl: Array,
) -> Evaluation:
    """Fitness terms from simulated outputs ``Y`` (N_ok, 3, T) of the ok members."""
    cfg = p.config
    cons = cfg.constraints
    N = ok.size
    nan = np.full(N, np.nan)
    J, rms_acc, ws_pk, mp, ts, sse = (nan.copy() for _ in range(6))
    idx = np.flatnonzero(ok)
    m = p.model
    ib = m.output_index("body_position")
    wv = cost_weight_vector(cfg.cost_weights)
    rows = [m.output_index(n) for n in COST_OUTPUTS]
    if idx.size:
        # exact steady state of the body position for a unit road step on every axle
        dc = D_cl[:, ib] - np.einsum("kn,kn...->k...", C_cl[:, ib], np.linalg.solve(A_cl, B_cl))
        y_unit = dc.sum(axis=-1)
        sse[idx] = np.abs(1.0 - y_unit) * 100.0
        yb = Y[:, 0]
        if p.scenario.kind == "step":
            a = p.sim_amplitude
            sm = step_metrics(p.t, yb, y_unit * a, a)
            mp[idx], ts[idx] = sm.overshoot_pct, sm.settling_time_s
            e0 = np.linalg.solve(A_cl, (B_cl @ p.w[0])[..., None])[..., 0]
            J[idx] = quadratic_cost_from_state(A_cl, C_cl[:, rows], wv, e0)
        else:
            # finite horizon on the road
            Yc = Y[:, _cost_rows_in_sim(p)]
            J[idx] = np.trapezoid(np.tensordot(wv, Yc**2, axes=(0, 1)), dx=p.scenario.dt_s, axis=1)
        acc = Y[:, 1]
        if cfg.constraints.comfort_measure == "wk_rms":
            acc = weight_wk(np.ascontiguousarray(acc), p.scenario.dt_s)
        rms_acc[idx] = rms(acc, p.scenario.dt_s) * p.comfort_factor
        ws_pk[idx] = np.max(np.abs(Y[:, 2]), axis=1) * p.comfort_factor
    dom = np.where(ok, _dominant_real(p, poles), np.nan)
    F = np.stack(
        [
            rms_acc - cons.rms_accel_limit_m_s2,
            ws_pk - cons.working_space_limit_m,
            dom - cons.dominant_real_max,
            sse / 100.0 - cons.steady_state_error_limit,
        ],
        axis=1,
    )
    pen = np.array(cons.penalties)
    with np.errstate(invalid="ignore"):
        fit = J + np.sum(pen * np.maximum(0.0, F), axis=1)
    bad = ~ok | ~np.isfinite(fit)
    fit = np.where(bad, cons.failure_fitness, fit)
    ok = ok & ~bad
    return Evaluation(
        fitness=fit,
        cost_j=J,
        F=F,
        ok=ok,
        K=K,
        poles=poles,
        overshoot_pct=mp,
        settling_time_s=ts,
        steady_state_error_pct=sse,
        rms_accel=rms_acc,
        working_space_peak=ws_pk,
    )


def evaluate(p: Problem, genes: Array) -> Evaluation:
    """Fitness of a population ``genes`` (N, 5), batched.

    Examples
    --------
    >>> import numpy as np
    >>> from core.ga_config import GAConfig
    >>> ev = evaluate(problem_for(GAConfig()), np.array([[1.0, 1.0, 1.0, 1.0, 1.0]]))
    >>> bool(ev.ok[0]) and bool(np.isfinite(ev.fitness[0]))
    True
    """
    genes = np.asarray(genes, dtype=float)
    m = p.model
    with np.errstate(all="ignore"):
        Q, R = weights_from_genes(p, genes)
        sol = lqr_batch(m.A, m.B_u, Q, R)
    return fitness_of_gains(p, sol.K, ok=sol.ok)


def fitness_of_gains(
    p: Problem, K: Array, *, ok: npt.NDArray[np.bool_] | None = None
) -> Evaluation:
    """Fitness terms of arbitrary state-feedback gains ``K`` (N, 1, n).

    The same terms as for GA candidates, so any design (FSFB, a typed LQR)
    can be scored on the GA's scale. A gain whose loop is unstable, or that
    ``ok`` marks as failed, gets ``failure_fitness``.
    """
    m = p.model
    K = np.asarray(K, dtype=float).reshape(-1, 1, m.n_states)
    finite = np.all(np.isfinite(K), axis=(1, 2))
    Ks = np.where(finite[:, None, None], K, 0.0)
    poles = np.asarray(np.linalg.eigvals(m.A[None] - m.B_u[None] @ Ks), dtype=complex)
    good = finite & np.all(poles.real < 0, axis=1)
    if ok is not None:
        good &= ok
    idx = np.flatnonzero(good)
    cl = stack_closed_loops(m, Ks[idx])
    rows = _sim_rows(p)
    if idx.size:
        with np.errstate(all="ignore"):
            Y = simulate_batch(cl.A, cl.B, cl.C[:, rows], cl.D[:, rows], p.w, p.scenario.dt_s)
    else:
        Y = np.zeros((0, len(rows), p.t.size))
    return _terms(p, good, Ks, poles, Y, cl.A, cl.B, cl.C, cl.D)


def evaluate_reference(p: Problem, genes: Array) -> Evaluation:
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
    poles = np.zeros((N, n), dtype=complex)
    ok = np.zeros(N, dtype=bool)
    rows = _sim_rows(p)
    Ys = []
    for i in range(N):
        try:
            Ki, _, Ei = control.lqr(m.A, m.B_u, Q[i], np.array([[R[i]]]), method="scipy")
        except Exception:
            continue
        K[i], poles[i] = Ki, Ei
        ok[i] = bool(np.all(np.real(Ei) < 0))
    idx = np.flatnonzero(ok)
    cl = stack_closed_loops(m, K[idx])
    for j in range(idx.size):
        sys = control.ss(cl.A[j], cl.B[j], cl.C[j][rows], cl.D[j][rows])
        Ys.append(control.forced_response(sys, p.t, p.w.T).outputs)
    Y = np.array(Ys) if Ys else np.zeros((0, len(rows), p.t.size))
    return _terms(p, ok, K, poles, Y, cl.A, cl.B, cl.C, cl.D)
