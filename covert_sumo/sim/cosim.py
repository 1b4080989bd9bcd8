"""SUMO co-simulation: one target vehicle driven by SUMO, one UAV flown by the covert planner.

:func:`run_mission` flies a :class:`~covert_sumo.model.Mission` with a ``[sim]`` section: it
builds (or finds in the cache) the network, resolves the route, starts SUMO through
:class:`~covert_sumo.sim.session.SumoSession` (libsumo by default; with ``gui=True`` the
``traci`` module and the wheel's ``sumo-gui`` binary — the same code path, the connection module is passed in),
adds the dedicated vehicle type ``covert_target`` and the target vehicle on its route, and
then, once per slot (SUMO step length = slot length δ):

1. ``simulationStep()``;
2. reads the target pose: ``getPosition`` (SUMO reports the *front bumper*; so do
   ``getLanePosition`` and the prediction), ``getAngle`` converted by
   :func:`covert_sumo.geometry.sumo_angle_to_heading`, ``getSpeed``, ``getRoadID``,
   ``getLaneID``, ``getLanePosition``, ``getRouteIndex``, z of ``getPosition3D`` and, on
   geo-referenced networks, lon/lat from ``simulation.convertGeo``;
3. builds a :class:`~covert_sumo.prediction.TargetObservation` with a typed
   :class:`~covert_sumo.prediction.RoadObservation`: the lane data, the traffic lights ahead on
   the route (``getNextTLS``: distance and state), the measured speeds and lanes of the last 30
   slots, the vehicle type's length, acceleration and deceleration (and, with
   ``prediction.signal_timing``, the lights' switching times from their programs) -- what
   :mod:`covert_sumo.sim.predictor` documents as the tracker's knowledge --
   and calls :meth:`covert_sumo.sim.tracking.SumoTracker.step` (the core tracker plus the
   ``deviation`` and ``signal-change`` replan triggers), which predicts, replans when needed
   and flies one slot.

Slot k runs from the k-th observation of the target (SUMO time t_k = t_0 + k·δ; t_0 is the
first step after insertion, 1 s with δ = 1 s) to the next. The mission ends when the target
is no longer in ``vehicle.getIDList()`` (``end_reason`` "arrived", or "removed" if SUMO took it
out without arrival), when it starts a teleport ("teleported"), after ``max_slots`` slots
("max-slots"), or when SUMO or its TraCI connection fails ("sumo-died", e.g. sumo-gui closed); with
several targets, when the first of them leaves (another than target 0: "target-left", and
``end_detail`` names it).
The slots before the end are kept; ``summary["interrupted"]`` marks the runs cut short
(teleported, removed, sumo-died) and ``summary["end_detail"]`` says why in words. A target
that never enters its route, or a SUMO that fails before two observations, is an error
(:class:`RouteError`, :class:`SimulationError`): there is nothing to keep. The UAV decision
taken at the last observation has no target pose to be judged against and is dropped, so a
mission has K+1 target/UAV poses and K slots. ``target_faster_than_vmax`` flags the
observations where the measured target speed exceeds Vmax (the UAV cannot keep up there);
with ``slots_to_finish`` a nominal speed above Vmax is refused up front (:class:`ConfigError`).

UAV start (the paper's relative start, §IV: p[0] = (60, 0), θ[0] = π relative to a target
at the origin heading +x): 60 m ahead of the target along its heading, flying towards it:
p0 = q0 + 60·(cos φ0, sin φ0), θ0 = φ0 + π. It starts outside the zone behind the target;
the planner's approach phase is flagged in the metrics.

UAV altitude (:mod:`covert_sumo.terrain`): with ``altitude_mode = "above-target"`` (default)
z_uav = target z (``getPosition3D``) + h, h = ``limits.altitude_m``; with ``"sea-level"`` a
constant ``altitude_asl_m``, by default h above the route's start (the z of its first lane's
first shape point). A sea-level altitude at or below the route's highest lane point is refused
up front (:class:`ConfigError`). The planner is horizontal whatever the mode; the 3-D view of
the UAV from the target (slant distance, elevation angle, |Δα3|, |Δd3|, κ3, with the target's
pitch from ``vehicle.getSlope``) is reported beside the paper's horizontal metrics.

Traffic lights, right of way and car following are SUMO's own behaviour: the target stops at
red lights, and the UAV, which cannot hover in this model (ν > 0), loiters in the zone.

Predictors come from the registry :data:`covert_sumo.prediction.PREDICTORS`: ``route-aware``
(:class:`covert_sumo.sim.predictor.RouteAwarePredictor`), ``constant-velocity``, and any
predictor that needs the true track (``oracle``): SUMO is run once first, without the UAV, to record the
true track (same seed and inputs, so SUMO is deterministic; the UAV does not influence SUMO),
then the mission is flown with :class:`~covert_sumo.prediction.OraclePredictor` on that
track; the largest deviation between the two runs' tracks is reported.

``slots_to_finish=N`` makes the target a nominal-speed car: vType ``maxSpeed`` = route driving
distance / (N·δ), ``speedFactor`` raised where lane limits are lower, no speed deviation, no
driver imperfection (σ = 0). Start-up acceleration, junctions and red lights still make the
mission a few slots longer than N. Without it the target is SUMO's default passenger car.
"""

