"""Tests of the route-aware predictor (covert_sumo.sim.predictor) on synthetic and shipped networks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sumolib

from covert_sumo.errors import ConfigError, RouteError
from covert_sumo.geometry import wrap_angle
from covert_sumo.model import sumo
from covert_sumo.prediction import ConstantVelocityPredictor, RoadObservation, SignalAhead, TargetObservation
from covert_sumo.sim import network
from covert_sumo.sim.cosim import record_target
from covert_sumo.sim.driver import DriverEstimate, estimate_driver, free_speed_mps, red_light_stop_m, simulate_driver
from covert_sumo.sim.lanes import build_route_path
from covert_sumo.sim.predictor import RouteAwarePredictor
from covert_sumo.sim.routes import KNOWN_ROUTES

H = 10


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Network cache shared by all sim test modules of the session (same path as in test_network)."""
    return tmp_path_factory.getbasetemp() / "network-cache"


def _obs(slot: int, lane: str, lane_pos: float, speed: float, net: sumolib.net.Net,
         **road: object) -> TargetObservation:
    x, y = sumolib.geomhelper.positionAtShapeOffset(net.getLane(lane).getShape(), lane_pos)
    return TargetObservation(slot, x, y, 0.0, speed, RoadObservation(lane.rsplit("_", 1)[0], lane, lane_pos, 0, **road))


def _history(speeds: tuple[float, ...], lanes: tuple[str, ...], **road: object) -> RoadObservation:
    """A road observation with only a speed history (what estimate_driver reads)."""
    return RoadObservation("", "", 0.0, speed_history_mps=speeds, lane_history=lanes, **road)


def _errors(pred: object, track: np.ndarray, observations: list[TargetObservation]) -> np.ndarray:
    """(K, H) distance between the prediction made at each slot and the true track."""
    out = []
    for o in observations[:-1]:
        poses = pred.predict(o, H).poses
        idx = np.minimum(np.arange(o.slot + 1, o.slot + 1 + H), len(track) - 1)
        out.append(np.hypot(poses[:, 0] - track[idx, 0], poses[:, 1] - track[idx, 1]))
    return np.array(out)


def test_straight_lane_exact_at_constant_speed(nets) -> None:
    """On a straight lane at constant speed the prediction is the lane geometry at s + v*k*delta (< 1e-6 m)."""
    path, route = nets["straight"]
    net = network.load_network(path)
    pred = RouteAwarePredictor(net, route, slot_s=1.0, speed_model="constant")
    lane = f"{route[0]}_0"
    shape = net.getLane(lane).getShape()
    obs = _obs(3, lane, 20.0, 7.3, net)
    p = pred.predict(obs, H)
    expected = np.array([sumolib.geomhelper.positionAtShapeOffset(shape, 20.0 + 7.3 * k) for k in range(1, H + 1)])
    assert np.max(np.hypot(*(p.poses[:, :2] - expected).T)) < 1e-6
    assert np.allclose(p.poses[:, 2], 0.0, atol=1e-12)  # the road runs along +x
    assert np.allclose(p.uncertainty_m, 0.5 + np.arange(1, H + 1))
    assert np.all(p.heading_uncertainty_rad == 0.0)
    assert pred.name == "route-aware"


def test_beyond_route_end_stands_still(nets) -> None:
    path, route = nets["straight"]
    net = network.load_network(path)
    pred = RouteAwarePredictor(net, route, slot_s=1.0, base_m=1.0, growth_m_per_slot=2.0, speed_model="constant")
    lane = f"{route[0]}_0"
    end = net.getLane(lane).getShape()[-1]
    p = pred.predict(_obs(0, lane, net.getLane(lane).getLength() - 12.0, 10.0, net), 5)
    assert np.allclose(p.poses[1:, :2], end, atol=1e-9)  # reached after 1.2 slots, then still
    assert np.allclose(p.uncertainty_m, 1.0 + 2.0 * np.arange(1, 6))


