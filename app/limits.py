"""The service's limits, checked in the route layer before the engine runs.

The engine validates its own ceilings (``core.params``, ``core.ga_config``);
the settings may lower them (:class:`app.settings.Settings`). Each refusal is
a 422 in the one error shape whose message names the field, the value, the
limit and the setting that holds it.
"""

from __future__ import annotations

from typing import Any

from app.errors import ApiError
from app.settings import Settings
from core.ga_config import GAConfig

__all__ = [
    "check_ga_config",
    "check_grid",
    "check_monte_carlo",
    "check_sweep",
    "grid_points",
    "limit_error",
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


def grid_points(duration_s: float, dt_s: float) -> int:
    """Samples of a grid ``0, dt, ..., duration`` (as ``core.params.TimeGrid`` counts them).

    Examples
    --------
    >>> grid_points(5.0, 1e-3)
    5001
    """
    return round(duration_s / dt_s) + 1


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


def check_ga_config(settings: Settings, cfg: GAConfig) -> None:
    """Refuse a GA configuration beyond the settings (population, generations, genes, cost).

    Raises
    ------
    ApiError
        422 naming the field and the setting.
    """
    if cfg.population > settings.max_population:
        raise limit_error(
            ("population",), _over(cfg.population, settings.max_population, "max_population")
        )
    if cfg.generations > settings.max_generations:
        raise limit_error(
            ("generations",), _over(cfg.generations, settings.max_generations, "max_generations")
        )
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
