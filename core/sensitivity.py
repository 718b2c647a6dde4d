"""One-at-a-time sensitivity of a fixed design to the plant and the gain.

Each plant parameter (masses and inertias, stiffnesses, dampings) and each
entry of the gain ``K`` is changed by every step of a grid (default -20,
-10, +10, +20 %) with everything else nominal, and the step (or a given
road) is simulated again with the gain ``K`` *held fixed*: the question is
how a design made for the nominal truck behaves on a different one.

The whole study is one batch. :class:`PlantFamily` builds the matrices of
many parameter sets at once from the linear structure of the lumped model
(``M q'' + C q' + K q = F u + K_r w + C_r w'``: stiffnesses and dampings
enter linearly, masses through ``M^-1``), identified from a handful of
model builds; all closed loops are then simulated together by
:func:`core.simulate.simulate_batch`, and the quadratic cost is the closed
form of :func:`core.metrics.quadratic_cost_from_state`. Nominal factors
give the nominal model's matrices exactly (the perturbation is added to
them and is exactly zero).

The batched evaluator :func:`evaluate_batch` is shared with
:mod:`core.robustness`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, field_validator

from core.design import ClosedLoop, StateFeedback
from core.errors import ModelError, ScenarioError
from core.iso8608 import ISO8608Road, axle_roads
from core.metrics import quadratic_cost_from_state, rms, step_metrics
from core.model import StateSpaceModel, half_car, quarter_car
from core.params import CostWeights, HalfCarParams, QuarterCarParams, StepRoad, TimeGrid
from core.response import COST_OUTPUTS, cost_weight_vector
from core.roads import Road, road_profile
from core.simulate import simulate_batch

__all__ = [
    "METRICS",
    "METRIC_LABELS",
    "BatchMetrics",
    "PlantBatch",
    "PlantFamily",
    "SensitivityCase",
    "SensitivitySettings",
    "SensitivityStudy",
    "TornadoBar",
    "build_model",
    "closed_loops",
    "default_scenario",
    "evaluate_batch",
    "gain_of",
    "plant_parameters",
    "road_samples",
    "scenario_json",
    "sensitivity_study",
]

Array = npt.NDArray[np.float64]
Params = QuarterCarParams | HalfCarParams
AnyRoad = Road | ISO8608Road

#: The metrics of every case, in table order.
METRICS = (
    "overshoot_pct",
    "settling_time_s",
    "cost_j",
    "body_accel_m_s2_rms",
    "working_space_m_peak",
    "force_n_peak",
    "steady_state_error_pct",
)

#: What each metric is.
METRIC_LABELS: dict[str, str] = {
    "overshoot_pct": "Mp: body position overshoot over its final value [%] (step only)",
    "settling_time_s": "Ts: 2 % settling time of the body position [s] (step only)",
    "cost_j": "J (eq. 11, fixed evaluation weights): infinite horizon on a step, "
    "the simulated horizon on a road [s]",
    "body_accel_m_s2_rms": "RMS body acceleration, unweighted (not ISO 2631) [m/s^2]",
    "working_space_m_peak": "peak |working space| (front) [m]",
    "force_n_peak": "peak |actuator force| [N]",
    "steady_state_error_pct": "steady-state error of the body position [%] (step only)",
}

#: Outputs simulated for the metrics; on a road also the rest of the cost outputs.
_SIM_OUTPUTS = ("body_position", "body_acceleration", "working_space", "actuator_force")
_ROAD_OUTPUTS = (*_SIM_OUTPUTS, "body_velocity")

#: Fields of the parameter types that are masses or inertias, and spring-dampers.
_MASS_SUFFIXES = ("_mass", "_inertia")
_ELEMENT_SUFFIXES = ("_stiffness", "_damping")
#: In the parameter type but not in the pitch-plane dynamics.
_UNUSED = ("yaw_inertia",)

#: Output bytes simulated in one chunk of the batch.
_CHUNK_BYTES = 48e6


def build_model(params: Params) -> StateSpaceModel:
    """The quarter-car or half-car of ``params``."""
    if isinstance(params, QuarterCarParams):
        return quarter_car(params)
    return half_car(params)


def plant_parameters(params: Params) -> tuple[str, ...]:
    """The masses, inertias, stiffnesses and dampings of a vehicle, in field order.

    Geometry, the CG height and the yaw inertia (not in the pitch-plane
    model) are left out.

    Examples
    --------
    >>> from core.presets import PAPER_QUARTER_CAR
    >>> plant_parameters(PAPER_QUARTER_CAR)[:3]
    ('sprung_mass', 'unsprung_mass', 'suspension_stiffness')
    """
    return tuple(
        name
        for name in type(params).model_fields
        if name.endswith(_MASS_SUFFIXES + _ELEMENT_SUFFIXES) and name not in _UNUSED
    )


def default_scenario(params: Params) -> tuple[StepRoad, TimeGrid]:
    """The default test: a 1 m road step (every axle at once).

    Quarter-car: 5 s on a 1 ms grid (the paper's and the GA's). Half-car:
    20 s on a 2 ms grid (its passive step settles in 12.8 s).
    """
    if isinstance(params, QuarterCarParams):
        return StepRoad(amplitude_m=1.0), TimeGrid(duration_s=5.0, dt_s=1e-3)
    return StepRoad(amplitude_m=1.0), TimeGrid(duration_s=20.0, dt_s=2e-3)


def gain_of(model: StateSpaceModel, controller: StateFeedback | npt.ArrayLike) -> Array:
    """The gain (1, n) of a design or an array, checked."""
    K = controller.K if isinstance(controller, StateFeedback) else controller
    Ka = np.atleast_2d(np.asarray(K, dtype=float))
    if Ka.shape != (1, model.n_states):
        raise ScenarioError(f"K has shape {Ka.shape} but should be (1, {model.n_states})")
    if not np.all(np.isfinite(Ka)):
        raise ScenarioError("K must be finite")
    return Ka


@dataclass(frozen=True, eq=False)
class PlantBatch:
    """Physical-form matrices of ``N`` models (leading axis), as :class:`StateSpaceModel`."""

    A: Array
    B_u: Array
    B_w: Array
    B_wd: Array
    C: Array
    D_u: Array
    D_w: Array

    @property
    def size(self) -> int:
        """Number of models ``N``."""
        return int(self.A.shape[0])


def closed_loops(batch: PlantBatch, K: Array) -> ClosedLoop:
    """Close ``u = -K x`` on every model (as :func:`core.design.closed_loop`).

    ``K`` has shape (1, n) (one gain for all) or (N, 1, n).
    """
    N, n = batch.size, batch.A.shape[1]
    Kb = np.broadcast_to(np.asarray(K, dtype=float).reshape(-1, 1, n), (N, 1, n))
    Bws = batch.B_w + batch.A @ batch.B_wd
    Dws = batch.D_w + batch.C @ batch.B_wd
    KE = Kb @ batch.B_wd
    return ClosedLoop(
        A=batch.A - batch.B_u @ Kb,
        B=Bws - batch.B_u @ KE,
        C=batch.C - batch.D_u @ Kb,
        D=Dws - batch.D_u @ KE,
    )


def _second_order_parts(model: StateSpaceModel) -> tuple[Array, Array]:
    """Masses ``m`` (ndof,) and ``G = [-K, -C, F, K_r, C_r]`` (ndof, 2 ndof + 1 + 2 m)."""
    ndof = model.mass_matrix.shape[0]
    m = np.diag(model.mass_matrix).copy()
    Ti = np.linalg.inv(model.state_map)
    low = slice(ndof, 2 * ndof)
    F = (Ti @ model.B_u)[low] * m[:, None]
    Kr = (Ti @ model.B_w)[low] * m[:, None]
    Cr = (Ti @ model.B_wd)[low] * m[:, None]
    G = np.hstack([-model.stiffness_matrix, -model.damping_matrix, F, Kr, Cr])
    return m, G


def _output_rows(model: StateSpaceModel) -> Array:
    """``[C T, D_u, D_w]``: the outputs over ``[q, q', u, w]``."""
    return np.hstack([model.C @ model.state_map, model.D_u, model.D_w])


@dataclass(frozen=True, eq=False)
class PlantFamily:
    """A vehicle whose chosen parameters can be scaled, batched.

    Built by :meth:`of`. :meth:`batch` gives the matrices of any number of
    parameter sets, each a vector of factors on the nominal values.

    Attributes
    ----------
    params : QuarterCarParams | HalfCarParams
        The nominal parameters.
    names : tuple of str
        The scalable parameters, in the order of the factor columns.
    nominal : StateSpaceModel
    """

    params: Params
    names: tuple[str, ...]
    nominal: StateSpaceModel
    _m0: Array
    _g0: Array
    _dg: Array  # (P, ndof, ncols): G change per unit relative change of each parameter
    _dof: npt.NDArray[np.int64]  # (P,) the coordinate a mass parameter sits on, -1 otherwise
    _acc: Array  # (p, ndof) output rows over q''

    @classmethod
    def of(cls, params: Params, *, names: Sequence[str] | None = None) -> PlantFamily:
        """Identify the parameter structure of a vehicle.

        One model build per parameter (doubled) and one with every mass
        doubled; the structure is checked against the nominal model.

        Raises
        ------
        ScenarioError
            An unknown parameter name.
        ModelError
            The models do not have the assumed lumped structure.
        """
        allowed = plant_parameters(params)
        chosen = tuple(allowed if names is None else names)
        unknown = [n for n in chosen if n not in allowed]
        if unknown:
            raise ScenarioError(
                f"parameters: {unknown} are not masses, stiffnesses or dampings of this "
                f"vehicle; choose from {list(allowed)}"
            )
        if len(set(chosen)) != len(chosen):
            raise ScenarioError("parameters: each parameter may be named once")
        nominal = build_model(params)
        m0, G0 = _second_order_parts(nominal)
        dG = np.zeros((len(chosen), *G0.shape))
        dof = np.full(len(chosen), -1, dtype=np.int64)
        for j, name in enumerate(chosen):
            mj, Gj = _second_order_parts(
                build_model(params.model_copy(update={name: 2.0 * getattr(params, name)}))
            )
            if name.endswith(_MASS_SUFFIXES):
                moved = np.flatnonzero(mj != m0)
                if moved.size > 1 or not np.allclose(mj[moved], 2.0 * m0[moved], rtol=1e-12):
                    raise ModelError(f"{name} does not scale exactly one mass of the model")
                dof[j] = int(moved[0]) if moved.size else -1
            else:
                dG[j] = Gj - G0
        # the outputs' dependence on q'': double every mass, the q'' terms halve
        masses = [n for n in plant_parameters(params) if n.endswith(_MASS_SUFFIXES)]
        heavy = build_model(params.model_copy(update={n: 2.0 * getattr(params, n) for n in masses}))
        if not np.allclose(np.diag(heavy.mass_matrix), 2.0 * m0, rtol=1e-12):
            raise ModelError("doubling every mass parameter must double every mass of the model")
        lam_g = 2.0 * (_output_rows(nominal) - _output_rows(heavy))  # = Acc M0^-1 G0
        G0y = G0[:, : lam_g.shape[1]]  # outputs never depend on w' (the C_r columns)
        scale = np.linalg.norm(G0y, axis=1)
        sol = np.linalg.lstsq((G0y / scale[:, None]).T, lam_g.T, rcond=None)[0]
        acc = (sol.T / scale[None, :]) * m0[None, :]
        fam = cls(params, chosen, nominal, m0, G0, dG, dof, acc)
        fam._check()
        return fam

    def _check(self) -> None:
        """The identified structure reproduces a model with every parameter changed."""
        probe = 1.0 + 0.25 * np.cos(np.arange(len(self.names)))  # 0.75..1.25, all different
        direct = build_model(
            self.params.model_copy(
                update={
                    n: f * getattr(self.params, n) for n, f in zip(self.names, probe, strict=True)
                }
            )
        )
        got = self.batch(probe[None])
        for key in ("A", "B_u", "B_w", "B_wd", "C", "D_u", "D_w"):
            ref = getattr(direct, key)
            err = float(np.linalg.norm(getattr(got, key)[0] - ref)) / max(
                float(np.linalg.norm(ref)), 1e-300
            )
            if err > 1e-9:
                raise ModelError(
                    f"the model does not have the lumped structure assumed ({key}: relative "
                    f"error {err:.1e})"
                )

    @property
    def nominal_values(self) -> tuple[float, ...]:
        """The nominal value of each parameter, in column order."""
        return tuple(float(getattr(self.params, n)) for n in self.names)

    def batch(self, factors: npt.ArrayLike) -> PlantBatch:
        """Matrices of the models with parameter ``j`` scaled by ``factors[:, j]``.

        Parameters
        ----------
        factors : array_like, shape (N, P)
            Positive factors on the nominal values (1 = nominal).

        Returns
        -------
        PlantBatch

        Raises
        ------
        ScenarioError
            Wrong shape, or a factor that is not finite and > 0.
        """
        f = np.asarray(factors, dtype=float)
        P = len(self.names)
        if f.ndim != 2 or f.shape[1] != P:
            raise ScenarioError(f"factors have shape {f.shape} but should be (N, {P})")
        if not np.all(np.isfinite(f)) or np.any(f <= 0):
            raise ScenarioError("factors must be finite and > 0 (a parameter cannot vanish)")
        nom = self.nominal
        ndof = self._m0.size
        N = f.shape[0]
        G = self._g0[None] + np.einsum("nj,jab->nab", f - 1.0, self._dg)
        mf = np.ones((N, ndof))
        for j in np.flatnonzero(self._dof >= 0):
            mf[:, self._dof[j]] *= f[:, j]
        m = self._m0[None] * mf
        dL = G / m[:, :, None] - (self._g0 / self._m0[:, None])[None]
        T = nom.state_map
        Ti = np.linalg.inv(T)
        Tl = T[:, ndof:]
        two = 2 * ndof
        nr = nom.n_roads
        cols_u = slice(two, two + 1)
        cols_kr = slice(two + 1, two + 1 + nr)
        cols_cr = slice(two + 1 + nr, two + 1 + 2 * nr)
        dLx = dL[:, :, :two] @ Ti
        return PlantBatch(
            A=nom.A[None] + Tl @ dLx,
            B_u=nom.B_u[None] + Tl @ dL[:, :, cols_u],
            B_w=nom.B_w[None] + Tl @ dL[:, :, cols_kr],
            B_wd=nom.B_wd[None] + Tl @ dL[:, :, cols_cr],
            C=nom.C[None] + self._acc @ dLx,
            D_u=nom.D_u[None] + self._acc @ dL[:, :, cols_u],
            D_w=nom.D_w[None] + self._acc @ dL[:, :, cols_kr],
        )


@dataclass(frozen=True, eq=False)
class BatchMetrics:
    """Metrics of a batch of closed loops (arrays of shape (N,)).

    ``values[name]`` is ``nan`` where a metric does not apply (a step
    metric on a road, an unstable loop) and ``inf`` for a settling time
    beyond the horizon.
    """

    stable: npt.NDArray[np.bool_]
    values: dict[str, Array]
    max_real_pole: Array

    def to_json(self) -> dict[str, object]:
        """Plain dict (``nan`` and ``inf`` as ``None``)."""
        return {
            "stable": [bool(s) for s in self.stable],
            "max_real_pole": [_json_float(float(x)) for x in self.max_real_pole],
            "values": {k: [_json_float(float(x)) for x in v] for k, v in self.values.items()},
        }


def road_samples(road: AnyRoad, t: Array, axle_positions_m: Sequence[float]) -> Array:
    """The road under each axle on ``t``: the paper's roads or an ISO 8608 road."""
    if isinstance(road, ISO8608Road):
        return axle_roads(road, t, axle_positions_m)
    return road_profile(road, t, axle_positions_m)


def evaluate_batch(
    model: StateSpaceModel,
    cl: ClosedLoop,
    road: AnyRoad,
    grid: TimeGrid,
    *,
    weights: CostWeights | None = None,
) -> BatchMetrics:
    """Simulate a batch of closed loops of ``model``'s outputs and compute :data:`METRICS`.

    Parameters
    ----------
    model : StateSpaceModel
        Gives the output names and axle positions (every member shares them).
    cl : ClosedLoop
        Batched closed loops (leading axis N), e.g. from :func:`closed_loops`.
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road
    grid : TimeGrid
    weights : CostWeights, optional
        Evaluation weights of J.

    Returns
    -------
    BatchMetrics
        As :func:`core.response.simulate` computes them: step metrics on the
        body position relative to the exact final value, J in closed form
        on a step and over the horizon on a road.
    """
    weights = weights or CostWeights()
    N = cl.A.shape[0]
    t: Array = np.arange(grid.n_points, dtype=np.float64) * np.float64(grid.dt_s)
    w = road_samples(road, t, model.axle_positions_m)
    poles = np.linalg.eigvals(cl.A)
    max_re = np.max(poles.real, axis=1)
    stable = np.all(np.isfinite(cl.A), axis=(1, 2)) & (max_re < 0)
    values = {k: np.full(N, np.nan) for k in METRICS}
    step = isinstance(road, StepRoad)
    rows = [model.output_index(n) for n in (_SIM_OUTPUTS if step else _ROAD_OUTPUTS)]
    cost_rows = [model.output_index(n) for n in COST_OUTPUTS]
    wv = cost_weight_vector(weights)
    idx_all = np.flatnonzero(stable)
    chunk = max(1, int(_CHUNK_BYTES // (len(rows) * t.size * 8)))
    for start in range(0, idx_all.size, chunk):
        idx = idx_all[start : start + chunk]
        A, B = cl.A[idx], cl.B[idx]
        C, D = cl.C[idx], cl.D[idx]
        Y = simulate_batch(A, B, C[:, rows], D[:, rows], w, grid.dt_s)
        if step:
            assert isinstance(road, StepRoad)
            w0 = w[0]
            xf = np.linalg.solve(A, (B @ w0)[..., None])[..., 0]  # = -x~(inf)
            yf = D[:, rows[0]] @ w0 - np.einsum("kn,kn->k", C[:, rows[0]], xf)
            sm = step_metrics(t, Y[:, 0], yf, road.amplitude_m)
            values["overshoot_pct"][idx] = sm.overshoot_pct
            values["settling_time_s"][idx] = sm.settling_time_s
            values["steady_state_error_pct"][idx] = sm.steady_state_error_pct
            values["cost_j"][idx] = quadratic_cost_from_state(A, C[:, cost_rows], wv, xf)
        else:
            sel = [rows.index(r) for r in cost_rows]
            integrand = np.tensordot(wv, Y[:, sel] ** 2, axes=(0, 1))
            values["cost_j"][idx] = np.trapezoid(integrand, dx=grid.dt_s, axis=-1)
        values["body_accel_m_s2_rms"][idx] = rms(Y[:, 1], grid.dt_s)
        values["working_space_m_peak"][idx] = np.max(np.abs(Y[:, 2]), axis=-1)
        values["force_n_peak"][idx] = np.max(np.abs(Y[:, 3]), axis=-1)
    return BatchMetrics(stable=stable, values=values, max_real_pole=max_re)


def _json_float(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


class SensitivitySettings(BaseModel):
    """What a one-at-a-time sensitivity study varies."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    changes_pct: tuple[float, ...] = Field(
        default=(-20.0, -10.0, 10.0, 20.0),
        min_length=1,
        max_length=50,
        description="Relative changes of each parameter and gain entry [%], each in (-100, 1000]",
    )
    parameters: tuple[str, ...] | None = Field(
        default=None,
        description="Plant parameters to vary (default: every mass, stiffness and damping)",
    )
    include_gains: bool = Field(default=True, description="Also vary each entry of the gain K")

    @field_validator("changes_pct")
    @classmethod
    def _range(cls, v: tuple[float, ...]) -> tuple[float, ...]:
        bad = [c for c in v if not -100.0 < c <= 1000.0]
        if bad:
            raise ValueError(f"every change must be in (-100, 1000] %, got {bad[0]}")
        return v


@dataclass(frozen=True)
class SensitivityCase:
    """One changed parameter or gain entry and the metrics it gives.

    Attributes
    ----------
    group : {"plant", "gain"}
    parameter : str
        The field name, or ``"K[state]"`` for a gain entry.
    change_pct : float
    value : float
        The changed value (SI, or the gain entry).
    stable : bool
    metrics : dict of str to float or None
        ``None`` where a metric does not apply, the loop is unstable or the
        response has not settled on the horizon.
    """

    group: Literal["plant", "gain"]
    parameter: str
    change_pct: float
    value: float
    stable: bool
    metrics: dict[str, float | None]

    def to_json(self) -> dict[str, object]:
        """Plain dict."""
        return {
            "group": self.group,
            "parameter": self.parameter,
            "change_pct": self.change_pct,
            "value": self.value,
            "stable": self.stable,
            "metrics": dict(self.metrics),
        }


@dataclass(frozen=True)
class TornadoBar:
    """The spread of one metric over one parameter's changes.

    Attributes
    ----------
    parameter, group : str
    nominal : float or None
    low, high : float or None
        Smallest and largest value over the changes.
    low_change, high_change : float or None
        ``low - nominal`` and ``high - nominal``.
    low_at_pct, high_at_pct : float or None
        The changes that gave them.
    span : float
        ``high - low`` (0 when undefined), the bar's length for sorting.
    unstable_at_pct : tuple of float
        Changes for which the loop is unstable (left out of the bar).
    """

    parameter: str
    group: str
    nominal: float | None
    low: float | None
    high: float | None
    low_change: float | None
    high_change: float | None
    low_at_pct: float | None
    high_at_pct: float | None
    span: float
    unstable_at_pct: tuple[float, ...]

    def to_json(self) -> dict[str, object]:
        """Plain dict."""
        return {
            "parameter": self.parameter,
            "group": self.group,
            "nominal": self.nominal,
            "low": self.low,
            "high": self.high,
            "low_change": self.low_change,
            "high_change": self.high_change,
            "low_at_pct": self.low_at_pct,
            "high_at_pct": self.high_at_pct,
            "span": self.span,
            "unstable_at_pct": list(self.unstable_at_pct),
        }


@dataclass(frozen=True)
class SensitivityStudy:
    """A one-at-a-time study: the nominal design and every changed case.

    Attributes
    ----------
    vehicle : str
    K : list of float
        The fixed gain.
    changes_pct : tuple of float
    scenario : dict
        The road and grid simulated.
    nominal : dict of str to float or None
    nominal_stable : bool
    cases : tuple of SensitivityCase
    notes : list of str
    """

    vehicle: str
    K: list[float]
    changes_pct: tuple[float, ...]
    scenario: dict[str, object]
    nominal: dict[str, float | None]
    nominal_stable: bool
    cases: tuple[SensitivityCase, ...]
    notes: list[str] = field(default_factory=list)

    def table(self) -> list[dict[str, object]]:
        """One row per case: group, parameter, change, value, stability and every metric."""
        return [
            {
                "group": c.group,
                "parameter": c.parameter,
                "change_pct": c.change_pct,
                "value": c.value,
                "stable": c.stable,
                **c.metrics,
            }
            for c in self.cases
        ]

    def tornado(self, metric: str = "cost_j") -> list[TornadoBar]:
        """Per parameter, the smallest and largest ``metric`` over its changes.

        Sorted by span, largest first (a tornado chart).

        Raises
        ------
        ScenarioError
            An unknown metric.
        """
        if metric not in METRICS:
            raise ScenarioError(f"metric must be one of {list(METRICS)}, got {metric!r}")
        nominal = self.nominal[metric]
        keys: list[tuple[str, str]] = []
        for c in self.cases:
            if (c.group, c.parameter) not in keys:
                keys.append((c.group, c.parameter))
        bars = []
        for group, name in keys:
            cs = [c for c in self.cases if c.group == group and c.parameter == name]
            unstable = tuple(c.change_pct for c in cs if not c.stable)
            vals = [(c.metrics[metric], c.change_pct) for c in cs if c.stable]
            known = [(v, p) for v, p in vals if v is not None]
            if known:
                lo = min(known, key=lambda vp: vp[0])
                hi = max(known, key=lambda vp: vp[0])
                low, high = lo[0], hi[0]
                bars.append(
                    TornadoBar(
                        parameter=name,
                        group=group,
                        nominal=nominal,
                        low=low,
                        high=high,
                        low_change=None if nominal is None else low - nominal,
                        high_change=None if nominal is None else high - nominal,
                        low_at_pct=lo[1],
                        high_at_pct=hi[1],
                        span=high - low,
                        unstable_at_pct=unstable,
                    )
                )
            else:
                bars.append(
                    TornadoBar(
                        name, group, nominal, None, None, None, None, None, None, 0.0, unstable
                    )
                )
        bars.sort(key=lambda b: -b.span)
        return bars

    def to_json(self) -> dict[str, object]:
        """Plain dict: the study, the table and a tornado of every metric."""
        return {
            "vehicle": self.vehicle,
            "K": list(self.K),
            "changes_pct": list(self.changes_pct),
            "scenario": dict(self.scenario),
            "nominal": dict(self.nominal),
            "nominal_stable": self.nominal_stable,
            "metric_labels": dict(METRIC_LABELS),
            "cases": [c.to_json() for c in self.cases],
            "tornado": {m: [b.to_json() for b in self.tornado(m)] for m in METRICS},
            "notes": list(self.notes),
        }


def _metrics_of(bm: BatchMetrics, i: int) -> dict[str, float | None]:
    return {k: _json_float(float(bm.values[k][i])) for k in METRICS}


def scenario_json(road: AnyRoad, grid: TimeGrid) -> dict[str, object]:
    """The road and grid as a plain dict."""
    return {"road": road.model_dump(), "grid": grid.model_dump()}


def sensitivity_study(
    params: Params,
    controller: StateFeedback | npt.ArrayLike,
    *,
    settings: SensitivitySettings | None = None,
    road: AnyRoad | None = None,
    grid: TimeGrid | None = None,
    weights: CostWeights | None = None,
) -> SensitivityStudy:
    """One-at-a-time sensitivity of a design with its gain ``K`` held fixed.

    Parameters
    ----------
    params : QuarterCarParams | HalfCarParams
        The nominal vehicle.
    controller : StateFeedback or array_like (1, n)
        The design (``u = -K x``); ``K`` is not redesigned for the changed plants.
    settings : SensitivitySettings, optional
        The grid of changes (default -20, -10, +10, +20 %), the parameters
        and whether the gain entries are varied too.
    road : StepRoad | BumpRoad | HalfCosineBump | ISO8608Road, optional
    grid : TimeGrid, optional
        Default :func:`default_scenario`.
    weights : CostWeights, optional

    Returns
    -------
    SensitivityStudy

    Examples
    --------
    >>> from core.presets import PAPER_QUARTER_CAR
    >>> from core.design import passive
    >>> from core.model import quarter_car
    >>> s = sensitivity_study(PAPER_QUARTER_CAR, passive(quarter_car(PAPER_QUARTER_CAR)))
    >>> len(s.cases), round(s.nominal["overshoot_pct"], 2)
    (40, 29.43)
    """
    settings = settings or SensitivitySettings()
    d_road, d_grid = default_scenario(params)
    road = road or d_road
    grid = grid or d_grid
    fam = PlantFamily.of(params, names=settings.parameters)
    model = fam.nominal
    K = gain_of(model, controller)
    changes = np.asarray(settings.changes_pct, dtype=float)
    P, n, C = len(fam.names), model.n_states, changes.size
    n_gain = n if settings.include_gains else 0
    N = 1 + P * C + n_gain * C
    factors = np.ones((N, P))
    gains = np.repeat(K[None], N, axis=0)
    meta: list[tuple[Literal["plant", "gain"], str, float, float]] = []
    row = 1
    for j, name in enumerate(fam.names):
        for c in changes:
            factors[row, j] = 1.0 + c / 100.0
            meta.append(("plant", name, float(c), fam.nominal_values[j] * (1.0 + c / 100.0)))
            row += 1
    for i in range(n_gain):
        for c in changes:
            gains[row, 0, i] = K[0, i] * (1.0 + c / 100.0)
            meta.append(("gain", f"K[{model.state_names[i]}]", float(c), float(gains[row, 0, i])))
            row += 1
    cl = closed_loops(fam.batch(factors), gains)
    bm = evaluate_batch(model, cl, road, grid, weights=weights)
    cases = tuple(
        SensitivityCase(
            group=g,
            parameter=name,
            change_pct=c,
            value=v,
            stable=bool(bm.stable[k + 1]),
            metrics=_metrics_of(bm, k + 1),
        )
        for k, (g, name, c, v) in enumerate(meta)
    )
    notes = [f"the gain K is held fixed at the nominal design for every changed plant ({N} runs)"]
    if n_gain and not np.any(K):
        notes.append("K = 0 (passive): changing its entries changes nothing")
    if not bm.stable[0]:
        notes.append("the nominal closed loop is unstable: no metric is defined")
    return SensitivityStudy(
        vehicle=model.name,
        K=[float(k) for k in K[0]],
        changes_pct=tuple(float(c) for c in changes),
        scenario=scenario_json(road, grid),
        nominal=_metrics_of(bm, 0),
        nominal_stable=bool(bm.stable[0]),
        cases=cases,
        notes=notes,
    )
