"""Output-feedback controllers from their specs: design, simulation, metrics, margins, verdict.

The engine's entry for the controllers a truck can run (issue 13): a spec of
:mod:`core.design.controllers` (``LQGSpec``, ``StaticOutputSpec``, ``DiscreteSpec``)
becomes an :class:`OutputFeedbackDesign` (:func:`design_output_feedback`),
built on the LQR of its weights, the sensors of :mod:`core.models.sensors` and the
road noise of :mod:`core.models.process_noise`:

* ``"lqg"``: :func:`core.output_feedback.lqg.design_lqg` (LQR gain and Kalman filter);
* ``"static_output"``: :func:`core.output_feedback.lqg.static_output_feedback` (``u = -F y``
  fitted to the LQR gain), for comparison;
* ``"discrete"``: :func:`core.output_feedback.discrete.design_discrete` at a sample rate and
  a computation delay (``dlqr``, or the continuous LQG by Tustin or ZOH).

Simulation (:func:`output_feedback_response`): a continuous controller with seeded
sensor noise by :func:`core.output_feedback.noisy_response.noisy_output_feedback_response`, a
discrete one as the sampled-data loop by
:func:`core.output_feedback.discrete.sampled_data_response`.
Metrics come only from the kernel: the signal and step metrics of the
simulated outputs by :func:`core.simulation.evaluation.reduce_outputs` (the final values
of a road step are the loop's exact steady state, as in the kernel); the
steady-state error from the loop's exact DC gain through the same function;
for a continuous loop, J in closed form on a road step and the dominant pole
by :func:`core.simulation.evaluation.evaluate` of the noise-free loop (J is the cost of
the deterministic response; white noise has no finite infinite-horizon
cost). A sampled loop is not a continuous LTI system: those two are ``None``
there (``cost_j_horizon_s`` is the horizon integral).

Poles. A continuous loop's poles are its eigenvalues (plant, controller).
A sampled loop's are the eigenvalues ``z`` of the loop at the sample
instants (:func:`core.output_feedback.discrete.discrete_loop`); ``closed_loop_poles`` gives
their equivalent ``s = ln(z) / dt`` (the ``z = 0`` poles of the delay line
and of deadbeat directions have none and are left out), ``closed_loop_poles_z``
the ``z`` themselves.

Grids. The sampled loop needs a simulation step that divides the sample
period: when the scenario leaves ``dt_s`` unset, :func:`sampled_dt` takes the
largest such step not above the vehicle's default; a given ``dt_s`` that
does not divide it is refused.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from core.base.errors import DesignError, EngineError, ScenarioError
from core.design.controllers import DiscreteSpec, LQGSpec, OutputFeedbackSpec, StaticOutputSpec
from core.design.feasibility import Feasibility, assess
from core.design.methods import design_lqr
from core.design.spec_check import spec_scenarios
from core.models.loop import ClosedLoop, StateFeedback
from core.models.model import StateSpaceModel
from core.models.params import CostWeights, StepRoad, TimeGrid
from core.models.process_noise import road_noise
from core.models.roads import Road
from core.models.sensors import (
    DEFAULT_NOISE_SEED,
    Measurement,
    SensorSpec,
    default_sensors,
    measurement,
)
from core.numerics.stability import is_stable
from core.output_feedback.discrete import (
    DiscreteController,
    design_discrete,
    sampled_data_response,
    sampled_steady_state,
)
from core.output_feedback.estimation import EstimatorError
from core.output_feedback.lqg import (
    OutputFeedback,
    design_lqg,
    output_feedback_loop,
    static_output_feedback,
)
from core.output_feedback.margins import (
    LoopTransfer,
    continuous_loop,
    discrete_loop_transfer,
    loop_margins,
    state_feedback_loop,
)
from core.output_feedback.noisy_response import noisy_output_feedback_response
from core.simulation.evaluation import evaluate, finite_or_none, lift_off_warnings, reduce_outputs
from core.simulation.metric_registry import METRICS, metrics_for_outputs
from core.simulation.response import Response

__all__ = [
    "DEFAULT_NOISE_SEED",
    "LABELS",
    "OutputFeedbackDesign",
    "OutputFeedbackRun",
    "assess_design",
    "design_output_feedback",
    "design_report",
    "loop_transfer",
    "margins_of",
    "output_feedback_response",
    "sampled_dt",
    "sampled_grid",
]

Array = npt.NDArray[np.float64]


#: Display names of the kinds (messages, feasibility).
LABELS = {"lqg": "LQG", "static_output": "static output feedback", "discrete": "discrete LQG"}

#: A sampled loop's ``z`` below this modulus has no equivalent ``s`` (delay line, deadbeat).
_Z_ZERO = 1e-9

_CONVENTION = {
    "lqg": "xc' = Ac xc + Bc y, u = Cc xc + Dc y (y: the sensors, noise included)",
    "static_output": "u = Dc y = -F y (y: the sensors)",
    "discrete": (
        "u[k] = Cc xi + Dc y[k]; xi[k+1] = Ac xi + Bc y[k] + Bu (u_applied - u[k]); u[k] "
        "applied delay_samples after y[k] was sampled, held over each period"
    ),
}


def _sorted(p: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    a = np.asarray(p, dtype=complex)
    return a[np.lexsort((a.imag, -a.real))]


def _pairs(p: npt.ArrayLike) -> list[list[float]]:
    return [[float(z.real), float(z.imag)] for z in np.asarray(p, dtype=complex)]


def _equivalent_s(z: npt.NDArray[np.complex128], dt: float) -> npt.NDArray[np.complex128]:
    keep = z[np.abs(z) > _Z_ZERO]
    return _sorted(np.log(keep) / dt)


@dataclass(frozen=True, eq=False)
class OutputFeedbackDesign:
    """An output-feedback controller designed from its spec.

    Attributes
    ----------
    kind : {"lqg", "static_output", "discrete"}
    spec : LQGSpec | StaticOutputSpec | DiscreteSpec
    lqr : StateFeedback
        The LQR of the spec's weights (the state-feedback part).
    controller : OutputFeedback or DiscreteController
    closed_loop_poles : ndarray of complex
        s-plane poles of the loop (a sampled loop's equivalent ``ln(z) / dt``), slowest first.
    notes : list of str
    """

    kind: str
    spec: OutputFeedbackSpec
    lqr: StateFeedback
    controller: OutputFeedback | DiscreteController
    closed_loop_poles: npt.NDArray[np.complex128]
    notes: list[str] = field(default_factory=list)

    @property
    def K(self) -> Array:
        """The gain on the plant state it is built from (``K_d`` for ``dlqr``)."""
        return self.controller.K

    @property
    def discrete(self) -> DiscreteController | None:
        """The discrete controller, or None."""
        return self.controller if isinstance(self.controller, DiscreteController) else None

    @property
    def measurement(self) -> Measurement:
        """The sensors it reads."""
        return self.controller.estimator.measurement

    @property
    def stable(self) -> bool:
        """The closed loop with the plant is stable."""
        return bool(self.controller.stable)

    @property
    def label(self) -> str:
        """Its display name."""
        return LABELS[self.kind]

    def state_space(self) -> dict[str, Any]:
        """The controller ``y -> u`` as matrices, with names, timing and convention."""
        c = self.controller
        out: dict[str, Any] = {
            "Ac": c.Ac.tolist(),
            "Bc": c.Bc.tolist(),
            "Cc": c.Cc.tolist(),
            "Dc": c.Dc.tolist(),
            "state_names": list(c.state_names),
            "input_names": list(self.measurement.names),
            "output_name": "actuator_force",
            "n_states": int(c.Ac.shape[0]),
            "time": "continuous",
            "convention": _CONVENTION[self.kind],
        }
        d = self.discrete
        if d is not None:
            out.update(
                time="discrete",
                Bu=d.Bu.tolist(),
                dt_s=d.dt,
                sample_rate_hz=d.sample_rate_hz,
                delay_samples=d.delay_samples,
                method=d.method,
            )
        return out

    def to_json(self) -> dict[str, Any]:
        """The keys of a state-feedback controller's answer, and what output feedback adds."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "K": [float(k) for k in np.asarray(self.K)[0]],
            "closed_loop_poles": _pairs(self.closed_loop_poles),
            "requested_poles": None,
            "stable": self.stable,
            "notes": [*self.notes],
            "sign_convention": f"{_CONVENTION[self.kind]}; K: the LQR gain u = -K x it is built on",
            "sensors": list(self.measurement.names),
            "n_states": int(self.controller.Ac.shape[0]),
        }
        d = self.discrete
        if d is not None:
            out.update(
                closed_loop_poles_z=_pairs(d.closed_loop_poles),
                sample_rate_hz=d.sample_rate_hz,
                delay_samples=d.delay_samples,
                method=d.method,
            )
        return out


