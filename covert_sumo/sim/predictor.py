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
- the target's position after k slots comes from the speed model (below);
- the predicted heading is the direction from the vehicle's back to its front (the chord over
  the vehicle's length ``road.vehicle_length_m``, default 5 m), which is how SUMO reports a
  vehicle's angle: on the six known routes the chord is within 0.002 rad of SUMO's angle, the
  lane tangent at the front (used before) off by up to 1.0 rad in junctions;
- uncertainty e_k = base_m + growth_m_per_slot * k, k = 1..H (bounded growth per slot), and a
  heading uncertainty ``heading_uncertainty_rad`` plus, with ``heading_spread`` (default), the
  largest heading change within e_k of the predicted point along the road: the target is
  somewhere in the disc of radius e_k, so on a bend its heading may be any of those, and the
  zone (defined by the heading) must hold for all of them.

Lane choice: at each lane end the connection to the next route edge is taken; among several,
the one whose destination lane continues to the route edge after it, then the lowest lane
index. If the current lane has no connection to the next route edge (the vehicle still has
to change lanes), the path stays on the current lane to its end and then jumps sideways,
with zero driving distance, to the end of the nearest lane of the same edge that has one.
The first polyline (from the best lane of the first route edge) is built at construction;
observations on other lanes build and cache their own.

Speed models (``speed_model``):

- ``"driver"`` (default): a car-following driver stepped once per slot along the path
  (:func:`simulate_driver`): it accelerates at its estimated rate up to its cruise speed on the
  current lane, slows down in time to the cruise speed of a slower lane ahead (junction
  internal lanes are slower where the turn is sharp; netconvert sets their limits from the
  turn radius) and stops 1 m before a red (or red-yellow) light, or a yellow one it can
  still stop at, braking at the vehicle class's deceleration (:func:`free_speed_mps`). The
  traffic lights' current states are assumed to hold over the horizon (the co-simulation
  replans when one switches). The driver's cruise ratio to the speed limits, or its own top
  speed, and its acceleration come from the measured speed history (:func:`estimate_driver`).
  With ``signal_timing`` and the lights' ``switches`` in the observation their announced switching times
  are used instead of holding their states (off by default, see below).
- ``"signals"``: constant speed, capped at a red or yellow light's stop line minus 1 m when the
  target can still stop before it at ``max_decel``, and while the target accelerates
  (``accel`` >= 0.5 m/s^2) further acceleration at ``max_accel`` up to ``allowed_speed``.
- ``"constant"``: ``speed * slot_s`` per slot at the measured speed.

What the prediction uses, and why a real tracker could have it (the co-simulation fills the typed
:class:`~covert_sumo.prediction.RoadObservation` each slot): the target's lane and lane position
(map matching of the tracked position); its route (the premise of the route-aware predictor); the
lane speed limits and junction geometry (the map: OSM ``maxspeed`` and the road network); the
measured speeds and lanes of the last 30 slots (the tracker's own track of the target); the
vehicle's length and its class's acceleration and deceleration (typical passenger-car values; the
acceleration is re-estimated from the track); for each traffic light ahead on the route its distance
and current state (``vehicle.getNextTLS``: the camera sees the light the car drives towards, the map
gives its stop line). Not used: SUMO's per-vehicle speed factor or ``getAllowedSpeed`` (the
``"signals"`` model reads these), the driver's random imperfection, anything about the simulation's
future. The opt-in ``signal_timing`` also reads when each light will switch (SUMO's signal program
and ``trafficlight.getNextSwitch``): what a signal-phase-and-timing (SPaT) broadcast of a connected
intersection announces, or what a tracker that has watched a fixed-time light's cycle knows; a
stronger assumption, hence not the default.

Measured on Helsinki route 1 (SUMO run of the target alone, seed 1, a prediction every slot,
10 slots ahead; mean error at k = 5 / k = 10): constant speed 3.8 / 11.7 m, "signals"
2.2 / 6.3 m, "driver" 1.4 / 4.7 m, "driver" with signal timing 1.0 / 1.9 m.

