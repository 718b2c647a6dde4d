"""Stability margins at the plant input, and Bode/Nyquist data of the loop.

The loop is broken at the actuator force: a force ``u_in`` injected into
the plant comes back through the sensors and the controller as
``u_out = -L u_in``, the return ratio ``L = -K(s) P_u(s)`` with ``P_u`` the
plant from the force to the measurements and ``K(s)`` the controller
``y -> u``. For state feedback ``L(s) = K (sI - A)^-1 B_u``; for a discrete
controller ``L(z) = -K(z) P_d(z)`` with ``P_d`` the zero-order-hold plant,
the computation delay ``z^-d`` and the sample's view of the force held
before it (:mod:`core.output_feedback.discrete`), evaluated on ``z = e^(j w dt)`` up to the
Nyquist frequency.

Margins (negative feedback on ``L``, as ``control.stability_margins``):

* gain margin: ``1 / |L|`` at the phase crossovers (``L`` real and
  negative); the smallest factor above 1 (upward) and the largest below 1
  (downward: a loop can also go unstable when its gain falls), with their
  frequencies;
* phase margin: ``180 deg + angle L`` at each gain crossover ``|L| = 1``,
  the smallest in magnitude;
* delay margin: ``min PM_i / w_i`` over the crossovers with ``PM_i > 0``
  [s]: the extra delay that first makes the loop unstable. For a discrete
  loop also the exact number of whole samples it tolerates, found by
  closing ``L z^-k`` (the phase figure cannot see the Nyquist frequency,
  where one more sample flips the sign of ``L(-1)``).

LQR has guaranteed margins at the plant input (phase margin >= 60 deg,
gain margin [1/2, inf): Kalman's return-difference inequality
``|1 + L(jw)| >= 1``). LQG has none (Doyle, 1978, "Guaranteed margins for
LQG regulators"): its margins are computed and shown, never assumed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import optimize

from core.models.model import StateSpaceModel
from core.numerics.stability import is_stable
from core.output_feedback.discrete import DiscreteController, zoh
from core.output_feedback.lqg import OutputFeedback

__all__ = [
    "LoopMargins",
    "LoopTransfer",
    "continuous_loop",
    "delayed",
    "discrete_loop_transfer",
    "discrete_state_feedback_loop",
    "loop_margins",
    "state_feedback_loop",
    "whole_sample_delay_margin",
]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class LoopTransfer:
    """A loop transfer ``L`` as a state space (SISO), continuous or discrete.

    Attributes
    ----------
    A, B, C, D : ndarray
    dt : float or None
        Sample period for a discrete loop; ``None`` for continuous.
    label : str
    """

    A: Array
    B: Array
    C: Array
    D: Array
    dt: float | None
    label: str

    def __call__(self, w: npt.ArrayLike) -> npt.NDArray[np.complex128]:
        """``L`` at angular frequencies ``w`` [rad/s] (``s = jw`` or ``z = e^(jw dt)``)."""
        wa = np.atleast_1d(np.asarray(w, dtype=float))
        s = np.exp(1j * wa * self.dt) if self.dt is not None else 1j * wa
        n = self.A.shape[0]
        out = np.empty(wa.size, dtype=complex)
        if n == 0:
            out[:] = self.D[0, 0]
            return out
        # one Hessenberg-free solve per frequency; n is small (<= ~60)
        eye = np.eye(n)
        for i, si in enumerate(s):
            x = np.linalg.solve(si * eye - self.A, self.B[:, 0])
            out[i] = self.C[0] @ x + self.D[0, 0]
        return out

    @property
    def open_loop_unstable_poles(self) -> int:
        """Poles of ``L`` outside the stability region (Nyquist's P)."""
        if self.A.shape[0] == 0:
            return 0
        p = np.linalg.eigvals(self.A)
        if self.dt is not None:
            return int(np.sum(np.abs(p) >= 1.0))
        return int(np.sum(p.real >= 0.0))

    @property
    def closed_loop_stable(self) -> bool:
        """The loop closed with ``u_in = -u_out`` (negative feedback) is stable."""
        d = float(self.D[0, 0])
        Acl = self.A - self.B @ self.C / (1.0 + d) if self.A.shape[0] else self.A
        if Acl.shape[0] == 0:
            return True
        p = np.linalg.eigvals(Acl)
        if self.dt is not None:
            return bool(np.all(np.abs(p) < 1.0))
        return bool(is_stable(p))

    def to_control(self) -> object:
        """The loop as a ``control.StateSpace`` (for cross-checks)."""
        import control

        if self.dt is None:
            return control.ss(self.A, self.B, self.C, self.D)
        return control.ss(self.A, self.B, self.C, self.D, self.dt)


def _series_neg(
    plant: tuple[Array, Array, Array, Array], ctrl: tuple[Array, Array, Array, Array]
) -> tuple[Array, Array, Array, Array]:
    """``-K P``: plant ``(Ap, Bp, Cp, Dp)`` then controller ``(Ac, Bc, Cc, Dc)``."""
    Ap, Bp, Cp, Dp = plant
    Ac, Bc, Cc, Dc = ctrl
    n, nc = Ap.shape[0], Ac.shape[0]
    A = np.zeros((n + nc, n + nc))
    A[:n, :n] = Ap
    A[n:, :n] = Bc @ Cp
    A[n:, n:] = Ac
    B = np.vstack([Bp, Bc @ Dp])
    C = -np.hstack([Dc @ Cp, Cc])
    D = -(Dc @ Dp)
    return A, B, C, D


def state_feedback_loop(model: StateSpaceModel, K: npt.ArrayLike) -> LoopTransfer:
    """``L(s) = K (sI - A)^-1 B_u`` of ``u = -K x``."""
    Ka = np.atleast_2d(np.asarray(K, dtype=float))
    return LoopTransfer(model.A, model.B_u, Ka, np.zeros((1, 1)), None, "state feedback")


def discrete_state_feedback_loop(
    model: StateSpaceModel, K: npt.ArrayLike, dt: float, delay_samples: int = 0
) -> LoopTransfer:
    """``L(z) = K (zI - Phi)^-1 Gamma z^-d``: sampled state feedback with a delay."""
    Ka = np.atleast_2d(np.asarray(K, dtype=float))
    n, d = model.n_states, delay_samples
    Phi, Gam = zoh(model.A, model.B_u, dt)
    A = np.zeros((n + d, n + d))
    B = np.zeros((n + d, 1))
    A[:n, :n] = Phi
    if d == 0:
        B[:n] = Gam
    else:
        A[:n, n : n + 1] = Gam  # the oldest pending force is held now
        for j in range(d - 1):
            A[n + j, n + j + 1] = 1.0
        B[n + d - 1, 0] = 1.0
    C = np.hstack([Ka, np.zeros((1, d))])
    return LoopTransfer(A, B, C, np.zeros((1, 1)), dt, "discrete state feedback")


def continuous_loop(model: StateSpaceModel, ctrl: OutputFeedback) -> LoopTransfer:
    """``L(s) = -K(s) P_u(s)`` of a continuous output-feedback controller."""
    meas = ctrl.measurement
    A, B, C, D = _series_neg(
        (model.A, model.B_u, meas.C, meas.D_u), (ctrl.Ac, ctrl.Bc, ctrl.Cc, ctrl.Dc)
    )
    return LoopTransfer(A, B, C, D, None, ctrl.kind)


def discrete_loop_transfer(model: StateSpaceModel, ctrl: DiscreteController) -> LoopTransfer:
    """``L(z) = -K(z) P_d(z)``: ZOH plant, ``d``-sample delay, the sample's view of the force.

    The plant state is ``[x; q_0..q_d]``, ``q_j = u[k-1-d+j]``; the force
    held over ``[t_k, t_k+1)`` is ``u[k]`` (``d = 0``) or ``q_1``; the
    sample sees ``D_u q_0``.
    """
    meas = ctrl.estimator.measurement
    n, d = model.n_states, ctrl.delay_samples
    Phi, Gam = zoh(model.A, model.B_u, ctrl.dt)
    nq = d + 1
    N = n + nq
    Ap = np.zeros((N, N))
    Bp = np.zeros((N, 1))
    Ap[:n, :n] = Phi
    if d == 0:
        Bp[:n] = Gam
    else:
        Ap[:n, n + 1 : n + 2] = Gam
    for j in range(nq - 1):
        Ap[n + j, n + j + 1] = 1.0
    Bp[n + nq - 1, 0] = 1.0
    Cp = np.hstack([meas.C, meas.D_u, np.zeros((meas.n_sensors, d))])
    Dp = np.zeros((meas.n_sensors, 1))
    A, B, C, D = _series_neg((Ap, Bp, Cp, Dp), (ctrl.Ac, ctrl.Bc, ctrl.Cc, ctrl.Dc))
    return LoopTransfer(A, B, C, D, ctrl.dt, f"discrete {ctrl.method}")


@dataclass(frozen=True)
class LoopMargins:
    """Margins and frequency data of a loop at the plant input.

    Attributes
    ----------
    gain_margin : float
        Smallest upward factor that destabilises (``inf`` if none).
    gain_margin_db : float
    gain_margin_rad_s : float or None
    lower_gain_margin : float
        Largest factor below 1 that destabilises (``0`` if none).
    lower_gain_margin_rad_s : float or None
    phase_margin_deg : float
        Smallest in magnitude over the gain crossovers (``inf`` if none).
    crossover_rad_s : float or None
        The gain crossover of that phase margin.
    delay_margin_s : float
        ``inf`` if no crossover.
    delay_margin_samples : int or None
        Discrete loops only: the extra whole samples of delay the loop
        tolerates, exact (:func:`whole_sample_delay_margin`); ``delay_margin_s``
        is the phase-based figure, blind to the Nyquist frequency.
    open_loop_unstable_poles : int
    closed_loop_stable : bool
    dt : float or None
    bode : dict
        ``{"frequency_hz", "magnitude_db", "phase_deg", "re", "im"}``:
        JSON-able lists (phase unwrapped).
    """

    gain_margin: float
    gain_margin_db: float
    gain_margin_rad_s: float | None
    lower_gain_margin: float
    lower_gain_margin_rad_s: float | None
    phase_margin_deg: float
    crossover_rad_s: float | None
    delay_margin_s: float
    delay_margin_samples: int | None
    open_loop_unstable_poles: int
    closed_loop_stable: bool
    dt: float | None
    bode: dict[str, list[float]]

    def to_json(self) -> dict[str, object]:
        """Plain dict; infinities as ``None`` (JSON has none)."""

        def fin(x: float | None) -> float | None:
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "gain_margin": fin(self.gain_margin),
            "gain_margin_db": fin(self.gain_margin_db),
            "gain_margin_rad_s": fin(self.gain_margin_rad_s),
            "lower_gain_margin": fin(self.lower_gain_margin),
            "lower_gain_margin_rad_s": fin(self.lower_gain_margin_rad_s),
            "phase_margin_deg": fin(self.phase_margin_deg),
            "crossover_rad_s": fin(self.crossover_rad_s),
            "delay_margin_s": fin(self.delay_margin_s),
            "delay_margin_samples": self.delay_margin_samples,
            "open_loop_unstable_poles": self.open_loop_unstable_poles,
            "closed_loop_stable": self.closed_loop_stable,
            "dt": self.dt,
            "bode": self.bode,
        }


