"""Synthetic roads as polylines, and the target's track along them (pure geometry, no SUMO).

A :class:`Polyline` gives position(s) and heading_at(s) by arc length s [m]. The paper's
roads span x = -100..300 m; ``paper_road`` builds the straight road, Roads 1-3 of
increasing curvature, and a sharp 90-degree turn.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import ConfigError

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Polyline:
    """A road centre line through points (x, y) [m]."""

    x: FloatArray
    y: FloatArray

    def __post_init__(self) -> None:
        if len(self.x) < 2 or len(self.x) != len(self.y):
            raise ConfigError("Polyline: need at least two points with matching x and y")

    @property
    def cumulative_m(self) -> FloatArray:
        """Arc length [m] at each point (0 at the first)."""
        return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.x), np.diff(self.y)))])

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return float(self.cumulative_m[-1])

    def position(self, s: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """x, y [m] at arc length s [m] (clamped to the ends)."""
        cum = self.cumulative_m
        s_m = np.clip(np.asarray(s, dtype=float), 0.0, cum[-1])
        return np.interp(s_m, cum, self.x), np.interp(s_m, cum, self.y)

    def heading_at(self, s: npt.ArrayLike) -> FloatArray:
        """Heading [rad] of the segment containing arc length s [m]."""
        cum = self.cumulative_m
        seg = np.clip(np.searchsorted(cum, np.asarray(s, dtype=float), side="right") - 1, 0, len(cum) - 2)
        return np.arctan2(np.diff(self.y)[seg], np.diff(self.x)[seg])


def paper_road(kind: str, points: int = 801) -> Polyline:
    """A synthetic road over x = -100..300 m: 'straight', 'road1'..'road3' (curvier), or 'turn90'."""
    x = np.linspace(-100.0, 300.0, points)
    amplitudes = {"straight": 0.0, "road1": 15.0, "road2": 30.0, "road3": 45.0}  # [m]
    periods = {"straight": 400.0, "road1": 400.0, "road2": 250.0, "road3": 160.0}  # [m]
    if kind in amplitudes:
        return Polyline(x, amplitudes[kind] * np.sin(2.0 * math.pi * (x + 100.0) / periods[kind]))
    if kind == "turn90":  # east 200 m, a 10 m-radius left turn, then north 190 m
        radius = 10.0
        east = np.linspace(-100.0, 100.0, 201)
        arc = np.linspace(-math.pi / 2, 0.0, 31)[1:]
        north = np.linspace(radius, 200.0, 191)[1:]
        xs = np.concatenate([east, 100.0 + radius * np.cos(arc), np.full(len(north), 100.0 + radius)])
        ys = np.concatenate([np.zeros(len(east)), radius + radius * np.sin(arc), north])
        return Polyline(xs, ys)
    raise ConfigError(f"road kind {kind!r}: accepted are straight, road1, road2, road3, turn90")


def constant_speed_track(road: Polyline, slots: int) -> FloatArray:
    """Target poses (x [m], y [m], heading [rad]) at slots 0..slots, covering the road in ``slots`` slots."""
    if slots < 1:
        raise ConfigError(f"slots = {slots!r}: accepted is an integer >= 1")
    s = np.linspace(0.0, road.length, slots + 1)
    x, y = road.position(s)
    return np.stack([x, y, road.heading_at(np.minimum(s, road.length - 1e-9))], axis=1)
