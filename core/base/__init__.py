"""Foundations every layer may use: typed errors, bounded memo caches, numba's decorators.

This is the package's public face: other packages and the service import from here
(the import-linter contracts in pyproject.toml check it).
"""

from __future__ import annotations

from core.base.errors import (
    DesignError,
    EngineError,
    GainError,
    ModelError,
    ParameterError,
    PolePlacementError,
    ScenarioError,
    SimulationError,
    UncontrollableError,
    WeightError,
)
from core.base.jit import (
    jit,
    jit_inline,
)
from core.base.memo import (
    LRU,
    digest,
)

__all__ = [
    "LRU",
    "DesignError",
    "EngineError",
    "GainError",
    "ModelError",
    "ParameterError",
    "PolePlacementError",
    "ScenarioError",
    "SimulationError",
    "UncontrollableError",
    "WeightError",
    "digest",
    "jit",
    "jit_inline",
]
