"""The evaluation kernel: closed loops, a road and a grid in; every metric of a batch out.

Every metric a user sees is computed here, for one loop or a population, by
one code path: the single simulation of the service (:mod:`core.simulation.response`),
the GA's fitness, the sensitivity and Monte Carlo studies and the actuator
study all call :func:`evaluate` (linear loops) or :func:`reduce_outputs`
(given trajectories: the saturated, nonlinear loop). The keys and what they
mean are in :mod:`core.simulation.metric_registry`.

How each is obtained:

- the loops are simulated exactly (first-order hold on the road,
  :func:`core.numerics.foh.foh_trajectories`), in chunks of the batch so memory
  stays bounded;
- the ISO 2631-1 Wk-weighted acceleration is exact too: the loop and the
  8-state weighting filter are simulated as one linear system;
- on a road step, final values are the exact DC gains, J is the
  infinite-horizon cost of the deviations from the final steady state in
  closed form (a Lyapunov equation, paper-notes 8), and the step
  characteristics are those of :func:`_step_metrics`;
- loop metrics (steady-state error, dominant pole) come from the matrices.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from core.base.errors import ScenarioError, SimulationError
from core.base.memo import LRU
from core.models.loop import ClosedLoop
from core.models.model import StateSpaceModel, controllability
from core.models.params import CostWeights, StepRoad, TimeGrid
from core.models.roads import Road, road_profile
from core.numerics.crossings import first_crossing, last_exit
from core.numerics.foh import foh_trajectories
from core.numerics.lyapunov import quadratic_cost_from_state
from core.numerics.stability import is_stable
from core.numerics.statistics import rms
from core.simulation.comfort import MTVV_WINDOW_S, weight_wk, wk_cascade
from core.simulation.metric_registry import METRICS, SIGNALS, metrics_for_outputs

__all__ = [
    "COST_OUTPUTS",
    "SETTLING_BAND",
    "SINGLE_LOOP_PATH",
    "EvalPath",
    "Evaluation",
    "Simulator",
    "cost_weight_vector",
    "dc_gain",
    "evaluate",
    "evaluate_columns",
    "finite_or_none",
    "lift_off_warnings",
    "reduce_outputs",
    "time_axis",
]

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]

#: Settling band (fraction of the reference): the paper's 2 % criterion (eq. 8).
SETTLING_BAND = 0.02

#: Outputs weighted by J (eq. 11), in the order of :class:`CostWeights`.
COST_OUTPUTS = ("actuator_force", "body_position", "body_velocity")

#: Output bytes simulated in one chunk of the batch.
_CHUNK_BYTES = 48e6

#: How :func:`evaluate` computes the signal metrics: accumulated while simulating
#: (``"fused"``, :mod:`core.simulation.fused`) or from stored trajectories (``"trajectory"``).
EvalPath = Literal["fused", "trajectory"]
#: The path for one loop (a displayed response, one design's spec check): measured
#: faster than the fused one below about 16 loops (1 loop: 2.0 vs 3.8 ms on the
#: quarter-car step, 8.0 vs 24.7 ms on the half-car bump road, every metric).
SINGLE_LOOP_PATH: EvalPath = "trajectory"

#: ``(A, B, C, D, w, dt) -> Y``: how a batch of linear systems is simulated
#: (:func:`core.numerics.foh.foh_trajectories`; the slow reference passes python-control's).
Simulator = Callable[
    [np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float], np.ndarray
]


def cost_weight_vector(w: CostWeights) -> Array:
    """The weights of :data:`COST_OUTPUTS` as an array."""
    return np.array([w.q1_force, w.q2_position, w.q3_velocity])


def time_axis(grid: TimeGrid) -> Array:
    """The sample times ``k dt`` of a grid (``grid.n_points`` of them)."""
    t: Array = np.arange(grid.n_points, dtype=np.float64) * np.float64(grid.dt_s)
    return t


def finite_or_none(x: float) -> float | None:
    """``x`` as a float, or None when it is NaN or infinite (JSON has neither).

    Examples
    --------
    >>> finite_or_none(1.5), finite_or_none(float("inf"))
    (1.5, None)
    """
    x = float(x)
    return x if math.isfinite(x) else None


def dc_gain(cl: ClosedLoop) -> Array:
    """Steady-state gain ``D - C A^-1 B`` of stable closed loops, (p, m) or (N, p, m)."""
    out: Array = cl.D - cl.C @ np.linalg.solve(cl.A, cl.B)
    return out


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Every metric of a batch of closed loops on one road.

    Attributes
    ----------
    t : ndarray, shape (T,)
    road : ndarray, shape (T, m)
    values : dict of str to ndarray (N,)
        Each computed metric (keys of :data:`core.simulation.metric_registry.METRICS`):
        ``nan`` where it does not apply (a loop that was not simulated), ``inf``
        for a settling time beyond the horizon or a lift-off that never
        happens.
    stable : ndarray of bool, shape (N,)
    poles : ndarray of complex, shape (N, n)
        Closed-loop poles, sorted by real part (slowest first).
    outputs : dict of str to ndarray (N, T)
        The trajectories asked for (``keep``); ``nan`` rows for loops that
        were not simulated.
    simulated : ndarray of bool, shape (N,)
        Loops that were simulated.
    weighted : dict of str to ndarray (N, T)
        The exact ISO 2631-1 Wk-weighted trajectories of kept acceleration
        outputs whose Wk metrics were computed.
    """

    t: Array
    road: Array
    values: dict[str, Array]
    stable: npt.NDArray[np.bool_]
    poles: npt.NDArray[np.complex128]
    outputs: dict[str, Array] = field(default_factory=dict)
    simulated: npt.NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    weighted: dict[str, Array] = field(default_factory=dict)

    @property
    def size(self) -> int:
        """Number of loops ``N``."""
        return int(self.stable.size)

    def row(self, i: int, keys: Sequence[str] | None = None) -> dict[str, float | None]:
        """Loop ``i``'s metrics as JSON-able floats (``None`` for NaN, inf or not computed).

        ``keys`` (default: the computed ones) fixes which and in what order.
        """
        names = list(self.values) if keys is None else keys
        return {k: finite_or_none(self.values[k][i]) if k in self.values else None for k in names}

    def column(self, key: str) -> Array:
        """One metric over the batch (NaN where it was not computed)."""
        v = self.values.get(key)
        return np.full(self.size, np.nan) if v is None else v


