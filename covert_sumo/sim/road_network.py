"""Road-network target prediction without the route: a mixture over the lane sequences the target can drive.

Issue 11 (Salmond, Clark, Vinter and Godsill's road-network target model). The
predictor knows the map (lanes, their connections and speed limits) and what a tracker observes
of the target (its lane and lane position, its speed history, the light it drives towards and,
where the session records it, its blinkers), and never the vehicle's route or
``RoadObservation.route_index``.

Branches. From the target's current lane the lane connections are walked (``lane.getOutgoing()``,
through the internal (via) lanes of each connection, as :mod:`covert_sumo.sim.lanes` does) out to
the distance the target's driver covers in the horizon plus a look-ahead (the largest uncertainty
radius and the driver's braking distance), giving a tree of lane sequences; each leaf is a branch.
Its prior weight is the product over the lanes it leaves of the choice weight of the connection
it takes, normalised over that lane's connections the vehicle class may use (a left-turn-only
lane gives one branch):

    w(c) = (straight_prior if |theta| < STRAIGHT_MAX_RAD else turn_prior) * exp(-|theta| / turn_scale_rad),

theta the turn angle of the connection (heading at the start of its destination lane minus that
at the end of the lane it leaves). A blinker (``vehicle_signals`` bits of SUMO's
``vehicle.getSignals()``: 1 right, 2 left; hazard lights, both bits, are ignored) multiplies by
``blinker_weight`` the weight of the branches whose first choice (at the first lane ahead with
more than one connection) turns to that side. Branches under ``prune_weight`` are pruned, at most
``max_branches`` kept (the heaviest) and the weights renormalised. A lane without a connection
(a dead end, or a network built without them) ends its branch: the driver stops at the lane's
end.

Weights between calls. The branches are hypotheses kept from call to call: at each call a branch
whose lanes do not contain the target's current lane (and every lane it drove since the last call,
``lane_history``) gets weight 0 and is dropped, the rest are renormalised, trimmed to start at the
current lane and extended where the horizon now reaches past their end (each extension splits a
branch's weight by the choice weights of the new junctions). If no branch is left (the target
took a pruned branch, changed lanes, or the predictor starts) the tree is enumerated afresh from
the current lane (counted in ``resets``).

Each branch: the poses along its lane polyline (each lane's shape scaled to SUMO's driving
distance, as :func:`covert_sumo.sim.lanes.build_route_path` does) from the speed model
(``driver``: :func:`covert_sumo.sim.driver.simulate_driver` with the driver estimated from the
speed history, braking for slower lanes, e.g. a sharp turn, on that branch, and stopping at the end
of the current lane where the signal head of the connection the branch takes shows red
(``RoadObservation.lane_signals``: each signalised connection of the car's lane and its state, what
a camera sees; a left-turn arrow can be red while straight is green); ``constant``: the measured
speed), the heading from the
vehicle's back to its front, e_k = base_m + growth_m_per_slot * k and, with ``heading_spread``,
the heading uncertainty of the route-aware predictor (the largest heading change within e_k along
the branch, capped to leave the zone non-empty).

With ``start_hedge_slots`` M > 0 (``speed_model`` "driver" only, off by default; the route-aware
predictor's start hedge, :mod:`covert_sumo.sim.predictor`) each branch standing at the red light (or
a yellow one it can still stop at) of the connection it takes becomes two: itself with 0.75 of its
weight and a timing twin (``PredictedBranch.timing``, named ``"<name> starts"``, 0.25) with the
target M slots after starting from that stop; the kept set and ``branch_set`` (the ``branch-change``
replans) are the route branches'.

What it does not use: the route, ``route_index``, ``signals_ahead`` (SUMO's ``getNextTLS`` lists
the lights along the vehicle's route and the states of the links the route takes) and any light
beyond the end of the current lane.

:meth:`RoadNetworkPredictor.predict` returns the mixture (a
:class:`~covert_sumo.prediction.Prediction` with its branches, each with the edges it drives), which
the online loop plans under (:mod:`covert_sumo.zones`, :class:`~covert_sumo.zones.BranchZone`);
:meth:`RoadNetworkPredictor.branches` the same at the lane level. Observations without a road
observation, or on a lane unknown to the network, fall back to constant-velocity extrapolation
(counted in ``fallbacks``).

:meth:`RoadNetworkPredictor.road_ahead` (a :class:`~covert_sumo.prediction.RoadAheadPredictor`, what a
team relay reads to see a sharp turn the prediction does not reach yet) gives the poses at given driving
distances along the most probable branch whatever the speed: the hypotheses a prediction would start
from, extended through the lane connections as above until they cover the largest distance, weighted by
the choice weights and the blinker, the heaviest taken (or the heaviest whose roads agree with a
branch's ``roads`` as far as both go); the kept set is not changed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import sumolib

from covert_sumo.errors import ConfigError
from covert_sumo.geometry import wrap_angle
from covert_sumo.params import Section, param
from covert_sumo.prediction import (
    PREDICTORS,
    ROAD_MAP,
    ConstantVelocityPredictor,
    LaneParams,
    Prediction,
    PredictionContext,
    RoadObservation,
    TargetObservation,
)
from covert_sumo.sim.driver import DriverEstimate, estimate_driver, red_light_stop_m, simulate_driver
from covert_sumo.sim.lanes import RoutePath, _lane_geometry
from covert_sumo.sim.predictor import (
    DEFAULT_VEHICLE_LENGTH_M,
    MAX_START_HEDGE_SLOTS,
    START_HEDGE_HELP,
    STARTS,
    SumoPredictionContext,
    body_poses,
    check_start_hedge,
    hedge_branches,
    poses_along,
    started_m,
)
from covert_sumo.zones import ZoneShape

FloatArray = npt.NDArray[np.float64]

SPEED_MODELS = ("constant", "driver")
STRAIGHT_MAX_RAD = 0.5  # a connection turning less than this is "straight" [rad]
BLINKER_RIGHT, BLINKER_LEFT = 1, 2  # SUMO VEH_SIGNAL_BLINKER_RIGHT / _LEFT bits of vehicle.getSignals()
MAX_EXPANSIONS = 4096  # lane-sequence evaluations per call (guard against dense networks and loops)
_PATH_CACHE_SIZE = 4096


@dataclass(frozen=True)
class RoadNetworkParams(LaneParams):
    """The road-network predictor's parameters: uncertainty growth, heading spread, speed model, priors, pruning."""

    speed_model: str = param("driver", choices=SPEED_MODELS,
                             help="driver (lane limits, braking for turns and a red light ahead, speed history) "
                                  "or constant speed")
    max_branches: int = param(8, ge=1, le=64, unit="branches", help="most branches kept per prediction")
    prune_weight: float = param(0.02, ge=0.0, lt=1.0, help="branches under this weight are dropped")
    straight_prior: float = param(1.0, gt=0.0, help="relative weight of going straight at a junction")
    turn_prior: float = param(1.0, gt=0.0, help="relative weight of turning at a junction (times the angle factor)")
    turn_scale_rad: float = param(1.5, gt=0.0, unit="rad",
                                  help="choice weight falls as exp(-|turn angle| / turn_scale_rad)")
    blinker_weight: float = param(4.0, ge=1.0,
                                  help="factor on the branches a blinker points to (1: blinkers ignored)")
    mixture: bool = param(True, help="hand the planner every kept branch (false: the heaviest alone, as one route)")
    start_hedge_slots: int = param(0, ge=0, le=MAX_START_HEDGE_SLOTS, unit="slots", help=START_HEDGE_HELP)


