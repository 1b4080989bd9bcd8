"""``covert-sumo run``: co-simulate one mission with SUMO and write ``results/<run>/``.

Without arguments this is the default mission: ``networks/Helsinki.osm.gz``, route
``helsinki-1``, the paper's parameters (λ = 5, δ = 1 s, N = 5, ...), the ``heading`` DP
planner and the route-aware predictor.

The map is one of ``--osm FILE``, ``--net FILE``, ``--place NAME`` or ``--bbox W,S,E,N`` [deg].
``--place``/``--bbox`` chain fetch → build → route → run: the drivable streets are downloaded
with :func:`covert_sumo.sim.fetch.fetch_osm` (osmnx; its HTTP response cache, ``--osm-cache``,
default ``networks/.cache/osmnx``, makes a repeated query work offline) into ``--osm-out``
(default ``<network cache>/osm/<place>.osm``, i.e. ``networks/.cache/osm/``, outside the git
tree; ``<extract>.source.json`` beside it), printed with the OSM attribution, then run like
``--osm <extract>``, with route ``auto`` unless ``--route`` is given. The output folder is
checked before the download.

After the results are written (complete, atomically: see :mod:`covert_sumo.sim.output`) the run
folder is exported with :func:`covert_sumo.export.export_report`: ``tracks.geojson`` and, with
SUMO's ``traceExporter.py``, ``tracks.kml`` and ``tracks.gpx`` (geo-referenced networks only;
on others, e.g. the synthetic ones, they are skipped and the reason printed), and
``replay.html``. ``--no-export`` (TOML ``export = false``) leaves them out. A failed export is
an :class:`~covert_sumo.errors.OutputError` that says the results are on disk and how to retry.

The output folder is new, empty, or the folder of an earlier run, which is replaced as a whole
(and a line says so); any other folder is refused before SUMO starts
(:func:`~covert_sumo.sim.output.check_run_folder`), as are ``--gui`` without a display
(:func:`check_display`) and a folder another run is writing (a lock beside it,
:func:`~covert_sumo.sim.output.run_folder_lock`).

``--config FILE.toml`` (read with tomllib) holds a :class:`~covert_sumo.model.Mission`: its
tables are the model's sections (``[uav]``, ``[disguise]``, ``[zone]``, ``[planner]`` with
``name`` and that planner's keys, ``[prediction]`` likewise, ``[replanning]``, ``[altitude]``,
``[sim]``), plus the run's own keys ``place``, ``bbox`` (string or list of 4 numbers), ``out``
and ``export``. The earlier flat keys (``lambda``, ``eta``, ``planner``, ``predictor``,
``prediction_*``, ``replan*``, ``altitude_*``, ``osm``, ``net``, ``route``, ``seed``, ...,
``[planner_config]``, ``[limits]``) are accepted as aliases (:data:`covert_sumo.model.ALIASES`).
Unknown keys raise :class:`ConfigError` naming the file and the key. Every model value also
has a flag (:mod:`covert_sumo.flags`); flags given on the command line override the file.
Relative ``osm``/``net``/``heightmap`` paths in the file are relative to the file's folder;
``out`` is relative to the working folder.

Before SUMO starts, a route with lanes faster than the UAV's Vmax (a team's largest) gets one warning line on
stderr (how many metres; :func:`~covert_sumo.sim.routes.fast_lanes`). On a terminal a progress
line shows the stage and then the SUMO steps, simulated time and real-time factor
(:mod:`covert_sumo.sim.progress`); in a pipe, a file or CI, and with ``--quiet``, nothing.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from covert_sumo.config import check_output_dir
from covert_sumo.errors import ConfigError, CovertSumoError, OutputError
from covert_sumo.export import export_report
from covert_sumo.flags import add_model_flags, given
from covert_sumo.model import Mission, override, path_of
from covert_sumo.sim.cosim import Prepared, prepare, route_label, run_mission, sim_of
from covert_sumo.sim.fetch import default_out_path, fetch_and_print, parse_bbox
from covert_sumo.sim.network import default_cache_dir
from covert_sumo.sim.output import check_run_folder, default_run_name, run_folder_lock, write_run
from covert_sumo.sim.progress import ProgressConnection, RunProgress, progress_wanted
from covert_sumo.sim.routes import fast_lanes, route_length_m
from covert_sumo.sim.session import default_connection
from covert_sumo.tomlfile import read_toml

# TOML keys handled here, not by the mission model: the map to fetch first, the output folder, the export
_RUN_CLI_KEYS = ("place", "bbox", "out", "export")
_PATH_KEYS = ("osm", "net", "heightmap")  # relative to the TOML file's folder
# map sources (key, flag): at most one of them
_MAP_SOURCES = (("osm", "--osm"), ("net", "--net"), ("place", "--place"), ("bbox", "--bbox"))
_ACCEPTED_MAP = "accepted is one map source: --osm FILE, --net FILE, --place NAME or --bbox W,S,E,N"


@dataclass(frozen=True)
class OsmQuery:
    """``--place``/``--bbox``: the extract :func:`~covert_sumo.sim.fetch.fetch_osm` downloads before the run."""

    place: str | None
    bbox: tuple[float, float, float, float] | None  # W, S, E, N [deg]
    out_path: Path  # the extract (.osm or .osm.gz)
    cache_dir: str | None  # osmnx response cache (None: networks/.cache/osmnx)


@dataclass(frozen=True)
class RunPlan:
    """What ``covert-sumo run`` does: fetch the map (if ``fetch``), fly ``mission``, write to ``out``, export."""

    mission: Mission
    fetch: OsmQuery | None
    export: bool
    out: str | None  # output folder (None: results/<auto name>)


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``run`` options to ``parser``: the run's own, then one per mission-model value."""
    parser.add_argument("--place", metavar="NAME",
                        help='download the drivable streets of a place Nominatim knows (e.g. "Kotka, Finland") '
                             "with osmnx, then run on them (instead of --osm/--net)")
    parser.add_argument("--bbox", metavar="W,S,E,N",
                        help="like --place for a bounding box in degrees (west,south,east,north); write "
                             "--bbox=W,S,E,N when W < 0")
    parser.add_argument("--osm-out", metavar="FILE.osm",
                        help="where --place/--bbox store the extract (.osm or .osm.gz; default "
                             "networks/.cache/osm/<place>.osm)")
    parser.add_argument("--osm-cache", metavar="DIR",
                        help="osmnx response cache for --place/--bbox (default networks/.cache/osmnx)")
    parser.add_argument("--out", metavar="DIR", help="output folder (default results/<auto name>)")
    parser.add_argument("--no-export", dest="export", action="store_const", const=False, default=None,
                        help="do not write tracks.geojson, tracks.kml, tracks.gpx and replay.html (default: write "
                             "them; the geo formats only on geo-referenced networks)")
    parser.add_argument("--config", metavar="FILE.toml", help="a mission from a TOML file (flags override it)")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress line (it is shown only on a terminal anyway, never in a pipe or CI)")
    add_model_flags(parser)


