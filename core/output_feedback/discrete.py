"""Discrete-time controllers and the sampled-data loop they run in.

Timing (one convention everywhere, also in the exported C code): the ECU
samples the sensors at ``t_k = k dt`` (default 200 Hz), computes ``u[k]``
and writes it to the actuator ``d`` samples later (computation delay,
default ``d = 1``); the force is held constant over each sample period
(zero-order hold). The sample ``y[k]`` sees the force held *just before*
``t_k`` (the one written at ``t_{k-1}``): it was taken before the new value
was written. A controller is

    u[k] = Cc xi[k] + Dc y[k],   xi[k+1] = Ac xi[k] + Bc y[k]
                                            + Bu (u_applied[k] - u[k]),

where ``u_applied`` is the value actually written (after saturation);
``Bu`` feeds it back so that a saturated force does not wind the estimator
up (``Bu = 0`` where the method has no model of the force).

Methods:

* ``"dlqr"``: designed in discrete time. LQR on the zero-order-hold plant
  with the continuous cost integrated exactly over each period (Van Loan:
  ``Q_d``, ``R_d`` and the cross term ``N_d``, ``control.dlqr``), and the
  discrete Kalman filter of :func:`core.output_feedback.estimation.discrete_kalman`
  (``control.dlqe``). The delay is compensated by prediction: the filter's
  estimate is propagated ``d`` samples ahead through the model with the
  forces already on their way, ``u[k] = -K_d z^[k+d|k]`` (the optimal law
  for an input delay). The controller state is the predicted estimate and
  the last ``d + 1`` forces.
* ``"tustin"`` and ``"zoh"``: the continuous LQG controller of
  :func:`core.output_feedback.lqg.design_lqg` discretised by ``control.sample_system``
  (bilinear, or zero-order-hold equivalent); the delay is not compensated.

Simulation (:func:`sampled_data_response`) is the real sampled-data loop: the
continuous plant on the fine simulation grid (exact: the road by
:func:`core.numerics.foh.foh_trajectories`, the held force by the matrix
exponential of each grid step), the controller at its sample rate, each
force held over its period and applied ``d`` samples late. The sensor
noise is a white sequence at the controller rate, ``N(0, V / dt)`` per
sample (``numpy.random.default_rng(seed)``, ``standard_normal((K, p))``),
the sensors behind an anti-alias filter at the Nyquist frequency.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Literal

import control
import numpy as np
import numpy.typing as npt
from scipy import linalg

from core.base.errors import DesignError, ScenarioError, SimulationError
from core.models.loop import StateFeedback
from core.models.model import StateSpaceModel
from core.models.params import StepRoad, TimeGrid
from core.models.process_noise import RoadNoise
from core.models.roads import Road, road_profile
from core.models.sensors import Measurement, SensorSpec
from core.numerics.foh import foh_trajectories
from core.numerics.van_loan import sampled_gramian
from core.output_feedback.estimation import EstimatorModel, KalmanFilter, discrete_kalman
from core.output_feedback.loop_metrics import scenario_metrics
from core.output_feedback.lqg import OutputFeedback, design_lqg
from core.output_feedback.noisy_response import road_slope

__all__ = [
    "DEFAULT_DELAY_SAMPLES",
    "DEFAULT_SAMPLE_RATE_HZ",
    "DiscreteController",
    "DiscreteMethod",
    "SampledLaw",
    "SampledResponse",
    "design_discrete",
    "discrete_cost",
    "discrete_loop",
    "sampled_data_response",
    "sampled_steady_state",
    "zoh",
]

Array = npt.NDArray[np.float64]
DiscreteMethod = Literal["dlqr", "tustin", "zoh"]

#: Default ECU rate [Hz].
DEFAULT_SAMPLE_RATE_HZ = 200.0
#: Default computation delay [samples].
DEFAULT_DELAY_SAMPLES = 1
#: Largest delay accepted [samples].
MAX_DELAY_SAMPLES = 20


@dataclass(frozen=True, eq=False)
class SampledLaw:
    """The matrices and timing of a discrete controller (what an ECU runs).

    ``u[k] = Cc xi + Dc y[k]``, ``xi' = Ac xi + Bc y[k] + Bu (u_applied - u[k])``,
    ``u[k]`` applied at ``t_{k+d}``.
    """

    Ac: Array
    Bc: Array
    Cc: Array
    Dc: Array
    Bu: Array
    dt: float
    delay_samples: int

    @property
    def n_states(self) -> int:
        """Number of controller states."""
        return int(self.Ac.shape[0])

    def run(self, Y: npt.ArrayLike, *, max_force_n: float | None = None) -> Array:
        """Run the controller on a measurement sequence ``Y`` (K, p) from rest.

        With ``max_force_n`` the force is saturated and ``Bu`` feeds the
        applied value back. The sums run left to right in plain floats, in
        the order of the exported C code (:mod:`core.exports.c`), so that the
        two agree to rounding. Returns the applied forces ``u[k]`` (K,),
        before the delay.
        """
        Ya = np.atleast_2d(np.asarray(Y, dtype=float))
        nc = self.n_states
        Ac, Bc = self.Ac.tolist(), self.Bc.tolist()
        cc, dc, bu = self.Cc[0].tolist(), self.Dc[0].tolist(), self.Bu[:, 0].tolist()
        xi = [0.0] * nc
        out = np.empty(Ya.shape[0])
        for k, row in enumerate(Ya.tolist()):
            u = 0.0
            for i in range(nc):
                u += cc[i] * xi[i]
            uy = 0.0
            for j, yj in enumerate(row):
                uy += dc[j] * yj
            u += uy
            ua = u if max_force_n is None else min(max(u, -max_force_n), max_force_n)
            xn = []
            for i in range(nc):
                acc = 0.0
                for j in range(nc):
                    acc += Ac[i][j] * xi[j]
                acc_y = 0.0
                for j, yj in enumerate(row):
                    acc_y += Bc[i][j] * yj
                xn.append(acc + acc_y + bu[i] * (ua - u))
            xi = xn
            out[k] = ua
        return out


@dataclass(frozen=True, eq=False)
class DiscreteController:
    """A discrete controller ``y[k] -> u[k]`` with its timing.

    Attributes
    ----------
    method : {"dlqr", "tustin", "zoh"}
    dt : float
        Sample period [s].
    delay_samples : int
        ``u[k]`` is applied at ``t_{k+d}``.
    Ac, Bc, Cc, Dc, Bu : ndarray
        Shapes (nc, nc), (nc, p), (1, nc), (1, p), (nc, 1).
    K : ndarray, shape (1, n)
        The gain on the plant state: ``K_d`` (dlqr) or the continuous ``K``.
    estimator : EstimatorModel
    kalman : KalmanFilter or None
        The discrete filter (dlqr only).
    closed_loop_poles : ndarray of complex
        Of the loop at the sample instants (plant by ZOH, delay included),
        largest modulus first.
    state_names : tuple of str
    notes : list of str
    """

    method: DiscreteMethod
    dt: float
    delay_samples: int
    Ac: Array
    Bc: Array
    Cc: Array
    Dc: Array
    Bu: Array
    K: Array
    estimator: EstimatorModel
    kalman: KalmanFilter | None
    closed_loop_poles: npt.NDArray[np.complex128]
    state_names: tuple[str, ...]
    notes: list[str] = field(default_factory=list)

    @property
    def sample_rate_hz(self) -> float:
        """``1 / dt`` [Hz]."""
        return 1.0 / self.dt

    @property
    def n_states(self) -> int:
        """Number of controller states."""
        return int(self.Ac.shape[0])

    @property
    def stable(self) -> bool:
        """The sampled loop is stable (every pole inside the unit circle)."""
        return bool(np.all(np.abs(self.closed_loop_poles) < 1.0))

    @property
    def law(self) -> SampledLaw:
        """Its matrices and timing."""
        return SampledLaw(self.Ac, self.Bc, self.Cc, self.Dc, self.Bu, self.dt, self.delay_samples)

    def run(self, Y: npt.ArrayLike, *, max_force_n: float | None = None) -> Array:
        """:meth:`SampledLaw.run` of this controller."""
        return self.law.run(Y, max_force_n=max_force_n)


def discrete_cost(A: Array, B: Array, Q: Array, R: Array, dt: float) -> tuple[Array, Array, Array]:
    """Exact sampled cost of ``int x'Q x + u'R u dt`` with ``u`` held (Van Loan).

    Returns
    -------
    Qd, Rd, Nd : ndarray
        ``sum_k x[k]'Qd x[k] + 2 x[k]'Nd u[k] + u[k]'Rd u[k]``.
    """
    n, m = B.shape
    F = np.zeros((n + m, n + m))
    F[:n, :n] = A
    F[:n, n:] = B
    _, Wd = sampled_gramian(F, linalg.block_diag(Q, R), dt)  # no overflow on stiff A
    return Wd[:n, :n], Wd[n:, n:], Wd[:n, n:]


def zoh(A: Array, B: Array, dt: float) -> tuple[Array, Array]:
    """Zero-order-hold discretisation ``(e^(A dt), int_0^dt e^(A s) ds B)``."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A * dt
    M[:n, n:] = B * dt
    E = linalg.expm(M)
    return E[:n, :n], E[:n, n:]


