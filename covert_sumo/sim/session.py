"""One SUMO run: the TraCI session that drives the target, observes it and shows the UAV in sumo-gui.

:class:`SumoSession` starts SUMO (libsumo, or ``traci`` with the wheel's ``sumo-gui``: the
connection module is passed in), adds the target vehicle (vehicle type ``covert_target``) on
its route and background traffic, and then steps SUMO once per slot, observes the target
(:meth:`SumoSession.observe`: its pose and the typed
:class:`~covert_sumo.prediction.RoadObservation` a tracker can know, see
:mod:`covert_sumo.sim.predictor`) and, when given a tracker factory, flies the UAV one slot per
observation. The mission loop around it (what is predicted and planned, the results) is
:mod:`covert_sumo.sim.cosim`.

In sumo-gui (``[sim] gui``) the view follows the target at a zoom that shows its zone
(:data:`VIEW_HALF_WIDTH_R2` times R2 on each side), the UAV is an arrow of its own colour
pointing where it flies (and a POI), the zone it is measured against is drawn in green, the
planned path from the UAV on and the predicted zones of the plan in force in lighter shades.
A team's UAV i and target j (vehicle and ring) each have the colour of every other output
(:func:`~covert_sumo.results.colours.uav_colour`, ``target_colour``); the zone, path and predicted
zones are UAV 0's against target 0.
Each step waits ``gui_delay_ms`` so the mission can be watched, and at the end the window stays
open (the run carries on without waiting for it) unless ``gui_quit``. The colours are those of
every other output (:mod:`covert_sumo.export.style`, matplotlib's ``tab:red``, ``tab:blue`` and
``tab:green``).
"""

from __future__ import annotations

import contextlib
import io
import math
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Protocol

import sumolib

from covert_sumo.errors import ConfigError, RouteError, SimulationError
from covert_sumo.geometry import sumo_angle_to_heading, wrap_angle
from covert_sumo.mission import SlotDecision
from covert_sumo.model import Mission
from covert_sumo.outline import zone_outline
from covert_sumo.planners import UavState
from covert_sumo.prediction import RoadObservation, SignalAhead, TargetObservation
from covert_sumo.results.colours import TARGET_COLOUR, UAV_COLOUR, ZONE_COLOUR, target_colour, uav_colour
from covert_sumo.sim.lanes import RoutePath
from covert_sumo.sim.network import SUMO_HOME
from covert_sumo.zones import Zone, feasible_zone

TARGET_ID = "target"
TARGET_TYPE = "covert_target"
TARGET_ROUTE_ID = "covert_target_route"
UAV_POI_ID = "uav"
ZONE_POLYGON_ID = "uav_zone"
UAV_ICON_ID = "uav_icon"
TARGET_MARKER_ID = "target_marker"
PLAN_POLYGON_ID = "uav_plan"
PREDICTED_ZONE_PREFIX = "uav_zone_predicted_"  # + index along the plan in force
GUI_VIEW = "View #0"
GUI_WINDOW_SIZE_PX = "1200,900"  # sumo-gui's window (its default under a new user is a small one)


def rgba(colour: str, alpha: int = 255) -> tuple[int, int, int, int]:
    """sumo-gui's (r, g, b, a) of a ``#rrggbb`` colour (:mod:`covert_sumo.results.colours`)."""
    return int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16), alpha


