"""One simulation of a vehicle and a controller on a road, with its metrics.

A thin layer over the kernel (:func:`core.simulation.evaluation.evaluate`) for one
loop: every output's trajectory, every metric that applies, and the
warnings (tyre lift-off, which the linear model cannot show).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.models.loop import StateFeedback, closed_loop
from core.models.model import StateSpaceModel
from core.models.params import CostWeights, TimeGrid
from core.models.roads import Road
from core.simulation.evaluation import SINGLE_LOOP_PATH, evaluate, lift_off_warnings

__all__ = ["Response", "simulate"]

Array = npt.NDArray[np.float64]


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
        The model outputs asked for, on the grid.
    units : dict of str to str
    metrics : dict of str to float or None
        Every metric of :mod:`core.simulation.metric_registry` that applies to the
        vehicle and road; ``None`` where it is undefined (a step
        characteristic of an unstable loop, a settling time beyond the
        horizon, a lift-off that never happens).
    stable : bool
        All closed-loop poles in the open left half-plane.
    warnings : list of str
        For example tyre lift-off.
    weighted : dict of str to ndarray
        The exact ISO 2631-1 Wk-weighted acceleration outputs (those returned).
    """

    t: Array
    road: Array
    outputs: dict[str, Array]
    units: dict[str, str]
    metrics: dict[str, float | None]
    stable: bool
    warnings: list[str] = field(default_factory=list)
    weighted: dict[str, Array] = field(default_factory=dict)


def simulate(
    model: StateSpaceModel,
    controller: StateFeedback,
    road: Road,
    grid: TimeGrid,
    *,
    weights: CostWeights | None = None,
    outputs: Sequence[str] | None = None,
) -> Response:
    """Simulate ``model`` under ``controller`` on ``road``.

    Parameters
    ----------
    model : StateSpaceModel
    controller : StateFeedback
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
    weights : CostWeights, optional
        Evaluation weights of J (defaults of :class:`CostWeights`).
    outputs : sequence of str, optional
        The trajectories to return (default every model output).

    Returns
    -------
    Response

    Examples
    --------
    >>> from core.design.methods import passive
    >>> from core.models.params import StepRoad
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> r = simulate(m, passive(m), StepRoad(), TimeGrid(duration_s=5, dt_s=1e-3))
    >>> round(r.metrics["body_position_settling_time_s"], 3)  # Table 3 open loop: 1.97 s
    1.976
    """
    names = list(model.output_names if outputs is None else outputs)
    ev = evaluate(
        model,
        closed_loop(model, controller.K),
        road,
        grid,
        weights=weights,
        keep=names,
        simulate_unstable=True,
        # one loop whose trajectories are kept anyway: the stored-trajectory path is
        # 2x faster here (3.9 -> 2.1 ms quarter-car, 17.7 -> 8.0 ms half-car, every
        # output); the fused one pays off from about 16 loops (same numbers to 1e-9)
        path=SINGLE_LOOP_PATH,
    )
    metrics = ev.row(0)
    return Response(
        t=ev.t,
        road=ev.road,
        outputs={n: ev.outputs[n][0] for n in names},
        units={n: model.output_units[model.output_index(n)] for n in names},
        metrics=metrics,
        stable=bool(ev.stable[0]),
        warnings=lift_off_warnings(model, metrics),
        weighted={n: w[0] for n, w in ev.weighted.items()},
    )
