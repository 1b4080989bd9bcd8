"""Relative geometry of the UAV and the target (paper §II, eqs. (4)-(5)).

Angles are radians, counter-clockwise from the +x axis of the local metric frame,
unless a name says ``_deg``. SUMO's navigational angle (degrees clockwise from
north) is converted in exactly one place: :func:`sumo_angle_to_heading`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def wrap_angle(angle: npt.ArrayLike) -> FloatArray:
    """Wrap angles to (-pi, pi]."""
    a = np.asarray(angle, dtype=float)
    wrapped = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def sumo_angle_to_heading(angle_deg: npt.ArrayLike) -> FloatArray:
    """SUMO ``vehicle.getAngle`` (deg, clockwise from north) -> math heading (rad, CCW from +x)."""
    return wrap_angle(np.pi / 2.0 - np.radians(np.asarray(angle_deg, dtype=float)))


def heading_to_sumo_angle(heading: npt.ArrayLike) -> FloatArray:
    """Math heading (rad, CCW from +x) -> SUMO navigational angle in [0, 360) degrees."""
    angle: FloatArray = np.mod(90.0 - np.degrees(np.asarray(heading, dtype=float)), 360.0)
    return angle


def relative_distance(p_xy: npt.ArrayLike, q_xy: npt.ArrayLike) -> FloatArray:
    """Distance d = |p - q| between UAV p and target q [m] (eq. (4)); last axis is (x, y)."""
    diff = np.asarray(p_xy, dtype=float) - np.asarray(q_xy, dtype=float)
    distance: FloatArray = np.hypot(diff[..., 0], diff[..., 1])
    return distance


def relative_angle(p_xy: npt.ArrayLike, q_xy: npt.ArrayLike, target_heading: npt.ArrayLike) -> FloatArray:
    """Angle alpha = atan2(p - q) - phi, wrapped to (-pi, pi] [rad] (eq. (5))."""
    diff = np.asarray(p_xy, dtype=float) - np.asarray(q_xy, dtype=float)
    return wrap_angle(np.arctan2(diff[..., 1], diff[..., 0]) - np.asarray(target_heading, dtype=float))