# --------------------------------------------------------------------------- step metrics
def _step_metrics(
    t: Array, y: Array, y_final: Array, reference: float, keys: Collection[str]
) -> dict[str, Array]:
    """Step characteristics ``keys`` of body positions ``y`` (N, T) on a step of ``reference``.

    ``y_final`` (N,) are the exact final values. See :mod:`core.simulation.metric_registry`
    for the definitions (relative to the reference; ``..._final`` relative to
    ``y_final``). Only the characteristics asked for are computed.
    """
    h = float(reference)
    ah = abs(h)
    N = y.shape[0]
    yf = np.asarray(y_final, dtype=float).reshape(-1)
    sgn = np.where(yf < 0, -1.0, 1.0)
    af = np.abs(yf)
    out: dict[str, Array] = {}
    # y times a sign of +1 is y: the copies are skipped then (the usual positive step)
    signed = y if np.all(sgn > 0) else y * sgn[:, None]
    if "body_position_overshoot_pct" in keys:
        peak_ref = np.max(y if math.copysign(1.0, h) > 0 else -y, axis=1)
        out["body_position_overshoot_pct"] = np.maximum(0.0, (peak_ref - ah) / ah) * 100.0
    if "body_position_settling_time_s" in keys:
        out["body_position_settling_time_s"] = last_exit(
            t, y, np.full(N, h), np.full(N, SETTLING_BAND * ah)
        )
    if "body_position_settling_time_final_s" in keys:
        band_f = SETTLING_BAND * np.where(af > 0, af, np.max(np.abs(y), axis=1))
        out["body_position_settling_time_final_s"] = last_exit(t, y, yf, band_f)
    if set(keys) & {"body_position_overshoot_final_pct", "body_position_peak_time_s"}:
        kpk = np.argmax(signed, axis=1)
        peak_f = signed[np.arange(N), kpk]
        safe = np.where(af > 0, af, 1.0)
        out["body_position_overshoot_final_pct"] = np.where(
            af > 0, np.maximum(0.0, (peak_f - af) / safe) * 100.0, 0.0
        )
        out["body_position_peak_time_s"] = t[kpk]
    if "body_position_rise_time_s" in keys:
        out["body_position_rise_time_s"] = first_crossing(t, signed, 0.9 * af) - first_crossing(
            t, signed, 0.1 * af
        )
    out["body_position_final_m"] = yf
    return {k: v for k, v in out.items() if k in keys}


# --------------------------------------------------------------------------- reductions
def _tyre_index(model: StateSpaceModel, output: str) -> int:
    tyres = [n for n in model.output_names if n.startswith("tyre_deflection")]
    return tyres.index(output)


def _needed_outputs(model: StateSpaceModel, keys: Collection[str], step: bool) -> list[str]:
    """The model outputs the non-loop metrics ``keys`` need, in model order."""
    return list(_needed(model.output_names, tuple(keys), step))


@lru_cache(maxsize=256)
def _needed(names: tuple[str, ...], keys: tuple[str, ...], step: bool) -> tuple[str, ...]:
    """:func:`_needed_outputs` of a model with outputs ``names``, once per set of keys."""
    need: set[str] = set()
    for k in keys:
        m = METRICS[k]
        if m.applies == "loop" or not m.output or (step and k == "cost_j_s"):
            continue  # J on a step is in closed form
        need.add(m.output)
        if m.signal == "power":
            need.add("working_space_rate")
        if m.signal == "tyre_load_worst":
            need |= {n for n in names if n.startswith("tyre_deflection")}
        if m.signal == "cost":
            need |= set(COST_OUTPUTS)
    return tuple(n for n in names if n in need)


