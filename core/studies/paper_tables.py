"""Reproduce the paper's tables with our engine, beside the printed values.

The printed values are kept here only to be *shown next to* ours (the
"paper" column) and to explain differences; nothing we output is copied
from them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.design.methods import design_place, passive
from core.models.loop import StateFeedback, closed_loop_matrix
from core.models.model import (
    StateSpaceModel,
    controllability,
    modes,
    observability,
    transfer_function,
)
from core.models.params import CostWeights, StepRoad, TimeGrid
from core.models.presets import (
    PAPER_BUMP_ROAD,
    PAPER_FSFB_POLES,
    PAPER_HALF_CAR,
    PAPER_QUARTER_CAR,
    PAPER_ROAD_DURATION_S,
)
from core.models.vehicles import HALF_CAR, quarter_car
from core.models.vehicles import half_car as build_half_car
from core.optimisation.ga.algorithm import GAGenerationSummary, run_ga
from core.optimisation.ga.config import GAConfig
from core.simulation.response import Response, simulate

__all__ = [
    "PAPER_PRINTED",
    "Reproduction",
    "format_text",
    "half_car_row",
    "quarter_car_row",
    "reproduce",
]

#: The paper's printed numbers, for side-by-side display only.
PAPER_PRINTED: dict[str, Any] = {
    "eq20_num": [24.13, 7062.0, 20830.0],
    "eq20_den": [1.0, 50.69, 1732.0, 7062.0, 20830.0],
    # the paper's Mp and Ts are MATLAB stepinfo values: relative to the final value
    "table3": {
        "open_loop": {
            "cost_j_s": None,
            "body_position_overshoot_final_pct": 29.429,
            "body_position_settling_time_final_s": 1.97,
        },
        "fsfb": {
            "cost_j_s": 204.0,
            "body_position_overshoot_final_pct": 24.74,
            "body_position_settling_time_final_s": 1.79,
        },
        "ga_lqr": {
            "cost_j_s": 161.0,
            "body_position_overshoot_final_pct": 22.69,
            "body_position_settling_time_final_s": 1.69,
        },
    },
    # V_CG likelier an RMS, the pitch a peak (paper-notes 15)
    "table6": {
        "passive": {"body_velocity_rms_m_s": 0.61, "pitch_peak_deg": 8.2},
        "ga_lqr": {"body_velocity_rms_m_s": 0.59, "pitch_peak_deg": 7.3},
    },
}

METRIC_KEYS = (
    "body_position_overshoot_pct",
    "body_position_overshoot_final_pct",
    "body_position_settling_time_s",
    "body_position_settling_time_final_s",
    "body_position_rise_time_s",
    "body_position_peak_m",
    "body_position_steady_state_error_pct",
    "cost_j_s",
    "body_accel_peak_m_s2",
    "body_accel_rms_m_s2",
    "body_accel_wk_rms_m_s2",
    "working_space_peak_m",
    "force_peak_n",
)
HALF_KEYS = (
    "body_velocity_peak_m_s",
    "body_velocity_rms_m_s",
    "pitch_peak_deg",
    "pitch_rms_deg",
    "cost_j_s",
    "working_space_peak_m",
    "force_peak_n",
)

#: The paper's step test: unit road step, 5 s on a 1 ms grid.
STEP_GRID = TimeGrid(duration_s=5.0, dt_s=1e-3)
#: Table 5: 60 s; 1 ms grid.
ROAD_GRID = TimeGrid(duration_s=PAPER_ROAD_DURATION_S, dt_s=1e-3)


@dataclass
class Reproduction:
    """Our numbers for the paper's tables, and one line per difference."""

    transfer_function: dict[str, list[float]]
    quarter_car: dict[str, dict[str, Any]]
    half_car: dict[str, dict[str, Any]]
    model: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    ga_history: list[dict[str, float]] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` form (keys as in issue 2, plus ``paper`` and ``notes``)."""
        return {
            "transfer_function": self.transfer_function,
            "quarter_car": self.quarter_car,
            "half_car": self.half_car,
            "model": self.model,
            "ga_history": self.ga_history,
            "paper": PAPER_PRINTED,
            "notes": self.notes,
        }


def _pick(r: Response, keys: tuple[str, ...], controller: StateFeedback) -> dict[str, Any]:
    out: dict[str, Any] = {k: r.metrics.get(k) for k in keys}
    out["closed_loop_poles"] = [
        [float(p.real), float(p.imag)] for p in controller.closed_loop_poles
    ]
    return out


def quarter_car_row(
    controller: StateFeedback, weights: CostWeights | None = None
) -> dict[str, Any]:
    """Table 3 metrics of one quarter-car controller on the paper's unit step."""
    m = quarter_car(PAPER_QUARTER_CAR)
    r = simulate(m, controller, StepRoad(amplitude_m=1.0), STEP_GRID, weights=weights)
    return _pick(r, METRIC_KEYS, controller)


def half_car_row(controller: StateFeedback) -> dict[str, Any]:
    """Table 6 metrics of one half-car controller on the paper's bump road."""
    m = build_half_car(PAPER_HALF_CAR)
    return _pick(simulate(m, controller, PAPER_BUMP_ROAD, ROAD_GRID), HALF_KEYS, controller)


def _ga_controller(model: StateSpaceModel, summary: GAGenerationSummary) -> StateFeedback:
    K = np.array([summary.best_gain])
    poles = np.asarray(np.linalg.eigvals(closed_loop_matrix(model, K)), dtype=complex)
    return StateFeedback("ga_lqr", K, np.sort_complex(poles))


def reproduce(*, seed: int = 0) -> Reproduction:
    """Compute eq. (20), Table 3, Table 6 and the GA convergence (Fig. 4).

    The GA-LQR rows come from the paper's GA (Table 1 settings, ``seed``) on
    each vehicle; the best gain is then simulated like the other rows.
    """
    q = quarter_car(PAPER_QUARTER_CAR)
    h = build_half_car(PAPER_HALF_CAR)
    num, den = transfer_function(q)
    fsfb = design_place(q, PAPER_FSFB_POLES)
    qc = {"open_loop": quarter_car_row(passive(q)), "fsfb": quarter_car_row(fsfb)}
    qc["fsfb"]["gain_k"] = fsfb.K[0].tolist()
    ga_q = run_ga(GAConfig(seed=seed))
    qc["ga_lqr"] = quarter_car_row(_ga_controller(q, ga_q.best))
    qc["ga_lqr"]["gain_k"] = ga_q.best.best_gain
    qc["ga_lqr"]["genes"] = ga_q.best.best_genes
    hc = {"passive": half_car_row(passive(h))}
    ga_h = run_ga(GAConfig(vehicle=HALF_CAR, seed=seed))
    hc["ga_lqr"] = half_car_row(_ga_controller(h, ga_h.best))
    hc["ga_lqr"]["gain_k"] = ga_h.best.best_gain
    hc["ga_lqr"]["genes"] = ga_h.best.best_genes
    history = [
        {"generation": g.generation, "best": g.best_fitness, "mean": g.mean_fitness}
        for g in ga_q.history
    ]
    ctrb_h = controllability(h)
    notes = [
        "eq. (20): ours is derived from eqs. (1)-(2) with the tyre damper on velocities; "
        "the paper prints 4 significant digits.",
        "Table 3 FSFB: simulated with the paper's explicit poles; the zeros of the road-to-body "
        "path and the steady-state error of absolute-position feedback change Mp and Ts from "
        "what eqs. (7)-(8) predict (paper-notes 4), so ours differ from the printed row.",
        "Table 3 J: the paper's scaling is unstated (paper-notes 11); ours uses the fixed "
        "evaluation weights of CostWeights (Bryson: 10 kN, 1 m, 1 m/s), J in seconds.",
        "Table 3 X1, X2: not reproducible as printed (peak or RMS unstated, paper-notes 11); "
        "we report body_position_peak_m and body_accel_peak_m_s2 / body_accel_rms_m_s2.",
        "Table 6: depends on values the paper leaves out (rear tyres, bogie pivot; "
        "paper-notes 13, README 'Model assumptions'): a qualitative target. The paper's V_CG "
        "is likelier an RMS (ours over 60 s), its pitch a peak.",
        f"half-car: {14 - ctrb_h.rank} mode(s) not controllable from the front actuator at "
        f"tolerance {ctrb_h.tolerance:g} (PBH margin {ctrb_h.margin:.1e}): the antisymmetric "
        "bogie axle hop; stable, so LQR still applies.",
    ]
    model_info = {
        "quarter_car": {
            "modes": [_mode(md) for md in modes(q)],
            "controllable": controllability(q).full_rank,
            "observable_from_body_position": observability(q).full_rank,
        },
        "half_car": {
            "modes": [_mode(md) for md in modes(h)],
            "controllable_rank": ctrb_h.rank,
            "observable_from_body_position": observability(h).full_rank,
        },
    }
    notes.append(
        "GA-LQR: our GA with Table 1 settings, Bryson gene scaling and the documented "
        "scenario (README 'GA-LQR'). The paper's Mp and Ts are relative to each response's "
        "own final value (MATLAB stepinfo; ours beside them); FSFB's 11 % steady-state "
        "error lowers that Mp: against the road step, our spec definition "
        "(body_position_overshoot_pct), FSFB overshoots far more than GA-LQR and never "
        "settles within 2 % of the step."
    )
    notes.append(
        "Table 6 GA-LQR: on 0.3 m bumps no controller meets the paper's F1/F2 limits "
        "(made for comfort, not for bumps this size); the GA trades them against J."
    )
    return Reproduction(
        transfer_function={"num": [float(x) for x in num], "den": [float(x) for x in den]},
        quarter_car=qc,
        half_car=hc,
        model=model_info,
        notes=notes,
        ga_history=history,
    )


def _mode(md: Any) -> dict[str, Any]:
    return {
        "frequency_hz": md.frequency_hz,
        "damping_ratio": md.damping_ratio,
        "label": md.label,
        "pole": [md.pole.real, md.pole.imag],
    }


def format_text(rep: Reproduction) -> str:
    """Human-readable tables: ours beside the paper's printed values."""
    P = PAPER_PRINTED
    lines = ["Eq. (20) road -> body position, ours (paper):"]
    for key in ("num", "den"):
        pairs = zip(rep.transfer_function[key], P[f"eq20_{key}"], strict=True)
        lines.append(f"  {key}: " + ", ".join(f"{a:.4g} ({b:g})" for a, b in pairs))
    lines.append("")
    lines.append("Table 3, quarter-car unit road step, ours (paper):")
    head = ("model", "J [s]", "Mp % stepinfo", "Ts [s] stepinfo", "Mp vs step", "ess %", "peak Z2")
    lines.append("  {:<10} {:>16} {:>16} {:>16} {:>10} {:>8} {:>8}".format(*head))
    names = {"open_loop": "Open-loop", "fsfb": "FSFB", "ga_lqr": "GA-LQR"}
    for key, row in rep.quarter_car.items():
        pp = P["table3"].get(key, {})
        mp, ts = "body_position_overshoot_final_pct", "body_position_settling_time_final_s"
        lines.append(
            f"  {names.get(key, key):<10} {_pair(row['cost_j_s'], pp.get('cost_j_s')):>16} "
            f"{_pair(row[mp], pp.get(mp)):>16} {_pair(row[ts], pp.get(ts)):>16} "
            f"{_fmt(row['body_position_overshoot_pct']):>10} "
            f"{_fmt(row['body_position_steady_state_error_pct']):>8} "
            f"{_fmt(row['body_position_peak_m']):>8}"
        )
    lines.append("")
    lines.append("Table 6, half-car on the bump road (60 s), ours (paper):")
    head6 = ("model", "V_CG rms", "V_CG peak", "pitch peak deg", "pitch rms")
    lines.append("  {:<10} {:>16} {:>10} {:>16} {:>10}".format(*head6))
    for key, row in rep.half_car.items():
        pp = P["table6"].get(key, {})
        v_rms = _pair(row["body_velocity_rms_m_s"], pp.get("body_velocity_rms_m_s"))
        pitch = _pair(row["pitch_peak_deg"], pp.get("pitch_peak_deg"))
        lines.append(
            f"  {names.get(key, key.capitalize()):<10} {v_rms:>16} "
            f"{_fmt(row['body_velocity_peak_m_s']):>10} {pitch:>16} "
            f"{_fmt(row['pitch_rms_deg']):>10}"
        )
    if rep.ga_history:
        lines.append("")
        lines.append("Fig. 4, GA-LQR convergence (quarter-car), best / mean fitness:")
        for h in rep.ga_history:
            if h["generation"] % 5 == 0 or h["generation"] == rep.ga_history[-1]["generation"]:
                lines.append(f"  gen {h['generation']:>3}: {h['best']:.5g} / {h['mean']:.5g}")
    lines.append("")
    lines.append("Why ours differ:")
    lines.extend(f"  - {n}" for n in rep.notes)
    return "\n".join(lines)


def _fmt(x: float | None) -> str:
    if x is None:
        return "-"
    return "0" if abs(x) < 1e-9 else f"{x:.4g}"


def _pair(ours: float | None, paper: float | None) -> str:
    return f"{_fmt(ours)} ({'-' if paper is None else f'{paper:g}'})"
