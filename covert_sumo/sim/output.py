"""Results of a co-simulated mission: the run folder, with the schema and writer of :mod:`covert_sumo.results`.

The folder holds ``steps.csv``, ``summary.json``, ``uav_fcd.xml``, ``tracks.png`` and, where
pyarrow is importable, ``steps.parquet`` (the same table, typed; skipped silently otherwise).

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
from covert_sumo.geometry import heading_to_sumo_angle
from covert_sumo.mission import MissionResult
from covert_sumo.model import Mission, mission_dict
from covert_sumo.results.figure import tracks_png
from covert_sumo.results.schema import (
    EXPORT_FILES,
    FCD_XML,
    NONDETERMINISTIC_COLUMNS,
    RUN_FILES,
    STEP_COLUMNS,
    STEPS_CSV,
    STEPS_PARQUET,
    SUMMARY_JSON,
    TRACKS_PNG,
)
from covert_sumo.results.writer import SumoColumns, steps_csv_text, write_steps_parquet
from covert_sumo.serialise import json_safe
from covert_sumo.sim.cosim import cached_network, route_label, sim_of
from covert_sumo.sim.record import MissionRecord

__all__ = ["FILES", "NONDETERMINISTIC_COLUMNS", "PARQUET_FILE", "STEP_COLUMNS", "default_run_name", "fcd_xml_text",
           "summary_dict", "write_results", "write_run"]

UAV_TYPE = "uav"
FILES = RUN_FILES  # steps.csv, summary.json, uav_fcd.xml, tracks.png
PARQUET_FILE = STEPS_PARQUET  # written too where pyarrow is importable


def fcd_xml_text(result: MissionResult, columns: SumoColumns, target_type: str = "covert_target") -> str:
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


def summary_dict(record: MissionRecord, files: list[str] | None = None) -> dict[str, Any]:
    """Content of ``summary.json``: config, versions, seed, metrics, timing."""
    s = record.to_summary()
    config_dict = mission_dict(record.mission)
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


def write_results(out_dir: str | os.PathLike[str], record: MissionRecord, *, net: sumolib.net.Net | None = None,
                  title: str = "") -> Path:
    """Write the result files of ``record`` into ``out_dir`` (atomically, see module docstring); returns ``out_dir``."""
    result, columns = record.result, record.columns
    w_max, shape = record.mission.uav.w_max, record.mission.zone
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
        (stage / STEPS_CSV).write_text(steps_csv_text(result, columns, w_max=w_max, shape=shape), encoding="utf-8")
        (stage / FCD_XML).write_text(fcd_xml_text(result, columns), encoding="utf-8")
        tracks_png(stage / TRACKS_PNG, result, net, record.facts.from_osm, title)
        files = list(FILES)
        if write_steps_parquet(stage / PARQUET_FILE, record.steps()):
            files.append(PARQUET_FILE)
        summary = summary_dict(record, files)
        (stage / SUMMARY_JSON).write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n", encoding="utf-8")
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


def default_run_name(mission: Mission) -> str:
    """``<route>-<planner>-<predictor>-lam<lambda>-seed<seed>`` (file-name safe).

    An ``auto`` or custom route on a given ``osm``/``net`` file is named after the file too
    (``<file stem>-auto-...``), so runs on different maps do not share a folder; a receding
    horizon, a sea-level altitude and a heightmap add ``-receding``, ``-sea-level`` and
    ``-dem<stem>``.
    """
    sim = sim_of(mission)
    route, source = route_label(sim), sim.osm or sim.net
    if route in ("auto", "custom") and source:
        stem = Path(source).name
        for suffix in (".gz", ".bz2", ".pbf", ".osm", ".xml", ".net"):
            stem = stem.removesuffix(suffix)
        route = f"{stem}-{route}"
    name = f"{route}-{mission.planner.name}-{mission.prediction.name}-lam{mission.disguise.lam:g}-seed{mission.seed}"
    if mission.replanning.mode != "horizon":
        name += f"-{mission.replanning.mode}"
    if mission.altitude.mode != "above-target":
        name += f"-{mission.altitude.mode}"
    if sim.heightmap:
        name += f"-dem{Path(sim.heightmap).stem}"
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def write_run(record: MissionRecord, out_dir: str | os.PathLike[str] | None = None) -> Path:
    """Write a SUMO mission's results (default ``results/<auto name>``)."""
    mission, facts = record.mission, record.facts
    target = Path(out_dir if out_dir is not None else Path("results") / default_run_name(mission))
    net = cached_network(facts.network)
    title = (f"{facts.route_label} ({len(facts.route)} edges, {facts.route_length_m:.0f} m): planner "
             f"{facts.planner}, predictor {facts.predictor}, lambda {facts.lam:g}, seed {facts.seed}")
    return write_results(target, record, net=net, title=title)
