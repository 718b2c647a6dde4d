"""One simulation of a vehicle and a controller on a road, with its metrics.

This is the engine's main entry point for the service and the CLI: it
closes the loop, simulates on the grid, and computes every metric a user
sees, each named for what it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.comfort import weight_wk, weighted_rms
from core.design import ClosedLoop, StateFeedback, closed_loop
from core.metrics import quadratic_cost_from_state, rms, step_metrics
from core.model import StateSpaceModel
from core.params import CostWeights, StepRoad, TimeGrid
from core.roads import Road, road_profile
from core.simulate import simulate_batch

__all__ = ["COST_OUTPUTS", "Response", "cost_weight_vector", "dc_gain", "simulate"]

Array = npt.NDArray[np.float64]

#: Outputs weighted by J (eq. 11), in the order of :class:`CostWeights`.
COST_OUTPUTS = ("actuator_force", "body_position", "body_velocity")

MetricValue = float | None | list[list[float]]


@dataclass
class Response:
    """Time series and metrics of one simulation.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Time [s].
    road : ndarray, shape (T, m)
        Road displacement under each axle [m].
    outputs : dict of str to ndarray
        Every model output on the grid.
    units : dict of str to str
    metrics : dict
        Scalars (``None`` where a metric does not apply, e.g. overshoot on
        a bump road, or a settling time beyond the horizon), and
        ``closed_loop_poles`` as ``[[re, im], ...]``.
    warnings : list of str
        For example tyre lift-off, which the linear model cannot show.
    """

    t: Array
    road: Array
    outputs: dict[str, Array]
    units: dict[str, str]
    metrics: dict[str, MetricValue]
    warnings: list[str] = field(default_factory=list)


def dc_gain(cl: ClosedLoop) -> Array:
    """Steady-state gain ``D - C A^-1 B`` of a stable closed loop (p x m)."""
    return cl.D - cl.C @ np.linalg.solve(cl.A, cl.B)


def cost_weight_vector(w: CostWeights) -> Array:
    """The weights of :data:`COST_OUTPUTS` as an array."""
    return np.array([w.q1_force, w.q2_position, w.q3_velocity])


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def simulate(
    model: StateSpaceModel,
    controller: StateFeedback,
    road: Road,
    grid: TimeGrid,
    *,
    weights: CostWeights | None = None,
) -> Response:
    """Simulate ``model`` under ``controller`` on ``road``.

    Parameters
    ----------
    model : StateSpaceModel
    controller : StateFeedback
    road : StepRoad | BumpRoad | HalfCosineBump
    grid : TimeGrid
    weights : CostWeights, optional
        Evaluation weights of J (defaults of :class:`CostWeights`).

    Returns
    -------
    Response

    Notes
    -----
    For a road step, the step metrics refer to the body position; J is the
    infinite-horizon cost of the deviations from the final steady state, in
    closed form through a Lyapunov equation (paper-notes 8), so it does not
    depend on the grid. For the other roads, which end flat, J is the
    integral over the simulated horizon (trapezoidal rule).
    """
    weights = weights or CostWeights()
    cl = closed_loop(model, controller.K)
    t: Array = np.arange(grid.n_points, dtype=np.float64) * np.float64(grid.dt_s)
    w = road_profile(road, t, model.axle_positions_m)
    Y = simulate_batch(cl.A[None], cl.B[None], cl.C[None], cl.D[None], w, grid.dt_s)[0]
    outputs = dict(zip(model.output_names, Y, strict=True))
    units = dict(zip(model.output_names, model.output_units, strict=True))
    metrics: dict[str, MetricValue] = {}
    stable = controller.stable
    wv = cost_weight_vector(weights)
    rows = [model.output_index(n) for n in COST_OUTPUTS]

    ib = model.output_index("body_position")
    if isinstance(road, StepRoad) and stable:
        w0 = w[0]
        yf = dc_gain(cl) @ w0
        sm = step_metrics(t, Y[ib][None], yf[[ib]], road.amplitude_m)
        peak_ref = float(np.max(Y[ib] * np.sign(road.amplitude_m)))
        metrics.update(
            overshoot_pct=float(sm.overshoot_pct[0]),
            overshoot_ref_pct=max(0.0, (peak_ref - abs(road.amplitude_m)) / abs(road.amplitude_m))
            * 100.0,
            settling_time_s=_finite(sm.settling_time_s[0]),
            rise_time_s=_finite(sm.rise_time_s[0]),
            peak=float(sm.peak[0]),
            peak_time_s=float(sm.peak_time_s[0]),
            steady_state_error_pct=float(sm.steady_state_error_pct[0]),
        )
        e0 = np.linalg.solve(cl.A, cl.B @ w0)  # x~(0) - x~(inf) with x~(0) = 0
        j = quadratic_cost_from_state(cl.A[None], cl.C[rows][None], wv, e0[None])
        metrics["cost_j"] = float(j[0])
    else:
        for key in (
            "overshoot_pct",
            "overshoot_ref_pct",
            "settling_time_s",
            "rise_time_s",
            "peak",
            "peak_time_s",
            "steady_state_error_pct",
        ):
            metrics[key] = None
        integrand = np.einsum("r,rk->k", wv, Y[rows] ** 2)
        metrics["cost_j"] = float(np.trapezoid(integrand, dx=grid.dt_s))
    metrics["closed_loop_poles"] = [
        [float(p.real), float(p.imag)] for p in controller.closed_loop_poles
    ]
    metrics["stable"] = 1.0 if stable else 0.0

    def stat(name: str, key: str, scale: float = 1.0) -> None:
        y = outputs[name] * scale
        metrics[f"{key}_peak"] = float(np.max(np.abs(y)))
        metrics[f"{key}_rms"] = float(rms(y, grid.dt_s))

    stat("body_position", "body_position_m")
    stat("body_acceleration", "body_accel_m_s2")
    # ISO 2631-1: the frequency-weighted RMS (Wk) is what the comfort bands are
    # stated for; the plain RMS above is reported beside it, each named truthfully
    a_w = weight_wk(outputs["body_acceleration"], grid.dt_s)
    metrics["body_accel_wk_rms_m_s2"] = weighted_rms(a_w, grid.dt_s)
    stat("actuator_force", "force_n")
    ws = [n for n in model.output_names if n.startswith("working_space") and "rate" not in n]
    for n in ws:
        stat(n, f"{n}_m")
    for n in (n for n in model.output_names if n.startswith("tyre_deflection")):
        stat(n, f"{n}_m")
    metrics["actuator_power_peak_w"] = float(
        np.max(np.abs(outputs["actuator_force"] * outputs["working_space_rate"]))
    )
    if model.name == "half-car":
        stat("body_velocity", "v_cg_m_s")
        stat("pitch", "pitch_deg", 180.0 / np.pi)
        stat("pitch_rate", "pitch_rate_deg_s", 180.0 / np.pi)

    warnings = _lift_off_warnings(model, outputs, t)
    return Response(t=t, road=w, outputs=outputs, units=units, metrics=metrics, warnings=warnings)


def _lift_off_warnings(model: StateSpaceModel, outputs: dict[str, Array], t: Array) -> list[str]:
    """Warn where a tyre's dynamic unloading exceeds its static load.

    The spring part of the tyre force is used: ``k_t * deflection``, with
    deflection positive when the tyre extends (unloads).
    """
    names = [n for n in model.output_names if n.startswith("tyre_deflection")]
    out: list[str] = []
    for n, k, load in zip(names, model.tyre_stiffness, model.static_tyre_loads_n, strict=True):
        unload = k * outputs[n]
        over = np.flatnonzero(unload > load)
        if over.size:
            axle = n.removeprefix("tyre_deflection").strip("_") or "front"
            out.append(
                f"{axle} tyre would lift off at t = {t[over[0]]:.3f} s "
                f"(dynamic unloading {unload.max() / 1e3:.1f} kN > static load "
                f"{load / 1e3:.1f} kN); the linear model does not show lift-off"
            )
    return out
