"""One run of a batch, as a worker executes it: configuration in, the run folder's files (bytes) out.

:func:`execute` never raises for a failing mission: any ``Exception`` becomes an outcome with
``status = "failed"``, the error and its traceback, so one bad run does not stop a batch. It
writes nothing to the batch folder itself; the process that owns the batch writes the returned
files atomically (:mod:`covert_sumo.batch.store`), so local worker processes and Dask workers on
other machines behave alike.

Files of a run folder:

- ``summary.json``: ``key``, ``status`` (ok | failed), ``kind``, ``scenario``, ``labels`` (grid
  values), ``config`` (resolved), ``metrics`` (:func:`covert_sumo.metrics.summarise` plus run
  facts), ``error``/``traceback`` when failed, ``wall_s``, ``worker`` (host, pid), ``versions``;
- ``steps.csv``: one row per observation k = 0..K (state at slot k and the slot flown from it;
  same column names as the SUMO runs' ``steps.csv`` of :mod:`covert_sumo.sim.output`);
- SUMO runs add ``uav_fcd.xml`` and ``tracks.png`` (and keep SUMO's own summary under
  ``summary.json["run"]``).
"""

from __future__ import annotations

import csv
import io
import json
import os
import platform
import socket
import tempfile
import time
import traceback
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

import covert_sumo
from covert_sumo.serialise import csv_cell, json_safe

SYNTHETIC_STEP_COLUMNS = (
    "slot", "target_x", "target_y", "target_heading", "uav_x", "uav_y", "uav_heading", "uav_speed", "turn_rate",
    "arc_angle", "d", "alpha", "abs_dalpha", "abs_dd", "disguise", "objective_term", "energy_j", "in_zone",
    "out_cause", "phase", "replanned", "replan_reason", "planner_ms", "zone_speed",
)


def _versions() -> dict[str, str]:
    out = {"covert_sumo": covert_sumo.__version__, "python": platform.python_version(), "numpy": np.__version__}
    try:
        out["sumo"] = version("eclipse-sumo")
    except PackageNotFoundError:  # pragma: no cover - SUMO is a dependency
        pass
    return out


def synthetic_steps_csv(result: Any, w_max: float) -> bytes:
    """``steps.csv`` of a synthetic mission (rows k = 0..K; slot columns empty in the last row)."""
    from ..geometry import relative_angle, relative_distance

    m, dec = result.metrics, result.decisions
    target, uav = result.target_pose, result.uav_pose
    d = relative_distance(uav[:, :2], target[:, :2])
    alpha = relative_angle(uav[:, :2], target[:, :2], target[:, 2])
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(SYNTHETIC_STEP_COLUMNS)
    for k in range(len(target)):
        row: dict[str, Any] = {"slot": k, "target_x": target[k, 0], "target_y": target[k, 1],
                               "target_heading": target[k, 2], "uav_x": uav[k, 0], "uav_y": uav[k, 1],
                               "uav_heading": uav[k, 2], "d": d[k], "alpha": alpha[k]}
        if k >= 1:
            row.update({"in_zone": bool(m.in_zone[k - 1]), "out_cause": m.out_cause[k - 1]})
        if k < len(dec):
            dk = dec[k]
            row.update({"uav_speed": dk.speed, "turn_rate": dk.turn_sign * w_max if dk.arc_angle > 0 else 0.0,
                        "arc_angle": dk.arc_angle, "phase": dk.phase, "replanned": bool(dk.replan_reason),
                        "replan_reason": dk.replan_reason, "planner_ms": dk.planner_ms,
                        "abs_dalpha": m.abs_dalpha[k], "abs_dd": m.abs_dd[k], "disguise": m.disguise[k],
                        "objective_term": m.objective[k], "energy_j": m.energy_j[k], "zone_speed": m.zone_speed[k]})
        writer.writerow([csv_cell(row.get(c)) for c in SYNTHETIC_STEP_COLUMNS])
    return buf.getvalue().encode("utf-8")


