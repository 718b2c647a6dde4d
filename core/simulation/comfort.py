"""Ride comfort by ISO 2631-1: the Wk frequency weighting and its metrics.

The plain RMS of body acceleration is *not* the ISO 2631 comfort value
(paper-notes 10): the standard first weights the signal with the Wk filter
(vertical, seated), ``H = Hh Hl Ht Hs`` with ``s = j 2 pi f``,

- ``Hh = 1 / (1 + w1/(Q1 s) + (w1/s)^2)``, band-limiting high-pass, f1 = 0.4 Hz;
- ``Hl = 1 / (1 + s/(Q2 w2) + (s/w2)^2)``, band-limiting low-pass, f2 = 100 Hz;
- ``Ht = (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)``, acceleration-velocity
  transition, f3 = f4 = 12.5 Hz, Q4 = 0.63;
- ``Hs = (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2) (w5/w6)^2``,
  upward step, f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91;

with Q1 = Q2 = 1/sqrt(2). ``|Wk|`` is 0.482 at 1 Hz, 1.054 at 6.31 Hz and
0.636 at 19.95 Hz.

Time signals are weighted by simulating the analogue filter *exactly* on
the signal grid: the filter is split into its four complex modes (poles of
the four sections, residues in closed form), each mode is discretised with
a first-order hold by a matrix exponential (the same discretisation as
:func:`core.numerics.foh.foh_trajectories`) and run as a one-pole recursion. That
is exact for an input that is linear between samples. For a sampled smooth
signal, linear interpolation attenuates a component at ``f`` by
``sinc^2(f dt)`` (2.1 % at 80 Hz on a 1 ms grid); the default
``interpolation="bandlimited"`` undoes that droop with the 3-tap
pre-emphasis ``[-1/12, 7/6, -1/12]`` to ``O((f dt)^4)`` (0.07 % at 80 Hz,
1 ms). :func:`wk_weighted_output` weights a vehicle output with no
interpolation at all, by simulating the vehicle and the filter as one
linear system.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy import linalg, signal

from core.base.errors import ScenarioError
from core.models.loop import closed_loop
from core.models.model import StateSpaceModel
from core.numerics.foh import foh_trajectories

__all__ = [
    "COMFORT_BANDS",
    "WK",
    "ComfortBand",
    "ComfortReport",
    "WkParameters",
    "comfort_bands",
    "comfort_metrics",
    "crest_factor",
    "mtvv",
    "running_rms",
    "vdv",
    "weight_wk",
    "weighted_rms",
    "wk_magnitude",
    "wk_response",
    "wk_state_space",
    "wk_weighted_output",
]

Array = npt.NDArray[np.float64]
CArray = npt.NDArray[np.complex128]
Interpolation = Literal["bandlimited", "linear"]

#: Running-RMS integration time of the MTVV (ISO 2631-1, 6.3.2) [s].
MTVV_WINDOW_S = 1.0

#: ISO 2631-1 6.3.3: above these the basic (RMS) method may underestimate.
CREST_FACTOR_LIMIT = 9.0
MTVV_RATIO_LIMIT = 1.5
VDV_RATIO_LIMIT = 1.75


@dataclass(frozen=True)
class WkParameters:
    """Corner frequencies [Hz] and quality factors of ISO 2631-1 weighting Wk."""

    f1: float = 0.4
    f2: float = 100.0
    f3: float = 12.5
    f4: float = 12.5
    q4: float = 0.63
    f5: float = 2.37
    q5: float = 0.91
    f6: float = 3.35
    q6: float = 0.91
    q1: float = 1.0 / math.sqrt(2.0)
    q2: float = 1.0 / math.sqrt(2.0)


#: The standard's Wk (vertical, seated).
WK = WkParameters()


def wk_response(f: npt.ArrayLike, *, weighting: WkParameters = WK) -> CArray:
    """Exact analogue frequency response ``H(j 2 pi f)`` of the Wk weighting.

    Parameters
    ----------
    f : array_like
        Frequencies [Hz], > 0.
    weighting : WkParameters
        Defaults to ISO 2631-1 Wk.

    Returns
    -------
    ndarray of complex, the shape of ``f``

    Raises
    ------
    ScenarioError
        A frequency that is not finite and > 0.

    Examples
    --------
    >>> round(float(abs(wk_response(1.0))), 3)
    0.482
    """
    fa = np.asarray(f, dtype=float)
    if not np.all(np.isfinite(fa)) or np.any(fa <= 0):
        raise ScenarioError("f: every frequency must be finite and > 0 Hz")
    p = weighting
    s = 2j * np.pi * fa
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * x for x in (p.f1, p.f2, p.f3, p.f4, p.f5, p.f6))
    hh = 1.0 / (1.0 + w1 / (p.q1 * s) + (w1 / s) ** 2)
    hl = 1.0 / (1.0 + s / (p.q2 * w2) + (s / w2) ** 2)
    ht = (1.0 + s / w3) / (1.0 + s / (p.q4 * w4) + (s / w4) ** 2)
    hs = (1.0 + s / (p.q5 * w5) + (s / w5) ** 2) / (1.0 + s / (p.q6 * w6) + (s / w6) ** 2)
    out: CArray = hh * hl * ht * hs * (w5 / w6) ** 2
    return out


def wk_magnitude(f: npt.ArrayLike, *, weighting: WkParameters = WK) -> Array:
    """``|Wk(j 2 pi f)|`` (see :func:`wk_response`)."""
    out: Array = np.abs(wk_response(f, weighting=weighting))
    return out


def _sections(p: WkParameters) -> list[tuple[Array, Array]]:
    """The four sections as ``(num, den)`` in descending powers of s, ``den`` monic."""
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * x for x in (p.f1, p.f2, p.f3, p.f4, p.f5, p.f6))
    return [
        (np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / p.q1, w1**2])),
        (np.array([0.0, 0.0, w2**2]), np.array([1.0, w2 / p.q2, w2**2])),
        (np.array([0.0, w4**2 / w3, w4**2]), np.array([1.0, w4 / p.q4, w4**2])),
        (np.array([1.0, w5 / p.q5, w5**2]), np.array([1.0, w6 / p.q6, w6**2])),
    ]


def wk_state_space(*, weighting: WkParameters = WK) -> tuple[Array, Array, Array, Array]:
    """An 8-state realisation ``(A, B, C, D)`` of Wk: the four sections in series.

    Each section ``(b2 s^2 + b1 s + b0) / (s^2 + (w/Q) s + w^2)`` is realised
    with the scaled states ``x1 = w^2 / den * u`` and ``x2 = x1' / w``, so no
    entry grows with ``w^2``.

    Returns
    -------
    A, B, C, D : ndarray
        Shapes (8, 8), (8, 1), (1, 8), (1, 1).
    """
    A, B, C, D = _wk_realisation(weighting)
    return A.copy(), B.copy(), C.copy(), D.copy()


@lru_cache(maxsize=8)
def _wk_realisation(weighting: WkParameters) -> tuple[Array, Array, Array, Array]:
    """:func:`wk_state_space`, built once per weighting (read-only arrays)."""
    A = np.zeros((8, 8))
    B = np.zeros((8, 1))
    # the input of section i is c_prev x + d_prev u: carry it as a row over [x, u]
    feed = np.zeros(9)
    feed[8] = 1.0
    for i, (num, den) in enumerate(_sections(weighting)):
        w = math.sqrt(den[2])
        a1 = den[1]
        b2, b1, b0 = num
        j = 2 * i
        A[j, j + 1] = w
        A[j + 1, j] = -w
        A[j + 1, j + 1] = -a1
        # x2' gets + w * (section input)
        A[j + 1, :8] += w * feed[:8]
        B[j + 1, 0] += w * feed[8]
        out = np.zeros(9)
        out[j] = (b0 - b2 * den[2]) / w**2
        out[j + 1] = (b1 - b2 * a1) / w
        out += b2 * feed
        feed = out
    parts = (A, B, feed[None, :8].copy(), feed[None, 8:].copy())
    for a in parts:
        a.flags.writeable = False
    return parts


def wk_cascade(
    A: Array,
    B: Array,
    C: Array,
    D: Array,
    wk_rows: Sequence[int],
    rows: Sequence[int] = (),
    *,
    weighting: WkParameters = WK,
) -> tuple[Array, Array, Array, Array]:
    """Systems whose outputs feed Wk filters: one system, the filters as extra states.

    Parameters
    ----------
    A, B, C, D : ndarray
        A batch of systems, shapes (N, n, n), (N, n, m), (N, p, n), (N, p, m).
    wk_rows : sequence of int
        The outputs weighted, each by its own 8-state filter (:func:`wk_state_space`).
    rows : sequence of int
        Outputs passed through unweighted, first.

    Returns
    -------
    A, B, C, D : ndarray
        The cascades: outputs ``rows``, then the weighted version of each of
        ``wk_rows``; the input and the first ``n`` states are the system's.

    Notes
    -----
    Each filter's states are scaled by a power of two per member,
    ``z' = z / 2^k``: the coupling ``Bw C_row`` (large for a stiff loop's
    acceleration) comes down to the size of the other blocks, so the matrix
    exponential of the discretisation needs few squarings (a 4-state loop
    at 1 ms: about 20 us instead of 2 ms). Powers of two scale exactly: the
    outputs are the same to rounding.
    """
    Aw, Bw, Cw, Dw = _wk_realisation(weighting)
    N, n, _ = A.shape
    nw, k = Aw.shape[0], len(wk_rows)
    na, p0 = n + k * nw, len(rows)
    Aa = np.zeros((N, na, na))
    Aa[:, :n, :n] = A
    Ba = np.zeros((N, na, B.shape[2]))
    Ba[:, :n] = B
    Ca = np.zeros((N, p0 + k, na))
    Ca[:, :p0, :n] = C[:, list(rows)]
    Da = np.zeros((N, p0 + k, B.shape[2]))
    Da[:, :p0] = D[:, list(rows)]
    size = np.maximum(np.abs(A).sum(axis=1).max(axis=1), np.abs(Aw).sum(axis=0).max())
    for j, r in enumerate(wk_rows):
        s = slice(n + j * nw, n + (j + 1) * nw)
        Ci, Di = C[:, [r]], D[:, [r]]
        coupling = Bw @ Ci
        big = np.maximum(np.abs(coupling).sum(axis=1).max(axis=1), 1e-300) / size
        e = np.clip(np.ceil(np.log2(big)), 0, 1000).astype(np.int64)
        scale = np.ldexp(1.0, -e)[:, None, None]  # 2^-k per member
        Aa[:, s, :n] = coupling * scale
        Aa[:, s, s] = Aw
        Ba[:, s] = Bw @ Di * scale
        Ca[:, p0 + j, :n] = (Dw @ Ci)[:, 0]
        Ca[:, p0 + j, s] = (Cw[None] / scale)[:, 0]
        Da[:, p0 + j] = (Dw @ Di)[:, 0]
    return Aa, Ba, Ca, Da


@dataclass(frozen=True)
class _Modes:
    """Wk as ``sum_i 2 Re(r_i / (s - p_i))`` over one pole of each conjugate pair."""

    poles: CArray
    residues: CArray


def _wk_modes(p: WkParameters) -> _Modes:
    secs = _sections(p)
    poles, residues = [], []
    for i, (num, den) in enumerate(secs):
        disc = complex(den[1] ** 2 - 4 * den[2])
        pole = (-den[1] + np.sqrt(disc)) / 2
        if abs(pole.imag) == 0:  # pragma: no cover - every Wk section is underdamped
            raise ScenarioError("Wk sections must be underdamped (Q > 1/2)")
        r = np.polyval(num, pole) / (pole - np.conj(pole))
        for k, (n2, d2) in enumerate(secs):
            if k != i:
                r *= np.polyval(n2, pole) / np.polyval(d2, pole)
        poles.append(pole)
        residues.append(r)
    return _Modes(np.array(poles, dtype=complex), np.array(residues, dtype=complex))


def _foh_scalar(pole: complex, dt: float) -> tuple[complex, complex, complex]:
    """``x[k+1] = lam x[k] + g0 u[k] + g1 u[k+1]`` for ``x' = pole x + u``, u linear."""
    M = np.zeros((3, 3), dtype=complex)
    M[0, 0] = pole * dt
    M[0, 1] = dt
    M[1, 2] = 1.0
    E = linalg.expm(M)
    lam, g1 = complex(E[0, 0]), complex(E[0, 2])
    return lam, complex(E[0, 1]) - g1, g1


