"""Altitude modes and the 3-D view metrics of covert_sumo.terrain, against a slow per-slot reference."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from covert_sumo.errors import ConfigError
from covert_sumo.geometry import relative_angle, relative_distance, wrap_angle
from covert_sumo.terrain import ALTITUDE_MODES, uav_altitudes, view_metrics, view_summary


def _rotation(heading: float, pitch: float) -> np.ndarray:
    """Columns: the target's forward, left and up axes in the world (yaw about z, then pitch nose-up)."""
    yaw = np.array([[math.cos(heading), -math.sin(heading), 0.0], [math.sin(heading), math.cos(heading), 0.0],
                    [0.0, 0.0, 1.0]])
    nose_up = np.array([[math.cos(pitch), 0.0, -math.sin(pitch)], [0.0, 1.0, 0.0],
                        [math.sin(pitch), 0.0, math.cos(pitch)]])
    return yaw @ nose_up


def view_reference(uav, target, heading, pitch, eta, slot_s):
    """One slot at a time with explicit rotation matrices and arccos: (slant, elevation, dalpha3, dd3, kappa3, vz)."""
    slant, elevation, seen = [], [], []
    for p, q, phi, gamma in zip(uav, target, heading, pitch, strict=True):
        r = np.subtract(p, q)
        slant.append(math.sqrt(r @ r))
        elevation.append(math.asin(r[2] / slant[-1]))
        local = _rotation(phi, gamma).T @ r
        seen.append(local / math.sqrt(local @ local))
    dalpha = [math.acos(min(1.0, max(-1.0, float(a @ b)))) for a, b in zip(seen, seen[1:], strict=False)]
    dd = [abs(b - a) for a, b in zip(slant, slant[1:], strict=False)]
    vz = [(b[2] - a[2]) / slot_s for a, b in zip(uav, uav[1:], strict=False)]
    return slant, elevation, dalpha, dd, [eta * a + d for a, d in zip(dalpha, dd, strict=True)], vz


coord = st.floats(-200.0, 200.0)
angle = st.floats(-math.pi, math.pi)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(coord, coord, st.floats(-50.0, 80.0), coord, coord, st.floats(-20.0, 20.0), angle,
                          st.floats(-0.3, 0.3)), min_size=2, max_size=8))
def test_view_metrics_match_the_reference(rows) -> None:
    a = np.array(rows)
    uav, target, heading, pitch = a[:, 0:3], a[:, 3:6], a[:, 6], a[:, 7]
    if np.min(np.linalg.norm(uav - target, axis=1)) < 1.0:  # the UAV on top of the target: no direction
        return
    view = view_metrics(uav, target, heading, pitch, eta=50.0, slot_s=2.0)
    slant, elevation, dalpha, dd, kappa, vz = view_reference(uav, target, heading, pitch, 50.0, 2.0)
    assert np.allclose(view.slant_m, slant, atol=1e-9)
    assert np.allclose(view.elevation_rad, elevation, atol=1e-9)
    assert np.allclose(view.abs_dalpha_3d, dalpha, atol=1e-6)  # arccos loses digits near 0 and pi
    assert np.allclose(view.abs_dd_3d, dd, atol=1e-9)
    assert np.allclose(view.disguise_3d, kappa, atol=5e-5)
    assert np.allclose(view.climb_rate_mps, vz, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(coord, coord, coord, coord, angle), min_size=2, max_size=8))
def test_level_flight_on_a_flat_road_is_the_paper_metric(rows) -> None:
    """UAV level with the target, road flat: d3 = d, |dalpha3| = |dalpha| of (5) (for |dalpha| <= pi)."""
    a = np.array(rows)
    uav_xy, target_xy, heading = a[:, 0:2], a[:, 2:4], a[:, 4]
    if np.min(relative_distance(uav_xy, target_xy)) < 1.0:
        return
    zeros = np.zeros(len(a))
    view = view_metrics(np.column_stack([uav_xy, zeros + 7.0]), np.column_stack([target_xy, zeros + 7.0]),
                        heading, zeros, eta=50.0, slot_s=1.0)
    alpha = relative_angle(uav_xy, target_xy, heading)
    assert np.allclose(view.slant_m, relative_distance(uav_xy, target_xy))
    assert np.allclose(view.elevation_rad, 0.0)
    assert np.allclose(view.abs_dalpha_3d, np.abs(wrap_angle(np.diff(alpha))), atol=1e-9)


