"""Tests of target routes (covert_sumo.sim.routes)."""

from __future__ import annotations

from pathlib import Path

import pytest
import sumolib

from covert_sumo.errors import ConfigError, RouteError
from covert_sumo.sim import network, routes, synthetic

HELSINKI_1_TURNS_DEG = {
    "25291565": 90.0,
    "cluster_1372477605_246630384_246630386_266378250_#6more": 92.3,
    "cluster_175882281_317915077": -119.7,
}


@pytest.fixture(scope="session")
def shared_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Network cache shared by all sim test modules of the session (same path as in test_network)."""
    return tmp_path_factory.getbasetemp() / "network-cache"


@pytest.fixture(scope="session")
def shipped_nets(shared_cache: Path) -> dict[str, sumolib.net.Net]:
    """Shipped networks by OSM file name, built once per session."""
    return {name: network.load_network(network.build_network(network.NETWORKS_DIR / name, shared_cache))
            for name in sorted(set(routes.KNOWN_ROUTE_OSM.values()))}


@pytest.fixture(scope="session")
def helsinki(shipped_nets: dict[str, sumolib.net.Net]) -> sumolib.net.Net:
    return shipped_nets["Helsinki.osm.gz"]


@pytest.fixture()
def four_way_net(tmp_path: Path) -> sumolib.net.Net:
    return network.load_network(synthetic.four_way(tmp_path)[0])


def _real_turns(net: sumolib.net.Net, edges: list[str], min_turn_deg: float = 60.0) -> dict[str, float]:
    return {junction: angle for junction, angle in routes.turn_angles(net, edges)
            if abs(angle) > min_turn_deg and routes.junction_degree(net, junction) >= 3}


@pytest.mark.parametrize("name", routes.KNOWN_ROUTES)
def test_known_routes_parse_unchanged(shipped_nets: dict[str, sumolib.net.Net], name: str) -> None:
    net = shipped_nets[routes.KNOWN_ROUTE_OSM[name]]
    edges = list(routes.KNOWN_ROUTES[name])
    assert routes.parse_route(net, edges) == edges
    assert routes.parse_route(net, ",".join(edges)) == edges
    assert 900.0 < routes.route_length_m(net, edges) < 1100.0


def test_default_route_is_known() -> None:
    from covert_sumo.model import DEFAULT_ROUTE

    assert DEFAULT_ROUTE in routes.KNOWN_ROUTES


def test_helsinki_1_has_the_three_readme_turns(helsinki: sumolib.net.Net) -> None:
    turns = _real_turns(helsinki, list(routes.KNOWN_ROUTES["helsinki-1"]))
    assert turns.keys() == HELSINKI_1_TURNS_DEG.keys()
    for junction, angle_deg in HELSINKI_1_TURNS_DEG.items():
        assert turns[junction] == pytest.approx(angle_deg, abs=0.1)


def test_turn_angles_one_per_pair(helsinki: sumolib.net.Net) -> None:
    edges = list(routes.KNOWN_ROUTES["helsinki-1"])
    angles = routes.turn_angles(helsinki, edges)
    assert [junction for junction, _ in angles] == [helsinki.getEdge(e).getToNode().getID() for e in edges[:-1]]
    assert all(-180.0 < angle <= 180.0 for _, angle in angles)


def test_from_to_forms_give_the_readme_route(helsinki: sumolib.net.Net) -> None:
    edges = list(routes.KNOWN_ROUTES["helsinki-1"])
    assert routes.parse_route(helsinki, {"from": edges[0], "to": edges[-1]}) == edges
    lonlat = {"from_lonlat": (24.937956, 60.166099), "to_lonlat": (24.939889, 60.170277)}
    assert routes.parse_route(helsinki, lonlat) == edges


def test_gaps_are_filled(helsinki: sumolib.net.Net) -> None:
    edges = list(routes.KNOWN_ROUTES["helsinki-1"])
    assert routes.parse_route(helsinki, [edges[0], edges[5], edges[-1]]) == edges


def test_unknown_edge_is_named(helsinki: sumolib.net.Net) -> None:
    with pytest.raises(RouteError, match="'no-such-edge' is not in the network"):
        routes.parse_route(helsinki, ["-36729011#0", "no-such-edge"])


def test_internal_edge_is_rejected(helsinki: sumolib.net.Net) -> None:
    internal = next(e.getID() for e in helsinki.getEdges(withInternal=True) if e.getFunction() == "internal")
    with pytest.raises(RouteError, match="is not in the network"):
        routes.parse_route(helsinki, [internal])


def test_disconnected_pair_is_named(tmp_path: Path) -> None:
    net = network.load_network(synthetic.straight_road(tmp_path)[0])  # no turnarounds: W2E cannot reach E2W
    with pytest.raises(RouteError, match="'W2E' -> 'E2W' are not connected"):
        routes.parse_route(net, "W2E,E2W")


def test_non_passenger_edge_is_rejected(tmp_path: Path) -> None:
    net_path, _ = synthetic.straight_road(tmp_path)
    net = network.load_network(net_path)
    for lane in net.getEdge("E2W").getLanes():
        lane.setPermissions({"pedestrian"})
    with pytest.raises(RouteError, match="'E2W' does not allow passenger cars"):
        routes.parse_route(net, ["E2W"])


@pytest.mark.parametrize("spec", [[], "", " , ", {"from": "W2C"}, {"from": "W2C", "to": "C2N", "via": "x"},
                                  {"from": "W2C", "from_lonlat": (0, 0), "to": "C2N"}, 42, ["W2C", 3],
                                  ["W2C", "W2C"]])
def test_malformed_specs(four_way_net: sumolib.net.Net, spec: object) -> None:
    with pytest.raises(RouteError):
        routes.parse_route(four_way_net, spec)  # type: ignore[arg-type]


def test_lonlat_needs_geo_projection(four_way_net: sumolib.net.Net) -> None:
    with pytest.raises(RouteError, match="no geo projection"):
        routes.parse_route(four_way_net, {"from_lonlat": (24.9, 60.1), "to": "C2N"})


@pytest.mark.parametrize("lonlat", [(24.9,), ("a", "b"), (200.0, 60.0), "24.9,60.1"])
def test_bad_lonlat(helsinki: sumolib.net.Net, lonlat: object) -> None:
    with pytest.raises(RouteError, match="from_lonlat"):
        routes.parse_route(helsinki, {"from_lonlat": lonlat, "to": "53355663"})


def test_lonlat_far_from_network(helsinki: sumolib.net.Net) -> None:
    with pytest.raises(RouteError, match="no passenger-drivable edge within"):
        routes.parse_route(helsinki, {"from_lonlat": (25.2, 60.3), "to": "53355663"})


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_auto_route_is_deterministic_and_meets_limits(helsinki: sumolib.net.Net, seed: int) -> None:
    edges = routes.auto_route(helsinki, seed)
    assert routes.auto_route(helsinki, seed) == edges
    assert routes.parse_route(helsinki, edges) == edges
    assert 600.0 <= routes.route_length_m(helsinki, edges) <= 1500.0
    assert all(abs(angle) <= 150.0 for _, angle in routes.turn_angles(helsinki, edges))
    assert _real_turns(helsinki, edges)


def test_auto_route_seeds_differ(helsinki: sumolib.net.Net) -> None:
    assert len({tuple(routes.auto_route(helsinki, seed)) for seed in range(5)}) > 1


def test_auto_route_fails_on_small_network(four_way_net: sumolib.net.Net) -> None:
    with pytest.raises(RouteError, match="no route of 600-1500 m"):
        routes.auto_route(four_way_net, seed=3, max_tries=200)
    assert routes.auto_route(four_way_net, seed=3, min_length_m=300.0, max_length_m=500.0)


@pytest.mark.parametrize("limits", [{"min_length_m": 900.0, "max_length_m": 600.0},
                                    {"min_turn_deg": 150.0, "max_turn_deg": 60.0},
                                    {"max_turn_deg": 200.0}])
def test_auto_route_rejects_bad_limits(four_way_net: sumolib.net.Net, limits: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        routes.auto_route(four_way_net, seed=0, **limits)


def test_junction_degree(four_way_net: sumolib.net.Net) -> None:
    assert routes.junction_degree(four_way_net, "C") == 4
    assert routes.junction_degree(four_way_net, "W") == 1
    with pytest.raises(RouteError, match="'nowhere'"):
        routes.junction_degree(four_way_net, "nowhere")
