"""The ``suspension-studio`` command line: serve, reproduce, ga."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from core.ga import GenerationSummary

__all__ = ["main"]


def _serve(args: argparse.Namespace) -> int:
    import uvicorn
    from pydantic import ValidationError

    from app.main import create_app
    from app.security import uvicorn_log_config
    from app.settings import Settings

    pairs = (("host", args.host), ("port", args.port), ("db", args.db), ("workers", args.workers))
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
    guarded = " (access token required)" if settings.token is not None else ""
    print(f"Suspension Studio on http://{settings.host}:{settings.port}{guarded}", flush=True)
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level="info",
        log_config=uvicorn_log_config(settings.token),
        ws_max_size=settings.max_ws_message_bytes,
        ws_ping_interval=settings.ws_ping_interval_s,
        ws_ping_timeout=settings.ws_ping_timeout_s,
        server_header=False,
    )
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from core.reproduce import format_text, reproduce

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
    from core.ga import run
    from core.ga_config import GAConfig

    config = GAConfig(vehicle=args.vehicle, seed=args.seed)
    total = config.generations

    def on_generation(s: GenerationSummary) -> None:
        if not args.quiet:
            _progress(s.generation, total, s.best_fitness)

    res = run(config, on_generation=on_generation)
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
    s.add_argument("--workers", type=int, default=None, help="GA worker processes (default: cores)")
    s.set_defaults(func=_serve)
    r = sub.add_parser("reproduce", help="the paper's tables computed by our engine")
    r.add_argument("--json", action="store_true", help="print JSON")
    r.set_defaults(func=_reproduce)
    g = sub.add_parser("ga", help="run one GA-LQR search (paper Table 1 settings)")
    g.add_argument("--vehicle", choices=["quarter-car", "half-car"], default="quarter-car")
    g.add_argument("--seed", type=int, default=0, help="seed of the run (default 0)")
    g.add_argument("--json", action="store_true", help="print JSON")
    g.add_argument("--quiet", action="store_true", help="no progress bar")
    g.set_defaults(func=_ga)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script."""
    args = build_parser().parse_args(argv)
    rc: int = args.func(args)
    return rc


if __name__ == "__main__":
    raise SystemExit(main())
