"""Tests of the synthetic SUMO networks (covert_sumo.sim.synthetic)."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import pytest

from covert_sumo.errors import ConfigError
from covert_sumo.sim import synthetic
from covert_sumo.sim.network import load_network
from covert_sumo.sim.routes import parse_route, turn_angles

Builder = Callable[[Path], tuple[Path, list[str]]]

BUILDERS: dict[str, Builder] = {
    "straight": synthetic.straight_road,
    "curved1": lambda out: synthetic.curved_road(out, curvature=1),
    "curved2": lambda out: synthetic.curved_road(out, curvature=2),
    "curved3": lambda out: synthetic.curved_road(out, curvature=3),
    "t_intersection": synthetic.t_intersection,
    "four_way": synthetic.four_way,
    "four_way_tls": lambda out: synthetic.four_way(out, traffic_light=True),
}


@pytest.mark.parametrize("name", BUILDERS)
def test_network_builds_and_route_is_connected(tmp_path: Path, name: str) -> None:
    net_path, route = BUILDERS[name](tmp_path)
    assert net_path == tmp_path / f"{name}.net.xml"
    net = load_network(net_path)
    assert parse_route(net, route) == route
    for edge_id in route:
        edge = net.getEdge(edge_id)
        assert edge.getLaneNumber() == 1
        assert edge.getSpeed() == pytest.approx(synthetic.SPEED_MPS)


@pytest.mark.parametrize("name", ["t_intersection", "four_way", "four_way_tls"])
def test_junction_route_turns_left_90_deg(tmp_path: Path, name: str) -> None:
    net_path, route = BUILDERS[name](tmp_path)
    [(junction_id, angle_deg)] = turn_angles(load_network(net_path), route)
    assert junction_id == "C"
    assert angle_deg == pytest.approx(90.0, abs=1.0)


@pytest.mark.parametrize(("traffic_light", "n_tls"), [(False, 0), (True, 1)])
def test_four_way_traffic_light(tmp_path: Path, traffic_light: bool, n_tls: int) -> None:
    net = load_network(synthetic.four_way(tmp_path, traffic_light=traffic_light)[0])
    assert len(net.getTrafficLights()) == n_tls
    assert net.getNode("C").getType() == ("traffic_light" if traffic_light else "priority")


def test_straight_road_spans_minus_100_to_300(tmp_path: Path) -> None:
    net = load_network(synthetic.straight_road(tmp_path)[0])
    xs = [x for x, _ in net.getEdge("W2E").getShape()]
    assert min(xs) == pytest.approx(-100.0, abs=1.0)
    assert max(xs) == pytest.approx(300.0, abs=1.0)
    assert net.getEdge("W2E").getLength() == pytest.approx(400.0, abs=1.0)
    assert synthetic.straight_road(tmp_path / "short", length_m=150.0)[0].is_file()


def _max_abs_heading_deg(shape: list[tuple[float, float]]) -> float:
    return max(abs(math.degrees(math.atan2(y1 - y0, x1 - x0)))
               for (x0, y0), (x1, y1) in zip(shape, shape[1:], strict=False))


def test_curvature_increases_from_road_1_to_3(tmp_path: Path) -> None:
    headings, lengths = [], []
    for curvature in (1, 2, 3):
        net = load_network(synthetic.curved_road(tmp_path, curvature)[0])
        edge = net.getEdge("W2E")
        xs = [x for x, _ in edge.getShape()]
        assert min(xs) == pytest.approx(-100.0, abs=3.0) and max(xs) == pytest.approx(300.0, abs=3.0)
        headings.append(_max_abs_heading_deg(edge.getShape()))
        lengths.append(edge.getLength())
    assert headings[0] < 15.0 and 30.0 < headings[1] < 50.0 < headings[2]
    assert lengths == sorted(lengths)


def test_output_is_deterministic(tmp_path: Path) -> None:
    def body(path: Path) -> list[str]:
        return [line for line in path.read_text().splitlines() if "generated on" not in line]

    first, _ = synthetic.four_way(tmp_path / "a", traffic_light=True)
    second, _ = synthetic.four_way(tmp_path / "b", traffic_light=True)
    assert body(first) == body(second)


@pytest.mark.parametrize("curvature", [0, 4, True, "2"])
def test_unknown_curvature_raises_config_error(tmp_path: Path, curvature: object) -> None:
    with pytest.raises(ConfigError, match="curvature"):
        synthetic.curved_road(tmp_path, curvature)  # type: ignore[arg-type]


@pytest.mark.parametrize("length_m", [0.0, -5.0, float("nan"), float("inf")])
def test_bad_straight_length_raises_config_error(tmp_path: Path, length_m: float) -> None:
    with pytest.raises(ConfigError, match="length_m"):
        synthetic.straight_road(tmp_path, length_m=length_m)
