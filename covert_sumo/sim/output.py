"""Results of a co-simulated mission: ``steps.csv``, ``summary.json``, ``uav_fcd.xml``, ``tracks.png``
and, where pyarrow is importable, ``steps.parquet`` (the same table, typed; skipped silently otherwise).

:func:`write_results` writes the files into a hidden staging folder next to the output
folder and then moves them in with ``os.replace`` (the whole folder at once if it did not
exist yet, else file by file), so readers never see a half-written file.

``steps.csv`` has one row per observation k = 0..K (SUMO time ``time_s`` = t_k):

- state at t_k: ``target_*`` (x, y, z [m], pitch [rad, the road's slope, up positive], lon, lat
  [deg], heading [rad, CCW from +x], speed [m/s], SUMO edge and lane), ``target_faster_than_vmax``
  (measured target speed > Vmax: the UAV cannot keep up), ``uav_*`` (x, y, z [m], lon, lat,
  heading), ``d`` [m] and ``alpha`` [rad] of (4)-(5) (horizontal, as in the paper), ``d_3d``
  (slant distance [m]) and ``elevation`` (of the UAV seen from the target [rad]; see
  :mod:`covert_sumo.terrain`), ``in_zone`` (UAV in the nominal zone Φ(q[k])) and ``out_cause``
  (empty when in zone; ``approach``, ``zone-faster-than-vmax`` = physics, or ``planning``);
- the slot [t_k, t_k+1] flown from there (empty in the last row): ``uav_speed`` ν [m/s],
  ``turn_rate`` ω during the arc [rad/s] (±Wmax or 0; 0 on the line part), ``arc_angle`` τ
  [rad], ``phase`` (approach/track/recovery), ``replanned`` and ``replan_reason`` (decided at
  t_k), ``prediction_error_m`` (measured target at t_k vs the pose predicted for t_k; empty right
  after a replan), ``planner_ms`` (wall clock; the only non-deterministic column),
  ``abs_dalpha`` [rad/slot], ``abs_dd`` [m/slot], ``disguise`` κ, their 3-D variants
  ``abs_dalpha_3d`` [rad/slot], ``abs_dd_3d`` [m/slot], ``disguise_3d`` κ3, ``uav_climb_rate``
  [m/s], ``objective_term`` (ν·δ − λκ),
  ``energy_j`` [J], ``zone_speed`` (zone centre speed over the slot [m/s]).

``steps.parquet`` has the columns of ``steps.csv`` with types: ``slot`` int64; ``target_edge``,
``target_lane``, ``out_cause``, ``phase``, ``replan_reason`` strings; ``in_zone``, ``replanned``,
``target_faster_than_vmax`` booleans; all others float64. The slot columns of the last row, and NaN values, are null.

``uav_fcd.xml`` is SUMO FCD XML (``<fcd-export><timestep time=..><vehicle id="uav" .../>``)
with the UAV and the target per timestep: x, y, z [m], angle (SUMO degrees, clockwise from
north), type, speed [m/s], lon/lat when geo-referenced; the target also has lane and pos.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import platform
import shutil
import tempfile
from importlib.metadata import version
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import sumolib

import covert_sumo
from covert_sumo.atomic import current_umask
from covert_sumo.config import check_output_dir
from covert_sumo.errors import OutputError
from covert_sumo.export import FILE_NAMES as EXPORT_FILES
from covert_sumo.geometry import heading_to_sumo_angle, relative_angle, relative_distance
from covert_sumo.metrics import CAUSE_APPROACH
from covert_sumo.mission import MissionResult
from covert_sumo.serialise import csv_cell, json_safe
from covert_sumo.zones import ZoneShape, feasible_zone

OSM_ATTRIBUTION = "© OpenStreetMap contributors, ODbL 1.0"
UAV_TYPE = "uav"
FILES = ("steps.csv", "summary.json", "uav_fcd.xml", "tracks.png")
PARQUET_FILE = "steps.parquet"  # written too where pyarrow is importable
STEP_COLUMNS = (
    "time_s", "slot",
    "target_x", "target_y", "target_z", "target_pitch", "target_lon", "target_lat", "target_heading", "target_speed",
    "target_edge", "target_lane", "target_faster_than_vmax",
    "uav_x", "uav_y", "uav_z", "uav_lon", "uav_lat", "uav_heading", "uav_speed", "uav_climb_rate", "turn_rate",
    "arc_angle", "d", "alpha", "d_3d", "elevation", "abs_dalpha", "abs_dd", "disguise",
    "abs_dalpha_3d", "abs_dd_3d", "disguise_3d", "objective_term", "energy_j",
    "in_zone", "out_cause", "phase", "replanned", "replan_reason", "prediction_error_m", "planner_ms", "zone_speed",
)
NONDETERMINISTIC_COLUMNS = ("planner_ms",)
_STRING_COLUMNS = ("target_edge", "target_lane", "out_cause", "phase", "replan_reason")
_BOOL_COLUMNS = ("in_zone", "replanned", "target_faster_than_vmax")
_INT_COLUMNS = ("slot",)


def step_rows(result: MissionResult, columns: dict[str, list[Any]], w_max: float, shape: ZoneShape) -> list[dict[str, Any]]:
    """The rows of ``steps.csv`` (see module docstring)."""
    m, dec = result.metrics, result.decisions
    target, uav = result.target_pose, result.uav_pose
    n = len(target)
    d = relative_distance(uav[:, :2], target[:, :2])
    alpha = relative_angle(uav[:, :2], target[:, :2], target[:, 2])
    inside0 = bool(feasible_zone(target[0, :2], float(target[0, 2]), shape).contains(uav[0, 0], uav[0, 1]))
    rows = []
    for k in range(n):
        row: dict[str, Any] = {
            "time_s": columns["time_s"][k], "slot": k,
            "target_x": target[k, 0], "target_y": target[k, 1], "target_z": columns["target_z"][k],
            "target_pitch": columns["target_pitch"][k],
            "target_lon": columns["target_lon"][k], "target_lat": columns["target_lat"][k],
            "target_heading": target[k, 2], "target_speed": columns["target_speed"][k],
            "target_edge": columns["target_edge"][k], "target_lane": columns["target_lane"][k],
            "target_faster_than_vmax": columns["target_faster_than_vmax"][k] if "target_faster_than_vmax" in columns
            else None,
            "uav_x": uav[k, 0], "uav_y": uav[k, 1], "uav_z": columns["uav_z"][k],
            "uav_lon": columns["uav_lon"][k], "uav_lat": columns["uav_lat"][k], "uav_heading": uav[k, 2],
            "d": d[k], "alpha": alpha[k], "d_3d": columns["d_3d"][k], "elevation": columns["elevation"][k],
            "in_zone": bool(m.in_zone[k - 1]) if k >= 1 else inside0,
            "out_cause": m.out_cause[k - 1] if k >= 1 else ("" if inside0 else CAUSE_APPROACH),
        }
        if k < n - 1:
            dk = dec[k]
            row.update({
                "uav_speed": dk.speed, "turn_rate": dk.turn_sign * w_max if dk.arc_angle > 0 else 0.0,
                "arc_angle": dk.arc_angle, "phase": dk.phase, "replanned": bool(dk.replan_reason),
                "replan_reason": dk.replan_reason, "prediction_error_m": dk.prediction_error_m,
                "planner_ms": dk.planner_ms,
                "abs_dalpha": m.abs_dalpha[k], "abs_dd": m.abs_dd[k], "disguise": m.disguise[k],
                "abs_dalpha_3d": columns["abs_dalpha_3d"][k], "abs_dd_3d": columns["abs_dd_3d"][k],
                "disguise_3d": columns["disguise_3d"][k], "uav_climb_rate": columns["climb_rate_mps"][k],
                "objective_term": m.objective[k], "energy_j": m.energy_j[k], "zone_speed": m.zone_speed[k],
            })
        rows.append(row)
    return rows


def steps_csv_text(result: MissionResult, columns: dict[str, list[Any]], w_max: float, shape: ZoneShape) -> str:
    """``steps.csv`` as text."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(STEP_COLUMNS)
    for row in step_rows(result, columns, w_max, shape):
        writer.writerow([csv_cell(row.get(c)) for c in STEP_COLUMNS])
    return buf.getvalue()