TARGET_RGBA = rgba(TARGET_COLOUR)  # tab:red
ZONE_RGBA = rgba(ZONE_COLOUR)  # tab:green
PLAN_RGBA = rgba(UAV_COLOUR, 140)  # the UAV's colour, lighter: where it will fly
PREDICTED_ZONE_RGBA = rgba(ZONE_COLOUR, 110)  # the zone's colour, lighter: where the target is predicted to take it
VIEW_HALF_WIDTH_R2 = 2.0  # the view shows the target +- this many R2 [m] on each side
UAV_ICON_R2 = 0.15  # the UAV arrow's length [m] per m of R2 (12 m for the paper's R2 = 80 m)
TARGET_MARKER_R2 = 0.1  # radius [m] per m of R2 of the red ring around the target (a car is small at this zoom)
ZONE_LINE_WIDTH_M = 2.0
PATH_LINE_WIDTH_M = 1.0
START_OFFSET_M = 60.0  # the paper's relative start: p0 = q0 + 60 m along the target's heading, flying towards it
MAX_INSERTION_WAIT_SLOTS = 600
SIGNAL_TIMING_S = 30.0  # how far ahead the lights' switching times are read (prediction.signal_timing)
HISTORY_SLOTS = 30  # measured speeds and lanes of the target kept for the "driver" speed model
SUMO_BINARY = Path(SUMO_HOME) / "bin" / "sumo"
SUMO_GUI_BINARY = Path(SUMO_HOME) / "bin" / "sumo-gui"


def uav_start(q0: tuple[float, float, float]) -> UavState:
    """The paper's relative start: 60 m ahead of the target, heading towards it."""
    x, y, phi = q0
    return UavState(x + START_OFFSET_M * math.cos(phi), y + START_OFFSET_M * math.sin(phi),
                    float(wrap_angle(phi + math.pi)))


class SlotTracker(Protocol):
    """What flies the UAV(s) one slot per observation: a :class:`~covert_sumo.mission.CovertTracker` or a team's.

    A :class:`~covert_sumo.team.tracker.TeamTracker` returns its UAV 0's decision (the one drawn and recorded here);
    with several targets it is given one observation per target (a list), else the one target's.
    """

    @property
    def recovery_replans(self) -> int:  # noqa: D102 (the tracker's)
        ...

    @property
    def uav_states(self) -> list[UavState]:  # noqa: D102 (every UAV's state now, UAV 0 first)
        ...

    def step(self, observation: Any) -> SlotDecision:  # noqa: D102 (a TargetObservation, or a list of them)
        ...


@dataclass
class Drive:
    """What one SUMO run recorded (poses K+1 rows; decisions K)."""

    poses: list[tuple[float, float, float]] = field(default_factory=list)
    observations: list[TargetObservation] = field(default_factory=list)
    columns: dict[str, list[Any]] = field(default_factory=dict)
    decisions: list[SlotDecision] = field(default_factory=list)
    uav_lonlat: list[tuple[float, float]] = field(default_factory=list)
    others: list[list[TargetObservation]] = field(default_factory=list)  # targets 1..M-1: observations per target
    end_reason: str = ""
    start: UavState | None = None
    tracker: SlotTracker | None = None
    nominal_speed_mps: float | None = None
    background: int = 0
    end_detail: str = ""


TARGET_COLUMNS = ("time_s", "target_z", "target_pitch", "target_lon", "target_lat", "target_speed", "target_edge",
                   "target_lane", "target_lane_pos", "target_route_index")


