"""The service's limits, checked in the route layer before the engine runs.

The engine validates its own ceilings (``core.models.params``, ``core.optimisation.ga.config``);
the settings may lower them (:class:`app.settings.Settings`). Each refusal is
a 422 in the one error shape whose message names the field, the value, the
limit and the setting that holds it.
"""

from __future__ import annotations

from typing import Any

from app.errors import ApiError
from app.settings import Settings
from core.models import grid_points
from core.optimisation.ga import GAConfig

__all__ = [
    "check_ga_config",
    "check_grid",
    "check_monte_carlo",
    "check_nsga2_config",
    "check_pareto_scenario",
    "check_sweep",
    "limit_error",
    "publish_limits",
]


def limit_error(loc: tuple[str | int, ...], msg: str) -> ApiError:
    """A 422 naming the field at ``loc`` (below ``body``) and the limit."""
    where = ".".join(str(x) for x in loc)
    return ApiError(
        422,
        f"{where}: {msg}" if where else msg,
        code="limit_exceeded",
        details=[{"loc": ["body", *loc], "msg": msg, "type": "limit_exceeded"}],
    )


def _over(value: Any, limit: Any, setting: str, unit: str = "") -> str:
    return f"{value:g}{unit} is more than the limit {limit:g}{unit} (setting {setting})"


def check_grid(
    settings: Settings, duration_s: float, dt_s: float, *, loc: tuple[str | int, ...]
) -> None:
    """Refuse a simulation horizon or grid beyond the settings.

    Raises
    ------
    ApiError
        422 naming ``<loc>.duration_s`` (``max_horizon_s``) or ``<loc>`` (``max_sim_points``).
    """
    if duration_s > settings.max_horizon_s:
        raise limit_error(
            (*loc, "duration_s"), _over(duration_s, settings.max_horizon_s, "max_horizon_s", " s")
        )
    n = grid_points(duration_s, dt_s)
    if n > settings.max_sim_points:
        raise limit_error(
            loc,
            f"duration_s / dt_s gives {n} points, more than the limit {settings.max_sim_points} "
            "(setting max_sim_points)",
        )


def _check_run_size(settings: Settings, cfg: Any) -> None:
    """Population and generations of an optimiser's run against the settings."""
    if cfg.population > settings.max_population:
        raise limit_error(
            ("population",), _over(cfg.population, settings.max_population, "max_population")
        )
    if cfg.generations > settings.max_generations:
        raise limit_error(
            ("generations",), _over(cfg.generations, settings.max_generations, "max_generations")
        )


def check_ga_config(settings: Settings, cfg: GAConfig) -> None:
    """Refuse a GA configuration beyond the settings (population, generations, genes, cost).

    Raises
    ------
    ApiError
        422 naming the field and the setting.
    """
    _check_run_size(settings, cfg)
    if cfg.stall_generations is not None and cfg.stall_generations > settings.max_generations:
        raise limit_error(
            ("stall_generations",),
            _over(cfg.stall_generations, settings.max_generations, "max_generations"),
        )
    for name, bounds in (("gene_lower", cfg.gene_lower), ("gene_upper", cfg.gene_upper)):
        for i, g in enumerate(bounds):
            if g > settings.max_gene_bound:
                raise limit_error((name, i), _over(g, settings.max_gene_bound, "max_gene_bound"))
    sc = cfg.effective_scenario
    if sc.duration_s > settings.max_horizon_s:
        raise limit_error(
            ("scenario", "duration_s"),
            _over(sc.duration_s, settings.max_horizon_s, "max_horizon_s", " s"),
        )
    n = grid_points(sc.duration_s, sc.dt_s)
    samples = cfg.population * n
    if samples > settings.max_ga_samples:
        raise limit_error(
            ("population",),
            f"population x scenario points = {cfg.population} x {n} = {samples} candidate-samples "
            f"per generation, more than the limit {settings.max_ga_samples} (setting "
            "max_ga_samples); lower the population or the scenario's duration_s / dt_s",
        )


def check_sweep(settings: Settings, n: int, *, loc: tuple[str | int, ...]) -> None:
    """Refuse a parameter sweep of more than ``max_sweep_points`` points."""
    if n > settings.max_sweep_points:
        raise limit_error(
            loc,
            f"{n} sweep points is more than the limit {settings.max_sweep_points} "
            "(setting max_sweep_points)",
        )


def check_monte_carlo(settings: Settings, n: int, *, loc: tuple[str | int, ...]) -> None:
    """Refuse a Monte Carlo run of more than ``max_monte_carlo_samples`` samples."""
    if n > settings.max_monte_carlo_samples:
        raise limit_error(
            loc,
            f"{n} Monte Carlo samples is more than the limit {settings.max_monte_carlo_samples} "
            "(setting max_monte_carlo_samples)",
        )