def _sensors(model: StateSpaceModel, spec: OutputFeedbackSpec) -> Measurement:
    chosen = (
        default_sensors(model)
        if spec.sensors is None
        else [SensorSpec(s.name, s.noise_density) for s in spec.sensors]
    )
    try:
        return measurement(model, chosen)
    except EngineError as exc:
        raise exc.at("sensors") from None


def design_output_feedback(
    model: StateSpaceModel, spec: OutputFeedbackSpec
) -> OutputFeedbackDesign:
    """The controller ``spec`` describes, designed for ``model``.

    Raises
    ------
    DesignError
        The LQR, the Kalman filter or the discrete design does not exist
        (errors of the sensors and the filter are located at ``sensors``).

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> d = design_output_feedback(m, LQGSpec(kind="lqg", Q_diag=[1, 1, 1, 0.1], R=1e-8))
    >>> d.kind, d.stable, d.measurement.names
    ('lqg', True, ('body_acceleration', 'working_space', 'axle_acceleration'))
    """
    lqr = design_lqr(model, spec.weights(model.n_states), spec.R)
    meas = _sensors(model, spec)
    noise = road_noise(model, spec.road_class, spec.speed_m_s)
    notes: list[str] = []
    try:
        if isinstance(spec, StaticOutputSpec):
            if spec.force_noise_density > 0:
                notes.append("force_noise_density is not used by static output feedback")
            ctrl: OutputFeedback | DiscreteController = static_output_feedback(
                model, lqr, meas, noise
            )
        else:
            lqg = design_lqg(model, lqr, meas, noise, force_noise_density=spec.force_noise_density)
            ctrl = lqg
            if isinstance(spec, DiscreteSpec):
                ctrl = design_discrete(
                    model,
                    lqr,
                    continuous=lqg,
                    sample_rate_hz=spec.sample_rate_hz,
                    delay_samples=spec.delay_samples,
                    method=spec.method,
                )
    except EstimatorError as exc:  # no filter for these sensors (detectability, Riccati)
        raise exc.at("sensors") from None
    if isinstance(ctrl, DiscreteController):
        poles = _equivalent_s(ctrl.closed_loop_poles, ctrl.dt)
        dropped = ctrl.closed_loop_poles.size - poles.size
        if dropped:
            notes.append(
                f"{dropped} pole(s) at z = 0 (delay line, deadbeat directions) have no s-plane "
                "equivalent; closed_loop_poles_z has every z"
            )
    else:
        poles = _sorted(ctrl.closed_loop_poles)
    return OutputFeedbackDesign(
        kind=spec.kind,
        spec=spec,
        lqr=lqr,
        controller=ctrl,
        closed_loop_poles=poles,
        notes=[*ctrl.notes, *notes],
    )


