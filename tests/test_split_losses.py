"""split_losses lists the uncovered slots of a parted target with its turn and its zone's speed."""

import json
import math
from pathlib import Path

from covert_sumo.studies.split_losses import main

CONFIG = {"zone": {"r1_m": 50.0, "r2_m": 80.0, "mu_rad": math.pi / 4}, "uav": {"slot_s": 1.0, "v_max": 20.0}}


def _run(batch: Path, key: str, route: str, lesser: float, poses: list[tuple[float, float, float, bool]]) -> None:
    """A run folder: target 1 drives ``poses`` (x, y, heading, covered); target 0 is always covered."""
    folder = batch / "runs" / key
    folder.mkdir(parents=True)
    targets = [{"target": 0, "coverage_after_split": 1.0}, {"target": 1, "coverage_after_split": lesser}]
    metrics = {"route_label": route, "seed": 3, "predictor": "oracle", "coverage_after_split_min": lesser,
               "team": {"uavs": 2, "targets": targets}}
    (folder / "summary.json").write_text(json.dumps({"status": "ok", "metrics": metrics, "config": CONFIG}))
    lines = ["slot,target,target_x,target_y,target_heading,covered"]
    for k, (x, y, h, covered) in enumerate(poses):
        lines += [f"{k},0,{x},{y},{h},True", f"{k},1,{x},{y},{h},{covered}"]
    (folder / "targets.csv").write_text("\n".join(lines) + "\n")


def test_a_turn_sharper_than_mu_shows_as_a_zone_faster_than_vmax(tmp_path, capsys) -> None:
    poses = [(0.0, 0.0, 0.0, False), (10.0, 0.0, 0.0, True), (20.0, 0.0, 0.0, False), (20.0, 0.0, 1.2, True)]
    _run(tmp_path, "a", "helsinki-1", 0.9, poses)
    _run(tmp_path, "b", "helsinki-2", 0.97, poses)  # meets the goal: not listed
    _run(tmp_path, "c", "west-oakland-3", 0.5, poses)  # the route faster than Vmax: left out
    assert main([str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    centre = math.dist((20.0 - 65.0, 0.0), (20.0 - 65.0 * math.cos(1.2), -65.0 * math.sin(1.2)))
    assert out == ["helsinki-1 seed 3, 2 UAVs:", "  target 1, 90.0 % after the split; uncovered slots:",
                   f"    slot 2: turn 1.20 rad (mu 0.79), target 0.0 m/s, zone centre {centre:.1f} m/s (Vmax 20)"]
    assert main([str(tmp_path), "--predictor", "route-aware"]) == 0 and capsys.readouterr().out == ""


def test_a_folder_without_runs_is_one_line_and_exit_2(tmp_path, capsys) -> None:
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("split_losses: error: ") and "no run folders" in err
