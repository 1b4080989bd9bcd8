"""Tests of RoadNetworkPredictor.road_ahead: the road along the most probable branch, whatever the speed."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sumolib

from covert_sumo.geometry import wrap_angle
from covert_sumo.model import sumo
from covert_sumo.prediction import (
    ConstantVelocityPredictor,
    Prediction,
    RoadAheadPredictor,
    RoadObservation,
    TargetObservation,
)
from covert_sumo.sim import network, synthetic
from covert_sumo.sim.cosim import record_target
from covert_sumo.sim.predictor import SumoPredictionContext
from covert_sumo.sim.road_network import (
    BLINKER_LEFT,
    BLINKER_RIGHT,
    RoadNetworkParams,
    RoadNetworkPredictor,
    lane_sequence_path,
    make_road_network,
)

H = 10
AHEAD = np.arange(10.0, 90.0, 10.0)  # [m]


@pytest.fixture(scope="module")
def four_way(tmp_path_factory: pytest.TempPathFactory) -> sumolib.net.Net:
    """The four-way junction without a traffic light (approach W2C along +x, C2N north, C2S south, C2E east)."""
    path, _ = synthetic.four_way(tmp_path_factory.mktemp("ra-four"))
    return network.load_network(path)


def _obs(net: sumolib.net.Net, slot: int, lane: str, pos: float, speed: float, signals: int | None = None,
         lane_signals: tuple[tuple[str, str], ...] = ()) -> TargetObservation:
    x, y = sumolib.geomhelper.positionAtShapeOffset(net.getLane(lane).getShape(), pos)
    road = RoadObservation(lane.rsplit("_", 1)[0], lane, pos, speed_history_mps=(speed,) * 5,
                           lane_history=(lane,) * 5, vehicle_signals=signals, lane_signals=lane_signals)
    return TargetObservation(slot, x, y, 0.0, speed, road)


def _through(net: sumolib.net.Net, lane: str, to_lane: str) -> tuple[str, ...]:
    """``lane``, the internal lanes of its connection to ``to_lane``, and ``to_lane``."""
    lanes = [lane]
    conn = next(c for c in net.getLane(lane).getOutgoing() if c.getToLane().getID() == to_lane)
    via = conn.getViaLaneID()
    while via:
        lanes.append(via)
        via = next(c for c in net.getLane(via).getOutgoing() if c.getToLane().getID() == to_lane).getViaLaneID()
    return (*lanes, to_lane)


def _same(a: Prediction, b: Prediction) -> bool:
    return (a.poses.tobytes() == b.poses.tobytes() and a.uncertainty_m.tobytes() == b.uncertainty_m.tobytes()
            and a.heading_uncertainty_rad.tobytes() == b.heading_uncertainty_rad.tobytes()
            and [(x.name, x.weight, x.roads, x.poses.tobytes(), x.uncertainty_m.tobytes()) for x in a.branches]
            == [(x.name, x.weight, x.roads, x.poses.tobytes(), x.uncertainty_m.tobytes()) for x in b.branches])


def test_straight_road_is_the_lane_at_the_distances_whatever_the_speed(nets) -> None:
    """On the straight road W2E: the lane's points at the distances driven, heading east; past its end, its end."""
    path, _ = nets["straight"]
    net = network.load_network(path)
    lane = net.getLane("W2E_0")
    shape = lane.getShape()
    scale = sumolib.geomhelper.polyLength(shape) / lane.getLength()
    for speed in (0.0, 8.0, 20.0):
        ahead = RoadNetworkPredictor(net, 1.0).road_ahead(_obs(net, 0, "W2E_0", 50.0, speed), AHEAD)
        assert ahead is not None and ahead.shape == (len(AHEAD), 3)
        expected = [sumolib.geomhelper.positionAtShapeOffset(shape, (50.0 + d) * scale) for d in AHEAD]
        assert np.allclose(ahead[:, :2], expected, atol=1e-6)
        assert np.allclose(ahead[:, 0] - ahead[0, 0], (AHEAD - AHEAD[0]) * scale, atol=1e-6)  # along +x
        assert np.allclose(ahead[:, 2], 0.0, atol=1e-9)
    # W2E ends at node E without a connection (no turnarounds): the poses stand at the lane's end beyond it
    far = RoadNetworkPredictor(net, 1.0).road_ahead(_obs(net, 0, "W2E_0", lane.getLength() - 20.0, 10.0), AHEAD)
    assert far is not None
    assert np.allclose(far[2:, :2], shape[-1], atol=1e-6) and not np.allclose(far[0, :2], shape[-1], atol=1.0)


