"""Command line: ``covert-sumo run | routes | sweep | bench | batch | plot | report | osm fetch | export | terrain``.

``covert-sumo --version`` prints the package's version (and SUMO's); a bare ``covert-sumo``, with
no command, prints the help on stdout and exits 2 (argparse's code for a missing argument).

User errors (``CovertSumoError``, and command-line syntax errors found by argparse) become one
line ``covert-sumo: error: ...`` on stderr and exit code 2; a bug (any other exception) prints
its traceback and exits 1; Ctrl-C exits 130, SIGTERM (handled the same way) 143. A full disk, an
exceeded quota or a read-only file system is the user's environment: one line, exit 2. Output
folders given with ``--out`` are checked before any work starts, so a run never computes results it cannot write.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import os
import signal
import sys
import traceback
from collections.abc import Iterator
from typing import Any, NoReturn

from . import __version__
from .config import check_output_dir, check_output_file
from .errors import ConfigError, CovertSumoError, Terminated, environment_message

SIGTERM_EXIT = 128 + signal.SIGTERM  # 143, as a shell reports a process killed by SIGTERM
NO_COMMAND_EXIT = 2  # a bare covert-sumo: the help, and argparse's exit code for a missing argument


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line on stderr (exit 2), like every other user error."""

    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix("covert-sumo").strip()
        where = f"{command}: " if command else ""
        self.exit(2, f"covert-sumo: error: {where}{message}; see {self.prog} --help\n")


def _floats(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(f"--lambdas {text!r}: accepted is a comma-separated list of numbers, e.g. 0.1,1,5") from None


def _sweep(args: argparse.Namespace) -> int:
    from .config import PlannerConfig
    from .experiments import lambda_table, markdown_table
    from .flags import given
    from .model import synthetic

    mission = synthetic(values=given(args))
    cfg, road = mission.planner.options, mission.road
    assert road is not None
    rows = lambda_table(mission, _floats(args.lambdas))
    prediction = "perfect prediction" if mission.prediction.name == "oracle" else \
        f"predictor {mission.prediction.name}"
    setup = (f"grid {cfg.grid_radial}x{cfg.grid_angular} + primitives, {cfg.heading_bins} heading bins, "
             f"N={cfg.horizon_slots} + {cfg.lookahead_slots} look-ahead" if isinstance(cfg, PlannerConfig)
             else f"parameters {cfg}")
    print(f"road {road.name}, {road.slots} slots, planner {mission.planner.name}, {prediction}, {setup}; means "
          "after the approach phase")
    print(markdown_table(rows))
    return 0


def _batch(args: argparse.Namespace) -> int:
    from .batch import load_scenario, run_batch

    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"--jobs {args.jobs}: accepted is an integer >= 1")
    scenario = load_scenario(args.scenario)
    if args.list:
        from .batch import RunStore, batch_folder

        store = RunStore(batch_folder(scenario, args.out))
        try:
            for run in scenario.runs:
                labels = " ".join(f"{k}={v}" for k, v in run.labels.items())
                print(f"{run.key}  {store.state(run.key):8s} {labels}")
        except BrokenPipeError:  # e.g. piped into head
            sys.stderr.close()
        return 0
    result = run_batch(scenario, args.out, jobs=args.jobs, scheduler=args.scheduler, progress=not args.quiet)
    done = result.total - result.failed
    print(f"{result.name}: {result.total} runs, {done} done, {result.failed} failed; this session ran {result.ran} "
          f"({result.skipped} already done) in {result.wall_s:.1f} s wall")
    for path in result.aggregate_paths:
        print(f"output: {path}")
    if result.failed:
        print(f"covert-sumo: batch {result.name}: {result.failed} of {result.total} runs failed (errors in "
              f"{result.folder / 'runs.csv'}); run the batch again to retry them", file=sys.stderr)
        return 1
    return 0


def _run(args: argparse.Namespace) -> int:
    from .run_cli import run_command

    return run_command(args)