def reduce_outputs(
    model: StateSpaceModel | None,
    keys: Collection[str],
    t: Array,
    outputs: dict[str, Array],
    *,
    reference: float | None,
    final: dict[str, Array] | None,
    weights: CostWeights,
    weighted: dict[str, Array] | None = None,
    block: tuple[Array, Sequence[str]] | None = None,
) -> dict[str, Array]:
    """The signal metrics ``keys`` of trajectories ``outputs`` (each (N, T)).

    Parameters
    ----------
    model : StateSpaceModel or None
        For the tyre stiffnesses and static loads (not needed for other metrics).
    keys : collection of str
        Metric keys. Of the loop metrics only the steady-state error is
        computed here, from ``final`` on a road step; the dominant pole and
        the closed-form J are left to :func:`evaluate`.
    t : ndarray (T,)
    outputs : dict of str to ndarray (N, T)
        Every output the keys need.
    reference : float or None
        The road step height, on a road step.
    final : dict of str to ndarray (N,), optional
        Final values of the outputs on a road step (deviations from them
        enter J; the body position's sets the step metrics).
    weights : CostWeights
    weighted : dict of str to ndarray (N, T), optional
        Wk-weighted versions of acceleration outputs; those not given are
        weighted from their samples (:func:`core.simulation.comfort.weight_wk`).
    block : tuple of ndarray (N, P, T) and P output names, optional
        The same outputs as one array (a simulation's): the peaks and RMS
        values of all its rows are then taken in one pass each, the same
        values as row by row (worth it for one loop, where most rows are read
        and a call costs more than its arithmetic).

    Returns
    -------
    dict of str to ndarray (N,)
    """
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    out: dict[str, Array] = {}
    keyset = set(keys)
    if (
        reference is not None
        and final is not None
        and any(METRICS[k].applies == "step" for k in keyset)
    ):
        out.update(
            _step_metrics(t, outputs["body_position"], final["body_position"], reference, keyset)
        )
    ess = "body_position_steady_state_error_pct"
    if ess in keyset and reference is not None and final is not None:
        out[ess] = np.abs(reference - final["body_position"]) / abs(reference) * 100.0
    sigs = _Signals(model, t, outputs, weighted, block)
    for k in keyset:
        m = METRICS[k]
        if m.applies != "any" or k in out:
            continue
        if m.signal == "cost":
            if k == "cost_j_s" and reference is not None:
                continue  # closed form in evaluate()
            wv = cost_weight_vector(weights)
            integrand = np.zeros_like(outputs[COST_OUTPUTS[0]])
            for wi, name in zip(wv, COST_OUTPUTS, strict=True):
                dev = outputs[name]
                if final is not None:
                    dev = dev - final[name][:, None]
                integrand = integrand + wi * dev**2
            out[k] = np.asarray(np.trapezoid(integrand, dx=dt, axis=-1))
            continue
        if m.signal.startswith("tyre_load") and model is None:
            raise ScenarioError(f"{k}: tyre loads need the model (its tyres)")
        if m.signal == "tyre_load_worst":
            assert model is not None
            tyres = [n for n in model.output_names if n.startswith("tyre_deflection")]
            out[k] = np.max(np.stack([sigs.stat(f"tyre_load:{n}", "rms") for n in tyres]), axis=0)
            continue
        if m.stat.startswith("wk_"):
            out[k] = sigs.wk_stat(SIGNALS[m.signal].output, m.stat)
        elif m.stat in _PLAIN_STATS:
            out[k] = sigs.stat(m.signal, m.stat)
        else:  # pragma: no cover - the registry has no other statistic
            raise ScenarioError(f"no reduction for the statistic {m.stat!r}")
    return out


#: Statistics of a signal :class:`_Signals` computes (the Wk ones apart).
_PLAIN_STATS = frozenset({"peak", "rms", "max", "mean", "mean_positive", "liftoff_time"})


class _Signals:
    """The signals of one :func:`reduce_outputs` call and their statistics, each computed once.

    Several metrics read one signal (a tyre load has five, the weighted body
    acceleration five) and several read one statistic (the Wk crest factor
    is the weighted peak over the weighted RMS); each is computed on first
    use with the same arithmetic as alone, so the values do not depend on
    which other metrics are asked for.
    """

    def __init__(
        self,
        model: StateSpaceModel | None,
        t: Array,
        outputs: dict[str, Array],
        weighted: dict[str, Array] | None,
        block: tuple[Array, Sequence[str]] | None = None,
    ) -> None:
        self.model, self.t, self.outputs, self.weighted = model, t, outputs, weighted
        self.block = block
        self.dt = float(t[1] - t[0]) if t.size > 1 else 1.0
        self.duration = self.dt * (t.size - 1)
        self._signals: dict[str, Array] = {}
        self._stats: dict[tuple[str, str], Array] = {}
        self._block_stats: dict[str, Array] = {}

    def _block_row(self, name: str) -> int | None:
        """The row of :attr:`block` that is signal ``name`` unscaled, if any."""
        sig = SIGNALS.get(name)
        if self.block is None or sig is None or sig.scale != 1.0:
            return None
        if name == "power" or name.startswith("tyre_load"):
            return None  # derived signals
        names = self.block[1]
        return names.index(sig.output) if sig.output in names else None

    def signal(self, name: str) -> Array:
        """Signal ``name`` (a registry signal, or ``tyre_load:<output>``), (N, T)."""
        y = self._signals.get(name)
        if y is None:
            y = self._signal(name)
            self._signals[name] = y
        return y

    def _signal(self, name: str) -> Array:
        if name.startswith("tyre_load:"):
            assert self.model is not None
            output = name.removeprefix("tyre_load:")
            return _tyre_load(self.model, output, self.outputs[output])
        if name == "power":
            out: Array = self.outputs["actuator_force"] * self.outputs["working_space_rate"]
            return out
        sig = SIGNALS[name]
        if sig.name.startswith("tyre_load"):
            return self.signal(f"tyre_load:{sig.output}")
        y = self.outputs[sig.output]
        return y if sig.scale == 1.0 else y * sig.scale  # x * 1.0 is x: skip the copy

    def stat(self, name: str, stat: str) -> Array:
        """Statistic ``stat`` (peak, rms, max, mean, mean_positive, liftoff_time) of a signal."""
        key = (name, stat)
        v = self._stats.get(key)
        row = self._block_row(name) if v is None and stat in ("peak", "rms") else None
        if row is not None:
            assert self.block is not None
            whole = self._block_stats.get(stat)
            if whole is None:  # per row, bit for bit as one row alone (pairwise sums by row)
                Y = self.block[0]
                whole = np.max(np.abs(Y), axis=-1) if stat == "peak" else rms(Y, self.dt)
                self._block_stats[stat] = whole
            v = whole[:, row]
            self._stats[key] = v
        if v is None:
            y = self.signal(name)
            dt = self.dt
            if stat == "peak":
                v = np.max(np.abs(y), axis=-1)
            elif stat == "rms":
                v = rms(y, dt)
            elif stat == "max":
                v = np.max(y, axis=-1)
            elif stat == "mean":
                v = np.asarray(np.trapezoid(y, dx=dt, axis=-1)) / self.duration
            elif stat == "mean_positive":
                v = np.asarray(np.trapezoid(np.maximum(y, 0.0), dx=dt, axis=-1)) / self.duration
            else:  # liftoff_time
                v = first_crossing(self.t, y, np.ones(y.shape[0]))
            self._stats[key] = v
        return v

    def wk_stat(self, output: str, stat: str) -> Array:
        """ISO 2631-1 statistic ``stat`` of ``output`` weighted by Wk
        (:mod:`core.simulation.comfort`)."""
        key = (f"wk:{output}", stat)
        v = self._stats.get(key)
        if v is not None:
            return v
        if stat == "wk_crest":
            peak, a_rms = self.wk_stat(output, "wk_peak"), self.wk_stat(output, "wk_rms")
            v = np.where(a_rms > 0, peak / np.where(a_rms > 0, a_rms, 1.0), np.nan)
        else:
            v = _wk_stat(stat, self._weighted(output), self.dt)
        self._stats[key] = v
        return v

    def _weighted(self, output: str) -> Array:
        aw = None if self.weighted is None else self.weighted.get(output)
        if aw is None:
            y = self.signal(_WK_SIGNAL[output])
            aw = np.stack([weight_wk(np.ascontiguousarray(row), self.dt) for row in y])
            if self.weighted is not None:
                self.weighted[output] = aw
        return aw


