"""Hand-made synthetic roads for scenario files: corner points joined by straight lines and circular fillets.

A road ``[roads.NAME]`` in a scenario lists its corner points [m]; every interior corner is
rounded by a circular arc of ``turn_radius_m`` [m] (shrunk where a neighbouring segment is
too short for it: the arc's tangent points stay within half of each adjacent segment), so the
target's heading turns continuously, as on a real road. The result is a
:class:`covert_sumo.roads.Polyline` like the paper's Roads 1-3.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..roads import Polyline

ROAD_KEYS = ("points", "turn_radius_m", "arc_step_rad")
DEFAULT_TURN_RADIUS_M = 10.0  # [m]
DEFAULT_ARC_STEP_RAD = math.radians(2.0)  # [rad] between samples on an arc


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def validate_road(name: str, table: Any, where: str) -> dict[str, Any]:
    """The resolved definition of road ``name`` (points as float pairs, radius, arc step); ConfigError if bad."""
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: [roads.{name}] must be a table with keys {', '.join(ROAD_KEYS)}")
    unknown = sorted(set(table) - set(ROAD_KEYS))
    if unknown:
        raise ConfigError(f"{where}: [roads.{name}] unknown key {unknown[0]!r}; accepted keys: {', '.join(ROAD_KEYS)}")
    points = table.get("points")
    if not (isinstance(points, list) and len(points) >= 2
            and all(isinstance(p, list) and len(p) == 2 and all(_number(c) for c in p) for p in points)):
        raise ConfigError(f"{where}: [roads.{name}] points = {points!r}: accepted is a list of at least two "
                          "[x, y] pairs of numbers [m]")
    pts = [[float(p[0]), float(p[1])] for p in points]
    if any(math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-6 for a, b in zip(pts, pts[1:], strict=False)):
        raise ConfigError(f"{where}: [roads.{name}] points: two consecutive points coincide; accepted are distinct "
                          "consecutive points")
    radius = table.get("turn_radius_m", DEFAULT_TURN_RADIUS_M)
    if not (_number(radius) and radius >= 0.0):
        raise ConfigError(f"{where}: [roads.{name}] turn_radius_m = {radius!r}: accepted is a number >= 0 [m]")
    step = table.get("arc_step_rad", DEFAULT_ARC_STEP_RAD)
    if not (_number(step) and 0.0 < step <= 0.5):
        raise ConfigError(f"{where}: [roads.{name}] arc_step_rad = {step!r}: accepted is a number in (0, 0.5] [rad]")
    return {"points": pts, "turn_radius_m": float(radius), "arc_step_rad": float(step)}


def custom_road(points: list[list[float]], turn_radius_m: float = DEFAULT_TURN_RADIUS_M,
                arc_step_rad: float = DEFAULT_ARC_STEP_RAD) -> Polyline:
    """Polyline through ``points`` [m] with every interior corner filleted by an arc of ``turn_radius_m`` [m]."""
    p = np.asarray(points, dtype=float)
    out: list[tuple[float, float]] = [(float(p[0, 0]), float(p[0, 1]))]
    for i in range(1, len(p) - 1):
        a, b, c = p[i - 1], p[i], p[i + 1]
        u, v = b - a, c - b
        lu, lv = float(np.hypot(*u)), float(np.hypot(*v))
        u, v = u / lu, v / lv
        turn = math.atan2(u[0] * v[1] - u[1] * v[0], float(u @ v))  # signed heading change at the corner [rad]
        if abs(turn) < 1e-9 or turn_radius_m <= 0.0 or abs(abs(turn) - math.pi) < 1e-9:
            out.append((float(b[0]), float(b[1])))
            continue
        tangent = turn_radius_m * math.tan(abs(turn) / 2.0)
        tangent = min(tangent, 0.5 * lu, 0.5 * lv)
        radius = tangent / math.tan(abs(turn) / 2.0)
        start = b - u * tangent
        side = 1.0 if turn > 0 else -1.0
        normal = side * np.array([-u[1], u[0]])
        centre = start + radius * normal
        a0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
        n = max(2, int(math.ceil(abs(turn) / arc_step_rad)) + 1)
        for ang in a0 + np.linspace(0.0, turn, n):
            out.append((float(centre[0] + radius * math.cos(ang)), float(centre[1] + radius * math.sin(ang))))
    out.append((float(p[-1, 0]), float(p[-1, 1])))
    xy = np.array(out)
    keep = np.concatenate([[True], np.hypot(*np.diff(xy, axis=0).T) > 1e-9])
    return Polyline(xy[keep, 0], xy[keep, 1])
