"""Actuator demand (force and power) and force saturation.

Power is ``P = f_a * d(working space)/dt``: the actuator pushes ``+f_a``
on the body and ``-f_a`` on the axle, so ``P > 0`` when it delivers energy
to the suspension (motoring) and ``P < 0`` when it absorbs it.

A force limit ``|u| <= L`` makes the loop nonlinear. :func:`saturated_response`
first simulates the linear closed loop exactly (as
:func:`core.simulation.response.simulate`); up to the first sample where the commanded
force exceeds ``L`` that *is* the limited response. From the sample before
it, the state is stepped one sample at a time:

- while the force command is within the limit at both ends of a step, the
  step is the closed loop's exact first-order-hold step (the linear
  discretisation, unchanged);
- otherwise the step is the open-loop plant's exact first-order-hold step
  with the applied force ``u = clip(-K x, -L, L)`` linear between its value
  at the start and a predicted value at the end (predictor: the force held;
  corrector: the force at the predicted end state). While the force stays
  on the limit it is constant and the step is exact; only the steps that
  enter or leave saturation carry an ``O(dt^2)`` error.

So a limit the force never reaches gives exactly the linear result, and a
limit that is reached gives a second-order accurate solution of the
saturated system. The limit is checked at the samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.base.errors import ScenarioError, SimulationError
from core.models.loop import StateFeedback, check_gain, closed_loop
from core.models.model import StateSpaceModel
from core.models.params import CostWeights, StepRoad, TimeGrid
from core.models.roads import Road, road_profile
from core.numerics.foh import discretize_foh, foh_trajectories
from core.numerics.stability import is_stable
from core.simulation.evaluation import dc_gain, finite_or_none, reduce_outputs, time_axis
from core.simulation.response import Response

__all__ = [
    "COMPARED_METRICS",
    "MAX_FORCE_LIMIT",
    "ActuatorDemand",
    "SaturatedResponse",
    "SaturationReport",
    "actuator_demand",
    "demand_of_response",
    "saturated_response",
    "saturation_study",
]

Array = npt.NDArray[np.float64]

#: Largest force limit accepted [N].
MAX_FORCE_LIMIT = 1e9

#: Metrics compared with and without the limit (keys of :mod:`core.simulation.metric_registry`).
COMPARED_METRICS = (
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "body_position_steady_state_error_pct",
    "cost_j_horizon_s",
    "body_accel_rms_m_s2",
    "body_accel_wk_rms_m_s2",
    "working_space_peak_m",
    "tyre_deflection_peak_m",
    "force_peak_n",
    "force_rms_n",
    "power_peak_w",
)

#: The force and power metrics of :class:`ActuatorDemand`.
DEMAND_METRICS = (
    "force_peak_n",
    "force_rms_n",
    "power_peak_w",
    "power_rms_w",
    "power_mean_w",
    "power_mean_positive_w",
)


@dataclass(frozen=True)
class ActuatorDemand:
    """Force and power an actuator must deliver over a response.

    Attributes
    ----------
    values : dict of str to float
        :data:`DEMAND_METRICS` (``power_mean_positive_w``: the average power
        it must supply; ``power_mean_w`` > 0: it supplies energy on average).
    energy_supplied_j, energy_absorbed_j : float
        ``int max(P, 0) dt`` and ``int max(-P, 0) dt``.
    """

    values: dict[str, float]
    energy_supplied_j: float
    energy_absorbed_j: float

    def to_json(self) -> dict[str, float]:
        """Plain dict."""
        return {
            **self.values,
            "energy_supplied_j": self.energy_supplied_j,
            "energy_absorbed_j": self.energy_absorbed_j,
        }


def actuator_demand(
    force_n: npt.ArrayLike, working_space_rate_m_s: npt.ArrayLike, dt: float
) -> ActuatorDemand:
    """Force and power figures from sampled force and working-space rate.

    Parameters
    ----------
    force_n, working_space_rate_m_s : array_like, shape (T,)
        On the grid ``t_k = k dt``.
    dt : float
        Sample interval [s].

    Raises
    ------
    ScenarioError
        Signals of different or too short lengths, non-finite samples, bad ``dt``.

    Examples
    --------
    >>> d = actuator_demand([0.0, 100.0, 100.0], [1.0, 1.0, -1.0], 0.1)
    >>> d.values["force_peak_n"], d.values["power_peak_w"]
    (100.0, 100.0)
    """
    f = np.asarray(force_n, dtype=float).reshape(-1)
    v = np.asarray(working_space_rate_m_s, dtype=float).reshape(-1)
    if f.shape != v.shape or f.size < 2:
        raise ScenarioError("force_n and working_space_rate_m_s need the same length, >= 2")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(v))):
        raise ScenarioError("force_n and working_space_rate_m_s must be finite")
    if not (math.isfinite(dt) and dt > 0):
        raise ScenarioError(f"dt must be finite and > 0 s, got {dt}")
    t: Array = np.arange(f.size, dtype=np.float64) * dt
    red = reduce_outputs(
        None,
        DEMAND_METRICS,
        t,
        {"actuator_force": f[None], "working_space_rate": v[None]},
        reference=None,
        final=None,
        weights=CostWeights(),
    )
    values = {k: float(red[k][0]) for k in DEMAND_METRICS}
    duration = dt * (f.size - 1)
    net = values["power_mean_w"] * duration
    supplied = values["power_mean_positive_w"] * duration
    return ActuatorDemand(
        values=values, energy_supplied_j=supplied, energy_absorbed_j=supplied - net
    )


def demand_of_response(response: Response) -> ActuatorDemand:
    """:func:`actuator_demand` of a :class:`core.simulation.response.Response`."""
    dt = float(response.t[1] - response.t[0])
    return actuator_demand(
        response.outputs["actuator_force"], response.outputs["working_space_rate"], dt
    )


@dataclass(frozen=True, eq=False)
class SaturatedResponse:
    """Time series of a simulation with a force limit.

    Attributes
    ----------
    t : ndarray (T,)
    road : ndarray (T, m)
    outputs : dict of str to ndarray (T,)
        Every model output, the actuator force being the applied (limited) one.
    units : dict of str to str
    force_limit_n : float
    commanded_force_n : ndarray (T,)
        ``-K x`` before the limit.
    saturated : ndarray of bool (T,)
        Samples where the command exceeds the limit.
    first_saturation_s : float or None
        The first sample at which the linear response's force exceeds the
        limit: from there on the limited response differs. ``None`` when the
        limit is never reached (the result is then the linear simulation,
        exactly).
    final_state : ndarray (n,)
        Shifted state ``x~`` at the last sample.
    """

    t: Array
    road: Array
    outputs: dict[str, Array]
    units: dict[str, str]
    force_limit_n: float
    commanded_force_n: Array
    saturated: npt.NDArray[np.bool_]
    first_saturation_s: float | None
    final_state: Array

    @property
    def fraction_saturated(self) -> float:
        """Share of the samples on the limit."""
        return float(np.mean(self.saturated))

    def to_json(self) -> dict[str, object]:
        """Plain dict: the time series as lists."""
        return {
            "t": self.t.tolist(),
            "road": self.road.tolist(),
            "outputs": {k: v.tolist() for k, v in self.outputs.items()},
            "units": dict(self.units),
            "force_limit_n": self.force_limit_n,
            "commanded_force_n": self.commanded_force_n.tolist(),
            "saturated": [bool(s) for s in self.saturated],
            "fraction_saturated": self.fraction_saturated,
            "first_saturation_s": self.first_saturation_s,
        }


def _check_limit(force_limit_n: float) -> float:
    if not (math.isfinite(force_limit_n) and 0 < force_limit_n <= MAX_FORCE_LIMIT):
        raise ScenarioError(
            f"force_limit_n must be in (0, {MAX_FORCE_LIMIT:g}] N, got {force_limit_n}"
        )
    return float(force_limit_n)


def _step_limited(
    model: StateSpaceModel,
    K: Array,
    w: Array,
    dt: float,
    limit: float,
    k_start: int,
    x_start: Array,
) -> Array:
    """States ``x~[k]`` for ``k >= k_start`` (rows), stepped as the module explains."""
    cl = closed_loop(model, K)
    Bo = np.hstack([model.B_u, model.B_w_shifted])
    Ad_c, Bd0_c, Bd1_c = (a[0] for a in discretize_foh(cl.A[None], cl.B[None], dt))
    Ad_o, Bd0_o, Bd1_o = (a[0] for a in discretize_foh(model.A[None], Bo[None], dt))
    ws = w[k_start:]
    T = ws.shape[0]
    g_cl = ws[:-1] @ Bd0_c.T + ws[1:] @ Bd1_c.T
    g_ol = ws[:-1] @ Bd0_o[:, 1:].T + ws[1:] @ Bd1_o[:, 1:].T
    b0, b1 = Bd0_o[:, 0], Bd1_o[:, 0]
    k_row = K[0]
    kw = ws @ (K @ model.B_wd)[0]  # K B_wd w at every sample
    X = np.empty((T, x_start.size))
    x = np.array(x_start, dtype=float)
    X[0] = x
    for k in range(T - 1):
        uc = -(k_row @ x) - kw[k]
        if abs(uc) <= limit:
            xp = Ad_c @ x + g_cl[k]
            if abs(-(k_row @ xp) - kw[k + 1]) <= limit:
                x = xp
                X[k + 1] = x
                continue
        u0 = min(max(uc, -limit), limit)
        xo = Ad_o @ x + g_ol[k]
        xp = xo + (b0 + b1) * u0
        u1 = min(max(-(k_row @ xp) - kw[k + 1], -limit), limit)
        x = xo + b0 * u0 + b1 * u1
        X[k + 1] = x
    return X


def saturated_response(
    model: StateSpaceModel,
    controller: StateFeedback | npt.ArrayLike,
    road: Road,
    grid: TimeGrid,
    *,
    force_limit_n: float,
    max_abs: float = 1e12,
) -> SaturatedResponse:
    """Simulate ``u = clip(-K x, -L, L)`` on ``road``.

    Parameters
    ----------
    model : StateSpaceModel
    controller : StateFeedback or array_like (1, n)
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
    force_limit_n : float
        The actuator's force limit ``L`` [N], > 0.
    max_abs : float
        A state larger than this is reported as a divergence.

    Returns
    -------
    SaturatedResponse

    Raises
    ------
    ScenarioError
        A bad limit or gain.
    SimulationError
        The response diverged.
    """
    limit = _check_limit(force_limit_n)
    K = check_gain(model, controller)
    cl = closed_loop(model, K)
    t = time_axis(grid)
    w = road_profile(road, t, model.axle_positions_m)
    n, p = model.n_states, len(model.output_names)
    iu = model.output_index("actuator_force")
    C_aug = np.vstack([cl.C, np.eye(n)])
    D_aug = np.vstack([cl.D, np.zeros((n, w.shape[1]))])
    try:
        Y = foh_trajectories(cl.A[None], cl.B[None], C_aug[None], D_aug[None], w, grid.dt_s)[0]
    except SimulationError:
        Y = None  # the linear loop diverges: the limit may still bound it, step from t = 0
    Ylin = Y[:p] if Y is not None else np.zeros((p, t.size))
    Xlin = Y[p:].T if Y is not None else np.zeros((t.size, n))
    over = np.flatnonzero(np.abs(Ylin[iu]) > limit) if Y is not None else np.zeros(1, np.int64)
    if over.size == 0:
        outputs = dict(zip(model.output_names, Ylin, strict=True))
        command = Ylin[iu].copy()
        x_end = Xlin[-1]
        first = None
    else:
        k_s = max(int(over[0]) - 1, 0)
        x0 = Xlin[k_s] if over[0] > 0 else np.zeros(n)
        Xs = _step_limited(model, K, w, grid.dt_s, limit, k_s, x0)
        peak = float(np.max(np.abs(Xs)))
        if not peak <= max_abs:
            raise SimulationError(f"the limited response diverged (|x| > {max_abs:g})")
        ws = w[k_s:]
        cmd = -(Xs @ K[0]) - ws @ (K @ model.B_wd)[0]
        u = np.clip(cmd, -limit, limit)
        Ys = Xs @ model.C.T + np.outer(u, model.D_u[:, 0]) + ws @ model.D_w_shifted.T
        Yall = np.concatenate([Ylin[:, :k_s], Ys.T], axis=1)
        outputs = dict(zip(model.output_names, Yall, strict=True))
        command = np.concatenate([Ylin[iu, :k_s], cmd])
        x_end = Xs[-1]
        hit = np.flatnonzero(np.abs(command) > limit)
        first = float(t[over[0]]) if Y is not None else (float(t[hit[0]]) if hit.size else None)
    return SaturatedResponse(
        t=t,
        road=w,
        outputs=outputs,
        units=dict(zip(model.output_names, model.output_units, strict=True)),
        force_limit_n=limit,
        commanded_force_n=command,
        saturated=np.abs(command) > limit,
        first_saturation_s=first,
        final_state=np.asarray(x_end, dtype=float),
    )


def _final_outputs(
    model: StateSpaceModel, K: Array, w_end: Array, limit: float | None
) -> Array | None:
    """Steady-state outputs for a constant road, with the limit if it binds.

    ``None`` when the limited steady state is not consistent (the force
    would leave the limit there).
    """
    cl = closed_loop(model, K)
    y_lin = dc_gain(cl) @ w_end
    iu = model.output_index("actuator_force")
    if limit is None or abs(y_lin[iu]) <= limit:
        out: Array = y_lin
        return out
    u = math.copysign(limit, y_lin[iu])
    x = -np.linalg.solve(model.A, model.B_u[:, 0] * u + model.B_w_shifted @ w_end)
    cmd = -float(K[0] @ (x + model.B_wd @ w_end))
    if abs(cmd) < limit or math.copysign(1.0, cmd) != math.copysign(1.0, u):
        return None
    y: Array = model.C @ x + model.D_u[:, 0] * u + model.D_w_shifted @ w_end
    return y


def _metrics(
    model: StateSpaceModel,
    outputs: dict[str, Array],
    t: Array,
    road: Road,
    y_final: Array | None,
    weights: CostWeights,
) -> dict[str, float | None]:
    """:data:`COMPARED_METRICS` of one response (the kernel's reduction, N = 1)."""
    step = isinstance(road, StepRoad)
    keys = [k for k in COMPARED_METRICS if step or not k.startswith("body_position_")]
    if step and y_final is None:  # no consistent steady state: no step metrics
        keys = [k for k in keys if not k.startswith("body_position_")]
    final = None
    if step and y_final is not None:
        final = {n: np.array([y_final[model.output_index(n)]]) for n in outputs}
    red = reduce_outputs(
        model,
        keys,
        t,
        {n: y[None] for n, y in outputs.items()},
        reference=road.amplitude_m if isinstance(road, StepRoad) else None,
        final=final,
        weights=weights,
    )
    out: dict[str, float | None] = dict.fromkeys(COMPARED_METRICS)
    out.update({k: finite_or_none(v[0]) for k, v in red.items()})
    return out


@dataclass(frozen=True)
class SaturationReport:
    """What a force limit does to a design.

    Attributes
    ----------
    force_limit_n : float
    linear, limited : dict of str to float or None
        :data:`COMPARED_METRICS` without and with the limit (``None``: not
        applicable or not settled on the horizon).
    change : dict of str to float or None
        ``limited - linear``.
    change_pct : dict of str to float or None
        ``100 (limited - linear) / |linear|``.
    demand_linear, demand_limited : ActuatorDemand
    fraction_saturated : float
    first_saturation_s : float or None
    notes : list of str
    series : dict or None
        The responses to plot, linear against limited, at most
        :data:`SERIES_POINTS` samples (every k-th): ``{"t": [...], "outputs":
        {name: {"linear": [...], "limited": [...]}}}`` for :data:`SERIES_OUTPUTS`.
    """

    force_limit_n: float
    linear: dict[str, float | None]
    limited: dict[str, float | None]
    change: dict[str, float | None]
    change_pct: dict[str, float | None]
    demand_linear: ActuatorDemand
    demand_limited: ActuatorDemand
    fraction_saturated: float
    first_saturation_s: float | None
    notes: list[str] = field(default_factory=list)
    series: dict[str, object] | None = None

    def to_json(self) -> dict[str, object]:
        """Plain dict (with ``series``, the responses to plot, when the study kept them)."""
        extra: dict[str, object] = {} if self.series is None else {"series": self.series}
        return {
            **extra,
            "force_limit_n": self.force_limit_n,
            "linear": dict(self.linear),
            "limited": dict(self.limited),
            "change": dict(self.change),
            "change_pct": dict(self.change_pct),
            "metrics": list(COMPARED_METRICS),
            "demand_linear": self.demand_linear.to_json(),
            "demand_limited": self.demand_limited.to_json(),
            "fraction_saturated": self.fraction_saturated,
            "first_saturation_s": self.first_saturation_s,
            "notes": list(self.notes),
        }


#: The outputs a saturation study keeps for plotting, and how many samples at most.
SERIES_OUTPUTS = ("body_position", "working_space", "actuator_force")
SERIES_POINTS = 1000


def _series(
    t: npt.NDArray[np.float64],
    linear: dict[str, npt.NDArray[np.float64]],
    limited: dict[str, npt.NDArray[np.float64]],
) -> dict[str, object]:
    step = max(1, -(-t.size // SERIES_POINTS))
    return {
        "t": t[::step].tolist(),
        "outputs": {
            o: {"linear": linear[o][::step].tolist(), "limited": limited[o][::step].tolist()}
            for o in SERIES_OUTPUTS
            if o in linear and o in limited
        },
    }


def saturation_study(
    model: StateSpaceModel,
    controller: StateFeedback | npt.ArrayLike,
    road: Road,
    grid: TimeGrid,
    *,
    force_limit_n: float,
    weights: CostWeights | None = None,
) -> SaturationReport:
    """Metrics of a design with and without a force limit, and the degradation.

    Both responses are scored by the same code on the same horizon (J over
    the horizon, not the closed-form infinite-horizon J of
    :func:`core.simulation.response.simulate`). On a step the final value of the
    limited loop is its own steady state: the linear one when the steady
    force is within the limit, else the plant's under the limit force.

    Parameters
    ----------
    model, controller, road, grid
        As :func:`saturated_response`.
    force_limit_n : float
        The limit [N].
    weights : CostWeights, optional
        Evaluation weights of J.

    Returns
    -------
    SaturationReport
    """
    weights = weights or CostWeights()
    K = check_gain(model, controller)
    limited = saturated_response(model, K, road, grid, force_limit_n=force_limit_n)
    cl = closed_loop(model, K)
    notes: list[str] = []
    stable = bool(is_stable(np.linalg.eigvals(cl.A)))
    if not stable:
        raise ScenarioError("the linear closed loop is unstable: there is nothing to compare")
    w, t = limited.road, limited.t
    Y = foh_trajectories(cl.A[None], cl.B[None], cl.C[None], cl.D[None], w, grid.dt_s)[0]
    lin_out = dict(zip(model.output_names, Y, strict=True))
    w_end = w[-1]
    y_lin_final = _final_outputs(model, K, w_end, None)
    y_lim_final = _final_outputs(model, K, w_end, limited.force_limit_n)
    if isinstance(road, StepRoad) and y_lim_final is None:
        notes.append("the limited loop has no consistent steady state: no step metrics")
    m_lin = _metrics(model, lin_out, t, road, y_lin_final, weights)
    m_lim = _metrics(model, limited.outputs, t, road, y_lim_final, weights)
    change: dict[str, float | None] = {}
    change_pct: dict[str, float | None] = {}
    for k in COMPARED_METRICS:
        a, b = m_lin[k], m_lim[k]
        change[k] = None if a is None or b is None else b - a
        change_pct[k] = None if a is None or b is None or a == 0 else 100.0 * (b - a) / abs(a)
    if limited.first_saturation_s is None:
        notes.append("the force never reaches the limit: the limited response is the linear one")
    return SaturationReport(
        force_limit_n=limited.force_limit_n,
        linear=m_lin,
        limited=m_lim,
        change=change,
        change_pct=change_pct,
        demand_linear=actuator_demand(
            lin_out["actuator_force"], lin_out["working_space_rate"], grid.dt_s
        ),
        demand_limited=actuator_demand(
            limited.outputs["actuator_force"], limited.outputs["working_space_rate"], grid.dt_s
        ),
        fraction_saturated=limited.fraction_saturated,
        first_saturation_s=limited.first_saturation_s,
        notes=notes,
        series=_series(t, lin_out, limited.outputs),
    )