def test_stopped_at_a_red_light_the_road_ahead_takes_the_heaviest_branch(nets) -> None:
    """A car stopped 5 m before the red light: the prediction stays on its lane; the road ahead crosses the junction.

    Without a blinker the heaviest branch is straight on (east); a left or right blinker makes the
    turn heaviest and the road ahead turns north or south: the lanes of that connection at the
    distances driven, with their body heading.
    """
    net = network.load_network(nets["tls"][0])
    approach = net.getLane("W2C_0")
    pos = approach.getLength() - 5.0
    red = tuple((c.getViaLaneID() or c.getToLane().getID(), "r") for c in approach.getOutgoing())
    assert len(red) == 3
    for signals, to_lane, heading in ((None, "C2E_0", 0.0), (BLINKER_LEFT, "C2N_0", math.pi / 2),
                                      (BLINKER_RIGHT, "C2S_0", -math.pi / 2)):
        obs = _obs(net, 0, "W2C_0", pos, 0.0, signals, red)
        lanes = _through(net, "W2C_0", to_lane)
        pred = RoadNetworkPredictor(net, 1.0)
        top = pred.branches(obs, H)[0]
        assert top.lane_ids == lanes[: len(top.lane_ids)]  # the prediction's heaviest takes that connection
        p = pred.predict(obs, H)
        assert np.all(p.poses[:, 0] < approach.getShape()[-1][0] + 1e-6)  # waits before the stop line
        assert np.allclose(p.poses[:, 2], 0.0, atol=1e-9)
        ahead = pred.road_ahead(obs, AHEAD)
        assert ahead is not None
        branch = lane_sequence_path(net, lanes)
        s = pos + AHEAD
        x, y, _ = branch.at(s)
        assert np.allclose(ahead[:, 0], x) and np.allclose(ahead[:, 1], y)
        assert np.allclose(ahead[:, 2], branch.body_heading(s, 5.0))  # the default vehicle length
        assert abs(wrap_angle(ahead[-1, 2] - heading)) < 1e-6  # out on the branch's lane
        on = net.getLane(to_lane).getShape()
        assert sumolib.geomhelper.distancePointToPolygon(tuple(ahead[-1, :2]), on) < 1e-6


def test_the_road_ahead_of_a_branch_follows_that_branch(nets) -> None:
    """Stopped at the red light without a blinker: each kept branch's road turns its own way; no other name has one."""
    net = network.load_network(nets["tls"][0])
    approach = net.getLane("W2C_0")
    red = tuple((c.getViaLaneID() or c.getToLane().getID(), "r") for c in approach.getOutgoing())
    obs = _obs(net, 0, "W2C_0", approach.getLength() - 5.0, 0.0, None, red)
    pred = RoadNetworkPredictor(net, 1.0)
    mixture = pred.predict(obs, H)
    ends = {}
    for b in mixture.route_branches:
        ahead = pred.road_ahead(obs, AHEAD, b.roads)
        assert ahead is not None
        ends[b.name] = round(float(ahead[-1, 2]) / (math.pi / 2))  # quarter turns: 0 east, 1 north, -1 south
    # a branch whose lanes end in the junction (named by an internal lane) has its road on past it all the same
    assert sorted(ends.values()) == [-1, 0, 1] and any(name.startswith(":") for name in ends)
    assert np.array_equal(pred.road_ahead(obs, AHEAD, mixture.route_branches[0].roads), pred.road_ahead(obs, AHEAD))
    assert pred.road_ahead(obs, AHEAD, ("no-such-road",)) is None
    assert pred.road_ahead(obs, AHEAD, ()) is None  # a branch without known roads has no road ahead


