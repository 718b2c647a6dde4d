"""A saved design (vehicle, parameters, controller spec) as an exportable description.

The service stores a design as its vehicle, its full resolved parameters,
the controller spec it was asked for and the controller it became (for
state feedback, the gain). :func:`describe_saved` rebuilds it as a
:class:`core.exports.description.DesignDescription` on the scenario its stored metrics
were computed on, the *design scenario*: a 1 m road step on the vehicle's
step grid (for a discrete controller the step that divides its sample
period, :func:`core.output_feedback.designs.sampled_grid`), with the sensor noise of
:data:`core.output_feedback.designs.DEFAULT_NOISE_SEED` for output feedback. The
exports of :func:`core.exports.files.export_design` then print the metrics the
design answer shows.

Which controller: an output-feedback spec (``lqg``, ``static_output``,
``discrete``) is designed again from the spec (deterministic: the same
matrices); an LQR spec too (its ``Q`` and ``R`` go into the MATLAB script);
any other state feedback (pole placement, an explicit gain, a GA job's best)
is its stored gain. The JSON export records, under ``design.request``, the
body of ``POST /api/designs`` that rebuilds the design.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast, get_args

from core.base.errors import DesignError
from core.design.controllers import (
    OUTPUT_FEEDBACK_KINDS,
    LQRSpec,
    OutputFeedbackSpec,
    design_controller,
    gain_controller,
    parse_controller_spec,
)
from core.exports.description import DesignDescription, Scenario, describe
from core.models.loop import ControllerKind, StateFeedback
from core.models.params import StepRoad
from core.models.vehicles import vehicle as vehicle_of_name
from core.output_feedback.designs import DEFAULT_NOISE_SEED, design_output_feedback, sampled_grid
from core.output_feedback.discrete import DiscreteController
from core.output_feedback.lqg import OutputFeedback

__all__ = ["DESIGN_SCENARIO", "describe_saved", "rebuild_controller"]

#: How the design scenario is described to the user.
DESIGN_SCENARIO = "1 m road step on the vehicle's step grid (the stored metrics' scenario)"

_KINDS = set(get_args(ControllerKind))


def rebuild_controller(
    controller_spec: Mapping[str, Any], controller: Mapping[str, Any]
) -> dict[str, Any]:
    """The controller spec that rebuilds a saved design (its own, or its gain).

    A reference to a stored design or a GA job becomes the explicit gain it
    resolved to; an engine spec is kept (a reference to an output-feedback
    design is saved as the spec it resolved to).

    Raises
    ------
    DesignError
        An output-feedback design saved as a bare reference (before its spec
        was kept): its gain alone is not the controller.
    """
    if controller_spec.get("kind") in ("design", "job"):
        kind = controller.get("kind", "lqr")
        if kind in OUTPUT_FEEDBACK_KINDS:
            raise DesignError(
                f"this {kind} design was saved as a reference without its spec; save it again"
            )
        return {"kind": "gain", "K": list(controller["K"]), "origin": kind}
    return dict(controller_spec)


def describe_saved(
    *,
    name: str,
    vehicle: str,
    params: Mapping[str, float],
    controller_spec: Mapping[str, Any],
    controller: Mapping[str, Any],
    max_force_n: float,
    extra: Mapping[str, Any] | None = None,
) -> DesignDescription:
    """The description of a saved design on its design scenario (module docstring).

    Parameters
    ----------
    name, vehicle : str
    params : mapping
        The full resolved parameters stored with the design.
    controller_spec : mapping
        The controller spec it was saved with (``model_dump`` of the request's).
    controller : mapping
        The controller it became (``kind`` and, for state feedback, ``K``).
    max_force_n : float
        The actuator limit the C code saturates at [N].
    extra : mapping, optional
        More provenance for the JSON (``design`` entry).

    Raises
    ------
    EngineError
        The parameters or the spec no longer give a design (for example a
        spec of an older release).
    """
    v = vehicle_of_name(vehicle)
    p = v.params(dict(params))
    model = v.model(p)
    rebuild = rebuild_controller(controller_spec, controller)
    # designed again: output feedback (its matrices) and LQR (its weights); else the gain
    redesign = rebuild.get("kind") in (*OUTPUT_FEEDBACK_KINDS, "lqr")
    spec = parse_controller_spec(rebuild) if redesign else None
    grid = v.step_grid
    seed: int | None = None
    ctrl: StateFeedback | OutputFeedback | DiscreteController
    if isinstance(spec, OutputFeedbackSpec):
        design = design_output_feedback(model, spec)
        ctrl = design.controller
        grid = sampled_grid(spec, grid, given=False)
        seed = DEFAULT_NOISE_SEED
    elif isinstance(spec, LQRSpec):
        ctrl = design_controller(model, spec)
    else:
        kind = controller.get("kind", "lqr")
        origin = cast(ControllerKind, kind if kind in _KINDS else "lqr")
        ctrl = gain_controller(model, controller["K"], origin)
    return describe(
        name,
        model,
        p,
        ctrl,
        Scenario(StepRoad(amplitude_m=1.0), grid, seed),
        max_force_n=max_force_n,
        design={
            "controller_spec": dict(controller_spec),
            "scenario": DESIGN_SCENARIO,
            "request": {
                "name": name,
                "vehicle": vehicle,
                "params": dict(params),
                "controller": rebuild,
            },
            **dict(extra or {}),
        },
    )