def sampled_dt(spec: object, dt_s: float, *, given: bool) -> float:
    """The simulation step of ``spec``'s loop: ``dt_s``, or one that divides the sample period.

    A discrete controller needs a grid step that divides its period; when
    the step is the vehicle's default (``given`` False) the largest such step
    not above it is taken. Other controllers keep ``dt_s``.

    Examples
    --------
    >>> s = DiscreteSpec(kind="discrete", Q_diag=[1, 1, 1, 1], R=1e-8)  # 200 Hz
    >>> round(sampled_dt(s, 2e-3, given=False) * 1e3, 6)
    1.666667
    """
    if not isinstance(spec, DiscreteSpec) or given:
        return dt_s
    period = 1.0 / spec.sample_rate_hz
    n = max(1, math.ceil(period / dt_s - 1e-9))
    return period / n


def sampled_grid(spec: object, grid: TimeGrid, *, given: bool) -> TimeGrid:
    """``grid`` with the step of :func:`sampled_dt`.

    Raises
    ------
    ScenarioError
        The grid this gives is not admissible (too many points).
    """
    dt = sampled_dt(spec, grid.dt_s, given=given)
    if dt == grid.dt_s:
        return grid
    try:
        return TimeGrid(duration_s=grid.duration_s, dt_s=dt)
    except ValueError as exc:
        raise ScenarioError(
            f"scenario: the sample period needs a grid step of {dt:g} s: {exc}",
            loc=("scenario",),
        ) from None