#: The registry signal of each output a Wk statistic weights.
_WK_SIGNAL = {
    SIGNALS[m.signal].output: m.signal for m in METRICS.values() if m.stat.startswith("wk_")
}


def _wk_stat(stat: str, aw: Array, dt: float) -> Array:
    """ISO 2631-1 statistics of weighted signals ``aw`` (N, T) (:mod:`core.simulation.comfort`)."""
    if stat == "wk_rms":
        return rms(aw, dt)
    if stat == "wk_peak":
        out: Array = np.max(np.abs(aw), axis=-1)
        return out
    if stat == "wk_vdv":
        # the fourth power as a squared square: exact to an ulp, and numpy's pow for ** 4
        # costs 60 ns an element (0.3 ms for 5 s on 1 ms), the squares 0.5 ns
        vdv: Array = np.asarray(np.trapezoid(np.square(np.square(aw)), dx=dt, axis=-1)) ** 0.25
        return vdv
    # (wk_crest is the ratio of the two above: _Signals.wk_stat)
    # wk_mtvv: the largest 1 s running RMS (as core.simulation.comfort.running_rms), none below 1 s
    m = round(MTVV_WINDOW_S / dt)
    if m < 1 or m > aw.shape[-1] - 1:
        return np.full(aw.shape[0], np.nan)
    sq = aw**2
    cum = np.concatenate(
        [np.zeros((aw.shape[0], 1)), np.cumsum(0.5 * (sq[:, 1:] + sq[:, :-1]) * dt, axis=1)], axis=1
    )
    mtvv: Array = np.sqrt(np.maximum(cum[:, m:] - cum[:, :-m], 0.0).max(axis=1) / (m * dt))
    return mtvv


def _tyre_load(model: StateSpaceModel, output: str, deflection: Array) -> Array:
    """Spring part of the dynamic tyre load over the static load (> 0: unloading)."""
    i = _tyre_index(model, output)
    out: Array = model.tyre_stiffness[i] * deflection / model.static_tyre_loads_n[i]
    return out


# --------------------------------------------------------------------------- the kernel
@lru_cache(maxsize=64)
def _uncontrollable(model: StateSpaceModel) -> tuple[complex, ...]:
    """Modes the actuator cannot move (PBH), cached per model object."""
    return tuple(controllability(model).defective_modes)


def _dominant_real(model: StateSpaceModel, poles: npt.NDArray[np.complex128]) -> Array:
    """Largest real part over the poles, leaving out the uncontrollable modes."""
    re = poles.real.copy()
    for s in _uncontrollable(model):
        hit = np.abs(poles - s) <= 1e-6 * max(abs(s), 1.0)
        re[hit] = -np.inf
    out: Array = np.max(re, axis=1)
    return out


def _batched(cl: ClosedLoop) -> ClosedLoop:
    if cl.A.ndim == 3:
        return cl
    return ClosedLoop(A=cl.A[None], B=cl.B[None], C=cl.C[None], D=cl.D[None])


#: Step characteristics the fused path tracks while simulating.
_FUSED_STEP = frozenset(
    {
        "body_position_overshoot_pct",
        "body_position_overshoot_final_pct",
        "body_position_settling_time_s",
        "body_position_rise_time_s",
        "body_position_peak_time_s",
        "body_position_final_m",
    }
)
#: Signal statistics the fused path accumulates (the others need the whole signal).
_FUSED_STATS = frozenset({"peak", "rms", "max", "wk_rms", "wk_peak", "wk_crest"})


