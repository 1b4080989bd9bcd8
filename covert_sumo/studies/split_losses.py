"""Where two targets that part lose coverage: the lost slots of each run's worse-covered target, and how its zone moved.

``python -m covert_sumo.studies.split_losses BATCH_DIR [--predictor NAME] [--below 0.95]`` reads the run
folders of a batch of two targets that part (``runs/<key>/summary.json`` and ``targets.csv``) and, for each
finished run whose lesser target covered less than ``--below`` of its slots after the split (the issue's
per-run goal), prints that target's uncovered slots from its first covered one on: the target's heading
change over the slot [rad] against the zone's sector width mu, its speed [m/s] and the speed of its zone's
centre (the point at the zone's mid radius behind it) [m/s] against the UAV's Vmax. A turn sharper than mu
leaves no place in both the zone before and the one after; a zone faster than Vmax cannot be followed.
``--predictor`` keeps the runs of one predictor (the ``oracle``: what perfect prediction still loses);
west-oakland-3, whose target is faster than Vmax, is left out as in the REPORT's "five routes". The README's
split paragraph quotes it for the ``team-split-other-seeds`` batch's perfect-prediction runs.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

from covert_sumo.errors import InputFileError
from covert_sumo.geometry import wrap_angle
from covert_sumo.studies.report.sections import OUTRUN_ROUTE


def losses(run: Path, below: float) -> list[str]:
    """The report lines of one run folder (none where its targets did not part or both met ``below``)."""
    summary = json.loads((run / "summary.json").read_text(encoding="utf-8"))
    metrics, config = summary.get("metrics") or {}, summary.get("config") or {}
    lesser = metrics.get("coverage_after_split_min")
    if summary.get("status") != "ok" or not isinstance(lesser, (int, float)) or lesser >= below:
        return []
    zone, uav = config["zone"], config["uav"]
    mid_m, slot_s = (zone["r1_m"] + zone["r2_m"]) / 2.0, uav["slot_s"]
    with (run / "targets.csv").open(encoding="utf-8", newline="") as stream:
        rows = list(csv.DictReader(stream))
    out = [f"{metrics['route_label']} seed {metrics['seed']}, {metrics['team']['uavs']} UAVs:"]
    for target in metrics["team"]["targets"]:
        share = target.get("coverage_after_split")
        if not isinstance(share, (int, float)) or share >= below:
            continue
        track = [r for r in rows if int(r["target"]) == target["target"]]
        first = next((i for i, r in enumerate(track) if r["covered"] == "True"), len(track))
        out.append(f"  target {target['target']}, {100 * share:.1f} % after the split; uncovered slots:")
        for now, then in zip(track[first:], track[first + 1:], strict=False):
            if now["covered"] == "True":
                continue
            (x0, y0, h0), (x1, y1, h1) = ((float(r["target_x"]), float(r["target_y"]), float(r["target_heading"]))
                                          for r in (now, then))
            centre_m = math.dist((x0 - mid_m * math.cos(h0), y0 - mid_m * math.sin(h0)),
                                 (x1 - mid_m * math.cos(h1), y1 - mid_m * math.sin(h1)))
            out.append(f"    slot {now['slot']}: turn {abs(float(wrap_angle(h1 - h0))):.2f} rad (mu "
                       f"{zone['mu_rad']:.2f}), target {math.dist((x0, y0), (x1, y1)) / slot_s:.1f} m/s, zone centre "
                       f"{centre_m / slot_s:.1f} m/s (Vmax {uav['v_max']:g})")
    return out


def main(argv: list[str] | None = None) -> int:
    """Print :func:`losses` for every run folder of the batch; exit 2 with a one-line error on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("batch", type=Path)
    parser.add_argument("--predictor", default="", help="only the runs of this predictor")
    parser.add_argument("--below", type=float, default=0.95, help="the per-run goal (share of slots after the split)")
    args = parser.parse_args(argv)
    runs = sorted(p for p in (args.batch / "runs").glob("*") if (p / "summary.json").is_file())
    try:
        if not runs:
            raise InputFileError(f"{args.batch}: no run folders (runs/<key>/summary.json); expected a batch folder")
        for run in runs:
            head = json.loads((run / "summary.json").read_text(encoding="utf-8")).get("metrics") or {}
            if head.get("route_label") == OUTRUN_ROUTE or (args.predictor and head.get("predictor") != args.predictor):
                continue
            for line in losses(run, args.below):
                print(line)
    except (InputFileError, OSError, KeyError, ValueError) as exc:
        print(f"split_losses: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