def _check_timing(sample_rate_hz: float, delay_samples: int) -> float:
    if not (math.isfinite(sample_rate_hz) and 1.0 <= sample_rate_hz <= 100_000.0):
        raise DesignError(f"sample_rate_hz must be in [1, 100000] Hz, got {sample_rate_hz!r}")
    if not (isinstance(delay_samples, int) and 0 <= delay_samples <= MAX_DELAY_SAMPLES):
        raise DesignError(
            f"delay_samples must be a whole number in [0, {MAX_DELAY_SAMPLES}], "
            f"got {delay_samples!r}"
        )
    return 1.0 / sample_rate_hz


def _dlqr_controller(
    est: EstimatorModel, kf: KalmanFilter, Kz: Array, d: int
) -> tuple[Array, Array, Array, Array, Array]:
    """Predictor-based discrete LQG with ``d + 1`` remembered forces."""
    assert kf.Phi is not None and kf.Gamma is not None and kf.M is not None
    Phi, Gam, L, Mg = kf.Phi, kf.Gamma, kf.L, kf.M
    C, D = est.C, est.D
    nz, p = est.n_states, C.shape[0]
    nc = nz + d + 1
    # xi = [z^ (k|k-1); m_0 .. m_d], m_j = u[k-1-d+j]; innovation nu = y - C z^ - D m_0
    A0 = np.zeros((nc, nc))
    By = np.zeros((nc, p))
    Bu = np.zeros((nc, 1))
    nu_x = np.zeros((p, nc))
    nu_x[:, :nz] = -C
    nu_x[:, nz : nz + 1] = -D
    nu_y = np.eye(p)
    if d == 0:
        # u = -Kz (z^ + M nu); z^' = Phi z^ + Gamma u + L nu; m_0' = u
        filt_x = np.zeros((nz, nc))
        filt_x[:, :nz] = np.eye(nz)
        filt_x += Mg @ nu_x
        Cc = -Kz @ filt_x
        Dc = -Kz @ Mg @ nu_y
        A0[:nz, :nz] = Phi
        A0[:nz] += L @ nu_x
        By[:nz] = L
        Bu[:nz] = Gam
        Bu[nz, 0] = 1.0
    else:
        # z1 = Phi z^ + Gamma m_1 + L nu (estimate k+1|k), predicted d - 1 samples further
        z1_x = np.zeros((nz, nc))
        z1_x[:, :nz] = Phi
        z1_x[:, nz + 1 : nz + 2] = Gam
        z1_x += L @ nu_x
        z1_y = L @ nu_y
        P = np.linalg.matrix_power(Phi, d - 1)
        pred_x = P @ z1_x
        pred_y = P @ z1_y
        for j in range(1, d):  # + Phi^(d-1-j) Gamma u[k-d+j], u[k-d+j] = m_(j+1)
            pred_x[:, nz + 1 + j : nz + 2 + j] += np.linalg.matrix_power(Phi, d - 1 - j) @ Gam
        Cc = -Kz @ pred_x
        Dc = -Kz @ pred_y
        A0[:nz] = z1_x
        By[:nz] = z1_y
        for j in range(d):
            A0[nz + j, nz + j + 1] = 1.0
        Bu[nz + d, 0] = 1.0
    Ac = A0 + Bu @ Cc
    Bc = By + Bu @ Dc
    return Ac, Bc, Cc, Dc, Bu