def config_from_toml(path: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """(mission keys as written, the run's own keys) of a TOML file; map paths made relative to its folder."""
    _, data = read_toml(path, "config file", "`covert-sumo run --help`")
    run_keys = {key: data.pop(key) for key in _RUN_CLI_KEYS if key in data}
    base = Path(path).resolve().parent

    def absolute(key: str, value: Any) -> Any:
        return str(base / value) if key in _PATH_KEYS and isinstance(value, str) and not os.path.isabs(value) else value

    data = {key: absolute(key, value) for key, value in data.items()}
    if isinstance(data.get("sim"), Mapping):
        data["sim"] = {key: absolute(key, value) for key, value in data["sim"].items()}
    return data, run_keys


def _flag_or_file(args: argparse.Namespace, key: str, from_file: dict[str, Any]) -> Any:
    """The flag ``key`` if given, else the TOML key ``key`` (None if neither)."""
    value = getattr(args, key, None)
    return value if value is not None else from_file.get(key)


def _given_as(args: argparse.Namespace, key: str, flag: str, value: Any, flags: Mapping[str, Any]) -> str:
    """How ``value`` of ``key`` was given: ``--flag 'value'`` on the command line, else ``FILE.toml: key = 'value'``."""
    on_line = getattr(args, key, None) is not None or f"sim.{key}" in flags
    return f"{flag} {value!r}" if on_line else f"{args.config}: {key} = {value!r}"


def _osm_query(args: argparse.Namespace, sim: Mapping[str, Any], from_file: dict[str, Any],
               flags: Mapping[str, Any]) -> OsmQuery | None:
    """The ``--place``/``--bbox`` download (flag over TOML key), checked against the other map sources."""
    place, bbox = _flag_or_file(args, "place", from_file), _flag_or_file(args, "bbox", from_file)
    osm_out, osm_cache = getattr(args, "osm_out", None), getattr(args, "osm_cache", None)
    if place is None and bbox is None:
        for flag, value in (("--osm-out", osm_out), ("--osm-cache", osm_cache)):
            if value is not None:
                raise ConfigError(f"{flag} {value}: used only with --place NAME or --bbox W,S,E,N; accepted is "
                                  f"one of them alongside {flag}, or no {flag}")
        return None
    given_sources = {"osm": sim.get("osm"), "net": sim.get("net"), "place": place, "bbox": bbox}
    named = [_given_as(args, key, flag, given_sources[key], flags) for key, flag in _MAP_SOURCES
             if given_sources[key] is not None]
    if len(named) > 1:
        raise ConfigError(f"{' and '.join(named)}: {_ACCEPTED_MAP}")
    if place is not None and not (isinstance(place, str) and place.strip()):
        raise ConfigError(f"{_given_as(args, 'place', '--place', place, flags)}: accepted is a place name Nominatim "
                          "knows, e.g. 'Kotka, Finland'")
    box = parse_bbox(bbox) if bbox is not None else None
    out = Path(osm_out) if osm_out is not None else default_cache_dir() / "osm" / default_out_path(place, box).name
    if not out.name.endswith((".osm", ".osm.gz")):
        raise ConfigError(f"--osm-out {out}: accepted is a file name ending in .osm or .osm.gz")
    return OsmQuery(place, box, out, osm_cache)


def plan_from_args(args: argparse.Namespace) -> RunPlan:
    """The RunPlan of parsed ``run`` arguments (flags over --config file over defaults)."""
    config = getattr(args, "config", None)
    raw, from_file = config_from_toml(config) if config else ({}, {})
    flags = given(args)
    for path, value in flags.items():
        raw = override(raw, path, value)
    sim = {**{path_of(k).split(".", 1)[1]: v for k, v in raw.items() if path_of(k).startswith("sim.")},
           **(raw.get("sim") or {})}
    query = _osm_query(args, sim, from_file, flags)
    if query is not None:
        raw = override(raw, "sim.osm", str(query.out_path))
    raw.setdefault("sim", {})
    export = _flag_or_file(args, "export", from_file)
    if export is not None and not isinstance(export, bool):
        raise ConfigError(f"{config}: export = {export!r}: accepted is true or false")
    out = _flag_or_file(args, "out", from_file)
    if out is not None and not (isinstance(out, (str, os.PathLike)) and str(out).strip()):
        where = "--out" if getattr(args, "out", None) is not None else f"{config}: out ="
        raise ConfigError(f"{where} {out!r}: accepted is a folder path, e.g. results/my-run")
    try:
        mission = Mission.from_mapping(raw, config or "command line")
    except ConfigError as exc:
        raise ConfigError(f"{exc} (from the command line or {config})" if config else str(exc)) from None
    return RunPlan(mission, query, True if export is None else export, None if out is None else os.fspath(out))


def config_from_args(args: argparse.Namespace) -> Mission:
    """The Mission of parsed ``run`` arguments (flags over --config file over defaults)."""
    return plan_from_args(args).mission


def _pct(share: float | None, digits: int = 1) -> str:
    return "n/a" if share is None or not math.isfinite(share) else f"{100.0 * share:.{digits}f} %"


def _num(value: float | None, unit: str, digits: int = 2, scale: float = 1.0) -> str:
    """``value * scale`` with ``digits`` decimals and its unit, 'n/a' for None (JSON's NaN) or a value not finite."""
    return "n/a" if value is None or not math.isfinite(value) else f"{value * scale:.{digits}f}{unit}"


def _altitude(s: dict[str, Any]) -> str:
    if s.get("altitude_mode") == "sea-level":
        return f"altitude {s['altitude_asl_m']:.1f} m above sea level"
    return f"altitude {s['altitude_m']:g} m above the target"


def _slower(s: dict[str, Any]) -> str:
    """', slower than v_min in N slots' for a UAV that cannot hover (N > 0), else ''."""
    slower = s.get("zone_slower_than_vmin_slots")
    return f", slower than v_min in {slower} slots" if slower else ""


def _climb(s: dict[str, Any]) -> str:
    """', plus E kJ to climb H m' when the UAV climbed (work against gravity), else ''."""
    if not s.get("climb_m"):
        return ""
    return f", plus {s['climb_energy_j'] / 1000.0:.2f} kJ to climb {s['climb_m']:.1f} m"


def _slots(n: int) -> str:
    """'1 slot', 'N slots'."""
    return f"{n} slot{'s' * (n != 1)}"


def _after_split(share: float | None, what: str = "after its split") -> str:
    """', <what> X %' for a coverage after a split, '' when there was none (None)."""
    return "" if share is None else f", {what} {_pct(share)}"


def team_lines(team: dict[str, Any]) -> list[str]:
    """The lines of a team's run (``summary.json["metrics"]["team"]``): the team, each target, each UAV."""
    targets, uavs = team["targets"], team["uav_metrics"]
    tracked = sum(t["tracked_slots"] for t in targets)
    covered = sum(t["covered_slots"] for t in targets)
    split = team.get("coverage_after_split_min")
    lines = [f"team: {team['uavs']} UAVs, {team['targets_followed']} target{'s' * (len(targets) > 1)}: coverage "
             f"{_pct(team['coverage_share'], 2)} ({covered} of {tracked} tracked slots)"
             f"{_after_split(split, 'the least after a split')}, longest gap "
             f"{_slots(team['longest_gap_slots'])}, hand-offs {team['hand_offs']}, exposure "
             f"{_num(team['exposure_mean'], ' UAVs')} in the zone per slot; least separation "
             f"{_num(team['min_separation_m'], ' m', 1)}, {_slots(team['slots_below_separation'])} below it; energy "
             f"{_num(team['team_energy_j'], ' kJ', 1, 1e-3)}"]
    if len(targets) > 1:
        lines += [f"  target {t['target']}: coverage {_pct(t['coverage'])} ({t['covered_slots']} of "
                  f"{t['tracked_slots']}){_after_split(t['coverage_after_split'])}, longest gap "
                  f"{_slots(t['longest_gap_slots'])}, hand-offs {t['hand_offs']}" for t in targets]
    lines += [f"  UAV {u['uav']} ({u['model']}): assigned {_slots(u['slots_assigned'])}, kappa "
              f"{_num(u['mean_disguise'], ' /slot')}, energy {_num(u['energy_j'], ' kJ', 1, 1e-3)} over "
              f"{_num(u['length_m'], ' m', 0)}" for u in uavs]
    return lines


def summary_lines(result_summary: dict[str, Any], slot_s: float, out_dir: Path | None) -> list[str]:
    """The lines ``covert-sumo run`` prints (a team's: UAV 0's against target 0, then :func:`team_lines`)."""
    s = result_summary
    team = s.get("team") if isinstance(s.get("team"), dict) else None
    tracked = int(s["slots"]) - int(s["approach_slots"])
    share = s["in_zone_share"]
    inside = round(share * tracked) if isinstance(share, float) and math.isfinite(share) else 0
    reasons = ", ".join(f"{k} {v}" for k, v in sorted(s["replans_by_reason"].items(), key=lambda kv: -kv[1]))
    lines = [
        f"route {s['route_label']} ({len(s['route'])} edges, {s['route_length_m']:.1f} m) "
        f"on {Path(s['network']).name}; "
        f"planner {s['planner']}, predictor {s['predictor']}"
        f"{' (' + s['prediction_speed_model'] + ' speed' if s.get('prediction_speed_model') else ''}"
        f"{', signal timing' if s.get('prediction_signal_timing') else ''}"
        f"{')' if s.get('prediction_speed_model') else ''}, "
        f"replan {s['replan_mode']}, "
        f"lambda {s['lambda']:g}, seed {s['seed']}",
        f"mission: {s['slots']} slots ({s['sim_seconds']:.1f} s simulated), end: {s['end_reason']}"
        f"{' (' + s['end_detail'] + ')' if s.get('interrupted') and s.get('end_detail') else ''}; "
        f"approach {s['approach_slots']} slots; target stopped in {s['target_stopped_slots']} slots",
        f"in zone after approach{' (UAV 0)' if team else ''}: {_pct(share)} ({inside} of {tracked} slots)",
        f"out of zone after approach: {s['out_of_zone_physics']} physics (zone faster than Vmax"
        f"{' or slower than v_min' if s.get('zone_slower_than_vmin_slots') else ''}), "
        f"{s['out_of_zone_planning']} planning/prediction; "
        f"zone faster than Vmax in {s['zone_faster_than_vmax_slots']} slots"
        f"{_slower(s)}",
        f"replans: {s['replans']} ({reasons}); recovery plans {s['recovery_replans']}, "
        f"recovery slots {s['recovery_slots']}",
        f"means after approach: nu {s['mean_speed']:.2f} m/s, |dalpha| {s['mean_abs_dalpha']:.4f} rad/slot "
        f"({s['mean_abs_dalpha'] / slot_s:.4f} rad/s), |dd| {s['mean_abs_dd']:.2f} m/slot, "
        f"kappa {s['mean_disguise']:.2f} /slot, objective {s['mean_objective']:.2f} /slot",
        f"3-D view ({_altitude(s)}): slant distance {s['mean_slant_m']:.1f} m, elevation "
        f"{s['mean_elevation_deg']:.1f} deg, |dalpha3| {s['mean_abs_dalpha_3d']:.4f} rad/slot, |dd3| "
        f"{s['mean_abs_dd_3d']:.2f} m/slot, kappa3 {s['mean_disguise_3d']:.2f} /slot; height above the target "
        f"{s['min_height_above_target_m']:.1f}-{s['max_height_above_target_m']:.1f} m",
        f"energy: {s['energy_j'] / 1000.0:.1f} kJ over {s['length_m']:.0f} m flown{_climb(s)}",
        f"real-time factor: {s['real_time_factor']:.1f} "
        f"({s['sim_seconds']:.1f} s simulated in {s['wall_s']:.1f} s wall); "
        f"planner median {s['planner_ms_median']:.0f} ms, p95 {s['planner_ms_p95']:.0f} ms",
    ]
    if team:
        lines += team_lines(team)
    if s.get("target_faster_than_vmax_slots"):
        lines.append(f"warning: the target was faster than the UAV's Vmax in {s['target_faster_than_vmax_slots']} "
                     "slots (target_faster_than_vmax in steps.csv); the UAV cannot keep up there")
    if s.get("oracle_max_track_deviation_m") is not None:
        lines.append("oracle: recorded vs flown target track differ by at most "
                     f"{s['oracle_max_track_deviation_m']:.3g} m")
    if out_dir is not None:
        lines.append(f"output: {out_dir}")
    return lines


def fetch_extract(query: OsmQuery) -> None:
    """Download the ``--place``/``--bbox`` extract and print it as ``osm fetch`` does (path, source, attribution)."""
    fetch_and_print(query.place, query.bbox, query.out_path, query.cache_dir, build=False)  # run_mission builds it


def export_lines(out_dir: Path) -> list[str]:
    """Export a written run folder (all formats); the lines to print: each file written, each format skipped and why.

    The results are already complete on disk: a failed export raises :class:`OutputError` saying so.
    """
    try:
        report = export_report(out_dir)
    except (CovertSumoError, OSError, RuntimeError) as exc:  # RuntimeError: SUMO's traceExporter.py failed
        raise OutputError(f"{out_dir}: the results are written, but the export failed ({exc}); retry with "
                          f"`covert-sumo export {out_dir}`, or run with --no-export") from exc
    return ([f"export: {path}" for path in report.written]
            + [f"export skipped {fmt}: {reason}" for fmt, reason in report.skipped.items()])


def fast_route_warning(mission: Mission, world: Prepared) -> str | None:
    """The warning line for a route with lanes faster than the UAV's Vmax, a team's largest (None if it has none)."""
    v_max = mission.fastest_v_max()
    fast = fast_lanes(world.net, world.route, v_max)
    if not fast.edges:
        return None
    total_m = route_length_m(world.net, world.route)
    return (f"covert-sumo: warning: route {route_label(sim_of(mission))}: {fast.length_m:.0f} m of its {total_m:.0f} m "
            f"({fast.edges} edge(s)) have lanes faster than {mission.fastest_v_max_name()} = {v_max:g} m/s (up to "
            f"{fast.max_speed_mps:.1f} m/s); the UAV cannot keep up there (`covert-sumo routes` lists auto routes it "
            "can follow)")


def run_command(args: argparse.Namespace) -> int:
    """Fetch the map (--place/--bbox), run the mission, write and export its results, print the summary; returns 0."""
    plan = plan_from_args(args)  # every value checked before the download and SUMO
    mission = plan.mission
    if getattr(args, "out", None) is not None:  # the output folder too, named as the user gave it
        label = "--out"
    elif plan.out is not None:
        label = f"{args.config}: out"
    else:
        label = "output folder"
    out_dir = Path(plan.out) if plan.out else Path("results") / default_run_name(mission)
    check_output_dir(out_dir, label)
    check_run_folder(out_dir, label)
    check_display(mission)
    progress = RunProgress(progress_wanted(bool(getattr(args, "quiet", False))), shape=mission.zone)
    with run_folder_lock(out_dir, label):
        if plan.fetch is not None:
            progress.stage("fetching the OpenStreetMap extract")
            fetch_extract(plan.fetch)
        progress.stage("building or finding the network, resolving the route")
        try:
            world = prepare(mission)  # run_mission finds the same network in the cache
        finally:
            progress.clear()
        warning = fast_route_warning(mission, world)
        if warning is not None:
            print(warning, file=sys.stderr)
        progress.stage("starting SUMO")
        try:
            record = run_mission(mission, ProgressConnection(default_connection(sim_of(mission).gui), progress)
                                 if progress.enabled else None, on_slot=progress.slot if progress.enabled else None)
        finally:
            progress.clear()
        earlier = out_dir.is_dir() and any(out_dir.iterdir())
        out_dir = write_run(record, out_dir)
        for line in summary_lines(record.to_summary(), mission.uav.slot_s, out_dir):
            print(line)
        if earlier:
            print(f"replaced: the earlier run in {out_dir} (its files and exports), as a whole")
        for line in export_lines(out_dir) if plan.export else ():
            print(line)
    return 0


def check_display(mission: Mission) -> None:
    """Refuse ``--gui`` where sumo-gui cannot open a window (no ``DISPLAY`` or ``WAYLAND_DISPLAY``): ConfigError."""
    if mission.sim is not None and mission.sim.gui and not (os.environ.get("DISPLAY")
                                                           or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError("--gui (sim.gui = true): no display to open sumo-gui on (DISPLAY and WAYLAND_DISPLAY are "
                          "not set); accepted is --gui in a graphical session (or ssh -X), else run without --gui")


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry point (``python -m covert_sumo.run_cli``)."""
    parser = argparse.ArgumentParser(prog="covert-sumo run", description=__doc__.splitlines()[0])
    add_run_arguments(parser)
    return run_command(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
