"""Flying over terrain: the UAV's altitude modes and the 3-D view of the UAV from the target.

The planner works in the horizontal plane, as the paper does: (4)-(6) define the UAV-target
distance d and angle α between the UAV's ground projection and the target, and the disguise
κ = η|α̇| + |ḋ| keeps that definition whatever the altitude. The altitude only decides the
UAV's z, chosen by one of :data:`ALTITUDE_MODES` (the two cases of the paper's CoppeliaSim
simulation, Figs. 13-14):

- ``above-target``: z_uav[k] = z_target[k] + h, the vertical distance to the target kept
  (what a UAV following terrain does; the paper's "adjusted" case);
- ``sea-level``: z_uav[k] = constant, by default h above the route's start (the paper's
  "unchanged with respect to the sea level" case).

Beside the horizontal metrics, :func:`view_metrics` reports what the target sees in 3-D:

- slant distance d3 = |p_uav - q| [m] and elevation angle ε = atan2(z_uav - z_target, d) [rad]
  of the UAV seen from the target;
- |Δα3| [rad/slot]: the angle between the directions in which the target sees the UAV at t_k
  and t_k+1, each taken in the target's own frame (forward along its heading φ and pitch γ,
  the road's slope; left; up). It is the 3-D form of |Δα|: with the UAV level with the target
  on a flat road it equals |Δα| exactly;
- |Δd3| [m/slot], κ3 = η|Δα3| + |Δd3|, and the UAV's climb rate [m/s] over each slot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import ConfigError

FloatArray = npt.NDArray[np.float64]

ALTITUDE_MODES = ("above-target", "sea-level")
DEFAULT_ALTITUDE_MODE = "above-target"


def check_altitude_mode(mode: object) -> str:
    """``mode`` if it is one of :data:`ALTITUDE_MODES`, else :class:`ConfigError`."""
    if mode not in ALTITUDE_MODES:
        raise ConfigError(f"altitude_mode = {mode!r}: accepted are {', '.join(ALTITUDE_MODES)}")
    return str(mode)


def uav_altitudes(target_z: npt.ArrayLike, mode: str, height_m: float, sea_level_m: float) -> FloatArray:
    """UAV altitude z [m] at each observation of a target at ``target_z`` [m] (see module docstring).

    ``height_m`` is h of ``above-target``; ``sea_level_m`` the constant altitude of ``sea-level``.
    """
    z: FloatArray = np.asarray(target_z, dtype=float)
    if check_altitude_mode(mode) == "above-target":
        above: FloatArray = z + height_m
        return above
    return np.full_like(z, sea_level_m)


@dataclass(frozen=True)
class ViewMetrics:
    """The UAV seen from the target in 3-D: per observation (K+1) and per slot (K)."""

    slant_m: FloatArray  # d3 at t_k [m], (K+1,)
    elevation_rad: FloatArray  # elevation angle of the UAV above the target's horizontal plane [rad], (K+1,)
    abs_dalpha_3d: FloatArray  # |Δα3| [rad per slot], (K,)
    abs_dd_3d: FloatArray  # |Δd3| [m per slot], (K,)
    disguise_3d: FloatArray  # κ3 = η|Δα3| + |Δd3| [per slot], (K,)
    climb_rate_mps: FloatArray  # (z_uav[k+1] - z_uav[k]) / δ [m/s], (K,)


def sight_lines(uav_xyz: FloatArray, target_xyz: FloatArray, heading_rad: FloatArray,
                pitch_rad: FloatArray) -> FloatArray:
    """Unit vectors (K+1, 3) from the target to the UAV in the target's (forward, left, up) frame."""
    r = np.asarray(uav_xyz, dtype=float) - np.asarray(target_xyz, dtype=float)
    cphi, sphi = np.cos(heading_rad), np.sin(heading_rad)
    cgam, sgam = np.cos(pitch_rad), np.sin(pitch_rad)
    forward = np.stack([cgam * cphi, cgam * sphi, sgam], axis=1)
    left = np.stack([-sphi, cphi, np.zeros_like(cphi)], axis=1)
    up = np.stack([-sgam * cphi, -sgam * sphi, cgam], axis=1)
    local = np.stack([np.sum(r * forward, axis=1), np.sum(r * left, axis=1), np.sum(r * up, axis=1)], axis=1)
    unit: FloatArray = local / np.linalg.norm(local, axis=1, keepdims=True)
    return unit