@dataclass
class OutputFeedbackRun:
    """One simulation of an output-feedback loop.

    Attributes
    ----------
    response : Response
        Time series of the model outputs asked for, every metric, warnings.
    samples : dict
        What the controller saw and did: ``measurements`` per sensor (on
        the grid for a continuous controller, at the sample instants
        ``t_samples`` for a discrete one), the sensor ``noise_std``, the
        ``noise_seed``; discrete: ``forces``, the controller's ``u[k]`` on those
        measurements, summed as the exported C code sums them
        (:func:`core.output_feedback.sampled_run.run_law`, bit for bit
        :meth:`core.output_feedback.discrete.SampledLaw.run`; the forces of the simulated
        loop, which sums with numpy, agree to rounding).
    """

    response: Response
    samples: dict[str, Any]


def _run_law(law: Any, Y: Array) -> Array:
    from core.output_feedback.sampled_run import run_law  # numba: loaded on first use

    return run_law(law, Y)


def _metrics(
    model: StateSpaceModel,
    t: Array,
    outputs: Mapping[str, Array],
    road: Road,
    *,
    final: Array | None,
    unit_final: float | None,
    stable: bool,
    weights: CostWeights,
    loop_values: Mapping[str, float | None],
    only: Collection[str] | None = None,
) -> dict[str, float | None]:
    """Every metric of one response (or those in ``only``), by :func:`reduce_outputs`."""
    step = isinstance(road, StepRoad)
    keys = [
        k for k in metrics_for_outputs(model.output_names, step=step) if only is None or k in only
    ]
    ok_step = step and stable and final is not None
    # J on a road step is in closed form (loop_values); a step characteristic needs a final value
    signal = [
        k
        for k in keys
        if (METRICS[k].applies == "any" or (METRICS[k].applies == "step" and ok_step))
        and not (step and k == "cost_j_s")
    ]
    fin = None
    if ok_step and final is not None:
        fin = {o: np.array([final[i]]) for i, o in enumerate(model.output_names)}
    red = reduce_outputs(
        model,
        signal,
        t,
        {o: np.asarray(y, dtype=float)[None] for o, y in outputs.items()},
        reference=road.amplitude_m if ok_step and isinstance(road, StepRoad) else None,
        final=fin,
        weights=weights,
        weighted={},  # each weighted signal once, for all its statistics
    )
    values: dict[str, float | None] = dict.fromkeys(keys)
    values.update({k: finite_or_none(v[0]) for k, v in red.items()})
    ess = "body_position_steady_state_error_pct"
    if ess in values and stable and unit_final is not None:
        red = reduce_outputs(
            None,
            [ess],
            t,
            {},
            reference=1.0,
            final={"body_position": np.array([unit_final])},
            weights=weights,
        )
        values[ess] = finite_or_none(red[ess][0])
    for k, v in loop_values.items():
        if k in values:
            values[k] = v
    return values


