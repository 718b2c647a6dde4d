"""Typed errors of the engine.

Every error subclasses :class:`ValueError`, so callers may catch either the
specific type or ``ValueError``. Messages name the offending field or value
and the limit it broke.
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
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
]


class EngineError(ValueError):
    """Base of the engine's errors: a message, and optionally where the bad input sits.

    Parameters
    ----------
    message : str
        Names the field or value and the limit it broke.
    loc : sequence of str or int, optional
        The field's path in a request (``("controller", "K")``), for a
        service that reports it.
    details : sequence of dict, optional
        Field errors ``{"loc", "msg", "type"}``, when there are several.
    """

    def __init__(
        self,
        message: str,
        *,
        loc: Sequence[str | int] = (),
        details: Sequence[dict[str, object]] = (),
    ) -> None:
        super().__init__(message)
        self.loc: tuple[str | int, ...] = tuple(loc)
        #: Field errors ``{"loc", "msg", "type"}`` (from a pydantic validation).
        self.details: list[dict[str, object]] = [dict(d) for d in details]

    def at(self, *prefix: str | int) -> EngineError:
        """The same error located below ``prefix`` (``("controller",)`` + its own ``loc``)."""
        self.loc = (*prefix, *self.loc)
        for d in self.details:
            d["loc"] = [*prefix, *d.get("loc", [])]  # type: ignore[misc]
        return self


class ModelError(EngineError):
    """A model cannot be built from the given parameters."""


class DesignError(EngineError):
    """A controller cannot be designed as asked."""


class GainError(DesignError):
    """A state-feedback gain of the wrong shape, not finite, or with a singular closed loop."""


class UncontrollableError(DesignError):
    """The plant is not controllable (or not stabilisable) from the actuator."""


class PolePlacementError(DesignError):
    """The requested closed-loop poles cannot be placed."""


class WeightError(DesignError):
    """LQR weights are not admissible (Q not symmetric PSD, R not PD, wrong shape)."""


class ParameterError(ModelError):
    """Vehicle parameters out of their ranges, or unknown (``details`` lists each field)."""


class ScenarioError(EngineError):
    """A simulation scenario (time grid, road input) is not admissible."""


class SimulationError(EngineError):
    """A simulation failed (for example an unstable closed loop overflowed)."""