def _parquet_value(name: str, value: Any) -> Any:
    if value is None:
        return None
    if name in _STRING_COLUMNS:
        return str(value)
    if name in _BOOL_COLUMNS:
        return bool(value)
    if name in _INT_COLUMNS:
        return int(value)
    value = float(value)
    return value if math.isfinite(value) else None


def write_steps_parquet(path: str | os.PathLike[str], result: MissionResult, columns: dict[str, list[Any]],
                        w_max: float, shape: ZoneShape) -> bool:
    """Write the ``steps.csv`` table as Parquet (types in the module docstring); False if pyarrow is missing."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    rows = step_rows(result, columns, w_max, shape)

    def kind(name: str) -> Any:
        if name in _STRING_COLUMNS:
            return pa.string()
        if name in _BOOL_COLUMNS:
            return pa.bool_()
        return pa.int64() if name in _INT_COLUMNS else pa.float64()

    schema = pa.schema([(name, kind(name)) for name in STEP_COLUMNS])
    table = pa.table({name: [_parquet_value(name, row.get(name)) for row in rows] for name in STEP_COLUMNS},
                     schema=schema)
    pq.write_table(table, path)
    return True


def fcd_xml_text(result: MissionResult, columns: dict[str, list[Any]], target_type: str = "covert_target") -> str:
    """SUMO FCD XML of the UAV and the target, one timestep per observation."""
    target, uav, dec = result.target_pose, result.uav_pose, result.decisions
    geo = any(math.isfinite(v) for v in columns["target_lon"])
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<fcd-export xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
           'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/fcd_file.xsd">']
    for k in range(len(target)):
        uav_speed = dec[k].speed if k < len(dec) else (dec[-1].speed if dec else 0.0)
        out.append(f'    <timestep time="{columns["time_s"][k]:.2f}">')
        for vid, pose, z, speed, vtype, lonlat, lane in (
            ("uav", uav[k], columns["uav_z"][k], uav_speed, UAV_TYPE,
             (columns["uav_lon"][k], columns["uav_lat"][k]), None),
            ("target", target[k], columns["target_z"][k], columns["target_speed"][k], target_type,
             (columns["target_lon"][k], columns["target_lat"][k]),
             (columns["target_lane"][k], columns["target_lane_pos"][k])),
        ):
            angle = float(heading_to_sumo_angle(pose[2]))
            attrs = (f'id="{vid}" x="{pose[0]:.4f}" y="{pose[1]:.4f}" z="{z:.4f}" angle="{angle:.4f}" '
                     f'type="{vtype}" speed="{speed:.4f}"')
            if lane is not None:
                attrs += f' pos="{lane[1]:.4f}" lane={quoteattr(str(lane[0]))}'
            if geo:
                attrs += f' lon="{lonlat[0]:.9f}" lat="{lonlat[1]:.9f}"'
            out.append(f"        <vehicle {attrs}/>")
        out.append("    </timestep>")
    out.append("</fcd-export>")
    return "\n".join(out) + "\n"


def summary_dict(result: MissionResult, config_dict: dict[str, Any], files: list[str] | None = None) -> dict[str, Any]:
    """Content of ``summary.json``: config, versions, seed, metrics, timing."""
    s = dict(result.summary)
    return json_safe({
        "config": config_dict,
        "versions": {"sumo": version("eclipse-sumo"), "covert_sumo": covert_sumo.__version__,
                     "python": platform.python_version(), "numpy": np.__version__},
        "seed": s.get("seed", config_dict.get("seed")),
        "end_reason": s.get("end_reason"),
        "real_time_factor": s.get("real_time_factor"),
        "wall_s": s.get("wall_s"),
        "sim_seconds": s.get("sim_seconds"),
        "metrics": s,
        "files": list(FILES) if files is None else list(files),
        "steps_csv_rows": "one row per observation k = 0..K: state at t_k, and the slot [t_k, t_k+1] flown from it "
                          "(slot columns empty in the last row); see covert_sumo.sim.output",
    })


def _draw_network(ax: Any, net: sumolib.net.Net) -> None:
    from matplotlib.collections import LineCollection
    segments = [np.asarray(lane.getShape())[:, :2] for edge in net.getEdges(withInternal=False)
                for lane in edge.getLanes()]
    ax.add_collection(LineCollection(segments, colors="0.7", linewidths=0.4, zorder=1))


def tracks_png(path: Path, result: MissionResult, net: sumolib.net.Net | None, from_osm: bool, title: str) -> None:
    """Plot the road network (thin grey lanes), the target's and the UAV's tracks into ``path``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    target, uav = result.target_pose, result.uav_pose
    fig, ax = plt.subplots(figsize=(8, 8), dpi=120)
    try:
        if net is not None:
            _draw_network(ax, net)
        ax.plot(target[:, 0], target[:, 1], "-", color="tab:red", lw=1.6, label="target (SUMO)", zorder=3)
        ax.plot(uav[:, 0], uav[:, 1], "-", color="tab:blue", lw=1.0, label="UAV", zorder=4)
        ax.plot(*target[0, :2], "o", color="tab:red", ms=5, zorder=5)
        ax.plot(*uav[0, :2], "o", color="tab:blue", ms=5, zorder=5)
        out = ~result.metrics.in_zone
        if out.any():
            ax.plot(uav[1:][out, 0], uav[1:][out, 1], "x", color="tab:orange", ms=4, label="UAV out of zone", zorder=6)
        both = np.vstack([target[:, :2], uav[:, :2]])
        lo, hi = both.min(axis=0) - 100.0, both.max(axis=0) + 100.0
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(title, fontsize=9)
        ax.legend(loc="upper left", fontsize=8)
        if from_osm:
            ax.text(0.99, 0.01, OSM_ATTRIBUTION, transform=ax.transAxes, ha="right", va="bottom", fontsize=7,
                    bbox={"facecolor": "white", "alpha": 0.7, "edgecolor": "none"})
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)


