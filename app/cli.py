"""The ``suspension-studio`` command line: serve, reproduce, ga, pareto."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from typing import TYPE_CHECKING, Any

from core.models import DEFAULT_VEHICLE, VEHICLES

if TYPE_CHECKING:
    from app.settings import Settings
    from core.optimisation.ga import GAGenerationSummary

__all__ = ["main"]


def _serve(args: argparse.Namespace) -> int:
    import uvicorn
    from pydantic import ValidationError

    from app.main import create_app
    from app.security import uvicorn_log_config
    from app.settings import Settings

    pairs = (
        ("host", args.host),
        ("port", args.port),
        ("db", args.db),
        ("workers", args.workers),
        ("executor", args.executor),
        ("dask_scheduler", args.dask_scheduler),
    )
    overrides = {k: v for k, v in pairs if v is not None}
    try:
        settings = Settings(**overrides)
    except ValidationError as exc:
        for e in exc.errors():
            where = ".".join(str(x) for x in e.get("loc", ()))
            msg = str(e.get("msg", "")).removeprefix("Value error, ")
            sys.stderr.write(f"suspension-studio serve: refusing to start: {where or msg}")
            sys.stderr.write(f": {msg}\n" if where else "\n")
        return 2
    factory = _preflight(settings)
    if factory is None:
        return 3
    guarded = " (access token required)" if settings.token is not None else ""
    print(f"Suspension Studio on http://{settings.host}:{settings.port}{guarded}", flush=True)
    uvicorn.run(
        create_app(settings, executor_factory=factory),
        host=settings.host,
        port=settings.port,
        log_level="info",
        log_config=uvicorn_log_config(settings.token),
        ws_max_size=settings.max_ws_message_bytes,
        ws_ping_interval=settings.ws_ping_interval_s,
        ws_ping_timeout=settings.ws_ping_timeout_s,
        server_header=False,
        timeout_graceful_shutdown=max(1, round(settings.shutdown_timeout_s)),
    )
    return 0


def _preflight(settings: Settings) -> Callable[[], Executor] | None:
    """Open the database (migrating it) and the executor before serving.

    Returns the executor factory (its first call hands over the executor
    built here), or None after printing why the service cannot start: an
    unreachable database or Dask scheduler exits with status 3.
    """
    from app.executors import ExecutorUnavailableError, make_executor
    from app.store import Store, StoreError

    def fail(msg: str) -> None:
        sys.stderr.write(f"suspension-studio serve: cannot start: {msg}\n")

    try:
        Store(settings.db, busy_timeout_s=settings.db_busy_timeout_s).close()
    except StoreError as exc:
        fail(f"{exc} (setting db)")
        return None

    def build() -> Executor:
        return make_executor(
            settings.executor,
            settings.workers,
            dask_scheduler=settings.dask_scheduler,
            dask_timeout_s=settings.dask_connect_timeout_s,
            dask_chunk_min=settings.dask_chunk_min,
        )

    if not settings.executor.startswith("dask"):
        return build
    try:
        first: list[Executor] = [build()]
    except ExecutorUnavailableError as exc:
        fail(str(exc))
        return None
    link = getattr(first[0], "dashboard_link", None)
    where = getattr(first[0], "scheduler_address", settings.dask_scheduler)
    print(f"Dask scheduler {where}" + (f", dashboard {link}" if link else ""), flush=True)

    def factory() -> Executor:
        return first.pop() if first else build()

    return factory


def _reproduce(args: argparse.Namespace) -> int:
    from core.studies import format_text, reproduce

    rep = reproduce()
    if args.json:
        json.dump(rep.to_json(), sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(format_text(rep))
    return 0


def _progress(done: int, total: int, best: float, width: int = 30) -> None:
    filled = int(width * done / max(total, 1))
    bar = "#" * filled + "-" * (width - filled)
    sys.stderr.write(f"\r[{bar}] {done}/{total}  best fitness {best:.6g}")
    sys.stderr.flush()


def _ga(args: argparse.Namespace) -> int:
    from core.optimisation.ga import GAConfig, run_ga

    config = GAConfig(vehicle=args.vehicle, seed=args.seed)
    total = config.generations

    def on_generation(s: GAGenerationSummary) -> None:
        if not args.quiet:
            _progress(s.generation, total, s.best_fitness)

    res = run_ga(config, on_generation=on_generation)
    if not args.quiet:
        sys.stderr.write("\n")
    best = res.best
    if args.json:
        out = {
            "config": config.model_dump(mode="json"),
            "seconds": res.seconds,
            "stop_reason": res.stop_reason,
            "evaluations": res.state.evaluations,
            "best": best.to_json(),
            "history": [
                {"generation": h.generation, "best": h.best_fitness, "mean": h.mean_fitness}
                for h in res.history
            ],
        }
        json.dump(out, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(
        f"GA-LQR on the {config.vehicle}, seed {config.seed}: {res.stop_reason} after "
        f"{best.generation} generations, {res.state.evaluations} evaluations, {res.seconds:.2f} s"
    )
    print(f"  best fitness {best.best_fitness:.6g}")
    print("  genes [q1 q2 q3 q4 r1] = [" + ", ".join(f"{g:.4g}" for g in best.best_genes) + "]")
    print("  K = [" + ", ".join(f"{k:.5g}" for k in best.best_gain) + "]")
    for c in best.constraints:
        state = "ok  " if c["holds"] else "FAIL"
        measured = "-" if c["measured"] is None else f"{c['measured']:.4g}"
        print(f"  {state} {c['name']:<24} {measured} (limit {c['limit']:g})")
    for k, v in best.best_metrics.items():
        print(f"  {k:<24} {'-' if v is None else f'{v:.4g}'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and ``--help``)."""
    p = argparse.ArgumentParser(prog="suspension-studio", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("serve", help="start the dashboard and the API")
    s.add_argument(
        "--host",
        default=None,
        help="address to bind (default 127.0.0.1); any other needs STUDIO_ACCESS_TOKEN",
    )
    s.add_argument("--port", type=int, default=None, help="TCP port (default 8000)")
    s.add_argument("--db", default=None, help="database URL (default sqlite:///var/studio.db)")
    s.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes (default: cores); with dask-local, the Dask workers",
    )
    s.add_argument(
        "--executor",
        choices=["process", "thread", "dask", "dask-local"],
        default=None,
        help="where generations run (default process: a spawn process pool)",
    )
    s.add_argument(
        "--dask-scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="the Dask scheduler (implies --executor dask; or STUDIO_DASK_SCHEDULER)",
    )
    s.set_defaults(func=_serve)
    r = sub.add_parser("reproduce", help="the paper's tables computed by our engine")
    r.add_argument("--json", action="store_true", help="print JSON")
    r.set_defaults(func=_reproduce)
    g = sub.add_parser("ga", help="run one GA-LQR search (paper Table 1 settings)")
    g.add_argument("--vehicle", choices=list(VEHICLES), default=DEFAULT_VEHICLE)
    g.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    g.add_argument("--json", action="store_true", help="print JSON")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g.set_defaults(func=_ga)
    _add_pareto(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    args = build_parser().parse_args(argv)
    rc: int = args.func(args)
    return rc


# --------------------------------------------------------------------------- pareto
def _add_pareto(sub: Any) -> None:
    from core.optimisation.pareto import DEFAULT_GENERATIONS, OBJECTIVES, SCENARIOS

    q = sub.add_parser(
        "pareto",
        help="multi-objective design: an NSGA-II front over LQR weights",
        description="NSGA-II over the GA's LQR weights; prints the final front, its "
        "hypervolume and the reference designs on the same objectives.",
    )
    q.add_argument("--vehicle", choices=list(VEHICLES), default=DEFAULT_VEHICLE)
    q.add_argument(
        "--objectives",
        default="comfort,travel",
        help=f"2 or 3 of {','.join(OBJECTIVES)}, comma-separated (default comfort,travel)",
    )
    q.add_argument(
        "--generations",
        type=int,
        default=DEFAULT_GENERATIONS,
        help=f"generations after the initial one (default {DEFAULT_GENERATIONS})",
    )
    q.add_argument("--population", type=int, default=100, help="population (default 100)")
    q.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    q.add_argument(
        "--road",
        choices=list(SCENARIOS),
        default="iso8608",
        help="scenario: ISO 8608 class C at 20 m/s (default), the paper's bumps, the 1 m step",
    )
    q.add_argument("--json", action="store_true", help="print JSON")
    q.add_argument("--quiet", action="store_true", help="no progress bar")
    q.set_defaults(func=_pareto)


def _pareto_progress(done: int, total: int, hv: float, width: int = 30) -> None:
    filled = int(width * done / max(total, 1))
    bar = "#" * filled + "-" * (width - filled)
    sys.stderr.write(f"\r[{bar}] {done}/{total}  hypervolume {hv:.6g}")
    sys.stderr.flush()


def _num(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def _pareto(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from core.optimisation import pareto
    from core.optimisation.pareto import (
        SCENARIOS,
        ParetoConfig,
        evaluate_designs,
        pareto_problem,
        reference_gains,
    )
    from core.simulation import METRICS

    try:
        config = ParetoConfig(
            vehicle=args.vehicle,
            objectives=tuple(o.strip() for o in args.objectives.split(",") if o.strip()),
            generations=args.generations,
            population=args.population,
            seed=args.seed,
            scenario=SCENARIOS[args.road],
        )
    except ValidationError as exc:
        for e in exc.errors():
            where = ".".join(str(x) for x in e.get("loc", ()))
            sys.stderr.write(f"suspension-studio pareto: {where}: {e.get('msg', '')}\n")
        return 2
    total = config.generations
    bar = not args.quiet and sys.stderr.isatty()

    def on_generation(s: dict[str, Any]) -> None:
        if bar:
            _pareto_progress(s["generation"], total, s["hypervolume"])

    res = pareto.run_pareto(config, on_generation=on_generation)
    if bar:
        sys.stderr.write("\n")
    last = res.last
    problem = pareto_problem(config)
    refs = evaluate_designs(problem, reference_gains(problem))
    if args.json:
        out = {
            "config": config.model_dump(mode="json"),
            "seconds": res.seconds,
            "stop_reason": res.stop_reason,
            "evaluations": last["evaluations"],
            "objectives": last["objectives"],
            "hypervolume": last["hypervolume"],
            "hypervolume_history": [h["hypervolume"] for h in res.history],
            "ref_point": last["ref_point"],
            "front": last["front"],
            "references": refs,
        }
        json.dump(out, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    keys = [o["key"] for o in last["objectives"]]
    heads = [f"{METRICS[k].label} [{METRICS[k].unit_text}]" for k in keys]
    print(
        f"NSGA-II on the {config.vehicle}, seed {config.seed}: {res.stop_reason} after "
        f"{last['generation']} generations, {last['evaluations']} evaluations, "
        f"{res.seconds:.2f} s"
    )
    print(f"  scenario: {args.road}; objectives: {', '.join(config.objectives)}")
    print(
        f"  hypervolume {last['hypervolume']:.6g} (archive of {last['archive_size']} designs; "
        f"reference point {[round(x, 6) for x in last['ref_point'] or []]})"
    )
    width = max(14, *(len(h) for h in heads))
    print("  " + "  ".join(["   #", *(h.rjust(width) for h in heads), "  feasibility"]))
    for p in last["front"]:
        ok = (
            "ok"
            if p["feasibility"]["ok"]
            else ",".join(i["code"] for i in p["feasibility"]["issues"])
        )
        cells = [f"{p['index']:4d}", *(_num(v).rjust(width) for v in p["objectives"])]
        print("  " + "  ".join([*cells, "  " + ok]))
    print("  reference designs on the same objectives:")
    for name, d in refs.items():
        ok = "ok" if d["feasible"] and d["feasibility"]["ok"] else "infeasible"
        cells = [name.rjust(8), *(_num(v).rjust(width) for v in d["objectives"])]
        print("  " + "  ".join([*cells, "  " + ok]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