def _check_signal(a: npt.ArrayLike, dt: float, name: str = "a") -> Array:
    x = np.asarray(a, dtype=float)
    if x.ndim not in (1, 2) or x.shape[-1] < 2:
        raise ScenarioError(f"{name}: need a signal of shape (T,) or (N, T) with T >= 2 samples")
    if not np.all(np.isfinite(x)):
        raise ScenarioError(f"{name}: the signal has non-finite samples")
    if not (math.isfinite(dt) and dt > 0):
        raise ScenarioError(f"dt: the sample interval must be finite and > 0 s, got {dt}")
    return x


def _pre_emphasis(x: Array) -> Array:
    """``[-1/12, 7/6, -1/12]`` along the last axis, ends replicated."""
    pad = np.concatenate([x[..., :1], x, x[..., -1:]], axis=-1)
    out: Array = (7.0 / 6.0) * x - (pad[..., :-2] + pad[..., 2:]) / 12.0
    return out


def weight_wk(
    a: npt.ArrayLike,
    dt: float,
    *,
    interpolation: Interpolation = "bandlimited",
    weighting: WkParameters = WK,
) -> Array:
    """Weight an acceleration signal with Wk, by the exact analogue filter.

    Parameters
    ----------
    a : array_like, shape (T,) or (N, T)
        Acceleration samples [m/s^2] on the grid ``t_k = k dt``.
    dt : float
        Sample interval [s].
    interpolation : {"bandlimited", "linear"}
        ``"linear"``: the exact response of Wk to the signal interpolated
        linearly between samples (the vehicle simulation's convention for
        the road). ``"bandlimited"`` (default): the same after a 3-tap
        pre-emphasis that cancels linear interpolation's ``sinc^2(f dt)``
        droop, for sampled smooth signals (gain error ``~0.18 (pi f dt)^4``).
    weighting : WkParameters
        Defaults to ISO 2631-1 Wk.

    Returns
    -------
    ndarray
        The weighted signal ``a_w``, same shape; the filter starts at rest.

    Raises
    ------
    ScenarioError
        A signal with fewer than two samples, non-finite samples or a bad ``dt``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(40001) * 1e-3
    >>> aw = weight_wk(np.sin(2 * np.pi * t), 1e-3)
    >>> round(float(np.max(np.abs(aw[-1000:]))), 3)  # steady state: |Wk(1 Hz)|
    0.482
    """
    x = _check_signal(a, dt)
    if interpolation not in ("bandlimited", "linear"):
        raise ScenarioError(
            f"interpolation must be 'bandlimited' or 'linear', got {interpolation!r}"
        )
    u = _pre_emphasis(x) if interpolation == "bandlimited" else x
    md = _wk_modes(weighting)
    y = np.zeros(u.shape)
    zero = np.zeros((*u.shape[:-1], 1))
    for pole, res in zip(md.poles, md.residues, strict=True):
        lam, g0, g1 = _foh_scalar(complex(pole), dt)
        # x[0] = 0 (at rest), x[k] = lam x[k-1] + g0 u[k-1] + g1 u[k]
        v = np.concatenate([g0 * u[..., :-1] + g1 * u[..., 1:], zero], axis=-1)
        xk = signal.lfilter([0.0, 1.0], [1.0, -lam], v, axis=-1)
        y += 2.0 * np.real(res * xk)
    return y


