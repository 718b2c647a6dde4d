"""Output feedback: the LQG controller and static output feedback.

Both are one linear controller from the measurements ``y`` to the force:

    xc' = Ac xc + Bc y,   u = Cc xc + Dc y      (continuous)

LQG. The LQR gain ``K`` (``u = -K x``, :func:`core.design.methods.design_lqr`)
with the Kalman filter of :mod:`core.output_feedback.estimation`:
``Ac = A - B K_z - L (C - D K_z)``, ``Bc = L``, ``Cc = -K_z``, ``Dc = 0``,
where ``K_z = K @ plant_rows`` is ``K`` on the estimated state. The filter
estimates ``x - Pi w`` (the state relative to the road, see
:mod:`core.output_feedback.estimation`), so the LQG feeds the entry of ``K`` on the
absolute body position ``Z2`` back on the estimated body height *above the
road* ``Z2 - w``; with perfect sensing it tends to ``u = -K (x - Pi w)``,
not to ``u = -K x``. On a road step that removes the steady-state error the
absolute feedback leaves (the body returns to its static height over the
road). Only a sensor that sees the absolute height (for example
``state:Z2``) makes the LQG tend to the LQR itself.

Static output feedback ``u = -F y``. ``F`` is fitted to the LQR gain: with
``M = C_z - D K_z`` (the sensors' rows on ``z`` once ``u = -K_z z``), the
law equals ``u = -K_z z`` exactly when ``F M = K_z``, i.e. when ``K_z`` lies
in the row space of ``M``. Otherwise ``F`` minimises the mean square of
``K_z z - F M z`` under the stationary covariance of ``z`` in the target
loop on the design road (weighted least squares), and the residual is
reported. Sensors that see the road velocity are left out of ``F``: a
static gain on them would pass the white road velocity (and, on a step, an
impulse) straight to the force.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

from core.base.errors import DesignError
from core.models.loop import StateFeedback
from core.models.model import StateSpaceModel
from core.models.process_noise import RoadNoise, road_noise
from core.models.sensors import Measurement, SensorSpec, default_sensors, measurement
from core.numerics.lyapunov import solve_lyapunov
from core.numerics.stability import is_stable
from core.output_feedback.estimation import EstimatorModel, KalmanFilter, estimator_model, kalman

__all__ = [
    "OutputFeedback",
    "OutputFeedbackLoop",
    "design_lqg",
    "output_feedback_loop",
    "static_output_feedback",
]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class OutputFeedback:
    """A continuous output-feedback controller ``y -> u``.

    Attributes
    ----------
    kind : {"lqg", "static"}
    Ac, Bc, Cc, Dc : ndarray
        Shapes (nc, nc), (nc, p), (1, nc), (1, p); ``nc = 0`` for static.
    K : ndarray, shape (1, n)
        The state-feedback gain it is built from (``u = -K x``).
    K_z : ndarray, shape (1, nz)
        ``K`` on the estimator's state.
    estimator : EstimatorModel
    kalman : KalmanFilter or None
        The filter (LQG only).
    closed_loop_poles : ndarray of complex
        Of the loop with the model (plant and controller states).
    state_names : tuple of str
        Names of the controller states (the estimated ``z``).
    F : ndarray or None
        Static only: ``u = -F y`` (``Dc = -F``).
    fit_residual : float or None
        Static only: RMS of ``K_z z - F M z`` relative to the RMS of ``K_z z``.
    notes : list of str
    """

    kind: Literal["lqg", "static"]
    Ac: Array
    Bc: Array
    Cc: Array
    Dc: Array
    K: Array
    K_z: Array
    estimator: EstimatorModel
    kalman: KalmanFilter | None
    closed_loop_poles: npt.NDArray[np.complex128]
    state_names: tuple[str, ...]
    F: Array | None = None
    fit_residual: float | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def measurement(self) -> Measurement:
        """The sensors it reads."""
        return self.estimator.measurement

    @property
    def n_states(self) -> int:
        """Number of controller states."""
        return int(self.Ac.shape[0])

    @property
    def stable(self) -> bool:
        """The closed loop with the model is stable."""
        return bool(is_stable(self.closed_loop_poles))


@dataclass(frozen=True, eq=False)
class OutputFeedbackLoop:
    """A closed loop of a model and an output-feedback controller.

    State ``[x~; xc~]`` (``x~ = x - B_wd w``, ``xc~ = xc - Bc D_wd w``: both
    shifted so that the road enters as a displacement only), inputs
    ``[w; v]`` (road under each axle, sensor noise), outputs in blocks:
    the model outputs, the (noisy) measurements, the controller's estimate
    of the plant state relative to the road (LQG only) and the true value of
    that relative state.
    """

    A: Array
    B: Array
    C: Array
    D: Array
    output_names: tuple[str, ...]
    blocks: dict[str, slice]
    n_roads: int
    n_sensors: int

    @property
    def poles(self) -> npt.NDArray[np.complex128]:
        """Closed-loop eigenvalues, slowest first."""
        return _sorted(np.linalg.eigvals(self.A))

    def dc_gain_roads(self) -> Array:
        """Steady-state gain from the roads to every output."""
        Bw = self.B[:, : self.n_roads]
        Dw = self.D[:, : self.n_roads]
        out: Array = Dw - self.C @ np.linalg.solve(self.A, Bw)
        return out


def _sorted(p: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, -p.real))]


def output_feedback_loop(
    model: StateSpaceModel,
    meas: Measurement,
    Ac: Array,
    Bc: Array,
    Cc: Array,
    Dc: Array,
    *,
    estimate_rows: Array | None = None,
    frame: Array | None = None,
) -> OutputFeedbackLoop:
    """Close ``xc' = Ac xc + Bc y``, ``u = Cc xc + Dc y`` around ``model``.

    Parameters
    ----------
    model : StateSpaceModel
    meas : Measurement
    Ac, Bc, Cc, Dc : ndarray
    estimate_rows : ndarray, shape (n, nc), optional
        The controller's estimate of ``x - Pi w`` is ``estimate_rows @ xc``.
    frame : ndarray, shape (n, m), optional
        ``Pi``; with ``estimate_rows`` the true ``x - Pi w`` is an output too.

    Returns
    -------
    OutputFeedbackLoop

    Raises
    ------
    DesignError
        ``Dc`` reads a sensor that sees the road velocity (the force would
        contain the white road velocity), or ``1 - Dc D_u = 0``.
    """
    n, m, p = model.n_states, model.n_roads, meas.n_sensors
    nc = Ac.shape[0]
    if np.any(np.abs(Dc @ meas.D_wd) > 0):
        raise DesignError("Dc reads a sensor that sees the road velocity: not admissible")
    den = 1.0 - float((Dc @ meas.D_u)[0, 0])
    if abs(den) < 1e-12:
        raise DesignError("the static loop is singular: 1 - Dc D_u = 0")
    E = 1.0 / den
    # u = Ku_x x~ + Ku_c xc~ + Ku_w w + Ku_v v
    Ku_x = E * (Dc @ meas.C)
    Ku_c = E * Cc
    Ku_w = E * (Cc @ Bc @ meas.D_wd + Dc @ (meas.C @ model.B_wd + meas.D_w))
    Ku_v = E * Dc
    # y_m = Cy_x x~ + Cy_w w + D_u u + v (the road-velocity term is absorbed by the shift)
    Cy_x = meas.C
    Cy_w = meas.C @ model.B_wd + meas.D_w
    A = np.zeros((n + nc, n + nc))
    B = np.zeros((n + nc, m + p))
    A[:n, :n] = model.A + model.B_u @ Ku_x
    A[:n, n:] = model.B_u @ Ku_c
    B[:n, :m] = model.B_w_shifted + model.B_u @ Ku_w
    B[:n, m:] = model.B_u @ Ku_v
    if nc:
        A[n:, :n] = Bc @ (Cy_x + meas.D_u @ Ku_x)
        A[n:, n:] = Ac + Bc @ meas.D_u @ Ku_c
        B[n:, :m] = Ac @ Bc @ meas.D_wd + Bc @ (Cy_w + meas.D_u @ Ku_w)
        B[n:, m:] = Bc @ (np.eye(p) + meas.D_u @ Ku_v)
    # outputs
    Cb: list[Array] = []
    Db: list[Array] = []
    names: list[str] = []
    blocks: dict[str, slice] = {}

    def block(key: str, C: Array, D: Array, labels: Sequence[str]) -> None:
        start = sum(c.shape[0] for c in Cb)
        Cb.append(C)
        Db.append(D)
        names.extend(labels)
        blocks[key] = slice(start, start + C.shape[0])

    Ku = np.hstack([Ku_x, Ku_c])
    Kw = np.hstack([Ku_w, Ku_v])
    Cx = np.hstack([np.eye(n), np.zeros((n, nc))])
    block(
        "outputs",
        model.C @ Cx + model.D_u @ Ku,
        np.hstack([model.D_w_shifted, np.zeros((model.C.shape[0], p))]) + model.D_u @ Kw,
        model.output_names,
    )
    block(
        "measurements",
        Cy_x @ Cx + meas.D_u @ Ku,
        np.hstack([Cy_w, np.eye(p)]) + meas.D_u @ Kw,
        meas.names,
    )
    if estimate_rows is not None and nc:
        Ce = np.hstack([np.zeros((n, n)), estimate_rows])
        De = np.hstack([estimate_rows @ Bc @ meas.D_wd, np.zeros((n, p))])
        block("estimates", Ce, De, [f"estimate:{s}" for s in model.state_names])
        Pi = np.zeros((n, m)) if frame is None else frame
        Dt = np.hstack([model.B_wd - Pi, np.zeros((n, p))])
        block("relative_states", Cx, Dt, [f"true:{s}" for s in model.state_names])
    return OutputFeedbackLoop(
        A=A,
        B=B,
        C=np.vstack(Cb),
        D=np.vstack(Db),
        output_names=tuple(names),
        blocks=blocks,
        n_roads=m,
        n_sensors=p,
    )


def _resolve(
    model: StateSpaceModel,
    sensors: Sequence[SensorSpec | str] | Measurement | None,
    noise: RoadNoise | None,
    force_noise_density: float = 0.0,
) -> EstimatorModel:
    meas = (
        sensors
        if isinstance(sensors, Measurement)
        else measurement(model, default_sensors(model) if sensors is None else sensors)
    )
    return estimator_model(
        model, meas, noise or road_noise(model), force_noise_density=force_noise_density
    )


def _gain(model: StateSpaceModel, feedback: StateFeedback | npt.ArrayLike) -> Array:
    K = feedback.K if isinstance(feedback, StateFeedback) else feedback
    Ka = np.atleast_2d(np.asarray(K, dtype=float))
    if Ka.shape != (1, model.n_states):
        raise DesignError(f"K has shape {Ka.shape} but should be (1, {model.n_states})")
    if not np.all(np.isfinite(Ka)):
        raise DesignError("K must be finite")
    return Ka


def design_lqg(
    model: StateSpaceModel,
    feedback: StateFeedback | npt.ArrayLike,
    sensors: Sequence[SensorSpec | str] | Measurement | None = None,
    noise: RoadNoise | None = None,
    *,
    force_noise_density: float = 0.0,
) -> OutputFeedback:
    """LQG: the state-feedback gain with the Kalman filter, as one controller.

    Parameters
    ----------
    model : StateSpaceModel
    feedback : StateFeedback or array_like
        ``K`` of ``u = -K x`` (an LQR from :func:`core.design.methods.design_lqr`,
        or any gain).
    sensors : sequence of SensorSpec or str, or Measurement, optional
        Default :func:`core.models.sensors.default_sensors`.
    noise : RoadNoise, optional
        Default road class C at 10 m/s.
    force_noise_density : float
        Fictitious actuator-force noise for robustness [N/sqrt(Hz)]
        (:func:`core.output_feedback.estimation.estimator_model`); default 0.

    Returns
    -------
    OutputFeedback
        ``kind="lqg"``.

    Raises
    ------
    DetectabilityError, EstimatorError
        See :mod:`core.output_feedback.estimation`.

    Examples
    --------
    >>> import numpy as np
    >>> from core.design.methods import design_lqr
    >>> from core.models.vehicles import quarter_car
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> c = design_lqg(m, design_lqr(m, np.diag([1e5, 1e3, 1e4, 10.0]), 1e-8))
    >>> c.n_states, c.stable
    (4, True)
    """
    K = _gain(model, feedback)
    est = _resolve(model, sensors, noise, force_noise_density)
    kf = kalman(est)
    Kz = est.gain_on_estimate(K)
    Ac = est.A - est.B @ Kz - kf.L @ (est.C - est.D @ Kz)
    Bc = kf.L
    Cc = -Kz
    Dc = np.zeros((1, est.measurement.n_sensors))
    loop = output_feedback_loop(model, est.measurement, Ac, Bc, Cc, Dc)
    notes = []
    if est.detectability.removed_directions:
        notes.append(
            f"{est.detectability.removed_directions} direction(s) no sensor sees were removed "
            "(absolute heave/pitch with the road): the K entries on absolute positions act "
            "on positions relative to the road"
        )
    slow = kf.error_poles[0]
    notes.append(f"slowest estimation-error pole {slow:.4g} rad/s")
    return OutputFeedback(
        kind="lqg",
        Ac=Ac,
        Bc=Bc,
        Cc=Cc,
        Dc=Dc,
        K=K,
        K_z=Kz,
        estimator=est,
        kalman=kf,
        closed_loop_poles=loop.poles,
        state_names=est.state_names,
        notes=notes,
    )


def static_output_feedback(
    model: StateSpaceModel,
    feedback: StateFeedback | npt.ArrayLike,
    sensors: Sequence[SensorSpec | str] | Measurement | None = None,
    noise: RoadNoise | None = None,
    *,
    exact_rtol: float = 1e-9,
) -> OutputFeedback:
    """Static output feedback ``u = -F y`` fitted to the state-feedback gain.

    Parameters
    ----------
    model, feedback, sensors, noise
        As :func:`design_lqg`.
    exact_rtol : float
        The fit counts as exact (``K`` in the row space of the sensors)
        when the relative residual is below this.

    Returns
    -------
    OutputFeedback
        ``kind="static"``, no controller states, ``Dc = -F``; ``notes`` say
        whether the fit is exact and whether the loop is stable (an
        unstable static loop is returned, flagged, for comparison).

    Raises
    ------
    DesignError
        Every chosen sensor sees the road velocity.
    """
    K = _gain(model, feedback)
    est = _resolve(model, sensors, noise)
    meas = est.measurement
    Kz = est.gain_on_estimate(K)
    use = ~meas.feeds_road_velocity
    if not np.any(use):
        raise DesignError(
            "static output feedback: every sensor sees the road velocity; add a sensor "
            "without it (body acceleration, working space, pitch rate)"
        )
    M = est.C[use] - est.D[use] @ Kz
    notes: list[str] = []
    Acl = est.A - est.B @ Kz
    try:
        if not is_stable(np.linalg.eigvals(Acl)):
            raise np.linalg.LinAlgError("target loop not stable on z")
        # scipy's solver would warn and perturb the equation where two poles sum to
        # (nearly) zero; this one answers inf there: the marginal case below
        Sigma = solve_lyapunov(Acl, -est.G @ est.W @ est.G.T)
        if not np.all(np.isfinite(Sigma)):
            raise np.linalg.LinAlgError("target loop marginal on z")
        Sigma = 0.5 * (Sigma + Sigma.T)
        weight = "stationary covariance of the target loop on the design road"
    except (np.linalg.LinAlgError, ValueError):
        Sigma = np.eye(est.n_states)
        weight = "identity (the target loop has a marginal mode on z)"
    Fu = Kz @ Sigma @ M.T @ np.linalg.pinv(M @ Sigma @ M.T)
    res = Kz - Fu @ M
    denom = float((Kz @ Sigma @ Kz.T)[0, 0])
    resid = (
        float(np.sqrt(max(float((res @ Sigma @ res.T)[0, 0]), 0.0) / denom)) if denom > 0 else 0.0
    )
    F = np.zeros((1, meas.n_sensors))
    F[:, use] = Fu
    left = [n for n, u in zip(meas.names, use, strict=True) if not u]
    if left:
        notes.append(f"left out of F (they see the road velocity): {left}")
    notes.append(
        "exact: K lies in the row space of the sensors"
        if resid <= exact_rtol
        else f"least-squares fit, weight {weight}; relative RMS residual {resid:.3g}"
    )
    Dc = -F
    empty = np.zeros((0, 0))
    loop = output_feedback_loop(
        model, meas, empty, np.zeros((0, meas.n_sensors)), np.zeros((1, 0)), Dc
    )
    poles = loop.poles
    if not is_stable(poles):
        notes.append(
            f"the static loop is NOT stable (pole {poles[0]:.4g}): no static law exists here"
        )
    return OutputFeedback(
        kind="static",
        Ac=empty,
        Bc=np.zeros((0, meas.n_sensors)),
        Cc=np.zeros((1, 0)),
        Dc=Dc,
        K=K,
        K_z=Kz,
        estimator=est,
        kalman=None,
        closed_loop_poles=poles,
        state_names=(),
        F=F,
        fit_residual=resid,
        notes=notes,
    )