The radius' growth (``growth_m_per_slot``, 1 m per slot by default) at 0.5 (README, "How much of it is
the prediction's"; ``scenarios/team-prediction.toml``, ``team-hedge-seeds.toml``,
``team-split-seeds.toml``, ``team-split-other-seeds.toml``; the five routes other than west-oakland-3):
one UAV 97.53 % against 97.67 % (seeds 1-10), two UAVs in layers with the team's 2 m margin 99.52 %
against 99.44 % on seeds 1-10 but 99.45 % against 99.49 % on seeds 11-20, so the default stays; two
targets that part: both >= 95 % after the split in 39 against 37 of 49 runs with two UAVs and in 47
against 42 with three on seeds 1-10, in 38 against 32 and 44 against 42 on seeds 11-20: the same sign
on both seed sets with several targets, the three-UAV gains within the spread floating-point chaos alone
gives (README, the split paragraphs), the setting to try first for them. (Measured and not kept, ad-hoc, not
recorded: a radius of 1.5 m that does not grow, two UAVs following two targets that part, seeds 1-10:
both >= 95 % after the split in 39 against 37 of 49 runs; ``MIN_HALF_WIDTH_RAD`` 0.15 instead of 0.05
on the same runs, stopped after 21 of them: 15 against 16 met it.)

The start hedge (``start_hedge_slots`` m > 0, "driver" model; off by default): holding the lights'
states, the prediction has a target waiting at a red light stand there for the whole horizon, while
the light may turn green at any slot; a car starting into a sharp turn then swings its zone round
faster than a UAV flies (helsinki-1: 1.35 rad in one slot). With the hedge, where the prediction
stands at a red (or yellow) light's stop, it is a mixture of two branches: ``waits`` (weight 0.75,
the prediction as without the hedge) and ``starts`` (0.25), the target where a driver starting from
rest at the stop is after m slots (the driver model with the light green, ignoring the lights beyond
it), for every standing slot. The planner's zones are then those of both where they overlap
(:mod:`covert_sumo.zones`), so the UAV waits where it still sees the car m slots after it starts.
The ``starts`` branch is a branch of timing (``PredictedBranch.timing``), not of route: it is not
counted in ``prediction_branches`` and a team's relay does not take it
(:mod:`covert_sumo.team.relay`). The road-network predictor gives each of its route branches
standing at a red light the same twin (:func:`hedge_branches`). Like every branch it counts for the
replan triggers and ``prediction_error_m``, which measure the target against the nearest branch: a
car that starts is near ``starts``, so its start may trigger no ``deviation`` replan (the light's
``signal-change`` does, as it turns green), and the hedge's prediction errors are not comparable
with a prediction's without it.

