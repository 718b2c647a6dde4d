"""One-at-a-time sensitivity of a fixed design to the plant and the gain.

Each plant parameter (masses and inertias, stiffnesses, dampings) and each
entry of the gain ``K`` is changed by every step of a grid (default -20,
-10, +10, +20 %) with everything else nominal, and the step (or a given
road) is simulated again with the gain ``K`` *held fixed*: the question is
how a design made for the nominal truck behaves on a different one.

The whole study is one batch: the changed plants come from the model's own
lumped structure (:meth:`core.models.model.StateSpaceModel.scaled`, no model is
rebuilt) and every closed loop is evaluated at once by the kernel
(:func:`core.simulation.evaluation.evaluate`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from core.base.errors import ScenarioError
from core.models.loop import StateFeedback, check_gain, close_loops
from core.models.params import CostWeights, StepRoad, TimeGrid
from core.models.roads import Road, scenario_json
from core.models.vehicles import Params, build_model, vehicle_of
from core.numerics.stability import is_stable
from core.simulation.evaluation import evaluate_columns, finite_or_none
from core.simulation.metric_registry import STUDY_METRICS

__all__ = [
    "SensitivityCase",
    "SensitivitySettings",
    "SensitivityStudy",
    "TornadoBar",
    "sensitivity_scenario",
    "sensitivity_study",
]


def sensitivity_scenario(params: Params) -> tuple[StepRoad, TimeGrid]:
    """The default test: a 1 m road step (every axle at once) on the vehicle's step grid."""
    return StepRoad(amplitude_m=1.0), vehicle_of(params).step_grid


#: A relative change of a parameter or a gain entry [%]: a parameter cannot vanish.
Change = Annotated[float, Field(gt=-100.0, le=1000.0)]


class SensitivitySettings(BaseModel):
    """What a one-at-a-time sensitivity study varies."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    changes_pct: tuple[Change, ...] = Field(
        default=(-20.0, -10.0, 10.0, 20.0),
        min_length=1,
        max_length=50,
        description="Relative changes of each parameter and gain entry [%], each in (-100, 1000]",
    )
    parameters: tuple[str, ...] | None = Field(
        default=None,
        description="Plant parameters to vary (default: every mass, stiffness and damping); "
        "a name given twice counts once",
    )
    include_gains: bool = Field(default=True, description="Also vary each entry of the gain K")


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
        if metric not in STUDY_METRICS:
            raise ScenarioError(f"metric must be one of {list(STUDY_METRICS)}, got {metric!r}")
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
            "metrics": list(STUDY_METRICS),
            "cases": [c.to_json() for c in self.cases],
            "tornado": {m: [b.to_json() for b in self.tornado(m)] for m in STUDY_METRICS},
            "notes": list(self.notes),
        }


def sensitivity_study(
    params: Params,
    controller: StateFeedback | npt.ArrayLike,
    *,
    settings: SensitivitySettings | None = None,
    road: Road | None = None,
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
        Default :func:`sensitivity_scenario`.
    weights : CostWeights, optional

    Returns
    -------
    SensitivityStudy

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.design.methods import passive
    >>> from core.models.vehicles import quarter_car
    >>> s = sensitivity_study(PAPER_QUARTER_CAR, passive(quarter_car(PAPER_QUARTER_CAR)))
    >>> len(s.cases), round(s.nominal["body_position_overshoot_pct"], 2)
    (40, 29.43)
    """
    settings = settings or SensitivitySettings()
    d_road, d_grid = sensitivity_scenario(params)
    road = road or d_road
    grid = grid or d_grid
    model = build_model(params)
    st = model.structure
    names = (
        st.parameters if settings.parameters is None else tuple(dict.fromkeys(settings.parameters))
    )
    unknown = [n for n in names if n not in st.parameters]
    if unknown:
        raise ScenarioError(
            f"parameters: {unknown} are not masses, stiffnesses or dampings of this vehicle; "
            f"choose from {list(st.parameters)}"
        )
    K = check_gain(model, controller)
    changes = np.asarray(settings.changes_pct, dtype=float)
    P, n, C = len(names), model.n_states, changes.size
    n_gain = n if settings.include_gains else 0
    N = 1 + P * C + n_gain * C
    factors = {name: np.ones(N) for name in names}
    gains = np.repeat(K[None], N, axis=0)
    meta: list[tuple[Literal["plant", "gain"], str, float, float]] = []
    row = 1
    for name in names:
        nominal = float(getattr(params, name))
        for c in changes:
            factors[name][row] = 1.0 + c / 100.0
            meta.append(("plant", name, float(c), nominal * (1.0 + c / 100.0)))
            row += 1
    for i in range(n_gain):
        for c in changes:
            gains[row, 0, i] = K[0, i] * (1.0 + c / 100.0)
            meta.append(("gain", f"K[{model.state_names[i]}]", float(c), float(gains[row, 0, i])))
            row += 1
    loops = close_loops(model.scaled(factors, N), gains)
    values, stable = evaluate_columns(model, loops, road, grid, STUDY_METRICS, weights=weights)
    diverged = ~stable & is_stable(np.linalg.eigvals(loops.A), axis=1)
    rows = [{k: finite_or_none(values[k][i]) for k in STUDY_METRICS} for i in range(N)]
    cases = tuple(
        SensitivityCase(
            group=g,
            parameter=name,
            change_pct=c,
            value=v,
            stable=bool(stable[k + 1]),
            metrics=rows[k + 1],
        )
        for k, (g, name, c, v) in enumerate(meta)
    )
    notes = [f"the gain K is held fixed at the nominal design for every changed plant ({N} runs)"]
    if n_gain and not np.any(K):
        notes.append("K = 0 (passive): changing its entries changes nothing")
    if not stable[0]:
        notes.append("the nominal closed loop is unstable: no metric is defined")
    if np.any(diverged[1:]):
        where = [
            f"{name} {c:+g} %" for (_, name, c, _), d in zip(meta, diverged[1:], strict=True) if d
        ]
        notes.append(
            f"{len(where)} case(s) with stable poles diverged numerically on the "
            f"{grid.dt_s:g} s grid (a plant too stiff for it) and count as not stable: "
            + ", ".join(where[:5])
            + (" ..." if len(where) > 5 else "")
        )
    return SensitivityStudy(
        vehicle=model.name,
        K=[float(k) for k in K[0]],
        changes_pct=tuple(float(c) for c in changes),
        scenario=scenario_json(road, grid),
        nominal=rows[0],
        nominal_stable=bool(stable[0]),
        cases=cases,
        notes=notes,
    )
