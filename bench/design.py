"""Benchmark the FSFB meet-specs search (issue 10).

Run from the repository root::

    python -m bench.design --json

For each vehicle and the paper's specs (and the tight quarter-car specs Mp
10 %, Ts 1 s): the search's wall time, median of ``--repeats``; the
candidates it simulated; whether it met the specs. Baseline measured in the
same run: the same number of candidates designed one by one with
``control.place`` and simulated one by one with ``control.forced_response``
on a sample, scaled to the count (what a MATLAB loop of ``place`` +
``lsim`` would do).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import json
import platform
import statistics
import time
from typing import Any

import control
import numpy as np

from core.design.fsfb_search import place_for_specs
from core.design.spec_check import spec_scenarios
from core.models.params import DesignSpecs
from core.models.presets import PAPER_SPECS
from core.models.roads import road_profile
from core.models.vehicles import VEHICLES

TARGETS = {"quarter-car": 1.0, "half-car": 5.0}


def _naive_per_candidate(vehicle: str, targets: list[complex], sample: int) -> float:
    """Seconds per candidate: control.place + control.forced_response on the 1 m step."""
    m = VEHICLES[vehicle].model()
    sc = spec_scenarios(vehicle)["step"]
    t = np.arange(sc.grid.n_points, dtype=np.float64) * sc.grid.dt_s
    w = road_profile(sc.road, t, m.axle_positions_m)
    ol = np.linalg.eigvals(m.A)
    t0 = time.perf_counter()
    for i in range(sample):
        shift = 1.0 + 0.01 * i
        p = np.array([z * shift if j < 2 else z for j, z in enumerate(sorted(ol, key=abs))])
        p[:2] = [targets[0] * shift, targets[1] * shift]
        try:
            K = np.atleast_2d(control.place(m.A, m.B_u, p))
        except Exception:
            continue
        A = m.A - m.B_u @ K
        B = m.B_w_shifted - m.B_u @ (K @ m.B_wd)
        C = m.C - m.D_u @ K
        D = m.D_w_shifted - m.D_u @ (K @ m.B_wd)
        control.forced_response(control.ss(A, B, C, D), t, w.T)
    return (time.perf_counter() - t0) / sample


def _case(vehicle: str, specs: DesignSpecs, repeats: int, sample: int) -> dict[str, Any]:
    m = VEHICLES[vehicle].model()
    place_for_specs(m, vehicle, specs)  # warm: compiled loops, caches
    times = []
    r = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = place_for_specs(m, vehicle, specs)
        times.append(time.perf_counter() - t0)
    assert r is not None
    naive = _naive_per_candidate(vehicle, r.targets[:2], sample)
    med = statistics.median(times)
    return {
        "vehicle": vehicle,
        "specs": {"overshoot_pct": specs.overshoot_pct, "settling_time_s": specs.settling_time_s},
        "seconds": med,
        "seconds_all": times,
        "evaluated": r.evaluated,
        "meets_specs": r.check.meets_specs,
        "violations": [v.spec for v in r.check.violations],
        "feasible": r.check.feasibility.ok,
        "naive_seconds_per_candidate": naive,
        "naive_seconds_for_same_candidates": naive * r.evaluated,
        "speedup_vs_naive": naive * r.evaluated / med,
        "target_seconds": TARGETS[vehicle],
        "met_target": med <= TARGETS[vehicle],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--sample", type=int, default=10, help="candidates in the naive loop")
    args = ap.parse_args()
    tight = PAPER_SPECS.model_copy(update={"overshoot_pct": 10.0, "settling_time_s": 1.0})
    cases = [
        _case("quarter-car", PAPER_SPECS, args.repeats, args.sample),
        _case("quarter-car", tight, args.repeats, args.sample),
        _case("half-car", PAPER_SPECS, max(1, args.repeats // 2 + 1), max(2, args.sample // 3)),
    ]
    out = {
        "cases": cases,
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
    }
    if not args.json:
        print("FSFB meet-specs search (medians):")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
