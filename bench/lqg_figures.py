"""Measured figures of the output-feedback engine (not a speed benchmark).

``python -m bench.lqg_figures`` prints JSON: quarter-car step metrics of the
LQR, the LQG on the default sensors (continuous, and sampled at 1 kHz and
200 Hz with one sample of delay) and the margins at the plant input of each
loop, for two LQR weightings.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Literal

import numpy as np

from core.design.methods import design_lqr
from core.models.loop import closed_loop
from core.models.params import StepRoad, TimeGrid
from core.models.presets import PAPER_QUARTER_CAR
from core.models.roads import road_profile
from core.models.vehicles import quarter_car
from core.numerics.foh import foh_trajectories
from core.output_feedback.discrete import design_discrete, sampled_data_response
from core.output_feedback.loop_metrics import scenario_metrics
from core.output_feedback.lqg import design_lqg, static_output_feedback
from core.output_feedback.margins import (
    continuous_loop,
    discrete_loop_transfer,
    loop_margins,
    state_feedback_loop,
)
from core.output_feedback.noisy_response import noisy_output_feedback_response
from core.simulation.evaluation import dc_gain

STEP = StepRoad(amplitude_m=0.1)
GRID = TimeGrid(duration_s=6.0, dt_s=1e-3)
KEYS = (
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "body_position_steady_state_error_pct",
    "force_peak_n",
    "body_accel_rms_m_s2",
    "working_space_peak_m",
)


def _r(x: object) -> object:
    return round(x, 5) if isinstance(x, float) and math.isfinite(x) else x


def main() -> None:
    m = quarter_car(PAPER_QUARTER_CAR)
    out: dict[str, object] = {}
    for label, Q in (
        ("mild Q=diag(1,1,1,0.1) R=1e-8", np.diag([1, 1, 1, 0.1])),
        ("stiff Q=diag(1e5,1e3,1e4,10) R=1e-8", np.diag([1e5, 1e3, 1e4, 10.0])),
    ):
        lqr = design_lqr(m, Q, 1e-8)
        lqg = design_lqg(m, lqr)
        lqg_ltr = design_lqg(m, lqr, force_noise_density=100.0)
        cl = closed_loop(m, lqr.K)
        t = np.arange(GRID.n_points, dtype=np.float64) * GRID.dt_s
        w = road_profile(STEP, t, m.axle_positions_m)
        Y = foh_trajectories(cl.A[None], cl.B[None], cl.C[None], cl.D[None], w, GRID.dt_s)[0]
        ib = m.output_index("body_position")
        res: dict[str, Mapping[str, object]] = {
            "lqr": scenario_metrics(
                t,
                dict(zip(m.output_names, Y, strict=True)),
                step_amplitude_m=0.1,
                body_final_m=float(dc_gain(cl)[ib] @ w[0]),
            )
        }
        res["lqg"] = noisy_output_feedback_response(m, lqg, STEP, GRID, seed=None).metrics
        loops = {
            "lqr": state_feedback_loop(m, lqr.K),
            "lqg": continuous_loop(m, lqg),
            "lqg force noise 100 N/rtHz": continuous_loop(m, lqg_ltr),
            "static": continuous_loop(m, static_output_feedback(m, lqr)),
        }
        methods: tuple[tuple[float, int, Literal["dlqr", "tustin", "zoh"]], ...] = (
            (1000.0, 0, "dlqr"),
            (200.0, 1, "dlqr"),
            (200.0, 1, "tustin"),
            (200.0, 1, "zoh"),
        )
        for fs, d, meth in methods:
            key = f"{meth} {fs:g} Hz delay {d}"
            dc = design_discrete(
                m, lqr, continuous=lqg, sample_rate_hz=fs, delay_samples=d, method=meth
            )
            loops[key] = discrete_loop_transfer(m, dc)
            res[key] = (
                sampled_data_response(m, dc, STEP, GRID, seed=None).metrics
                if dc.stable
                else {"stable": False}
            )
        margins = {}
        for k, L in loops.items():
            mg = loop_margins(L).to_json()
            mg.pop("bode")
            margins[k] = {kk: _r(v) for kk, v in mg.items()}
        out[label] = {
            "step_0.1m": {
                k: {kk: _r(v.get(kk)) for kk in (*KEYS, "stable")} for k, v in res.items()
            },
            "margins": margins,
            "estimator_slowest_pole": _r(float(lqg.kalman.error_poles[0].real)),  # type: ignore[union-attr]
        }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