class SumoSession:
    """One SUMO run over the target's route, optionally flying the UAV.

    ``route_path``: the route's lane polyline (its length sets a ``slots_to_finish`` target's
    speed); ``signal_timing``: also observe the lights' switching times; ``other_routes``: the
    routes of targets 1..M-1 (vehicles ``target_1``, ...; :mod:`covert_sumo.sim.split`), which
    depart with the first target. The first observation is the first step in which every target
    is on the road; the run ends when the first of them leaves it.
    """

    def __init__(self, conn: ModuleType, mission: Mission, net: sumolib.net.Net, net_path: str,
                 route: list[str], route_path: RoutePath, gui: bool, signal_timing: bool = False,
                 other_routes: Sequence[list[str]] = ()) -> None:
        assert mission.sim is not None
        self.conn, self.mission, self.sim, self.net, self.net_path = conn, mission, mission.sim, net, net_path
        self.route, self.route_path, self.gui, self.signal_timing = route, route_path, gui, signal_timing
        self.routes = [route, *other_routes]
        self.target_ids = [target_id(j) for j in range(len(self.routes))]
        self.geo = net.hasGeoProj()
        self.error = getattr(conn, "TraCIException", RuntimeError)
        self.max_accel: float | None = None
        self.max_decel: float | None = None
        self.length: float | None = None
        self._speeds: dict[str, list[float]] = {c: [] for c in self.target_ids}  # per target vehicle
        self._lanes: dict[str, list[str]] = {c: [] for c in self.target_ids}
        self._logics: dict[str, Any] = {}
        self._predicted_zones = 0  # predicted-zone polygons drawn in sumo-gui

    def command(self) -> list[str]:
        """The SUMO command line of this run."""
        binary = SUMO_GUI_BINARY if self.gui else SUMO_BINARY
        cmd = [str(binary), "--net-file", self.net_path, "--step-length", repr(float(self.mission.uav.slot_s)),
               "--no-step-log", "--seed", str(self.mission.seed), "--no-warnings", "--begin", "0"]
        if self.gui and binary.name.startswith("sumo-gui"):
            cmd += ["--start", "--delay", f"{self.sim.gui_delay_ms:g}", "--window-size", GUI_WINDOW_SIZE_PX]
            if self.sim.gui_quit:
                cmd.append("--quit-on-end")
        return cmd

    def lonlat(self, x: float, y: float) -> tuple[float, float]:
        """lon, lat [deg] of network x, y [m] (NaN on networks without a geo projection)."""
        if not self.geo:
            return math.nan, math.nan
        lon, lat = self.conn.simulation.convertGeo(x, y)
        return float(lon), float(lat)

    def _setup(self, drive: Drive) -> None:
        conn, sim, uav = self.conn, self.sim, self.mission.uav
        conn.vehicletype.copy("DEFAULT_VEHTYPE", TARGET_TYPE)
        conn.vehicletype.setColor(TARGET_TYPE, TARGET_RGBA)
        if sim.slots_to_finish is not None:
            length = conn.vehicletype.getLength(TARGET_TYPE)
            distance = max(self.route_path.length_m - length, 1.0)
            speed = distance / (sim.slots_to_finish * uav.slot_s)
            v_max = self.mission.fastest_v_max()
            if speed > v_max:  # a target faster than any UAV can follow: refused before the first slot
                enough = math.ceil(distance / (v_max * uav.slot_s))
                raise ConfigError(f"slots_to_finish = {sim.slots_to_finish}: the target would drive the "
                                  f"{distance:.0f} m route at {speed:.1f} m/s, faster than "
                                  f"{self.mission.fastest_v_max_name()} = {v_max:g} m/s, so the UAV could not follow "
                                  f"it; accepted is slots_to_finish >= {enough} (or a larger v_max)")
            lane_speeds = [self.net.getLane(lid).getSpeed() for lid, _, _ in self.route_path.pieces
                           if not lid.startswith(":")]
            factor = max(1.0, speed / min(lane_speeds)) if lane_speeds else 1.0
            conn.vehicletype.setMaxSpeed(TARGET_TYPE, speed)
            conn.vehicletype.setSpeedFactor(TARGET_TYPE, factor)
            conn.vehicletype.setSpeedDeviation(TARGET_TYPE, 0.0)
            conn.vehicletype.setImperfection(TARGET_TYPE, 0.0)
            drive.nominal_speed_mps = speed
        for j, (vid, edges) in enumerate(zip(self.target_ids, self.routes, strict=True)):
            route_id = TARGET_ROUTE_ID if j == 0 else f"{TARGET_ROUTE_ID}_{j}"
            conn.route.add(route_id, edges)
            conn.vehicle.add(vid, route_id, typeID=TARGET_TYPE, depart="now", departLane="best", departSpeed="0")
            if j:
                conn.vehicle.setColor(vid, rgba(target_colour(j)))
        drive.background = self._add_background()
        self.max_accel = float(conn.vehicletype.getAccel(TARGET_TYPE))
        self.max_decel = float(conn.vehicletype.getDecel(TARGET_TYPE))
        self.length = float(conn.vehicletype.getLength(TARGET_TYPE))

    def _add_background(self) -> int:
        """``background_traffic`` cars on seeded random shortest-path routes, departing over the first minute."""
        n = self.sim.background_traffic
        if n == 0:
            return 0
        rng = random.Random(self.mission.seed)
        edges = sorted((e for e in self.net.getEdges(withInternal=False) if e.allows("passenger")),
                       key=lambda e: e.getID())
        added = 0
        for i in range(n):
            for _ in range(100):
                origin, destination = rng.sample(edges, 2) if len(edges) > 1 else (edges[0], edges[0])
                path, _ = self.net.getShortestPath(origin, destination, vClass="passenger")
                if path:
                    break
            else:
                continue
            route_id = f"background_route_{i}"
            self.conn.route.add(route_id, [e.getID() for e in path])
            depart = f"{rng.uniform(0.0, 60.0):.1f}"
            self.conn.vehicle.add(f"background_{i}", route_id, depart=depart, departLane="best",
                                  departPos="random", departSpeed="max")
            added += 1
        return added

    def observe(self, k: int, c: str = TARGET_ID) -> TargetObservation:
        """Target vehicle ``c`` at observation ``k``: pose, speed and what a tracker knows of it on the road."""
        v = self.conn.vehicle
        x, y = v.getPosition(c)
        heading = float(sumo_angle_to_heading(v.getAngle(c)))
        speed = float(v.getSpeed(c))
        lane = str(v.getLaneID(c))
        speeds, lanes = self._speeds[c], self._lanes[c]
        speeds.append(speed)
        lanes.append(lane)
        del speeds[:-HISTORY_SLOTS], lanes[:-HISTORY_SLOTS]
        signals = tuple(
            SignalAhead(float(d), str(state), self._signal_changes(tls, link) if self.signal_timing else None)
            for tls, link, d, state in v.getNextTLS(c))
        road = RoadObservation(
            edge_id=str(v.getRoadID(c)), lane_id=lane, lane_pos_m=float(v.getLanePosition(c)),
            route_index=int(v.getRouteIndex(c)), z_m=float(v.getPosition3D(c)[2]),
            pitch_rad=math.radians(float(v.getSlope(c))), signals_ahead=signals, speed_history_mps=tuple(speeds),
            lane_history=tuple(lanes), vehicle_class=str(v.getVehicleClass(c)), vehicle_length_m=self.length,
            max_accel_mps2=self.max_accel, max_decel_mps2=self.max_decel, accel_mps2=float(v.getAcceleration(c)),
            allowed_speed_mps=float(v.getAllowedSpeed(c)), vehicle_signals=int(v.getSignals(c)),
            lane_signals=self._lane_signals(lane))
        return TargetObservation(k, float(x), float(y), heading, speed, road)

    def _lane_signals(self, lane_id: str) -> tuple[tuple[str, str], ...]:
        """(next lane, state) of each signalised connection leaving ``lane_id`` (the signal heads of its lane)."""
        if lane_id.startswith(":"):
            return ()
        states: dict[str, str] = {}
        out = []
        for conn in self.net.getLane(lane_id).getOutgoing():
            tls, index = conn.getTLSID(), conn.getTLLinkIndex()
            if not tls or index < 0:
                continue
            if tls not in states:
                states[tls] = str(self.conn.trafficlight.getRedYellowGreenState(tls))
            if index < len(states[tls]):
                out.append((conn.getViaLaneID() or conn.getToLane().getID(), states[tls][index]))
        return tuple(out)

    def _signal_changes(self, tls_id: str, link: int) -> tuple[tuple[float, str], ...]:
        """The state of one light's link from now on: ((seconds from now, state), ...) over the next 30 s.

        From SUMO's program of the light (``trafficlight.getAllProgramLogics``), its current phase
        and ``getNextSwitch``: what a signal-phase-and-timing broadcast announces.
        """
        tl, now = self.conn.trafficlight, float(self.conn.simulation.getTime())
        if tls_id not in self._logics:
            current = tl.getProgram(tls_id)
            self._logics[tls_id] = next(lg for lg in tl.getAllProgramLogics(tls_id) if lg.programID == current)
        phases = self._logics[tls_id].phases
        index = tl.getPhase(tls_id)
        changes = [(0.0, phases[index].state[link])]
        t = float(tl.getNextSwitch(tls_id)) - now
        if sum(float(p.duration) for p in phases) <= 0.0:
            return tuple(changes)
        while t <= SIGNAL_TIMING_S:
            index = (index + 1) % len(phases)
            changes.append((t, phases[index].state[link]))
            t += float(phases[index].duration)
        return tuple(changes)

    def _record(self, drive: Drive, obs: TargetObservation) -> None:
        lon, lat = self.lonlat(obs.x, obs.y)
        road = obs.road
        assert road is not None
        row = (float(self.conn.simulation.getTime()), road.z_m, road.pitch_rad, lon, lat, obs.speed, road.edge_id,
               road.lane_id, road.lane_pos_m, road.route_index)
        for name, value in zip(TARGET_COLUMNS, row, strict=True):
            drive.columns.setdefault(name, []).append(value)
        drive.poses.append((obs.x, obs.y, obs.heading))
        drive.observations.append(obs)

    def _gui_init(self, states: Sequence[UavState], targets: Sequence[tuple[float, float]], zone: Zone) -> None:
        """Draw the UAVs, the targets' rings and the zone; make the view follow the target at a zoom that shows it."""
        r2 = zone.shape.r2_m
        try:
            for i, state in enumerate(states):
                colour = rgba(uav_colour(i))
                self.conn.poi.add(_numbered(UAV_POI_ID, i), state.x, state.y, colour, poiType="uav", layer=120,
                                  width=4.0, height=4.0)
                self.conn.polygon.add(_numbered(UAV_ICON_ID, i), _arrow(state, UAV_ICON_R2 * r2), colour, fill=True,
                                      polygonType="uav", layer=115)
            for j, (x, y) in enumerate(targets):
                self.conn.polygon.add(_numbered(TARGET_MARKER_ID, j), _ring(x, y, TARGET_MARKER_R2 * r2),
                                      rgba(target_colour(j)), fill=False, polygonType="target", layer=110,
                                      lineWidth=ZONE_LINE_WIDTH_M)
            state = states[0]
            self.conn.polygon.add(ZONE_POLYGON_ID, zone_outline(zone), ZONE_RGBA, fill=False,
                                  polygonType="zone", layer=100, lineWidth=ZONE_LINE_WIDTH_M)
            self.conn.polygon.add(PLAN_POLYGON_ID, [(state.x, state.y), (state.x, state.y)], PLAN_RGBA, fill=False,
                                  polygonType="plan", layer=105, lineWidth=PATH_LINE_WIDTH_M)
            half = VIEW_HALF_WIDTH_R2 * zone.shape.r2_m
            self.conn.gui.setBoundary(GUI_VIEW, zone.qx - half, zone.qy - half, zone.qx + half, zone.qy + half)
            self.conn.gui.trackVehicle(GUI_VIEW, TARGET_ID)
        except self.error:
            pass

    def _gui_update(self, decision: SlotDecision, states: Sequence[UavState], targets: Sequence[tuple[float, float]],
                    zone: Zone, k: int) -> None:
        """Move the UAVs, the targets' rings, UAV 0's zone, plan in force and predicted zones (observation ``k``)."""
        plan, prediction, r2 = decision.plan, decision.prediction, zone.shape.r2_m
        for i, state in enumerate(states):
            self.conn.poi.setPosition(_numbered(UAV_POI_ID, i), state.x, state.y)
            self.conn.polygon.setShape(_numbered(UAV_ICON_ID, i), _arrow(state, UAV_ICON_R2 * r2))
        for j, (x, y) in enumerate(targets):
            self.conn.polygon.setShape(_numbered(TARGET_MARKER_ID, j), _ring(x, y, TARGET_MARKER_R2 * r2))
        self.conn.polygon.setShape(ZONE_POLYGON_ID, zone_outline(zone))
        done = min(max(k + 1 - decision.prediction_slot, 0), len(plan.x) - 1)  # plan waypoints already flown
        path = [(float(x), float(y)) for x, y in zip(plan.x[done:], plan.y[done:], strict=True)]
        path += [(float(x), float(y)) for x, y in zip(plan.lookahead_x, plan.lookahead_y, strict=True)]
        self.conn.polygon.setShape(PLAN_POLYGON_ID, path if len(path) > 1 else path * 2)
        rings = [zone_outline(feasible_zone((float(x), float(y)), float(h), zone.shape))
                 for x, y, h in prediction.poses[max(k - decision.prediction_slot, 0):]]
        for i, ring in enumerate(rings):
            if i < self._predicted_zones:
                self.conn.polygon.setShape(f"{PREDICTED_ZONE_PREFIX}{i}", ring)
            else:
                self.conn.polygon.add(f"{PREDICTED_ZONE_PREFIX}{i}", ring, PREDICTED_ZONE_RGBA, fill=False,
                                      polygonType="predicted zone", layer=95, lineWidth=PATH_LINE_WIDTH_M)
        for i in range(len(rings), self._predicted_zones):
            self.conn.polygon.remove(f"{PREDICTED_ZONE_PREFIX}{i}")
        self._predicted_zones = len(rings)

    def run(self, make_tracker: Callable[[UavState], SlotTracker] | None) -> Drive:
        """Drive the target to the end; with ``make_tracker(start) -> SlotTracker`` also fly the UAV(s)."""
        conn, sim, shape = self.conn, self.sim, self.mission.zone
        drive = Drive()
        fatal = getattr(conn, "FatalTraCIError", None) or self.error  # the connection is gone
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # traci's "Retrying in 1 seconds" while sumo-gui starts
                conn.start(self.command())
        except (fatal, self.error, OSError) as exc:
            raise SimulationError(f"cannot start {Path(self.command()[0]).name} ({type(exc).__name__}: {exc}); "
                                  "expected the eclipse-sumo wheel's SUMO binaries to run") from None
        try:
            self._setup(drive)
            waited = 0
            while True:
                try:
                    conn.simulationStep()
                    on_road = set(conn.vehicle.getIDList())
                    gone = [c for c in self.target_ids if c not in on_road]
                except (fatal, self.error) as exc:  # sumo-gui closed, SUMO crashed or the TraCI connection died
                    drive.end_reason = "sumo-died"
                    drive.end_detail = _stopped(len(drive.poses), exc)
                    break
                if gone:
                    if not drive.poses:
                        waited += 1
                        if waited > MAX_INSERTION_WAIT_SLOTS:
                            raise RouteError(f"the target could not enter route edge {self.route[0]!r} within "
                                             f"{MAX_INSERTION_WAIT_SLOTS} slots; expected a free first edge")
                        continue
                    left = "arrived" if gone[0] in conn.simulation.getArrivedIDList() else "removed"
                    drive.end_reason = left if gone[0] == TARGET_ID else "target-left"  # another target left first
                    drive.end_detail = _which(gone[0], left)
                    break
                teleported = set(conn.simulation.getStartingTeleportIDList())
                if any(c in teleported for c in self.target_ids):
                    drive.end_reason = "teleported"
                    drive.end_detail = _which(next(c for c in self.target_ids if c in teleported), "teleported")
                    break
                k = len(drive.poses)
                obs = self.observe(k)
                seen = [obs, *(self.observe(k, c) for c in self.target_ids[1:])]  # every target before any is kept
                self._record(drive, obs)
                drive.others = [[*past, o] for past, o in zip(drive.others or [[] for _ in seen[1:]], seen[1:],
                                                              strict=True)]
                if k >= sim.max_slots:
                    drive.end_reason = "max-slots"
                    break
                if make_tracker is None:
                    continue
                if drive.tracker is None:
                    drive.start = uav_start((obs.x, obs.y, obs.heading))
                    drive.tracker = make_tracker(drive.start)
                    drive.uav_lonlat.append(self.lonlat(drive.start.x, drive.start.y))
                    if self.gui:
                        self._gui_init(drive.tracker.uav_states, [(o.x, o.y) for o in seen],
                                       feasible_zone((obs.x, obs.y), obs.heading, shape))
                decision = drive.tracker.step(obs if len(seen) == 1 else seen)
                drive.decisions.append(decision)
                drive.uav_lonlat.append(self.lonlat(decision.uav_next.x, decision.uav_next.y))
                if self.gui:
                    self._gui_update(decision, drive.tracker.uav_states, [(o.x, o.y) for o in seen],
                                     feasible_zone((obs.x, obs.y), obs.heading, shape), k)
        except fatal as exc:  # the connection died while the target was observed or the UAV flown
            drive.end_reason = "sumo-died"
            drive.end_detail = _stopped(len(drive.poses), exc)
        finally:
            with contextlib.suppress(fatal, self.error):  # already gone
                if self.gui and not self.sim.gui_quit:
                    conn.close(wait=False)  # sumo-gui stays open showing the end; the run goes on
                else:
                    conn.close()
        k_slots = len(drive.poses) - 1
        del drive.decisions[k_slots:]
        del drive.uav_lonlat[k_slots + 1:]
        return drive


