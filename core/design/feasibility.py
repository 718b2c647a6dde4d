"""The feasibility verdict of a design: could it be built and run as it stands?

A design can be stable and still not be one an engineer would sign off: it
may ask the actuator for more force than it has, rest on a gain so large or
so ill-conditioned that the poles it promises move with the slightest model
error, or lift a tyre off the road. :func:`assess` answers with one
:class:`Feasibility`: ``ok`` and the list of issues, each with a stable
``code`` and a message that names the number and the limit.

Codes
-----
``unstable``
    A closed-loop pole with ``Re >= 0`` (:func:`core.numerics.stability.is_stable`).
``ill_conditioned``
    The closed loop's eigenvector matrix has a condition number above
    :data:`MAX_EIGENVECTOR_CONDITION` (its poles are then not where they are
    said to be under a relative model error of ``1 / condition``), or the
    closed-loop matrix itself is near singular (above
    :data:`core.models.loop.MAX_CLOSED_LOOP_CONDITION`).
``force_limit``
    The peak actuator force on the spec scenario exceeds ``max_force_n``.
``tyre_lift_off``
    A tyre's dynamic unloading exceeds its static load on the comfort
    scenario (the linear model cannot show it; the real tyre leaves the road).

The verdict is computed on the *spec scenario*, the response the step specs
are defined on (a road step of the vehicle's default grid), from the metrics
of the one evaluation kernel, so the numbers it quotes are the ones the
tables show.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from core.models.loop import MAX_CLOSED_LOOP_CONDITION, closed_loop_matrix
from core.models.model import StateSpaceModel
from core.numerics.stability import is_stable
from core.simulation.evaluation import lift_off_warnings

__all__ = [
    "FEASIBILITY_CODES",
    "MAX_EIGENVECTOR_CONDITION",
    "Feasibility",
    "FeasibilityIssue",
    "assess",
    "closed_loop_conditioning",
]

Array = npt.NDArray[np.float64]

#: Condition number of the closed loop's eigenvector matrix above which its
#: poles are not trusted: a relative model error of 1e-10 could then move them
#: by as much as themselves. The paper's designs are below 2e4 on both vehicles.
MAX_EIGENVECTOR_CONDITION = 1e10

#: Every issue code, in the order they are reported.
FEASIBILITY_CODES = ("unstable", "ill_conditioned", "force_limit", "tyre_lift_off")


@dataclass(frozen=True)
class FeasibilityIssue:
    """One reason a design is not feasible."""

    code: str
    message: str

    def to_json(self) -> dict[str, str]:
        """``{"code", "message"}``."""
        return {"code": self.code, "message": self.message}


@dataclass(frozen=True)
class Feasibility:
    """The verdict: ``ok`` when there is no issue."""

    issues: tuple[FeasibilityIssue, ...] = field(default_factory=tuple)

    @property
    def ok(self) -> bool:
        """No issue."""
        return not self.issues

    @property
    def codes(self) -> tuple[str, ...]:
        """The issues' codes."""
        return tuple(i.code for i in self.issues)

    def to_json(self) -> dict[str, object]:
        """``{"ok": bool, "issues": [{"code", "message"}, ...]}`` (the API's shape)."""
        return {"ok": self.ok, "issues": [i.to_json() for i in self.issues]}


def closed_loop_conditioning(model: StateSpaceModel, K: npt.ArrayLike) -> tuple[float, float]:
    """``(eigenvector condition, matrix condition)`` of ``A - B_u K``.

    Both are ``inf`` for a non-finite or defective closed loop.
    """
    Kr = np.atleast_2d(np.asarray(K, dtype=float))
    Acl = closed_loop_matrix(model, Kr)
    if not np.all(np.isfinite(Acl)):
        return float("inf"), float("inf")
    _, V = np.linalg.eig(Acl)
    with np.errstate(all="ignore"):
        cv = float(np.linalg.cond(V))
        ca = float(np.linalg.cond(Acl))
    return (cv if np.isfinite(cv) else float("inf")), (ca if np.isfinite(ca) else float("inf"))


