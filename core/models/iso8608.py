"""Random road profiles of ISO 8608 classes A-H.

The displacement PSD of a class is ``Gd(n) = Gd(n0) (n / n0)^-2`` with
``n0 = 0.1 cycle/m`` and the geometric mean ``Gd(n0) = 16e-6 * 4^k m^3``
(``k = 0`` for A, 1 for B, ..., 7 for H); each class spans a factor 4,
from half to twice its mean.

A profile is the sum of harmonics

    z(x) = sum_i a_i cos(2 pi n_i x + phi_i),

with ``n_i`` the midpoints of ``N`` equal bins of width ``dn`` over the band
``[n_min, n_max]``, phases ``phi_i`` uniform on ``[0, 2 pi)`` drawn from a
``numpy.random.Generator`` seeded by ``seed`` (never numpy's global state),
and ``a_i = sqrt(2 int_bin Gd dn)``: the exact power of each bin, equal to
the usual ``sqrt(2 Gd(n_i) dn)`` to second order in ``dn``, so that the
profile's variance is exactly the band integral
``Gd(n0) n0^2 (1 / n_min - 1 / n_max)``. By default ``N`` gives
``dn <= 1 / length``, so the profile does not repeat within its length.

Every axle drives over the same profile: the front axle reaches road
position ``s`` at ``t = s / v`` and an axle ``d`` metres behind it ``d / v``
later (axle positions from ``StateSpaceModel.axle_positions_m``). The road
is flat outside ``[0, length_m]``; raised-cosine tapers of ``taper_m`` at
both ends bring the profile from and back to zero without a step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

from core.base.errors import ScenarioError
from core.models.params import MAX_SEED

__all__ = [
    "N0_CYCLES_PER_M",
    "ROAD_CLASSES",
    "ISO8608Road",
    "ISO8608RoadTagged",
    "RoadProfile",
    "axle_roads",
    "band_rms",
    "class_gd_n0",
    "class_limits",
    "displacement_psd",
    "road_duration_s",
    "synthesize",
]

Array = npt.NDArray[np.float64]
RoadClass = Literal["A", "B", "C", "D", "E", "F", "G", "H"]

#: Reference spatial frequency of ISO 8608 [cycle/m].
N0_CYCLES_PER_M = 0.1
#: The eight classes, best to worst.
ROAD_CLASSES: tuple[str, ...] = ("A", "B", "C", "D", "E", "F", "G", "H")
#: Most harmonics one profile may have (bounds memory and time).
MAX_HARMONICS = 50_000
#: Harmonics evaluated in one block of the fast uniform-grid sum.
_CHUNK = 4096


def class_gd_n0(road_class: str) -> float:
    """Geometric-mean ``Gd(n0)`` of a class [m^3]: ``16e-6 * 4^k``.

    Examples
    --------
    >>> class_gd_n0("A"), class_gd_n0("C")
    (1.6e-05, 0.000256)
    """
    if road_class not in ROAD_CLASSES:
        raise ScenarioError(f"road_class must be one of {', '.join(ROAD_CLASSES)}")
    return 16e-6 * 4.0 ** ROAD_CLASSES.index(road_class)


def class_limits(road_class: str) -> tuple[float, float]:
    """Lower and upper ``Gd(n0)`` of a class [m^3]: half and twice its mean."""
    g = class_gd_n0(road_class)
    return g / 2.0, g * 2.0


def displacement_psd(n: npt.ArrayLike, gd_n0: float) -> Array:
    """``Gd(n) = Gd(n0) (n / n0)^-2`` [m^3] at spatial frequencies ``n`` > 0 [cycle/m]."""
    na = np.asarray(n, dtype=float)
    if not np.all(np.isfinite(na)) or np.any(na <= 0):
        raise ScenarioError("n: spatial frequencies must be finite and > 0 cycle/m")
    out: Array = gd_n0 * (na / N0_CYCLES_PER_M) ** -2
    return out


def band_rms(gd_n0: float, n_min: float, n_max: float) -> float:
    """RMS elevation of the band: ``sqrt(int_(n_min)^(n_max) Gd dn)`` [m] (0 for an empty band)."""
    if not 0 < n_min <= n_max:
        raise ScenarioError(f"need 0 < n_min <= n_max, got n_min={n_min}, n_max={n_max}")
    return math.sqrt(gd_n0 * N0_CYCLES_PER_M**2 * (1.0 / n_min - 1.0 / n_max))


class ISO8608Road(BaseModel):
    """A random ISO 8608 road driven at constant speed.

    Every field is in SI with its unit in the description; out-of-range
    values are refused with a message naming the field and the limit.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    kind: Literal["iso8608"] = "iso8608"
    road_class: RoadClass = Field(
        default="C", description="ISO 8608 class A (best) to H; Gd(n0) = 16e-6 * 4^k m^3"
    )
    speed_m_s: float = Field(default=10.0, gt=0.1, le=60.0, description="Vehicle speed [m/s]")
    length_m: float = Field(
        default=200.0, gt=1.0, le=20_000.0, description="Length of the profile [m]"
    )
    seed: int = Field(default=0, ge=0, le=MAX_SEED, description="Seed of the random phases (PCG64)")
    n_min_cyc_m: float = Field(
        default=0.01,
        ge=1e-3,
        le=10.0,
        description="Lowest spatial frequency of the band [cycle/m] (longest wavelength 1/n)",
    )
    n_max_cyc_m: float = Field(
        default=5.0,
        gt=1e-3,
        le=100.0,
        description="Highest spatial frequency of the band [cycle/m]",
    )
    n_harmonics: int | None = Field(
        default=None,
        ge=1,
        le=MAX_HARMONICS,
        description="Number of harmonics (default: enough for a bin width <= 1/length_m, "
        f"at most {MAX_HARMONICS})",
    )
    taper_m: float = Field(
        default=5.0,
        ge=0.0,
        le=1000.0,
        description="Raised-cosine fade-in and fade-out at each end of the profile [m]; "
        "at most half the length (a longer one is cut to half)",
    )

    @model_validator(mode="before")
    @classmethod
    def _order_band(cls, data: Any) -> Any:
        """A band given high to low is the same band: swapped (each end within its limits)."""
        if not isinstance(data, dict):
            return data
        lo = data.get("n_min_cyc_m", cls.model_fields["n_min_cyc_m"].default)
        hi = data.get("n_max_cyc_m", cls.model_fields["n_max_cyc_m"].default)
        numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (lo, hi))
        if numbers and 1e-3 <= lo <= 10.0 and 1e-3 < hi <= 100.0 and hi < lo:
            return {**data, "n_min_cyc_m": hi, "n_max_cyc_m": lo}
        return data

    @property
    def gd_n0(self) -> float:
        """``Gd(n0)`` of the class [m^3]."""
        return class_gd_n0(self.road_class)

    @property
    def harmonics(self) -> int:
        """The number of harmonics used (``n_harmonics`` or the default)."""
        if self.n_harmonics is not None:
            return self.n_harmonics
        n = math.ceil(self.length_m * (self.n_max_cyc_m - self.n_min_cyc_m) - 1e-9)
        return min(max(1, n), MAX_HARMONICS)

    @property
    def rms_m(self) -> float:
        """Theoretical RMS elevation of the band [m]."""
        return band_rms(self.gd_n0, self.n_min_cyc_m, self.n_max_cyc_m)


