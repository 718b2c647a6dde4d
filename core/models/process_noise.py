"""The road as process noise: white road velocity scaled from ISO 8608.

Derivation. ISO 8608 gives the displacement PSD over spatial frequency
``n`` [cycle/m], one-sided (the variance is ``int_0^inf Gd(n) dn``):
``Gd(n) = Gd(n0) (n / n0)^-2``, ``n0 = 0.1 cycle/m``. At speed ``v`` the
temporal frequency is ``f = v n`` [Hz] and the one-sided temporal PSD of the
displacement ``z(t) = z(v t)`` is ``G_z(f) = Gd(f / v) / v``. The velocity
``z'`` has ``G_z'(f) = (2 pi f)^2 G_z(f) = (2 pi n0)^2 Gd(n0) v``: a
constant, i.e. white, one-sided [m^2/s^2 per Hz = m^2/s]. The white noise of
the Kalman filter is written with its two-sided intensity
``E[xi(t) xi(s)] = W delta(t - s)``, whose one-sided PSD is ``2 W``, so

    W = (2 pi n0)^2 Gd(n0) v / 2 = 2 pi^2 n0^2 Gd(n0) v      [m^2/s].

Road class C (``Gd(n0) = 256e-6 m^3``) at 10 m/s gives ``W = 5.05e-4 m^2/s``.
The road displacement under an axle is then integrated white noise (a
random walk): the ``n^-2`` law all the way down to ``n = 0``, where the
synthesised profiles of :mod:`core.models.iso8608` stop at ``n_min``.

Axles. The axles of the half-car run over the same profile, each one
``(x_front - x_i) / v`` later. The estimator here takes the road under each
axle as an *independent* random walk of the same intensity ``W``: tractable
(one state per axle) and correct for each axle on its own, but it neglects
the correlation between the axles, i.e. the preview the front axle gives the
rear ones. A filter that used it (the front road through a Pade delay to
each rear axle) would estimate the rear roads better; this one is
conservative there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from core.base.errors import ScenarioError
from core.models.iso8608 import N0_CYCLES_PER_M, class_gd_n0
from core.models.model import StateSpaceModel

__all__ = [
    "RoadNoise",
    "road_noise",
    "road_velocity_intensity",
    "road_velocity_psd_one_sided",
]

Array = npt.NDArray[np.float64]


def road_velocity_psd_one_sided(gd_n0: float, speed_m_s: float) -> float:
    """One-sided temporal PSD of the road velocity ``(2 pi n0)^2 Gd(n0) v`` [m^2/s].

    Examples
    --------
    >>> round(road_velocity_psd_one_sided(256e-6, 10.0), 8)
    0.00101065
    """
    _check_speed(speed_m_s)
    return (2.0 * math.pi * N0_CYCLES_PER_M) ** 2 * gd_n0 * speed_m_s


def road_velocity_intensity(road_class: str, speed_m_s: float) -> float:
    """Two-sided white-noise intensity ``W`` of the road velocity [m^2/s].

    Parameters
    ----------
    road_class : str
        ISO 8608 class ``"A"`` to ``"H"`` (geometric-mean ``Gd(n0)``).
    speed_m_s : float
        Vehicle speed [m/s], in (0.1, 60].

    Returns
    -------
    float
        ``W = 2 pi^2 n0^2 Gd(n0) v`` (half the one-sided PSD).

    Raises
    ------
    ScenarioError
        Unknown class or a speed outside (0.1, 60] m/s.

    Examples
    --------
    >>> round(road_velocity_intensity("C", 10.0), 8)
    0.00050532
    """
    return road_velocity_psd_one_sided(class_gd_n0(road_class), speed_m_s) / 2.0


def _check_speed(v: float) -> None:
    if not (math.isfinite(v) and 0.1 < v <= 60.0):
        raise ScenarioError(f"speed_m_s must be in (0.1, 60] m/s, got {v!r}")


@dataclass(frozen=True)
class RoadNoise:
    """The process-noise model of the estimator.

    Attributes
    ----------
    road_class : str
    speed_m_s : float
    intensity : float
        ``W`` per axle, two-sided [m^2/s].
    n_axles : int
    model : str
        ``"independent"``: one random walk per axle (module docstring).
    """

    road_class: str
    speed_m_s: float
    intensity: float
    n_axles: int
    model: str = "independent"

    @property
    def W(self) -> Array:
        """Intensity matrix of the road velocities ``W I`` [m^2/s]."""
        return self.intensity * np.eye(self.n_axles)

    def to_json(self) -> dict[str, object]:
        """Plain dict of the settings and the intensity."""
        return {
            "road_class": self.road_class,
            "speed_m_s": self.speed_m_s,
            "intensity_m2_s": self.intensity,
            "convention": "two-sided: E[xi(t) xi(s)] = W delta(t - s); one-sided PSD 2 W",
            "axle_model": self.model,
        }


def road_noise(model: StateSpaceModel, road_class: str = "C", speed_m_s: float = 10.0) -> RoadNoise:
    """The road-velocity noise of ``model`` on an ISO 8608 class at a speed.

    Examples
    --------
    >>> from core.models.vehicles import quarter_car
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> road_noise(quarter_car(PAPER_QUARTER_CAR)).n_axles
    1
    """
    return RoadNoise(
        road_class=road_class,
        speed_m_s=float(speed_m_s),
        intensity=road_velocity_intensity(road_class, speed_m_s),
        n_axles=model.n_roads,
    )
