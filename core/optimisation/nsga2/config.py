"""Settings and problem protocol of the NSGA-II engine
(:mod:`core.optimisation.nsga2.algorithm`)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field

from core.models.params import MAX_SEED

__all__ = ["MAX_GENERATIONS", "MAX_POPULATION", "MOProblem", "NSGA2Config"]

Array = npt.NDArray[np.float64]

MAX_POPULATION = 2000
MAX_GENERATIONS = 1000


@runtime_checkable
class MOProblem(Protocol):
    """A batched multi-objective problem: minimise ``F``, subject to ``G <= 0``.

    ``evaluate`` is called once per generation with every new member and
    must not depend on the order of the rows.
    """

    @property
    def n_var(self) -> int:
        """Number of decision variables."""
        ...

    @property
    def n_obj(self) -> int:
        """Number of objectives (>= 1; NSGA-II is meant for 2 or 3)."""
        ...

    @property
    def n_constr(self) -> int:
        """Number of inequality constraints (may be 0)."""
        ...

    @property
    def xl(self) -> npt.ArrayLike:
        """Lower bounds of the real decision values, shape (n_var,)."""
        ...

    @property
    def xu(self) -> npt.ArrayLike:
        """Upper bounds of the real decision values, shape (n_var,)."""
        ...

    def evaluate(self, X: Array) -> tuple[npt.ArrayLike, npt.ArrayLike]:
        """Objectives ``F`` (N, n_obj) and constraints ``G`` (N, n_constr) of ``X`` (N, n_var)."""
        ...


class NSGA2Config(BaseModel):
    """Settings of an NSGA-II run; defaults are pymoo 0.6.2's ``NSGA2``.

    The problem is not part of the config: :func:`initial_state` and
    :func:`step` take it beside.
    """

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)

    population: int = Field(default=100, ge=4, le=MAX_POPULATION, description="Population size")
    generations: int = Field(
        default=100, ge=0, le=MAX_GENERATIONS, description="Generations after generation 0"
    )
    seed: int = Field(default=0, ge=0, le=MAX_SEED, description="Seed of the run's generator")
    crossover_prob: float = Field(
        default=0.9, ge=0, le=1, description="SBX: probability that a mating is crossed"
    )
    crossover_eta: float = Field(
        default=15.0, gt=1, le=1000, description="SBX distribution index (larger: children nearer)"
    )
    crossover_prob_var: float = Field(
        default=0.5, ge=0, le=1, description="SBX: probability per variable of a crossed mating"
    )
    mutation_prob: float = Field(
        default=0.9, ge=0, le=1, description="Polynomial mutation: probability per offspring"
    )
    mutation_eta: float = Field(
        default=20.0, gt=1, le=1000, description="Polynomial mutation distribution index"
    )
    mutation_prob_var: float | None = Field(
        default=None,
        ge=0,
        le=1,
        description="Probability per variable of a mutated offspring; None: min(0.5, 1/n_var)",
    )
    eliminate_duplicates: bool = Field(
        default=True, description="Redraw offspring whose genes repeat a member's (pymoo's default)"
    )
    log: tuple[bool, ...] | None = Field(
        default=None, description="Per-variable: search log10(x) (needs positive bounds)"
    )
    var_names: tuple[str, ...] | None = Field(
        default=None, description="Variable names for messages; default x0, x1, ..."
    )
    ref_point: tuple[float, ...] | None = Field(
        default=None,
        description="Hypervolume reference point in objective units; None: fixed from the "
        "first non-empty archive's nadir plus ref_margin times its span",
    )
    ref_margin: float = Field(
        default=0.1, ge=0, le=100, description="Margin of the automatic reference point"
    )
    time_limit_s: float | None = Field(
        default=None, gt=0, description="Wall-clock limit of run() [s]"
    )