def test_view_does_not_depend_on_where_the_world_is_turned_or_moved() -> None:
    rng = np.random.default_rng(3)
    uav = rng.uniform(-80, 80, (20, 3)) + [0, 0, 40]
    target = rng.uniform(-80, 80, (20, 3)) * [1, 1, 0.05]
    heading, pitch = rng.uniform(-math.pi, math.pi, 20), rng.uniform(-0.1, 0.1, 20)
    base = view_metrics(uav, target, heading, pitch, 50.0, 1.0)
    turn = 1.1
    rot = np.array([[math.cos(turn), -math.sin(turn), 0], [math.sin(turn), math.cos(turn), 0], [0, 0, 1]])
    moved = view_metrics(uav @ rot.T + [5, -3, 100], target @ rot.T + [5, -3, 100], heading + turn, pitch, 50.0, 1.0)
    for name in ("slant_m", "elevation_rad", "abs_dalpha_3d", "abs_dd_3d", "disguise_3d", "climb_rate_mps"):
        assert np.allclose(getattr(base, name), getattr(moved, name), atol=1e-9), name


def test_a_uav_seen_rising_turns_the_view_upwards() -> None:
    """Straight behind the target, climbing from level to 45 deg up: the view turns by pi/4, d3 grows."""
    target = np.zeros((2, 3))
    uav = np.array([[-50.0, 0.0, 0.0], [-50.0, 0.0, 50.0]])
    view = view_metrics(uav, target, np.zeros(2), np.zeros(2), eta=10.0, slot_s=1.0)
    assert view.abs_dalpha_3d[0] == pytest.approx(math.pi / 4)
    assert view.abs_dd_3d[0] == pytest.approx(50.0 * math.sqrt(2) - 50.0)
    assert view.elevation_rad.tolist() == pytest.approx([0.0, math.pi / 4])
    assert view.climb_rate_mps[0] == pytest.approx(50.0)


def test_altitude_modes() -> None:
    z = np.array([0.0, 2.0, 5.0, 1.0])
    assert uav_altitudes(z, "above-target", 40.0, math.nan).tolist() == [40.0, 42.0, 45.0, 41.0]
    assert uav_altitudes(z, "sea-level", 40.0, 43.0).tolist() == [43.0] * 4
    assert ALTITUDE_MODES == ("above-target", "sea-level")
    with pytest.raises(ConfigError, match="altitude_mode = 'agl': accepted are above-target, sea-level"):
        uav_altitudes(z, "agl", 40.0, 0.0)


def test_view_summary_climb_energy_and_means_after_the_approach() -> None:
    target = np.zeros((4, 3))
    uav = np.array([[-60.0, 0.0, 40.0], [-60.0, 0.0, 42.0], [-60.0, 0.0, 41.0], [-60.0, 0.0, 44.0]])
    view = view_metrics(uav, target, np.zeros(4), np.zeros(4), eta=50.0, slot_s=1.0)
    s = view_summary(view, approach_slots=1, slot_s=1.0, weight_n=20.0)
    assert s["climb_m"] == pytest.approx(5.0)  # +2, -1 (not recovered), +3
    assert s["climb_energy_j"] == pytest.approx(100.0)
    assert s["min_height_above_target_m"] == pytest.approx(40.0)
    assert s["max_height_above_target_m"] == pytest.approx(44.0)
    assert s["max_abs_climb_rate_mps"] == pytest.approx(3.0)
    assert s["mean_abs_dd_3d"] == pytest.approx(np.mean(view.abs_dd_3d[1:]))
    assert s["mean_elevation_deg"] == pytest.approx(math.degrees(np.mean(view.elevation_rad[2:])))


def test_bad_shapes_are_refused() -> None:
    with pytest.raises(ValueError, match="expected"):
        view_metrics(np.zeros((3, 3)), np.zeros((3, 2)), np.zeros(3), np.zeros(3), 50.0, 1.0)
