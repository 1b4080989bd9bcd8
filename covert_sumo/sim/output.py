"""Results of a co-simulated mission: the run folder, with the schema and writer of :mod:`covert_sumo.results`.

The folder holds ``steps.csv``, ``summary.json``, ``uav_fcd.xml``, ``tracks.png``, where
pyarrow is importable ``steps.parquet`` (the same table, typed; skipped silently otherwise) and,
where a prediction kept several branches, ``branches.csv`` (per slot flown, one row per branch:
its weight and the pose it predicted for the slot's end;
:data:`~covert_sumo.results.schema.BRANCH_COLUMNS`).

:func:`write_results` writes the files into a hidden staging folder next to the output
folder (``.<name>.<random>.tmp``) and then renames it into place as a whole, so readers never see
a half-written file nor a mix of two runs. A rerun into the folder of an earlier run replaces
that folder as a whole (its exports too: they belong to the old results): the old folder is
renamed aside (``.<name>.<random>.old``), the new one renamed in, the old one deleted. Leftovers
of a run killed meanwhile are cleaned by the next run into that folder (an ``.old`` folder whose
run folder is missing is renamed back first, so no finished result is lost). An existing folder
that is not empty and not a run folder (:func:`check_run_folder`) is refused, so no file the
project did not write is ever deleted; :func:`run_folder_lock` keeps two runs out of one folder.

``steps.csv`` has one row per observation k = 0..K (SUMO time ``time_s`` = t_k):

- state at t_k: ``target_*`` (x, y, z [m], pitch [rad, the road's slope, up positive], lon, lat
  [deg], heading [rad, CCW from +x], speed [m/s], SUMO edge and lane), ``target_faster_than_vmax``
  (measured target speed > Vmax: the UAV cannot keep up), ``uav_*`` (x, y, z [m], lon, lat,
  heading), ``d`` [m] and ``alpha`` [rad] of (4)-(5) (horizontal, as in the paper), ``d_3d``
  (slant distance [m]) and ``elevation`` (of the UAV seen from the target [rad]; see
  :mod:`covert_sumo.terrain`), ``in_zone`` (UAV in the nominal zone Φ(q[k])) and ``out_cause``
  (empty when in zone; ``approach``, ``zone-faster-than-vmax`` or ``zone-slower-than-vmin`` = physics, or ``planning``);
- the slot [t_k, t_k+1] flown from there (empty in the last row): ``uav_speed`` ν [m/s],
  ``turn_rate`` ω during the arc [rad/s] (±Wmax or 0; 0 on the line part), ``arc_angle`` τ
  [rad], ``phase`` (approach/track/recovery), ``replanned`` and ``replan_reason`` (decided at
  t_k), ``prediction_error_m`` (measured target at t_k vs the pose predicted for t_k, of the
  nearest branch; empty right after a replan), ``prediction_branches`` (routes kept by the
  prediction the slot's plan rests on), ``prediction_true_branch_weight`` (the weight that
  prediction gave the roads the target then drove; for evaluation, empty for a one-route
  prediction), ``planner_ms`` (wall clock; the only non-deterministic column),
  ``abs_dalpha`` [rad/slot], ``abs_dd`` [m/slot], ``disguise`` κ, their 3-D variants
  ``abs_dalpha_3d`` [rad/slot], ``abs_dd_3d`` [m/slot], ``disguise_3d`` κ3, ``uav_climb_rate``
  [m/s], ``objective_term`` (ν·δ − λκ),
  ``energy_j`` [J], ``zone_speed`` (zone centre speed over the slot [m/s]).

``steps.parquet`` has the columns of ``steps.csv`` with types: ``slot`` int64; ``target_edge``,
``target_lane``, ``out_cause``, ``phase``, ``replan_reason`` strings; ``in_zone``, ``replanned``,
``target_faster_than_vmax`` booleans; all others float64. The slot columns of the last row, and NaN values, are null.

``uav_fcd.xml`` is SUMO FCD XML (``<fcd-export><timestep time=..><vehicle id="uav" .../>``)
with the UAV and the target per timestep (a team's: every UAV, then every target, ids ``uav``,
``uav1``, ..., ``target``, ``target1``, ...; :func:`fcd_vehicles`): x, y, z [m], angle (SUMO
degrees, clockwise from north), type, speed [m/s] and lane (empty for a UAV); a target also has
pos. UAV i's z is UAV 0's plus its altitude layer, a target's SUMO's own. It is valid
against SUMO's ``fcd_file.xsd``, which has no lon/lat: the geo FCD (x = lon, y = lat) is an
export (:mod:`covert_sumo.export.fcd`).
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np
import sumolib

from covert_sumo.atomic import current_umask, fsync_dir, write_text_atomic
from covert_sumo.config import check_output_dir
from covert_sumo.errors import ENVIRONMENT_ERRNOS, OutputError, environment_message
from covert_sumo.geometry import heading_to_sumo_angle
from covert_sumo.model import Mission, mission_dict
from covert_sumo.prediction import TargetObservation
from covert_sumo.results.figure import tracks_png
from covert_sumo.results.schema import (
    BRANCHES_CSV,
    EXPORT_FILE_NAMES,
    FCD_XML,
    NONDETERMINISTIC_COLUMNS,
    RUN_FILES,
    STEP_COLUMNS,
    STEPS_CSV,
    STEPS_PARQUET,
    SUMMARY_JSON,
    TARGETS_CSV,
    TEAM_CSV,
    TRACKS_PNG,
    vehicle_id,
)
from covert_sumo.results.writer import (
    branches_csv_text,
    steps_csv_text,
    target_z_m,
    team_files,
    team_uav_z_m,
    write_steps_parquet,
)
from covert_sumo.serialise import json_safe
from covert_sumo.sim.cosim import cached_network, route_label, sim_of
from covert_sumo.sim.record import MissionRecord
from covert_sumo.sim.session import TARGET_TYPE
from covert_sumo.versions import software_versions

__all__ = ["FILES", "NONDETERMINISTIC_COLUMNS", "PARQUET_FILE", "STEP_COLUMNS", "FcdVehicle", "add_summary_files",
           "check_run_folder", "default_run_name", "fcd_vehicles", "fcd_xml_text", "run_folder_lock", "summary_dict",
           "write_results", "write_run"]

UAV_TYPE = "uav"
FILES = RUN_FILES  # steps.csv, summary.json, uav_fcd.xml, tracks.png
PARQUET_FILE = STEPS_PARQUET  # written too where pyarrow is importable
# ours and the exports'
OWN_FILES = frozenset({*RUN_FILES, PARQUET_FILE, BRANCHES_CSV, TEAM_CSV, TARGETS_CSV, *EXPORT_FILE_NAMES})
_OWN_FOLDERS = ("figures",)  # covert-sumo plot RUN_DIR draws into RUN_DIR/figures
_ACCEPTED_OUT = ("accepted is a new or empty folder, or the folder of an earlier covert-sumo run (replaced as a "
                 "whole)")


@dataclass(frozen=True)
class FcdVehicle:
    """One vehicle of ``uav_fcd.xml`` with its values per observation k = 0..K."""

    vehicle_id: str  # uav, uav1, ..., target, target1, ... (covert_sumo.results.schema.vehicle_id)
    vehicle_type: str
    poses: list[tuple[float, float, float]]  # x, y [m], heading [rad, counter-clockwise from +x]
    z_m: list[float]
    speed_mps: list[float]
    lanes: list[tuple[str, float]] | None  # (lane, position along it [m]); None: on no lane (a UAV)


def _on_lane(observation: TargetObservation) -> tuple[str, float]:
    """(lane, position along it [m]) of an observed SUMO target."""
    assert observation.road is not None  # a SUMO observation has its road
    return observation.road.lane_id, observation.road.lane_pos_m


def fcd_vehicles(record: MissionRecord, target_type: str = TARGET_TYPE) -> list[FcdVehicle]:
    """The vehicles of a run's ``uav_fcd.xml``: every UAV (the one, or a team's), then every target.

    A UAV's speed at the last observation, which closes no slot, is that of the slot before (0
    without slots); a team's UAV i flies its altitude layer above UAV 0
    (:func:`~covert_sumo.results.writer.team_uav_z_m`). The targets' values are SUMO's, as observed.
    """
    columns, team = record.columns, record.team
    results = team.results if team is not None else [record.result]
    uav_z = team_uav_z_m(team, record.mission, columns) if team is not None else np.array([columns["uav_z"]])
    out = []
    for i, result in enumerate(results):
        speeds = [d.speed for d in result.decisions]
        speeds += [speeds[-1] if speeds else 0.0] * (len(result.uav_pose) - len(speeds))
        out.append(FcdVehicle(vehicle_id("uav", i), UAV_TYPE, [(x, y, h) for x, y, h in result.uav_pose.tolist()],
                              uav_z[i].tolist(), speeds, None))
    for j, seen in enumerate(record.targets_observed):
        out.append(FcdVehicle(vehicle_id("target", j), target_type, [(o.x, o.y, o.heading) for o in seen],
                              [target_z_m(o) for o in seen], [o.speed for o in seen], [_on_lane(o) for o in seen]))
    return out


def fcd_xml_text(record: MissionRecord, target_type: str = TARGET_TYPE) -> str:
    """SUMO FCD XML of a run's vehicles (:func:`fcd_vehicles`), a timestep per observation (valid: ``fcd_file.xsd``)."""
    times_s = record.columns["time_s"]
    fleet = fcd_vehicles(record, target_type)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           '<fcd-export xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" '
           'xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/fcd_file.xsd">']
    for k, time_s in enumerate(times_s):
        out.append(f'    <timestep time="{time_s:.2f}">')
        for v in fleet:
            x, y, heading = v.poses[k]
            angle = float(heading_to_sumo_angle(heading))
            attrs = (f'id="{v.vehicle_id}" x="{x:.4f}" y="{y:.4f}" z="{v.z_m[k]:.4f}" angle="{angle:.4f}" '
                     f'type="{v.vehicle_type}" speed="{v.speed_mps[k]:.4f}"')
            if v.lanes is not None:
                lane, pos = v.lanes[k]
                attrs += f' pos="{pos:.4f}" lane={quoteattr(lane)}'
            else:  # a UAV is on no lane; SUMO's tools (plot_trajectories.py) read a lane on every vehicle
                attrs += ' lane=""'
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
        "versions": software_versions(),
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


