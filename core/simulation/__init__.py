"""Simulating a loop on a scenario: the evaluation kernel (fused and trajectory paths),
the metric registry, ISO 2631 comfort weighting, one design's response, scenarios and
the thinning of series for plots.

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.simulation.comfort import (
    COMFORT_BANDS,
    WK,
    ComfortBand,
    ComfortReport,
    WkParameters,
    comfort_bands,
    comfort_metrics,
    crest_factor,
    mtvv,
    running_rms,
    vdv,
    weight_wk,
    weighted_rms,
    wk_magnitude,
    wk_response,
    wk_state_space,
    wk_weighted_output,
)
from core.simulation.decimate import (
    MIN_POINTS,
    minmax_indices,
)
from core.simulation.evaluation import (
    COST_OUTPUTS,
    SETTLING_BAND,
    SINGLE_LOOP_PATH,
    EvalPath,
    Evaluation,
    Simulator,
    cost_weight_vector,
    dc_gain,
    evaluate,
    evaluate_columns,
    finite_or_none,
    lift_off_warnings,
    reduce_outputs,
    time_axis,
)
from core.simulation.fused import (
    SimStats,
    fused_statistics,
    warm_up_fused,
)
from core.simulation.metric_registry import (
    METRICS,
    SIGNALS,
    STUDY_METRICS,
    MetricInfo,
    Signal,
    metric,
    metrics_for_outputs,
    register_metric,
)
from core.simulation.response import (
    Response,
    simulate,
)
from core.simulation.scenario import (
    GAScenario,
    RoadSpec,
    Scenario,
    ScenarioSpec,
    vehicle_scenario,
)

__all__ = [
    "COMFORT_BANDS",
    "COST_OUTPUTS",
    "METRICS",
    "MIN_POINTS",
    "SETTLING_BAND",
    "SIGNALS",
    "SINGLE_LOOP_PATH",
    "STUDY_METRICS",
    "WK",
    "ComfortBand",
    "ComfortReport",
    "EvalPath",
    "Evaluation",
    "GAScenario",
    "MetricInfo",
    "Response",
    "RoadSpec",
    "Scenario",
    "ScenarioSpec",
    "Signal",
    "SimStats",
    "Simulator",
    "WkParameters",
    "comfort_bands",
    "comfort_metrics",
    "cost_weight_vector",
    "crest_factor",
    "dc_gain",
    "evaluate",
    "evaluate_columns",
    "finite_or_none",
    "fused_statistics",
    "lift_off_warnings",
    "metric",
    "metrics_for_outputs",
    "minmax_indices",
    "mtvv",
    "reduce_outputs",
    "register_metric",
    "running_rms",
    "simulate",
    "time_axis",
    "vdv",
    "vehicle_scenario",
    "warm_up_fused",
    "weight_wk",
    "weighted_rms",
    "wk_magnitude",
    "wk_response",
    "wk_state_space",
    "wk_weighted_output",
]