def test_branches_that_part_at_a_later_junction_each_have_their_own_road(tmp_path) -> None:
    """Two junctions 40 m apart: the branches straight on through A share a name and part at B, left and right."""
    nodes = {"W": ((-200.0, 0.0), ""), "A": ((0.0, 0.0), "priority"), "B": ((40.0, 0.0), "priority"),
             "AN": ((0.0, 200.0), ""), "BN": ((40.0, 200.0), ""), "BS": ((40.0, -200.0), "")}
    roads = [synthetic._Road("W", "A"), synthetic._Road("A", "B"), synthetic._Road("A", "AN"),
             synthetic._Road("B", "BN"), synthetic._Road("B", "BS")]
    net = network.load_network(synthetic._build(tmp_path, "two_junctions", nodes, roads))
    pred = RoadNetworkPredictor(net, 1.0)
    obs = _obs(net, 0, "W2A_0", net.getLane("W2A_0").getLength() - 5.0, 10.0)
    through = [b for b in pred.predict(obs, H).route_branches if b.name.startswith("A2B")]
    assert len(through) == 2 and through[0].name == through[1].name  # one name, two roads
    ends = set()
    for b in through:
        ahead = pred.road_ahead(obs, AHEAD, b.roads)
        assert ahead is not None and ahead[-1, 0] == pytest.approx(40.0, abs=5.0)  # on past B, up or down
        ends.add((b.roads[-1], round(float(ahead[-1, 2]) / (math.pi / 2))))
    assert ends == {("B2BN", 1), ("B2BS", -1)}


def test_moving_car_follows_the_predicted_heaviest_branch(four_way) -> None:
    """At constant speed the road ahead at the distances of the slots is the prediction's heaviest branch."""
    net = four_way
    params = RoadNetworkParams(speed_model="constant")
    obs = _obs(net, 0, "W2C_0", 150.0, 12.0, BLINKER_LEFT)
    p = RoadNetworkPredictor(net, 1.0, params).predict(obs, H)
    assert p.branches[0].name == "C2N_0" and len(p.branches) == 3
    ahead = RoadNetworkPredictor(net, 1.0, params).road_ahead(obs, 12.0 * np.arange(1, H + 1, dtype=float))
    assert ahead is not None
    assert np.allclose(ahead[:, :2], p.poses[:, :2], atol=1e-9)
    assert np.allclose(wrap_angle(ahead[:, 2] - p.poses[:, 2]), 0.0, atol=1e-9)
    assert abs(wrap_angle(ahead[-1, 2] - math.pi / 2)) < 1e-6


def test_off_the_network_or_without_a_hypothesis_is_none(four_way) -> None:
    net = four_way
    pred = RoadNetworkPredictor(net, 1.0)
    obs = _obs(net, 0, "W2C_0", 150.0, 12.0)
    assert pred.road_ahead(TargetObservation(0, 0.0, 0.0, 0.0, 5.0), AHEAD) is None
    unknown = TargetObservation(0, 0.0, 0.0, 0.0, 5.0, RoadObservation("X", "X_0", 10.0))
    assert pred.road_ahead(unknown, AHEAD) is None
    assert pred.road_ahead(obs, AHEAD) is not None
    # every connection at the junction weighs less than prune_weight (no blinker factor): all are kept, not none
    strict = RoadNetworkPredictor(net, 1.0, RoadNetworkParams(prune_weight=0.9, blinker_weight=1.0))
    loose = RoadNetworkPredictor(net, 1.0, RoadNetworkParams(prune_weight=0.0, blinker_weight=1.0))
    assert np.array_equal(strict.road_ahead(obs, AHEAD), loose.road_ahead(obs, AHEAD))
    before = strict.road_ahead(obs, np.array([10.0, 20.0]))  # short of the junction: the lane itself
    assert before is not None and np.allclose(np.diff(before[:, 0]), 10.0) and np.allclose(before[:, 2], 0.0)


def test_a_prune_weight_over_every_connection_keeps_the_heaviest_branch(four_way) -> None:
    """prune_weight above every connection's weight: the prediction keeps the heaviest branch (it raised before)."""
    net = four_way
    obs = _obs(net, 0, "W2C_0", 150.0, 12.0)
    strict = RoadNetworkPredictor(net, 1.0, RoadNetworkParams(prune_weight=0.9, blinker_weight=1.0))
    loose = RoadNetworkPredictor(net, 1.0, RoadNetworkParams(prune_weight=0.0, blinker_weight=1.0))
    kept, every = strict.branches(obs, H), loose.branches(obs, H)
    assert len(kept) == 1 and len(every) > 1
    assert kept[0].lane_ids == every[0].lane_ids and kept[0].weight == 1.0
    assert np.array_equal(kept[0].poses, every[0].poses)