@dataclass(frozen=True)
class Branch:
    """One feasible lane sequence of the target with its weight and predicted poses for slots k+1..k+H."""

    weight: float
    lane_ids: tuple[str, ...]  # from the target's current lane on, internal lanes included
    poses: FloatArray  # (H, 3) x [m], y [m], heading [rad]
    uncertainty_m: FloatArray  # (H,) disc radius e_k [m]
    heading_uncertainty_rad: FloatArray  # (H,)
    s_m: FloatArray  # (H,) driving distance along the lane sequence's path from its first lane's start [m]

    @property
    def name(self) -> str:
        """The branch by the first normal lane after the current one (its last lane if there is none)."""
        return next((lane for lane in self.lane_ids[1:] if not lane.startswith(":")), self.lane_ids[-1])


@dataclass(frozen=True)
class _Hypothesis:
    """A kept lane sequence: base weight (priors, without the blinker) and its choices (lane, side)."""

    lanes: tuple[str, ...]
    weight: float
    choices: tuple[tuple[str, str], ...] = ()  # (lane ID the choice is made at the end of, left|right|straight)

    def trimmed(self, lane_id: str) -> _Hypothesis:
        i = self.lanes.index(lane_id)
        lanes = self.lanes[i:]
        return _Hypothesis(lanes, self.weight, tuple(c for c in self.choices if c[0] in lanes))


