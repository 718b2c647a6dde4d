"""Monte Carlo robustness of a fixed gain to parameter uncertainty.

Each sample draws every uncertain parameter independently and uniformly
within ``nominal * (1 +/- spread)`` (documented default: the sprung mass
+/-20 % for the load, every stiffness and damping +/-10 %, the unsprung
masses exact), from one ``numpy.random.Generator`` (PCG64) seeded by the
settings; the gain ``K`` is *not* redesigned. On the half-car the load
scales the chassis mass and its pitch inertia by the same factor (a load
distributed like the chassis). The uniform variates are drawn for every
parameter even when its spread is zero, so changing one spread never
reshuffles the others' draws.

All samples are one batch (the model's lumped structure rescaled,
:meth:`core.models.model.StateSpaceModel.scaled`, then the kernel
:func:`core.simulation.evaluation.evaluate`); the nominal design is evaluated in the
same batch. With every spread zero each sample's matrices are the
nominal ones bit for bit, so each sample's metrics equal the nominal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from core.models.loop import StateFeedback, check_gain, close_loops
from core.models.params import MAX_SEED, CostWeights, StepRoad, TimeGrid
from core.models.roads import Road, scenario_json
from core.models.vehicles import Params, build_model, vehicle_of
from core.simulation.evaluation import evaluate_columns, finite_or_none
from core.simulation.metric_registry import STUDY_METRICS

__all__ = [
    "Histogram",
    "MetricStats",
    "MonteCarloStudy",
    "Uncertainty",
    "monte_carlo",
    "percentile_with_inf",
    "uncertain_parameters",
]

Array = npt.NDArray[np.float64]

MAX_SAMPLES = 100_000


class Uncertainty(BaseModel):
    """Uniform parameter spreads of a Monte Carlo study, and its size and seed."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    sprung_mass_pct: float = Field(
        default=20.0,
        ge=0.0,
        le=90.0,
        description="Half-width of the uniform sprung-mass (load) spread [%]; on the half-car "
        "it scales the chassis mass and pitch inertia together",
    )
    unsprung_mass_pct: float = Field(
        default=0.0,
        ge=0.0,
        le=90.0,
        description="Half-width of the spread of the axle and bogie masses and inertias [%]",
    )
    stiffness_pct: float = Field(
        default=10.0,
        ge=0.0,
        le=90.0,
        description="Half-width of the spread of every stiffness [%]",
    )
    damping_pct: float = Field(
        default=10.0, ge=0.0, le=90.0, description="Half-width of the spread of every damping [%]"
    )
    n_samples: int = Field(
        default=1000, ge=1, le=MAX_SAMPLES, description="Number of Monte Carlo samples"
    )
    seed: int = Field(default=0, ge=0, le=MAX_SEED, description="Seed of the PCG64 generator")
    bins: int = Field(default=30, ge=1, le=1000, description="Histogram bins per metric")


def uncertain_parameters(params: Params) -> dict[str, tuple[str, ...]]:
    """The parameters of each uncertainty group of a vehicle.

    Returns
    -------
    dict
        ``"sprung"`` (the load: one shared factor,
        :attr:`core.models.vehicles.Vehicle.load_params`),
        ``"unsprung"`` (the other masses and inertias), ``"stiffness"`` and
        ``"damping"`` (one factor each).
    """
    st = build_model(params).structure
    sprung = vehicle_of(params).load_params
    return {
        "sprung": sprung,
        "unsprung": tuple(n for n in st.mass_parameters if n not in sprung),
        "stiffness": st.stiffness_parameters,
        "damping": st.damping_parameters,
    }


def percentile_with_inf(x: Array, q: float) -> float:
    """Linear-interpolation percentile of values that may be ``+inf``.

    ``+inf`` (a response that has not settled) sorts last; where the
    interpolation touches it the percentile is ``inf``. ``x`` must be
    non-empty and free of NaN.
    """
    s = np.sort(x)
    pos = (s.size - 1) * q / 100.0
    lo, hi = math.floor(pos), math.ceil(pos)
    a, b = float(s[lo]), float(s[hi])
    if hi == lo:
        return a
    if math.isinf(b):  # sorted: a <= b, and the weight on b is > 0
        return math.inf
    return a + (b - a) * (pos - lo)