def test_path_follows_internal_lanes(nets) -> None:
    """The left turn W2C -> C2N runs through the junction's via lanes (two at the internal junction)."""
    path, route = nets["t"]
    net = network.load_network(path)
    rp = build_route_path(net, tuple(route), f"{route[0]}_0", 0)
    lanes = [lane for lane, _, _ in rp.pieces]
    assert lanes[0] == "W2C_0" and lanes[-1] == "C2N_0"
    assert any(lane.startswith(":") for lane in lanes)
    assert [ri for _, ri, _ in rp.pieces][-1] == 1
    steps = np.hypot(*np.diff(rp.points, axis=0).T)
    drive = np.diff(rp.cum_m)
    assert np.all(drive >= 0.0)
    assert np.all(steps[drive == 0.0] < 1e-9)  # one lane per edge: joints meet exactly, no sideways jumps
    total = sum(net.getLane(lane).getLength() for lane in lanes)
    assert rp.length_m == pytest.approx(total)


def test_turn_error_much_smaller_than_constant_velocity(nets) -> None:
    """At the T junction's left turn, the map-based prediction beats straight-line extrapolation."""
    path, route = nets["t"]
    track, observations, _ = record_target(sumo({"net": str(path), "route": tuple(route), "slots_to_finish": 45}))
    net = network.load_network(path)
    near = np.array([math.hypot(o.x, o.y) < 40.0 for o in observations[:-1]])  # around the junction at (0, 0)
    assert near.sum() >= 3
    ra = _errors(RouteAwarePredictor(net, route, 1.0), track, observations)[near]
    cv = _errors(ConstantVelocityPredictor(1.0), track, observations)[near]
    assert ra[:, :5].max() < 0.35 * cv[:, :5].max()
    assert ra.mean() < 0.35 * cv.mean()


def test_signals_speed_model_stops_at_red_light(nets) -> None:
    """With the 'signals' model the prediction stops at a red light's stop line instead of running through."""
    path, route = nets["tls"]
    net = network.load_network(path)
    lane = f"{route[0]}_0"
    length = net.getLane(lane).getLength()
    red = {"signals_ahead": (SignalAhead(30.0, "r"),), "accel_mps2": 0.0, "allowed_speed_mps": 13.89,
           "max_accel_mps2": 2.6, "max_decel_mps2": 4.5}
    obs = _obs(0, lane, length - 30.0, 8.0, net, **red)
    stop = RouteAwarePredictor(net, route, 1.0, speed_model="signals").predict(obs, H).poses
    const = RouteAwarePredictor(net, route, 1.0, speed_model="constant").predict(obs, H).poses
    stop_line = np.array(sumolib.geomhelper.positionAtShapeOffset(net.getLane(lane).getShape(), length - 1.0))
    assert np.allclose(stop[4:, :2], stop_line, atol=1e-9)
    assert np.hypot(*(const[-1, :2] - stop_line)) > 40.0
    green = dict(red, signals_ahead=(SignalAhead(30.0, "G"),), accel_mps2=2.0, allowed_speed_mps=12.0)
    moving = RouteAwarePredictor(net, route, 1.0, speed_model="signals").travel_m(
        _obs(0, lane, 10.0, 2.0, net, **green), 6)
    expected = [2 * t + 1.3 * t * t if t < 10 / 2.6 else 2 * (10 / 2.6) + 1.3 * (10 / 2.6) ** 2 + 12 * (t - 10 / 2.6)
                for t in range(1, 7)]
    assert np.allclose(moving, expected)


def test_fallback_without_lane_data_is_constant_velocity(nets) -> None:
    path, route = nets["straight"]
    pred = RouteAwarePredictor(network.load_network(path), route, slot_s=1.0)
    obs = TargetObservation(0, 1.0, 2.0, 0.3, 5.0)
    assert np.allclose(pred.predict(obs, 4).poses, ConstantVelocityPredictor(1.0).predict(obs, 4).poses)
    assert pred.fallbacks == 1


def test_invalid_arguments(nets) -> None:
    path, route = nets["straight"]
    net = network.load_network(path)
    with pytest.raises(RouteError):
        RouteAwarePredictor(net, ["no-such-edge"], 1.0)
    with pytest.raises(ConfigError):
        RouteAwarePredictor(net, route, 0.0)
    with pytest.raises(ConfigError):
        RouteAwarePredictor(net, route, 1.0, speed_model="psychic")