Observations without a road observation (or its route index), or on a lane unknown to the
network, fall back to constant-velocity extrapolation (counted in ``fallbacks``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import sumolib

from covert_sumo.errors import ConfigError, RouteError
from covert_sumo.geometry import wrap_angle
from covert_sumo.params import Section, param
from covert_sumo.prediction import (
    PREDICTORS,
    ROAD_MAP,
    ConstantVelocityPredictor,
    LaneParams,
    PredictedBranch,
    Prediction,
    PredictionContext,
    SignalAhead,
    TargetObservation,
    growing_uncertainty,
)
from covert_sumo.sim.driver import (
    STOP_LINE_GAP_M,
    DriverEstimate,
    estimate_driver,
    red_light_stop_m,
    simulate_driver,
)
from covert_sumo.sim.lanes import RoutePath, best_start_lane, build_route_path
from covert_sumo.zones import ZoneShape

FloatArray = npt.NDArray[np.float64]

SPEED_MODELS = ("constant", "signals", "driver")
ACCELERATING_MPS2 = 0.5  # measured acceleration above which the "signals" model keeps accelerating
_STOP_STATES = frozenset("rRyYu")  # red, yellow, red-yellow
DEFAULT_VEHICLE_LENGTH_M = 5.0
MIN_HALF_WIDTH_RAD = 0.05  # heading spread capped to leave the zone this half-width at its outer radius
MAX_START_HEDGE_SLOTS = 10
START_HEDGE_WEIGHT = 0.25  # the start hedge's branch weight (the target standing keeps 0.75)
STANDING_TOLERANCE_M = 0.5  # a predicted target this close to a light's stop [m] stands at it
WAITS, STARTS = "waits", "starts"  # the start hedge's branches
START_HEDGE_HELP = ("driver model: where the target stands at a red light, a second branch with it that many slots "
                    "gone (0: off)")


def heading_spread_rad(path: RoutePath, s: FloatArray, heading: FloatArray, e: FloatArray, length_m: float,
                       samples: int = 9) -> FloatArray:
    """Largest heading change [rad] between s_k and any point within e_k of it along the path.

    The target is somewhere in the disc of radius e_k around the predicted point, so along
    the road within e_k of s_k; on a bend its heading there differs from the predicted one.
    """
    offsets = np.linspace(-1.0, 1.0, samples)
    around = s[:, None] + e[:, None] * offsets[None, :]
    h = path.body_heading(around, length_m)
    return np.asarray(np.max(np.abs(wrap_angle(h - heading[:, None])), axis=1), dtype=float)


def spread_cap_rad(shape: ZoneShape, e: FloatArray, heading_uncertainty_rad: float) -> FloatArray:
    """Largest heading spread [rad] that leaves the zone of uncertainty e a half-width of ``MIN_HALF_WIDTH_RAD``.

    Where no place is safe for every heading within e_k along the road (a sharp turn far
    ahead in the horizon), the zone is kept non-empty around the predicted heading instead,
    so the planner's hard-constrained search is not failed by an empty look-ahead stage.
    """
    outer = np.maximum(shape.r2_m - e, 1e-9)
    room = shape.mu_rad / 2.0 - np.arcsin(np.minimum(e / outer, 1.0)) - heading_uncertainty_rad
    return np.asarray(np.maximum(room - MIN_HALF_WIDTH_RAD, 0.0), dtype=float)


def check_start_hedge(start_hedge_slots: object, speed_model: str) -> int:
    """``start_hedge_slots`` if it is an integer 0..``MAX_START_HEDGE_SLOTS`` (0 unless the speed model is "driver")."""
    if not isinstance(start_hedge_slots, int) or not 0 <= start_hedge_slots <= MAX_START_HEDGE_SLOTS:
        raise ConfigError(f"start_hedge_slots = {start_hedge_slots!r}: "
                          f"accepted is an integer 0..{MAX_START_HEDGE_SLOTS}")
    if start_hedge_slots and speed_model != "driver":
        raise ConfigError(f"start_hedge_slots = {start_hedge_slots}: accepted only with speed_model = 'driver' "
                          f"(not {speed_model!r}), or 0")
    return start_hedge_slots


def started_m(path: RoutePath, s: FloatArray, stop_m: float, slots: int, slot_s: float,
              driver: DriverEstimate) -> FloatArray | None:
    """The start hedge's driving distances [m]: where ``s`` [m] stands at ``stop_m`` [m], ``slots`` slots gone from it.

    Where the prediction ``s`` has the target standing at a light's stop ``stop_m`` (within
    ``STANDING_TOLERANCE_M``), the target is instead where a driver starting from rest there is after
    ``slots`` slots of ``slot_s`` [s] (:func:`simulate_driver` with the light green, ignoring the lights
    beyond it); elsewhere as ``s``. None when the prediction never stands there.
    """
    standing = np.abs(s - stop_m) <= STANDING_TOLERANCE_M  # (with signal timing it may drive on past it)
    if not standing.any():
        return None
    gone_m = simulate_driver(path, stop_m, 0.0, slots, slot_s, driver)[-1]
    return np.where(standing, stop_m + gone_m, s)


def hedge_branches(name: str, twin: str, weight: float, waits: Prediction, starts: Prediction | None,
                   roads: tuple[str, ...] = ()) -> list[PredictedBranch]:
    """A route's branch of ``weight``, or with the start hedge ``starts`` its two: standing and gone (a timing one).

    The standing one is named ``name`` and keeps 1 - ``START_HEDGE_WEIGHT`` of the weight; the gone one,
    ``PredictedBranch.timing``, is named ``twin``.
    """
    if starts is None:
        return [PredictedBranch(name, weight, waits.poses, waits.uncertainty_m, waits.heading_uncertainty_rad, roads)]
    return [PredictedBranch(name, weight * (1.0 - START_HEDGE_WEIGHT), waits.poses, waits.uncertainty_m,
                            waits.heading_uncertainty_rad, roads),
            PredictedBranch(twin, weight * START_HEDGE_WEIGHT,
                            starts.poses, starts.uncertainty_m, starts.heading_uncertainty_rad, roads, timing=True)]


def body_poses(path: RoutePath, s: FloatArray, length_m: float) -> FloatArray:
    """Poses (n, 3) x [m], y [m], heading [rad] of a target whose front is at driving distances ``s`` [m] on ``path``.

    The heading is the body's: the back-to-front chord over ``length_m`` [m] (:meth:`RoutePath.body_heading`).
    """
    x, y, _ = path.at(s)
    return np.stack([x, y, path.body_heading(s, length_m)], axis=1)


def poses_along(path: RoutePath, s: FloatArray, length_m: float, base_m: float, growth_m_per_slot: float,
                heading_uncertainty_rad: float, heading_spread: bool, shape: ZoneShape | None) -> Prediction:
    """The prediction of a target at driving distances ``s`` [m] on ``path``: poses and bounded uncertainty.

    The heading is the body's (back-to-front chord over ``length_m``); e_k = base + growth * k; the
    heading uncertainty is ``heading_uncertainty_rad`` plus, with ``heading_spread``, the headings
    within e_k along the road (capped by :func:`spread_cap_rad` for ``shape``).
    """
    horizon = len(s)
    poses = body_poses(path, s, length_m)
    heading = poses[:, 2]
    e = growing_uncertainty(horizon, base_m, growth_m_per_slot)
    sigma = np.full(horizon, heading_uncertainty_rad)
    if heading_spread:
        spread = heading_spread_rad(path, s, heading, e, length_m)
        if shape is not None:
            spread = np.minimum(spread, spread_cap_rad(shape, e, heading_uncertainty_rad))
        sigma = sigma + spread
    return Prediction(poses, e, sigma)


class RouteAwarePredictor:
    """Extrapolate the target along its route's lanes with a speed model (see module docstring)."""

    name = "route-aware"

    def __init__(self, net: sumolib.net.Net, route_edges: list[str] | tuple[str, ...], slot_s: float,
                 base_m: float = 0.5, growth_m_per_slot: float = 1.0, heading_uncertainty_rad: float = 0.0,
                 speed_model: str = "driver", vehicle_length_m: float = DEFAULT_VEHICLE_LENGTH_M,
                 heading_spread: bool = True, signal_timing: bool = False,
                 zone_shape: ZoneShape | None = None, start_hedge_slots: int = 0) -> None:
        if speed_model not in SPEED_MODELS:
            raise ConfigError(f"speed_model = {speed_model!r}: accepted are {', '.join(SPEED_MODELS)}")
        self.speed_model = speed_model
        if not route_edges:
            raise RouteError("route_edges is empty; expected at least one edge ID")
        for name, value in (("slot_s", slot_s), ("base_m", base_m), ("growth_m_per_slot", growth_m_per_slot),
                            ("heading_uncertainty_rad", heading_uncertainty_rad),
                            ("vehicle_length_m", vehicle_length_m)):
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
        self.vehicle_length_m = float(vehicle_length_m)
        self.heading_spread = bool(heading_spread)
        self.zone_shape = zone_shape
        self.signal_timing = bool(signal_timing)
        self.start_hedge_slots = check_start_hedge(start_hedge_slots, speed_model)
        self.fallbacks = 0
        self._index: dict[tuple[str, int], tuple[RoutePath, float]] = {}
        self.main_path = self._path_from(best_start_lane(net, self.route), 0)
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

    def _on_route(self, observation: TargetObservation) -> tuple[RoutePath, float] | None:
        """(the path the target drives, its driving distance on it now [m]); None off the route."""
        road = observation.road
        try:
            if road is None or road.route_index is None:
                raise RouteError("no road observation with a route index")
            path, start = self.locate(road.lane_id, road.route_index)
        except (KeyError, RouteError):
            return None
        return path, start + road.lane_pos_m

    def road_ahead(self, observation: TargetObservation, distances_m: FloatArray,
                   roads: Sequence[str] | None = None) -> FloatArray | None:
        """Poses (n, 3) the target will have ``distances_m`` [m] further along its route (None off the route).

        One route: ``roads`` is not read.
        """
        found = self._on_route(observation)
        if found is None:
            return None
        (path, s0), road = found, observation.road
        assert road is not None
        return body_poses(path, s0 + np.asarray(distances_m, dtype=float),
                          float(road.vehicle_length_m or self.vehicle_length_m))

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        """Poses for slots k+1..k+H along the route; e_k = base + growth * k."""
        found = self._on_route(observation)
        if found is None:
            self.fallbacks += 1
            return self._fallback.predict(observation, horizon)
        path, s0 = found
        road = observation.road
        assert road is not None
        s = s0 + self.travel_m(observation, horizon, path, s0)
        length_m = float(road.vehicle_length_m or self.vehicle_length_m)
        waits = self._along(path, s, length_m)
        started = self._started_m(observation, path, s0, s) if self.start_hedge_slots else None
        if started is None:
            return waits
        return Prediction.mixture(hedge_branches(WAITS, STARTS, 1.0, waits, self._along(path, started, length_m)))

    def _along(self, path: RoutePath, s: FloatArray, length_m: float) -> Prediction:
        """The prediction at driving distances ``s`` [m] on ``path`` with this predictor's uncertainty."""
        return poses_along(path, s, length_m, self.base_m, self.growth_m_per_slot, self.heading_uncertainty_rad,
                           self.heading_spread, self.zone_shape)

    def _started_m(self, observation: TargetObservation, path: RoutePath, s0_m: float,
                   s: FloatArray) -> FloatArray | None:
        """The start hedge: driving distances [m] with the target ``start_hedge_slots`` slots gone from its stop.

        Where the prediction ``s`` [m] has the target standing at a red (or yellow) light's stop (the
        lights' states now, as the driver model holds them), the target is instead where a driver
        starting from rest at that stop is after ``start_hedge_slots`` slots (the driver model, the
        light green); elsewhere as ``s``. None when the prediction never stands at a light.
        """
        road = observation.road
        if self.speed_model != "driver" or road is None or not road.signals_ahead:
            return None
        driver = estimate_driver(self.net, road, self.slot_s)
        stop = red_light_stop_m([(light.distance_m, light.state) for light in road.signals_ahead],
                                max(float(observation.speed), 0.0), driver.decel_mps2)
        if stop is None:
            return None
        return started_m(path, s, s0_m + stop, self.start_hedge_slots, self.slot_s, driver)

    def _timed_travel(self, signals: Sequence[SignalAhead], path: RoutePath, s0_m: float, v: float, horizon: int,
                      driver: DriverEstimate) -> FloatArray:
        """The driver model with the lights' announced switching times (``SignalAhead.switches``).

        ``signals``: per light ahead its distance [m] and switches ((t [s], state), ...) with the state
        that holds from t seconds after the observation on (t = 0 first; SUMO's
        ``trafficlight.getNextSwitch``: a switch due at t is made at the start of the step that
        begins at t). In step k (from t = k*dt to (k+1)*dt) the driver sees the states at k*dt and
        stops where :func:`red_light_stop_m` says; speeds are refined once with the predicted
        speed at each step's start for the yellow rule.
        """
        timing = [(light.distance_m, light.switches or ()) for light in signals]
        speeds = np.full(horizon, v)
        travel = np.zeros(horizon)
        for _ in range(2):
            stops = np.full(horizon, np.nan)
            for k in range(horizon):
                t = k * self.slot_s
                done = travel[k - 1] if k > 0 else 0.0
                ahead = []
                for distance, changes in timing:
                    state = "G"
                    for t_from, st in changes:
                        if t_from <= t + 1e-9:
                            state = str(st)
                    if float(distance) - done >= -STOP_LINE_GAP_M:
                        ahead.append((float(distance) - done, state))
                stop = red_light_stop_m(ahead, float(speeds[k]), driver.decel_mps2)
                if stop is not None:
                    stops[k] = s0_m + done + stop
            travel = simulate_driver(path, s0_m, v, horizon, self.slot_s, driver, stops)
            speeds = np.concatenate([[v], np.diff(np.concatenate([[0.0], travel])) / self.slot_s])[:horizon]
        return travel

    def travel_m(self, observation: TargetObservation, horizon: int, path: RoutePath | None = None,
                 s0_m: float = 0.0) -> FloatArray:
        """Predicted driving distance [m] after 1..H slots (see the speed models in the module docstring)."""
        t = np.arange(1, horizon + 1, dtype=float) * self.slot_s
        v = max(float(observation.speed), 0.0)
        s = v * t
        if self.speed_model == "constant":
            return s
        road = observation.road
        if road is None:
            return s
        if self.speed_model == "driver":
            if path is None:
                path, start = self.locate(road.lane_id, road.route_index if road.route_index is not None else 0)
                s0_m = start + road.lane_pos_m
            driver = estimate_driver(self.net, road, self.slot_s)
            signals = road.signals_ahead
            if self.signal_timing and all(light.switches is not None for light in signals):
                return self._timed_travel(signals, path, s0_m, v, horizon, driver)
            stop = red_light_stop_m([(light.distance_m, light.state) for light in signals], v, driver.decel_mps2)
            return simulate_driver(path, s0_m, v, horizon, self.slot_s, driver,
                                   None if stop is None else s0_m + stop)
        accel, vmax, a_max = road.accel_mps2, road.allowed_speed_mps, road.max_accel_mps2
        if accel is not None and vmax is not None and a_max and accel >= ACCELERATING_MPS2 and vmax > v:
            t_cap = (vmax - v) / a_max
            s = np.where(t < t_cap, v * t + 0.5 * a_max * t * t,
                         v * t_cap + 0.5 * a_max * t_cap ** 2 + vmax * (t - t_cap))
        if road.signals_ahead:
            distance, state = road.signals_ahead[0].distance_m, road.signals_ahead[0].state
            decel = float(road.max_decel_mps2 or 4.5)
            if state[:1] in _STOP_STATES and distance >= v * v / (2.0 * decel):
                s = np.minimum(s, max(distance - STOP_LINE_GAP_M, 0.0))
        return s


@dataclass(frozen=True)
class RouteAwareParams(LaneParams):
    """The route-aware predictor's parameters: the uncertainty growth, heading spread and the speed model."""

    speed_model: str = param("driver", choices=SPEED_MODELS,
                             help="driver (lane limits, red lights, speed history), signals (stop at red lights, "
                                  "keep accelerating) or constant speed")
    signal_timing: bool = param(False, help="driver model: also use the lights' announced switching times (SPaT-like)")
    start_hedge_slots: int = param(0, ge=0, le=MAX_START_HEDGE_SLOTS, unit="slots", help=START_HEDGE_HELP)


@dataclass(frozen=True)
class SumoPredictionContext(PredictionContext):
    """A prediction context on a SUMO road network: the network and the target's route."""

    net: sumolib.net.Net | None = None
    route: tuple[str, ...] = ()


def make_route_aware(params: Section, context: PredictionContext) -> RouteAwarePredictor:
    """The route-aware predictor of ``params`` on the context's network and route."""
    if not (isinstance(context, SumoPredictionContext) and context.net is not None):
        raise ConfigError("predictor 'route-aware' needs a SUMO road network and the target's route")
    assert isinstance(params, RouteAwareParams)
    return RouteAwarePredictor(context.net, context.route, context.limits.slot_s, params.base_m,
                               params.growth_m_per_slot, params.heading_uncertainty_rad, params.speed_model,
                               heading_spread=params.heading_spread, signal_timing=params.signal_timing,
                               zone_shape=context.shape, start_hedge_slots=params.start_hedge_slots)


PREDICTORS.register("route-aware", RouteAwareParams, make_route_aware, needs=frozenset({ROAD_MAP}),
                    summary="along the target's known route on the lane geometry, with a speed model")