def view_metrics(uav_xyz: npt.ArrayLike, target_xyz: npt.ArrayLike, heading_rad: npt.ArrayLike,
                 pitch_rad: npt.ArrayLike, eta: float, slot_s: float) -> ViewMetrics:
    """3-D view metrics of a flown mission: positions (K+1, 3) [m], target heading and pitch (K+1,) [rad].

    ``eta`` [m/rad] weighs |Δα3| as η weighs |Δα| in (6); ``slot_s`` is δ [s].
    """
    uav = np.asarray(uav_xyz, dtype=float)
    target = np.asarray(target_xyz, dtype=float)
    heading = np.asarray(heading_rad, dtype=float)
    pitch = np.asarray(pitch_rad, dtype=float)
    if not (uav.shape == target.shape and uav.ndim == 2 and uav.shape[1] == 3
            and heading.shape == pitch.shape == (len(uav),)):
        raise ValueError(f"view_metrics: shapes {uav.shape}, {target.shape}, {heading.shape}, {pitch.shape}; "
                         "expected (K+1, 3), (K+1, 3), (K+1,), (K+1,)")
    delta = uav - target
    horizontal = np.hypot(delta[:, 0], delta[:, 1])
    slant = np.linalg.norm(delta, axis=1)
    lines = sight_lines(uav, target, heading, pitch)
    a, b = lines[:-1], lines[1:]
    turned = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))  # accurate at small angles
    abs_dd = np.abs(np.diff(slant))
    return ViewMetrics(slant_m=slant, elevation_rad=np.arctan2(delta[:, 2], horizontal), abs_dalpha_3d=turned,
                       abs_dd_3d=abs_dd, disguise_3d=eta * turned + abs_dd,
                       climb_rate_mps=np.diff(uav[:, 2]) / slot_s)


def view_summary(view: ViewMetrics, approach_slots: int, slot_s: float, weight_n: float) -> dict[str, float]:
    """Aggregates of :class:`ViewMetrics`; means over the slots after the approach, as the horizontal ones.

    ``climb_m`` is the UAV's total climb Σ max(Δz, 0) [m] and ``climb_energy_j`` the work
    against gravity W·climb_m [J] with the UAV's weight ``weight_n`` [N] (descents are not
    recovered), on top of the horizontal propulsion energy of :mod:`covert_sumo.energy`.
    """
    after = slice(approach_slots, None)

    def mean(values: FloatArray) -> float:
        return float(np.mean(values)) if len(values) else math.nan

    height = view.slant_m * np.sin(view.elevation_rad)  # z_uav - z_target [m]
    climb_m = float(np.sum(np.maximum(view.climb_rate_mps * slot_s, 0.0)))
    return {
        "mean_abs_dalpha_3d": mean(view.abs_dalpha_3d[after]),
        "mean_abs_dd_3d": mean(view.abs_dd_3d[after]),
        "mean_disguise_3d": mean(view.disguise_3d[after]),
        "mean_slant_m": mean(view.slant_m[1:][after]),
        "mean_elevation_deg": math.degrees(mean(view.elevation_rad[1:][after])),
        "min_height_above_target_m": float(np.min(height)),
        "max_height_above_target_m": float(np.max(height)),
        "max_abs_climb_rate_mps": float(np.max(np.abs(view.climb_rate_mps))) if len(view.climb_rate_mps) else 0.0,
        "climb_m": climb_m,
        "climb_energy_j": weight_n * climb_m,
    }