def discrete_loop(
    model: StateSpaceModel, meas: Measurement, ctrl: SampledLaw
) -> tuple[Array, Array, Array]:
    """The loop at the sample instants: plant by ZOH, delay line, controller.

    State ``[x[k]; q_0..q_d; xi[k]]`` with ``q_j = u[k-1-d+j]`` the computed
    forces on their way (``q_1`` is the one held over ``[t_k, t_{k+1})``,
    ``q_0`` the one before, seen by the sample).

    Returns
    -------
    A : ndarray
        The loop matrix.
    Bw : ndarray
        Input matrix of a constant road ``w`` held over the period (the
        road's exact effect on a step road), for steady states.
    rows : ndarray
        ``u[k]`` as a row on the state (computed force) with ``y`` eliminated.
    """
    n, d = model.n_states, ctrl.delay_samples
    nc = ctrl.n_states
    Phi, Gam = zoh(model.A, model.B_u, ctrl.dt)
    _, GamW = zoh(model.A, model.B_w_shifted, ctrl.dt)
    nq = d + 1
    N = n + nq + nc
    # y[k] = C_m x~ + D_u q_0 (+ road terms, in Bw)
    Cy = np.zeros((meas.n_sensors, N))
    Cy[:, :n] = meas.C
    Cy[:, n : n + 1] = meas.D_u
    urow = ctrl.Cc @ np.hstack([np.zeros((nc, n + nq)), np.eye(nc)]) + ctrl.Dc @ Cy
    A = np.zeros((N, N))
    A[:n, :n] = Phi
    held = n + 1 if d >= 1 else None
    if held is None:
        A[:n] += Gam @ urow  # d = 0: the new force is held at once
    else:
        A[:n, held : held + 1] += Gam
    for j in range(nq - 1):
        A[n + j, n + j + 1] = 1.0
    A[n + nq - 1] = urow[0]
    A[n + nq :, n + nq :] = ctrl.Ac
    A[n + nq :] += ctrl.Bc @ Cy
    Bw = np.zeros((N, model.n_roads))
    Bw[:n] = GamW
    y_w = meas.C @ model.B_wd + meas.D_w
    u_w = ctrl.Dc @ y_w
    if held is None:
        Bw[:n] += Gam @ u_w
    Bw[n + nq - 1] = u_w[0]
    Bw[n + nq :] = ctrl.Bc @ y_w
    return A, Bw, urow