def _plot(args: argparse.Namespace) -> int:
    from .studies.plots import plot_command

    if args.out:
        check_output_dir(args.out, "--out")

    for path in plot_command(args.path, kinds=args.kind, where=args.where, out_dir=args.out):
        print(f"output: {path}")
    return 0


def _report(args: argparse.Namespace) -> int:
    from .studies.report import write_report

    if args.out:
        check_output_file(args.out, "--out")
    path = write_report(args.results, args.out, update=args.update)
    print(f"output: {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Build the ``covert-sumo`` argument parser with all its subcommands.

    Returns
    -------
    argparse.ArgumentParser
        The parser.
    """
    parser = _Parser(prog="covert-sumo", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=version_text())
    parser.add_argument("--plugin", action="append", metavar="MODULE", default=[],
                        help="import MODULE first: it registers planners or predictors (covert_sumo.plugins)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    from .run_cli import add_run_arguments

    add_run_arguments(sub.add_parser("run", help="co-simulate a mission in SUMO (default: Helsinki route 1)"))
    from .sim.route_list import add_routes_arguments

    add_routes_arguments(sub.add_parser("routes", help="list the candidate --route auto routes of a network: length, "
                                                       "turns, highest speed limit and the seed of each"))
    sweep = sub.add_parser("sweep", help="lambda sweep on a synthetic road (Table II), printed as Markdown")
    sweep.add_argument("--lambdas", default="0.1,0.2,0.5,1,2,5,10,15", help="the lambdas of the sweep")
    from .flags import add_model_flags

    add_model_flags(sweep, skip=("sim", "altitude", "uav.altitude_m", "disguise.lambda"))  # λ: --lambdas
    bench = sub.add_parser("bench", help="solver throughput and replan latency")
    bench.add_argument("--json", action="store_true", help="print JSON instead of text")
    batch = sub.add_parser("batch", help="run a scenario grid (scenarios/*.toml), resumable, locally or on Dask")
    batch.add_argument("scenario", metavar="SCENARIO.toml")
    batch.add_argument("--out", metavar="DIR", help="batch output root (default results/batch); runs go to DIR/<name>/")
    batch.add_argument("--jobs", "-j", type=int, metavar="N",
                       help="worker processes (default: number of CPUs; capped, with a warning, at the usable cores "
                            "and the available memory)")
    batch.add_argument("--scheduler", metavar="ADDR",
                       help="run on Dask: 'local' starts a LocalCluster of --jobs worker processes; "
                            "tcp://HOST:PORT uses an existing scheduler")
    batch.add_argument("--quiet", action="store_true", help="no progress bar")
    batch.add_argument("--list", action="store_true", help="list the runs (key, state, grid values) and exit")
    plot = sub.add_parser("plot", help="figures from a batch folder or a run folder")
    plot.add_argument("path", metavar="DIR", help="results/batch/<name> (a batch) or a run folder")
    plot.add_argument("--kind", action="append", choices=("trajectories", "timeseries", "bars"),
                      help="figure kinds (repeatable; default all that apply)")
    plot.add_argument("--where", action="append", metavar="KEY=VALUE", default=[],
                      help="only runs whose grid value KEY equals VALUE (repeatable)")
    plot.add_argument("--out", metavar="DIR", help="output folder (default DIR/figures)")
    osm = sub.add_parser("osm", help="OpenStreetMap extracts").add_subparsers(dest="osm_command", required=True)
    from .sim.fetch import add_fetch_arguments

    add_fetch_arguments(osm.add_parser("fetch", help="download a drivable extract by --place or --bbox (osmnx)"))
    from .export import add_export_arguments

    add_export_arguments(sub.add_parser("export", help="GeoJSON, KML, GPX and an HTML replay of a run folder"))
    from .studies.terrain_study import add_terrain_arguments

    add_terrain_arguments(sub.add_parser("terrain", help="Figs. 13-14: a hill road flown at sea-level altitude and "
                                                         "at a kept height above the target"))
    report = sub.add_parser("report",
                            help="write results/REPORT.md from the batch outputs, next to the paper's numbers")
    report.add_argument("--results", metavar="DIR", default="results", help="results folder (default results)")
    report.add_argument("--out", metavar="FILE", help="report file (default <results>/REPORT.md)")
    report.add_argument("--update", action="store_true",
                        help="keep the sections of the existing report whose batches have no run folders here "
                             "(and their claims), make the others again")
    return parser


def version_text() -> str:
    """``covert-sumo X.Y.Z (SUMO A.B.C)``: this package's version and the eclipse-sumo wheel's."""
    try:
        sumo = f" (SUMO {importlib.metadata.version('eclipse-sumo')})"
    except importlib.metadata.PackageNotFoundError:
        sumo = ""
    return f"covert-sumo {__version__}{sumo}"


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code (see module docstring)."""
    try:
        from .plugins import load_plugins

        load_plugins(_plugin_args(sys.argv[1:] if argv is None else argv))  # before the flags are generated
    except CovertSumoError as exc:
        print(f"covert-sumo: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version (0) or a usage error (2, already printed as one line)
        return exc.code if isinstance(exc.code, int) else 2
    if args.command is None:
        parser.print_help()
        return NO_COMMAND_EXIT
    with _sigterm_as_interrupt():
        try:
            return _dispatch(args)
        except CovertSumoError as exc:
            print(f"covert-sumo: error: {_one_line(str(exc))}", file=sys.stderr)
            return 2
        except Terminated:
            print("covert-sumo: terminated (SIGTERM)", file=sys.stderr)
            return SIGTERM_EXIT
        except KeyboardInterrupt:
            print("covert-sumo: interrupted", file=sys.stderr)
            return 130
        except BrokenPipeError:  # the output was piped into e.g. head, which has stopped reading
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - so the interpreter's final flush does not fail
            return 0
        except Exception as exc:  # a bug (keep the traceback), unless the environment: a full disk, ...
            message = environment_message(exc)
            if message is not None:
                print(f"covert-sumo: error: {_one_line(message)}", file=sys.stderr)
                return 2
            traceback.print_exc()
            print("covert-sumo: internal error (a bug, not a problem with the input); please report it with the "
                  "traceback above", file=sys.stderr)
            return 1


def _dispatch(args: argparse.Namespace) -> int:
    """Run the parsed command; its exit code."""
    if args.command == "run":
        return _run(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "batch":
        return _batch(args)
    if args.command == "plot":
        return _plot(args)
    if args.command == "report":
        return _report(args)
    if args.command == "routes":
        from .sim.route_list import routes_command

        return routes_command(args)
    if args.command == "osm":
        from .sim.fetch import fetch_command

        return fetch_command(args)
    if args.command == "terrain":
        from .studies.terrain_study import terrain_command

        return terrain_command(args)
    if args.command == "export":
        from .export import export_command

        if args.out:
            check_output_dir(args.out, "--out")
        return export_command(args)
    from .bench import run_bench

    return run_bench(as_json=args.json)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While the command runs, SIGTERM raises :class:`Terminated` (like Ctrl-C: cleanup runs, the batch logs it)."""
    def handler(signum: int, frame: Any) -> None:
        raise Terminated

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave SIGTERM as it is
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _plugin_args(argv: list[str]) -> list[str]:
    """The MODULE of every ``--plugin MODULE`` / ``--plugin=MODULE`` before the command."""
    out = []
    for i, arg in enumerate(argv):
        if arg == "--plugin" and i + 1 < len(argv):
            out.append(argv[i + 1])
        elif arg.startswith("--plugin="):
            out.append(arg.split("=", 1)[1])
    return out


def _one_line(text: str) -> str:
    """``text`` with line breaks (e.g. from a tool's message) folded into spaces."""
    return " ".join(part.strip() for part in text.splitlines() if part.strip())


if __name__ == "__main__":
    sys.exit(main())
