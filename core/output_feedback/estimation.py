"""The estimator's model and the Kalman filter gain (continuous and discrete).

The estimator's state is the vehicle state together with the road under
each axle, the road being integrated white noise (:mod:`core.models.process_noise`):

    [x; w]' = [A B_w; 0 0] [x; w] + [B_u; 0] u + [B_wd; I] xi,
    y       = [C_m D_mw] [x; w] + D_mu u + D_mwd xi + v,

with ``xi`` the road velocity (intensity ``W``) and ``v`` the sensor noise
(intensity ``V``). The sensors that see the road velocity (``D_mwd != 0``,
an axle accelerometer through the tyre damper) make the measurement noise
``D_mwd xi + v`` correlated with the process noise ``[B_wd; I] xi``:
intensity ``R = D_mwd W D_mwd' + V`` and cross-intensity
``S = G W D_mwd'``. python-control's ``lqe``/``dlqe`` do not implement the
cross term (``NN`` raises ``ControlNotImplemented`` in 0.10), so the
problem is decorrelated first (``A - S R^-1 C``, ``G W G' - S R^-1 S'``),
solved by ``control.lqe``/``control.dlqe``, and the gain shifted back by
``S R^-1``; with no such sensor it is the plain ``lqe``/``dlqe`` call.

Detectability. With accelerometers and deflection sensors a common heave
of body, axles and road changes no measurement: no sensor sees the absolute
height, and the road integrators are unobservable modes at ``s = 0`` (not
detectable). On the half-car the same holds for a rigid pitch of the whole
truck with its road and for the bogie rocking on its pivot with the rear
roads. These directions ``N = null([A_a; C_a])`` (the unobservable subspace
at 0; ``A_a N = 0``) are removed: the estimator works on the class of
states modulo ``N``, represented by the member whose road part is
orthogonal to the road part of ``N``. On the quarter-car that is road
``w = 0``, so the estimated state is ``x - Pi w`` with
``Pi w = [w, 0, 0, 0]``: the body *height above the road*. In general
``x_rel = x - Pi w``, where ``Pi w`` is the rigid configuration that follows
the road with every spring at rest (least squares if the rigid motions do
not span every road). The PBH test on the remaining pair then decides
detectability; a pair that is still not detectable raises
:class:`DetectabilityError`, and an estimator whose error dynamics are not
stable is never returned.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
import numpy.typing as npt
from scipy import linalg

from core.base.errors import DesignError
from core.models.model import StateSpaceModel
from core.models.process_noise import RoadNoise
from core.models.sensors import Measurement
from core.numerics.stability import is_stable
from core.numerics.van_loan import sampled_gramian

__all__ = [
    "DetectabilityError",
    "DetectabilityReport",
    "EstimatorError",
    "EstimatorModel",
    "KalmanFilter",
    "discrete_kalman",
    "discrete_noise",
    "estimator_model",
    "kalman",
    "pbh_detectability",
]

Array = npt.NDArray[np.float64]

#: Relative singular value below which a direction counts as unobservable.
NULL_TOL = 1e-10
#: PBH margin below which a mode counts as unobservable.
PBH_TOL = 1e-9


class EstimatorError(DesignError):
    """The Kalman filter cannot be computed or its error dynamics are not stable."""


class DetectabilityError(EstimatorError):
    """An unstable or marginal mode of the estimator's pair is not observable."""


