"""GA-LQR: its configuration (Table 1), the batched fitness (eqs. 18-19) and the GA as
pure steps over a JSON-serialisable state.

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.optimisation.ga.algorithm import (
    GAGenerationSummary,
    GAResult,
    GAState,
    GenesEvaluator,
    Offspring,
    ga_finished,
    next_population,
    run_ga,
    start_ga,
    step_ga,
)
from core.optimisation.ga.config import (
    MAX_GENERATIONS,
    MAX_POPULATION,
    ConstraintSettings,
    GAConfig,
    GeneScaling,
)
from core.optimisation.ga.fitness import (
    CONSTRAINT_NAMES,
    FORCE_CONSTRAINT,
    GAFitness,
    Problem,
    constraint_info,
    evaluate_genes,
    fitness_of_gains,
    ga_fitness_reference,
    ga_problem,
)

__all__ = [
    "CONSTRAINT_NAMES",
    "FORCE_CONSTRAINT",
    "MAX_GENERATIONS",
    "MAX_POPULATION",
    "ConstraintSettings",
    "GAConfig",
    "GAFitness",
    "GAGenerationSummary",
    "GAResult",
    "GAState",
    "GeneScaling",
    "GenesEvaluator",
    "Offspring",
    "Problem",
    "constraint_info",
    "evaluate_genes",
    "fitness_of_gains",
    "ga_finished",
    "ga_fitness_reference",
    "ga_problem",
    "next_population",
    "run_ga",
    "start_ga",
    "step_ga",
]