from __future__ import annotations

import functools
import gzip
import math
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
import sumolib

from covert_sumo.errors import ConfigError, RouteError, SimulationError
from covert_sumo.mission import CovertTracker, SlotDecision, finish_mission, true_branch_weights
from covert_sumo.model import DEFAULT_ROUTE, Mission, Simulation
from covert_sumo.planners import UavState, make_planner
from covert_sumo.prediction import PREDICTORS, TRUE_TRACK, OraclePredictor, Predictor, TargetObservation
from covert_sumo.sim.lanes import RoutePath, main_route_path
from covert_sumo.sim.network import NETWORKS_DIR, load_network, resolve_network
from covert_sumo.sim.predictor import RouteAwarePredictor, SumoPredictionContext
from covert_sumo.sim.record import MissionRecord, RunFacts
from covert_sumo.sim.road_network import RoadNetworkPredictor
from covert_sumo.sim.routes import AUTO_ROUTE_MAX_SPEED_MPS, KNOWN_ROUTE_OSM, KNOWN_ROUTES, auto_route, parse_route
from covert_sumo.sim.session import END_DETAILS, SlotTracker, SumoSession, default_connection
from covert_sumo.sim.split import split_routes
from covert_sumo.sim.tracking import SumoTracker
from covert_sumo.team.tracker import TeamTracker, finish_team, member_flight, team_starts
from covert_sumo.terrain import uav_altitudes, view_metrics, view_summary
from covert_sumo.vehicles import vehicle

STOPPED_SPEED_MPS = 0.1


def route_label(sim: Simulation) -> str:
    """Short name of the route for file names: the known name, 'auto', or 'custom'."""
    spec = sim.route
    if isinstance(spec, str) and (spec == "auto" or spec in KNOWN_ROUTES):
        return spec
    return "custom"


def network_source(sim: Simulation) -> tuple[str | None, str | None]:
    """(osm, net) with the default filled in: a known route's shipped extract, else Helsinki."""
    if sim.osm is None and sim.net is None:
        spec = sim.route
        name = KNOWN_ROUTE_OSM.get(spec, KNOWN_ROUTE_OSM[DEFAULT_ROUTE]) if isinstance(spec, str) \
            else KNOWN_ROUTE_OSM[DEFAULT_ROUTE]
        return str(NETWORKS_DIR / name), None
    return sim.osm, sim.net


def sim_of(mission: Mission) -> Simulation:
    """The ``[sim]`` section of a SUMO mission; ConfigError for a synthetic one."""
    if mission.sim is None:
        raise ConfigError("this mission has no [sim] section (map, route); accepted is a SUMO mission, e.g. "
                          "covert_sumo.model.sumo()")
    return mission.sim


@functools.lru_cache(maxsize=8)
def _load_network_cached(path: str, mtime_ns: int, size: int) -> sumolib.net.Net:
    return load_network(path)


