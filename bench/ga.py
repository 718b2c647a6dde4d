"""Benchmark the GA-LQR evaluation: the fused kernel path near the hardware floor.

Run from the repository root::

    python -m bench.ga --json

1. The paper's GA (population 100, 30 generations, quarter-car, 1 m step, 5 s
   on a 1 ms grid: 2 500 evaluations) with
   :func:`core.optimisation.ga.algorithm.run_ga`, ``--repeats`` times: the median. The
   same GA on the kernel's trajectory path (stored
   trajectories, :func:`core.simulation.evaluation.evaluate` with ``path="trajectory"``),
   interleaved run for run. The per-candidate python-control loop
   (``control.lqr`` + ``control.forced_response`` + the same metrics,
   :func:`core.optimisation.ga.fitness.ga_fitness_reference`) on a sample of the initial
   population, timed per candidate and scaled to the run's evaluations.
2. The half-car GA (100 x 30, the paper's 60 s bump road on the 5 ms grid
   it uses), and the accuracy of that grid: the final population's fitness
   terms on 5 ms against 1 ms.
3. Scaling, quarter-car step on a 1 ms grid: the evaluation (LQR + every
   GA metric) of populations 100, 1 000, 10 000 over horizons 5, 50, 500 s,
   each case in a fresh process: its time, its tracemalloc peak (numpy's
   allocations) and its peak-RSS growth (numba's too); the trajectory path
   where its stored outputs would fit in ``--trajectory-max-samples``.
4. The first evaluation in a new process (numba's compiled loops loaded from
   the on-disk cache), against the second.

Every ratio is of two figures measured in this run. BLAS runs single-threaded,
as in the service's workers.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import platform
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc
from typing import Any

import numpy as np
import numpy.typing as npt

from core.optimisation.ga.algorithm import run_ga
from core.optimisation.ga.config import GAConfig
from core.optimisation.ga.fitness import (
    GAFitness,
    evaluate_genes,
    ga_fitness_reference,
    ga_problem,
)
from core.simulation.evaluation import EvalPath
from core.simulation.scenario import GAScenario

Array = npt.NDArray[np.float64]

#: The issue-16 targets the figures are compared with.
TARGETS = {
    "quarter_car.ga_seconds": 0.2,
    "quarter_car.speedup_vs_naive": 200.0,
    "half_car.ga_seconds": 2.0,
}


def _max_rel(a: GAFitness, b: GAFitness) -> dict[str, float]:
    """Largest relative difference of each fitness term of ``a`` from ``b``.

    Relative to the value, but a value near zero (an overshoot of 1e-12 %) is
    measured against a millionth of the batch's largest; ``inf`` where one is
    finite and the other not.
    """
    out = {"fitness": a.fitness, **a.metrics}
    ref = {"fitness": b.fitness, **b.metrics}
    res: dict[str, float] = {}
    for k, x in out.items():
        y = ref[k]
        fin = np.isfinite(y)
        if not np.array_equal(fin, np.isfinite(x)):
            res[k] = float("inf")
            continue
        if not fin.any():
            res[k] = 0.0
            continue
        mag = np.abs(y[fin])
        scale = np.maximum(mag, max(1e-6 * float(mag.max()), 1e-300))
        res[k] = float(np.max(np.abs(x[fin] - y[fin]) / scale))
    return res


def _ga(cfg: GAConfig, path: EvalPath) -> tuple[float, Array, float]:
    """One GA run on ``path``: seconds, the final population, the best fitness."""
    res = run_ga(cfg, path=path)
    return res.seconds, res.state.population, float(res.state.best_so_far)


def _ga_section(cfg: GAConfig, repeats: int, sample: int) -> dict[str, Any]:
    """The GA on both paths, interleaved (both see the same machine load)."""
    small = cfg.model_copy(update={"population": 10, "generations": 1})
    _ga(small, "fused")
    _ga(small, "trajectory")
    fused, traj = [], []
    best_f = best_t = 0.0
    final = np.empty((0, 5))
    for _ in range(repeats):
        s, final, best_f = _ga(cfg, "fused")
        fused.append(s)
        s, _, best_t = _ga(cfg, "trajectory")
        traj.append(s)
    evaluations = run_ga(cfg).state.evaluations
    p = ga_problem(cfg)
    agree = _max_rel(evaluate_genes(p, final), evaluate_genes(p, final, path="trajectory"))
    out: dict[str, Any] = {
        "evaluations": evaluations,
        "ga_seconds": statistics.median(fused),
        "ga_seconds_all": fused,
        "trajectory_path_ga_seconds": statistics.median(traj),
        "trajectory_path_ga_seconds_all": traj,
        "speedup_vs_trajectory_path": statistics.median(traj) / statistics.median(fused),
        "best_fitness": best_f,
        "best_fitness_trajectory_path": best_t,
        "fused_vs_trajectory_max_rel_diff": agree,
    }
    if sample:
        genes = np.random.default_rng(cfg.seed).uniform(p.lo, p.hi, (sample, p.lo.size))
        t0 = time.perf_counter()
        ref = ga_fitness_reference(p, genes)
        per = (time.perf_counter() - t0) / sample
        out["naive_seconds_per_candidate"] = per
        out["naive_seconds_for_same_evaluations"] = per * evaluations
        out["speedup_vs_naive"] = per * evaluations / out["ga_seconds"]
        out["fused_vs_naive_max_rel_diff"] = _max_rel(evaluate_genes(p, genes), ref)
    return out


def _half_car_accuracy(cfg: GAConfig, genes: Array) -> dict[str, Any]:
    """The fitness terms of ``genes`` on the GA's grid against a 1 ms grid."""
    sc = cfg.effective_scenario
    fine = cfg.model_copy(
        update={"scenario": GAScenario(kind=sc.kind, duration_s=sc.duration_s, dt_s=1e-3)}
    )
    coarse_ev = evaluate_genes(ga_problem(cfg), genes)
    fine_ev = evaluate_genes(ga_problem(fine), genes)
    rank_c = np.argsort(coarse_ev.fitness)
    rank_f = np.argsort(fine_ev.fitness)
    return {
        "grid_dt_s": sc.dt_s,
        "reference_dt_s": 1e-3,
        "candidates": int(genes.shape[0]),
        "max_rel_diff_vs_1ms": _max_rel(coarse_ev, fine_ev),
        "best_candidate_same": bool(rank_c[0] == rank_f[0]),
    }


