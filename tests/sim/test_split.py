"""Split routes (``--targets M``, :mod:`covert_sumo.sim.split`) on the shipped networks, checked edge by edge.

Every known route (helsinki-1..3, west-oakland-1..3) is split for counts 2..4 and a few seeds at the
default UAV's Vmax; each split route is checked against the module's rules with sumolib directly
(connections, lanes, nodes), and SUMO itself loads every one of them as a vehicle's route.
"""

from __future__ import annotations

import subprocess
from functools import cache
from pathlib import Path
from xml.sax.saxutils import quoteattr

import pytest

from covert_sumo.errors import RouteError
from covert_sumo.model import sumo
from covert_sumo.sim.cosim import Prepared, prepare
from covert_sumo.sim.routes import KNOWN_ROUTES
from covert_sumo.sim.session import SUMO_BINARY
from covert_sumo.sim.split import MIN_AFTER_SPLIT_M, MIN_LEAD_M, MIN_REST_M, split_routes

SEEDS = (1, 2, 3, 7)
COUNTS = (2, 3, 4)
V_MAX = sumo().uav.v_max  # [m/s] the default UAV's, as prepare uses it


@cache
def _world(name: str) -> Prepared:
    return prepare(sumo({"route": name}))


@cache
def _split(name: str, count: int, seed: int) -> tuple[tuple[str, ...], ...]:
    world = _world(name)
    return tuple(tuple(r) for r in split_routes(world.net, list(world.route), count, seed, V_MAX))


def _cases() -> list[tuple[str, int, int]]:
    return [(name, count, seed) for name in KNOWN_ROUTES for count in COUNTS for seed in SEEDS]


def _parted(route: tuple[str, ...], other: tuple[str, ...]) -> int:
    """Index of the first edge of ``other`` that is not ``route``'s (its common prefix's length)."""
    return next(i for i, (a, b) in enumerate(zip(route, other, strict=False)) if a != b)


def _passenger_connected(world: Prepared, a: str, b: str) -> bool:
    edge_a, edge_b = world.net.getEdge(a), world.net.getEdge(b)
    connections = edge_a.getOutgoing().get(edge_b, [])
    return any(c.getFromLane().allows("passenger") and c.getToLane().allows("passenger") for c in connections)


@pytest.mark.parametrize("name", list(KNOWN_ROUTES))
def test_split_routes_follow_the_rules_on_every_known_route(name: str) -> None:
    world = _world(name)
    net, route = world.net, tuple(world.route)
    lengths = [net.getEdge(e).getLength() for e in route]
    for count in COUNTS:
        for seed in SEEDS:
            routes = _split(name, count, seed)
            case = (name, count, seed)
            assert len(routes) == count, case
            assert routes[0] == route, case  # the first route unchanged
            assert len(set(routes)) == count, case  # distinct partings: no two routes the same
            for other in routes[1:]:
                p = _parted(route, other)  # other[:p] == route[:p]; it leaves the route after edge p - 1
                assert p >= 1, case  # a non-empty shared prefix
                driven = sum(lengths[:p])
                assert driven >= MIN_LEAD_M, case
                assert sum(lengths[p:]) >= MIN_REST_M, case
                after = other[p:]
                assert after and after[0] != route[p], case
                assert sum(net.getEdge(e).getLength() for e in after) >= MIN_AFTER_SPLIT_M, case
                assert len(set(after)) == len(after), (case, other)  # the walk drives no edge twice
                assert not set(after) & set(route), (case, other)  # never back onto the first route's edges
                ends = {(net.getEdge(e).getFromNode(), net.getEdge(e).getToNode()) for e in route}
                back = [e for e in after if (net.getEdge(e).getToNode(), net.getEdge(e).getFromNode()) in ends]
                assert not back, (case, back)  # nor back along them the other way
                for e in after:  # no lane faster than the UAV can fly
                    assert max(lane.getSpeed() for lane in net.getEdge(e).getLanes()) <= V_MAX, (case, e)
                for a, b in zip(other[p - 1:], other[p:], strict=False):  # no U-turn, at the parting or after
                    assert net.getEdge(b).getToNode() is not net.getEdge(a).getFromNode(), (case, a, b)
            for r in routes:
                for a, b in zip(r, r[1:], strict=False):
                    assert _passenger_connected(world, a, b), (case, a, b)


def test_no_split_route_drives_an_edge_twice() -> None:
    """The module's rule 'edges ... that it has not driven': the shared prefix counts as driven."""
    repeated = [(name, count, seed, other) for name, count, seed in _cases()
                for other in _split(name, count, seed)[1:] if len(set(other)) != len(other)]
    assert not repeated, repeated[:3]


