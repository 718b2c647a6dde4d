"""Benchmark the multi-objective (NSGA-II) suspension design against a per-candidate loop.

Run from the repository root::

    python -m bench.pareto --json

For each vehicle, population 100 and 50 generations (5 100 evaluations) on
the default scenario (ISO 8608 class C, 20 m/s, 300 m, 5 ms grid; comfort
against travel, stability and force constraints):

1. the whole run (:func:`core.optimisation.pareto.run.run_pareto`: NSGA-II steps, the batched
   Riccati solves and fused kernel passes, the per-generation summaries with
   their feasibility verdicts), ``--repeats`` times after one warm-up: the
   median;
2. the same evaluations one candidate at a time with python-control
   (``control.lqr`` + ``control.forced_response`` through the kernel's
   trajectory path, :func:`core.optimisation.pareto.problem.pareto_reference`) on ``--sample``
   candidates of the initial population, timed per candidate and scaled to
   the run's evaluations; the ratio is the speedup. The two are also
   compared on those candidates (largest relative difference of any metric).

BLAS runs single-threaded, as in the service's workers. Every ratio is of
two figures measured in this run.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import platform
import statistics
import time
from typing import Any

import numpy as np

from core.optimisation.pareto.config import ParetoConfig
from core.optimisation.pareto.problem import pareto_problem, pareto_reference
from core.optimisation.pareto.run import run_pareto

#: The issue-12 targets: seconds for 100 x 50 on the default road.
TARGETS = {"quarter_car.run_seconds": 3.0, "half_car.run_seconds": 20.0}


def _max_rel(a: np.ndarray, b: np.ndarray) -> float:
    """Largest relative difference where both are finite (``inf`` if finiteness differs)."""
    fa, fb = np.isfinite(a), np.isfinite(b)
    if not np.array_equal(fa, fb):
        return float("inf")
    if not fb.any():
        return 0.0
    scale = np.maximum(np.abs(b[fb]), 1e-300)
    return float(np.max(np.abs(a[fb] - b[fb]) / scale))


def section(cfg: ParetoConfig, repeats: int, sample: int) -> dict[str, Any]:
    """The run's median time, and the per-candidate python-control loop for the same work."""
    run_pareto(
        cfg.model_copy(update={"population": 10, "generations": 1})
    )  # compiled loops, caches
    seconds = []
    res = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = run_pareto(cfg)
        seconds.append(time.perf_counter() - t0)
    assert res is not None
    evaluations = int(res.last["evaluations"])
    out: dict[str, Any] = {
        "vehicle": cfg.vehicle,
        "population": cfg.population,
        "generations": cfg.generations,
        "objectives": list(cfg.objectives),
        "grid": pareto_problem(cfg).grid.model_dump(),
        "evaluations": evaluations,
        "run_seconds": statistics.median(seconds),
        "run_seconds_all": seconds,
        "front_size": len(res.last["front"]),
        "hypervolume": res.last["hypervolume"],
    }
    if sample:
        p = pareto_problem(cfg)
        X = np.array(res.state.nsga2.X[:sample])
        t0 = time.perf_counter()
        slow = pareto_reference(p, X)
        per = (time.perf_counter() - t0) / X.shape[0]
        fast = p.evaluate_batch(X)
        out["naive_seconds_per_candidate"] = per
        out["naive_seconds_for_same_evaluations"] = per * evaluations
        out["speedup_vs_naive"] = per * evaluations / out["run_seconds"]
        out["batched_vs_naive_max_rel_diff"] = _max_rel(fast.metrics, slow.metrics)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    ap.add_argument("--repeats", type=int, default=5, help="runs to take the median of")
    ap.add_argument("--sample", type=int, default=20, help="candidates timed in the naive loop")
    args = ap.parse_args()
    quarter = section(ParetoConfig(), args.repeats, args.sample)
    half = section(ParetoConfig(vehicle="half-car"), max(1, args.repeats // 2 + 1), args.sample)
    out: dict[str, Any] = {
        "quarter_car": quarter,
        "half_car": half,
        "targets": TARGETS,
        "met": {
            "quarter_car.run_seconds": quarter["run_seconds"] <= TARGETS["quarter_car.run_seconds"],
            "half_car.run_seconds": half["run_seconds"] <= TARGETS["half_car.run_seconds"],
        },
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
    }
    if not args.json:
        print("NSGA-II suspension design benchmark (medians):")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
