"""Controllers that read sensors, not the state: the Kalman filter, LQG and static output
feedback, discrete-time controllers and the sampled-data loop, margins, noisy simulation.

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.output_feedback.designs import (
    LABELS,
    OutputFeedbackDesign,
    OutputFeedbackRun,
    assess_design,
    design_output_feedback,
    design_report,
    loop_transfer,
    margins_of,
    output_feedback_response,
    sampled_dt,
    sampled_grid,
)
from core.output_feedback.discrete import (
    DEFAULT_DELAY_SAMPLES,
    DEFAULT_SAMPLE_RATE_HZ,
    DiscreteController,
    DiscreteMethod,
    SampledLaw,
    SampledResponse,
    design_discrete,
    discrete_cost,
    discrete_loop,
    sampled_data_response,
    sampled_steady_state,
    zoh,
)
from core.output_feedback.estimation import (
    DetectabilityError,
    DetectabilityReport,
    EstimatorError,
    EstimatorModel,
    KalmanFilter,
    discrete_kalman,
    discrete_noise,
    estimator_model,
    kalman,
    pbh_detectability,
)
from core.output_feedback.loop_metrics import (
    SCENARIO_METRICS,
    scenario_metrics,
)
from core.output_feedback.lqg import (
    OutputFeedback,
    OutputFeedbackLoop,
    design_lqg,
    output_feedback_loop,
    static_output_feedback,
)
from core.output_feedback.margins import (
    LoopMargins,
    LoopTransfer,
    continuous_loop,
    delayed,
    discrete_loop_transfer,
    discrete_state_feedback_loop,
    loop_margins,
    state_feedback_loop,
    whole_sample_delay_margin,
)
from core.output_feedback.noisy_response import (
    OutputFeedbackResponse,
    noise_samples,
    noisy_loop_response,
    noisy_output_feedback_response,
    road_slope,
)
from core.output_feedback.sampled_run import (
    run_law,
)

__all__ = [
    "DEFAULT_DELAY_SAMPLES",
    "DEFAULT_SAMPLE_RATE_HZ",
    "LABELS",
    "SCENARIO_METRICS",
    "DetectabilityError",
    "DetectabilityReport",
    "DiscreteController",
    "DiscreteMethod",
    "EstimatorError",
    "EstimatorModel",
    "KalmanFilter",
    "LoopMargins",
    "LoopTransfer",
    "OutputFeedback",
    "OutputFeedbackDesign",
    "OutputFeedbackLoop",
    "OutputFeedbackResponse",
    "OutputFeedbackRun",
    "SampledLaw",
    "SampledResponse",
    "assess_design",
    "continuous_loop",
    "delayed",
    "design_discrete",
    "design_lqg",
    "design_output_feedback",
    "design_report",
    "discrete_cost",
    "discrete_kalman",
    "discrete_loop",
    "discrete_loop_transfer",
    "discrete_noise",
    "discrete_state_feedback_loop",
    "estimator_model",
    "kalman",
    "loop_margins",
    "loop_transfer",
    "margins_of",
    "noise_samples",
    "noisy_loop_response",
    "noisy_output_feedback_response",
    "output_feedback_loop",
    "output_feedback_response",
    "pbh_detectability",
    "road_slope",
    "run_law",
    "sampled_data_response",
    "sampled_dt",
    "sampled_grid",
    "sampled_steady_state",
    "scenario_metrics",
    "state_feedback_loop",
    "static_output_feedback",
    "whole_sample_delay_margin",
    "zoh",
]
