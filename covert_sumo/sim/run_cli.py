"""``covert-sumo run``: co-simulate one mission with SUMO and write ``results/<run>/``.

Without arguments this is the default mission: ``networks/Helsinki.osm.gz``, route
``helsinki-1``, the paper's parameters (λ = 5, δ = 1 s, N = 5, ...), the ``heading`` DP
planner and the route-aware predictor.

``--config FILE.toml`` (read with tomllib) sets the same options; its keys are the flag
names with underscores (``osm``, ``net``, ``route`` (string or list of edge IDs), ``seed``,
``lambda``, ``planner``, ``predictor``, ``slots_to_finish``, ``replan``,
``background_traffic``, ``gui``, ``out``, ``max_slots``, ``prediction_speed_model``,
``prediction_signal_timing``), plus ``eta``, ``prediction_base_m``, ``prediction_growth_m_per_slot``,
``prediction_heading_uncertainty_rad``, ``prediction_heading_spread``, ``replan_on_signal_change``,
``replan_deviation_share`` and the tables ``[planner_config]`` (:class:`~covert_sumo.config.PlannerConfig`),
``[limits]`` (:class:`~covert_sumo.config.UavLimits`) and ``[zone]``
(:class:`~covert_sumo.zones.ZoneShape`). Unknown keys raise :class:`ConfigError` naming the
file and the key. Flags given on the command line override the file. Relative ``osm``/``net``
paths in the file are relative to the file's folder; ``out`` is relative to the working folder.
"""

from __future__ import annotations

import argparse
import math
import os
import tomllib
from pathlib import Path
from typing import Any

from covert_sumo.config import PlannerConfig, UavLimits, check_output_dir, from_dict
from covert_sumo.errors import ConfigError, InputFileError
from covert_sumo.planners import PLANNERS
from covert_sumo.mission import REPLAN_MODES
from covert_sumo.sim.cosim import PREDICTORS, RunConfig, run_mission
from covert_sumo.sim.output import default_run_name, write_run
from covert_sumo.sim.predictor import SPEED_MODELS
from covert_sumo.sim.routes import DEFAULT_ROUTE
from covert_sumo.zones import ZoneShape

# flag dest -> (TOML key, RunConfig field)
_FLAG_KEYS: dict[str, tuple[str, str]] = {
    "osm": ("osm", "osm"), "net": ("net", "net"), "route": ("route", "route"), "seed": ("seed", "seed"),
    "lam": ("lambda", "lam"), "planner": ("planner", "planner"), "predictor": ("predictor", "predictor"),
    "slots_to_finish": ("slots_to_finish", "slots_to_finish"), "replan": ("replan", "replan"),
    "background_traffic": ("background_traffic", "background_traffic"), "gui": ("gui", "gui"),
    "out": ("out", "out"), "max_slots": ("max_slots", "max_slots"),
    "prediction_speed_model": ("prediction_speed_model", "prediction_speed_model"),
    "prediction_signal_timing": ("prediction_signal_timing", "prediction_signal_timing"),
}
_EXTRA_KEYS = ("eta", "prediction_base_m", "prediction_growth_m_per_slot", "prediction_heading_uncertainty_rad",
               "prediction_heading_spread", "replan_on_signal_change", "replan_deviation_share")