def add_summary_files(run_dir: str | os.PathLike[str], names: list[str]) -> Path:
    """Add ``names`` (files an export wrote into the run folder) to ``summary.json``'s ``files``; its path.

    The summary is rewritten atomically (a reader sees the old or the new one), with the files it
    listed first and each name once.
    """
    path = Path(run_dir) / SUMMARY_JSON
    summary = json.loads(path.read_text(encoding="utf-8"))
    files = list(summary.get("files") or [])
    summary["files"] = files + [name for name in dict.fromkeys(names) if name not in files]
    return write_text_atomic(path, json.dumps(summary, indent=2, sort_keys=False) + "\n")


def write_results(out_dir: str | os.PathLike[str], record: MissionRecord, *, net: sumolib.net.Net | None = None,
                  title: str = "") -> Path:
    """Write the result files of ``record`` into ``out_dir`` (atomically, see module docstring); returns ``out_dir``."""
    result, columns = record.result, record.columns
    w_max, shape = record.mission.uav.w_max, record.mission.zone
    final = Path(out_dir)
    check_output_dir(final, "output folder")
    check_run_folder(final, "output folder")
    try:
        final.parent.mkdir(parents=True, exist_ok=True)
        clean_leftovers(final)
        stage = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent))
    except OSError as exc:
        message = environment_message(exc, f"output folder {final}")
        raise OutputError(message or f"output folder {final}: cannot be created ({exc.strerror or exc}); accepted "
                          "is a folder path you can write to") from None
    os.chmod(stage, 0o777 & ~current_umask())  # mkdtemp creates 0700; the result folder gets the usual permissions
    try:
        (stage / STEPS_CSV).write_text(steps_csv_text(result, columns, w_max=w_max, shape=shape), encoding="utf-8")
        (stage / FCD_XML).write_text(fcd_xml_text(record), encoding="utf-8")
        tracks_png(stage / TRACKS_PNG, result, net, record.facts.from_osm, title)
        files = list(FILES)
        branches = branches_csv_text(result)
        if branches is not None:
            (stage / BRANCHES_CSV).write_text(branches, encoding="utf-8")
            files.append(BRANCHES_CSV)
        if record.team is not None:
            for name, text in team_files(record.team, record.mission, columns,
                                                   record.targets_observed).items():
                (stage / name).write_text(text, encoding="utf-8")
                files.append(name)
        if write_steps_parquet(stage / PARQUET_FILE, record.steps()):
            files.append(PARQUET_FILE)
        summary = summary_dict(record, files)
        (stage / SUMMARY_JSON).write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n", encoding="utf-8")
        for name in files:
            fsync_file(stage / name)
        _swap_in(stage, final)
    except OSError as exc:
        message = environment_message(exc, f"output folder {final}")
        if message is None:
            raise
        raise OutputError(message) from exc
    finally:
        if stage.exists():
            shutil.rmtree(stage, ignore_errors=True)
    return final