def test_road_ahead_changes_no_prediction_and_is_deterministic(nets) -> None:
    """Along a SUMO run through the signalised four-way (blinker, red light, left turn): predict is byte-identical.

    One predictor only predicts, the other also asks for the road ahead before and after each
    prediction; their predictions, resets and fallbacks are the same, and the road ahead asked twice
    from the same state is the same. Stopped at the red light with the left blinker on, the road
    ahead turns north while the prediction does not reach the turn.
    """
    path, route = nets["tls"]
    net = network.load_network(path)
    _, seen, _ = record_target(sumo({"net": str(path), "route": tuple(route)}))
    plain, asked = RoadNetworkPredictor(net, 1.0), RoadNetworkPredictor(net, 1.0)
    turns_ahead = 0
    for o in seen:
        first = asked.road_ahead(o, AHEAD)
        assert first is not None and np.array_equal(first, asked.road_ahead(o, AHEAD))
        p = asked.predict(o, H)
        assert _same(plain.predict(o, H), p)
        again = asked.road_ahead(o, AHEAD)
        assert again is not None and np.array_equal(again, asked.road_ahead(o, AHEAD))
        predicted_turn = wrap_angle(p.poses[-1, 2] - p.poses[0, 2])
        if o.speed < 0.1 and o.road is not None and o.road.lane_id == "W2C_0" and abs(predicted_turn) < 0.1:
            turns_ahead += abs(wrap_angle(again[-1, 2] - math.pi / 2)) < 1e-3
    assert (asked.resets, asked.fallbacks) == (plain.resets, plain.fallbacks)
    assert turns_ahead >= 5, turns_ahead


def test_is_a_road_ahead_predictor(four_way) -> None:
    mission = sumo({"predictor": "road-network"})
    made = make_road_network(mission.prediction.params, SumoPredictionContext(mission.uav, mission.zone, net=four_way))
    assert isinstance(made, RoadAheadPredictor) and isinstance(RoadNetworkPredictor(four_way, 1.0), RoadAheadPredictor)
    assert not isinstance(ConstantVelocityPredictor(), RoadAheadPredictor)



def test_the_start_hedge_pairs_every_branch_standing_at_red_with_one_gone(four_way) -> None:
    """Waiting at red with the start hedge, each route branch has a lighter timing twin one slot gone from the stop."""
    from covert_sumo.errors import ConfigError

    lane = "W2C_0"
    pos = four_way.getLane(lane).getLength() - 1.0
    heads = [c.getViaLaneID() or c.getToLane().getID() for c in four_way.getLane(lane).getOutgoing()]
    red = _obs(four_way, 0, lane, pos, 0.0, lane_signals=tuple((head, "r") for head in heads))
    plain = RoadNetworkPredictor(four_way, 1.0).predict(red, H)
    hedged = RoadNetworkPredictor(four_way, 1.0, RoadNetworkParams(start_hedge_slots=1)).predict(red, H)
    assert plain.branch_count >= 2 and hedged.branch_count == plain.branch_count
    assert len(hedged.branches) == 2 * len(plain.branches) and sum(b.weight for b in hedged.branches) == \
        pytest.approx(1.0)
    for b in plain.branches:
        waits = next(h for h in hedged.branches if h.name == b.name)
        starts = next(h for h in hedged.branches if h.name == f"{b.name} starts")
        assert not waits.timing and starts.timing and starts.roads == waits.roads == b.roads
        assert waits.weight == pytest.approx(0.75 * b.weight) and starts.weight == pytest.approx(0.25 * b.weight)
        assert np.allclose(waits.poses, b.poses)
        gone = np.hypot(*(starts.poses[:, :2] - b.poses[:, :2]).T)
        assert np.allclose(gone, gone[0]) and gone[0] == pytest.approx(2.6, abs=0.3)  # one slot of 2.6 m/s^2
    green = _obs(four_way, 0, lane, pos, 0.0, lane_signals=tuple((head, "G") for head in heads))
    assert len(RoadNetworkPredictor(four_way, 1.0, RoadNetworkParams(start_hedge_slots=1)).predict(green, H)
               .branches) == len(plain.branches)
    with pytest.raises(ConfigError, match="start_hedge_slots = 1: accepted only with speed_model = 'driver'"):
        RoadNetworkPredictor(four_way, 1.0, RoadNetworkParams(speed_model="constant", start_hedge_slots=1))
