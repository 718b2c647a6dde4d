"""Typed errors of the engine.

Every error subclasses :class:`ValueError`, so callers may catch either the
specific type or ``ValueError``. Messages name the offending field or value
and the limit it broke.
"""

from __future__ import annotations

__all__ = [
    "DesignError",
    "ModelError",
    "PolePlacementError",
    "ScenarioError",
    "SimulationError",
    "UncontrollableError",
    "WeightError",
]


class ModelError(ValueError):
    """A model cannot be built from the given parameters."""


class DesignError(ValueError):
    """A controller cannot be designed as asked."""


class UncontrollableError(DesignError):
    """The plant is not controllable (or not stabilisable) from the actuator."""


class PolePlacementError(DesignError):
    """The requested closed-loop poles cannot be placed."""


class WeightError(DesignError):
    """LQR weights are not admissible (Q not symmetric PSD, R not PD, wrong shape)."""


class ScenarioError(ValueError):
    """A simulation scenario (time grid, road input) is not admissible."""


class SimulationError(ValueError):
    """A simulation failed (for example an unstable closed loop overflowed)."""
