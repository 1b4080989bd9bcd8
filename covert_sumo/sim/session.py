"""One SUMO run: the TraCI session that drives the target, observes it and shows the UAV in sumo-gui.

:class:`SumoSession` starts SUMO (libsumo, or ``traci`` with the wheel's ``sumo-gui``: the
connection module is passed in), adds the target vehicle (vehicle type ``covert_target``) on
its route and background traffic, and then steps SUMO once per slot, observes the target
(:meth:`SumoSession.observe`: its pose and the typed
:class:`~covert_sumo.prediction.RoadObservation` a tracker can know, see
:mod:`covert_sumo.sim.predictor`) and, when given a tracker factory, flies the UAV one slot per
observation. The mission loop around it (what is predicted and planned, the results) is
:mod:`covert_sumo.sim.cosim`.
"""

from __future__ import annotations

import contextlib
import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import sumolib

from covert_sumo.errors import ConfigError, RouteError, SimulationError
from covert_sumo.geometry import sumo_angle_to_heading, wrap_angle
from covert_sumo.mission import CovertTracker, SlotDecision
from covert_sumo.model import Mission
from covert_sumo.outline import zone_outline
from covert_sumo.planners import UavState
from covert_sumo.prediction import RoadObservation, SignalAhead, TargetObservation
from covert_sumo.sim.lanes import RoutePath
from covert_sumo.sim.network import SUMO_HOME
from covert_sumo.zones import Zone, feasible_zone

TARGET_ID = "target"
TARGET_TYPE = "covert_target"
TARGET_ROUTE_ID = "covert_target_route"
UAV_POI_ID = "uav"
ZONE_POLYGON_ID = "uav_zone"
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


@dataclass
class Drive:
    """What one SUMO run recorded (poses K+1 rows; decisions K)."""

    poses: list[tuple[float, float, float]] = field(default_factory=list)
    observations: list[TargetObservation] = field(default_factory=list)
    columns: dict[str, list[Any]] = field(default_factory=dict)
    decisions: list[SlotDecision] = field(default_factory=list)
    uav_lonlat: list[tuple[float, float]] = field(default_factory=list)
    end_reason: str = ""
    start: UavState | None = None
    tracker: CovertTracker | None = None
    nominal_speed_mps: float | None = None
    background: int = 0
    end_detail: str = ""


TARGET_COLUMNS = ("time_s", "target_z", "target_pitch", "target_lon", "target_lat", "target_speed", "target_edge",
                   "target_lane", "target_lane_pos", "target_route_index")


