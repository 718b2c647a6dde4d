"""Benchmark the analysis tools against a per-sample python-control loop.

Run from the repository root::

    python -m bench.analysis --json

For the quarter-car (the paper's FSFB poles) and the half-car (an LQR on
the front corner, Bryson-scaled), each on its default 1 m step
(:func:`core.studies.sensitivity.sensitivity_scenario`):

1. the default one-at-a-time sensitivity study (-20, -10, +10, +20 % on
   every mass, stiffness, damping and gain entry), ``--repeats`` times: median;
2. a 1000-sample Monte Carlo study (default spreads), median;
3. the baseline measured in the same run: the same cases one at a time,
   each model rebuilt with :func:`core.models.model.quarter_car` / ``half_car``,
   simulated with ``control.forced_response`` and scored with the same
   metrics (Lyapunov cost by ``scipy.linalg.solve_continuous_lyapunov``),
   on a small sample, extrapolated to the study's size.

``speedup`` = baseline seconds per case x cases / batched seconds. The
baseline's metrics are compared with the batched ones on the sample
(``max_rel_diff``).

BLAS runs on one thread by default (``--blas-threads``, both paths): on a
busy 2-core machine OpenBLAS's thread hand-offs on the many small products
made the batched quarter-car study 30x slower and its timings erratic.
``--blas-threads 0`` keeps the library's default.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable

import control
import numpy as np
from scipy import linalg

from core.design.methods import design_lqr, design_place
from core.models.params import CostWeights, StepRoad
from core.models.presets import PAPER_FSFB_POLES, PAPER_HALF_CAR, PAPER_QUARTER_CAR
from core.models.roads import road_profile
from core.models.vehicles import Params, build_model, half_car, quarter_car
from core.numerics.statistics import rms
from core.simulation.evaluation import COST_OUTPUTS, _step_metrics, cost_weight_vector
from core.studies.robustness import Uncertainty, monte_carlo
from core.studies.sensitivity import sensitivity_scenario, sensitivity_study

Array = np.ndarray
COMPARED = (
    "body_position_overshoot_pct",
    "body_position_settling_time_s",
    "cost_j_s",
    "body_accel_rms_m_s2",
    "working_space_peak_m",
)


def _median(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def _naive_case(params: Params, update: dict[str, float], K: Array) -> dict[str, float]:
    """One case the slow way: rebuild, python-control simulation, metrics."""
    road, grid = sensitivity_scenario(params)
    assert isinstance(road, StepRoad)
    m = build_model(params.model_copy(update=update))
    Ka = np.atleast_2d(K)
    KE = Ka @ m.B_wd
    A = m.A - m.B_u @ Ka
    B = m.B_w_shifted - m.B_u @ KE
    C = m.C - m.D_u @ Ka
    D = m.D_w_shifted - m.D_u @ KE
    t = np.asarray(np.arange(grid.n_points) * grid.dt_s, dtype=np.float64)
    w = road_profile(road, t, m.axle_positions_m)
    Y = control.forced_response(control.ss(A, B, C, D), t, w.T).outputs
    ib = m.output_index("body_position")
    yf = (D - C @ np.linalg.solve(A, B)) @ w[0]
    keys = {"body_position_overshoot_pct", "body_position_settling_time_s"}
    sm = _step_metrics(t, Y[ib][None], yf[[ib]], road.amplitude_m, keys)
    rows = [m.output_index(n) for n in COST_OUTPUTS]
    wv = cost_weight_vector(CostWeights())
    Qc = C[rows].T @ np.diag(wv) @ C[rows]
    P = linalg.solve_continuous_lyapunov(A.T, -Qc)
    e0 = np.linalg.solve(A, B @ w[0])
    return {
        "body_position_overshoot_pct": float(sm["body_position_overshoot_pct"][0]),
        "body_position_settling_time_s": float(sm["body_position_settling_time_s"][0]),
        "cost_j_s": float(e0 @ P @ e0),
        "body_accel_rms_m_s2": float(rms(Y[m.output_index("body_acceleration")], grid.dt_s)),
        "working_space_peak_m": float(np.max(np.abs(Y[m.output_index("working_space")]))),
    }


def _rel_diff(a: dict[str, float | None], b: dict[str, float]) -> float:
    out = 0.0
    for k in COMPARED:
        x, y = a[k], b[k]
        if x is None or not np.isfinite(y):
            continue
        out = max(out, abs(x - y) / max(abs(y), 1e-12))
    return out


def _bench_vehicle(
    params: Params, K: Array, repeats: int, sample: int, n_mc: int
) -> dict[str, object]:
    sens = sensitivity_study(params, K)  # warm-up, and the cases for the baseline
    sens_s, sens_all = _median(lambda: sensitivity_study(params, K), repeats)
    n_runs = 1 + len(sens.cases)

    # baseline on the first `sample` cases of the same study
    cases = sens.cases[:sample]
    t0 = time.perf_counter()
    naive = []
    for c in cases:
        if c.group == "plant":
            naive.append(_naive_case(params, {c.parameter: c.value}, K))
        else:
            Kc = np.array(K, dtype=float).reshape(1, -1).copy()
            i = [f"K[{s}]" for s in build_model(params).state_names].index(c.parameter)
            Kc[0, i] = c.value
            naive.append(_naive_case(params, {}, Kc))
    sens_naive_per = (time.perf_counter() - t0) / len(cases)
    sens_diff = max(_rel_diff(c.metrics, r) for c, r in zip(cases, naive, strict=True))

    u = Uncertainty(n_samples=n_mc)
    mc = monte_carlo(params, K, uncertainty=u)
    mc_s, mc_all = _median(lambda: monte_carlo(params, K, uncertainty=u), repeats)
    t0 = time.perf_counter()
    naive = []
    for i in range(sample):
        upd = {n: float(mc.factors[i, j] * getattr(params, n)) for j, n in enumerate(mc.parameters)}
        naive.append(_naive_case(params, upd, K))
    mc_naive_per = (time.perf_counter() - t0) / sample
    mc_diff = max(
        _rel_diff({k: float(mc.values[k][i]) for k in COMPARED}, r) for i, r in enumerate(naive)
    )
    return {
        "sensitivity": {
            "runs": n_runs,
            "seconds": sens_s,
            "seconds_all": sens_all,
            "naive_seconds_per_run": sens_naive_per,
            "naive_seconds_extrapolated": sens_naive_per * n_runs,
            "speedup": sens_naive_per * n_runs / sens_s,
            "naive_sample": len(cases),
            "batched_vs_naive_max_rel_diff": sens_diff,
        },
        "monte_carlo": {
            "samples": n_mc,
            "seconds": mc_s,
            "seconds_all": mc_all,
            "fraction_stable": mc.fraction_stable,
            "naive_seconds_per_sample": mc_naive_per,
            "naive_seconds_extrapolated": mc_naive_per * (n_mc + 1),
            "speedup": mc_naive_per * (n_mc + 1) / mc_s,
            "naive_sample": sample,
            "batched_vs_naive_max_rel_diff": mc_diff,
        },
    }


def _half_car_gain() -> Array:
    """LQR on the front corner (the GA's four quantities), Bryson-scaled, R = 1/(10 kN)^2."""
    m = half_car(PAPER_HALF_CAR)
    names = ("front_body_position", "front_body_velocity", "working_space", "working_space_rate")
    Cs = m.C[[m.output_index(n) for n in names]]
    q = 1.0 / np.square([0.1, 1.0, 0.127, 1.0])
    Q = Cs.T @ np.diag(q) @ Cs
    K: Array = design_lqr(m, Q, 1e-8).K
    return K


_BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_MARK = "SUSPENSION_STUDIO_BENCH_BLAS"


def _pin_blas(threads: int) -> None:
    """Re-run this benchmark with BLAS limited to ``threads`` (0: leave as is).

    The thread count is fixed when numpy loads, so the process is replaced
    by a fresh one with the variables set (once: the marker stops a loop).
    """
    if threads <= 0 or os.environ.get(_MARK) == str(threads):
        return
    env = dict(os.environ, **{v: str(threads) for v in _BLAS_VARS}, **{_MARK: str(threads)})
    sys.stdout.flush()
    os.execve(sys.executable, [sys.executable, "-m", "bench.analysis", *sys.argv[1:]], env)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    ap.add_argument(
        "--blas-threads", type=int, default=1, help="BLAS threads (0: the library default)"
    )
    ap.add_argument("--repeats", type=int, default=5, help="runs to take the median of")
    ap.add_argument("--sample", type=int, default=20, help="cases timed in the naive loop")
    ap.add_argument("--samples", type=int, default=1000, help="Monte Carlo samples")
    args = ap.parse_args()
    _pin_blas(args.blas_threads)

    Kq = design_place(quarter_car(PAPER_QUARTER_CAR), PAPER_FSFB_POLES).K
    out: dict[str, object] = {
        "quarter_car": _bench_vehicle(
            PAPER_QUARTER_CAR, Kq, args.repeats, args.sample, args.samples
        ),
        "half_car": _bench_vehicle(
            PAPER_HALF_CAR,
            _half_car_gain(),
            max(1, args.repeats // 2 + 1),
            max(2, args.sample // 2),
            args.samples,
        ),
        "scenario": "1 m road step; quarter-car 5 s on 1 ms, half-car 20 s on 2 ms",
        "controllers": {
            "quarter_car": "FSFB, the paper's poles",
            "half_car": "LQR, front corner, Bryson",
        },
        "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "library default"),
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
    }
    if not args.json:
        print("Analysis tools benchmark (medians):")
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