def test_helsinki_route_path_is_continuous(shared_cache: Path) -> None:
    """Known route helsinki-1: one polyline through all 14 edges and their junctions, no gaps."""
    net = network.load_network(network.build_network(network.NETWORKS_DIR / "Helsinki.osm.gz", shared_cache))
    route = list(KNOWN_ROUTES["helsinki-1"])
    pred = RouteAwarePredictor(net, route, 1.0)
    edges = [net.getLane(lane).getEdge().getID() for lane, _, _ in pred.main_path.pieces]
    assert [e for e in edges if not e.startswith(":")] == route
    steps = np.hypot(*np.diff(pred.main_path.points, axis=0).T)
    assert steps.max() < 200.0
    jumps = steps[np.diff(pred.main_path.cum_m) == 0.0]
    assert jumps.size == 0 or jumps.max() < 4.0  # only duplicate joints or sideways lane switches
    sumo_edges = sum(net.getEdge(e).getLength() for e in route)
    assert sumo_edges < pred.route_length_m < sumo_edges + 300.0  # plus the junction (internal) lanes


def test_body_heading_is_sumos_vehicle_angle(nets) -> None:
    """SUMO's vehicle angle is the back-to-front chord, not the lane tangent; the prediction uses the chord."""
    path, route = nets["t"]
    net = network.load_network(path)
    track, observations, _ = record_target(sumo({"net": str(path), "route": tuple(route), "slots_to_finish": 45}))
    pred = RouteAwarePredictor(net, route, 1.0)
    chord, tangent = [], []
    for o in observations:
        assert o.road is not None and o.road.route_index is not None and o.road.vehicle_length_m is not None
        rp, start = pred.locate(o.road.lane_id, o.road.route_index)
        s = start + o.road.lane_pos_m
        chord.append(abs(wrap_angle(rp.body_heading(np.array([s]), o.road.vehicle_length_m)[0] - o.heading)))
        tangent.append(abs(wrap_angle(rp.at(np.array([s]))[2][0] - o.heading)))
    assert max(chord) < 0.01
    assert max(tangent) > 0.15  # in the turn the front's lane tangent is far off the body's heading


def test_free_speed_is_the_braking_envelope() -> None:
    """From free_speed_mps, braking by decel*dt per step covers at most the gap before reaching the target speed."""
    rng = np.random.default_rng(3)

    def distance(v0: float, target: float, decel: float, dt: float) -> float:
        d, v = 0.0, v0
        while v > target + 1e-12:
            d, v = d + v * dt, v - decel * dt
        return d

    for _ in range(300):
        gap, decel, dt = rng.uniform(0.0, 80.0), rng.uniform(1.0, 6.0), rng.choice([0.5, 1.0])
        target = 0.0 if rng.random() < 0.5 else rng.uniform(0.0, 15.0)
        v = free_speed_mps(gap, target, decel, dt)
        assert v >= target
        assert distance(v, target, decel, dt) <= gap + 1e-9
        if v > target + 1e-6:
            assert distance(1.01 * v + 0.01, target, decel, dt) > gap  # the largest such speed


def test_driver_model_slows_for_the_turn_and_stops_at_red(nets) -> None:
    """The driver model brakes to the slower internal lane of the left turn and stands 1 m before a red light."""
    path, route = nets["tls"]
    net = network.load_network(path)
    rp = build_route_path(net, tuple(route), f"{route[0]}_0", 0)
    driver = DriverEstimate(speed_ratio=1.0, accel_mps2=2.0, decel_mps2=4.5)
    lane_end = net.getLane(f"{route[0]}_0").getLength()
    s = simulate_driver(rp, lane_end - 60.0, 13.89, 12, 1.0, driver)
    v = np.diff(np.concatenate([[0.0], s]))
    turn_start = rp.pieces[1][2]  # the first internal lane of the turn
    turn_limit = rp.piece_speed_mps[1]
    assert turn_limit < 13.0
    on_turn = lane_end - 60.0 + s >= turn_start
    assert on_turn.any() and v[on_turn][0] <= turn_limit + 1e-9  # slowed down by the turn's start
    assert np.all(np.abs(np.diff(v)) <= 4.5 + 1e-9)  # within the deceleration and acceleration limits
    stop = red_light_stop_m(((40.0, "r"),), 10.0, 4.5)
    assert stop == pytest.approx(39.0)
    s = simulate_driver(rp, lane_end - 40.0, 10.0, 10, 1.0, driver, lane_end - 40.0 + stop)
    assert s[-1] == pytest.approx(39.0, abs=1e-6) and np.all(np.diff(s) >= 0.0)
    assert red_light_stop_m(((5.0, "y"),), 12.0, 4.5) is None  # too close to stop at yellow
    assert red_light_stop_m(((40.0, "G"), (90.0, "r")), 10.0, 4.5) == pytest.approx(89.0)