_TABLES: dict[str, tuple[str, type]] = {"planner_config": ("planner_config", PlannerConfig),
                                        "limits": ("limits", UavLimits), "zone": ("shape", ZoneShape)}


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``run`` options to ``parser`` (defaults None: unset flags fall back to --config, then defaults)."""
    parser.add_argument("--osm", metavar="FILE", help="OSM extract (.osm, .osm.gz, .osm.bz2, .osm.pbf)")
    parser.add_argument("--net", metavar="FILE", help="ready SUMO network (.net.xml) instead of --osm")
    parser.add_argument("--route", metavar="SPEC",
                        help=f"auto | EDGE,EDGE,... | known route name (default {DEFAULT_ROUTE} on the shipped "
                             "extract; 'auto' when --osm/--net is given)")
    parser.add_argument("--seed", type=int, help="SUMO and planner seed (default 1)")
    parser.add_argument("--lambda", dest="lam", type=float, metavar="LAMBDA",
                        help="weight of the disguise against trajectory length (default 5)")
    parser.add_argument("--planner", choices=PLANNERS, help="planner (default heading)")
    parser.add_argument("--predictor", choices=PREDICTORS, help="target predictor (default route-aware)")
    parser.add_argument("--slots-to-finish", type=int, metavar="N",
                        help="drive the route at the constant nominal speed that covers it in N slots")
    parser.add_argument("--replan", choices=REPLAN_MODES, help="replan every N slots (horizon, default) or every slot")
    parser.add_argument("--background-traffic", type=int, metavar="N", help="other cars on random routes (default 0)")
    parser.add_argument("--gui", action="store_const", const=True, default=None,
                        help="show the mission in sumo-gui (UAV as a POI, its zone as a polygon)")
    parser.add_argument("--prediction-speed-model", choices=SPEED_MODELS,
                        help="route-aware predictor: driver (default: lane speed limits, red lights, speed "
                             "history), signals (stop at red lights, keep accelerating) or constant speed")
    parser.add_argument("--prediction-signal-timing", action="store_const", const=True, default=None,
                        help="driver model: also use the traffic lights' announced switching times (SPaT-like; "
                             "default: only their current state)")
    parser.add_argument("--max-slots", type=int, metavar="N", help="safety bound on the mission length (default 3600)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default results/<auto name>)")
    parser.add_argument("--config", metavar="FILE.toml", help="options from a TOML file (flags override it)")


def _read_toml(path: str) -> dict[str, Any]:
    file = Path(path)
    try:
        with file.open("rb") as stream:
            data = tomllib.load(stream)
    except FileNotFoundError as exc:
        raise InputFileError(f"{file}: config file not found; expected an existing TOML file") from exc
    except OSError as exc:
        raise InputFileError(f"{file}: cannot read config file ({exc.strerror}); expected a readable TOML "
                             "file") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{file}: not valid TOML ({exc}); expected key = value lines and [tables], see "
                          "`covert-sumo run --help`") from exc
    return data


def config_from_toml(path: str) -> dict[str, Any]:
    """RunConfig keyword arguments from a TOML file; unknown keys raise ConfigError naming file and key."""
    data = _read_toml(path)
    base = Path(path).resolve().parent
    by_key = {key: field for key, field in _FLAG_KEYS.values()}
    accepted = sorted([*by_key, *_EXTRA_KEYS, *_TABLES])
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key in _TABLES:
            field, cls = _TABLES[key]
            if not isinstance(value, dict):
                raise ConfigError(f"{path}: key {key!r} must be a table [{key}]")
            kwargs[field] = from_dict(cls, value, f"{path} [{key}]")
        elif key in by_key:
            if key in ("osm", "net") and isinstance(value, str) and not os.path.isabs(value):
                value = str(base / value)
            if key == "route" and isinstance(value, list):
                value = tuple(value)
            kwargs[by_key[key]] = value
        elif key in _EXTRA_KEYS:
            kwargs[key] = value
        else:
            raise ConfigError(f"{path}: unknown key {key!r}; accepted keys: {', '.join(accepted)}")
    return kwargs


def config_from_args(args: argparse.Namespace) -> RunConfig:
    """The RunConfig of parsed ``run`` arguments (flags over --config file over defaults)."""
    kwargs: dict[str, Any] = config_from_toml(args.config) if getattr(args, "config", None) else {}
    for dest, (_, field) in _FLAG_KEYS.items():
        value = getattr(args, dest, None)
        if value is not None:
            kwargs[field] = value
    if "route" not in kwargs:
        kwargs["route"] = "auto" if (kwargs.get("osm") or kwargs.get("net")) else DEFAULT_ROUTE
    try:
        return RunConfig(**kwargs)
    except ConfigError as exc:
        if getattr(args, "config", None):
            raise ConfigError(f"{exc} (from the command line or {args.config})") from None
        raise


def _pct(share: float) -> str:
    return "n/a" if share is None or not math.isfinite(share) else f"{100.0 * share:.1f} %"


def summary_lines(result_summary: dict[str, Any], slot_s: float, out_dir: Path | None) -> list[str]:
    """The lines ``covert-sumo run`` prints."""
    s = result_summary
    tracked = int(s["slots"]) - int(s["approach_slots"])
    share = s["in_zone_share"]
    inside = round(share * tracked) if isinstance(share, float) and math.isfinite(share) else 0
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(s["replans_by_reason"].items(), key=lambda kv: -kv[1]))
    lines = [
        f"route {s['route_label']} ({len(s['route'])} edges, {s['route_length_m']:.1f} m) on {Path(s['network']).name}; "
        f"planner {s['planner']}, predictor {s['predictor']}"
        f"{' (' + s['prediction_speed_model'] + ' speed' if s.get('prediction_speed_model') else ''}"
        f"{', signal timing' if s.get('prediction_signal_timing') else ''}"
        f"{')' if s.get('prediction_speed_model') else ''}, "
        f"replan {s['replan_mode']}, "
        f"lambda {s['lambda']:g}, seed {s['seed']}",
        f"mission: {s['slots']} slots ({s['sim_seconds']:.1f} s simulated), end: {s['end_reason']}"
        f"{' (' + s['end_detail'] + ')' if s.get('interrupted') and s.get('end_detail') else ''}; "
        f"approach {s['approach_slots']} slots; target stopped in {s['target_stopped_slots']} slots",
        f"in zone after approach: {_pct(share)} ({inside} of {tracked} slots)",
        f"out of zone after approach: {s['out_of_zone_physics']} physics (zone faster than Vmax), "
        f"{s['out_of_zone_planning']} planning/prediction; "
        f"zone faster than Vmax in {s['zone_faster_than_vmax_slots']} slots",
        f"replans: {s['replans']} ({reasons}); recovery plans {s['recovery_replans']}, "
        f"recovery slots {s['recovery_slots']}",
        f"means after approach: nu {s['mean_speed']:.2f} m/s, |dalpha| {s['mean_abs_dalpha']:.4f} rad/slot "
        f"({s['mean_abs_dalpha'] / slot_s:.4f} rad/s), |dd| {s['mean_abs_dd']:.2f} m/slot, "
        f"kappa {s['mean_disguise']:.2f} /slot, objective {s['mean_objective']:.2f} /slot",
        f"energy: {s['energy_j'] / 1000.0:.1f} kJ over {s['length_m']:.0f} m flown",
        f"real-time factor: {s['real_time_factor']:.1f} ({s['sim_seconds']:.1f} s simulated in {s['wall_s']:.1f} s wall); "
        f"planner median {s['planner_ms_median']:.0f} ms, p95 {s['planner_ms_p95']:.0f} ms",
    ]
    if s.get("target_faster_than_vmax_slots"):
        lines.append(f"warning: the target was faster than the UAV's Vmax in {s['target_faster_than_vmax_slots']} "
                     "slots (target_faster_than_vmax in steps.csv); the UAV cannot keep up there")
    if s.get("oracle_max_track_deviation_m") is not None:
        lines.append(f"oracle: recorded vs flown target track differ by at most {s['oracle_max_track_deviation_m']:.3g} m")
    if out_dir is not None:
        lines.append(f"output: {out_dir}")
    return lines


def run_command(args: argparse.Namespace) -> int:
    """Run the mission described by ``args``, write its results, print the summary; returns 0."""
    config = config_from_args(args)
    check_output_dir(config.out or Path("results") / default_run_name(config), "output folder")  # before SUMO
    result, columns = run_mission(config)
    out_dir = write_run(config, result, columns)
    for line in summary_lines(result.summary, config.limits.slot_s, out_dir):
        print(line)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point (``python -m covert_sumo.sim.run_cli``)."""
    parser = argparse.ArgumentParser(prog="covert-sumo run", description=__doc__.splitlines()[0])
    add_run_arguments(parser)
    return run_command(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