def turn_side(theta_rad: float) -> str:
    """``left`` (counter-clockwise), ``right`` or ``straight`` for a signed turn angle [rad]."""
    if theta_rad >= STRAIGHT_MAX_RAD:
        return "left"
    if theta_rad <= -STRAIGHT_MAX_RAD:
        return "right"
    return "straight"


def _agree(a: Sequence[str], b: Sequence[str]) -> bool:
    """True if the edge sequences ``a`` and ``b`` are the same as far as the shorter goes."""
    n = min(len(a), len(b))
    return tuple(a[:n]) == tuple(b[:n])


def blinker_side(signals: int | None) -> str | None:
    """The side a blinker points to from SUMO's signal bits (None: no blinker, or both: hazard lights)."""
    if signals is None:
        return None
    right, left = bool(signals & BLINKER_RIGHT), bool(signals & BLINKER_LEFT)
    if right == left:
        return None
    return "left" if left else "right"


def _end_heading(shape: Sequence[Sequence[float]], at_end: bool) -> float:
    pts = np.asarray([p[:2] for p in shape], dtype=float)
    d = np.diff(pts, axis=0)
    moving = np.hypot(d[:, 0], d[:, 1]) > 1e-9
    if not moving.any():
        return 0.0
    seg = d[moving][-1] if at_end else d[moving][0]
    return math.atan2(float(seg[1]), float(seg[0]))


def lane_sequence_path(net: sumolib.net.Net, lanes: Sequence[str]) -> RoutePath:
    """One polyline through ``lanes`` (consecutive, internal lanes included) with SUMO's driving distances.

    The pieces are (lane ID, index in ``lanes``, driving distance at the lane's start); the
    piece speed limits are the lanes' (what :func:`~covert_sumo.sim.driver.simulate_driver` reads).
    """
    chunks_p, chunks_c, pieces, limits = [], [], [], []
    offset = 0.0
    for i, lane_id in enumerate(lanes):
        lane = net.getLane(lane_id)
        pts, cum = _lane_geometry(lane)
        pieces.append((lane_id, i, offset))
        limits.append(float(lane.getSpeed()))
        chunks_p.append(pts)
        chunks_c.append(cum + offset)
        offset += float(cum[-1])
    points = np.vstack(chunks_p)
    cum_m = np.concatenate(chunks_c)
    d = np.diff(points, axis=0)
    raw = np.arctan2(d[:, 1], d[:, 0])
    moving = np.diff(cum_m) > 0.0
    heading = np.empty(len(raw))
    last = float(raw[np.argmax(moving)]) if moving.any() else 0.0
    for k in range(len(raw)):  # zero-length segments (lane joints) inherit the previous heading
        if moving[k]:
            last = float(raw[k])
        heading[k] = last
    return RoutePath(points, cum_m, heading, tuple(pieces), np.array(limits, dtype=float))