@dataclass(frozen=True)
class DetectabilityReport:
    """PBH observability of the estimator's pair ``(A, C)``.

    Attributes
    ----------
    detectable : bool
        Every mode with ``Re >= 0`` (continuous) or ``|z| >= 1`` (discrete)
        passes the PBH test.
    unobservable_modes : list of complex
        Modes that fail the test (stable ones are allowed).
    margin : float
        Smallest normalised PBH singular value over all modes.
    removed_directions : int
        Dimension of the unobservable subspace at 0 removed before the test.
    removed_description : list of str
        What each removed direction moves (largest entries), for the user.
    """

    detectable: bool
    unobservable_modes: list[complex]
    margin: float
    removed_directions: int
    removed_description: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, object]:
        """Plain dict; complex modes as ``[re, im]``."""
        return {
            "detectable": self.detectable,
            "unobservable_modes": [[m.real, m.imag] for m in self.unobservable_modes],
            "pbh_margin": self.margin,
            "removed_directions": self.removed_directions,
            "removed_description": list(self.removed_description),
        }


def pbh_detectability(
    A: Array, C: Array, *, discrete: bool = False, tol: float = PBH_TOL
) -> tuple[bool, list[complex], float]:
    """PBH test of ``(A, C)``: ``rank [A - s I; C] = n`` for every eigenvalue ``s``.

    ``A`` is balanced by a diagonal similarity and the rows of ``C`` are
    normalised, so the test does not depend on the units of the states.

    Returns
    -------
    detectable : bool
    unobservable : list of complex
        Eigenvalues that fail.
    margin : float
        The smallest normalised singular value over all modes.

    Examples
    --------
    >>> import numpy as np
    >>> pbh_detectability(np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0, 1.0]]))[0]
    False
    """
    n = A.shape[0]
    if n == 0:
        return True, [], float("inf")
    _, (sc, _) = linalg.matrix_balance(A, permute=False, separate=True)
    Ab = A * (1.0 / sc)[:, None] * sc[None, :]
    Cb = C * sc[None, :]
    norms = np.linalg.norm(Cb, axis=1, keepdims=True)
    Cb = Cb / np.where(norms > 0, norms, 1.0)
    scale = max(float(np.linalg.norm(Ab, 2)), 1.0)
    bad: list[complex] = []
    margin = np.inf
    for s in np.linalg.eigvals(Ab):
        M = np.vstack([(Ab - s * np.eye(n)) / scale, Cb])
        sv = float(np.linalg.svd(M, compute_uv=False)[n - 1])
        margin = min(margin, sv)
        if sv < tol:
            bad.append(complex(s))
    ok = (
        all(abs(s) < 1.0 for s in bad)
        if discrete
        else bool(is_stable(np.asarray(bad, dtype=complex)))
    )
    return ok, bad, float(margin)


@dataclass(frozen=True, eq=False)
class EstimatorModel:
    """The estimator's model on the detectable coordinates ``z``.

    ``z' = A z + B u + G xi`` and ``y = C z + D u + H xi + v`` with road
    velocity ``xi`` (intensity ``W``; with a force noise, ``xi`` also has
    that last entry) and sensor noise ``v`` (intensity ``V``).
    ``z`` is the augmented state ``[x; w]`` modulo the removed directions;
    ``[x; w]`` of the represented member is ``basis @ z`` and
    ``z = projection @ [x; w]``.

    Attributes
    ----------
    A, B, G, C, D, H, W, V : ndarray
    basis : ndarray, shape (n + m, nz)
    projection : ndarray, shape (nz, n + m)
    removed : ndarray, shape (n + m, d)
        Orthonormal basis of the removed unobservable directions.
    frame : ndarray, shape (n, m)
        ``Pi``: the plant part of the represented member is ``x - Pi w``.
    plant_rows : ndarray, shape (n, nz)
        ``x - Pi w = plant_rows @ z``.
    state_names : tuple of str
        Names of ``z`` (plant states "relative to the road", then any road
        directions kept).
    n_plant : int
    measurement : Measurement
    noise : RoadNoise
    detectability : DetectabilityReport
    """

    A: Array
    B: Array
    G: Array
    C: Array
    D: Array
    H: Array
    W: Array
    V: Array
    basis: Array
    projection: Array
    removed: Array
    frame: Array
    plant_rows: Array
    state_names: tuple[str, ...]
    n_plant: int
    measurement: Measurement
    noise: RoadNoise
    detectability: DetectabilityReport
    force_noise_density: float = 0.0

    @property
    def n_states(self) -> int:
        """Number of estimator states ``nz``."""
        return int(self.A.shape[0])

    def gain_on_estimate(self, K: npt.ArrayLike) -> Array:
        """``K`` on the physical plant state as a gain on ``z``: ``K @ plant_rows``."""
        Ka = np.atleast_2d(np.asarray(K, dtype=float))
        out: Array = Ka @ self.plant_rows
        return out

    @property
    def noise_intensities(self) -> tuple[Array, Array, Array]:
        """``(G W G', R, S)``: process, measurement and cross intensities."""
        Qx = self.G @ self.W @ self.G.T
        R = self.H @ self.W @ self.H.T + self.V
        S = self.G @ self.W @ self.H.T
        return Qx, R, S


