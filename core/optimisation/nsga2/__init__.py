"""NSGA-II as pure steps over a JSON-serialisable state (bit-identical to pymoo's NSGA2).

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.optimisation.nsga2.algorithm import (
    NSGA2Result,
    nsga2_finished,
    run_nsga2,
    space_for,
    start_nsga2,
    step_nsga2,
)
from core.optimisation.nsga2.config import (
    MAX_GENERATIONS,
    MAX_POPULATION,
    MOProblem,
    NSGA2Config,
)
from core.optimisation.nsga2.space import (
    NSGA2Error,
    ProblemOutputError,
    StateError,
    VariableBoundsError,
    VariableSpace,
    decode_floats,
    encode_floats,
    rng_from_json,
    rng_from_state,
    rng_to_json,
)
from core.optimisation.nsga2.state import (
    STATE_VERSION,
    Archive,
    NSGA2State,
    hypervolume,
    reference_point,
    update_archive,
)
from core.optimisation.nsga2.summary import (
    NSGA2GenerationSummary,
    PointSet,
)

__all__ = [
    "MAX_GENERATIONS",
    "MAX_POPULATION",
    "STATE_VERSION",
    "Archive",
    "MOProblem",
    "NSGA2Config",
    "NSGA2Error",
    "NSGA2GenerationSummary",
    "NSGA2Result",
    "NSGA2State",
    "PointSet",
    "ProblemOutputError",
    "StateError",
    "VariableBoundsError",
    "VariableSpace",
    "decode_floats",
    "encode_floats",
    "hypervolume",
    "nsga2_finished",
    "reference_point",
    "rng_from_json",
    "rng_from_state",
    "rng_to_json",
    "run_nsga2",
    "space_for",
    "start_nsga2",
    "step_nsga2",
    "update_archive",
]