def delayed(L: LoopTransfer, k: int) -> LoopTransfer:
    """``L z^-k``: the discrete loop with ``k`` more samples of delay at its input."""
    if L.dt is None:
        raise ValueError("delayed() needs a discrete loop")
    n = L.A.shape[0]
    A = np.zeros((n + k, n + k))
    B = np.zeros((n + k, 1))
    A[:n, :n] = L.A
    if k == 0:
        return L
    A[:n, n : n + 1] = L.B  # the oldest delayed sample enters the loop
    for j in range(k - 1):
        A[n + j, n + j + 1] = 1.0
    B[n + k - 1, 0] = 1.0
    C = np.hstack([L.C, L.D @ np.eye(1, k, 0)])
    return LoopTransfer(A, B, C, np.zeros((1, 1)), L.dt, f"{L.label} z^-{k}")


def whole_sample_delay_margin(L: LoopTransfer, k_max: int = 64) -> int | None:
    """Extra whole samples of delay the discrete loop tolerates (exact, by its poles).

    ``None`` when the loop is unstable already; ``k_max`` when it tolerates that many.
    Unlike a phase-based delay margin it also sees the Nyquist frequency, where one
    more sample flips the sign of a real ``L(-1)``.
    """
    if not L.closed_loop_stable:
        return None
    for k in range(1, k_max + 1):
        if not delayed(L, k).closed_loop_stable:
            return k - 1
    return k_max