def _augmented(model: StateSpaceModel, meas: Measurement) -> tuple[Array, ...]:
    n, m = model.n_states, model.n_roads
    Aa = np.block([[model.A, model.B_w], [np.zeros((m, n + m))]])
    Ba = np.vstack([model.B_u, np.zeros((m, 1))])
    Ga = np.vstack([model.B_wd, np.eye(m)])
    Ca = np.hstack([meas.C, meas.D_w])
    return Aa, Ba, Ga, Ca


def _null_at_zero(Aa: Array, Ca: Array) -> Array:
    """Orthonormal basis of ``null([A_a; C_a])``, rows normalised first."""
    M = np.vstack([Aa, Ca])
    norms = np.linalg.norm(M, axis=1)
    M = M[norms > 0] / norms[norms > 0, None]
    _, s, Vh = np.linalg.svd(M)
    k = int(np.sum(s > NULL_TOL * s[0])) if s.size else 0
    null: Array = Vh[k:].T
    return null


def _describe(v: Array, names: list[str]) -> str:
    big = np.argsort(-np.abs(v))
    keep = [i for i in big if abs(v[i]) >= 0.05 * abs(v[big[0]])][:6]
    return " + ".join(f"{v[i] / abs(v[big[0]]):.3g} {names[i]}" for i in keep)


