"""The three "how to add" recipes of docs/contributing.md, each run in a temporary registry.

A metric is one entry of ``core.simulation.metric_registry.METRICS``; a
controller kind is its spec type in ``core.design.controllers.DESIGNERS``
(and ``ControllerSpec``) plus its entry in ``core.design.kinds``; a job kind
is a ``JobKind`` registered in ``app.kinds`` plus its worker functions
(tests/app/test_job_kinds.py). Each
test adds one, uses it through the engine or the service, and removes it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict

from core.design import DESIGNERS, LQRSpec, design_controller
from core.design.kinds import ControllerKindInfo, controller_kinds_json, register_controller_kind
from core.models import (
    PAPER_QUARTER_CAR,
    StateFeedback,
    StepRoad,
    TimeGrid,
    closed_loop,
    quarter_car,
)
from core.simulation import METRICS, MetricInfo, evaluate, register_metric


def test_a_metric_is_one_registry_entry() -> None:
    # the largest signed actuator force on the step (the registry had only |force| peaks);
    # reference: numpy's max of the kept force trajectory, the same samples (1e-12)
    info = MetricInfo(
        key="force_max_n",
        signal="force",
        stat="max",
        unit="n",
        unit_text="N",
        label="Max force",
        description="The largest signed actuator force",
        applies="any",
        output="actuator_force",
    )
    assert info.key not in METRICS
    model = quarter_car(PAPER_QUARTER_CAR)
    K = design_controller(model, LQRSpec(kind="lqr", Q_diag=[100, 1, 62, 1], R=1e-8))
    loop = closed_loop(model, K)
    road, grid = StepRoad(amplitude_m=1.0), TimeGrid(duration_s=2.0, dt_s=1e-3)
    kept = evaluate(model, loop, road, grid, metrics=["force_peak_n"], keep=["actuator_force"])
    want = float(np.max(kept.outputs["actuator_force"][0]))
    evaluate(model, loop, road, grid)  # the metric lists of this model are kept now
    with register_metric(info):
        for path in ("fused", "trajectory"):
            ev = evaluate(model, loop, road, grid, metrics=[info.key], path=path)  # type: ignore[arg-type]
            assert float(ev.values[info.key][0]) == pytest.approx(want, rel=1e-12, abs=1e-9)
            assert info.key in evaluate(model, loop, road, grid).values  # all metrics: it too
    assert info.key not in METRICS
    assert info.key not in evaluate(model, loop, road, grid).values


class _HalfLQRSpec(BaseModel):
    """A test kind: the LQR of the given weights with its gain halved."""

    model_config = ConfigDict(extra="forbid")
    kind: str = "half_lqr"
    Q_diag: list[float]
    R: float


def _design_half_lqr(model: Any, spec: _HalfLQRSpec) -> StateFeedback:
    full = design_controller(model, LQRSpec(kind="lqr", Q_diag=spec.Q_diag, R=spec.R))
    K = full.K / 2
    poles = np.linalg.eigvals(model.A - model.B_u @ K)
    return StateFeedback("lqr", K, np.asarray(poles, dtype=complex))


def test_a_controller_kind_is_a_spec_a_design_method_and_a_listing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # reference: the LQR's gain (python-control's lqr underneath), halved exactly
    monkeypatch.setitem(DESIGNERS, _HalfLQRSpec, _design_half_lqr)
    info = ControllerKindInfo("half_lqr", "½ LQR", "#123456", "state_feedback", "LQR gain / 2")
    model = quarter_car(PAPER_QUARTER_CAR)
    with register_controller_kind(info):
        assert controller_kinds_json()[-1]["key"] == "half_lqr"
        spec = _HalfLQRSpec(Q_diag=[100, 1, 62, 1], R=1e-8)
        half = design_controller(model, spec)
        full = design_controller(model, LQRSpec(kind="lqr", Q_diag=[100, 1, 62, 1], R=1e-8))
        np.testing.assert_array_equal(half.K, full.K / 2)
        assert half.stable
    assert all(k["key"] != "half_lqr" for k in controller_kinds_json())