def scaling_case(N: int, horizon_s: float, path: EvalPath) -> dict[str, Any]:
    """One scaling case in this process: evaluate ``N`` random candidates once.

    Run in a fresh process (``--case``), so the peak RSS is this case's.
    """
    cfg = GAConfig(scenario=GAScenario(kind="step", duration_s=horizon_s, dt_s=1e-3))
    p = ga_problem(cfg)
    genes = np.random.default_rng(N).uniform(p.lo, p.hi, (N, p.lo.size))
    evaluate_genes(p, genes[:2], path=path)  # compiled loops, caches
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    t0 = time.perf_counter()
    ev = evaluate_genes(p, genes, path=path)
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    points = round(horizon_s / 1e-3) + 1
    return {
        "path": path,
        "population": N,
        "horizon_s": horizon_s,
        "points": points,
        "seconds": seconds,
        "ns_per_candidate_sample": seconds / (N * points) * 1e9,
        "tracemalloc_peak_mib": peak / 2**20,
        "rss_growth_mib": max(0, rss1 - rss0) / 1024,  # ru_maxrss is in KiB on Linux
        "feasible": int(np.sum(ev.ok)),
    }


def _subprocess_case(N: int, horizon_s: float, path: EvalPath) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "bench.ga", "--case", str(N), str(horizon_s), path]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    res: dict[str, Any] = json.loads(out)
    return res


