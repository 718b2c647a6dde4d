"""The Pareto design of LQR weights (multi-objective, by NSGA-II): the configuration,
the suspension problem and the run as pure steps.

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.optimisation.pareto.config import (
    CONSTRAINT_BASE,
    DEFAULT_GENERATIONS,
    OBJECTIVES,
    SCENARIO_LABELS,
    SCENARIOS,
    STEP_SPECS,
    Objective,
    ObjectiveName,
    ParetoConfig,
    ParetoConstraints,
    ParetoVariables,
    StepSpec,
    default_pareto_scenario,
)
from core.optimisation.pareto.problem import (
    FUSED_METRICS,
    REFERENCE_NAMES,
    UNMET_VIOLATION,
    Batch,
    SuspensionProblem,
    evaluate_designs,
    feasibility_of,
    ga_config_of,
    objective_info,
    pareto_design_json,
    pareto_problem,
    pareto_reference,
    reference_gains,
)
from core.optimisation.pareto.run import (
    BatchEvaluator,
    ParetoResult,
    ParetoState,
    pareto_finished,
    run_pareto,
    start_pareto,
    step_pareto,
    summary_of,
)

__all__ = [
    "CONSTRAINT_BASE",
    "DEFAULT_GENERATIONS",
    "FUSED_METRICS",
    "OBJECTIVES",
    "REFERENCE_NAMES",
    "SCENARIOS",
    "SCENARIO_LABELS",
    "STEP_SPECS",
    "UNMET_VIOLATION",
    "Batch",
    "BatchEvaluator",
    "Objective",
    "ObjectiveName",
    "ParetoConfig",
    "ParetoConstraints",
    "ParetoResult",
    "ParetoState",
    "ParetoVariables",
    "StepSpec",
    "SuspensionProblem",
    "default_pareto_scenario",
    "evaluate_designs",
    "feasibility_of",
    "ga_config_of",
    "objective_info",
    "pareto_design_json",
    "pareto_finished",
    "pareto_problem",
    "pareto_reference",
    "reference_gains",
    "run_pareto",
    "start_pareto",
    "step_pareto",
    "summary_of",
]