def test_estimate_driver_from_speed_history(nets) -> None:
    path, route = nets["t"]
    net = network.load_network(path)
    lanes = ("W2C_0",) * 12
    dawdling = _history((12.9, 12.6, 13.3, 12.8, 12.5, 13.0, 12.7, 13.1, 12.8, 12.9, 12.6, 12.8), lanes)
    d = estimate_driver(net, dawdling, 1.0)
    assert d.speed_ratio == pytest.approx(12.8 / 13.89, abs=0.01) and d.speed_cap_mps == math.inf
    slow = _history((8.9,) * 12, lanes)  # well below the limit: its own speed
    d = estimate_driver(net, slow, 1.0)
    assert d.speed_cap_mps == pytest.approx(8.9) and d.cruise_mps(6.5) == pytest.approx(6.5)
    starting = _history((0.0, 0.0, 1.9, 3.9, 5.9, 7.9), lanes[:6], max_accel_mps2=2.6)
    d = estimate_driver(net, starting, 1.0)
    assert d.accel_mps2 == pytest.approx(2.0, abs=0.05) and d.speed_ratio == 1.0  # no cruising sample yet
    none = _history((), ())
    assert estimate_driver(net, none, 1.0).accel_mps2 == 2.6 and estimate_driver(net, none, 1.0).decel_mps2 == 4.5


def test_driver_model_beats_constant_speed_at_a_traffic_light(nets) -> None:
    """SUMO's default car on the traffic-light junction: braking, waiting, starting, turning."""
    path, route = nets["tls"]
    track, observations, _ = record_target(sumo({"net": str(path), "route": tuple(route)}))
    assert sum(o.speed < 0.01 for o in observations) >= 8
    net = network.load_network(path)
    driver = _errors(RouteAwarePredictor(net, route, 1.0), track, observations)
    constant = _errors(RouteAwarePredictor(net, route, 1.0, speed_model="constant"), track, observations)
    assert driver.mean() < 0.4 * constant.mean()
    assert driver[:, 4].mean() < 0.4 * constant[:, 4].mean()


def test_signal_timing_predicts_the_start(nets) -> None:
    """With announced switching times, a target waiting at red is predicted to start when the light turns green."""
    path, route = nets["tls"]
    net = network.load_network(path)
    lane = f"{route[0]}_0"
    pos = net.getLane(lane).getLength() - 1.0
    timing = {"signals_ahead": (SignalAhead(1.0, "r", ((0.0, "r"), (3.0, "G"))),)}
    obs = _obs(0, lane, pos, 0.0, net, **timing)
    travel = RouteAwarePredictor(net, route, 1.0, signal_timing=True).travel_m(obs, 6)
    assert np.allclose(travel[:3], 0.0)  # SUMO switches at the start of the step beginning at t = 3 s
    assert travel[3] == pytest.approx(2.6) and np.all(np.diff(travel[3:]) > 0.0)
    held = RouteAwarePredictor(net, route, 1.0).travel_m(obs, 6)  # without timing the red light holds
    assert np.allclose(held, 0.0)