#: Request fields that one setting bounds on its own: (schema component, property, setting).
#: Their OpenAPI ``maximum`` is the setting's value, so a client generated from the
#: schema never sends a value the service refuses. The limits that combine fields
#: (grid points = duration_s / dt_s, population x points, sensitivity cases) cannot
#: be written in JSON Schema; their descriptions say so.
SCHEMA_LIMITS: tuple[tuple[str, str, str], ...] = (
    ("Uncertainty", "n_samples", "max_monte_carlo_samples"),
    ("GAConfig", "population", "max_population"),
    ("GAConfig", "generations", "max_generations"),
    ("GAConfig", "stall_generations", "max_generations"),
    ("GAConfig", "gene_lower", "max_gene_bound"),
    ("GAConfig", "gene_upper", "max_gene_bound"),
    ("GAScenario", "duration_s", "max_horizon_s"),
    ("ParetoConfig", "population", "max_population"),
    ("ParetoConfig", "generations", "max_generations"),
    ("ParetoVariables", "lower", "max_gene_bound"),
    ("ParetoVariables", "upper", "max_gene_bound"),
    ("ScenarioSpec", "duration_s", "max_horizon_s"),
)


def _lower_maximum(prop: dict[str, Any], limit: float) -> None:
    """``maximum = min(maximum, limit)`` on a property, its ``anyOf`` numbers or its items."""
    for sub in (prop, *prop.get("anyOf", ()), *prop.get("prefixItems", ())):
        if sub.get("type") in ("integer", "number") and "maximum" in sub:
            sub["maximum"] = min(float(sub["maximum"]), float(limit))


def publish_limits(schema: dict[str, Any], settings: Settings) -> None:
    """Write the single-field service limits (:data:`SCHEMA_LIMITS`) into an OpenAPI document."""
    components = schema.get("components", {}).get("schemas", {})
    for name, field, setting in SCHEMA_LIMITS:
        limit = getattr(settings, setting)
        for cname, comp in components.items():  # per-vehicle variants share the prefix
            if cname == name or cname.startswith(name):
                prop = comp.get("properties", {}).get(field)
                if prop is not None:
                    _lower_maximum(prop, limit)
                    prop["description"] = (
                        prop.get("description", "") + f" (service limit: setting {setting})"
                    ).strip()


def check_pareto_scenario(
    settings: Settings,
    cfg: Any,
    n_designs: int,
    *,
    loc: tuple[str | int, ...] = (),
    count_loc: tuple[str | int, ...] = ("population",),
) -> None:
    """Refuse a multi-objective scenario beyond the settings, for ``n_designs`` at once.

    The horizon and grid against ``max_horizon_s`` / ``max_sim_points`` (at
    ``<loc>.scenario``); designs x points of one batch (the step grid's
    points added when step specs are constraints) against ``max_ga_samples``
    (at ``count_loc``).

    Raises
    ------
    ApiError
        422 naming the field and the setting.
    """
    from core.models import vehicle

    v = vehicle(cfg.vehicle)
    model = v.model(cfg.params)
    duration_s, dt_s = cfg.scenario.values(v, model)
    check_grid(settings, duration_s, dt_s, loc=(*loc, "scenario"))
    n = grid_points(duration_s, dt_s)
    if cfg.constraints.step_specs:
        n += v.step_grid.n_points
    samples = n_designs * n
    if samples > settings.max_ga_samples:
        raise limit_error(
            count_loc,
            f"{n_designs} designs x {n} scenario points = {samples} candidate-samples per "
            f"batch, more than the limit {settings.max_ga_samples} (setting max_ga_samples); "
            f"lower {count_loc[-1]} or the scenario's duration_s / dt_s",
        )


def check_nsga2_config(settings: Settings, cfg: Any) -> None:
    """Refuse a multi-objective (NSGA-II) configuration beyond the settings.

    Population and generations against ``max_population`` / ``max_generations``,
    the gene bounds against ``max_gene_bound``, the scenario as
    :func:`check_pareto_scenario` (population x points per generation against
    ``max_ga_samples``).

    Raises
    ------
    ApiError
        422 naming the field and the setting.
    """
    _check_run_size(settings, cfg)
    for name in ("lower", "upper"):
        for i, g in enumerate(getattr(cfg.variables, name)):
            if g > settings.max_gene_bound:
                raise limit_error(
                    ("variables", name, i), _over(g, settings.max_gene_bound, "max_gene_bound")
                )
    check_pareto_scenario(settings, cfg, cfg.population)