def _roots(f: Callable[[float], float], grid: Array, vals: Array) -> list[float]:
    """Sign changes of ``vals`` on ``grid`` refined by Brent's method on ``f``."""
    out: list[float] = []
    for i in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0):
        out.append(float(optimize.brentq(f, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-13)))
    out += [float(grid[i]) for i in np.flatnonzero(vals == 0)]
    return sorted(out)


def loop_margins(
    L: LoopTransfer,
    *,
    w_min: float = 1e-5,
    w_max: float | None = None,
    n_points: int = 4000,
    n_bode: int = 400,
) -> LoopMargins:
    """Gain, phase and delay margins of ``L``, and its Bode/Nyquist data.

    Crossings are found on a log grid of ``n_points`` frequencies in
    ``[w_min, w_max]`` (default ``w_max`` 1e4 rad/s, or just below the
    Nyquist frequency ``pi / dt``) and refined to machine precision; ``w = 0``
    (and ``pi / dt``), where ``L`` is real, count as phase crossovers when
    ``L`` is negative there.

    Examples
    --------
    >>> import numpy as np
    >>> L = LoopTransfer(np.array([[-1.0]]), np.array([[1.0]]), np.array([[2.0]]),
    ...                  np.zeros((1, 1)), None, "2/(s+1)")
    >>> round(loop_margins(L).phase_margin_deg, 6)  # |L| = 1 at w = sqrt(3)
    120.0
    """
    if w_max is None:
        w_max = (math.pi / L.dt) * (1 - 1e-9) if L.dt is not None else 1e4
    grid = np.logspace(math.log10(w_min), math.log10(w_max), n_points)
    H = L(grid)
    logmag = np.log(np.abs(H))

    def f_mag(w: float) -> float:
        return float(np.log(np.abs(L(w)[0])))

    def f_im(w: float) -> float:
        return float(L(w)[0].imag)

    wgc = _roots(f_mag, grid, logmag)
    wpc = [w for w in _roots(f_im, grid, H.imag) if L(w)[0].real < 0]
    # L is real at w = 0 (and at the Nyquist frequency of a discrete loop): a
    # negative value there is a phase crossover too
    ends = [0.0] + ([math.pi / L.dt] if L.dt is not None else [])
    for w in ends:
        try:
            v = L(w)[0]
        except np.linalg.LinAlgError:
            continue
        if np.isfinite(v) and v.real < 0:
            wpc.append(w)
    gm_up, gm_up_w, gm_lo, gm_lo_w = math.inf, None, 0.0, None
    for w in wpc:
        g = 1.0 / abs(L(w)[0])
        if g > 1.0 and g < gm_up:
            gm_up, gm_up_w = g, w
        if g < 1.0 and g > gm_lo:
            gm_lo, gm_lo_w = g, w
    pm, pm_w, dm = math.inf, None, math.inf
    for w in wgc:
        ang = math.degrees(float(np.angle(L(w)[0])))
        p = ((ang + 180.0 + 180.0) % 360.0) - 180.0  # 180 + angle, in (-180, 180]
        if abs(p) < abs(pm):
            pm, pm_w = p, w
        if p > 0:
            dm = min(dm, math.radians(p) / w)
    wb = np.logspace(math.log10(w_min), math.log10(w_max), n_bode)
    Hb = L(wb)
    bode = {
        "frequency_hz": (wb / (2 * math.pi)).tolist(),
        "magnitude_db": (20 * np.log10(np.abs(Hb))).tolist(),
        "phase_deg": np.degrees(np.unwrap(np.angle(Hb))).tolist(),
        "re": Hb.real.tolist(),
        "im": Hb.imag.tolist(),
    }
    return LoopMargins(
        gain_margin=gm_up,
        gain_margin_db=20 * math.log10(gm_up) if math.isfinite(gm_up) else math.inf,
        gain_margin_rad_s=gm_up_w,
        lower_gain_margin=gm_lo,
        lower_gain_margin_rad_s=gm_lo_w,
        phase_margin_deg=pm,
        crossover_rad_s=pm_w,
        delay_margin_s=dm,
        delay_margin_samples=whole_sample_delay_margin(L) if L.dt is not None else None,
        open_loop_unstable_poles=L.open_loop_unstable_poles,
        closed_loop_stable=L.closed_loop_stable,
        dt=L.dt,
        bode=bode,
    )