@dataclass(frozen=True)
class MetricStats:
    """Distribution of one metric over the stable samples.

    ``None`` where undefined (no stable sample, or a step metric on a
    road); ``inf`` percentiles (not settled) are reported as ``None`` in
    JSON with ``n_infinite`` saying how many samples did not settle.
    """

    n: int
    n_infinite: int
    median: float | None
    p05: float | None
    p95: float | None
    mean: float | None
    min: float | None
    max: float | None

    def to_json(self) -> dict[str, float | int | None]:
        """Plain dict (``inf`` as ``None``)."""

        def f(x: float | None) -> float | None:
            return x if x is not None and math.isfinite(x) else None

        return {
            "n": self.n,
            "n_infinite": self.n_infinite,
            "median": f(self.median),
            "p05": f(self.p05),
            "p95": f(self.p95),
            "mean": f(self.mean),
            "min": f(self.min),
            "max": f(self.max),
        }


@dataclass(frozen=True)
class Histogram:
    """Counts of the finite values of a metric in ``bins`` equal bins."""

    edges: list[float]
    counts: list[int]

    def to_json(self) -> dict[str, list[float] | list[int]]:
        """Plain dict."""
        return {"edges": list(self.edges), "counts": list(self.counts)}


def _stats(x: Array) -> MetricStats:
    v = x[~np.isnan(x)]
    if v.size == 0:
        return MetricStats(0, 0, None, None, None, None, None, None)
    fin = v[np.isfinite(v)]
    n_inf = int(v.size - fin.size)
    return MetricStats(
        n=int(v.size),
        n_infinite=n_inf,
        median=percentile_with_inf(v, 50.0),
        p05=percentile_with_inf(v, 5.0),
        p95=percentile_with_inf(v, 95.0),
        mean=float(np.mean(fin)) if n_inf == 0 else None,
        min=float(np.min(v)),
        max=float(np.max(v)),
    )


def _histogram(x: Array, bins: int) -> Histogram:
    fin = x[np.isfinite(x)]
    if fin.size == 0:
        return Histogram([], [])
    try:
        counts, edges = np.histogram(fin, bins=bins)
    except ValueError:  # a range too narrow for that many finite-sized bins: one bin
        counts, edges = np.histogram(fin, bins=1)
    return Histogram([float(e) for e in edges], [int(c) for c in counts])


@dataclass(frozen=True, eq=False)
class MonteCarloStudy:
    """A Monte Carlo study of one design.

    Attributes
    ----------
    vehicle : str
    K : list of float
    uncertainty : Uncertainty
    scenario : dict
    parameters : tuple of str
        The factor columns.
    factors : ndarray, shape (N, P)
        Each sample's factors on the nominal values.
    stable : ndarray of bool, shape (N,)
    values : dict of str to ndarray (N,)
        Each metric per sample (``nan`` for unstable samples or metrics
        that do not apply, ``inf`` when not settled).
    nominal : dict of str to float or None
    nominal_stable : bool
    stats : dict of str to MetricStats
    histograms : dict of str to Histogram
    notes : list of str
    """

    vehicle: str
    K: list[float]
    uncertainty: Uncertainty
    scenario: dict[str, object]
    parameters: tuple[str, ...]
    factors: Array
    stable: npt.NDArray[np.bool_]
    values: dict[str, Array]
    nominal: dict[str, float | None]
    nominal_stable: bool
    stats: dict[str, MetricStats]
    histograms: dict[str, Histogram]
    notes: list[str] = field(default_factory=list)

    @property
    def fraction_stable(self) -> float:
        """Share of the samples whose closed loop is stable."""
        return float(np.mean(self.stable))

    def to_json(self, *, samples: bool = False) -> dict[str, object]:
        """Plain dict; with ``samples`` also every sample's factors and metrics."""
        out: dict[str, object] = {
            "vehicle": self.vehicle,
            "K": list(self.K),
            "uncertainty": self.uncertainty.model_dump(),
            "scenario": dict(self.scenario),
            "parameters": list(self.parameters),
            "n_samples": int(self.stable.size),
            "n_stable": int(np.sum(self.stable)),
            "fraction_stable": self.fraction_stable,
            "nominal": dict(self.nominal),
            "nominal_stable": self.nominal_stable,
            "metrics": list(STUDY_METRICS),
            "stats": {k: s.to_json() for k, s in self.stats.items()},
            "histograms": {k: h.to_json() for k, h in self.histograms.items()},
            "notes": list(self.notes),
        }
        if samples:
            out["samples"] = {
                "factors": self.factors.tolist(),
                "stable": [bool(s) for s in self.stable],
                "metrics": {k: [finite_or_none(x) for x in v] for k, v in self.values.items()},
            }
        return out


