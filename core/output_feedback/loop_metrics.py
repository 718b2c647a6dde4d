"""The metrics of a design's scenario, as the exported scripts recompute them.

One small set of the kernel's metrics (:func:`core.simulation.evaluation.reduce_outputs`,
keys of :mod:`core.simulation.metric_registry`), which a script exported by
:mod:`core.exports.description` prints again with plain numpy:

* ``force_peak_n``: ``max |actuator_force|`` [N];
* ``working_space_peak_m``: ``max |working_space|`` (the front one on the
  half-car) [m];
* ``body_accel_rms_m_s2``: RMS of ``body_acceleration`` over the grid,
  trapezoidal rule, ``sqrt(trapz(a^2) / duration)`` [m/s^2];
* ``body_accel_peak_m_s2``: ``max |body_acceleration|`` [m/s^2];
* on a road step only (``None`` otherwise), of ``body_position`` against
  the step height ``h``: ``body_position_overshoot_pct`` (the peak's rise
  above ``h``), ``body_position_settling_time_s`` (last exit from the 2 %
  band around ``h``, interpolated; ``None`` if still outside at the end) and
  ``body_position_steady_state_error_pct`` (``100 |h - y_final| / |h|`` with
  the exact final value).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from core.models.params import CostWeights
from core.simulation.evaluation import finite_or_none, reduce_outputs

__all__ = ["SCENARIO_METRICS", "scenario_metrics"]

Array = npt.NDArray[np.float64]

#: The names, in print order.
SCENARIO_METRICS = (
    "force_peak_n",
    "working_space_peak_m",
    "body_accel_rms_m_s2",
    "body_accel_peak_m_s2",
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "body_position_steady_state_error_pct",
)

_STEP = SCENARIO_METRICS[4:]


def scenario_metrics(
    t: Array,
    outputs: Mapping[str, Array],
    *,
    step_amplitude_m: float | None = None,
    body_final_m: float | None = None,
) -> dict[str, float | None]:
    """The scenario metrics of one response.

    Parameters
    ----------
    t : ndarray, shape (T,)
        Uniform grid [s].
    outputs : mapping of str to ndarray
        At least ``actuator_force``, ``working_space``, ``body_acceleration``
        and ``body_position``.
    step_amplitude_m : float, optional
        The road step height; ``None`` for any other road.
    body_final_m : float, optional
        Exact final body position (required with a step).

    Returns
    -------
    dict
        :data:`SCENARIO_METRICS` to float (``None`` where not applicable).

    Examples
    --------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 11)
    >>> out = {k: np.ones(11) for k in ("actuator_force", "working_space",
    ...        "body_acceleration", "body_position")}
    >>> scenario_metrics(t, out)["body_accel_rms_m_s2"]
    1.0
    """
    step = step_amplitude_m is not None
    if step and body_final_m is None:
        raise ValueError("body_final_m is required with a step road")
    keys = SCENARIO_METRICS if step else SCENARIO_METRICS[:4]
    red = reduce_outputs(
        None,
        keys,
        np.asarray(t, dtype=float),
        {k: np.asarray(v, dtype=float)[None] for k, v in outputs.items()},
        reference=step_amplitude_m,
        final={"body_position": np.array([body_final_m])} if step else None,
        weights=CostWeights(),
    )
    out: dict[str, float | None] = dict.fromkeys(SCENARIO_METRICS)
    out.update({k: finite_or_none(v[0]) for k, v in red.items()})
    return out
