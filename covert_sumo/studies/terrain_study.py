"""``covert-sumo terrain``: the paper's CoppeliaSim comparison (Figs. 13-14) in SUMO.

An experiment of the studies layer (it runs the co-simulation). A target drives the synthetic hill
road (:func:`covert_sumo.sim.synthetic.hill_road`: 600 m straight, one hill of height H over
x = 100..300 m) and the UAV follows it twice, once per altitude mode (:mod:`covert_sumo.terrain`):
``sea-level`` (constant altitude, h = 40 m above the road's start) and ``above-target`` (height
above the target kept at h). The planner is horizontal, so both runs fly the same horizontal track
(checked: every horizontal metric is equal); what changes is how the target sees the UAV. For each H
the study reports, over the slots in which the target is on the hill (z > 1 cm at either end of the
slot; every slot when H = 0), the mean |Δd3| and |Δα3| of both modes and how much height-keeping
changes them: mean over those slots of |x_sea-level − x_kept|, relative to the mean of x_kept.

Outputs in ``--out`` (default ``results/terrain``), each written atomically: ``terrain.csv``
(one row per height, mode and slot: target z and pitch, UAV z, d, d3, elevation, |Δd|, |Δα|,
|Δd3|, |Δα3|), ``terrain.json`` (the study's rows and settings, read by ``covert-sumo
report``), ``terrain.md`` (the table printed) and ``terrain.png`` (per-slot |Δd3| and |Δα3|
of both modes for the first seed, as the paper's Fig. 14). ``--seeds`` repeats the study for
other draws of SUMO's driver randomness.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from covert_sumo.atomic import write_text_atomic
from covert_sumo.config import check_output_dir
from covert_sumo.errors import ConfigError
from covert_sumo.flags import add_model_flags, given
from covert_sumo.model import Mission, sumo, with_values
from covert_sumo.results.table import StepTable
from covert_sumo.serialise import csv_cell, json_safe
from covert_sumo.sim.cosim import run_mission
from covert_sumo.sim.network import default_cache_dir
from covert_sumo.sim.synthetic import hill_road
from covert_sumo.studies.plots import pyplot, save_figure
from covert_sumo.terrain import ALTITUDE_MODES

DEFAULT_HEIGHTS_M = (0.0, 5.0, 20.0)  # 0: the flat control
ON_HILL_Z_M = 0.01  # the target is on the hill where its z exceeds this [m]
HORIZONTAL = ("abs_dalpha", "abs_dd", "disguise", "uav_speed")
CSV_COLUMNS = ("hill_m", "seed", "mode", "slot", "target_z", "target_pitch", "uav_z", "d", "d_3d", "elevation",
               "abs_dd", "abs_dalpha", "abs_dd_3d", "abs_dalpha_3d")


@dataclass(frozen=True)
class HillResult:
    """Both altitude modes on one hill: the per-slot series and the comparison on the hill slots."""

    hill_m: float
    seed: int  # SUMO and planner seed (the target's driver randomness)
    series: dict[str, dict[str, np.ndarray]]  # mode -> column -> values (K+1 poses; slot columns NaN-padded)
    on_hill: np.ndarray  # slots k with the target on the hill at t_k or t_k+1 (every slot on a flat road)
    horizontal_equal: bool  # every horizontal metric equal in both modes
    in_zone_share: float

    def change(self, column: str) -> tuple[float, float, float]:
        """(mean kept, mean sea-level, mean |sea-level - kept| / mean kept) over the hill slots."""
        kept = self.series["above-target"][column][self.on_hill]
        level = self.series["sea-level"][column][self.on_hill]
        mean_kept = float(np.mean(kept)) if len(kept) else math.nan
        rel = float(np.mean(np.abs(level - kept))) / mean_kept if len(kept) and mean_kept > 0 else math.nan
        return mean_kept, float(np.mean(level)) if len(level) else math.nan, rel


def _series(table: StepTable) -> dict[str, np.ndarray]:
    """Return the float columns the study compares (NaN where empty: the slot columns of the last row)."""
    return {name: np.asarray(table[name], dtype=float) for name in {*CSV_COLUMNS[4:], *HORIZONTAL}}


def run_hill(hill_m: float, mission: Mission | None = None, *, seed: int = 1,
             network_dir: str | os.PathLike[str] | None = None) -> HillResult:
    """Fly the hill road of height ``hill_m`` [m] in both altitude modes (see module docstring).

    ``mission``: everything but the map, route, seed and altitude mode (default: the default mission).
    """
    folder = Path(network_dir) if network_dir is not None else default_cache_dir() / "hill"
    net, route = hill_road(folder / f"hill{hill_m:g}m", hill_m)
    series: dict[str, dict[str, np.ndarray]] = {}
    shares = []
    for mode in ALTITUDE_MODES:
        config = with_values(mission or sumo(), {"sim.net": str(net), "sim.route": tuple(route), "seed": seed,
                                                 "altitude.mode": mode}, "terrain study")
        record = run_mission(config)
        series[mode] = _series(record.steps())
        shares.append(float(record.result.summary["in_zone_share"]))  # type: ignore[arg-type]
    kept, level = series["above-target"], series["sea-level"]
    n = min(len(kept["d"]), len(level["d"]))
    equal = len(kept["d"]) == len(level["d"]) and all(
        np.array_equal(kept[c], level[c], equal_nan=True) for c in (*HORIZONTAL, "d"))
    target_z = kept["target_z"][:n]
    climbing = np.maximum(target_z[:-1], target_z[1:]) > ON_HILL_Z_M  # on the hill at either end of slot k
    on_hill = np.flatnonzero(climbing) if hill_m > 0.0 else np.arange(n - 1)  # flat: every slot
    return HillResult(hill_m, seed, series, on_hill, equal, min(shares))


def study_rows(results: Sequence[HillResult]) -> list[dict[str, Any]]:
    """One record per hill: the comparison the module docstring describes."""
    rows = []
    for r in results:
        dd_kept, dd_level, dd_rel = r.change("abs_dd_3d")
        da_kept, da_level, da_rel = r.change("abs_dalpha_3d")
        rows.append({"hill_m": r.hill_m, "seed": r.seed, "slots_on_hill": len(r.on_hill),
                     "horizontal_equal": r.horizontal_equal,
                     "in_zone_share": r.in_zone_share,
                     "dd3_kept": dd_kept, "dd3_sea_level": dd_level, "dd3_change": dd_rel,
                     "dalpha3_kept": da_kept, "dalpha3_sea_level": da_level, "dalpha3_change": da_rel})
    return rows


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Return the study's table in Markdown."""
    head = ("| hill | seed | slots on hill | in zone | \\|Δd3\\| kept / sea-level [m/slot] | change | "
            "\\|Δα3\\| kept / sea-level [rad/slot] | change | horizontal track equal |\n"
            "|---|---|---|---|---|---|---|---|---|\n")
    body = "".join(
        f"| {r['hill_m']:g} m | {r['seed']} | {r['slots_on_hill']} | {100 * r['in_zone_share']:.1f} % | "
        f"{r['dd3_kept']:.3f} / {r['dd3_sea_level']:.3f} | {100 * r['dd3_change']:.1f} % | "
        f"{r['dalpha3_kept']:.4f} / {r['dalpha3_sea_level']:.4f} | {100 * r['dalpha3_change']:.1f} % | "
        f"{'yes' if r['horizontal_equal'] else 'NO'} |\n" for r in rows)
    return head + body