class ISO8608RoadTagged(ISO8608Road):
    """An ISO 8608 road in a union of roads (``kind`` required)."""

    kind: Literal["iso8608"]


@dataclass(frozen=True, eq=False)
class RoadProfile:
    """A synthesised profile: ``z(x) = sum a_i cos(2 pi n_i x + phi_i)``.

    Attributes
    ----------
    road : ISO8608Road
        The settings it was drawn from.
    n : ndarray, shape (N,)
        Spatial frequencies [cycle/m] (bin midpoints).
    dn : float
        Bin width [cycle/m].
    amplitude : ndarray, shape (N,)
        ``a_i`` [m].
    phase : ndarray, shape (N,)
        ``phi_i`` [rad].
    """

    road: ISO8608Road
    n: Array
    dn: float
    amplitude: Array
    phase: Array

    @property
    def variance_m2(self) -> float:
        """``sum a_i^2 / 2``: the profile's variance, the band integral of Gd [m^2]."""
        return float(np.sum(self.amplitude**2) / 2.0)

    def elevation(self, x: npt.ArrayLike) -> Array:
        """``z(x)`` [m] at any positions ``x`` [m], without tapers.

        A uniform grid is summed in blocks of complex exponentials (one
        matrix product); other positions directly.
        """
        xa = np.asarray(x, dtype=float)
        if not np.all(np.isfinite(xa)):
            raise ScenarioError("x: positions must be finite")
        flat = xa.reshape(-1)
        if flat.size >= 3:
            ds = float(flat[-1] - flat[0]) / (flat.size - 1)
            grid = flat[0] + ds * np.arange(flat.size)
            tol = 64 * np.finfo(float).eps * max(1.0, float(np.max(np.abs(flat))))
            if ds != 0 and float(np.max(np.abs(flat - grid))) <= tol:
                return self._uniform(float(flat[0]), ds, flat.size).reshape(xa.shape)
        out = np.zeros(flat.size)
        c = self.amplitude * np.exp(1j * self.phase)
        for i in range(0, self.n.size, _CHUNK):
            sl = slice(i, i + _CHUNK)
            out += np.real(np.exp(2j * np.pi * np.outer(flat, self.n[sl])) @ c[sl])
        return out.reshape(xa.shape)

    def _uniform(self, s0: float, ds: float, T: int) -> Array:
        """``z(s0 + k ds)`` for ``k < T``, as ``Re(U @ V)`` with ``k = b B + j``.

        ``U[b, i] = c_i exp(2 pi j n_i (s0 + b B ds))`` and
        ``V[i, j] = exp(2 pi j n_i j ds)``: ``(T / B + B) N`` exponentials
        instead of ``T N``, and one matrix product.
        """
        B = max(1, math.isqrt(T))
        nb = -(-T // B)
        out = np.zeros(nb * B)
        c = self.amplitude * np.exp(1j * self.phase)
        starts = s0 + np.arange(nb) * (B * ds)
        offs = np.arange(B) * ds
        for i in range(0, self.n.size, _CHUNK):
            n = self.n[i : i + _CHUNK]
            U = np.exp(2j * np.pi * np.outer(starts, n)) * c[i : i + _CHUNK]
            V = np.exp(2j * np.pi * np.outer(n, offs))
            # Re(U V) with two real products instead of one complex one
            out += (U.real @ V.real - U.imag @ V.imag).reshape(-1)
        return out[:T]

    def taper(self, s: npt.ArrayLike) -> Array:
        """The fade-in/fade-out window at road positions ``s``: 0 outside the road."""
        sa = np.asarray(s, dtype=float)
        L = self.road.length_m
        tp = min(self.road.taper_m, 0.5 * L)  # a taper covers at most half the profile
        w = ((sa >= 0) & (sa <= L)).astype(float)
        if tp > 0:
            edge = np.minimum(sa, L - sa)
            ramp = (edge >= 0) & (edge < tp)
            w = np.where(ramp, 0.5 * (1 - np.cos(np.pi * np.clip(edge, 0, tp) / tp)), w)
        return w

    def to_json(self) -> dict[str, object]:
        """Plain dict: the settings, the harmonics and the variance."""
        return {
            "road": self.road.model_dump(),
            "n_cyc_m": self.n.tolist(),
            "dn_cyc_m": self.dn,
            "amplitude_m": self.amplitude.tolist(),
            "phase_rad": self.phase.tolist(),
            "rms_m": math.sqrt(self.variance_m2),
            "rms_theory_m": self.road.rms_m,
        }


def synthesize(road: ISO8608Road) -> RoadProfile:
    """Draw the harmonics of ``road`` (the same ``seed`` gives the same profile).

    Examples
    --------
    >>> p = synthesize(ISO8608Road(road_class="C", length_m=100.0))
    >>> round(p.variance_m2**0.5 / p.road.rms_m, 12)
    1.0
    """
    N = road.harmonics
    lo, hi = road.n_min_cyc_m, road.n_max_cyc_m
    dn = (hi - lo) / N
    edges = lo + dn * np.arange(N + 1)
    edges[-1] = hi
    n = 0.5 * (edges[:-1] + edges[1:])
    power = road.gd_n0 * N0_CYCLES_PER_M**2 * (1.0 / edges[:-1] - 1.0 / edges[1:])
    rng = np.random.default_rng(road.seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=N)
    return RoadProfile(road=road, n=n, dn=dn, amplitude=np.sqrt(2.0 * power), phase=phase)


def road_duration_s(road: ISO8608Road, axle_positions_m: Sequence[float]) -> float:
    """Time for the last axle to leave the profile [s]: ``(length + wheelbase) / v``."""
    x = np.asarray(axle_positions_m, dtype=float)
    return float((road.length_m + (x.max() - x.min())) / road.speed_m_s)


def axle_roads(
    road: ISO8608Road | RoadProfile,
    t: npt.ArrayLike,
    axle_positions_m: Sequence[float],
) -> Array:
    """The road under each axle on a time grid [m], one column per axle.

    Parameters
    ----------
    road : ISO8608Road or RoadProfile
        Settings (synthesised here) or an already drawn profile.
    t : array_like, shape (T,)
        Time [s].
    axle_positions_m : sequence of float
        Each axle's position ahead of the CG [m]
        (``StateSpaceModel.axle_positions_m``).

    Returns
    -------
    ndarray, shape (T, number of axles)
        Column ``i`` is ``taper(s_i) z(s_i)`` with ``s_i = v t - (x_front - x_i)``:
        the front axle is at the start of the road at ``t = 0``, every other
        axle sees the same profile ``(x_front - x_i) / v`` later.

    Examples
    --------
    >>> import numpy as np
    >>> w = axle_roads(ISO8608Road(length_m=50.0), np.arange(101) * 0.01, (1.0, -2.0))
    >>> w.shape
    (101, 2)
    """
    prof = road if isinstance(road, RoadProfile) else synthesize(road)
    ta = np.asarray(t, dtype=float).reshape(-1)
    if not np.all(np.isfinite(ta)):
        raise ScenarioError("t: times must be finite")
    x = np.asarray(axle_positions_m, dtype=float).reshape(-1)
    if x.size == 0 or not np.all(np.isfinite(x)):
        raise ScenarioError("axle_positions_m: need at least one finite position")
    v = prof.road.speed_m_s
    out = np.empty((ta.size, x.size))
    for i, xi in enumerate(x):
        s = v * ta - (x.max() - xi)
        out[:, i] = prof.taper(s) * prof.elevation(s)
    return out