def design_discrete(
    model: StateSpaceModel,
    feedback: StateFeedback,
    sensors: Sequence[SensorSpec | str] | Measurement | None = None,
    noise: RoadNoise | None = None,
    *,
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
    delay_samples: int = DEFAULT_DELAY_SAMPLES,
    method: DiscreteMethod = "dlqr",
    continuous: OutputFeedback | None = None,
    force_noise_density: float = 0.0,
) -> DiscreteController:
    """A discrete output-feedback controller at a sample rate with a delay.

    Parameters
    ----------
    model : StateSpaceModel
    feedback : StateFeedback
        ``"dlqr"`` needs its LQR weights ``Q`` and ``R``; the other methods
        use its gain ``K``.
    sensors, noise
        As :func:`core.output_feedback.lqg.design_lqg` (ignored when ``continuous`` is given).
    sample_rate_hz : float
        Default 200 Hz.
    delay_samples : int
        Whole samples between a measurement and its force; default 1.
    method : {"dlqr", "tustin", "zoh"}
    continuous : OutputFeedback, optional
        A continuous LQG to discretise or to take the estimator model from.
    force_noise_density : float
        As :func:`core.output_feedback.lqg.design_lqg` (ignored when ``continuous`` is given).

    Returns
    -------
    DiscreteController

    Raises
    ------
    DesignError
        Bad timing, ``"dlqr"`` without LQR weights, or an unknown method.
    EstimatorError
        The discrete filter does not exist or is not stable.
    """
    dt = _check_timing(sample_rate_hz, delay_samples)
    d = delay_samples
    lqg = continuous or design_lqg(
        model,
        feedback,
        sensors,
        noise,
        force_noise_density=force_noise_density,
    )
    est = lqg.estimator
    notes: list[str] = []
    if method == "dlqr":
        if feedback.Q is None or feedback.R is None:
            raise DesignError(
                "method 'dlqr' needs the LQR weights Q and R of the design; "
                "use 'tustin' or 'zoh' for a gain without weights"
            )
        Phi, Gam = zoh(model.A, model.B_u, dt)
        Qd, Rd, Nd = discrete_cost(model.A, model.B_u, feedback.Q, feedback.R, dt)
        # exactly symmetric: python-control checks symmetry to a tolerance that
        # weights many decades apart can miss (as for the filter's noise)
        Qd, Rd = 0.5 * (Qd + Qd.T), 0.5 * (Rd + Rd.T)
        try:
            Kd, _, _ = control.dlqr(Phi, Gam, Qd, Rd, Nd, method="scipy")
        except Exception as exc:
            raise DesignError(f"the discrete LQR has no stabilising solution: {exc}") from exc
        Kd = np.atleast_2d(np.asarray(Kd, dtype=float))
        kf = discrete_kalman(est, dt)
        Ac, Bc, Cc, Dc, Bu = _dlqr_controller(est, kf, est.gain_on_estimate(Kd), d)
        K = Kd
        names = (*est.state_names, *(f"u[k-{d + 1 - j}]" for j in range(d + 1)))
        notes.append(
            f"discrete LQR on the ZOH plant with the exact sampled cost; delay of {d} "
            "sample(s) compensated by prediction"
        )
    elif method in ("tustin", "zoh"):
        sysc = control.ss(lqg.Ac, lqg.Bc, lqg.Cc, lqg.Dc)
        sysd = control.sample_system(sysc, dt, method=method)
        Ac, Bc = np.asarray(sysd.A, float), np.asarray(sysd.B, float)
        Cc, Dc = np.asarray(sysd.C, float), np.asarray(sysd.D, float)
        Bu = np.zeros((Ac.shape[0], 1))
        kf = None
        K = lqg.K
        names = lqg.state_names
        notes.append(
            f"continuous LQG discretised by control.sample_system(method={method!r}); "
            f"the {d}-sample delay is not compensated"
        )
    else:
        raise DesignError(f"method must be 'dlqr', 'tustin' or 'zoh', got {method!r}")
    ctrl = DiscreteController(
        method=method,
        dt=dt,
        delay_samples=d,
        Ac=Ac,
        Bc=Bc,
        Cc=Cc,
        Dc=Dc,
        Bu=Bu,
        K=K,
        estimator=est,
        kalman=kf,
        closed_loop_poles=np.zeros(0, dtype=complex),
        state_names=tuple(names),
        notes=notes,
    )
    A, _, _ = discrete_loop(model, est.measurement, ctrl.law)
    poles = np.asarray(np.linalg.eigvals(A), dtype=complex)
    poles = poles[np.argsort(-np.abs(poles))]
    if not np.all(np.abs(poles) < 1.0):
        notes.append(f"the sampled loop is NOT stable (|z| = {abs(poles[0]):.6g})")
    return replace(ctrl, closed_loop_poles=poles, notes=notes)