def cached_network(net_path: str | os.PathLike[str]) -> sumolib.net.Net:
    """:func:`load_network`, cached per file (path, mtime, size) within the process."""
    path = os.fspath(net_path)
    try:
        st = os.stat(path)
    except OSError:
        return load_network(path)  # raises the InputFileError
    return _load_network_cached(path, st.st_mtime_ns, st.st_size)


def network_is_from_osm(net_path: str | os.PathLike[str]) -> bool:
    """True if netconvert built the network from OpenStreetMap (its header records ``osm-files``)."""
    try:
        with open(net_path, "rb") as stream:
            head = stream.read(8192)
    except OSError:
        return False
    if head[:2] == b"\x1f\x8b":
        with gzip.open(net_path, "rb") as stream:
            head = stream.read(8192)
    return b"<osm-files" in head


def resolve_route(net: sumolib.net.Net, spec: str | Sequence[str], seed: int,
                  v_max_mps: float = AUTO_ROUTE_MAX_SPEED_MPS) -> list[str]:
    """Edge IDs of a route spec: 'auto' (seeded; no lane faster than ``v_max_mps``), a known name, 'E1,E2' or a list."""
    if isinstance(spec, str) and spec == "auto":
        return auto_route(net, seed, max_speed_mps=v_max_mps)
    if isinstance(spec, str) and spec in KNOWN_ROUTES:
        return parse_route(net, list(KNOWN_ROUTES[spec]))
    return parse_route(net, spec)


def route_elevation_m(net: sumolib.net.Net, route: Sequence[str]) -> tuple[float, float]:
    """(z at the route's start, highest z on the route) [m] from the lane shapes (0, 0 on flat networks)."""
    lanes = [lane for edge_id in route for lane in net.getEdge(edge_id).getLanes()]
    start = float(lanes[0].getShape3D()[0][2])
    return start, max(float(point[2]) for lane in lanes for point in lane.getShape3D())


def sea_level_altitude_m(mission: Mission, net: sumolib.net.Net, route: Sequence[str]) -> float | None:
    """The constant UAV altitude [m] of ``sea-level`` mode (None in ``above-target`` mode).

    :class:`ConfigError` if it is not above the route's highest point: the UAV would meet the road.
    """
    if mission.altitude.mode != "sea-level":
        return None
    start, highest = route_elevation_m(net, route)
    asl, h = mission.altitude.asl_m, mission.uav.altitude_m
    altitude = asl if asl is not None else start + h
    if altitude <= highest:
        source = "altitude_asl_m" if asl is not None else \
            f"the default altitude (route start {start:.1f} m + uav.altitude_m {h:g} m)"
        raise ConfigError(f"{source} = {altitude:.1f} m: not above the route's highest point, {highest:.1f} m; "
                          f"accepted is a sea-level altitude above it, e.g. altitude_asl_m = "
                          f"{highest + h:.0f}")
    return altitude



@dataclass(frozen=True)
class Prepared:
    """A SUMO mission's world, resolved before SUMO starts: map, network, route and its lane path."""

    osm: str | None  # the OSM extract the network was built from (None for a given .net.xml)
    net_path: str
    net: sumolib.net.Net
    route: list[str]  # edge IDs
    route_path: RoutePath  # the route's lanes from the best start lane, with driving distances
    sea_level_m: float | None  # the UAV's constant altitude in sea-level mode [m]
    other_routes: tuple[list[str], ...] = ()  # targets 1..M-1 (covert_sumo.sim.split)


def prepare(mission: Mission) -> Prepared:
    """Build or load the network and resolve the route of a SUMO mission (every check before SUMO starts)."""
    sim = sim_of(mission)
    osm, net_file = network_source(sim)
    net_path = os.fspath(resolve_network(osm, net_file, cache_dir=sim.cache_dir, heightmap=sim.heightmap))
    net = cached_network(net_path)
    route = resolve_route(net, sim.route or "auto", mission.seed, mission.fastest_v_max())
    sea_level = sea_level_altitude_m(mission, net, route)
    team = mission.team
    given = team.routes[:team.targets - 1]  # the routes past target M-1 are not driven
    others = [_target_route(net, spec, n) for n, spec in enumerate(given, start=1)] if given else \
        split_routes(net, route, team.targets, mission.seed, mission.fastest_v_max())[1:]
    return Prepared(osm, net_path, net, route, main_route_path(net, route), sea_level, tuple(others))