class SumoSession:
    """One SUMO run over the target's route, optionally flying the UAV.

    ``route_path``: the route's lane polyline (its length sets a ``slots_to_finish`` target's
    speed); ``signal_timing``: also observe the lights' switching times.
    """

    def __init__(self, conn: ModuleType, mission: Mission, net: sumolib.net.Net, net_path: str,
                 route: list[str], route_path: RoutePath, gui: bool, signal_timing: bool = False) -> None:
        assert mission.sim is not None
        self.conn, self.mission, self.sim, self.net, self.net_path = conn, mission, mission.sim, net, net_path
        self.route, self.route_path, self.gui, self.signal_timing = route, route_path, gui, signal_timing
        self.geo = net.hasGeoProj()
        self.error = getattr(conn, "TraCIException", RuntimeError)
        self.max_accel: float | None = None
        self.max_decel: float | None = None
        self.length: float | None = None
        self._speeds: list[float] = []
        self._lanes: list[str] = []
        self._logics: dict[str, Any] = {}

    def command(self) -> list[str]:
        """The SUMO command line of this run."""
        binary = SUMO_GUI_BINARY if self.gui else SUMO_BINARY
        cmd = [str(binary), "--net-file", self.net_path, "--step-length", repr(float(self.mission.uav.slot_s)),
               "--no-step-log", "--seed", str(self.mission.seed), "--no-warnings", "--begin", "0"]
        if self.gui and binary.name.startswith("sumo-gui"):
            cmd += ["--start", "--quit-on-end"]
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
        conn.vehicletype.setColor(TARGET_TYPE, (255, 40, 40, 255))
        if sim.slots_to_finish is not None:
            length = conn.vehicletype.getLength(TARGET_TYPE)
            distance = max(self.route_path.length_m - length, 1.0)
            speed = distance / (sim.slots_to_finish * uav.slot_s)
            if speed > uav.v_max:  # a target faster than the UAV can follow: refused before the first slot
                enough = math.ceil(distance / (uav.v_max * uav.slot_s))
                raise ConfigError(f"slots_to_finish = {sim.slots_to_finish}: the target would drive the "
                                  f"{distance:.0f} m route at {speed:.1f} m/s, faster than the UAV's v_max = "
                                  f"{uav.v_max:g} m/s, so the UAV could not follow it; accepted is "
                                  f"slots_to_finish >= {enough} (or a larger [uav] v_max)")
            lane_speeds = [self.net.getLane(lid).getSpeed() for lid, _, _ in self.route_path.pieces
                           if not lid.startswith(":")]
            factor = max(1.0, speed / min(lane_speeds)) if lane_speeds else 1.0
            conn.vehicletype.setMaxSpeed(TARGET_TYPE, speed)
            conn.vehicletype.setSpeedFactor(TARGET_TYPE, factor)
            conn.vehicletype.setSpeedDeviation(TARGET_TYPE, 0.0)
            conn.vehicletype.setImperfection(TARGET_TYPE, 0.0)
            drive.nominal_speed_mps = speed
        conn.route.add(TARGET_ROUTE_ID, self.route)
        conn.vehicle.add(TARGET_ID, TARGET_ROUTE_ID, typeID=TARGET_TYPE, depart="now", departLane="best",
                         departSpeed="0")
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

    def observe(self, k: int) -> TargetObservation:
        """The target at observation ``k``: pose, speed and what a tracker knows of it on the road."""
        v, c = self.conn.vehicle, TARGET_ID
        x, y = v.getPosition(c)
        heading = float(sumo_angle_to_heading(v.getAngle(c)))
        speed = float(v.getSpeed(c))
        lane = str(v.getLaneID(c))
        self._speeds.append(speed)
        self._lanes.append(lane)
        del self._speeds[:-HISTORY_SLOTS], self._lanes[:-HISTORY_SLOTS]
        signals = tuple(
            SignalAhead(float(d), str(state), self._signal_changes(tls, link) if self.signal_timing else None)
            for tls, link, d, state in v.getNextTLS(c))
        road = RoadObservation(
            edge_id=str(v.getRoadID(c)), lane_id=lane, lane_pos_m=float(v.getLanePosition(c)),
            route_index=int(v.getRouteIndex(c)), z_m=float(v.getPosition3D(c)[2]),
            pitch_rad=math.radians(float(v.getSlope(c))), signals_ahead=signals, speed_history_mps=tuple(self._speeds),
            lane_history=tuple(self._lanes), vehicle_class=str(v.getVehicleClass(c)), vehicle_length_m=self.length,
            max_accel_mps2=self.max_accel, max_decel_mps2=self.max_decel, accel_mps2=float(v.getAcceleration(c)),
            allowed_speed_mps=float(v.getAllowedSpeed(c)), vehicle_signals=int(v.getSignals(c)))
        return TargetObservation(k, float(x), float(y), heading, speed, road)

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

    def _gui_init(self, state: UavState, zone: Zone) -> None:
        try:
            self.conn.poi.add(UAV_POI_ID, state.x, state.y, (0, 90, 255, 255), poiType="uav", layer=110,
                              width=6.0, height=6.0)
            self.conn.polygon.add(ZONE_POLYGON_ID, zone_outline(zone), (0, 200, 0, 255), fill=False,
                                  polygonType="zone", layer=100, lineWidth=1.0)
            self.conn.gui.trackVehicle("View #0", TARGET_ID)
        except self.error:
            pass

    def _gui_update(self, state: UavState, zone: Zone) -> None:
        self.conn.poi.setPosition(UAV_POI_ID, state.x, state.y)
        self.conn.polygon.setShape(ZONE_POLYGON_ID, zone_outline(zone))

    def run(self, make_tracker: Callable[[UavState], CovertTracker] | None) -> Drive:
        """Drive the target to the end; with ``make_tracker(start) -> CovertTracker`` also fly the UAV."""
        conn, sim, shape = self.conn, self.sim, self.mission.zone
        drive = Drive()
        fatal = getattr(conn, "FatalTraCIError", None) or self.error  # the connection is gone
        try:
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
                    present = TARGET_ID in conn.vehicle.getIDList()
                except (fatal, self.error) as exc:  # sumo-gui closed, SUMO crashed or the TraCI connection died
                    drive.end_reason = "sumo-died"
                    drive.end_detail = _stopped(len(drive.poses), exc)
                    break
                if not present:
                    if not drive.poses:
                        waited += 1
                        if waited > MAX_INSERTION_WAIT_SLOTS:
                            raise RouteError(f"the target could not enter route edge {self.route[0]!r} within "
                                             f"{MAX_INSERTION_WAIT_SLOTS} slots; expected a free first edge")
                        continue
                    drive.end_reason = "arrived" if TARGET_ID in conn.simulation.getArrivedIDList() else "removed"
                    break
                if TARGET_ID in conn.simulation.getStartingTeleportIDList():
                    drive.end_reason = "teleported"
                    break
                k = len(drive.poses)
                obs = self.observe(k)
                self._record(drive, obs)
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
                        self._gui_init(drive.start, feasible_zone((obs.x, obs.y), obs.heading, shape))
                decision = drive.tracker.step(obs)
                drive.decisions.append(decision)
                drive.uav_lonlat.append(self.lonlat(decision.uav_next.x, decision.uav_next.y))
                if self.gui:
                    self._gui_update(decision.uav_next, feasible_zone((obs.x, obs.y), obs.heading, shape))
        except fatal as exc:  # the connection died while the target was observed or the UAV flown
            drive.end_reason = "sumo-died"
            drive.end_detail = _stopped(len(drive.poses), exc)
        finally:
            with contextlib.suppress(fatal, self.error):  # already gone
                conn.close()
        k_slots = len(drive.poses) - 1
        del drive.decisions[k_slots:]
        del drive.uav_lonlat[k_slots + 1:]
        return drive


def _stopped(observations: int, exc: BaseException) -> str:
    return f"SUMO stopped after {observations} observation(s) of the target ({type(exc).__name__}: {exc})"


END_DETAILS = {
    "arrived": "the target reached the end of its route",
    "max-slots": "the mission reached max_slots",
    "teleported": "SUMO teleported the target (e.g. stuck in a jam); the slots before the teleport are kept",
    "removed": "SUMO removed the target before it arrived; the slots before are kept",
}


def default_connection(gui: bool) -> ModuleType:
    """libsumo, or with ``gui`` the traci module (sumo-gui runs as its own process)."""
    if gui:
        import traci
        return traci
    import libsumo
    return libsumo