def estimator_model(
    model: StateSpaceModel,
    meas: Measurement,
    noise: RoadNoise,
    *,
    force_noise_density: float = 0.0,
) -> EstimatorModel:
    """The estimator's detectable model of ``model`` with sensors ``meas``.

    Parameters
    ----------
    model : StateSpaceModel
    meas : Measurement
        From :func:`core.models.sensors.measurement`.
    noise : RoadNoise
        From :func:`core.models.process_noise.road_noise`.
    force_noise_density : float
        Optional white noise on the actuator force, one-sided density
        [N/sqrt(Hz)] (intensity ``rho^2 / 2``), entering like the force
        (``B_u``; the accelerometers see it through ``D_u``). Default 0: the
        road is the only process noise. A few tens of N/sqrt(Hz) model the
        actuator's force error and make the filter trust its force model
        less, which restores the loop's gain margin at low frequency
        (loop-transfer recovery at the plant input, Doyle and Stein 1979).

    Returns
    -------
    EstimatorModel

    Raises
    ------
    DetectabilityError
        A mode with ``Re >= 0`` stays unobservable after the removal of the
        unobservable subspace at 0 (for example an undamped mode that no
        sensor sees).
    """
    n, m = model.n_states, model.n_roads
    if noise.n_axles != m:
        raise EstimatorError(f"noise has {noise.n_axles} axles, the model {m}")
    Aa, Ba, Ga, Ca = _augmented(model, meas)
    Nn = _null_at_zero(Aa, Ca)
    d = Nn.shape[1]
    names = [*model.state_names, *model.road_names]
    if d:
        Nr = Nn[n:]  # road part of the removed directions
        # frame: keep the member whose road part is orthogonal to range(Nr)
        Sm = np.hstack([np.zeros((d, n)), Nr.T])
        P_rel = np.eye(n + m) - Nn @ np.linalg.solve(Sm @ Nn, Sm)
        # basis of ker(Sm): the plant coordinates and the road complement of range(Nr)
        U, sr, _ = np.linalg.svd(Nr, full_matrices=True)
        rank = int(np.sum(sr > NULL_TOL * max(sr[0], 1.0)))
        comp = U[:, rank:]
        basis = linalg.block_diag(np.eye(n), comp)
        frame = -P_rel[:n, n:]  # x_rel = x + P_rel[:n, n:] w = x - Pi w
        projection = basis.T @ P_rel
        kept_roads = [f"road direction {k}" for k in range(comp.shape[1])]
        if comp.shape[1] == 1 and m == 1:
            kept_roads = [model.road_names[0]]
    else:
        basis = np.eye(n + m)
        projection = np.eye(n + m)
        frame = np.zeros((n, m))
        kept_roads = list(model.road_names)
    if not (np.isfinite(force_noise_density) and 0.0 <= force_noise_density <= 1e6):
        raise EstimatorError(
            f"force_noise_density must be in [0, 1e6] N/sqrt(Hz), got {force_noise_density!r}"
        )
    W = noise.W
    H = meas.D_wd.copy()
    if force_noise_density > 0:
        Ga = np.hstack([Ga, Ba])
        W = linalg.block_diag(W, [[force_noise_density**2 / 2.0]])
        H = np.hstack([H, meas.D_u])
    A = projection @ Aa @ basis
    B = projection @ Ba
    G = projection @ Ga
    C = Ca @ basis
    rel = " (rel. road)" if d else ""
    state_names = tuple([f"{s}{rel}" for s in model.state_names] + kept_roads)
    ok, bad, margin = pbh_detectability(A, C)
    report = DetectabilityReport(
        detectable=ok,
        unobservable_modes=bad,
        margin=margin,
        removed_directions=d,
        removed_description=[_describe(Nn[:, k], names) for k in range(d)],
    )
    if not ok:
        worst = max(bad, key=lambda s: s.real)
        raise DetectabilityError(
            f"sensors {list(meas.names)}: the mode at {worst:.6g} is not observable and not "
            "stable, so no Kalman filter converges; add a sensor that sees it"
        )
    return EstimatorModel(
        A=A,
        B=B,
        G=G,
        C=C,
        D=meas.D_u.copy(),
        H=H,
        W=W,
        V=meas.V,
        basis=basis,
        projection=projection,
        removed=Nn,
        frame=frame,
        plant_rows=basis[:n],
        state_names=state_names,
        n_plant=n,
        measurement=meas,
        noise=noise,
        detectability=report,
        force_noise_density=float(force_noise_density),
    )


@dataclass(frozen=True, eq=False)
class KalmanFilter:
    """A stationary Kalman filter on an :class:`EstimatorModel`.

    Continuous: ``z^' = A z^ + B u + L (y - C z^ - D u)``. Discrete
    (predictor form, sample time ``dt``): ``z^[k+1] = Phi z^[k] + Gamma u +
    L (y[k] - C z^[k] - D u)``, with ``M`` the measurement-update gain
    ``z^[k|k] = z^[k|k-1] + M (y[k] - C z^[k|k-1] - D u)``.

    Attributes
    ----------
    L : ndarray, shape (nz, p)
    P : ndarray, shape (nz, nz)
        Error covariance (continuous), or the a-priori covariance (discrete).
    error_poles : ndarray of complex
        ``eig(A - L C)`` (or ``eig(Phi - L C)``).
    dt : float or None
        ``None`` for the continuous filter.
    M : ndarray or None
        Discrete only: ``P C' (C P C' + R)^-1``.
    Phi, Gamma : ndarray or None
        Discrete only: the zero-order-hold model.
    cross_covariance : bool
        Some sensor sees the road velocity (the decorrelated path was used).
    """

    L: Array
    P: Array
    error_poles: npt.NDArray[np.complex128]
    dt: float | None = None
    M: Array | None = None
    Phi: Array | None = None
    Gamma: Array | None = None
    cross_covariance: bool = False


