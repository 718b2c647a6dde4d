"""Ride comfort of a design on a road: the ISO 2631-1 report and the signals behind it.

The body acceleration and its exact Wk-weighted version come from one
simulation by the kernel (vehicle and weighting filter as one linear
system); :func:`core.simulation.comfort.comfort_metrics` turns them into the report
(a_w, VDV, MTVV, crest factor, the comfort bands).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.models.iso8608 import ISO8608Road, road_duration_s
from core.models.loop import StateFeedback
from core.models.model import StateSpaceModel
from core.models.params import TimeGrid
from core.models.roads import Road, scenario_json
from core.simulation.comfort import ComfortReport, comfort_metrics
from core.simulation.response import simulate

__all__ = ["ComfortStudy", "comfort_study", "iso_road_grid"]

Array = npt.NDArray[np.float64]

#: The longest horizon a comfort study simulates [s].
MAX_DURATION_S = 600.0


@dataclass(frozen=True, eq=False)
class ComfortStudy:
    """The comfort report of one design and the signals it was computed from."""

    report: ComfortReport
    t: Array
    a: Array
    a_w: Array
    road: Array
    scenario: dict[str, object]

    def to_json(self, *, max_points: int = 2000) -> dict[str, object]:
        """Plain dict; the signals decimated to at most about ``max_points`` samples for a plot."""
        step = max(1, self.t.size // max_points)
        return {
            "comfort": self.report.to_json(),
            "t": self.t[::step].tolist(),
            "a": self.a[::step].tolist(),
            "a_w": self.a_w[::step].tolist(),
            "road": self.road[::step, 0].tolist(),
            "scenario": self.scenario,
        }


def iso_road_grid(road: ISO8608Road, model: StateSpaceModel, dt_s: float) -> TimeGrid:
    """The grid that drives the whole ISO 8608 profile under every axle (at most 600 s)."""
    return TimeGrid(
        duration_s=min(MAX_DURATION_S, road_duration_s(road, model.axle_positions_m)), dt_s=dt_s
    )


def comfort_study(
    model: StateSpaceModel, controller: StateFeedback, road: Road, grid: TimeGrid
) -> ComfortStudy:
    """ISO 2631-1 comfort of the body acceleration of ``controller`` on ``road``.

    Examples
    --------
    >>> from core.design.methods import passive
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> road = ISO8608Road(length_m=100.0)
    >>> s = comfort_study(m, passive(m), road, iso_road_grid(road, m, 2e-3))
    >>> s.report.weighted_rms_m_s2 < s.report.rms_m_s2  # Wk attenuates below 4 Hz
    True
    """
    r = simulate(model, controller, road, grid, outputs=["body_acceleration"])
    a = r.outputs["body_acceleration"]
    a_w = r.weighted["body_acceleration"]
    return ComfortStudy(
        report=comfort_metrics(a, grid.dt_s, a_w=a_w),
        t=r.t,
        a=a,
        a_w=a_w,
        road=r.road,
        scenario=scenario_json(road, grid),
    )