def wk_weighted_output(
    model: StateSpaceModel,
    K: npt.ArrayLike,
    w: Array,
    dt: float,
    *,
    output: str = "body_acceleration",
    weighting: WkParameters = WK,
) -> Array:
    """A vehicle output weighted by Wk, exactly: vehicle and filter as one system.

    The closed loop of ``model`` under ``u = -K x`` feeds ``output`` into
    the 8-state Wk realisation; the cascade is simulated with
    :func:`core.numerics.foh.foh_trajectories` (first-order hold on the road
    ``w``), so the continuous output is weighted without any interpolation.

    Parameters
    ----------
    model : StateSpaceModel
    K : array_like, shape (1, n)
        State-feedback gain (zeros for the passive suspension).
    w : ndarray, shape (T, m)
        Road under each axle [m].
    dt : float
        Sample interval [s].
    output : str
        The model output to weight (default the body acceleration).

    Returns
    -------
    ndarray, shape (T,)
        The weighted output ``a_w``.
    """
    cl = closed_loop(model, K)
    i = model.output_index(output)
    loop = (cl.A[None], cl.B[None], cl.C[None], cl.D[None])
    A, B, C, D = wk_cascade(*loop, [i], weighting=weighting)
    Y = foh_trajectories(A, B, C, D, np.asarray(w, dtype=float), dt)
    out: Array = Y[0, 0]
    return out