def assess(
    model: StateSpaceModel,
    K: npt.ArrayLike,
    metrics: Mapping[str, float | None],
    *,
    max_force_n: float,
    poles: Sequence[complex] | npt.NDArray[np.complex128] | None = None,
    road_metrics: Mapping[str, float | None] | None = None,
    controller: str = "the design",
    conditioning: tuple[float, float] | None = None,
) -> Feasibility:
    """The feasibility verdict of the state feedback ``u = -K x`` on ``model``.

    Parameters
    ----------
    model : StateSpaceModel
    K : array_like (1, n)
        The gain (zeros: passive).
    metrics : mapping of str to float or None
        The design's metrics on the spec scenario (one loop's
        :meth:`core.simulation.evaluation.Evaluation.row`): ``force_peak_n`` and the
        tyre-load keys are read.
    max_force_n : float
        The actuator's peak force [N] (``DesignSpecs.max_force_n``).
    poles : sequence of complex, optional
        The closed-loop poles (default: computed).
    road_metrics : mapping, optional
        The metrics tyre lift-off is judged on (default ``metrics``): the
        comfort scenario's, since on a 1 m road step every tyre, even the
        passive one's, would leave the road.
    controller : str
        Named in the messages ("FSFB", "GA-LQR", ...).
    conditioning : tuple of float, optional
        :func:`closed_loop_conditioning` of ``K`` (default: computed).

    Returns
    -------
    Feasibility

    Examples
    --------
    >>> from core.models.presets import PAPER_QUARTER_CAR
    >>> from core.models.vehicles import quarter_car
    >>> m = quarter_car(PAPER_QUARTER_CAR)
    >>> v = assess(m, [[0.0, 0.0, 0.0, 0.0]], {"force_peak_n": 0.0}, max_force_n=2e4)
    >>> v.ok, v.to_json()["issues"]
    (True, [])
    """
    Kr = np.atleast_2d(np.asarray(K, dtype=float))
    issues: list[FeasibilityIssue] = []
    if poles is None:
        Acl = closed_loop_matrix(model, Kr)
        p = np.linalg.eigvals(Acl) if np.all(np.isfinite(Acl)) else np.array([np.nan])
    else:
        p = np.asarray(poles, dtype=complex)
    if not (np.all(np.isfinite(p)) and bool(is_stable(p))):
        worst = p[np.argmax(np.where(np.isfinite(p.real), p.real, np.inf))]
        issues.append(
            FeasibilityIssue(
                "unstable",
                f"{controller}: the closed loop is unstable "
                f"(pole {complex(worst):.4g} has Re >= 0)",
            )
        )
    cv, ca = closed_loop_conditioning(model, Kr) if conditioning is None else conditioning
    if cv > MAX_EIGENVECTOR_CONDITION:
        issues.append(
            FeasibilityIssue(
                "ill_conditioned",
                f"{controller}: the closed loop's eigenvector condition number is {cv:.3g}, above "
                f"{MAX_EIGENVECTOR_CONDITION:.0e}: its poles would move under the smallest model "
                f"error (largest gain entry {float(np.max(np.abs(Kr))):.3g})",
            )
        )
    elif ca > MAX_CLOSED_LOOP_CONDITION:
        issues.append(
            FeasibilityIssue(
                "ill_conditioned",
                f"{controller}: the closed-loop matrix is near singular (condition number "
                f"{ca:.3g}, above {MAX_CLOSED_LOOP_CONDITION:.0e})",
            )
        )
    force = metrics.get("force_peak_n")
    if force is not None and force > max_force_n:
        issues.append(
            FeasibilityIssue(
                "force_limit",
                f"{controller}: peak actuator force {force / 1e3:.4g} kN on the spec scenario "
                f"exceeds max_force_n = {max_force_n / 1e3:.4g} kN",
            )
        )
    issues.extend(
        FeasibilityIssue("tyre_lift_off", f"{controller}: {w}")
        for w in lift_off_warnings(model, dict(metrics if road_metrics is None else road_metrics))
    )
    return Feasibility(tuple(issues))