@dataclass
class SampledResponse:
    """The sampled-data loop on the fine grid, and the controller's samples.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Fine grid [s].
    road : ndarray, shape (T, m)
    outputs : dict of str to ndarray
        Every model output on the fine grid (the force is the held value).
    t_samples : ndarray, shape (K,)
        Controller sample instants.
    measurements : ndarray, shape (K, p)
        ``y[k]`` as the controller received them (noise included).
    forces : ndarray, shape (K,)
        ``u[k]`` as computed (applied ``d`` samples later).
    metrics : dict
    noise_seed : int or None
    """

    t: Array
    road: Array
    outputs: dict[str, Array]
    t_samples: Array
    measurements: Array
    forces: Array
    metrics: dict[str, object]
    noise_seed: int | None


def sampled_steady_state(
    model: StateSpaceModel, meas: Measurement, ctrl: SampledLaw, w: Array
) -> Array:
    """Every model output in the steady state of a constant road ``w``.

    Solves plant equilibrium, the sensors and the controller's fixed point
    together (the force applied equals the force computed).
    """
    n, nc = model.n_states, ctrl.n_states
    N = n + nc + 1
    M = np.zeros((N, N))
    rhs = np.zeros(N)
    y_w = (meas.C @ model.B_wd + meas.D_w) @ w
    # 0 = A x~ + B_u u + B_w~ w
    M[:n, :n] = model.A
    M[:n, -1:] = model.B_u
    rhs[:n] = -model.B_w_shifted @ w
    # xi = Ac xi + Bc (C_m x~ + D_u u + y_w)
    M[n : n + nc, :n] = ctrl.Bc @ meas.C
    M[n : n + nc, n : n + nc] = ctrl.Ac - np.eye(nc)
    M[n : n + nc, -1:] = ctrl.Bc @ meas.D_u
    rhs[n : n + nc] = -ctrl.Bc @ y_w
    # u = Cc xi + Dc (C_m x~ + D_u u + y_w)
    M[-1, :n] = (ctrl.Dc @ meas.C)[0]
    M[-1, n : n + nc] = ctrl.Cc[0]
    M[-1, -1] = float((ctrl.Dc @ meas.D_u)[0, 0]) - 1.0
    rhs[-1] = -float((ctrl.Dc @ y_w)[0])
    s = np.linalg.solve(M, rhs)
    out: Array = model.C @ s[:n] + model.D_w_shifted @ w + model.D_u[:, 0] * s[-1]
    return out