def weighted_rms(a_w: npt.ArrayLike, dt: float) -> float:
    """RMS over the record (trapezoidal rule, as :func:`core.numerics.statistics.rms`).

    Apply it to ``a_w`` from :func:`weight_wk` for the ISO 2631-1 value;
    on an unweighted signal it is the plain RMS (as ``rms_m_s2`` reports).
    """
    x = _check_signal(a_w, dt, "a_w").reshape(-1)
    duration = dt * (x.size - 1)
    return float(np.sqrt(np.trapezoid(x**2, dx=dt) / duration))


def vdv(a_w: npt.ArrayLike, dt: float) -> float:
    """Vibration dose value ``(int a_w^4 dt)^(1/4)`` [m/s^1.75], trapezoidal rule."""
    x = _check_signal(a_w, dt, "a_w").reshape(-1)
    return float(np.trapezoid(np.square(np.square(x)), dx=dt) ** 0.25)  # as the kernel's


def running_rms(a_w: npt.ArrayLike, dt: float, *, window_s: float = MTVV_WINDOW_S) -> Array:
    """Linear running RMS ``sqrt(1/tau int_(t-tau)^t a_w^2)`` for every full window.

    Returns the values at ``t = tau, tau + dt, ...`` (the window rounded to
    a whole number of samples).

    Raises
    ------
    ScenarioError
        ``window_s`` not > 0, or the record is shorter than one window.
    """
    x = _check_signal(a_w, dt, "a_w").reshape(-1)
    if not (math.isfinite(window_s) and window_s > 0):
        raise ScenarioError(f"window_s must be finite and > 0 s, got {window_s}")
    m = round(window_s / dt)
    if m < 1 or m > x.size - 1:
        raise ScenarioError(
            f"window_s = {window_s} s needs a record of at least {window_s} s; "
            f"this one lasts {dt * (x.size - 1):.6g} s"
        )
    sq = x**2
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (sq[1:] + sq[:-1]) * dt)])
    out: Array = np.sqrt(np.maximum(cum[m:] - cum[:-m], 0.0) / (m * dt))
    return out