def _target_route(net: sumolib.net.Net, spec: str, n: int) -> list[str]:
    """Target n's route from ``team.routes`` (a known route name or edge IDs); RouteError naming the entry."""
    try:
        return parse_route(net, list(KNOWN_ROUTES[spec]) if spec in KNOWN_ROUTES else spec)
    except RouteError as exc:
        raise RouteError(f"team.routes #{n} (target {n}): {exc}") from None


def branch_summary(decisions: Sequence[SlotDecision], true_weights: Sequence[float | None],
                   predictor: Predictor) -> dict[str, float | int | None]:
    """Branch statistics of a run: branches per slot's prediction, the weight given to what the target did.

    ``true_branch_weight_mean`` and ``true_branch_missed_slots`` (slots whose prediction gave the
    branch the target took weight 0) are None without a prediction over named roads;
    ``predictor_resets`` counts a road-network predictor's fresh enumerations (None for others).
    """
    counts = np.array([d.prediction.branch_count for d in decisions], dtype=float)
    known = np.array([w for w in true_weights if w is not None], dtype=float)
    return {
        "prediction_branches_mean": float(counts.mean()) if len(counts) else math.nan,
        "prediction_branches_max": int(counts.max()) if len(counts) else 0,
        "true_branch_weight_mean": float(known.mean()) if len(known) else None,
        "true_branch_missed_slots": int(np.sum(known == 0.0)) if len(known) else None,
        "predictor_resets": predictor.resets if isinstance(predictor, RoadNetworkPredictor) else None,
    }


def split_slots(observed: Sequence[Sequence[TargetObservation]], routes: Sequence[Sequence[str]]
                ) -> list[int | None]:
    """Per target, the first slot it drives past the route it shares with the others (None: one target).

    Target j >= 1 parts at the end of its common prefix with route 0 (its first observation on a later
    edge of its route: ``route_index``); target 0 at the first parting of any other.
    """
    if len(routes) < 2:
        return [None] * len(routes)
    out: list[int | None] = [None]
    for seen, route in zip(observed[1:], routes[1:], strict=True):
        shared = next((i for i, (a, b) in enumerate(zip(routes[0], route, strict=False)) if a != b),
                      min(len(routes[0]), len(route)))
        out.append(next((o.slot for o in seen if o.road is not None and (o.road.route_index or 0) >= shared), None))
    parted = [s for s in out[1:] if s is not None]
    out[0] = min(parted) if parted else None
    return out


def _session(conn: ModuleType, mission: Mission, world: Prepared, gui: bool) -> SumoSession:
    signal_timing = bool(getattr(mission.prediction.params, "signal_timing", False))
    return SumoSession(conn, mission, world.net, world.net_path, world.route, world.route_path, gui, signal_timing,
                       world.other_routes)


def record_target(mission: Mission, connection: ModuleType | None = None
                  ) -> tuple[np.ndarray, list[TargetObservation], dict[str, list[Any]]]:
    """Drive the target alone (no UAV, no GUI): its track (K+1, 3), the observations and the per-step columns."""
    world = prepare(mission)
    conn = connection if connection is not None else default_connection(False)
    drive = _session(conn, mission, world, gui=False).run(None)
    return np.array(drive.poses), drive.observations, drive.columns