def _fused(key: str, step: bool) -> bool:
    """Whether the fused path computes ``key`` from its running statistics."""
    m = METRICS[key]
    if m.signal == "cost":
        return not step  # on a step: J in closed form, the horizon J needs the final value
    if m.applies == "step":
        return key in _FUSED_STEP
    if m.signal == "power":
        return False  # a product of two outputs
    return m.stat in _FUSED_STATS


class _TrajectoryPass:
    """Simulate every needed output in full, then reduce (:func:`reduce_outputs`)."""

    def __init__(
        self,
        model: StateSpaceModel,
        keys: Sequence[str],
        keep: Sequence[str],
        step: bool,
        weights: CostWeights,
        simulator: Simulator,
    ) -> None:
        self.model, self.keys, self.weights, self.simulator = model, list(keys), weights, simulator
        names = _needed_outputs(model, keys, step)
        names += [o for o in keep if o not in names]
        if (
            step
            and "body_position" not in names
            and any(METRICS[k].applies == "step" for k in keys)
        ):
            names.append("body_position")
        self.names = names
        self.rows = [model.output_index(o) for o in names]
        wk = [SIGNALS[METRICS[k].signal].output for k in keys if METRICS[k].stat.startswith("wk_")]
        self.wk_rows = [model.output_index(o) for o in dict.fromkeys(wk)]

    def chunks(self, todo: npt.NDArray[np.int64], T: int) -> list[npt.NDArray[np.int64]]:
        per = (len(self.rows) + len(self.wk_rows)) * T * 8
        size = max(1, int(_CHUNK_BYTES // max(per, 1)))
        return [todo[i : i + size] for i in range(0, todo.size, size)]

    def run(
        self,
        cl: ClosedLoop,
        idx: npt.NDArray[np.int64],
        w: Array,
        t: Array,
        dt: float,
        reference: float | None,
        final: dict[str, Array] | None,
    ) -> tuple[dict[str, Array], dict[str, Array], dict[str, Array]]:
        A, B, C, D = cl.A[idx], cl.B[idx], cl.C[idx], cl.D[idx]
        if self.wk_rows:
            Aa, Ba, Ca, Da = wk_cascade(A, B, C, D, self.wk_rows, self.rows)
            Y = self.simulator(Aa, Ba, Ca, Da, w, dt)
        else:
            Y = self.simulator(A, B, C[:, self.rows], D[:, self.rows], w, dt)
        outs = {o: Y[:, j] for j, o in enumerate(self.names)}
        names = self.model.output_names
        weighted = {names[r]: Y[:, len(self.rows) + j] for j, r in enumerate(self.wk_rows)}
        red = reduce_outputs(
            self.model,
            self.keys,
            t,
            outs,
            reference=reference,
            final=final,
            weights=self.weights,
            weighted=weighted,
            # one loop: its rows' peaks and RMS values in one pass each (a row's call overhead
            # is most of its cost); a batch reduces only the rows its metrics read
            block=(Y[:, : len(self.rows)], self.names) if idx.size == 1 else None,
        )
        return red, outs, weighted


class _FusedPass:
    """Accumulate the statistics while simulating (:func:`core.simulation.fused.fused_statistics`).

    Only the outputs asked for and those a metric needs whole are kept; the
    metrics that need a whole signal are then reduced from them.
    """

    def __init__(
        self,
        model: StateSpaceModel,
        keys: Sequence[str],
        keep: Sequence[str],
        step: bool,
        weights: CostWeights,
        simulator: Simulator,
    ) -> None:
        self.model, self.weights, self.step = model, weights, step
        keys = [k for k in keys if not (step and k == "cost_j_s")]  # closed form in evaluate()
        self.fused_keys = [k for k in keys if _fused(k, step)]
        self.traj_keys = [k for k in keys if not _fused(k, step)]
        stat_names = _needed_outputs(model, self.fused_keys, step)
        if step and any(METRICS[k].applies == "step" for k in self.fused_keys):
            stat_names.append("body_position")
        traj = _needed_outputs(model, self.traj_keys, step)
        if step and any(METRICS[k].applies == "step" for k in self.traj_keys):
            traj.append("body_position")
        traj += list(keep)
        wanted = set(stat_names) | set(traj)
        self.names = [o for o in model.output_names if o in wanted]
        self.rows = [model.output_index(o) for o in self.names]
        self.traj_names = [o for o in self.names if o in set(traj)]
        wk_of = [
            SIGNALS[METRICS[k].signal].output for k in keys if METRICS[k].stat.startswith("wk_")
        ]
        self.wk_outputs = list(dict.fromkeys(wk_of))
        p = len(self.names)
        # whole weighted signals: for VDV and MTVV, and for kept accelerations (plots)
        whole_wk = {SIGNALS[METRICS[k].signal].output for k in self.traj_keys if "wk_" in k}
        whole_wk |= set(keep)
        self.keep_wk = [o for o in self.wk_outputs if o in whole_wk]
        self.keep_idx = [self.names.index(o) for o in self.traj_names] + [
            p + self.wk_outputs.index(o) for o in self.keep_wk
        ]
        # what the compiled loops track beyond the extremes: only what a metric reads
        self.indices = "body_position_peak_time_s" in self.fused_keys
        self.levels = "body_position_rise_time_s" in self.fused_keys

    def chunks(self, todo: npt.NDArray[np.int64], T: int) -> list[npt.NDArray[np.int64]]:
        per = len(self.keep_idx) * T * 8
        size = todo.size if per == 0 else max(1, int(_CHUNK_BYTES // per))
        return [todo[i : i + size] for i in range(0, todo.size, size)]

    def run(
        self,
        cl: ClosedLoop,
        idx: npt.NDArray[np.int64],
        w: Array,
        t: Array,
        dt: float,
        reference: float | None,
        final: dict[str, Array] | None,
    ) -> tuple[dict[str, Array], dict[str, Array], dict[str, Array]]:
        from core.simulation.fused import fused_statistics  # numba: loaded on first use

        n_idx = idx.size
        kw: dict[str, object] = {}
        yf = np.zeros(n_idx)
        if reference is not None and "body_position" in self.names:
            if final is not None:
                yf = np.nan_to_num(np.asarray(final["body_position"], dtype=float))
            h = float(reference)
            kw = {
                "step_row": self.names.index("body_position"),
                "center": np.full(n_idx, h),
                "band": np.full(n_idx, SETTLING_BAND * abs(h)),
            }
            if self.levels:
                kw["levels"] = np.stack([0.1 * np.abs(yf), 0.9 * np.abs(yf)], axis=1)
                kw["level_sign"] = np.where(yf < 0, -1.0, 1.0)
        st = fused_statistics(
            cl.A[idx],
            cl.B[idx],
            cl.C[idx][:, self.rows],
            cl.D[idx][:, self.rows],
            w,
            dt,
            wk_rows=[self.names.index(o) for o in self.wk_outputs],
            keep=self.keep_idx,
            indices=self.indices,
            **kw,  # type: ignore[arg-type]
        )
        kept = st.trajectories
        outs = {} if kept is None else {o: kept[:, j] for j, o in enumerate(self.traj_names)}
        weighted: dict[str, Array] = {}
        if kept is not None:
            offset = len(self.traj_names)
            weighted = {o: kept[:, offset + j] for j, o in enumerate(self.keep_wk)}
        red = self._from_stats(st, reference, yf, dt)
        if self.traj_keys:
            red.update(
                reduce_outputs(
                    self.model,
                    self.traj_keys,
                    t,
                    outs,
                    reference=reference,
                    final=final,
                    weights=self.weights,
                    weighted=dict(weighted),
                )
            )
        return red, outs, weighted

    def _from_stats(
        self, st: Any, reference: float | None, yf: Array, dt: float
    ) -> dict[str, Array]:
        """Fused metrics from the running statistics, as :func:`reduce_outputs` defines them."""
        out: dict[str, Array] = {}
        p = len(self.names)

        def col(name: str) -> int:
            return self.names.index(name)

        for k in self.fused_keys:
            m = METRICS[k]
            if m.signal == "cost":
                wv = cost_weight_vector(self.weights)
                sq = st.sq_integral
                terms = [wi * sq[:, col(o)] for wi, o in zip(wv, COST_OUTPUTS, strict=True)]
                out[k] = np.sum(terms, axis=0)
                continue
            if m.applies == "step":
                assert reference is not None
                out[k] = self._step(k, st, float(reference), yf, dt)
                continue
            if m.signal == "tyre_load_worst":
                tyres = [o for o in self.model.output_names if o.startswith("tyre_deflection")]
                out[k] = np.max(
                    np.stack([st.rms[:, col(o)] * self._tyre_factor(o) for o in tyres]), axis=0
                )
                continue
            sig = SIGNALS[m.signal]
            if m.stat.startswith("wk_"):
                j = p + self.wk_outputs.index(sig.output)
                peak, rms_ = st.peak_abs[:, j], st.rms[:, j]
                if m.stat == "wk_rms":
                    out[k] = rms_
                elif m.stat == "wk_peak":
                    out[k] = peak
                else:  # wk_crest
                    out[k] = np.where(rms_ > 0, peak / np.where(rms_ > 0, rms_, 1.0), np.nan)
                continue
            j = col(sig.output)
            scale = self._tyre_factor(sig.output) if m.signal.startswith("tyre_load") else sig.scale
            if m.stat == "peak":
                out[k] = st.peak_abs[:, j] * abs(scale)
            elif m.stat == "rms":
                out[k] = st.rms[:, j] * abs(scale)
            else:  # max (scale > 0)
                out[k] = st.max[:, j] * scale
        return out

    def _tyre_factor(self, output: str) -> float:
        i = _tyre_index(self.model, output)
        return float(self.model.tyre_stiffness[i] / self.model.static_tyre_loads_n[i])

    def _step(self, key: str, st: Any, h: float, yf: Array, dt: float) -> Array:
        j = self.names.index("body_position")
        mx, mn = st.max[:, j], st.min[:, j]
        ah, af = abs(h), np.abs(yf)
        if key == "body_position_overshoot_pct":
            top = mx if h >= 0 else -mn
            return np.asarray(np.maximum(0.0, (top - ah) / ah) * 100.0)
        if key == "body_position_overshoot_final_pct":
            top = np.where(yf >= 0, mx, -mn)
            safe = np.where(af > 0, af, 1.0)
            return np.where(af > 0, np.maximum(0.0, (top - af) / safe) * 100.0, 0.0)
        if key == "body_position_settling_time_s":
            return np.asarray(st.settling_time_s)
        if key == "body_position_rise_time_s":
            lt = st.level_time_s
            return np.asarray(lt[:, 1] - lt[:, 0])
        if key == "body_position_peak_time_s":
            return np.asarray(np.where(yf >= 0, st.argmax[:, j], st.argmin[:, j]) * dt)
        return np.asarray(yf)  # body_position_final_m


#: Recent road samples: a GA asks for the same road on the same grid every generation.
_ROADS: LRU[tuple[object, ...], Array] = LRU(8)


def _road_samples(road: Road, grid: TimeGrid, positions: tuple[float, ...]) -> Array:
    """The road at every axle on ``grid``, (T, m), read-only; the last 8 are kept."""

    def compute() -> Array:
        w = road_profile(road, time_axis(grid), positions)
        w.flags.writeable = False
        return w

    key = (type(road).__qualname__, road.model_dump_json(), grid.duration_s, grid.dt_s, positions)
    return _ROADS.get_or_compute(key, compute)


def _select(model: StateSpaceModel, metrics: Collection[str] | None, step: bool) -> list[str]:
    available = metrics_for_outputs(model.output_names, step=step)
    if metrics is None:
        return list(available)
    unknown = [k for k in metrics if k not in METRICS]
    if unknown:
        raise ScenarioError(f"metrics: unknown {unknown[0]!r}; known: {sorted(METRICS)}")
    return [k for k in metrics if k in available]


def evaluate(
    model: StateSpaceModel,
    loops: ClosedLoop,
    road: Road,
    grid: TimeGrid,
    *,
    weights: CostWeights | None = None,
    metrics: Collection[str] | None = None,
    keep: Sequence[str] = (),
    simulate_unstable: bool = False,
    path: EvalPath = "fused",
    simulator: Simulator = foh_trajectories,
    poles: CArray | None = None,
) -> Evaluation:
    """Simulate closed loops of ``model`` on ``road`` and compute their metrics.

    Parameters
    ----------
    model : StateSpaceModel
        Gives the output names, tyres and axle positions (every loop shares them).
    loops : ClosedLoop
        One loop or a batch (leading axis N), e.g. from
        :func:`core.models.loop.close_loops`.
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
    weights : CostWeights, optional
        Evaluation weights of J (defaults of :class:`CostWeights`).
    metrics : collection of str, optional
        The keys to compute (default: every metric that applies to this
        vehicle and road). Keys that do not apply are left out.
    keep : sequence of str
        Outputs whose trajectories are returned.
    simulate_unstable : bool
        Also simulate unstable loops (a single response shown to a user);
        by default they are not simulated and their metrics are NaN.
    path : {"fused", "trajectory"}
        ``"fused"`` (default): the statistics are accumulated while simulating
        (:func:`core.simulation.fused.fused_statistics`) and only the trajectories that are
        asked for, or that a metric needs whole (power, VDV, MTVV, a lift-off
        time, ...), are kept: memory does not grow with the horizon for the
        GA and the studies. ``"trajectory"``: every needed output is
        simulated in full and reduced afterwards. Both give the same numbers
        (tested to 1e-9 relative).
    simulator : callable
        ``(A, B, C, D, w, dt) -> Y`` for a batch, for the trajectory path
        (default :func:`core.numerics.foh.foh_trajectories`; the reference passes
        python-control's).
    poles : ndarray of complex, shape (N, n), optional
        The loops' closed-loop poles when the caller has them already (the
        batched LQR does); computed here otherwise.

    Returns
    -------
    Evaluation

    Raises
    ------
    ScenarioError
        An unknown metric or output.
    SimulationError
        A simulated response that diverged.

    Examples
    --------
    >>> from core.models.loop import closed_loop
    >>> from core.design.methods import passive
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> grid = TimeGrid(duration_s=5, dt_s=1e-3)
    >>> ev = evaluate(m, closed_loop(m, passive(m).K), StepRoad(), grid)
    >>> round(float(ev.values["body_position_overshoot_pct"][0]), 2)  # Table 3 open loop
    29.43
    """
    weights = weights or CostWeights()
    cl = _batched(loops)
    N, n, _ = cl.A.shape
    t = time_axis(grid)
    w = _road_samples(road, grid, tuple(model.axle_positions_m))
    step = isinstance(road, StepRoad)
    keys = _select(model, metrics, step)
    for name in keep:
        model.output_index(name)
    finite = np.all(np.isfinite(cl.A), axis=(1, 2)) & np.all(np.isfinite(cl.B), axis=(1, 2))
    given = poles
    poles = np.full((N, n), np.nan + 0j)
    if np.any(finite):
        pf = np.linalg.eigvals(cl.A[finite]) if given is None else given.reshape(N, n)[finite]
        poles[finite] = np.take_along_axis(pf, np.argsort(-pf.real, axis=1, kind="stable"), axis=1)
    stable = finite & is_stable(poles, axis=1)
    table = np.full((len(keys), N), np.nan)  # one allocation; each metric a row of it
    values = {k: table[i] for i, k in enumerate(keys)}
    if "dominant_pole_re_1_s" in values:
        values["dominant_pole_re_1_s"][finite] = _dominant_real(model, poles[finite])
    ib = model.output_index("body_position")
    final_all: Array | None = None
    if np.any(stable):
        dc = dc_gain(ClosedLoop(cl.A[stable], cl.B[stable], cl.C[stable], cl.D[stable]))
        if "body_position_steady_state_error_pct" in values:
            y_unit = dc[:, ib].sum(axis=-1)  # a unit step on every axle
            values["body_position_steady_state_error_pct"][stable] = np.abs(1.0 - y_unit) * 100.0
        if step:
            final_all = np.full((N, len(model.output_names)), np.nan)
            final_all[stable] = dc @ w[0]
    sim_keys = [k for k in keys if METRICS[k].applies != "loop"]
    todo = np.flatnonzero(finite if simulate_unstable else stable)
    run = (
        _TrajectoryPass
        if (path == "trajectory" or simulator is not foh_trajectories)
        else _FusedPass
    )
    pass_ = run(model, sim_keys, keep, step, weights, simulator)
    kept: dict[str, Array] = {}
    kept_w: dict[str, Array] = {}
    simulated = np.zeros(N, dtype=bool)
    if todo.size and (pass_.names or keep):
        reference = road.amplitude_m if isinstance(road, StepRoad) else None
        for idx in pass_.chunks(todo, t.size):
            final = None
            if final_all is not None:
                final = {o: final_all[idx, model.output_index(o)] for o in model.output_names}
            red, outs, weighted = pass_.run(cl, idx, w, t, grid.dt_s, reference, final)
            ok = stable[idx]
            for k, v in red.items():
                if METRICS[k].applies == "loop":
                    continue  # from the DC gain above
                if METRICS[k].applies == "step":
                    v = np.where(ok, v, np.nan)  # no final value without stability
                values[k][idx] = v
            whole = idx.size == N  # every loop in this pass: its arrays as they are
            for o in keep:
                if whole:
                    kept[o] = outs[o]
                else:
                    kept.setdefault(o, np.full((N, t.size), np.nan))[idx] = outs[o]
                if o in weighted:
                    if whole:
                        kept_w[o] = weighted[o]
                    else:
                        kept_w.setdefault(o, np.full((N, t.size), np.nan))[idx] = weighted[o]
            simulated[idx] = True
    for o in keep:
        if o not in kept:  # nothing simulated
            kept[o] = np.full((N, t.size), np.nan)
    if step and "cost_j_s" in values and np.any(stable):
        idx = np.flatnonzero(stable)
        cost_rows = [model.output_index(o) for o in COST_OUTPUTS]
        e0 = np.linalg.solve(cl.A[idx], (cl.B[idx] @ w[0])[..., None])[..., 0]  # = -x~(inf)
        values["cost_j_s"][idx] = quadratic_cost_from_state(
            cl.A[idx], cl.C[idx][:, cost_rows], cost_weight_vector(weights), e0
        )
    return Evaluation(
        t=t,
        road=w,
        values=values,
        stable=stable,
        poles=poles,
        outputs=kept,
        simulated=simulated,
        weighted=kept_w,
    )


def evaluate_columns(
    model: StateSpaceModel,
    loops: ClosedLoop,
    road: Road,
    grid: TimeGrid,
    keys: Sequence[str],
    *,
    weights: CostWeights | None = None,
) -> tuple[dict[str, Array], npt.NDArray[np.bool_]]:
    """The metric columns ``keys`` of a batch, a numerically diverging member isolated.

    :func:`evaluate` fails the whole batch when any member's response
    diverges (stable poles, but a response beyond the divergence bound: gains
    of 1e8, a parameter changed by -99.99 %). Here such a batch is split in
    halves until the diverging members are alone; they get NaN metrics and
    count as not stable. Studies over many plants or gains use this, so that
    one extreme case is reported as such instead of failing the study.

    Returns
    -------
    values : dict of str to ndarray (N,)
    stable : ndarray of bool (N,)
    """
    cl = _batched(loops)
    N = cl.A.shape[0]
    try:
        with np.errstate(all="ignore"):
            ev = evaluate(model, cl, road, grid, weights=weights, metrics=keys)
        return {k: ev.column(k) for k in keys}, ev.stable
    except SimulationError:
        if N == 1:
            return {k: np.full(1, np.nan) for k in keys}, np.zeros(1, dtype=bool)
        h = N // 2
        halves = (slice(None, h), slice(h, None))
        loops_of = [ClosedLoop(cl.A[s], cl.B[s], cl.C[s], cl.D[s]) for s in halves]
        parts = [evaluate_columns(model, lp, road, grid, keys, weights=weights) for lp in loops_of]
        values = {k: np.concatenate([p[0][k] for p in parts]) for k in keys}
        return values, np.concatenate([p[1] for p in parts])


def lift_off_warnings(model: StateSpaceModel, values: dict[str, float | None]) -> list[str]:
    """One warning per tyre whose dynamic unloading exceeds its static load.

    The linear model cannot leave the ground; the warning says where the
    real tyre would. ``values`` is one loop's metrics (:meth:`Evaluation.row`).
    """
    out: list[str] = []
    tyres = [n for n in model.output_names if n.startswith("tyre_deflection")]
    for n, load in zip(tyres, model.static_tyre_loads_n, strict=True):
        sfx = n.removeprefix("tyre_deflection")
        when = values.get(f"tyre_load{sfx}_liftoff_time_s")
        peak = values.get(f"tyre_load{sfx}_max_rel")
        if when is None or peak is None:
            continue
        axle = sfx.strip("_") or "front"
        out.append(
            f"{axle} tyre would lift off at t = {when:.3f} s (dynamic unloading "
            f"{peak * load / 1e3:.1f} kN > static load {load / 1e3:.1f} kN); the linear model "
            "does not show lift-off"
        )
    return out