def summary_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """Per hill height over the seeds: runs, lowest in-zone share, change of |Δd3| and |Δα3| (range, mean)."""
    heights = sorted({r["hill_m"] for r in rows})
    head = ("| hill | runs | in zone (lowest) | change of \\|Δd3\\| (range, mean) "
            "| change of \\|Δα3\\| (range, mean) | "
            "horizontal track equal |\n|---|---|---|---|---|---|\n")

    def spread(values: list[float]) -> str:
        lo, hi, mean = 100 * min(values), 100 * max(values), 100 * sum(values) / len(values)
        return f"{lo:.1f} %" if hi - lo < 0.05 else f"{lo:.1f}–{hi:.1f} %, {mean:.1f} %"

    body = ""
    for h in heights:
        group = [r for r in rows if r["hill_m"] == h]
        body += (f"| {h:g} m | {len(group)} × 2 | {100 * min(r['in_zone_share'] for r in group):.1f} % | "
                 f"{spread([r['dd3_change'] for r in group])} | {spread([r['dalpha3_change'] for r in group])} | "
                 f"{'yes' if all(r['horizontal_equal'] for r in group) else 'NO'} |\n")
    return head + body


def _csv_text(results: Sequence[HillResult]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in results:
        for mode, s in r.series.items():
            for k in range(len(s["d"])):
                writer.writerow([csv_cell(r.hill_m), r.seed, mode, k, *(csv_cell(s[c][k]) for c in CSV_COLUMNS[4:])])
    return buf.getvalue()


def _figure(results: Sequence[HillResult], path: Path) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(len(results), 2, figsize=(10, 3.2 * len(results)), squeeze=False, dpi=110)
    try:
        for row, r in zip(axes, results, strict=False):
            for ax, column, label in ((row[0], "abs_dd_3d", "|Δd3| [m/slot]"),
                                      (row[1], "abs_dalpha_3d", "|Δα3| [rad/slot]")):
                for mode, style in (("sea-level", "-"), ("above-target", "--")):
                    ax.plot(r.series[mode][column], style, lw=1.2, label=f"{mode} altitude")
                if len(r.on_hill):
                    ax.axvspan(r.on_hill[0], r.on_hill[-1] + 1, color="0.9", zorder=0, label="target on the hill")
                ax.set_title(f"hill {r.hill_m:g} m: {label}", fontsize=9)
                ax.set_xlabel("slot")
                ax.legend(fontsize=7)
        save_figure(fig, path)
    finally:
        plt.close(fig)


def terrain_study(heights_m: Sequence[float] = DEFAULT_HEIGHTS_M, out_dir: str | os.PathLike[str] = "results/terrain",
                  *, seeds: Sequence[int] = (1,), mission: Mission | None = None) -> tuple[list[dict[str, Any]], Path]:
    """Run :func:`run_hill` of ``mission`` for each seed and height and write the outputs.

    Returns (rows, output folder).
    """
    bad = [h for h in heights_m if not (isinstance(h, (int, float)) and math.isfinite(h) and 0.0 <= h <= 35.0)]
    if bad or not heights_m:
        raise ConfigError(f"--heights {list(heights_m)!r}: accepted are hill heights in [0, 35] m (the UAV flies "
                          "40 m above the road's start), e.g. 5,20")
    if not seeds or not all(isinstance(v, int) and 0 <= v < 2 ** 31 for v in seeds):
        raise ConfigError(f"--seeds {list(seeds)!r}: accepted are integers in [0, 2^31), e.g. 1,2,3")
    mission = mission or sumo()
    out = Path(out_dir)
    check_output_dir(out, "--out")
    results = [run_hill(float(h), mission, seed=seed) for seed in seeds for h in heights_m]
    rows = study_rows(results)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "terrain.csv", _csv_text(results))
    study = {"seeds": list(seeds), "lambda": mission.disguise.lam, "rows": rows}
    write_text_atomic(out / "terrain.json", json.dumps(json_safe(study), indent=1, allow_nan=False) + "\n")
    write_text_atomic(out / "terrain.md", markdown(rows))
    _figure([r for r in results if r.seed == seeds[0]], out / "terrain.png")  # the first seed
    return rows, out