def write_results(out_dir: str | os.PathLike[str], result: MissionResult, columns: dict[str, list[Any]],
                  config_dict: dict[str, Any], *, w_max: float, shape: ZoneShape, net: sumolib.net.Net | None = None,
                  title: str = "") -> Path:
    """Write the result files into ``out_dir`` (atomically, see module docstring); returns ``out_dir``."""
    final = Path(out_dir)
    check_output_dir(final, "output folder")
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
    except OSError as exc:
        raise OutputError(f"output folder {final}: cannot be created ({exc.strerror or exc}); accepted is a "
                          "folder path you can write to") from None
    os.chmod(stage, 0o777 & ~current_umask())  # mkdtemp creates 0700; the result folder gets the usual permissions
    try:
        (stage / "steps.csv").write_text(steps_csv_text(result, columns, w_max, shape), encoding="utf-8")
        (stage / "uav_fcd.xml").write_text(fcd_xml_text(result, columns), encoding="utf-8")
        from_osm = bool(result.summary.get("from_osm", False))
        tracks_png(stage / "tracks.png", result, net, from_osm, title)
        files = list(FILES)
        if write_steps_parquet(stage / PARQUET_FILE, result, columns, w_max, shape):
            files.append(PARQUET_FILE)
        summary = summary_dict(result, config_dict, files)
        (stage / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n", encoding="utf-8")
        if not final.exists():
            os.replace(stage, final)
            return final
        for name in files:
            os.replace(stage / name, final / name)
        for name in (PARQUET_FILE, *EXPORT_FILES.values()):  # an earlier run's table and exports would not match
            if name not in files:
                (final / name).unlink(missing_ok=True)
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return final


def default_run_name(config: Any) -> str:
    """``<route>-<planner>-<predictor>-lam<lambda>-seed<seed>`` (file-name safe).

    An ``auto`` or custom route on a given ``osm``/``net`` file is named after the file too
    (``<file stem>-auto-...``), so runs on different maps do not share a folder; a receding
    horizon, a sea-level altitude and a heightmap add ``-receding``, ``-sea-level`` and
    ``-dem<stem>``.
    """
    route = config.route_label
    source = config.osm or config.net
    if route in ("auto", "custom") and source:
        stem = Path(source).name
        for suffix in (".gz", ".bz2", ".pbf", ".osm", ".xml", ".net"):
            stem = stem.removesuffix(suffix)
        route = f"{stem}-{route}"
    name = f"{route}-{config.planner}-{config.predictor}-lam{config.lam:g}-seed{config.seed}"
    if config.replan != "horizon":
        name += f"-{config.replan}"
    if config.altitude_mode != "above-target":
        name += f"-{config.altitude_mode}"
    if config.heightmap:
        name += f"-dem{Path(config.heightmap).stem}"
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def write_run(config: Any, result: MissionResult, columns: dict[str, list[Any]],
              out_dir: str | os.PathLike[str] | None = None) -> Path:
    """Write a :class:`~covert_sumo.sim.cosim.RunConfig` mission's results (default ``results/<auto name>``)."""
    from covert_sumo.sim.cosim import cached_network

    target = Path(out_dir if out_dir is not None else (config.out or Path("results") / default_run_name(config)))
    network = result.summary.get("network")
    net = cached_network(network) if network else None
    s = result.summary
    title = (f"{config.route_label} ({len(s.get('route', []))} edges, {s.get('route_length_m', 0.0):.0f} m): "
             f"planner {config.planner}, predictor {config.predictor}, lambda {config.lam:g}, seed {config.seed}")
    return write_results(target, result, columns, config.to_dict(), w_max=config.limits.w_max, shape=config.shape,
                         net=net, title=title)
