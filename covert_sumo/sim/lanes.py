"""The lanes a target drives along its route, as one polyline with SUMO's driving distances (SPEC §6).

:func:`build_route_path` follows the route from a lane: the rest of the lane, then through each
junction on the internal (via) lanes of the connection to the next route edge
(``lane.getOutgoing()`` / ``conn.getViaLaneID()``, following chains of internal lanes at internal
junctions), then the next route edge's lane, and so on to the route's end. Each lane's shape is
scaled by ``lane.getLength() / shape length``, so the distance along the path is SUMO's lane
position. Lane choice and lane changes: see :mod:`covert_sumo.sim.predictor`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import sumolib
from sumolib.net.lane import Lane  # sumolib is untyped: Any to mypy

from covert_sumo.errors import RouteError

FloatArray = npt.NDArray[np.float64]

_MAX_PIECES = 10_000  # guard against malformed connection loops


@dataclass(frozen=True)
class RoutePath:
    """A route's lane polyline: vertices (n, 2) [m], cumulative driving distance (n,) [m]."""

    points: FloatArray
    cum_m: FloatArray
    seg_heading: FloatArray  # (n-1,) heading of each segment [rad] (zero-length segments inherit)
    pieces: tuple[tuple[str, int, float], ...]  # (lane ID, route index, driving distance at lane start)
    piece_speed_mps: FloatArray = field(default_factory=lambda: np.empty(0))  # speed limit of each piece's lane

    @property
    def length_m(self) -> float:
        """Total driving length [m] of the path."""
        return float(self.cum_m[-1])

    def body_heading(self, s_m: npt.ArrayLike, length_m: float) -> FloatArray:
        """Heading [rad] of a vehicle whose front is at ``s_m`` and back ``length_m`` behind it on the path.

        SUMO's vehicle angle is the direction from the back to the front position (the chord
        over the vehicle's length), not the lane tangent at the front; where the back lies
        before the path's start, the tangent at the front is used.
        """
        s = np.asarray(s_m, dtype=float)
        x1, y1, tangent = self.at(s)
        if length_m <= 0.0:
            return tangent
        back = s - length_m
        x0, y0, _ = self.at(back)
        chord = np.arctan2(y1 - y0, x1 - x0)
        ok = (back >= self.cum_m[0]) & (np.hypot(x1 - x0, y1 - y0) > 1e-6)
        return np.where(ok, chord, tangent)

    def at(self, s_m: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Position x [m], y [m] and heading [rad] at driving distances s_m (clamped to the path)."""
        cum = self.cum_m
        s = np.clip(np.asarray(s_m, dtype=float), 0.0, cum[-1])
        seg = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(cum) - 2)
        ds = cum[seg + 1] - cum[seg]
        t = np.where(ds > 0.0, (s - cum[seg]) / np.where(ds > 0.0, ds, 1.0), 1.0)
        p0, p1 = self.points[seg], self.points[seg + 1]
        xy = p0 + t[..., None] * (p1 - p0)
        return xy[..., 0], xy[..., 1], self.seg_heading[seg]


def _lane_geometry(lane: Lane) -> tuple[FloatArray, FloatArray]:
    """Lane vertices (n, 2) [m] and their driving distance from the lane start [m]."""
    pts = np.asarray([p[:2] for p in lane.getShape()], dtype=float)
    if len(pts) == 1:
        pts = np.vstack([pts, pts])
    geo = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    scale = lane.getLength() / geo[-1] if geo[-1] > 0.0 else 0.0
    return pts, geo * scale


def _connections_to(lane: Lane, edge_id: str) -> list[sumolib.net.connection.Connection]:
    return [c for c in lane.getOutgoing() if c.getTo().getID() == edge_id]


def _pick_connection(lane: Lane, route: tuple[str, ...], nxt: int) -> sumolib.net.connection.Connection | None:
    """Connection from ``lane`` to route edge ``nxt``; prefer one that continues to ``nxt + 1``."""
    conns = _connections_to(lane, route[nxt])
    if not conns:
        return None
    after = route[nxt + 1] if nxt + 1 < len(route) else None

    def key(c: sumolib.net.connection.Connection) -> tuple[int, int]:
        continues = after is None or bool(_connections_to(c.getToLane(), after))
        return (0 if continues else 1, c.getToLane().getIndex())

    return min(conns, key=key)


def build_route_path(net: sumolib.net.Net, route: tuple[str, ...], lane_id: str, route_index: int) -> RoutePath:
    """The lane polyline from the start of ``lane_id`` (on or after route edge ``route_index``) to the route's end."""
    lane = net.getLane(lane_id)
    i = route_index
    chunks: list[tuple[FloatArray, FloatArray]] = []
    pieces: list[tuple[str, int, float]] = []
    offset = 0.0

    def add(ln: Lane, ri: int, end_only: bool = False) -> None:
        nonlocal offset
        pts, cum = _lane_geometry(ln)
        if end_only:  # sideways jump to the end of a parallel lane: zero driving distance
            chunks.append((pts[-1:], np.array([offset])))
            return
        pieces.append((ln.getID(), ri, offset))
        chunks.append((pts, cum + offset))
        offset += float(cum[-1])

    add(lane, i)
    for _ in range(_MAX_PIECES):
        if i + 1 >= len(route):
            break
        conn = _pick_connection(lane, route, i + 1)
        if conn is None:
            if lane.getEdge().getFunction() == "internal":  # no recorded continuation: go to the target lane
                targets = [ln for ln in net.getEdge(route[i + 1]).getLanes()]
                lane, i = targets[0], i + 1
                add(lane, i)
                continue
            options = [ln for ln in lane.getEdge().getLanes() if _connections_to(ln, route[i + 1])]
            if not options:
                raise RouteError(f"route edge {lane.getEdge().getID()!r} has no lane leading to {route[i + 1]!r}; "
                                 "expected a connected route")
            lane = min(options, key=lambda ln: (abs(ln.getIndex() - lane.getIndex()), ln.getIndex()))
            add(lane, i, end_only=True)
            conn = _pick_connection(lane, route, i + 1)
            assert conn is not None
        via = conn.getViaLaneID()
        if via:
            lane = net.getLane(via)
            add(lane, i)
        else:
            lane, i = conn.getToLane(), i + 1
            add(lane, i)
    points = np.vstack([c[0] for c in chunks])
    cum = np.concatenate([c[1] for c in chunks])
    d = np.diff(points, axis=0)
    raw = np.arctan2(d[:, 1], d[:, 0])
    moving = np.diff(cum) > 0.0
    heading = np.empty(len(raw))
    last = float(raw[np.argmax(moving)]) if moving.any() else 0.0
    for k in range(len(raw)):  # zero-length (and sideways-jump) segments inherit the previous heading
        if moving[k]:
            last = float(raw[k])
        heading[k] = last
    limits = np.array([net.getLane(lane_id).getSpeed() for lane_id, _, _ in pieces], dtype=float)
    return RoutePath(points, cum, heading, tuple(pieces), limits)


def best_start_lane(net: sumolib.net.Net, route: tuple[str, ...]) -> str:
    """A lane of the first route edge that connects to the second (lowest index), else lane 0."""
    lanes = net.getEdge(route[0]).getLanes()
    if len(route) > 1:
        ok = [ln for ln in lanes if _connections_to(ln, route[1])]
        if ok:
            return ok[0].getID()
    return lanes[0].getID()


def main_route_path(net: sumolib.net.Net, route: Sequence[str]) -> RoutePath:
    """The route's lane path from the best lane of its first edge (its length is the route's driving distance)."""
    return build_route_path(net, tuple(route), best_start_lane(net, tuple(route)), 0)
