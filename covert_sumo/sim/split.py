"""Routes of targets that leave with the first one and part from it at intersections (``--targets M``, issue 14).

:func:`split_routes` gives the first target's route and M - 1 more. Target j >= 1 drives the
first route up to a junction, leaves it there by an edge the first target does not take, and
drives on along a seeded random walk:

- **where it parts**: at the end of route edge i, a junction reached at least :data:`MIN_LEAD_M`
  [m] after the start (the team has settled behind the targets) and at least
  :data:`MIN_REST_M` [m] before the route's end (the parting is seen), by an edge it can drive
  into from route edge i (a connection open to passenger cars), that is not the way back (a
  U-turn to the junction it came from) and has no lane faster than the UAV's Vmax (a team's largest);
- **where it drives on**: at every junction a seeded choice among the edges it can drive into
  that keep those conditions, that it has not driven and that are neither the first route's nor
  their opposite directions (it neither meets the first target again by route nor drives back past
  it), until it has driven as far after the
  parting as the first target has left to drive, so the first target's arrival ends the mission
  (:mod:`covert_sumo.sim.session`), or up to :data:`WALK_TRIES` walks per parting, keeping the
  longest one; a parting whose longest walk is shorter than :data:`MIN_AFTER_SPLIT_M` [m] is
  not used.

Partings are drawn with the seed, each (junction, edge) once, so two split targets leave by
different edges; those whose walk drives on as far as the first target are taken first. A
network and route with fewer usable partings than M - 1 is a :class:`~covert_sumo.errors.RouteError`
naming ``team.targets``.
"""

from __future__ import annotations

import random

from sumolib.net import Net
from sumolib.net.edge import Edge

from covert_sumo.errors import RouteError
from covert_sumo.sim.routes import PASSENGER, edge_speed_limit_mps

MIN_LEAD_M = 100.0  # [m] of the first route driven before a target may part
MIN_REST_M = 150.0  # [m] of the first route left after the parting junction
MIN_AFTER_SPLIT_M = 100.0  # [m] a split target drives after parting, at least
WALK_TRIES = 20  # random walks per parting
MAX_WALK_EDGES = 200  # edges per walk


def _next_edges(edge: Edge, banned: set[str], max_speed_mps: float) -> list[Edge]:
    """Edges a passenger car can drive into from ``edge`` (sorted by ID): not banned, not back, no lane too fast."""
    out = []
    for nxt, connections in edge.getOutgoing().items():
        if nxt.getID() in banned or nxt.getFunction() == "internal":
            continue
        if nxt.getToNode() is edge.getFromNode() or edge_speed_limit_mps(nxt) > max_speed_mps:
            continue
        if any(c.getFromLane().allows(PASSENGER) and c.getToLane().allows(PASSENGER) for c in connections):
            out.append(nxt)
    return sorted(out, key=lambda e: e.getID())


def _walk(first: Edge, banned: set[str], goal_m: float, rng: random.Random, max_speed_mps: float) -> list[Edge]:
    """The longest of :data:`WALK_TRIES` seeded random walks from ``first`` (stops once ``goal_m`` [m] is driven)."""
    best: list[Edge] = []
    for _ in range(WALK_TRIES):
        path, seen, length = [first], {first.getID()}, first.getLength()
        while length < goal_m and len(path) < MAX_WALK_EDGES:
            choices = _next_edges(path[-1], banned | seen, max_speed_mps)
            if not choices:
                break
            path.append(rng.choice(choices))
            seen.add(path[-1].getID())
            length += path[-1].getLength()
        if length > sum(e.getLength() for e in best):
            best = path
        if length >= goal_m:
            break
    return best


def split_routes(net: Net, route: list[str], count: int, seed: int, max_speed_mps: float) -> list[list[str]]:
    """``count`` routes: ``route`` first, then ``count - 1`` that part from it (the module docstring's rules).

    Raises
    ------
    RouteError
        Fewer usable partings than ``count - 1`` on this route and network.
    """
    if count <= 1:
        return [list(route)]
    edges = [net.getEdge(e) for e in route]
    lengths = [e.getLength() for e in edges]
    total = sum(lengths)
    partings: list[tuple[int, Edge]] = []
    driven = 0.0
    for i, edge in enumerate(edges[:-1]):
        driven += lengths[i]
        if driven >= MIN_LEAD_M and total - driven >= MIN_REST_M:
            partings += [(i, nxt) for nxt in _next_edges(edge, {route[i + 1]}, max_speed_mps)]
    banned = set(route) | {back.getID() for edge in edges for back in edge.getToNode().getOutgoing()
                           if back.getToNode() is edge.getFromNode()}  # route 0's edges, and the way back along them
    rng = random.Random(seed)
    rng.shuffle(partings)
    reach: list[list[str]] = []  # routes whose walk drives on as far as the first target (used first)
    short: list[list[str]] = []  # and the others
    for i, nxt in partings:
        rest = sum(lengths[i + 1:])
        walk = _walk(nxt, banned, rest, rng, max_speed_mps)
        walked = sum(e.getLength() for e in walk)
        if walked >= MIN_AFTER_SPLIT_M:
            (reach if walked >= rest else short).append(route[:i + 1] + [e.getID() for e in walk])
    routes = [list(route), *(reach + short)[:count - 1]]
    if len(routes) < count:
        raise RouteError(f"team.targets = {count}: the route {route[0]!r} ... {route[-1]!r} has {len(routes) - 1} "
                         f"usable partings (a junction {MIN_LEAD_M:g} m or more after its start and {MIN_REST_M:g} m "
                         f"or more before its end, an edge to leave by that drives on {MIN_AFTER_SPLIT_M:g} m or more "
                         f"with no lane faster than {max_speed_mps:g} m/s); accepted is team.targets <= "
                         f"{len(routes)} on this route, or a longer route")
    return routes
