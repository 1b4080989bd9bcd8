"""One run of a batch, as a worker executes it: configuration in, the run folder's files (bytes) out.

:func:`execute` never raises for a failing mission: any ``Exception`` becomes an outcome with
``status = "failed"``, the error and its traceback, so one bad run does not stop a batch. It
writes nothing to the batch folder itself; the process that owns the batch writes the returned
files atomically (:mod:`covert_sumo.batch.store`), so local worker processes and Dask workers on
other machines behave alike.

Files of a run folder:

- ``summary.json``: ``key``, ``status`` (ok | failed), ``kind``, ``scenario``, ``labels`` (grid
  values), ``config`` (resolved), ``metrics`` (:func:`covert_sumo.metrics.summarise` plus run
  facts), ``error``/``traceback`` when failed, ``wall_s``, ``worker`` (host, pid), ``versions``
  (:func:`covert_sumo.versions.software_versions`);
- ``steps.csv``: one row per observation k = 0..K (state at slot k and the slot flown from it;
  same column names as the SUMO runs' ``steps.csv`` of :mod:`covert_sumo.sim.output`);
- SUMO runs add ``uav_fcd.xml`` and ``tracks.png`` (and keep SUMO's own summary under
  ``summary.json["run"]``).
"""

from __future__ import annotations

import json
import os
import socket
import tempfile
import time
import traceback
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from covert_sumo.model import Mission
from covert_sumo.plugins import load_plugins
from covert_sumo.results.writer import steps_csv_bytes
from covert_sumo.serialise import json_safe
from covert_sumo.versions import software_versions


def _mission(config: dict[str, Any]) -> Mission:
    """The mission of a run's resolved configuration (:meth:`RunSpec.config`, without ``road_def``)."""
    return Mission.from_mapping({k: v for k, v in config.items() if k != "road_def"}, "run config")


def run_synthetic(config: dict[str, Any]) -> tuple[dict[str, Any], dict[str, bytes], dict[str, Any]]:
    """Fly one synthetic mission: (metrics, files, extra summary fields)."""
    from ..mission import fly_synthetic
    from ..results.writer import team_files
    from ..roads import paper_road
    from ..team.metrics import TEAM_NUMBERS, team_summary
    from ..team.tracker import fly_team_synthetic
    from ._roads import custom_road

    mission = _mission(config)
    assert mission.road is not None
    road_def = config.get("road_def")
    road = custom_road(**road_def) if road_def is not None else paper_road(mission.road.name)
    files: dict[str, bytes] = {}
    team: dict[str, object] = {}
    if mission.team.uavs > 1:  # a team: steps.csv is UAV 0's, team.csv every UAV's (as a SUMO run)
        flight = fly_team_synthetic(mission, road)
        result, team = flight.results[0], team_summary(flight, mission)
        files.update({name: text.encode("utf-8") for name, text in team_files(flight, mission).items()})
        team = {**{key: team[key] for key in TEAM_NUMBERS}, "team": team}
    else:
        result = fly_synthetic(mission, road)
    slot_s = mission.uav.slot_s
    step = np.hypot(*np.diff(result.target_pose[:, :2], axis=0).T)
    metrics = {**result.summary, "target_speed_mps": float(np.mean(step) / slot_s),
               "sim_seconds": len(result.decisions) * slot_s, **team}
    return metrics, {"steps.csv": steps_csv_bytes(result, w_max=mission.uav.w_max), **files}, {}


def run_sumo(config: dict[str, Any]) -> tuple[dict[str, Any], dict[str, bytes], dict[str, Any]]:
    """Co-simulate one SUMO mission: (metrics, files, extra summary fields)."""
    from ..sim.cosim import run_mission
    from ..sim.output import write_run

    mission = _mission(config)
    record = run_mission(mission)
    with tempfile.TemporaryDirectory(prefix="covert-sumo-run-") as tmp:
        folder = write_run(record, Path(tmp) / "run")
        files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}
    sumo_summary = json.loads(files.pop("summary.json"))
    metrics = dict(sumo_summary.get("metrics", record.to_summary()))
    return metrics, files, {"run": sumo_summary}


def execute(payload: dict[str, Any]) -> dict[str, Any]:
    """Run ``payload`` (a :meth:`RunSpec.payload`); returns {key, status, error, wall_s, files}."""
    t0 = time.perf_counter()
    summary: dict[str, Any] = {"key": payload["key"], "status": "ok", "kind": payload["kind"],
                               "scenario": payload.get("scenario"), "labels": payload.get("labels", {}),
                               "config": payload["config"]}
    files: dict[str, bytes] = {}
    try:
        load_plugins(payload.get("plugins", ()))  # a spawned or remote worker imports them itself
        runner = run_synthetic if payload["kind"] == "synthetic" else run_sumo
        metrics, files, extra = runner(payload["config"])
        summary.update({"metrics": metrics, **extra})
    except Exception as exc:  # noqa: BLE001 - a failing run is recorded, the batch goes on
        files = {}
        summary.update({"status": "failed", "metrics": None, "error": f"{type(exc).__name__}: {exc}",
                        "traceback": traceback.format_exc()})
    wall = time.perf_counter() - t0
    summary.update({"wall_s": wall, "worker": {"host": socket.gethostname(), "pid": os.getpid()},
                    "versions": software_versions(), "finished_utc": datetime.now(UTC).isoformat(timespec="seconds")})
    files["summary.json"] = (json.dumps(json_safe(summary), indent=1, allow_nan=False) + "\n").encode("utf-8")
    return {"key": payload["key"], "status": summary["status"], "error": summary.get("error"), "wall_s": wall,
            "files": files}


def failed_outcome(payload: dict[str, Any], error: BaseException | str, wall_s: float = 0.0) -> dict[str, Any]:
    """Outcome of a run whose worker could not return one (e.g. a Dask worker that died)."""
    text = error if isinstance(error, str) else f"{type(error).__name__}: {error}"
    summary = {"key": payload["key"], "status": "failed", "kind": payload["kind"], "scenario": payload.get("scenario"),
               "labels": payload.get("labels", {}), "config": payload["config"], "metrics": None, "error": text,
               "traceback": None, "wall_s": wall_s, "worker": None, "versions": software_versions(),
               "finished_utc": datetime.now(UTC).isoformat(timespec="seconds")}
    return {"key": payload["key"], "status": "failed", "error": text, "wall_s": wall_s,
            "files": {"summary.json": (json.dumps(json_safe(summary), indent=1) + "\n").encode("utf-8")}}