def _list_of(kind: type, what: str, example: str) -> Any:
    """Argparse type: a comma-separated list of ``kind`` values."""
    def parse(text: str) -> list[Any]:
        try:
            return [kind(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: accepted is a comma-separated list of {what}, e.g. "
                                             f"{example}") from None
    return parse


def add_terrain_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``covert-sumo terrain``."""
    parser.add_argument("--heights", type=_list_of(float, "heights [m]", "5,20"), default=list(DEFAULT_HEIGHTS_M),
                        metavar="H,H",
                        help="hill heights [m] (default 0,5,20: a flat control, the paper's 5 m hill, a higher one)")
    parser.add_argument("--seeds", type=_list_of(int, "integer seeds", "1,2,3"), default=[1], metavar="S,S",
                        help="SUMO and planner seeds, one study per seed (default 1)")
    parser.add_argument("--out", metavar="DIR", default="results/terrain",
                        help="output folder (default results/terrain)")
    add_model_flags(parser, skip=("road", "seed", "altitude", "sim"))


def terrain_command(args: argparse.Namespace) -> int:
    """Run the study of parsed ``terrain`` arguments and print its tables and wall time; returns 0."""
    t0 = time.perf_counter()
    mission = sumo(given(args))  # every value checked before the first run
    rows, out = terrain_study(args.heights, args.out, seeds=args.seeds, mission=mission)
    print(f"hill road (600 m, hill over x = 100..300 m), UAV h = {mission.uav.altitude_m:g} m; both altitude modes "
          "fly the same horizontal "
          "track; means over the slots with the target on the hill (every slot on the flat road); "
          "change = mean |sea-level - kept| / mean kept")
    print(markdown(rows), end="")
    if len(args.seeds) > 1:
        print(f"over seeds {','.join(map(str, args.seeds))}:")
        print(summary_markdown(rows), end="")
    print(f"output: {out} ({time.perf_counter() - t0:.0f} s wall)")
    return 0