def output_feedback_response(
    model: StateSpaceModel,
    design: OutputFeedbackDesign,
    road: Road,
    grid: TimeGrid,
    *,
    seed: int | None = DEFAULT_NOISE_SEED,
    weights: CostWeights | None = None,
    outputs: Sequence[str] | None = None,
    metrics: Collection[str] | None = None,
) -> OutputFeedbackRun:
    """Simulate the loop of ``design`` on ``road`` with seeded sensor noise.

    Parameters
    ----------
    model : StateSpaceModel
    design : OutputFeedbackDesign
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
        For a discrete controller its step must divide the sample period
        (:func:`sampled_grid`).
    seed : int or None
        Sensor-noise seed; ``None``: no noise.
    weights : CostWeights, optional
    outputs : sequence of str, optional
        The trajectories to return (default every model output); the metrics
        use every output.
    metrics : collection of str, optional
        The metric keys to compute (default every one that applies).

    Returns
    -------
    OutputFeedbackRun

    Raises
    ------
    ScenarioError
        A grid step that does not divide the sample period.
    SimulationError
        A sampled loop that diverged.
    """
    weights = weights or CostWeights()
    names = list(model.output_names if outputs is None else outputs)
    meas = design.measurement
    ib = model.output_index("body_position")
    m = model.n_roads
    loop_values: dict[str, float | None] = {}
    d = design.discrete
    if d is not None:
        rs = sampled_data_response(model, d, road, grid, seed=seed)
        t, w, outs = rs.t, rs.road, rs.outputs
        stable = d.stable
        final = unit = None
        if stable:
            final = sampled_steady_state(model, meas, d.law, w[0])
            unit = float(sampled_steady_state(model, meas, d.law, np.ones(m))[ib])
        samples: dict[str, Any] = {
            "kind": design.kind,
            "time": "discrete",
            "sample_rate_hz": d.sample_rate_hz,
            "delay_samples": d.delay_samples,
            "method": d.method,
            "t_samples": rs.t_samples,
            "measurements": {n: rs.measurements[:, j] for j, n in enumerate(meas.names)},
            "forces": _run_law(d.law, rs.measurements),
            "noise_seed": seed,
            "noise_std": {
                n: float(s) if seed is not None else 0.0
                for n, s in zip(meas.names, np.sqrt(np.diag(meas.V) / d.dt), strict=True)
            },
        }
    else:
        c = design.controller
        assert isinstance(c, OutputFeedback)
        r = noisy_output_feedback_response(model, c, road, grid, seed=seed)
        t, w, outs = r.t, r.road, r.outputs
        loop = output_feedback_loop(model, meas, c.Ac, c.Bc, c.Cc, c.Dc)
        stable = bool(is_stable(loop.poles))
        final = unit = None
        sl = loop.blocks["outputs"]
        if stable:
            dc = loop.dc_gain_roads()[sl]
            final = dc @ w[0]
            unit = float(dc[ib].sum())
        step = isinstance(road, StepRoad)
        want = [
            k
            for k in ("cost_j_s", "dominant_pole_re_1_s")
            if (k != "cost_j_s" or step) and (metrics is None or k in metrics)
        ]
        cl = ClosedLoop(loop.A, loop.B[:, :m], loop.C[sl], loop.D[sl, :m])
        ev = evaluate(model, cl, road, grid, weights=weights, metrics=want)
        loop_values = ev.row(0)
        samples = {
            "kind": design.kind,
            "time": "continuous",
            "measurements": r.measurements,
            "noise_seed": seed,
            "noise_std": r.noise_std,
        }
    values = _metrics(
        model,
        t,
        outs,
        road,
        final=final,
        unit_final=unit,
        stable=stable,
        weights=weights,
        loop_values=loop_values,
        only=metrics,
    )
    warnings = lift_off_warnings(model, values)
    if not stable:
        warnings.append(f"the {design.label} loop is NOT stable")
    response = Response(
        t=t,
        road=w,
        outputs={n: outs[n] for n in names},
        units={n: model.output_units[model.output_index(n)] for n in names},
        metrics=values,
        stable=stable,
        warnings=warnings,
    )
    return OutputFeedbackRun(response=response, samples=samples)


def loop_transfer(
    model: StateSpaceModel, design: OutputFeedbackDesign | StateFeedback
) -> LoopTransfer:
    """The loop transfer at the plant input of a design (:mod:`core.output_feedback.margins`)."""
    if isinstance(design, StateFeedback):
        return state_feedback_loop(model, design.K)
    d = design.discrete
    if d is not None:
        return discrete_loop_transfer(model, d)
    assert isinstance(design.controller, OutputFeedback)
    return continuous_loop(model, design.controller)


def margins_of(
    model: StateSpaceModel,
    design: OutputFeedbackDesign | StateFeedback,
    *,
    bode: bool = True,
    n_bode: int = 400,
) -> dict[str, Any]:
    """Gain, phase and delay margins at the plant input (and ``n_bode`` Bode/Nyquist points).

    Raises
    ------
    DesignError
        A passive design: there is no loop (``K = 0``).
    """
    if isinstance(design, StateFeedback) and not np.any(design.K):
        raise DesignError("a passive suspension has no control loop: no margins")
    out = loop_margins(loop_transfer(model, design), n_bode=n_bode).to_json()
    if not bode:
        out.pop("bode")
    return out