def run_synthetic(config: dict[str, Any]) -> tuple[dict[str, Any], dict[str, bytes], dict[str, Any]]:
    """Fly one synthetic mission: (metrics, files, extra summary fields)."""
    from ..config import Disguise, PlannerConfig, UavLimits
    from ..experiments import PAPER_START, synthetic_mission

    planner_config = PlannerConfig(**config["planner_config"])
    limits = UavLimits(**config["limits"])
    if config.get("road_def") is None:
        result = synthetic_mission(config["road"], config["lambda"], config["slots"], config["planner"],
                                   config=planner_config, limits=limits, seed=config["seed"],
                                   replan_mode=config["replan"])
    else:  # a hand-made road: synthetic_mission's loop on the scenario's polyline
        from ..mission import fly_track
        from ..planners import make_planner
        from ..roads import constant_speed_track
        from ..zones import ZoneShape
        from ._roads import custom_road

        road = custom_road(**config["road_def"])
        disguise = Disguise(lam=config["lambda"])
        plan = make_planner(config["planner"], limits, disguise, planner_config, config["seed"])
        track = constant_speed_track(road, config["slots"])
        result = fly_track(track, plan, planner_config.horizon_slots + planner_config.lookahead_slots, limits,
                           disguise, ZoneShape(), PAPER_START, replan_mode=config["replan"])
    step = np.hypot(*np.diff(result.target_pose[:, :2], axis=0).T)
    metrics = {**result.summary, "target_speed_mps": float(np.mean(step) / limits.slot_s),
               "sim_seconds": len(result.decisions) * limits.slot_s}
    return metrics, {"steps.csv": synthetic_steps_csv(result, limits.w_max)}, {}


def run_sumo(config: dict[str, Any]) -> tuple[dict[str, Any], dict[str, bytes], dict[str, Any]]:
    """Co-simulate one SUMO mission: (metrics, files, extra summary fields)."""
    from ..config import PlannerConfig, UavLimits
    from ..sim.cosim import RunConfig, run_mission
    from ..sim.output import write_run
    from ..zones import ZoneShape

    kwargs = dict(config)
    kwargs["planner_config"] = PlannerConfig(**kwargs["planner_config"])
    kwargs["limits"] = UavLimits(**kwargs["limits"])
    kwargs["shape"] = ZoneShape(**kwargs["shape"])
    if isinstance(kwargs.get("route"), list):
        kwargs["route"] = tuple(kwargs["route"])
    run = RunConfig(**kwargs)
    result, columns = run_mission(run)
    with tempfile.TemporaryDirectory(prefix="covert-sumo-run-") as tmp:
        folder = write_run(run, result, columns, out_dir=Path(tmp) / "run")
        files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}
    sumo_summary = json.loads(files.pop("summary.json"))
    metrics = dict(sumo_summary.get("metrics", result.summary))
    return metrics, files, {"run": sumo_summary}


def execute(payload: dict[str, Any]) -> dict[str, Any]:
    """Run ``payload`` (a :meth:`RunSpec.payload`); returns {key, status, error, wall_s, files}."""
    t0 = time.perf_counter()
    summary: dict[str, Any] = {"key": payload["key"], "status": "ok", "kind": payload["kind"],
                               "scenario": payload.get("scenario"), "labels": payload.get("labels", {}),
                               "config": payload["config"]}
    files: dict[str, bytes] = {}
    try:
        runner = run_synthetic if payload["kind"] == "synthetic" else run_sumo
        metrics, files, extra = runner(payload["config"])
        summary.update({"metrics": metrics, **extra})
    except Exception as exc:  # noqa: BLE001 - a failing run is recorded, the batch goes on
        files = {}
        summary.update({"status": "failed", "metrics": None, "error": f"{type(exc).__name__}: {exc}",
                        "traceback": traceback.format_exc()})
    wall = time.perf_counter() - t0
    summary.update({"wall_s": wall, "worker": {"host": socket.gethostname(), "pid": os.getpid()},
                    "versions": _versions(), "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")})
    files["summary.json"] = (json.dumps(json_safe(summary), indent=1, allow_nan=False) + "\n").encode("utf-8")
    return {"key": payload["key"], "status": summary["status"], "error": summary.get("error"), "wall_s": wall,
            "files": files}


def failed_outcome(payload: dict[str, Any], error: BaseException | str, wall_s: float = 0.0) -> dict[str, Any]:
    """Outcome of a run whose worker could not return one (e.g. a Dask worker that died)."""
    text = error if isinstance(error, str) else f"{type(error).__name__}: {error}"
    summary = {"key": payload["key"], "status": "failed", "kind": payload["kind"], "scenario": payload.get("scenario"),
               "labels": payload.get("labels", {}), "config": payload["config"], "metrics": None, "error": text,
               "traceback": None, "wall_s": wall_s, "worker": None, "versions": _versions(),
               "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds")}
    return {"key": payload["key"], "status": "failed", "error": text, "wall_s": wall_s,
            "files": {"summary.json": (json.dumps(json_safe(summary), indent=1) + "\n").encode("utf-8")}}