def first_call() -> dict[str, float]:
    """The first and second evaluation of a paper-size generation in this process."""
    t0 = time.perf_counter()
    p = ga_problem(GAConfig())
    genes = np.random.default_rng(0).uniform(p.lo, p.hi, (100, p.lo.size))
    t1 = time.perf_counter()
    evaluate_genes(p, genes)
    t2 = time.perf_counter()
    evaluate_genes(p, genes)
    t3 = time.perf_counter()
    return {"problem_seconds": t1 - t0, "first_seconds": t2 - t1, "second_seconds": t3 - t2}


def _linearity(cases: list[dict[str, Any]], key: str) -> dict[str, float]:
    """Spread of ns per candidate-sample over the cases with at least 1e7 of them."""
    big = [c[key] for c in cases if c["population"] * c["points"] >= 1e7]
    if not big:
        return {}
    return {"min": min(big), "median": statistics.median(big), "max": max(big)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    ap.add_argument("--repeats", type=int, default=5, help="GA runs to take the median of")
    ap.add_argument("--sample", type=int, default=40, help="candidates timed in the naive loop")
    ap.add_argument("--populations", type=int, nargs="*", default=[100, 1_000, 10_000])
    ap.add_argument("--horizons", type=float, nargs="*", default=[5.0, 50.0, 500.0])
    ap.add_argument(
        "--trajectory-max-samples",
        type=float,
        default=5e7,
        help="scaling: the trajectory path only where population x points is at most this",
    )
    ap.add_argument("--case", nargs=3, metavar=("N", "HORIZON", "PATH"), help=argparse.SUPPRESS)
    ap.add_argument("--first-call", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        print(json.dumps(scaling_case(int(args.case[0]), float(args.case[1]), args.case[2])))
        return
    if args.first_call:
        print(json.dumps(first_call()))
        return

    cold = json.loads(
        subprocess.run(
            [sys.executable, "-m", "bench.ga", "--first-call"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    )
    quarter = _ga_section(GAConfig(), args.repeats, args.sample)
    half_cfg = GAConfig(vehicle="half-car")
    half = _ga_section(half_cfg, max(1, args.repeats // 2), 0)
    _, final, _ = _ga(half_cfg, "fused")
    half["accuracy"] = _half_car_accuracy(half_cfg, final)
    scaling: list[dict[str, Any]] = []
    for N in args.populations:
        for h in args.horizons:
            scaling.append(_subprocess_case(N, h, "fused"))
            if N * (round(h / 1e-3) + 1) <= args.trajectory_max_samples:
                scaling.append(_subprocess_case(N, h, "trajectory"))
    fused_cases = [c for c in scaling if c["path"] == "fused"]
    out: dict[str, Any] = {
        "quarter_car": quarter,
        "half_car": half,
        "scaling_quarter_car_step_1ms": scaling,
        "scaling_fused_ns_per_candidate_sample": _linearity(fused_cases, "ns_per_candidate_sample"),
        # tracemalloc's peak (numpy's allocations): the peak RSS of a fresh process is
        # set by its imports and numba's loaded loops before the case runs (its growth
        # is 0 at every size here), so it says nothing about the case itself
        "scaling_fused_peak_mib_by_horizon": {
            str(N): [c["tracemalloc_peak_mib"] for c in fused_cases if c["population"] == N]
            for N in args.populations
        },
        "first_call_new_process": cold,
        "targets": TARGETS,
        "met": {
            "quarter_car.ga_seconds": quarter["ga_seconds"] <= TARGETS["quarter_car.ga_seconds"],
            "quarter_car.speedup_vs_naive": quarter.get("speedup_vs_naive", 0.0)
            >= TARGETS["quarter_car.speedup_vs_naive"],
            "half_car.ga_seconds": half["ga_seconds"] <= TARGETS["half_car.ga_seconds"],
        },
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
    }
    if not args.json:
        print("GA evaluation benchmark (medians):")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