class RoadNetworkPredictor:
    """A mixture over the lane sequences the target can drive, from the map alone (see module docstring)."""

    name = "road-network"

    def __init__(self, net: sumolib.net.Net, slot_s: float, params: RoadNetworkParams | None = None,
                 zone_shape: ZoneShape | None = None, vehicle_length_m: float = DEFAULT_VEHICLE_LENGTH_M) -> None:
        if not (isinstance(slot_s, (int, float)) and math.isfinite(slot_s) and slot_s > 0.0):
            raise ConfigError(f"slot_s = {slot_s!r}: accepted is a finite number > 0")
        self.net = net
        self.slot_s = float(slot_s)
        self.params = params if params is not None else RoadNetworkParams()
        check_start_hedge(self.params.start_hedge_slots, self.params.speed_model)
        self.zone_shape = zone_shape
        self.vehicle_length_m = float(vehicle_length_m)
        self.fallbacks = 0
        self.resets = 0  # fresh enumerations (start, or no kept branch contained the target's lane)
        self._fallback = ConstantVelocityPredictor(self.slot_s, self.params.base_m, self.params.growth_m_per_slot)
        self._hyps: list[_Hypothesis] = []
        self._last_slot: int | None = None
        self._last: tuple[TargetObservation, int, list[Branch]] | None = None
        self._paths: dict[tuple[str, ...], RoutePath] = {}
        self._choices: dict[tuple[str, str], list[tuple[str, float, str]]] = {}

    # -- the map ---------------------------------------------------------------------------------------------------
    def successors(self, lane_id: str, vehicle_class: str = "passenger") -> list[tuple[str, float, str]]:
        """(next lane ID, normalised choice weight, side) of each connection the vehicle class may take.

        The next lane is the connection's first internal (via) lane, else its destination lane.
        Empty for a lane without connections (a dead end).
        """
        key = (lane_id, vehicle_class)
        if key in self._choices:
            return self._choices[key]
        p = self.params
        lane = self.net.getLane(lane_id)
        out_heading = _end_heading(lane.getShape(), at_end=True)
        options: list[tuple[str, float, str]] = []
        for conn in lane.getOutgoing():
            to_lane = conn.getToLane()
            via = conn.getViaLaneID()
            nxt = via or to_lane.getID()
            if not (to_lane.allows(vehicle_class) and self.net.getLane(nxt).allows(vehicle_class)):
                continue
            theta = float(wrap_angle(_end_heading(to_lane.getShape(), at_end=False) - out_heading))
            side = turn_side(theta)
            prior = p.straight_prior if side == "straight" else p.turn_prior
            options.append((nxt, prior * math.exp(-abs(theta) / p.turn_scale_rad), side))
        total = sum(w for _, w, _ in options)
        result = [(nxt, w / total, side) for nxt, w, side in options] if total > 0.0 else []
        self._choices[key] = result
        return result

    def _known_lane(self, lane_id: str) -> bool:
        try:
            self.net.getLane(lane_id)
        except (KeyError, ValueError, IndexError):
            return False
        return True

    def path(self, lanes: tuple[str, ...]) -> RoutePath:
        """The polyline of a lane sequence (cached)."""
        found = self._paths.get(lanes)
        if found is None:
            if len(self._paths) >= _PATH_CACHE_SIZE:
                self._paths.clear()
            found = self._paths[lanes] = lane_sequence_path(self.net, lanes)
        return found

    # -- the speed model -------------------------------------------------------------------------------------------
    def travel_m(self, observation: TargetObservation, path: RoutePath, dead_end: bool, horizon: int) -> FloatArray:
        """Driving distance [m] after 1..H slots along ``path`` from the observed lane position (its first lane)."""
        road = observation.road
        assert road is not None
        s0 = float(road.lane_pos_m)
        v = max(float(observation.speed), 0.0)
        end = path.length_m
        if self.params.speed_model == "constant":
            return np.minimum(s0 + v * self.slot_s * np.arange(1, horizon + 1, dtype=float), end) - s0
        driver = estimate_driver(self.net, road, self.slot_s)
        stop = end if dead_end else math.inf
        red = self._red_stop_m(observation, path, driver)
        if red is not None:
            stop = min(stop, red)
        return simulate_driver(path, s0, v, horizon, self.slot_s, driver, None if math.isinf(stop) else stop)

    def _red_stop_m(self, observation: TargetObservation, path: RoutePath, driver: DriverEstimate) -> float | None:
        """Where [m, on ``path``] the driver stands for the light of the connection the path takes, None for none."""
        road = observation.road
        assert road is not None
        s0 = float(road.lane_pos_m)
        remaining = float(path.pieces[1][2]) - s0 if len(path.pieces) > 1 else path.length_m - s0
        taken = path.pieces[1][0] if len(path.pieces) > 1 else None  # the connection this branch takes
        lights = [(remaining, state) for lane, state in road.lane_signals if lane == taken]
        red = red_light_stop_m(lights, max(float(observation.speed), 0.0), driver.decel_mps2)
        return None if red is None else s0 + red

    def _starts(self, observation: TargetObservation, branch: Branch, driver: DriverEstimate) -> Prediction | None:
        """The start hedge of ``branch``: the target ``start_hedge_slots`` slots gone from its stop (None: no stop)."""
        road = observation.road
        assert road is not None
        path = self.path(branch.lane_ids)
        stop = self._red_stop_m(observation, path, driver)
        s = None if stop is None else started_m(path, branch.s_m, stop, self.params.start_hedge_slots, self.slot_s,
                                                driver)
        return None if s is None else self._along(path, s, road)

    def _lookahead_m(self, observation: TargetObservation, horizon: int) -> float:
        """Distance beyond the last predicted position a branch must still cover [m]: e_H and the braking distance."""
        e_h = self.params.base_m + self.params.growth_m_per_slot * horizon
        road = observation.road
        decel = float(road.max_decel_mps2 or 4.5) if road is not None else 4.5
        v = max(float(observation.speed), 0.0, *(road.speed_history_mps[-1:] if road is not None else ()))
        return e_h + v * v / (2.0 * decel) + 2.0 * v * self.slot_s

    # -- the mixture -----------------------------------------------------------------------------------------------
    def _condition(self, road: RoadObservation, slot: int) -> list[_Hypothesis]:
        """The kept hypotheses consistent with the lanes driven since the last call, trimmed to the current lane."""
        lane = road.lane_id
        since = slot - self._last_slot if self._last_slot is not None else 1
        driven = [ln for ln in road.lane_history[-max(since, 1):] if ln] or [lane]
        if driven[-1] != lane:
            driven.append(lane)
        kept: dict[tuple[str, ...], _Hypothesis] = {}
        for h in self._hyps:
            if not self._drove(h.lanes, driven):
                continue  # the target has left this branch: weight 0
            t = h.trimmed(lane)
            if t.lanes in kept:  # two branches that differ only behind the target
                t = _Hypothesis(t.lanes, kept[t.lanes].weight + t.weight, t.choices)
            kept[t.lanes] = t
        return list(kept.values())

    @staticmethod
    def _drove(lanes: tuple[str, ...], driven: Sequence[str]) -> bool:
        """True if every lane of ``driven`` is on ``lanes``, in order (repeats allowed)."""
        at = 0
        for ln in driven:
            try:
                at = lanes.index(ln, at)
            except ValueError:
                return False
        return True

    def _expand(self, hyps: list[_Hypothesis], vehicle_class: str,
                covered: Callable[[tuple[str, ...], RoutePath, bool], bool]) -> list[_Hypothesis]:
        """Extend each hypothesis through the lane connections until ``covered(lanes, path, dead end)`` holds.

        Returns the leaves (a dead end ends its branch); a child whose weight cannot reach
        ``prune_weight`` even with the blinker's factor is not kept, unless that would keep no leaf
        at all (every connection of a junction under the floor): then the search is run again keeping every child.
        """
        p = self.params
        floor = p.prune_weight / p.blinker_weight
        return self._grow(hyps, vehicle_class, covered, floor) or self._grow(hyps, vehicle_class, covered, 0.0)

    def _grow(self, hyps: list[_Hypothesis], vehicle_class: str,
              covered: Callable[[tuple[str, ...], RoutePath, bool], bool], floor: float) -> list[_Hypothesis]:
        """:meth:`_expand`'s search with the children under ``floor`` (a weight) dropped."""
        stack = list(hyps)
        leaves: list[_Hypothesis] = []
        evaluations = 0
        while stack:
            h = stack.pop()
            evaluations += 1
            succ = self.successors(h.lanes[-1], vehicle_class)
            reached = covered(h.lanes, self.path(h.lanes), not succ)
            if not succ or reached or evaluations >= MAX_EXPANSIONS:
                leaves.append(h)
                continue
            for nxt, w, side in succ:
                weight = h.weight * w
                if weight < floor and len(succ) > 1:
                    continue
                choices = h.choices + ((h.lanes[-1], side),) if len(succ) > 1 else h.choices
                stack.append(_Hypothesis(h.lanes + (nxt,), weight, choices))
        return leaves

    def _start(self, road: RoadObservation, slot: int) -> tuple[list[_Hypothesis], bool]:
        """The hypotheses a call starts from, weights normalised, and whether they are enumerated afresh (none kept)."""
        hyps = self._condition(road, slot)
        fresh = not hyps
        if fresh:
            hyps = [_Hypothesis((road.lane_id,), 1.0)]
        total = sum(h.weight for h in hyps)
        return [_Hypothesis(h.lanes, h.weight / total, h.choices) for h in hyps], fresh

    def _blinker_factor(self, h: _Hypothesis, side: str | None) -> float:
        if side is None or not h.choices:
            return 1.0
        return self.params.blinker_weight if h.choices[0][1] == side else 1.0

    def _effective(self, leaves: Sequence[_Hypothesis], side: str | None) -> FloatArray:
        """The leaves' weights with the blinker's factor (``side``: where it points, None: none), summing to 1."""
        effective = np.array([h.weight * self._blinker_factor(h, side) for h in leaves])
        return np.asarray(effective / effective.sum(), dtype=float)

    def _body_length_m(self, road: RoadObservation) -> float:
        """The vehicle length [m] the body heading is taken over: the observed one, else the default."""
        return float(road.vehicle_length_m or self.vehicle_length_m)

    def _branch(self, observation: TargetObservation, h: _Hypothesis, weight: float, travel: FloatArray,
                horizon: int) -> Branch:
        road = observation.road
        assert road is not None
        s = float(road.lane_pos_m) + travel
        pred = self._along(self.path(h.lanes), s, road)
        return Branch(weight, h.lanes, pred.poses, pred.uncertainty_m, pred.heading_uncertainty_rad, s)

    def _along(self, path: RoutePath, s: FloatArray, road: RoadObservation) -> Prediction:
        """The prediction at driving distances ``s`` [m] on ``path`` with this predictor's uncertainty."""
        p = self.params
        return poses_along(path, s, self._body_length_m(road), p.base_m, p.growth_m_per_slot,
                           p.heading_uncertainty_rad, p.heading_spread, self.zone_shape)

    def branches(self, observation: TargetObservation, horizon: int) -> list[Branch]:
        """The weighted branches for slots k+1..k+H, heaviest first, weights summing to 1 (updates the kept set).

        Empty for an observation without a road observation or on a lane unknown to the network
        (:meth:`predict` then falls back to constant velocity).
        """
        if self._last is not None and self._last[1] == horizon and self._last[0] == observation:
            return self._last[2]
        road = observation.road
        if road is None or not self._known_lane(road.lane_id):
            return []
        hyps, fresh = self._start(road, observation.slot)
        self.resets += fresh
        s0 = float(road.lane_pos_m)
        extra = self._lookahead_m(observation, horizon)
        travels: dict[tuple[str, ...], FloatArray] = {}

        def covered(lanes: tuple[str, ...], path: RoutePath, dead_end: bool) -> bool:
            """The driver's reach in the horizon plus the look-ahead is on the path (its travel kept for the leaf)."""
            travel = travels[lanes] = self.travel_m(observation, path, dead_end, horizon)
            return s0 + float(travel[-1]) + extra <= path.length_m

        leaves = self._expand(hyps, road.vehicle_class, covered)
        effective = self._effective(leaves, blinker_side(road.vehicle_signals))
        order = [i for i in np.argsort(-effective, kind="stable") if effective[i] >= self.params.prune_weight]
        if not order:  # everything under the threshold: keep the heaviest
            order = [int(np.argmax(effective))]
        order = order[: self.params.max_branches]
        kept_eff = effective[order] / effective[order].sum()
        base_total = sum(leaves[i].weight for i in order)
        self._hyps = [_Hypothesis(leaves[i].lanes, leaves[i].weight / base_total, leaves[i].choices) for i in order]
        self._last_slot = observation.slot
        result = [self._branch(observation, leaves[i], float(w), travels[leaves[i].lanes], horizon)
                  for i, w in zip(order, kept_eff, strict=True)]
        self._last = (observation, horizon, result)
        return result

    def road_ahead(self, observation: TargetObservation, distances_m: FloatArray,
                   roads: Sequence[str] | None = None) -> FloatArray | None:
        """Poses (n, 3) [m, m, rad] the target will have ``distances_m`` [m] further along its most probable branch.

        The branch is the heaviest (choice weights and blinker, as in :meth:`branches`) of the hypotheses
        :meth:`branches` would start from now, extended through the lane connections until it covers the
        largest distance; past a dead end the poses stay at the lane's end. The heading is the body's. The
        kept set is read, not updated. ``roads`` (a :attr:`~covert_sumo.prediction.PredictedBranch.roads`, the
        edges a branch drives from the target's road on): the heaviest of those whose edges agree with them as far
        as both go instead (None when none does), so that two branches that part only at a later junction each have
        their own road; an empty ``roads`` has none. None without a road observation or on a lane unknown to the
        network.
        """
        road = observation.road
        if road is None or not self._known_lane(road.lane_id):
            return None
        s = float(road.lane_pos_m) + np.asarray(distances_m, dtype=float)
        reach = float(s.max(initial=road.lane_pos_m))
        leaves = self._expand(self._start(road, observation.slot)[0], road.vehicle_class,
                              lambda _lanes, path, _dead_end: reach <= path.length_m)
        weights = self._effective(leaves, blinker_side(road.vehicle_signals)) if leaves else np.zeros(0)
        if roads is not None and not roads:
            return None  # a branch without known roads has no road ahead
        if roads is not None:
            weights = np.where([_agree(self.roads(h.lanes), roads) for h in leaves], weights, -1.0)
        if not leaves or weights.max() < 0.0:
            return None
        top = leaves[int(np.argmax(weights))]
        return body_poses(self.path(top.lanes), s, self._body_length_m(road))

    def branch_set(self, observation: TargetObservation, horizon: int) -> tuple[str, ...]:
        """The kept branches, heaviest first, each by the first normal lane after the current one (or its last)."""
        return tuple(b.name for b in self.branches(observation, horizon))

    def roads(self, lane_ids: Sequence[str]) -> tuple[str, ...]:
        """The edges (internal ones included) a lane sequence drives, in order."""
        edges: list[str] = []
        for lane_id in lane_ids:
            edge = self.net.getLane(lane_id).getEdge().getID()
            if not edges or edges[-1] != edge:
                edges.append(edge)
        return tuple(edges)

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        """The mixture of the kept branches for slots k+1..k+H (``poses`` those of the most probable)."""
        found = self.branches(observation, horizon)
        if not found:
            self.fallbacks += 1
            return self._fallback.predict(observation, horizon)
        if not self.params.mixture:
            found = found[:1]
        road = observation.road
        assert road is not None
        driver = estimate_driver(self.net, road, self.slot_s) if self.params.start_hedge_slots else None
        return Prediction.mixture([branch for b in found for branch in hedge_branches(
            b.name, f"{b.name} {STARTS}", b.weight, Prediction(b.poses, b.uncertainty_m, b.heading_uncertainty_rad),
            None if driver is None else self._starts(observation, b, driver), self.roads(b.lane_ids))])


def make_road_network(params: Section, context: PredictionContext) -> RoadNetworkPredictor:
    """The road-network predictor of ``params`` on the context's network (the route is not read)."""
    if not (isinstance(context, SumoPredictionContext) and context.net is not None):
        raise ConfigError("predictor 'road-network' needs a SUMO road network")
    assert isinstance(params, RoadNetworkParams)
    return RoadNetworkPredictor(context.net, context.limits.slot_s, params, zone_shape=context.shape)


PREDICTORS.register("road-network", RoadNetworkParams, make_road_network, needs=frozenset({ROAD_MAP}),
                    summary="mixture over the lane sequences the target can drive, from the map alone (no route)")