def _sorted(p: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    p = np.asarray(p, dtype=complex)
    return p[np.lexsort((p.imag, -p.real))]


def _jacobi(R: Array) -> Array:
    """``1 / sqrt(diag(R))``: the output scaling that gives ``R`` a unit diagonal.

    Sensor noise densities can lie many decades apart (a 1e-6 m/sqrt(Hz)
    displacement sensor next to a 1 m/s^2/sqrt(Hz) accelerometer); the
    Riccati solvers refuse an ``R`` whose singular values spread beyond
    1/eps. The filter of ``D y`` is the filter of ``y`` (``L = L_s D``,
    same ``P``), so the equations are solved for the scaled outputs.
    """
    d = np.sqrt(np.diag(R))
    if not np.all(np.isfinite(d) & (d > 0)):
        raise EstimatorError("the sensor noise covariance has a zero or non-finite diagonal")
    return np.asarray(1.0 / d, dtype=float)


def kalman(est: EstimatorModel) -> KalmanFilter:
    """The continuous Kalman gain by the filter Riccati equation (``control.lqe``).

    Solves ``A P + P A' - (P C' + S) R^-1 (C P + S') + G W G' = 0`` and
    returns ``L = (P C' + S) R^-1``.

    Raises
    ------
    EstimatorError
        The Riccati equation has no stabilising solution, or ``A - L C`` is
        not stable.
    """
    Qx, R, S = est.noise_intensities
    d = _jacobi(R)
    C = d[:, None] * est.C
    R = d[:, None] * R * d[None, :]
    R = 0.5 * (R + R.T)  # exactly symmetric (python-control checks it to a tolerance)
    S = S * d[None, :]
    corr = bool(np.any(S != 0))
    try:
        if not corr:
            L, P, _ = control.lqe(est.A, est.G, C, est.W, R, method="scipy")
        else:
            Ri = np.linalg.inv(R)
            A2 = est.A - S @ Ri @ C
            Q2 = Qx - S @ Ri @ S.T
            Q2 = 0.5 * (Q2 + Q2.T)
            L2, P, _ = control.lqe(A2, np.eye(est.n_states), C, Q2, R, method="scipy")
            L = np.asarray(L2) + S @ Ri
        L = np.asarray(L, dtype=float) * d[None, :]
    except Exception as exc:  # python-control raises several types
        raise EstimatorError(
            f"the filter Riccati equation has no stabilising solution: {exc}"
        ) from exc
    L = np.asarray(L, dtype=float)
    poles = _sorted(np.linalg.eigvals(est.A - L @ est.C))
    if not is_stable(poles):
        raise EstimatorError(
            f"the estimation error is not stable (pole {poles[0]:.6g}); no filter returned"
        )
    return KalmanFilter(L=L, P=np.asarray(P, dtype=float), error_poles=poles, cross_covariance=corr)


def discrete_noise(est: EstimatorModel, dt: float) -> tuple[Array, Array, Array, Array, Array]:
    """Zero-order-hold model and noise covariances of one sample period.

    Returns
    -------
    Phi, Gamma : ndarray
        ``e^(A dt)`` and ``int_0^dt e^(A s) ds B``.
    Qd : ndarray
        ``int_0^dt e^(A s) G W G' e^(A' s) ds`` (Van Loan).
    Rd : ndarray
        ``(H W H' + V) / dt``: the sensors behind an ideal anti-alias filter
        at the Nyquist frequency (variance ``rho^2 / (2 dt)``).
    Sd : ndarray
        ``Gamma_G W H' / dt`` with ``Gamma_G = int_0^dt e^(A s) ds G``: the
        road velocity averaged over the sample period starting at ``t_k``
        drives both the state and the sample ``y[k]`` (same-index cross
        covariance).
    """
    nz = est.n_states
    mw = est.G.shape[1]
    Qx, R, _ = est.noise_intensities
    # Van Loan by halving and doubling (no overflow on a stiff A)
    EAt, Qd = sampled_gramian(est.A.T, Qx, dt)
    Phi = np.ascontiguousarray(EAt.T)
    # Gamma and Gamma_G from one augmented exponential
    nb = 1 + mw
    M = np.zeros((nz + nb, nz + nb))
    M[:nz, :nz] = est.A
    M[:nz, nz:] = np.hstack([est.B, est.G])
    Ez = linalg.expm(M * dt)
    Gamma = Ez[:nz, nz : nz + 1]
    GammaG = Ez[:nz, nz + 1 :]
    Rd = R / dt
    Sd = GammaG @ est.W @ est.H.T / dt
    return Phi, Gamma, Qd, Rd, Sd


def discrete_kalman(est: EstimatorModel, dt: float) -> KalmanFilter:
    """The discrete Kalman filter of the zero-order-hold model (``control.dlqe``).

    Predictor gain ``L = (Phi P C' + Sd)(C P C' + Rd)^-1`` and measurement
    update ``M = P C' (C P C' + Rd)^-1``, with ``P`` the stabilising solution
    of the filter DARE; the noise of one period from :func:`discrete_noise`.

    Raises
    ------
    EstimatorError
        No stabilising solution, or ``Phi - L C`` not inside the unit circle.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise EstimatorError(f"dt must be finite and > 0, got {dt!r}")
    Phi, Gamma, Qd, Rd, Sd = discrete_noise(est, dt)
    # exactly symmetric: python-control checks symmetry to a tolerance that noise
    # intensities many decades apart (a 1e5 N/sqrt(Hz) force noise) can miss
    d = _jacobi(Rd)  # outputs scaled to a unit-diagonal Rd (see _jacobi)
    C = d[:, None] * est.C
    Rd = d[:, None] * Rd * d[None, :]
    Sd = Sd * d[None, :]
    Qd, Rd = 0.5 * (Qd + Qd.T), 0.5 * (Rd + Rd.T)
    corr = bool(np.any(Sd != 0))
    nz = est.n_states
    try:
        if not corr:
            L, P, _ = control.dlqe(Phi, np.eye(nz), C, Qd, Rd, method="scipy")
        else:
            Ri = np.linalg.inv(Rd)
            Phi2 = Phi - Sd @ Ri @ C
            Q2 = Qd - Sd @ Ri @ Sd.T
            Q2 = 0.5 * (Q2 + Q2.T)
            L2, P, _ = control.dlqe(Phi2, np.eye(nz), C, Q2, Rd, method="scipy")
            L = np.asarray(L2) + Sd @ Ri
    except Exception as exc:
        raise EstimatorError(
            f"the discrete filter Riccati equation has no solution: {exc}"
        ) from exc
    L = np.asarray(L, dtype=float) * d[None, :]
    P = np.asarray(P, dtype=float)
    Re = C @ P @ C.T + Rd
    M = (P @ C.T @ np.linalg.inv(Re)) * d[None, :]
    poles = np.asarray(np.linalg.eigvals(Phi - L @ est.C), dtype=complex)
    if not np.all(np.abs(poles) < 1.0):
        raise EstimatorError(
            f"the discrete estimation error is not stable (|z| = {np.max(np.abs(poles)):.6g})"
        )
    poles = poles[np.argsort(-np.abs(poles))]
    return KalmanFilter(
        L=L, P=P, error_poles=poles, dt=float(dt), M=M, Phi=Phi, Gamma=Gamma, cross_covariance=corr
    )