def test_the_partings_of_two_split_routes_differ() -> None:
    """Each (junction, leaving edge) is used once: two split routes never leave by the same edge at the same place."""
    for name, count, seed in _cases():
        routes = _split(name, count, seed)
        partings = [other[:_parted(routes[0], other) + 1] for other in routes[1:]]
        assert len(set(partings)) == len(partings), (name, count, seed)


def test_the_same_seed_gives_the_same_routes_and_another_seed_may_part_elsewhere() -> None:
    for name in KNOWN_ROUTES:
        world = _world(name)
        for count in COUNTS:
            first = split_routes(world.net, list(world.route), count, 5, V_MAX)
            assert first == split_routes(world.net, list(world.route), count, 5, V_MAX)
    world = _world("helsinki-1")
    partings = {tuple(r[:_parted(tuple(world.route), tuple(r)) + 1])
                for seed in SEEDS for r in _split("helsinki-1", 2, seed)[1:]}
    assert len(partings) >= 2  # seeds 1 and 3 part at different junctions


def test_a_lower_vmax_keeps_off_faster_lanes() -> None:
    """At a lower max_speed_mps no lane after the parting exceeds it (or the split is refused, naming team.targets)."""
    world = _world("helsinki-2")
    for seed in SEEDS:
        try:
            routes = split_routes(world.net, list(world.route), 2, seed, 12.0)
        except RouteError as exc:
            assert "team.targets" in str(exc)
            continue
        other = routes[1]
        for e in other[_parted(tuple(world.route), tuple(other)):]:
            assert max(lane.getSpeed() for lane in world.net.getEdge(e).getLanes()) <= 12.0, (seed, e)


@pytest.mark.parametrize("name", ["helsinki-1", "west-oakland-2"])
def test_a_route_too_short_to_part_is_a_route_error_naming_team_targets(name: str) -> None:
    world = _world(name)
    short = list(world.route[:2])
    with pytest.raises(RouteError) as info:
        split_routes(world.net, short, 2, 1, V_MAX)
    text = str(info.value)
    assert "\n" not in text
    assert "team.targets = 2" in text and "0 usable partings" in text
    assert "accepted is team.targets <= 1 on this route, or a longer route" in text
    assert split_routes(world.net, short, 1, 1, V_MAX) == [short]  # one target needs no parting


def test_more_targets_than_partings_says_how_many_are_accepted() -> None:
    """west-oakland-1 at 12 m/s has no parting onto slow enough roads (:func:`split_routes` at the UAV's Vmax has)."""
    world = _world("west-oakland-1")
    with pytest.raises(RouteError, match=r"team\.targets = 3: .* accepted is team\.targets <= 1 on this route"):
        split_routes(world.net, list(world.route), 3, 1, 12.0)


@pytest.mark.parametrize("osm", ["Helsinki", "West-Oakland"])
def test_sumo_loads_every_split_route(osm: str, tmp_path: Path) -> None:
    """SUMO itself loads all split routes of a network's known routes as vehicles' routes, with no route error."""
    names = [n for n in KNOWN_ROUTES if _world(n).net_path == _world(f"{osm.lower()}-1").net_path]
    assert len(names) == 3
    routes = sorted({r for name, count, seed in _cases() if name in names for r in _split(name, count, seed)})
    lines = ["<routes>"]
    for i, r in enumerate(routes):
        lines.append(f'  <vehicle id="v{i}" depart="0" departLane="best"><route edges={quoteattr(" ".join(r))}/>'
                     "</vehicle>")
    lines.append("</routes>")
    (tmp_path / "split.rou.xml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    proc = subprocess.run([str(SUMO_BINARY), "--net-file", _world(names[0]).net_path, "--route-files",
                           str(tmp_path / "split.rou.xml"), "--end", "1", "--no-step-log", "--no-warnings",
                           "--ignore-route-errors", "false"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "rror" not in proc.stderr, proc.stderr[-2000:]
    assert len(routes) > 10


def test_sumo_refuses_a_disconnected_route(tmp_path: Path) -> None:
    """The check above can fail: a route that skips an edge is a SUMO error."""
    world = _world("west-oakland-2")
    broken = [world.route[0], world.route[3]]
    assert not _passenger_connected(world, *broken)
    (tmp_path / "bad.rou.xml").write_text(f'<routes><vehicle id="v" depart="0"><route edges="{" ".join(broken)}"/>'
                                          "</vehicle></routes>\n", encoding="utf-8")
    proc = subprocess.run([str(SUMO_BINARY), "--net-file", world.net_path, "--route-files",
                           str(tmp_path / "bad.rou.xml"), "--end", "1", "--no-step-log", "--no-warnings"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode != 0 or "rror" in proc.stderr
