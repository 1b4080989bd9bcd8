"""Tests of the route-aware predictor (covert_sumo.sim.predictor) on synthetic and shipped networks."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import sumolib

from covert_sumo.errors import ConfigError, RouteError
from covert_sumo.prediction import ConstantVelocityPredictor, TargetObservation
from covert_sumo.sim import network
from covert_sumo.sim.cosim import RunConfig, record_target
from covert_sumo.sim.predictor import RouteAwarePredictor, build_route_path
from covert_sumo.sim.routes import KNOWN_ROUTES

H = 10


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Network cache shared by all sim test modules of the session (same path as in test_network)."""
    return tmp_path_factory.getbasetemp() / "network-cache"


def _obs(slot: int, lane: str, lane_pos: float, speed: float, net: sumolib.net.Net, **extra: object) -> TargetObservation:
    x, y = sumolib.geomhelper.positionAtShapeOffset(net.getLane(lane).getShape(), lane_pos)
    return TargetObservation(slot, x, y, 0.0, speed, {"lane": lane, "lane_pos": lane_pos, "route_index": 0, **extra})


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
    pred = RouteAwarePredictor(net, route, slot_s=1.0)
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
    pred = RouteAwarePredictor(net, route, slot_s=1.0, base_m=1.0, growth_m_per_slot=2.0)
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
    track, observations, _ = record_target(RunConfig(net=str(path), route=tuple(route), slots_to_finish=45))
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
    red = {"next_signal": (30.0, "r"), "accel": 0.0, "allowed_speed": 13.89, "max_accel": 2.6, "max_decel": 4.5}
    obs = _obs(0, lane, length - 30.0, 8.0, net, **red)
    stop = RouteAwarePredictor(net, route, 1.0, speed_model="signals").predict(obs, H).poses
    const = RouteAwarePredictor(net, route, 1.0).predict(obs, H).poses
    stop_line = np.array(sumolib.geomhelper.positionAtShapeOffset(net.getLane(lane).getShape(), length - 1.0))
    assert np.allclose(stop[4:, :2], stop_line, atol=1e-9)
    assert np.hypot(*(const[-1, :2] - stop_line)) > 40.0
    green = dict(red, next_signal=(30.0, "G"), accel=2.0, allowed_speed=12.0)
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
