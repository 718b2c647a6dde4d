"""Benchmark the GA-LQR engine against a per-candidate python-control loop.

Run from the repository root::

    python -m bench.ga --json

1. The paper's GA (population 100, 30 generations, quarter-car, 5 s horizon
   on a 1 ms grid) with the batched engine, ``--repeats`` times: median.
2. The per-candidate loop (``control.lqr`` + ``control.forced_response`` +
   metrics, :func:`core.ga_eval.evaluate_reference`) on a sample of the
   same run's candidates, same grid, timed per candidate.
3. The half-car GA (100 x 30, the paper's 60 s bump road).

``speedup`` = naive seconds per candidate x evaluations / ``ga_seconds``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

from core.ga import initial_state, run
from core.ga_config import GAConfig
from core.ga_eval import evaluate, evaluate_reference, problem_for


def _median_seconds(config: GAConfig, repeats: int) -> tuple[float, list[float], int]:
    times = []
    evaluations = 0
    for _ in range(repeats):
        res = run(config)
        times.append(res.seconds)
        evaluations = res.state.evaluations
    return statistics.median(times), times, evaluations


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    ap.add_argument("--repeats", type=int, default=5, help="GA runs to take the median of")
    ap.add_argument("--sample", type=int, default=40, help="candidates timed in the naive loop")
    args = ap.parse_args()

    cfg = GAConfig()
    run(GAConfig(population=10, generations=1))  # warm the caches (problem, imports)
    ga_s, ga_all, evaluations = _median_seconds(cfg, args.repeats)

    state, _ = initial_state(cfg)
    sample = state.population[: args.sample]
    p = problem_for(cfg)
    t0 = time.perf_counter()
    ref = evaluate_reference(p, sample)
    naive_per = (time.perf_counter() - t0) / sample.shape[0]
    batched = evaluate(p, sample)
    agree = float(np.max(np.abs(batched.fitness - ref.fitness) / np.abs(ref.fitness)))

    half = GAConfig(vehicle="half-car")
    run(GAConfig(vehicle="half-car", population=10, generations=1))
    half_s, half_all, half_eval = _median_seconds(half, max(1, args.repeats // 2))

    out = {
        "ga_seconds": ga_s,
        "ga_seconds_all": ga_all,
        "evaluations": evaluations,
        "naive_seconds_per_candidate": naive_per,
        "naive_seconds_for_same_evaluations": naive_per * evaluations,
        "speedup": naive_per * evaluations / ga_s,
        "batched_vs_naive_max_rel_diff": agree,
        "half_car_ga_seconds": half_s,
        "half_car_ga_seconds_all": half_all,
        "half_car_evaluations": half_eval,
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "targets": {"ga_seconds": 0.5, "speedup": 100, "half_car_ga_seconds": 5.0},
    }
    if not args.json:
        print("GA-LQR benchmark (medians):")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