#: The metrics of a design answer's scenarios: all but the ISO 2631 weighted ones (the
#: comfort study's), whose filtering costs more than the rest together.
_VERDICT = frozenset(k for k, m in METRICS.items() if not m.stat.startswith("wk_"))


def assess_design(
    model: StateSpaceModel,
    vehicle: str,
    design: OutputFeedbackDesign,
    *,
    max_force_n: float,
    seed: int | None = DEFAULT_NOISE_SEED,
    weights: CostWeights | None = None,
) -> tuple[Feasibility, dict[str, float | None], dict[str, float | None]]:
    """The feasibility verdict of ``design`` on the spec scenarios of ``vehicle``.

    The scenarios are :func:`core.design.spec_check.spec_scenarios`. Force and tyre
    lift-off are judged on the simulated (noisy) response of
    the loop on the step and comfort scenarios; stability on the loop's poles;
    conditioning on the LQR part ``A - B K``.

    Returns
    -------
    feasibility, step_metrics, comfort_metrics
        The metrics are empty when the loop is unstable (not simulated).
    """
    sc = spec_scenarios(vehicle)
    step: dict[str, float | None] = {}
    comfort: dict[str, float | None] = {}
    if design.stable:
        for name, out in (("step", step), ("comfort", comfort)):
            s = sc[name]
            grid = sampled_grid(design.spec, s.grid, given=False)
            run = output_feedback_response(
                model,
                design,
                s.road,
                grid,
                seed=seed,
                weights=weights,
                outputs=[],
                metrics=_VERDICT,
            )
            out.update(run.response.metrics)
    verdict = assess(
        model,
        design.lqr.K,
        step,
        max_force_n=max_force_n,
        poles=design.closed_loop_poles,
        road_metrics=comfort,
        controller=design.label,
    )
    return verdict, step, comfort


#: The step metrics a discrete design's degradation is reported on.
DEGRADATION_METRICS = (
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "body_position_steady_state_error_pct",
    "body_accel_rms_m_s2",
    "body_accel_peak_m_s2",
    "working_space_peak_m",
    "force_peak_n",
)


#: Below this magnitude (in the metric's unit) a relative change is not reported.
_NEGLIGIBLE = 1e-6


def _change(a: float | None, b: float | None) -> dict[str, float | None]:
    """``{"continuous", "discrete", "change", "change_pct"}`` of one metric."""
    if a is None or b is None:
        return {"continuous": a, "discrete": b, "change": None, "change_pct": None}
    pct = None if max(abs(a), abs(b)) < _NEGLIGIBLE or a == 0 else 100.0 * (b / a - 1.0)
    return {
        "continuous": a,
        "discrete": b,
        "change": finite_or_none(b - a),
        "change_pct": None if pct is None else finite_or_none(pct),
    }