def fsync_file(path: Path) -> None:
    """Flush ``path``'s bytes to disk (before its folder is renamed into place)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _swap_in(stage: Path, final: Path) -> None:
    """Rename the complete folder ``stage`` to ``final``; an existing ``final`` is moved aside first, then deleted."""
    if not final.exists():
        os.rename(stage, final)
    else:
        old = final.parent / f".{final.name}.{uuid.uuid4().hex[:8]}.old"
        os.rename(final, old)
        os.rename(stage, final)
        shutil.rmtree(old, ignore_errors=True)
    fsync_dir(final.parent)


def clean_leftovers(final: Path) -> None:
    """Delete what a run killed while writing ``final`` left next to it (``.<name>.*.tmp``, ``.<name>.*.old``).

    When ``final`` is missing but an ``.old`` folder (the earlier run, moved aside) is there, it is
    renamed back first: a kill between the two renames of :func:`_swap_in` loses nothing.
    """
    parent = final.parent
    if not parent.is_dir():
        return
    leftovers = sorted(p for p in parent.iterdir() if p.name.startswith(f".{final.name}.")
                       and p.name.endswith((".tmp", ".old")) and p.is_dir() and not p.is_symlink())
    for p in leftovers:
        if p.name.endswith(".old") and not os.path.lexists(final):
            os.rename(p, final)
        else:
            shutil.rmtree(p, ignore_errors=True)


def check_run_folder(path: str | os.PathLike[str], key: str = "--out") -> None:
    """Refuse (:class:`OutputError`) an output folder that exists, is not empty and is not a run folder of ours.

    A run folder of ours holds only the files a run writes (:data:`OWN_FILES`) and a
    ``summary.json`` that parses as a table. The working folder and its ancestors are refused too:
    a run replaces its folder as a whole.
    """
    folder = Path(path)
    if not folder.is_dir():
        return
    here = Path.cwd().resolve()
    resolved = folder.resolve()
    if resolved == here or resolved in here.parents:
        raise OutputError(f"{key} {folder}: is the working folder or one of its parents, which a run would replace "
                          f"as a whole; {_ACCEPTED_OUT}, e.g. {key} results/my-run")
    try:
        entries = sorted(p.name for p in folder.iterdir())
    except OSError as exc:
        raise OutputError(f"{key} {folder}: cannot list the folder ({exc.strerror or exc}); {_ACCEPTED_OUT}") from None
    if not entries:
        return
    foreign = [name for name in entries if not _is_own_file(name)]
    if not foreign and SUMMARY_JSON in entries and _is_summary(folder / SUMMARY_JSON):
        return
    what = (f"it holds {foreign[0]!r}, which covert-sumo did not write" if foreign
            else f"its {SUMMARY_JSON} is missing or not a run summary")
    raise OutputError(f"{key} {folder}: exists and is not the folder of a covert-sumo run ({what}); {_ACCEPTED_OUT}")


def _is_own_file(name: str) -> bool:
    """True for the name of a file a run, its export or its plots write (:data:`OWN_FILES`, ``figures/``)."""
    return name in OWN_FILES or name in _OWN_FOLDERS


def _is_summary(path: Path) -> bool:
    try:
        return isinstance(json.loads(path.read_text(encoding="utf-8")), dict)
    except (OSError, ValueError):
        return False


@contextlib.contextmanager
def run_folder_lock(out_dir: str | os.PathLike[str], key: str = "--out") -> Iterator[None]:
    """Hold a lock on run folder ``out_dir`` (``.<name>.lock`` beside it); :class:`OutputError` if another run has it.

    Folders created for the lock file are removed again at the end if they are empty (a run that
    fails on its input leaves nothing behind); so is the lock file.
    """
    folder = Path(os.path.abspath(out_dir))
    created = [p for p in (folder.parent, *folder.parent.parents) if not os.path.lexists(p)]
    try:
        folder.parent.mkdir(parents=True, exist_ok=True)
        lock = folder.parent / f".{folder.name}.lock"
        while True:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                    raise OutputError(f"{key} {out_dir}: another covert-sumo run is writing this folder (lock {lock} "
                                      "held); wait for it or use another --out") from None
                raise
            if os.path.lexists(lock) and os.stat(lock).st_ino == os.fstat(fd).st_ino:
                break  # else the holder removed the file meanwhile: lock the new one
            os.close(fd)
    except OSError as exc:
        _remove_empty(created)
        if isinstance(exc, OutputError) or exc.errno in ENVIRONMENT_ERRNOS:
            raise
        raise OutputError(f"{key} {out_dir}: cannot lock the folder ({exc.strerror or exc}); accepted is a folder "
                          "path whose existing parts are folders you can write to") from None
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            lock.unlink()
        os.close(fd)
        _remove_empty(created)


def _remove_empty(folders: list[Path]) -> None:
    """Remove each of ``folders`` (deepest first) that exists and is empty."""
    for p in folders:
        with contextlib.suppress(OSError):
            p.rmdir()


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
