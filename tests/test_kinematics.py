"""The fast one-slot solver against the brentq reference and against integration of (1)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from covert_sumo.errors import ConfigError
from covert_sumo.kinematics import (
    arc_line_endpoint,
    primitive_endpoints,
    sample_manoeuvre,
    slot_speed_heading,
    solve_slot_reference,
    solve_slots,
)

PAPER = dict(slot_s=1.0, v_max=20.0, w_max=1.0)


def random_transitions(n, seed, spread_rad=0.75, reach_m=25.0):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(-50, 50, n), rng.uniform(-50, 50, n)
    heading = rng.uniform(-math.pi, math.pi, n)
    dist = rng.uniform(0.0, reach_m, n)
    bearing = heading + rng.uniform(-spread_rad, spread_rad, n)
    return x, y, heading, x + dist * np.cos(bearing), y + dist * np.sin(bearing)


def bearing_of(x, y, h, xn, yn):
    return math.atan2(-(xn - x) * math.sin(h) + (yn - y) * math.cos(h), (xn - x) * math.cos(h) + (yn - y) * math.sin(h))


@pytest.mark.parametrize("params", [PAPER, dict(slot_s=0.5, v_max=15.0, w_max=1.5),
                                    dict(slot_s=1.0, v_max=30.0, w_max=2.5),
                                    dict(slot_s=1.0, v_max=30.0, w_max=0.5, v_min=12.0)])  # the fixed-wing
def test_fast_solver_matches_reference_on_random_transitions(params):
    n = 30_000 if params is PAPER else 10_000  # 60,000 in all: the scalar reference takes ~1 ms each
    total_turn = params["w_max"] * params["slot_s"]
    x, y, h, xn, yn = random_transitions(n, seed=7, spread_rad=min(0.75, total_turn),
                                         reach_m=1.3 * params["v_max"] * params["slot_s"])
    fast = solve_slots(x, y, h, xn, yn, **params)
    # the scalar reference takes Python floats: the same doubles, and its pure-Python arithmetic runs faster on
    # them than on numpy scalars (the same results, bit for bit)
    x, y, h, xn, yn = (v.tolist() for v in (x, y, h, xn, yn))
    disagreements = 0
    for i in range(n):
        ref = solve_slot_reference(x[i], y[i], h[i], xn[i], yn[i], **params)
        if (ref is None) == bool(np.isfinite(fast.speed[i])):
            # feasibility may differ only on the boundary: bearing limit or speed limit
            near_bearing = abs(abs(bearing_of(x[i], y[i], h[i], xn[i], yn[i])) - total_turn / 2) < 1e-9
            limits = (params["v_max"], params.get("v_min", 0.0))
            unsolved = solve_slot_reference(x[i], y[i], h[i], xn[i], yn[i], **{**params, "v_min": 0.0})
            near_speed = any(abs(s - v) < 1e-9 for s in (unsolved.speed if unsolved else math.nan,
                                                         float(fast.speed[i])) for v in limits)
            assert near_bearing or near_speed, i
            disagreements += 1
            continue
        if ref is not None:
            assert abs(ref.speed - fast.speed[i]) < 1e-8
            assert abs(ref.final_heading - fast.final_heading[i]) < 1e-8
            assert abs(ref.tangent_x - fast.tangent_x[i]) < 1e-6 and abs(ref.tangent_y - fast.tangent_y[i]) < 1e-6
    assert disagreements <= n * 1e-4
    assert 0.2 < np.isfinite(fast.speed).mean() < 0.9  # the sample exercises feasible and infeasible cases


def integrate_unicycle(x, y, h, speed, sign, tau, w_max, slot_s, steps=20_000):
    """Fine fixed-step integration of (1) with the returned controls (midpoint rule)."""
    dt = slot_s / steps
    t_arc = tau / w_max
    for k in range(steps):
        t_mid = (k + 0.5) * dt
        omega = sign * w_max if t_mid < t_arc else 0.0
        h_mid = h + omega * dt / 2
        x += speed * math.cos(h_mid) * dt
        y += speed * math.sin(h_mid) * dt
        h += omega * dt
    return x, y, h


def test_integrating_the_unicycle_lands_within_1cm():
    x, y, h, xn, yn = random_transitions(300, seed=3)
    sol = solve_slots(x, y, h, xn, yn, **PAPER)
    checked = 0
    for i in np.flatnonzero(sol.feasible)[:60]:
        ex, ey, eh = integrate_unicycle(x[i], y[i], h[i], sol.speed[i], sol.turn_sign[i], sol.arc_angle[i], 1.0, 1.0)
        assert math.hypot(ex - xn[i], ey - yn[i]) < 0.01
        assert abs(eh - sol.final_heading[i]) < 1e-3
        checked += 1
    assert checked == 60


def test_bearing_rises_monotonically_to_half_the_turn():
    for total_turn in (0.3, 1.0, 2.0, math.pi):
        tau = np.linspace(0, total_turn, 10_001)
        cx, cy = arc_line_endpoint(tau, total_turn)
        b = np.arctan2(cy, cx)
        assert np.all(np.diff(b) > 0)
        assert b[-1] == pytest.approx(total_turn / 2, abs=1e-12)


def test_points_beyond_half_the_turn_are_unreachable_at_any_speed():
    h = 0.3
    for bearing in (0.5 + 1e-6, -0.5 - 1e-6, 1.0, 3.0):
        speed, _ = slot_speed_heading(0, 0, h, 5 * math.cos(h + bearing), 5 * math.sin(h + bearing),
                                      **{**PAPER, "v_max": 1e9})
        assert np.isnan(speed)
    speed, heading = slot_speed_heading(0, 0, 0.0, 10.0, 0.0, **PAPER)
    assert speed == pytest.approx(10.0) and heading == pytest.approx(0.0)


def test_public_entry_point_broadcasts():
    speed, heading = slot_speed_heading(np.zeros((3, 1)), 0.0, 0.0, np.array([[5.0, 10.0, 30.0]]), 1.0, **PAPER)
    assert speed.shape == heading.shape == (3, 3)
    assert np.isnan(speed[:, 2]).all() and np.isfinite(speed[:, :2]).all()


def test_primitives_and_solver_are_inverse():
    rng = np.random.default_rng(5)
    speed = rng.uniform(0.1, 20, 500)
    arc = rng.uniform(-1, 1, 500)
    h = rng.uniform(-3, 3, 500)
    ex, ey, eh = primitive_endpoints(1.0, 2.0, h, speed, arc, slot_s=1.0, w_max=1.0)
    sol = solve_slots(1.0, 2.0, h, ex, ey, slot_s=1.0, v_max=20.0 + 1e-6, w_max=1.0)
    assert np.allclose(sol.speed, speed, atol=1e-8)
    assert np.allclose(sol.final_heading, eh, atol=1e-8)


@settings(max_examples=200, deadline=None)
@given(st.floats(0.1, 20.0), st.floats(-1.0, 1.0), st.floats(-math.pi, math.pi))
def test_sampled_manoeuvre_is_continuous_and_ends_on_the_waypoint(speed, arc, h):
    ex, ey, eh = primitive_endpoints(0.0, 0.0, h, speed, arc, slot_s=1.0, w_max=1.0)
    t = np.linspace(0.0, 1.0, 201)
    xs, ys, hs = sample_manoeuvre(0.0, 0.0, h, speed, np.sign(arc), abs(arc), t, w_max=1.0)
    assert xs[-1] == pytest.approx(float(ex), abs=1e-9) and ys[-1] == pytest.approx(float(ey), abs=1e-9)
    assert hs[-1] == pytest.approx(float(eh), abs=1e-12)
    steps = np.hypot(np.diff(xs), np.diff(ys))
    assert np.allclose(steps, speed * 0.005, rtol=1e-5, atol=1e-9)  # constant speed (chord of a 0.005 rad arc)


def test_turn_larger_than_half_a_circle_per_slot_is_rejected():
    with pytest.raises(ConfigError, match="w_max \\* slot_s"):
        solve_slots(0, 0, 0, 1, 1, slot_s=1.0, v_max=20.0, w_max=4.0)