def design_report(
    model: StateSpaceModel,
    vehicle: str,
    design: OutputFeedbackDesign,
    *,
    max_force_n: float,
    seed: int | None = DEFAULT_NOISE_SEED,
    weights: CostWeights | None = None,
) -> dict[str, Any]:
    """Everything a design answer shows: state space, gains, poles, margins, verdict.

    Keys: ``kind``, ``controller`` (:meth:`OutputFeedbackDesign.state_space`),
    ``K`` (the LQR gain), ``K_z`` (on the estimator's state), ``L`` (the Kalman
    gain; a discrete filter also ``M``, its measurement update), ``estimator``,
    ``sensors``, ``closed_loop_poles`` (and ``closed_loop_poles_z``),
    ``stable``, ``margins`` (at the plant input, with Bode/Nyquist data),
    ``lqr`` (the full-state LQR beside it: gain, poles, margins), ``static_output_feedback``
    (LQG only: ``u = -F y`` for comparison), ``continuous`` (discrete only:
    the continuous LQG's step metrics and margins, and the ``degradation``
    of each step metric), ``metrics`` (spec step scenario),
    ``comfort_metrics``, ``feasibility``, ``noise_seed``, ``notes``.
    """
    c = design.controller
    est = c.estimator
    feas, step, comfort = assess_design(
        model, vehicle, design, max_force_n=max_force_n, seed=seed, weights=weights
    )
    kf = c.kalman
    out: dict[str, Any] = {
        "kind": design.kind,
        "vehicle": vehicle,
        "controller": design.state_space(),
        "K": design.lqr.K[0].tolist(),
        "K_controller": np.asarray(design.K)[0].tolist(),
        "K_z": est.gain_on_estimate(design.K)[0].tolist(),
        "L": None if kf is None else kf.L.tolist(),
        "M": None if kf is None or kf.M is None else kf.M.tolist(),
        "estimator": {
            "state_names": list(est.state_names),
            "error_poles": None if kf is None else _pairs(kf.error_poles),
            "error_poles_time": None if kf is None else ("discrete" if kf.dt else "continuous"),
            "cross_covariance": None if kf is None else kf.cross_covariance,
            "detectability": est.detectability.to_json(),
            "noise": est.noise.to_json(),
            "force_noise_density": est.force_noise_density,
            "model": {
                k: getattr(est, k).tolist() for k in ("A", "B", "G", "C", "D", "H", "W", "V")
            },
            "model_convention": "z' = A z + B u + G xi, y = C z + D u + H xi + v; E[xi xi'] = W "
            "delta, E[v v'] = V delta (two-sided); x - Pi w = plant_rows z",
            "plant_rows": est.plant_rows.tolist(),
        },
        "sensors": {
            **design.measurement.to_json(),
            **{k: getattr(design.measurement, k).tolist() for k in ("C", "D_u", "D_w", "D_wd")},
            "convention": "y = C x + D_u u + D_w w + D_wd w' + v on the model's physical state",
        },
        "closed_loop_poles": _pairs(design.closed_loop_poles),
        "stable": design.stable,
        "margins": margins_of(model, design),
        "lqr": {
            "K": design.lqr.K[0].tolist(),
            "closed_loop_poles": _pairs(design.lqr.closed_loop_poles),
            # an LQR of Q = 0 is the passive truck: no loop, no margins
            "margins": margins_of(model, design.lqr) if np.any(design.lqr.K) else None,
        },
        "metrics": step,
        "comfort_metrics": comfort,
        "feasibility": feas.to_json(),
        "noise_seed": seed,
        "notes": list(design.notes),
    }
    if isinstance(c, OutputFeedback) and c.F is not None:
        out["F"] = c.F[0].tolist()
        out["fit_residual"] = c.fit_residual
    d = design.discrete
    if d is not None:
        out["closed_loop_poles_z"] = _pairs(d.closed_loop_poles)
        spec = design.spec
        assert isinstance(spec, DiscreteSpec)
        cont = design_output_feedback(
            model, LQGSpec(**{**spec.model_dump(include=set(LQGSpec.model_fields)), "kind": "lqg"})
        )
        _, cstep, _ = assess_design(
            model, vehicle, cont, max_force_n=max_force_n, seed=seed, weights=weights
        )
        out["continuous"] = {
            "metrics": {k: cstep.get(k) for k in DEGRADATION_METRICS},
            "margins": margins_of(model, cont, bode=False),
            "degradation": {k: _change(cstep.get(k), step.get(k)) for k in DEGRADATION_METRICS},
            "note": "the continuous LQG on the same sensors and noise, on the same step "
            "scenario and seed: change = discrete - continuous, change_pct = discrete / "
            f"continuous - 1 [%] (none below {_NEGLIGIBLE:g})",
        }
    elif design.kind == "lqg":
        spec = design.spec
        sspec = StaticOutputSpec(
            **{
                **spec.model_dump(include=set(StaticOutputSpec.model_fields)),
                "kind": "static_output",
            }
        )
        try:
            sof = design_output_feedback(model, sspec)
        except EngineError as exc:
            out["static_output_feedback"] = {"exists": False, "reason": str(exc)}
        else:
            sc = sof.controller
            assert isinstance(sc, OutputFeedback) and sc.F is not None
            out["static_output_feedback"] = {
                "exists": sof.stable,
                "F": sc.F[0].tolist(),
                "fit_residual": sc.fit_residual,
                "closed_loop_poles": _pairs(sof.closed_loop_poles),
                "stable": sof.stable,
                "margins": margins_of(model, sof, bode=False) if sof.stable else None,
                "notes": list(sof.notes),
            }
    return out
