"""Synthetic-road experiments of the paper's kind (no SUMO): one mission, and the lambda sweep of Table II."""

from __future__ import annotations

from dataclasses import replace
from typing import cast

from .mission import MissionResult, fly_synthetic
from .model import Mission, SyntheticRoad
from .roads import paper_road


def synthetic_mission(mission: Mission) -> MissionResult:
    """Fly ``mission`` (its ``road`` section names a paper road) with its predictor (perfect by default)."""
    road = mission.road or SyntheticRoad()
    return fly_synthetic(mission, paper_road(road.name))


TABLE_COLUMNS = ("lam", "mean_speed", "mean_abs_dalpha", "mean_abs_dd", "mean_disguise", "in_zone_share",
                 "recovery_replans", "replans", "approach_slots")


def lambda_table(mission: Mission, lambdas: list[float]) -> list[dict[str, float]]:
    """One row of averaged metrics per lambda (Table II: nu, |alpha dot|, |d dot|, and kappa) of ``mission``."""
    rows = []
    for lam in lambdas:
        s = synthetic_mission(replace(mission, disguise=replace(mission.disguise, lam=lam))).summary
        # the summary's values are typed object; these metrics are numbers (the counts ints)
        rows.append({"lam": lam, **{k: cast(float, s[k]) for k in TABLE_COLUMNS[1:]}})
    return rows


def markdown_table(rows: list[dict[str, float]]) -> str:
    """Rows as a Markdown table (nu m/s, |d alpha| rad/slot, |d d| m/slot, kappa)."""
    header = "| λ | ν (m/s) | \\|Δα\\| (rad/slot) | \\|Δd\\| (m/slot) | κ | in zone | recovery replans / replans |"
    lines = [header, "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['lam']:g} | {r['mean_speed']:.2f} | {r['mean_abs_dalpha']:.3f} | {r['mean_abs_dd']:.2f} | "
                     f"{r['mean_disguise']:.2f} | {100 * r['in_zone_share']:.1f} % | "
                     f"{r['recovery_replans']} / {r['replans']} |")
    return "\n".join(lines)
