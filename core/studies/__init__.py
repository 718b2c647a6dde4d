"""Studies of a design: frequency response, sensitivity, Monte Carlo robustness, actuator
demand and saturation, the comfort report, and the paper's tables (reproduce).

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.studies.actuator import (
    COMPARED_METRICS,
    MAX_FORCE_LIMIT,
    ActuatorDemand,
    SaturatedResponse,
    SaturationReport,
    actuator_demand,
    demand_of_response,
    saturated_response,
    saturation_study,
)
from core.studies.comfort_report import (
    ComfortStudy,
    comfort_study,
    iso_road_grid,
)
from core.studies.frequency import (
    DEFAULT_OUTPUTS,
    FrequencyResponse,
    ModeMark,
    frequency_grid,
    frequency_response,
    road_input_vector,
    transfer_matrix,
)
from core.studies.paper_tables import (
    PAPER_PRINTED,
    Reproduction,
    format_text,
    half_car_row,
    quarter_car_row,
    reproduce,
)
from core.studies.robustness import (
    Histogram,
    MetricStats,
    MonteCarloStudy,
    Uncertainty,
    monte_carlo,
    percentile_with_inf,
    uncertain_parameters,
)
from core.studies.sensitivity import (
    SensitivityCase,
    SensitivitySettings,
    SensitivityStudy,
    TornadoBar,
    sensitivity_scenario,
    sensitivity_study,
)

__all__ = [
    "COMPARED_METRICS",
    "DEFAULT_OUTPUTS",
    "MAX_FORCE_LIMIT",
    "PAPER_PRINTED",
    "ActuatorDemand",
    "ComfortStudy",
    "FrequencyResponse",
    "Histogram",
    "MetricStats",
    "ModeMark",
    "MonteCarloStudy",
    "Reproduction",
    "SaturatedResponse",
    "SaturationReport",
    "SensitivityCase",
    "SensitivitySettings",
    "SensitivityStudy",
    "TornadoBar",
    "Uncertainty",
    "actuator_demand",
    "comfort_study",
    "demand_of_response",
    "format_text",
    "frequency_grid",
    "frequency_response",
    "half_car_row",
    "iso_road_grid",
    "monte_carlo",
    "percentile_with_inf",
    "quarter_car_row",
    "reproduce",
    "road_input_vector",
    "saturated_response",
    "saturation_study",
    "sensitivity_scenario",
    "sensitivity_study",
    "transfer_matrix",
    "uncertain_parameters",
]