def _draw(groups: dict[str, tuple[str, ...]], names: tuple[str, ...], u: Uncertainty) -> Array:
    """Factors (N, P): one uniform variate per group member, the sprung group shared."""
    rng = np.random.default_rng(u.seed)
    spreads = {
        "unsprung": u.unsprung_mass_pct,
        "stiffness": u.stiffness_pct,
        "damping": u.damping_pct,
    }
    cols = ["sprung", *(n for g in ("unsprung", "stiffness", "damping") for n in groups[g])]
    z = rng.uniform(-1.0, 1.0, size=(u.n_samples, len(cols)))
    f = np.ones((u.n_samples, len(names)))
    for j, name in enumerate(names):
        if name in groups["sprung"]:
            f[:, j] = 1.0 + (u.sprung_mass_pct / 100.0) * z[:, 0]
            continue
        group = next(g for g in spreads if name in groups[g])
        f[:, j] = 1.0 + (spreads[group] / 100.0) * z[:, cols.index(name)]
    return f


def monte_carlo(
    params: Params,
    controller: StateFeedback | npt.ArrayLike,
    *,
    uncertainty: Uncertainty | None = None,
    road: Road | None = None,
    grid: TimeGrid | None = None,
    weights: CostWeights | None = None,
) -> MonteCarloStudy:
    """Monte Carlo over parameter uncertainty for a fixed gain ``K``.

    Parameters
    ----------
    params : QuarterCarParams | HalfCarParams
        The nominal vehicle.
    controller : StateFeedback or array_like (1, n)
        The design; its gain is held fixed.
    uncertainty : Uncertainty, optional
        Spreads, number of samples, seed, histogram bins.
    road, grid : optional
        Default a 1 m road step on the vehicle's step grid.
    weights : CostWeights, optional

    Returns
    -------
    MonteCarloStudy
        Fraction of stable loops; median, 5th and 95th percentiles and a
        histogram of every metric over the stable samples.

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> import numpy as np
    >>> mc = monte_carlo(PAPER_QUARTER_CAR, np.zeros((1, 4)), uncertainty=Uncertainty(n_samples=50))
    >>> mc.fraction_stable
    1.0
    """
    u = uncertainty or Uncertainty()
    road = road or StepRoad(amplitude_m=1.0)
    grid = grid or vehicle_of(params).step_grid
    groups = uncertain_parameters(params)
    names = tuple(n for g in ("sprung", "unsprung", "stiffness", "damping") for n in groups[g])
    model = build_model(params)
    K = check_gain(model, controller)
    f = _draw(groups, names, u)
    factors = np.vstack([np.ones((1, len(names))), f])
    plants = model.scaled({n: factors[:, j] for j, n in enumerate(names)}, factors.shape[0])
    cols, ok = evaluate_columns(
        model, close_loops(plants, K), road, grid, STUDY_METRICS, weights=weights
    )  # a draw that diverges numerically counts as not stable
    stable = ok[1:]
    values = {k: cols[k][1:] for k in STUDY_METRICS}
    stats = {k: _stats(values[k][stable]) for k in STUDY_METRICS}
    hists = {k: _histogram(values[k][stable], u.bins) for k in STUDY_METRICS}
    notes = [
        "uniform spreads, independent per parameter; the gain K is not redesigned",
    ]
    if len(groups["sprung"]) > 1:
        notes.append(f"the load scales {' and '.join(groups['sprung'])} by the same factor")
    n_unstable = int(np.sum(~stable))
    if n_unstable:
        notes.append(f"{n_unstable} unstable samples are left out of the statistics")
    return MonteCarloStudy(
        vehicle=model.name,
        K=[float(k) for k in K[0]],
        uncertainty=u,
        scenario=scenario_json(road, grid),
        parameters=names,
        factors=f,
        stable=stable,
        values=values,
        nominal={k: finite_or_none(cols[k][0]) for k in STUDY_METRICS},
        nominal_stable=bool(ok[0]),
        stats=stats,
        histograms=hists,
        notes=notes,
    )