def sampled_data_response(
    model: StateSpaceModel,
    ctrl: DiscreteController,
    road: Road,
    grid: TimeGrid,
    *,
    seed: int | None = 0,
    max_force_n: float | None = None,
    max_abs: float = 1e12,
) -> SampledResponse:
    """The sampled-data loop: continuous plant, held and delayed force.

    Parameters
    ----------
    model : StateSpaceModel
    ctrl : DiscreteController
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
        The fine grid; ``ctrl.dt`` must be a whole multiple of ``grid.dt_s``.
    seed : int or None
        Sensor-noise seed; ``None`` for no noise.
    max_force_n : float, optional
        Saturate the force (the estimator sees the applied value).
    max_abs : float
        A plant state larger than this is reported as a divergence.

    Returns
    -------
    SampledResponse

    Raises
    ------
    ScenarioError
        The sample period is not a whole multiple of the grid step.
    SimulationError
        The loop diverged (an unstable sampled loop).
    """
    r = run_sampled_law(
        model,
        ctrl.estimator.measurement,
        ctrl.law,
        road,
        grid,
        seed=seed,
        max_force_n=max_force_n,
        max_abs=max_abs,
    )
    r.metrics["stable"] = ctrl.stable
    return r


def run_sampled_law(
    model: StateSpaceModel,
    meas: Measurement,
    ctrl: SampledLaw,
    road: Road,
    grid: TimeGrid,
    *,
    seed: int | None = 0,
    max_force_n: float | None = None,
    max_abs: float = 1e12,
) -> SampledResponse:
    """:func:`sampled_data_response` on matrices: the sensors ``meas`` and a :class:`SampledLaw`."""
    ratio = ctrl.dt / grid.dt_s
    N = round(ratio)
    if N < 1 or abs(ratio - N) > 1e-9 * max(ratio, 1.0):
        raise ScenarioError(
            f"the sample period {ctrl.dt:g} s must be a whole multiple of dt_s {grid.dt_s:g} s"
        )
    n, m, p = model.n_states, model.n_roads, meas.n_sensors
    T = grid.n_points
    t: Array = np.arange(T, dtype=np.float64) * np.float64(grid.dt_s)
    w = road_profile(road, t, model.axle_positions_m)
    # the road's response with no force: outputs and shifted state on the fine grid
    Cr = np.vstack([model.C, np.eye(n)])
    Dr = np.vstack([model.D_w_shifted, np.zeros((n, m))])
    Yr = foh_trajectories(model.A[None], model.B_w_shifted[None], Cr[None], Dr[None], w, grid.dt_s)[
        0
    ]
    Xr = Yr[model.C.shape[0] :].T  # (T, n)
    ks = np.arange(0, T, N)
    K = ks.size
    wdot = road_slope(w, grid.dt_s)
    y_road = Xr[ks] @ meas.C.T + w[ks] @ (meas.C @ model.B_wd + meas.D_w).T + wdot[ks] @ meas.D_wd.T
    if seed is None:
        v = np.zeros((K, p))
    else:
        rng = np.random.default_rng(seed)
        v = rng.standard_normal((K, p)) * np.sqrt(np.diag(meas.V) / ctrl.dt)[None, :]
    PhiS, GamS = zoh(model.A, model.B_u, ctrl.dt)
    d = ctrl.delay_samples
    xf = np.zeros(n)
    xi = np.zeros(ctrl.n_states)
    u_comp = np.zeros(K)
    u_app = np.zeros(K)  # force held over [t_k, t_k+1)
    Xf = np.empty((K, n))
    Ym = np.empty((K, p))
    cc, dc, bu = ctrl.Cc[0], ctrl.Dc[0], ctrl.Bu[:, 0]
    Cm, Du = meas.C, meas.D_u[:, 0]
    for k in range(K):
        Xf[k] = xf
        held_before = u_app[k - 1] if k >= 1 else 0.0
        y = y_road[k] + Cm @ xf + Du * held_before + v[k]
        Ym[k] = y
        u = float(cc @ xi + dc @ y)
        ua = u if max_force_n is None else min(max(u, -max_force_n), max_force_n)
        xi = ctrl.Ac @ xi + ctrl.Bc @ y + bu * (ua - u)
        u_comp[k] = ua
        u_app[k] = u_comp[k - d] if k >= d else 0.0
        xf = PhiS @ xf + GamS[:, 0] * u_app[k]
        if not float(np.max(np.abs(xf), initial=0.0)) <= max_abs:
            raise SimulationError(
                f"the sampled loop diverged at t = {t[ks[k]]:.3f} s (|x| > {max_abs:g}): "
                "it is unstable"
            )
    # fill the fine grid inside each period: x_f(t_k + i dt) = Phi_i x_f(t_k) + G_i u_app[k]
    Phi1, Gam1 = zoh(model.A, model.B_u, grid.dt_s)
    Phis = np.empty((N, n, n))
    Gams = np.empty((N, n))
    Phis[0], Gams[0] = np.eye(n), 0.0
    for i in range(1, N):
        Phis[i] = Phi1 @ Phis[i - 1]
        Gams[i] = Phi1 @ Gams[i - 1] + Gam1[:, 0]
    Xfine = np.einsum("inm,km->kin", Phis, Xf) + Gams[None] * u_app[:, None, None]
    Xfine = Xfine.reshape(K * N, n)[:T]
    ufine = np.repeat(u_app, N)[:T]
    Y = Yr[: model.C.shape[0]] + model.C @ Xfine.T + model.D_u @ ufine[None]
    outputs = dict(zip(model.output_names, Y, strict=True))
    step = road.amplitude_m if isinstance(road, StepRoad) else None
    yf = None
    if step is not None:
        yss = sampled_steady_state(model, meas, ctrl, w[0])
        yf = float(yss[model.output_index("body_position")])
    metrics: dict[str, object] = dict(
        scenario_metrics(t, outputs, step_amplitude_m=step, body_final_m=yf)
    )
    metrics["sample_rate_hz"] = 1.0 / ctrl.dt
    metrics["delay_samples"] = d
    return SampledResponse(
        t=t,
        road=w,
        outputs=outputs,
        t_samples=t[ks],
        measurements=Ym,
        forces=u_comp,
        metrics=metrics,
        noise_seed=seed,
    )
