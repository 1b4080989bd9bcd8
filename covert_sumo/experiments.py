"""Synthetic-road experiments of the paper's kind (no SUMO): one mission, and the lambda sweep of Table II."""

from __future__ import annotations

import math

from .config import Disguise, PlannerConfig, UavLimits
from .mission import MissionResult, fly_track
from .planners import make_planner
from .planners.plan import UavState
from .roads import constant_speed_track, paper_road
from .zones import ZoneShape

PAPER_START = UavState(60.0, 0.0, math.pi)  # p[0] = (60, 0) m, theta[0] = pi (paper §IV)


def synthetic_mission(road: str = "road1", lam: float = 5.0, slots: int = 90, planner: str = "heading",
                      config: PlannerConfig | None = None, limits: UavLimits | None = None,
                      seed: int = 0, replan_mode: str = "horizon") -> MissionResult:
    """Fly the online loop with perfect prediction on a synthetic road covered in ``slots`` slots."""
    config = config or PlannerConfig()
    limits = limits or UavLimits()
    disguise = Disguise(lam=lam)
    plan = make_planner(planner, limits, disguise, config, seed)
    track = constant_speed_track(paper_road(road), slots)
    return fly_track(track, plan, config.horizon_slots + config.lookahead_slots, limits, disguise, ZoneShape(),
                     PAPER_START, replan_mode=replan_mode)


TABLE_COLUMNS = ("lam", "mean_speed", "mean_abs_dalpha", "mean_abs_dd", "mean_disguise", "in_zone_share",
                 "recovery_replans", "replans", "approach_slots")


def lambda_table(road: str, lambdas: list[float], slots: int = 90, planner: str = "heading",
                 config: PlannerConfig | None = None) -> list[dict[str, float]]:
    """One row of averaged metrics per lambda (Table II: nu, |alpha dot|, |d dot|, and kappa)."""
    rows = []
    for lam in lambdas:
        s = synthetic_mission(road, lam, slots, planner, config).summary
        rows.append({"lam": lam, **{k: s[k] for k in TABLE_COLUMNS[1:]}})  # type: ignore[misc]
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