def mtvv(a_w: npt.ArrayLike, dt: float, *, window_s: float = MTVV_WINDOW_S) -> float:
    """Maximum transient vibration value: the largest 1 s running RMS [m/s^2]."""
    return float(np.max(running_rms(a_w, dt, window_s=window_s)))


def crest_factor(a_w: npt.ArrayLike, dt: float) -> float | None:
    """``max |a_w| / a_w,rms``; ``None`` for a signal that is zero throughout."""
    x = _check_signal(a_w, dt, "a_w").reshape(-1)
    r = weighted_rms(x, dt)
    return float(np.max(np.abs(x)) / r) if r > 0 else None


@dataclass(frozen=True)
class ComfortBand:
    """One of the ISO 2631-1 (Annex C) comfort reactions, ``low <= a_w <= high`` [m/s^2]."""

    label: str
    low_m_s2: float
    high_m_s2: float | None

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the band (the open ends are strict)."""
        if self.low_m_s2 == 0.0:
            return self.high_m_s2 is not None and value < self.high_m_s2
        if self.high_m_s2 is None:
            return value > self.low_m_s2
        return self.low_m_s2 <= value <= self.high_m_s2

    def to_json(self) -> dict[str, str | float | None]:
        """Plain dict."""
        return {"label": self.label, "low_m_s2": self.low_m_s2, "high_m_s2": self.high_m_s2}


#: ISO 2631-1:1997 Annex C.2.3; the bands overlap by design.
COMFORT_BANDS: tuple[ComfortBand, ...] = (
    ComfortBand("not uncomfortable", 0.0, 0.315),
    ComfortBand("a little uncomfortable", 0.315, 0.63),
    ComfortBand("fairly uncomfortable", 0.5, 1.0),
    ComfortBand("uncomfortable", 0.8, 1.6),
    ComfortBand("very uncomfortable", 1.25, 2.5),
    ComfortBand("extremely uncomfortable", 2.0, None),
)


def comfort_bands(a_w_rms: float) -> tuple[ComfortBand, ...]:
    """Every ISO 2631-1 comfort band that contains ``a_w_rms`` (one or two).

    Examples
    --------
    >>> [b.label for b in comfort_bands(0.55)]
    ['a little uncomfortable', 'fairly uncomfortable']
    """
    if not (math.isfinite(a_w_rms) and a_w_rms >= 0):
        raise ScenarioError(f"a_w_rms must be finite and >= 0 m/s^2, got {a_w_rms}")
    return tuple(b for b in COMFORT_BANDS if b.contains(a_w_rms))


def _max_accurate_hz(dt: float, interpolation: Interpolation, tol: float = 0.01) -> float:
    """Highest frequency below Nyquist where the gain error of the sampling is < ``tol``."""
    f = np.linspace(0.0, 0.5 / dt, 20001)[1:]
    x = f * dt
    g = np.sinc(x) ** 2
    if interpolation == "bandlimited":
        g = g * (7.0 / 6.0 - np.cos(2 * np.pi * x) / 6.0)
    bad = np.flatnonzero(np.abs(g - 1.0) > tol)
    return float(f[bad[0] - 1]) if bad.size and bad[0] > 0 else float(f[-1])


@dataclass(frozen=True)
class ComfortReport:
    """ISO 2631-1 comfort metrics of one acceleration signal.

    Attributes
    ----------
    weighted_rms_m_s2 : float
        ``a_w``, the RMS of the Wk-weighted signal.
    rms_m_s2 : float
        The plain RMS of the unweighted signal (not an ISO 2631 value).
    vdv_m_s1_75 : float
        ``(int a_w^4 dt)^(1/4)``.
    mtvv_m_s2 : float or None
        Largest 1 s running RMS; ``None`` for a record shorter than 1 s.
    crest_factor : float or None
        ``max |a_w| / a_w``; ``None`` for a zero signal.
    peak_weighted_m_s2 : float
    duration_s : float
    bands : tuple of ComfortBand
        Every comfort band containing ``a_w`` (the bands overlap).
    basic_method_adequate : bool
        Crest factor <= 9, MTVV / a_w <= 1.5 and VDV / (a_w T^1/4) <= 1.75
        (ISO 2631-1 6.3.3); otherwise report MTVV and VDV too.
    accurate_to_hz : float or None
        Highest frequency at which the sampling of the weighting is accurate
        to 1 % (``dt`` and the interpolation); Wk matters up to 80 Hz.
        ``None`` when the weighted signal was given (exact weighting).
    notes : list of str
    """

    weighted_rms_m_s2: float
    rms_m_s2: float
    vdv_m_s1_75: float
    mtvv_m_s2: float | None
    crest_factor: float | None
    peak_weighted_m_s2: float
    duration_s: float
    bands: tuple[ComfortBand, ...]
    basic_method_adequate: bool
    accurate_to_hz: float | None
    notes: list[str] = field(default_factory=list)

    def to_json(self, signal: str = "body_accel") -> dict[str, object]:
        """Plain dict; the metrics under the keys of :mod:`core.simulation.metric_registry` for
        ``signal``."""
        return {
            f"{signal}_wk_rms_m_s2": self.weighted_rms_m_s2,
            f"{signal}_rms_m_s2": self.rms_m_s2,
            f"{signal}_wk_vdv_m_s1_75": self.vdv_m_s1_75,
            f"{signal}_wk_mtvv_m_s2": self.mtvv_m_s2,
            f"{signal}_wk_crest_ratio": self.crest_factor,
            f"{signal}_wk_peak_m_s2": self.peak_weighted_m_s2,
            "duration_s": self.duration_s,
            "bands": [b.to_json() for b in self.bands],
            "band_labels": [b.label for b in self.bands],
            "basic_method_adequate": self.basic_method_adequate,
            "accurate_to_hz": self.accurate_to_hz,
            "notes": list(self.notes),
        }


def comfort_metrics(
    a: npt.ArrayLike,
    dt: float,
    *,
    a_w: npt.ArrayLike | None = None,
    interpolation: Interpolation = "bandlimited",
    window_s: float = MTVV_WINDOW_S,
    weighting: WkParameters = WK,
) -> ComfortReport:
    """ISO 2631-1 comfort metrics of an acceleration signal.

    Parameters
    ----------
    a : array_like, shape (T,)
        Unweighted acceleration [m/s^2] on the grid ``t_k = k dt``.
    dt : float
        Sample interval [s].
    a_w : array_like, shape (T,), optional
        The weighted signal, when it was computed otherwise (for example
        exactly by :func:`wk_weighted_output`); by default ``a`` is weighted
        by :func:`weight_wk`.
    interpolation : {"bandlimited", "linear"}
        See :func:`weight_wk` (unused when ``a_w`` is given).
    window_s : float
        Integration time of the running RMS (MTVV), 1 s in the standard.
    weighting : WkParameters
        Defaults to ISO 2631-1 Wk.

    Returns
    -------
    ComfortReport

    Raises
    ------
    ScenarioError
        Bad signal, ``dt`` or window, or ``a_w`` of another length than ``a``.
    """
    if np.ndim(a) != 1:
        raise ScenarioError("a: comfort_metrics takes one signal of shape (T,)")
    x = _check_signal(a, dt)
    if a_w is None:
        aw = weight_wk(x, dt, interpolation=interpolation, weighting=weighting)
        acc: float | None = _max_accurate_hz(dt, interpolation)
    else:
        aw = _check_signal(a_w, dt, "a_w")
        if aw.shape != x.shape:
            raise ScenarioError(f"a_w has shape {aw.shape} but a has {x.shape}")
        acc = None
    duration = dt * (x.size - 1)
    a_rms = weighted_rms(aw, dt)
    v = vdv(aw, dt)
    notes: list[str] = []
    m: float | None
    if duration >= window_s:
        m = mtvv(aw, dt, window_s=window_s)
    else:
        m = None
        notes.append(f"MTVV needs a record of at least {window_s} s (this one: {duration:.3g} s)")
    cf = crest_factor(aw, dt)
    ok = True
    if a_rms > 0:
        ok = (cf is None or cf <= CREST_FACTOR_LIMIT) and (
            v / (a_rms * duration**0.25) <= VDV_RATIO_LIMIT
        )
        if m is not None:
            ok = ok and m / a_rms <= MTVV_RATIO_LIMIT
    if not ok:
        notes.append(
            "crest factor > 9, MTVV / a_w > 1.5 or VDV / (a_w T^1/4) > 1.75: the weighted "
            "RMS may underestimate the shocks (ISO 2631-1 6.3.3); read MTVV and VDV"
        )
    if acc is not None and acc < 80.0:
        notes.append(
            f"with dt = {dt:g} s the weighting is accurate to 1 % only up to {acc:.3g} Hz "
            "(Wk extends to 80 Hz): use a finer grid or wk_weighted_output"
        )
    return ComfortReport(
        weighted_rms_m_s2=a_rms,
        rms_m_s2=weighted_rms(x, dt),
        vdv_m_s1_75=v,
        mtvv_m_s2=m,
        crest_factor=cf,
        peak_weighted_m_s2=float(np.max(np.abs(aw))),
        duration_s=duration,
        bands=comfort_bands(a_rms),
        basic_method_adequate=bool(ok),
        accurate_to_hz=acc,
        notes=notes,
    )