def _arrow(state: UavState, length_m: float) -> list[tuple[float, float]]:
    """The UAV's icon: an arrow ``length_m`` [m] long at its position, pointing along its heading."""
    c, s = math.cos(state.heading), math.sin(state.heading)
    local = ((0.5, 0.0), (-0.5, 0.4), (-0.25, 0.0), (-0.5, -0.4))  # in units of length, x along the heading
    return [(state.x + length_m * (u * c - v * s), state.y + length_m * (u * s + v * c)) for u, v in local]


def _ring(x: float, y: float, radius_m: float, points: int = 16) -> list[tuple[float, float]]:
    """A closed circle of ``radius_m`` [m] around (x, y) [m]."""
    return [(x + radius_m * math.cos(2.0 * math.pi * i / points), y + radius_m * math.sin(2.0 * math.pi * i / points))
            for i in range(points + 1)]


def _numbered(name: str, i: int) -> str:
    """sumo-gui object ID ``name`` of UAV or target ``i`` (0: ``name`` itself, as a single UAV's)."""
    return name if i == 0 else f"{name}_{i}"


def target_id(j: int) -> str:
    """SUMO vehicle ID of target ``j`` (0: ``target``; j >= 1: ``target_j``)."""
    return TARGET_ID if j == 0 else f"{TARGET_ID}_{j}"


def _which(vehicle_id: str, reason: str) -> str:
    """``end_detail`` of a run that ended because target vehicle ``vehicle_id`` did (``reason``, an END_DETAILS key)."""
    return "" if vehicle_id == TARGET_ID else f"{vehicle_id}: {END_DETAILS[reason]}"


def _stopped(observations: int, exc: BaseException) -> str:
    return f"SUMO stopped after {observations} observation(s) of the target ({type(exc).__name__}: {exc})"


END_DETAILS = {
    "arrived": "the target reached the end of its route",
    "max-slots": "the mission reached max_slots",
    "teleported": "SUMO teleported the target (e.g. stuck in a jam); the slots before the teleport are kept",
    "removed": "SUMO removed the target before it arrived; the slots before are kept",
    "target-left": "another target left the road first (end_detail says which and how); the slots before are kept",
}


def default_connection(gui: bool) -> ModuleType:
    """libsumo, or with ``gui`` the traci module (sumo-gui runs as its own process)."""
    if gui:
        import traci
        return traci
    import libsumo
    return libsumo