def run_mission(mission: Mission, connection: ModuleType | None = None,
                on_slot: Callable[[TargetObservation, SlotDecision], None] | None = None) -> MissionRecord:
    """Co-simulate one mission; returns its record (the core result, per-step SUMO columns, the run's facts).

    Columns: time_s, target_z, target_pitch, target_lon, target_lat, target_speed, target_edge,
    target_lane, target_lane_pos, target_route_index, target_faster_than_vmax, uav_z, uav_lon, uav_lat
    (NaN lon/lat on networks without geo projection), d_3d, elevation and, per slot (None in the
    last row), abs_dalpha_3d, abs_dd_3d, disguise_3d, climb_rate_mps (:mod:`covert_sumo.terrain`).
    ``record.facts`` (:class:`~covert_sumo.sim.record.RunFacts`): end_reason, sim_seconds, wall_s,
    real_time_factor, network, from_osm, route, route_length_m, ...
    ``on_slot(observation, decision)`` is told of every slot flown (e.g. for a progress line).
    """
    wall0 = time.perf_counter()
    sim = sim_of(mission)
    uav, slot_s = mission.uav, mission.uav.slot_s
    world = prepare(mission)  # refused before SUMO starts
    conn = connection if connection is not None else default_connection(sim.gui)
    entry = PREDICTORS.get(mission.prediction.name)
    recorded = None
    if TRUE_TRACK in entry.needs:  # SUMO is deterministic for a seed: record the true track first
        recorded = _session(conn, mission, world, gui=False).run(None)
    tracks = [recorded.poses, *([(o.x, o.y, o.heading) for o in seen] for seen in recorded.others)] if recorded \
        else []
    predictors: list[Predictor] = [
        entry.factory(mission.prediction.options,
                      SumoPredictionContext(uav, mission.zone, np.array(tracks[j]) if tracks else None, net=world.net,
                                            route=tuple(edges)))
        for j, edges in enumerate([world.route, *world.other_routes])]
    predictor = predictors[0]
    replanning, team = mission.replanning, mission.team

    def make_tracker(start: UavState, i: int = 0) -> CovertTracker:  # UAV i: its own limits and seed (mission.seed + i)
        limits = mission.uav_limits(i)
        planner = make_planner(mission.planner.name, limits, mission.disguise, mission.planner.options,
                               mission.seed + i)
        return SumoTracker(planner, predictor, mission.zone, start, replanning.mode, flight=member_flight(mission, i),
                           deviation_share=replanning.deviation_share, signal_trigger=replanning.on_signal_change,
                           route_known=isinstance(predictor, (RouteAwarePredictor, OraclePredictor)),
                           on_slot=on_slot if i == 0 else None)

    def make_team(start: UavState) -> SlotTracker:
        members = [make_tracker(s, i) for i, s in enumerate(team_starts(start, team.start_offsets_m()))]
        return TeamTracker(members, team, mission.team_limits(), mission.wind.velocity_mps,
                           predictors if team.targets > 1 else ())

    alone = team.uavs == 1 and team.targets == 1
    drive = _session(conn, mission, world, gui=sim.gui).run(make_tracker if alone else make_team)
    if (len(drive.poses) < 2 or drive.tracker is None or drive.start is None) and drive.end_reason == "sumo-died":
        raise SimulationError(f"{drive.end_detail} before the mission had two observations of the target; "
                              "nothing to keep (expected SUMO to keep running)")
    route = world.route
    if len(drive.poses) < 2 or drive.tracker is None or drive.start is None:
        raise RouteError(f"route {route[0]!r} ... {route[-1]!r}: the target was observed for {len(drive.poses)} "
                         "slot(s) only; expected a route that takes at least two slots to drive")
    target_pose = np.array(drive.poses)
    result = finish_mission(target_pose, drive.start, drive.decisions, uav, mission.disguise, mission.zone,
                            drive.tracker.recovery_replans, wind_mps=mission.wind.velocity_mps)
    wall_s = time.perf_counter() - wall0
    columns = dict(drive.columns)
    target_z = np.array(columns["target_z"])
    sea_level = world.sea_level_m
    uav_z = uav_altitudes(target_z, mission.altitude.mode, uav.altitude_m,
                          sea_level if sea_level is not None else math.nan)
    view = view_metrics(np.column_stack([result.uav_pose[:, :2], uav_z]),
                        np.column_stack([target_pose[:, :2], target_z]), target_pose[:, 2],
                        np.array(columns["target_pitch"]), mission.disguise.eta, slot_s)
    columns["uav_z"] = uav_z.tolist()
    columns.update(d_3d=view.slant_m.tolist(), elevation=view.elevation_rad.tolist())
    for name in ("abs_dalpha_3d", "abs_dd_3d", "disguise_3d", "climb_rate_mps"):  # per slot: none after the last pose
        columns[name] = [*getattr(view, name).tolist(), None]
    columns["uav_lon"] = [ll[0] for ll in drive.uav_lonlat]
    columns["uav_lat"] = [ll[1] for ll in drive.uav_lonlat]
    k_slots = len(drive.decisions)
    true_weights = true_branch_weights(drive.decisions, columns["target_edge"])
    if isinstance(drive.tracker, TeamTracker) and team.targets > 1:  # UAV 0's prediction is of target 0's roads
        true_weights = [w if role.target == 0 else None for w, role in zip(true_weights, drive.tracker.roles[0],
                                                                            strict=False)]
    columns["prediction_true_branch_weight"] = [*true_weights, None]
    deviation = None
    if recorded is not None:
        n = min(len(recorded.poses), len(drive.poses))
        deviation = float(np.max(np.hypot(*(np.array(recorded.poses)[:n, :2] - target_pose[:n, :2]).T)))
        if len(recorded.poses) != len(drive.poses):
            deviation = math.inf
    speeds = np.array(columns["target_speed"])
    approach = result.summary["approach_slots"]
    assert isinstance(approach, int)
    params = mission.prediction.params
    speed_model = getattr(params, "speed_model", None)
    columns["target_faster_than_vmax"] = [bool(v > uav.v_max) for v in speeds]
    facts = RunFacts(
        end_reason=drive.end_reason,
        end_detail=drive.end_detail or END_DETAILS.get(drive.end_reason, ""),
        interrupted=drive.end_reason in ("teleported", "removed", "sumo-died"),
        target_faster_than_vmax_slots=int(np.sum(speeds[:-1] > uav.v_max)),
        sim_seconds=k_slots * slot_s,
        wall_s=wall_s,
        real_time_factor=(k_slots * slot_s) / wall_s if wall_s > 0 else math.inf,
        network=world.net_path,
        from_osm=world.osm is not None or network_is_from_osm(world.net_path),
        route_label=route_label(sim),
        route=tuple(route),
        route_length_m=world.route_path.length_m,
        planner=mission.planner.name,
        predictor=mission.prediction.name,
        prediction_speed_model=speed_model,
        prediction_signal_timing=speed_model == "driver" and bool(getattr(params, "signal_timing", False)),
        replan_mode=replanning.mode,
        seed=mission.seed,
        lam=mission.disguise.lam,
        target_nominal_speed_mps=drive.nominal_speed_mps,
        target_stopped_slots=int(np.sum(speeds[:-1] < STOPPED_SPEED_MPS)),
        background_vehicles=drive.background,
        predictor_fallbacks=sum(p.fallbacks for p in predictors if isinstance(p, (RouteAwarePredictor,
                                                                                   RoadNetworkPredictor))),
        oracle_max_track_deviation_m=deviation,
        first_time_s=float(columns["time_s"][0]),
        altitude_mode=mission.altitude.mode,
        altitude_m=uav.altitude_m if mission.altitude.mode == "above-target" else None,
        altitude_asl_m=sea_level,
        view=view_summary(view, approach, slot_s, vehicle(uav.model).weight_n),
        branches=branch_summary(drive.decisions, true_weights, predictor),
        other_routes=tuple(tuple(r) for r in world.other_routes),
    )
    target_poses = [target_pose, *(np.array([(o.x, o.y, o.heading) for o in seen]) for seen in drive.others)]
    team_flight = finish_team(target_poses, drive.tracker, mission.disguise, mission.zone,
                              mission.wind.velocity_mps, split_slots([drive.observations, *drive.others],
                                                                     [world.route, *world.other_routes]),
                              [p.resets if isinstance(p, RoadNetworkPredictor) else None for p in predictors])\
        if isinstance(drive.tracker, TeamTracker) else None
    return MissionRecord(mission, result, columns, facts,
                         tuple(tuple(seen) for seen in [drive.observations, *drive.others]), team_flight)

