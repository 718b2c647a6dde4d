"""Simulation of an output-feedback loop with seeded measurement noise.

The loop of :func:`core.output_feedback.lqg.output_feedback_loop` has inputs ``[w; v]``:
the road under each axle (:func:`core.models.roads.road_profile`: step, bumps,
half-cosine, ISO 8608) and the sensor noise. Both go through
:func:`core.numerics.foh.foh_trajectories`, which interpolates every input
linearly between samples (first-order hold) and is exact for that input.

Noise sampling. Each sensor's noise is a white sequence on the simulation
grid, ``v_k ~ N(0, V / dt)`` with ``V = rho^2 / 2`` the two-sided intensity
(:mod:`core.models.sensors`), drawn from ``numpy.random.default_rng(seed)`` as one
``standard_normal((T, p))`` array (row k, column = sensor). Linear
interpolation of that sequence has the spectrum ``V sinc^4(f dt)``: equal to
the sensor's density well below the grid's Nyquist frequency ``1 / (2 dt)``
and rolled off above it, like a sensor behind an anti-alias filter.

Measurements are returned with their road-velocity term: a sensor that sees
``w'`` gets ``D_wd`` times the slope of the road over the grid interval
ending at each sample (zero at ``t = 0``; a road step, which rises just
before the first sample, shows only through the state it leaves).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.models.model import StateSpaceModel
from core.models.params import StepRoad, TimeGrid
from core.models.roads import Road, road_profile
from core.models.sensors import Measurement
from core.numerics.foh import foh_trajectories
from core.numerics.stability import is_stable
from core.output_feedback.loop_metrics import scenario_metrics
from core.output_feedback.lqg import OutputFeedback, output_feedback_loop

__all__ = [
    "OutputFeedbackResponse",
    "noise_samples",
    "noisy_loop_response",
    "noisy_output_feedback_response",
    "road_slope",
]

Array = npt.NDArray[np.float64]


@dataclass
class OutputFeedbackResponse:
    """Time series of an output-feedback loop.

    Attributes
    ----------
    t : ndarray, shape (T,)
    road : ndarray, shape (T, m)
    outputs : dict of str to ndarray
        Every model output.
    measurements : dict of str to ndarray
        What each sensor delivered (noise included).
    estimates : dict of str to ndarray
        The controller's estimate of each plant state relative to the road
        (``x - Pi w``, :mod:`core.output_feedback.estimation`); empty for static feedback.
    relative_states : dict of str to ndarray
        The true ``x - Pi w`` beside it.
    metrics : dict
        :func:`core.output_feedback.loop_metrics.scenario_metrics`, plus ``stable`` and
        ``closed_loop_poles`` as ``[[re, im], ...]``.
    noise_seed : int or None
        ``None`` when simulated without noise.
    noise_std : dict of str to float
        Standard deviation of each sensor's noise samples ``sqrt(V / dt)``.
    """

    t: Array
    road: Array
    outputs: dict[str, Array]
    measurements: dict[str, Array]
    estimates: dict[str, Array]
    relative_states: dict[str, Array]
    metrics: dict[str, object]
    noise_seed: int | None
    noise_std: dict[str, float] = field(default_factory=dict)


def noise_samples(V: Array, n_samples: int, dt: float, seed: int) -> Array:
    """White sensor noise on a grid: ``standard_normal((T, p)) * sqrt(diag(V) / dt)``.

    Examples
    --------
    >>> import numpy as np
    >>> noise_samples(np.diag([0.5]), 4, 0.5, 0).shape
    (4, 1)
    """
    rng = np.random.default_rng(seed)
    e = rng.standard_normal((n_samples, V.shape[0]))
    out: Array = e * np.sqrt(np.diag(V) / dt)[None, :]
    return out


def road_slope(w: Array, dt: float) -> Array:
    """Backward difference of the road on the grid, zero at the first sample."""
    out = np.zeros_like(w)
    out[1:] = (w[1:] - w[:-1]) / dt
    return out


def noisy_output_feedback_response(
    model: StateSpaceModel,
    controller: OutputFeedback,
    road: Road,
    grid: TimeGrid,
    *,
    seed: int | None = 0,
) -> OutputFeedbackResponse:
    """Simulate ``model`` under an output-feedback ``controller`` on ``road``.

    Parameters
    ----------
    model : StateSpaceModel
    controller : OutputFeedback
        From :func:`core.output_feedback.lqg.design_lqg` or
        :func:`core.output_feedback.lqg.static_output_feedback`.
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
    seed : int or None
        Seed of the sensor noise; ``None`` simulates without noise.

    Returns
    -------
    OutputFeedbackResponse

    Raises
    ------
    SimulationError
        The loop is unstable and diverged.
    """
    est = controller.estimator
    return noisy_loop_response(
        model,
        controller.measurement,
        (controller.Ac, controller.Bc, controller.Cc, controller.Dc),
        road,
        grid,
        seed=seed,
        estimate_rows=est.plant_rows if controller.n_states else None,
        frame=est.frame,
    )


def noisy_loop_response(
    model: StateSpaceModel,
    meas: Measurement,
    law: tuple[Array, Array, Array, Array],
    road: Road,
    grid: TimeGrid,
    *,
    seed: int | None = 0,
    estimate_rows: Array | None = None,
    frame: Array | None = None,
) -> OutputFeedbackResponse:
    """Simulate a continuous controller ``law = (Ac, Bc, Cc, Dc)`` on the sensors ``meas``.

    The matrix-level form of :func:`noisy_output_feedback_response` (what an
    exported design carries); ``estimate_rows`` and ``frame`` add the
    estimates and the true relative states.
    """
    Ac, Bc, Cc, Dc = law
    loop = output_feedback_loop(
        model, meas, Ac, Bc, Cc, Dc, estimate_rows=estimate_rows, frame=frame
    )
    t: Array = np.arange(grid.n_points, dtype=np.float64) * np.float64(grid.dt_s)
    w = road_profile(road, t, model.axle_positions_m)
    p = meas.n_sensors
    v = np.zeros((t.size, p)) if seed is None else noise_samples(meas.V, t.size, grid.dt_s, seed)
    u_in = np.hstack([w, v])
    Y = foh_trajectories(loop.A[None], loop.B[None], loop.C[None], loop.D[None], u_in, grid.dt_s)[0]

    def take(key: str) -> dict[str, Array]:
        if key not in loop.blocks:
            return {}
        sl = loop.blocks[key]
        return dict(zip(loop.output_names[sl], Y[sl], strict=True))

    outputs = take("outputs")
    ym = Y[loop.blocks["measurements"]] + (meas.D_wd @ road_slope(w, grid.dt_s).T)
    measurements = dict(zip(meas.names, ym, strict=True))
    est_series = {k.removeprefix("estimate:"): y for k, y in take("estimates").items()}
    rel_series = {k.removeprefix("true:"): y for k, y in take("relative_states").items()}
    step = road.amplitude_m if isinstance(road, StepRoad) else None
    ib = model.output_index("body_position")
    yf = float(loop.dc_gain_roads()[ib] @ w[0]) if step is not None else None
    metrics: dict[str, object] = dict(
        scenario_metrics(t, outputs, step_amplitude_m=step, body_final_m=yf)
    )
    poles = loop.poles
    metrics["stable"] = bool(is_stable(poles))
    metrics["closed_loop_poles"] = [[float(z.real), float(z.imag)] for z in poles]
    std = np.sqrt(np.diag(meas.V) / grid.dt_s) if seed is not None else np.zeros(p)
    return OutputFeedbackResponse(
        t=t,
        road=w,
        outputs=outputs,
        measurements=measurements,
        estimates=est_series,
        relative_states=rel_series,
        metrics=metrics,
        noise_seed=seed,
        noise_std=dict(zip(meas.names, (float(s) for s in std), strict=True)),
    )
