"""Zones (constraints (2)-(3)) and the relative geometry (4)-(5)."""

import math

import numpy as np
import pytest

from covert_sumo.errors import ConfigError
from covert_sumo.geometry import (
    heading_to_sumo_angle,
    relative_angle,
    relative_distance,
    sumo_angle_to_heading,
    wrap_angle,
)
from covert_sumo.zones import ZoneShape, feasible_zone


def test_sumo_angle_conversion_round_trips_and_matches_compass():
    # SUMO: 0 deg = north, 90 deg = east, clockwise
    assert sumo_angle_to_heading(0.0) == pytest.approx(math.pi / 2)
    assert sumo_angle_to_heading(90.0) == pytest.approx(0.0)
    assert sumo_angle_to_heading(180.0) == pytest.approx(-math.pi / 2)
    assert abs(sumo_angle_to_heading(270.0)) == pytest.approx(math.pi)
    angles = np.linspace(0, 359.9, 77)
    assert np.allclose(heading_to_sumo_angle(sumo_angle_to_heading(angles)), angles)


def test_wrap_angle_range():
    a = wrap_angle(np.linspace(-20, 20, 1001))
    assert np.all(a > -math.pi) and np.all(a <= math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_relative_geometry_behind_the_target_is_pi():
    assert relative_distance([-65.0, 0.0], [0.0, 0.0]) == pytest.approx(65.0)
    assert abs(relative_angle([-65.0, 0.0], [0.0, 0.0], 0.0)) == pytest.approx(math.pi)
    assert relative_angle([0.0, 10.0], [0.0, 0.0], math.pi / 2) == pytest.approx(0.0)


def test_zone_contains_exactly_the_sector_behind():
    z = feasible_zone((10.0, 5.0), math.pi / 2, ZoneShape())  # target heading north: zone is south
    assert z.contains(10.0, 5.0 - 65.0)
    assert not z.contains(10.0, 5.0 + 65.0)  # in front
    assert not z.contains(10.0, 5.0 - 45.0) and not z.contains(10.0, 5.0 - 85.0)  # radii
    edge = math.pi / 8
    assert z.contains(10.0 + 65 * math.sin(edge - 1e-6), 5.0 - 65 * math.cos(edge - 1e-6))
    assert not z.contains(10.0 + 65 * math.sin(edge + 1e-3), 5.0 - 65 * math.cos(edge + 1e-3))


def test_uncertainty_shrinks_the_zone_and_can_empty_it():
    shape = ZoneShape()
    safe = feasible_zone((0, 0), 0.0, shape, uncertainty_m=5.0)
    assert safe.inner_m == 55.0 and safe.outer_m == 75.0
    assert float(safe.half_width(60.0)) == pytest.approx(math.pi / 8 - math.asin(5 / 60))
    # every point of the safe zone stays in the nominal zone of every target position in the disc
    gx, gy = safe.polar_grid(9, 9)
    rng = np.random.default_rng(0)
    for _ in range(200):
        r, a = 5.0 * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        shifted = feasible_zone((r * math.cos(a), r * math.sin(a)), 0.0, shape)
        assert shifted.contains(gx, gy, tol_m=1e-6).all()
    assert feasible_zone((0, 0), 0.0, shape, uncertainty_m=15.1).empty
    assert feasible_zone((0, 0), 0.0, shape, heading_uncertainty_rad=math.pi / 8).empty
    assert feasible_zone((0, 0), 0.0, shape, uncertainty_m=16).polar_grid(5, 5)[0].size == 0


def test_grid_points_lie_in_the_zone_and_violation_is_zero_only_inside():
    z = feasible_zone((3, -2), 0.7, ZoneShape(), uncertainty_m=2.0, heading_uncertainty_rad=0.05)
    gx, gy = z.polar_grid(12, 16)
    assert len(gx) == 12 * 16 and z.contains(gx, gy).all()
    rng = np.random.default_rng(1)
    px, py = rng.uniform(-120, 120, 5000), rng.uniform(-120, 120, 5000)
    v = z.violation_m(px, py)
    rho, off = z.polar(px, py)
    inside = (rho >= z.inner_m) & (rho <= z.outer_m) & (np.abs(off) <= z.half_width(rho))
    assert np.array_equal(v <= 1e-9, inside)
    assert np.all(v >= 0)


@pytest.mark.parametrize("kwargs", [dict(r1_m=80.0, r2_m=50.0), dict(r1_m=-1.0), dict(mu_rad=0.0), dict(mu_rad=7.0)])
def test_bad_zone_shapes_are_rejected(kwargs):
    with pytest.raises(ConfigError):
        ZoneShape(**kwargs)
