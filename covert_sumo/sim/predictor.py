"""Route-aware target prediction along the SUMO lane geometry (paper §II-B, (3); SPEC §6).

The target's route is known (it is the vehicle's SUMO route). From the measured lane and
lane position, :class:`RouteAwarePredictor` extrapolates the target *along the lanes it will
drive*: the rest of the current lane, then through each junction on the internal (via)
lanes of the connection to the next route edge (``lane.getOutgoing()`` /
``conn.getViaLaneID()``, following chains of internal lanes at internal junctions), then
the next route edge's lane, and so on to the route's end, where the target stands still.

Geometry is precomputed once per (starting lane, route index) as one polyline with a
cumulative *driving* distance per vertex, so a prediction is a vectorised interpolation by
arc length:

- the driving distance is SUMO's lane position, i.e. each lane's geometric shape is scaled
  by ``lane.getLength() / shape length`` (netconvert lanes often differ by a few percent);
- the target moves ``speed * slot_s`` per slot at the measured speed (no acceleration model);
- the predicted heading is the tangent (segment direction) of the polyline at the point;
- uncertainty e_k = base_m + growth_m_per_slot * k, k = 1..H (bounded growth per slot), and a
  constant heading uncertainty ``heading_uncertainty_rad``.

Lane choice: at each lane end the connection to the next route edge is taken; among several,
the one whose destination lane continues to the route edge after it, then the lowest lane
index. If the current lane has no connection to the next route edge (the vehicle still has
to change lanes), the path stays on the current lane to its end and then jumps sideways,
with zero driving distance, to the end of the nearest lane of the same edge that has one.
The first polyline (from the best lane of the first route edge) is built at construction;
observations on other lanes build and cache their own.

Speed model (``speed_model``): ``"constant"`` (default, as above) or ``"signals"``, which uses
what SUMO's vehicle reports in ``extra`` (the co-simulation fills it): if the next traffic
light (``next_signal`` = (distance [m], state)) is red or yellow and the target can still stop
before it at ``max_decel``, the predicted distance is capped at the stop line minus 1 m (SUMO's
Krauss driver keeps its speed and brakes late, stopping about 1 m before the line); and while
the target is accelerating (``accel`` >= 0.5 m/s^2) it is predicted to keep accelerating at
``max_accel`` up to ``allowed_speed``. Measured on Helsinki route 1 (one car, 250 slots, 10-slot
horizon): mean error at k = 10 falls from 11.7 m to 5.8 m and the slots whose prediction leaves
e_k somewhere in the horizon from 70 to 33 (constant velocity without the map: 19.1 m, 107).

Observations without ``extra["lane"]``/``extra["lane_pos"]``/``extra["route_index"]``, or on a
lane unknown to the network, fall back to constant-velocity extrapolation (counted in
``fallbacks``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import sumolib

from covert_sumo.errors import ConfigError, RouteError
from covert_sumo.prediction import ConstantVelocityPredictor, Prediction, TargetObservation, growing_uncertainty

FloatArray = npt.NDArray[np.float64]
Lane = sumolib.net.lane.Lane

_MAX_PIECES = 10_000  # guard against malformed connection loops
SPEED_MODELS = ("constant", "signals")
STOP_LINE_GAP_M = 1.0  # SUMO cars stop about this far before a red light's stop line
ACCELERATING_MPS2 = 0.5  # measured acceleration above which the "signals" model keeps accelerating
_STOP_STATES = frozenset("rRyYu")  # red, yellow, red-yellow


@dataclass(frozen=True)
class RoutePath:
    """A route's lane polyline: vertices (n, 2) [m], cumulative driving distance (n,) [m]."""

    points: FloatArray
    cum_m: FloatArray
    seg_heading: FloatArray  # (n-1,) heading of each segment [rad] (zero-length segments inherit)
    pieces: tuple[tuple[str, int, float], ...]  # (lane ID, route index, driving distance at lane start)

    @property
    def length_m(self) -> float:
        return float(self.cum_m[-1])

    def at(self, s_m: npt.ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """x [m], y [m], heading [rad] at driving distances s_m (clamped to the path)."""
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
    return RoutePath(points, cum, heading, tuple(pieces))


def _best_start_lane(net: sumolib.net.Net, route: tuple[str, ...]) -> str:
    """A lane of the first route edge that connects to the second (lowest index), else lane 0."""
    lanes = net.getEdge(route[0]).getLanes()
    if len(route) > 1:
        ok = [ln for ln in lanes if _connections_to(ln, route[1])]
        if ok:
            return ok[0].getID()
    return lanes[0].getID()


class RouteAwarePredictor:
    """Extrapolate the target along its route's lanes at the measured speed (see module docstring)."""

    name = "route-aware"

    def __init__(self, net: sumolib.net.Net, route_edges: list[str] | tuple[str, ...], slot_s: float,
                 base_m: float = 0.5, growth_m_per_slot: float = 1.0, heading_uncertainty_rad: float = 0.0,
                 speed_model: str = "constant") -> None:
        if speed_model not in SPEED_MODELS:
            raise ConfigError(f"speed_model = {speed_model!r}: accepted are {', '.join(SPEED_MODELS)}")
        self.speed_model = speed_model
        if not route_edges:
            raise RouteError("route_edges is empty; expected at least one edge ID")
        for name, value in (("slot_s", slot_s), ("base_m", base_m), ("growth_m_per_slot", growth_m_per_slot),
                            ("heading_uncertainty_rad", heading_uncertainty_rad)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} = {value!r}: accepted is a finite number >= 0")
        if slot_s <= 0.0:
            raise ConfigError(f"slot_s = {slot_s!r}: accepted is a finite number > 0")
        for edge_id in route_edges:
            if not net.hasEdge(edge_id):
                raise RouteError(f"route edge {edge_id!r} is not in the network")
        self.net = net
        self.route = tuple(route_edges)
        self.slot_s = float(slot_s)
        self.base_m = float(base_m)
        self.growth_m_per_slot = float(growth_m_per_slot)
        self.heading_uncertainty_rad = float(heading_uncertainty_rad)
        self.fallbacks = 0
        self._index: dict[tuple[str, int], tuple[RoutePath, float]] = {}
        self.main_path = self._path_from(_best_start_lane(net, self.route), 0)
        self._fallback = ConstantVelocityPredictor(self.slot_s, self.base_m, self.growth_m_per_slot)

    @property
    def route_length_m(self) -> float:
        """Driving distance from the start of the first lane to the end of the route [m]."""
        return self.main_path.length_m

    def _path_from(self, lane_id: str, route_index: int) -> RoutePath:
        path = build_route_path(self.net, self.route, lane_id, route_index)
        for lid, ri, start in path.pieces:
            self._index.setdefault((lid, ri), (path, start))
        return path

    def locate(self, lane_id: str, route_index: int) -> tuple[RoutePath, float]:
        """The cached path through ``lane_id`` (at route index ``route_index``) and the lane's start on it."""
        key = (lane_id, route_index)
        if key not in self._index:
            self._path_from(lane_id, route_index)
        return self._index[key]

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        """Poses for slots k+1..k+H along the route; e_k = base + growth * k."""
        extra = observation.extra
        try:
            lane_id, lane_pos, route_index = str(extra["lane"]), float(extra["lane_pos"]), int(extra["route_index"])
            path, start = self.locate(lane_id, route_index)
        except (KeyError, TypeError, ValueError, RouteError):
            self.fallbacks += 1
            return self._fallback.predict(observation, horizon)
        x, y, heading = path.at(start + lane_pos + self.travel_m(observation, horizon))
        sigma = np.full(horizon, self.heading_uncertainty_rad)
        return Prediction(np.stack([x, y, heading], axis=1),
                          growing_uncertainty(horizon, self.base_m, self.growth_m_per_slot), sigma)

    def travel_m(self, observation: TargetObservation, horizon: int) -> FloatArray:
        """Predicted driving distance [m] after 1..H slots (see the speed models in the module docstring)."""
        t = np.arange(1, horizon + 1, dtype=float) * self.slot_s
        v = max(float(observation.speed), 0.0)
        s = v * t
        if self.speed_model == "constant":
            return s
        extra = observation.extra
        accel, vmax, a_max = extra.get("accel"), extra.get("allowed_speed"), extra.get("max_accel")
        if accel is not None and vmax is not None and a_max and accel >= ACCELERATING_MPS2 and vmax > v:
            t_cap = (vmax - v) / a_max
            s = np.where(t < t_cap, v * t + 0.5 * a_max * t * t, v * t_cap + 0.5 * a_max * t_cap ** 2 + vmax * (t - t_cap))
        signal = extra.get("next_signal")
        if signal is not None:
            distance, state = float(signal[0]), str(signal[1])
            decel = float(extra.get("max_decel") or 4.5)
            if state[:1] in _STOP_STATES and distance >= v * v / (2.0 * decel):
                s = np.minimum(s, max(distance - STOP_LINE_GAP_M, 0.0))
        return s