def test_start_hedge_is_a_branch_with_the_target_gone_from_its_stop(nets) -> None:
    """Waiting at red, the start hedge adds a lighter branch where a driver starting now is after that many slots."""
    path, route = nets["tls"]
    net = network.load_network(path)
    lane = f"{route[0]}_0"
    pos = net.getLane(lane).getLength() - 1.0
    red = _obs(0, lane, pos, 0.0, net, signals_ahead=(SignalAhead(1.0, "r"),))
    plain = RouteAwarePredictor(net, route, 1.0).predict(red, 6)
    hedged = RouteAwarePredictor(net, route, 1.0, start_hedge_slots=2).predict(red, 6)
    assert [b.name for b in hedged.branches] == ["waits", "starts"]
    waits, starts = hedged.branches
    assert waits.weight == pytest.approx(0.75) and starts.weight == pytest.approx(0.25)
    assert np.allclose(waits.poses, plain.poses) and np.allclose(hedged.poses, plain.poses)
    rp = build_route_path(net, tuple(route), lane, 0)
    gone = simulate_driver(rp, pos, 0.0, 2, 1.0, estimate_driver(net, red.road, 1.0))[-1]
    assert gone == pytest.approx(2.6 + 5.2)  # two slots of SUMO's default acceleration from rest
    x, y, _ = rp.at(np.array([pos + gone]))
    assert np.allclose(starts.poses[:, 0], x[0]) and np.allclose(starts.poses[:, 1], y[0])
    green = _obs(0, lane, pos, 0.0, net, signals_ahead=(SignalAhead(1.0, "G"),))
    assert RouteAwarePredictor(net, route, 1.0, start_hedge_slots=2).predict(green, 6).branches == ()
    far = _obs(0, lane, pos - 80.0, 13.0, net, signals_ahead=(SignalAhead(81.0, "r"),))
    assert RouteAwarePredictor(net, route, 1.0, start_hedge_slots=2).predict(far, 3).branches == ()  # not there yet
    timed = _obs(0, lane, pos, 0.0, net, signals_ahead=(SignalAhead(1.0, "r", ((0.0, "r"), (3.0, "G"))),))
    both = RouteAwarePredictor(net, route, 1.0, signal_timing=True, start_hedge_slots=2).predict(timed, 6)
    alone = RouteAwarePredictor(net, route, 1.0, signal_timing=True).predict(timed, 6)
    waits, starts = both.branches  # hedged while it stands (slots 1-3), as predicted once it drives on
    assert np.allclose(starts.poses[:3, :2], [x[0], y[0]]) and np.allclose(starts.poses[3:], alone.poses[3:])
    assert np.allclose(waits.poses, alone.poses)
    with pytest.raises(ConfigError, match="start_hedge_slots"):
        RouteAwarePredictor(net, route, 1.0, start_hedge_slots=11)
    with pytest.raises(ConfigError, match="start_hedge_slots = 1: accepted only with speed_model = 'driver'"):
        RouteAwarePredictor(net, route, 1.0, speed_model="signals", start_hedge_slots=1)


def test_heading_spread(nets) -> None:
    """The heading uncertainty covers the headings within e_k along the road: none on a straight, some at a turn."""
    for name, expect_turn in (("straight", False), ("t", True)):
        path, route = nets[name]
        net = network.load_network(path)
        pred = RouteAwarePredictor(net, route, 1.0, heading_uncertainty_rad=0.02)
        lane = f"{route[0]}_0"
        length = net.getLane(lane).getLength()
        p = pred.predict(_obs(0, lane, length - 20.0, 8.0, net), H)
        assert np.all(p.heading_uncertainty_rad >= 0.02)
        if expect_turn:
            assert p.heading_uncertainty_rad.max() > 0.3
        else:
            assert np.allclose(p.heading_uncertainty_rad, 0.02)
        flat = RouteAwarePredictor(net, route, 1.0, heading_uncertainty_rad=0.02, heading_spread=False)
        assert np.allclose(flat.predict(_obs(0, lane, length - 20.0, 8.0, net), H).heading_uncertainty_rad, 0.02)


def test_road_ahead_is_the_route_at_driven_distances_whatever_the_speed(nets) -> None:
    """A stopped target's road ahead runs through the T junction's left turn; off the route it is unknown."""
    path, route = nets["t"]
    net = network.load_network(path)
    pred = RouteAwarePredictor(net, route, slot_s=1.0)
    lane = f"{route[0]}_0"
    length = net.getLane(lane).getLength()
    obs = _obs(0, lane, length - 30.0, 0.0, net)  # stopped 30 m before the junction
    ahead = pred.road_ahead(obs, np.arange(5.0, 85.0, 5.0))
    assert ahead is not None and ahead.shape == (16, 3)
    rp = build_route_path(net, tuple(route), lane, 0)
    x, y, _ = rp.at(length - 30.0 + np.arange(5.0, 85.0, 5.0))
    assert np.allclose(ahead[:, 0], x) and np.allclose(ahead[:, 1], y)
    assert abs(wrap_angle(ahead[0, 2])) < 0.05 and abs(wrap_angle(ahead[-1, 2] - math.pi / 2)) < 0.05  # W->E, then N
    off = TargetObservation(0, 0.0, 0.0, 0.0, 0.0, RoadObservation("X", "X_0", 0.0, 0))
    assert pred.road_ahead(off, np.array([5.0])) is None
