"""Road inputs on a time grid, one column per axle.

Axle ``i`` sits ``x_i`` ahead of the CG (``StateSpaceModel.axle_positions_m``);
the CG is at ``v t`` at time ``t``, so the axle reaches road position ``s``
at ``t = (s - x_i) / v``: the paper's wheelbase delays (eqs. 22-24,
paper-notes 14).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core.models.iso8608 import ISO8608Road, axle_roads
from core.models.params import BumpRoad, HalfCosineBump, StepRoad, TimeGrid

__all__ = ["Road", "road_profile", "scenario_json"]

Array = npt.NDArray[np.float64]
Road = StepRoad | BumpRoad | HalfCosineBump | ISO8608Road


def road_profile(road: Road, t: Array, axle_positions_m: Sequence[float]) -> Array:
    """Road displacement under each axle [m].

    Parameters
    ----------
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    t : ndarray, shape (T,)
        Time grid [s].
    axle_positions_m : sequence of float
        Each axle's position ahead of the CG [m].

    Returns
    -------
    ndarray, shape (T, number of axles)

    Notes
    -----
    A :class:`StepRoad` rises under every axle at t = 0 (just before the
    first sample): the paper's unit step test, a heave step for the
    half-car. The bumps are flat before an axle reaches ``start_m`` and
    after the last period. An :class:`~core.models.iso8608.ISO8608Road` is the same
    random profile under every axle, delayed by the wheelbase.
    """
    x = np.asarray(axle_positions_m, dtype=float)
    if isinstance(road, ISO8608Road):
        return axle_roads(road, t, axle_positions_m)
    if isinstance(road, StepRoad):
        return np.full((t.size, x.size), road.amplitude_m)
    # distance travelled on the bump by each axle: v t - (d - x_i)
    s = road.speed_m_s * t[:, None] - (road.start_m - x[None, :])
    if isinstance(road, BumpRoad):
        span = road.n_bumps * road.wavelength_m
        on = (s >= 0) & (s <= span)
        return np.where(on, road.height_m * np.sin(2 * np.pi * s / road.wavelength_m), 0.0)
    on = (s >= 0) & (s <= road.length_m)
    return np.where(on, 0.5 * road.height_m * (1 - np.cos(2 * np.pi * s / road.length_m)), 0.0)


def scenario_json(road: Road, grid: TimeGrid) -> dict[str, object]:
    """A road and a grid as a plain dict (what a study was run on)."""
    return {"road": road.model_dump(), "grid": grid.model_dump()}
