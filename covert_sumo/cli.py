"""Command line: ``covert-sumo run | sweep | bench``.

User errors (``CovertSumoError``) become one line on stderr and exit code 2; a bug
keeps its traceback and exits 1.
"""

from __future__ import annotations

import argparse
import sys

from .errors import ConfigError, CovertSumoError


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--lambdas {text!r}: accepted is a comma-separated list of numbers, e.g. 0.1,1,5") from None


def _sweep(args: argparse.Namespace) -> int:
    from .config import PlannerConfig
    from .experiments import lambda_table, markdown_table

    cfg = PlannerConfig()
    rows = lambda_table(args.road, _floats(args.lambdas), slots=args.slots, planner=args.planner, config=cfg)
    print(f"road {args.road}, {args.slots} slots, planner {args.planner}, perfect prediction, grid "
          f"{cfg.grid_radial}x{cfg.grid_angular} + primitives, {cfg.heading_bins} heading bins, "
          f"N={cfg.horizon_slots} + {cfg.lookahead_slots} look-ahead; means after the approach phase")
    print(markdown_table(rows))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="covert-sumo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    from .sim.run_cli import add_run_arguments

    add_run_arguments(sub.add_parser("run", help="co-simulate a mission in SUMO (default: Helsinki route 1)"))
    sweep = sub.add_parser("sweep", help="lambda sweep on a synthetic road (Table II), printed as Markdown")
    sweep.add_argument("--road", default="road1", help="straight, road1, road2, road3 or turn90")
    sweep.add_argument("--lambdas", default="0.1,0.2,0.5,1,2,5,10,15")
    sweep.add_argument("--slots", type=int, default=90)
    sweep.add_argument("--planner", default="heading")
    bench = sub.add_parser("bench", help="solver throughput and replan latency")
    bench.add_argument("--json", action="store_true", help="print JSON instead of text")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "run":
            from .sim.run_cli import run_command

            return run_command(args)
        if args.command == "sweep":
            return _sweep(args)
        from .bench import run_bench

        return run_bench(as_json=args.json)
    except CovertSumoError as exc:
        print(f"covert-sumo: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("covert-sumo: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
