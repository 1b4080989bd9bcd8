"""SUMO co-simulation: one target vehicle driven by SUMO, one UAV flown by the covert planner.

:func:`run_mission` starts SUMO (libsumo by default; with ``gui=True`` the ``traci`` module
and the wheel's ``sumo-gui`` binary — the same code path, the connection module is passed in),
adds the dedicated vehicle type ``covert_target`` and the target vehicle on its route, and
then, once per slot (SUMO step length = slot length δ):

1. ``simulationStep()``;
2. reads the target pose: ``getPosition`` (SUMO reports the *front bumper*; so do
   ``getLanePosition`` and the prediction), ``getAngle`` converted by
   :func:`covert_sumo.geometry.sumo_angle_to_heading`, ``getSpeed``, ``getRoadID``,
   ``getLaneID``, ``getLanePosition``, ``getRouteIndex``, z of ``getPosition3D`` and, on
   geo-referenced networks, lon/lat from ``simulation.convertGeo``;
3. builds a :class:`~covert_sumo.prediction.TargetObservation` with, in ``extra``, the lane
   data, the traffic lights ahead on the route (``getNextTLS``: distance and state), the
   measured speeds and lanes of the last 30 slots, the vehicle type's length, acceleration and
   deceleration (and, with ``prediction_signal_timing``, the lights' switching times from their
   programs) -- what :mod:`covert_sumo.sim.predictor` documents as the tracker's knowledge --
   and calls :meth:`covert_sumo.sim.tracking.SumoTracker.step` (the core tracker plus the
   ``deviation`` and ``signal-change`` replan triggers), which predicts, replans when needed
   and flies one slot.

Slot k runs from the k-th observation of the target (SUMO time t_k = t_0 + k·δ; t_0 is the
first step after insertion, 1 s with δ = 1 s) to the next. The mission ends when the target
is no longer in ``vehicle.getIDList()`` (``end_reason`` "arrived", or "removed" if SUMO took it
out without arrival), when it starts a teleport ("teleported"), after ``max_slots`` slots
("max-slots"), or when SUMO or its TraCI connection fails ("sumo-died", e.g. sumo-gui closed).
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

Predictors: ``route-aware`` (:class:`covert_sumo.sim.predictor.RouteAwarePredictor`),
``constant-velocity``, and ``oracle``: SUMO is run once first, without the UAV, to record the
true track (same seed and inputs, so SUMO is deterministic; the UAV does not influence SUMO),
then the mission is flown with :class:`~covert_sumo.prediction.OraclePredictor` on that
track; the largest deviation between the two runs' tracks is reported.

``slots_to_finish=N`` makes the target a nominal-speed car: vType ``maxSpeed`` = route driving
distance / (N·δ), ``speedFactor`` raised where lane limits are lower, no speed deviation, no
driver imperfection (σ = 0). Start-up acceleration, junctions and red lights still make the
mission a few slots longer than N. Without it the target is SUMO's default passenger car.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import sumolib

from covert_sumo.config import Disguise, PlannerConfig, UavLimits, is_number
from covert_sumo.errors import ConfigError, RouteError, SimulationError
from covert_sumo.geometry import sumo_angle_to_heading, wrap_angle
from covert_sumo.mission import REPLAN_MODES, CovertTracker, MissionResult, SlotDecision, finish_mission
from covert_sumo.energy import RotorcraftModel
from covert_sumo.planners import PLANNERS, UavState, make_planner
from covert_sumo.prediction import ConstantVelocityPredictor, OraclePredictor, TargetObservation
from covert_sumo.sim.network import NETWORKS_DIR, SUMO_HOME, load_network, resolve_network
from covert_sumo.sim.predictor import SPEED_MODELS, RouteAwarePredictor
from covert_sumo.sim.routes import DEFAULT_ROUTE, KNOWN_ROUTE_OSM, KNOWN_ROUTES, auto_route, parse_route
from covert_sumo.sim.tracking import DEFAULT_DEVIATION_SHARE, SumoTracker
from covert_sumo.terrain import DEFAULT_ALTITUDE_MODE, check_altitude_mode, uav_altitudes, view_metrics, view_summary
from covert_sumo.zones import Zone, ZoneShape, check_uncertainty, feasible_zone

PREDICTORS = ("route-aware", "oracle", "constant-velocity")
TARGET_ID = "target"
TARGET_TYPE = "covert_target"
TARGET_ROUTE_ID = "covert_target_route"
UAV_POI_ID = "uav"
ZONE_POLYGON_ID = "uav_zone"
START_OFFSET_M = 60.0  # the paper's relative start, see module docstring
STOPPED_SPEED_MPS = 0.1
MAX_INSERTION_WAIT_SLOTS = 600
SIGNAL_TIMING_S = 30.0  # how far ahead the lights' switching times are read (prediction_signal_timing)
HISTORY_SLOTS = 30  # measured speeds and lanes of the target kept for the "driver" speed model
SUMO_BINARY = Path(SUMO_HOME) / "bin" / "sumo"
SUMO_GUI_BINARY = Path(SUMO_HOME) / "bin" / "sumo-gui"
DEFAULT_OSM = NETWORKS_DIR / KNOWN_ROUTE_OSM[DEFAULT_ROUTE]


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class RunConfig:
    """One co-simulated mission. Defaults: the default mission (Helsinki, route helsinki-1, paper parameters).

    ``route``: "auto" (seeded :func:`~covert_sumo.sim.routes.auto_route`), a known route name
    (:data:`~covert_sumo.sim.routes.KNOWN_ROUTES`), "E1,E2,..." or a sequence of edge IDs.
    Without ``osm`` and ``net`` the shipped extract of a known route (else Helsinki) is used.
    """

    osm: str | None = None  # OSM extract (.osm/.osm.gz/.osm.bz2/.osm.pbf)
    net: str | None = None  # ready SUMO .net.xml (exclusive with osm)
    heightmap: str | None = None  # GeoTIFF elevation model [m] for the roads of the osm extract (not with net)
    route: str | tuple[str, ...] = DEFAULT_ROUTE
    seed: int = 1  # SUMO --seed, background traffic, random planner
    lam: float = 5.0  # lambda of (11)
    planner: str = "heading"
    predictor: str = "route-aware"
    slots_to_finish: int | None = None  # nominal-speed target covering the route in about N slots
    replan: str = "horizon"  # horizon | receding
    background_traffic: int = 0  # other cars on seeded random routes
    gui: bool = False
    out: str | None = None  # output folder (run_cli: default results/<auto name>)
    max_slots: int = 3600  # safety bound on the mission length [slots]
    planner_config: PlannerConfig = field(default_factory=PlannerConfig)
    limits: UavLimits = field(default_factory=UavLimits)
    shape: ZoneShape = field(default_factory=ZoneShape)
    eta: float = 50.0  # weight of |d alpha| [m/rad]
    prediction_base_m: float = 0.5  # e_1 = base + growth [m]
    prediction_growth_m_per_slot: float = 1.0
    prediction_heading_uncertainty_rad: float = 0.0
    prediction_speed_model: str = "driver"  # route-aware predictor: driver | signals | constant
    prediction_heading_spread: bool = True  # heading uncertainty from the along-road position uncertainty
    prediction_signal_timing: bool = False  # "driver": use the lights' switching times (SPaT-like)
    replan_on_signal_change: bool = True  # replan when the nearest light ahead changes state
    replan_deviation_share: float = DEFAULT_DEVIATION_SHARE  # replan when off the prediction by this share of e_k
    altitude_mode: str = DEFAULT_ALTITUDE_MODE  # above-target (z_target + limits.altitude_m) | sea-level
    altitude_asl_m: float | None = None  # sea-level mode: UAV altitude [m] (default: h above the route's start)
    cache_dir: str | None = None  # network cache (default: networks/.cache)

    def __post_init__(self) -> None:
        for name in ("osm", "net", "heightmap", "out", "cache_dir"):
            value = getattr(self, name)
            if value is not None:
                if not isinstance(value, (str, os.PathLike)):
                    raise ConfigError(f"{name} = {value!r}: accepted is a path")
                object.__setattr__(self, name, os.fspath(value))
        if self.osm is not None and self.net is not None:
            raise ConfigError(f"osm = {self.osm!r}, net = {self.net!r}: give at most one of them")
        if self.heightmap is not None and self.net is not None:
            raise ConfigError(f"heightmap = {self.heightmap!r} with net = {self.net!r}: a heightmap gives the roads "
                              "their elevation while the network is built; accepted with osm (an OSM extract)")
        route = self.route
        if isinstance(route, str):
            if not route.strip():
                raise ConfigError("route = '': accepted is 'auto', a known route name or edge IDs")
        elif isinstance(route, Sequence) and route and all(isinstance(e, str) for e in route):
            object.__setattr__(self, "route", tuple(route))
        else:
            raise ConfigError(f"route = {route!r}: accepted is 'auto', a known route name, 'E1,E2,...' or a list of edge IDs")
        if not (_is_int(self.seed) and 0 <= self.seed < 2 ** 31):
            raise ConfigError(f"seed = {self.seed!r}: accepted is an integer in [0, 2^31)")
        if not (isinstance(self.lam, (int, float)) and not isinstance(self.lam, bool)
                and math.isfinite(self.lam) and self.lam >= 0.0):
            raise ConfigError(f"lambda = {self.lam!r}: accepted is a finite number >= 0")
        if self.planner not in PLANNERS:
            raise ConfigError(f"planner = {self.planner!r}: accepted are {', '.join(PLANNERS)}")
        if self.predictor not in PREDICTORS:
            raise ConfigError(f"predictor = {self.predictor!r}: accepted are {', '.join(PREDICTORS)}")
        if self.replan not in REPLAN_MODES:
            raise ConfigError(f"replan = {self.replan!r}: accepted are {', '.join(REPLAN_MODES)}")
        if self.slots_to_finish is not None and not (_is_int(self.slots_to_finish) and self.slots_to_finish >= 1):
            raise ConfigError(f"slots_to_finish = {self.slots_to_finish!r}: accepted is an integer >= 1")
        if not (_is_int(self.background_traffic) and self.background_traffic >= 0):
            raise ConfigError(f"background_traffic = {self.background_traffic!r}: accepted is an integer >= 0")
        if not isinstance(self.gui, bool):
            raise ConfigError(f"gui = {self.gui!r}: accepted is true or false")
        if not (_is_int(self.max_slots) and self.max_slots >= 1):
            raise ConfigError(f"max_slots = {self.max_slots!r}: accepted is an integer >= 1")
        for name, cls in (("planner_config", PlannerConfig), ("limits", UavLimits), ("shape", ZoneShape)):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(f"{name} = {getattr(self, name)!r}: accepted is a {cls.__name__}")
        for name in ("prediction_base_m", "prediction_growth_m_per_slot", "prediction_heading_uncertainty_rad"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{name} = {value!r}: accepted is a finite number >= 0")
        if not (isinstance(self.replan_deviation_share, (int, float)) and not isinstance(self.replan_deviation_share, bool)
                and math.isfinite(self.replan_deviation_share) and self.replan_deviation_share > 0.0):
            raise ConfigError(f"replan_deviation_share = {self.replan_deviation_share!r}: accepted is a finite number > 0 "
                              "(1 or more: only the left-prediction rule)")
        for name in ("prediction_heading_spread", "prediction_signal_timing", "replan_on_signal_change"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} = {getattr(self, name)!r}: accepted is true or false")
        if self.prediction_speed_model not in SPEED_MODELS:
            raise ConfigError(f"prediction_speed_model = {self.prediction_speed_model!r}: accepted are "
                              f"{', '.join(SPEED_MODELS)}")
        Disguise(self.eta, self.lam)  # validates eta
        check_altitude_mode(self.altitude_mode)
        if self.altitude_asl_m is not None:
            if not is_number(self.altitude_asl_m):
                raise ConfigError(f"altitude_asl_m = {self.altitude_asl_m!r}: accepted is a finite number [m]")
            if self.altitude_mode != "sea-level":
                raise ConfigError(f"altitude_asl_m = {self.altitude_asl_m!r} with altitude_mode = "
                                  f"{self.altitude_mode!r}: accepted only with altitude_mode = 'sea-level'")
        if self.predictor != "oracle":  # the oracle predicts without uncertainty
            check_uncertainty(self.shape, self.prediction_base_m + self.prediction_growth_m_per_slot,
                              self.prediction_heading_uncertainty_rad,
                              "e1 = prediction_base_m + prediction_growth_m_per_slot")

    @property
    def disguise(self) -> Disguise:
        return Disguise(eta=self.eta, lam=self.lam)

    @property
    def route_label(self) -> str:
        """Short name of the route for file names: the known name, 'auto', or 'custom'."""
        if isinstance(self.route, str) and (self.route == "auto" or self.route in KNOWN_ROUTES):
            return self.route
        return "custom"

    def network_source(self) -> tuple[str | None, str | None]:
        """(osm, net) with the default filled in: a known route's shipped extract, else Helsinki."""
        if self.osm is None and self.net is None:
            name = KNOWN_ROUTE_OSM.get(self.route, KNOWN_ROUTE_OSM[DEFAULT_ROUTE]) if isinstance(self.route, str) \
                else KNOWN_ROUTE_OSM[DEFAULT_ROUTE]
            return str(NETWORKS_DIR / name), None
        return self.osm, self.net

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (route as a string or list)."""
        data = dataclasses.asdict(self)
        if isinstance(self.route, tuple):
            data["route"] = list(self.route)
        return data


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
        import gzip
        with gzip.open(net_path, "rb") as stream:
            head = stream.read(8192)
    return b"<osm-files" in head


def resolve_route(net: sumolib.net.Net, spec: str | Sequence[str], seed: int) -> list[str]:
    """Edge IDs of a route spec: 'auto' (seeded), a known route name, 'E1,E2,...' or a list."""
    if isinstance(spec, str) and spec == "auto":
        return auto_route(net, seed)
    if isinstance(spec, str) and spec in KNOWN_ROUTES:
        return parse_route(net, list(KNOWN_ROUTES[spec]))
    return parse_route(net, spec)


def route_elevation_m(net: sumolib.net.Net, route: Sequence[str]) -> tuple[float, float]:
    """(z at the route's start, highest z on the route) [m] from the lane shapes (0, 0 on flat networks)."""
    lanes = [lane for edge_id in route for lane in net.getEdge(edge_id).getLanes()]
    start = float(lanes[0].getShape3D()[0][2])
    return start, max(float(point[2]) for lane in lanes for point in lane.getShape3D())


def sea_level_altitude_m(config: RunConfig, net: sumolib.net.Net, route: Sequence[str]) -> float | None:
    """The constant UAV altitude [m] of ``sea-level`` mode (None in ``above-target`` mode).

    :class:`ConfigError` if it is not above the route's highest point: the UAV would meet the road.
    """
    if config.altitude_mode != "sea-level":
        return None
    start, highest = route_elevation_m(net, route)
    altitude = config.altitude_asl_m if config.altitude_asl_m is not None else start + config.limits.altitude_m
    if altitude <= highest:
        source = "altitude_asl_m" if config.altitude_asl_m is not None else \
            f"the default altitude (route start {start:.1f} m + limits.altitude_m {config.limits.altitude_m:g} m)"
        raise ConfigError(f"{source} = {altitude:.1f} m: not above the route's highest point, {highest:.1f} m; "
                          f"accepted is a sea-level altitude above it, e.g. altitude_asl_m = "
                          f"{highest + config.limits.altitude_m:.0f}")
    return altitude


def zone_outline(zone: Zone, points: int = 16) -> list[tuple[float, float]]:
    """Closed outline of a zone's nominal sector (outer arc, inner arc) [m] for drawing."""
    r1, r2, half = zone.shape.r1_m, zone.shape.r2_m, zone.shape.mu_rad / 2.0
    bearing = zone.axis + np.linspace(-half, half, points)
    outer = [(zone.qx + r2 * math.cos(b), zone.qy + r2 * math.sin(b)) for b in bearing]
    inner = [(zone.qx + r1 * math.cos(b), zone.qy + r1 * math.sin(b)) for b in bearing[::-1]]
    return outer + inner + outer[:1]


def uav_start(q0: tuple[float, float, float]) -> UavState:
    """The paper's relative start: 60 m ahead of the target, heading towards it."""
    x, y, phi = q0
    return UavState(x + START_OFFSET_M * math.cos(phi), y + START_OFFSET_M * math.sin(phi),
                    float(wrap_angle(phi + math.pi)))


@dataclass
class _Drive:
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


_TARGET_COLUMNS = ("time_s", "target_z", "target_pitch", "target_lon", "target_lat", "target_speed", "target_edge",
                   "target_lane", "target_lane_pos", "target_route_index")


class _Session:
    """One SUMO run over the target's route, optionally flying the UAV."""

    def __init__(self, conn: ModuleType, config: RunConfig, net: sumolib.net.Net, net_path: str,
                 route: list[str], route_aware: RouteAwarePredictor, gui: bool) -> None:
        self.conn, self.config, self.net, self.net_path = conn, config, net, net_path
        self.route, self.route_aware, self.gui = route, route_aware, gui
        self.geo = net.hasGeoProj()
        self.error = getattr(conn, "TraCIException", RuntimeError)
        self.max_accel: float | None = None
        self.max_decel: float | None = None
        self.length: float | None = None
        self._speeds: list[float] = []
        self._lanes: list[str] = []
        self._logics: dict[str, Any] = {}

    def command(self) -> list[str]:
        binary = SUMO_GUI_BINARY if self.gui else SUMO_BINARY
        cmd = [str(binary), "--net-file", self.net_path, "--step-length", repr(float(self.config.limits.slot_s)),
               "--no-step-log", "--seed", str(self.config.seed), "--no-warnings", "--begin", "0"]
        if self.gui and binary.name.startswith("sumo-gui"):
            cmd += ["--start", "--quit-on-end"]
        return cmd

    def lonlat(self, x: float, y: float) -> tuple[float, float]:
        if not self.geo:
            return math.nan, math.nan
        lon, lat = self.conn.simulation.convertGeo(x, y)
        return float(lon), float(lat)

    def _setup(self, drive: _Drive) -> None:
        conn, cfg = self.conn, self.config
        conn.vehicletype.copy("DEFAULT_VEHTYPE", TARGET_TYPE)
        conn.vehicletype.setColor(TARGET_TYPE, (255, 40, 40, 255))
        if cfg.slots_to_finish is not None:
            length = conn.vehicletype.getLength(TARGET_TYPE)
            distance = max(self.route_aware.route_length_m - length, 1.0)
            speed = distance / (cfg.slots_to_finish * cfg.limits.slot_s)
            if speed > cfg.limits.v_max:  # a target faster than the UAV can follow: refused before the first slot
                enough = math.ceil(distance / (cfg.limits.v_max * cfg.limits.slot_s))
                raise ConfigError(f"slots_to_finish = {cfg.slots_to_finish}: the target would drive the "
                                  f"{distance:.0f} m route at {speed:.1f} m/s, faster than the UAV's v_max = "
                                  f"{cfg.limits.v_max:g} m/s, so the UAV could not follow it; accepted is "
                                  f"slots_to_finish >= {enough} (or a larger [limits] v_max)")
            lane_speeds = [self.net.getLane(lid).getSpeed() for lid, _, _ in self.route_aware.main_path.pieces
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
        n = self.config.background_traffic
        if n == 0:
            return 0
        rng = random.Random(self.config.seed)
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

    def _observe(self, k: int) -> TargetObservation:
        v, c = self.conn.vehicle, TARGET_ID
        x, y = v.getPosition(c)
        z = float(v.getPosition3D(c)[2])
        heading = float(sumo_angle_to_heading(v.getAngle(c)))
        extra: dict[str, Any] = {"edge": v.getRoadID(c), "lane": v.getLaneID(c),
                                 "lane_pos": float(v.getLanePosition(c)), "route_index": int(v.getRouteIndex(c)),
                                 "z": z, "pitch": math.radians(float(v.getSlope(c)))}
        speed = float(v.getSpeed(c))
        self._speeds.append(speed)
        self._lanes.append(extra["lane"])
        del self._speeds[:-HISTORY_SLOTS], self._lanes[:-HISTORY_SLOTS]
        signals = v.getNextTLS(c)
        extra.update(next_signals=tuple((float(d), str(state)) for _, _, d, state in signals),
                     speed_history=tuple(self._speeds), lane_history=tuple(self._lanes),
                     max_accel=self.max_accel, max_decel=self.max_decel, vehicle_length=self.length)
        if self.config.prediction_signal_timing:
            extra["signal_timing"] = tuple((float(d), self._signal_changes(tls, link))
                                           for tls, link, d, _ in signals)
        if self.config.prediction_speed_model == "signals":  # what the "signals" speed model reads
            extra.update(accel=float(v.getAcceleration(c)), allowed_speed=float(v.getAllowedSpeed(c)),
                         next_signal=(float(signals[0][2]), str(signals[0][3])) if signals else None)
        return TargetObservation(k, float(x), float(y), heading, speed, extra)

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

    def _record(self, drive: _Drive, obs: TargetObservation) -> None:
        lon, lat = self.lonlat(obs.x, obs.y)
        e = obs.extra
        row = (float(self.conn.simulation.getTime()), e["z"], e["pitch"], lon, lat, obs.speed, e["edge"], e["lane"],
               e["lane_pos"], e["route_index"])
        for name, value in zip(_TARGET_COLUMNS, row):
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

    def run(self, make_tracker: Any | None) -> _Drive:
        """Drive the target to the end; with ``make_tracker(start) -> CovertTracker`` also fly the UAV."""
        conn, cfg = self.conn, self.config
        drive = _Drive()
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
                obs = self._observe(k)
                self._record(drive, obs)
                if k >= cfg.max_slots:
                    drive.end_reason = "max-slots"
                    break
                if make_tracker is None:
                    continue
                if drive.tracker is None:
                    drive.start = uav_start((obs.x, obs.y, obs.heading))
                    drive.tracker = make_tracker(drive.start)
                    drive.uav_lonlat.append(self.lonlat(drive.start.x, drive.start.y))
                    if self.gui:
                        self._gui_init(drive.start, feasible_zone((obs.x, obs.y), obs.heading, cfg.shape))
                decision = drive.tracker.step(obs)
                drive.decisions.append(decision)
                drive.uav_lonlat.append(self.lonlat(decision.uav_next.x, decision.uav_next.y))
                if self.gui:
                    self._gui_update(decision.uav_next, feasible_zone((obs.x, obs.y), obs.heading, cfg.shape))
        except fatal as exc:  # the connection died while the target was observed or the UAV flown
            drive.end_reason = "sumo-died"
            drive.end_detail = _stopped(len(drive.poses), exc)
        finally:
            try:
                conn.close()
            except (fatal, self.error):
                pass  # already gone
        k_slots = len(drive.poses) - 1
        del drive.decisions[k_slots:]
        del drive.uav_lonlat[k_slots + 1:]
        return drive


def _stopped(observations: int, exc: BaseException) -> str:
    return f"SUMO stopped after {observations} observation(s) of the target ({type(exc).__name__}: {exc})"


_END_DETAILS = {
    "arrived": "the target reached the end of its route",
    "max-slots": "the mission reached max_slots",
    "teleported": "SUMO teleported the target (e.g. stuck in a jam); the slots before the teleport are kept",
    "removed": "SUMO removed the target before it arrived; the slots before are kept",
}


def _default_connection(gui: bool) -> ModuleType:
    if gui:
        import traci
        return traci
    import libsumo
    return libsumo


def _prepare(config: RunConfig) -> tuple[str, str, sumolib.net.Net, list[str], RouteAwarePredictor]:
    """(osm or None, net path, network, route edges, route-aware predictor) of a config."""
    osm, net_file = config.network_source()
    net_path = os.fspath(resolve_network(osm, net_file, cache_dir=config.cache_dir, heightmap=config.heightmap))
    net = cached_network(net_path)
    route = resolve_route(net, config.route, config.seed)
    route_aware = RouteAwarePredictor(net, route, config.limits.slot_s, config.prediction_base_m,
                                      config.prediction_growth_m_per_slot, config.prediction_heading_uncertainty_rad,
                                      config.prediction_speed_model,
                                      heading_spread=config.prediction_heading_spread,
                                      signal_timing=config.prediction_signal_timing, zone_shape=config.shape)
    return osm, net_path, net, route, route_aware


def record_target(config: RunConfig, connection: ModuleType | None = None
                  ) -> tuple[np.ndarray, list[TargetObservation], dict[str, list[Any]]]:
    """Drive the target alone (no UAV, no GUI): its track (K+1, 3), the observations and the per-step columns."""
    _, net_path, net, route, route_aware = _prepare(config)
    sea_level_altitude_m(config, net, route)
    conn = connection if connection is not None else _default_connection(False)
    drive = _Session(conn, config, net, net_path, route, route_aware, gui=False).run(None)
    return np.array(drive.poses), drive.observations, drive.columns


def run_mission(config: RunConfig, connection: ModuleType | None = None) -> tuple[MissionResult, dict[str, list[Any]]]:
    """Co-simulate one mission; returns the result and per-step columns (K+1 rows, poses' times).

    Columns: time_s, target_z, target_pitch, target_lon, target_lat, target_speed, target_edge,
    target_lane, target_lane_pos, target_route_index, target_faster_than_vmax, uav_z, uav_lon, uav_lat
    (NaN lon/lat on networks without geo projection), d_3d, elevation and, per slot (None in the
    last row), abs_dalpha_3d, abs_dd_3d, disguise_3d, climb_rate_mps (:mod:`covert_sumo.terrain`). ``result.summary`` gains the run's facts: end_reason, sim_seconds, wall_s,
    real_time_factor (simulated seconds / wall seconds of the whole call, network loading and the
    oracle's recording run included), network, from_osm, route, route_length_m, ...
    """
    wall0 = time.perf_counter()
    cfg = config
    osm, net_path, net, route, route_aware = _prepare(cfg)
    sea_level = sea_level_altitude_m(cfg, net, route)  # refused before SUMO starts
    conn = connection if connection is not None else _default_connection(cfg.gui)
    recorded = None
    if cfg.predictor == "oracle":
        recorded = _Session(conn, cfg, net, net_path, route, route_aware, gui=False).run(None)
        predictor: Any = OraclePredictor(np.array(recorded.poses))
    elif cfg.predictor == "constant-velocity":
        predictor = ConstantVelocityPredictor(cfg.limits.slot_s, cfg.prediction_base_m, cfg.prediction_growth_m_per_slot)
    else:
        predictor = route_aware
    planner = make_planner(cfg.planner, cfg.limits, cfg.disguise, cfg.planner_config, cfg.seed)
    horizon = cfg.planner_config.horizon_slots + cfg.planner_config.lookahead_slots

    def make_tracker(start: UavState) -> CovertTracker:
        return SumoTracker(planner, predictor, cfg.shape, start, horizon, cfg.replan,
                           deviation_share=cfg.replan_deviation_share, signal_trigger=cfg.replan_on_signal_change)

    drive = _Session(conn, cfg, net, net_path, route, route_aware, gui=cfg.gui).run(make_tracker)
    if (len(drive.poses) < 2 or drive.tracker is None or drive.start is None) and drive.end_reason == "sumo-died":
        raise SimulationError(f"{drive.end_detail} before the mission had two observations of the target; "
                              "nothing to keep (expected SUMO to keep running)")
    if len(drive.poses) < 2 or drive.tracker is None or drive.start is None:
        raise RouteError(f"route {route[0]!r} ... {route[-1]!r}: the target was observed for {len(drive.poses)} "
                         "slot(s) only; expected a route that takes at least two slots to drive")
    target_pose = np.array(drive.poses)
    result = finish_mission(target_pose, drive.start, drive.decisions, cfg.limits, cfg.disguise, cfg.shape,
                            drive.tracker.recovery_replans)
    wall_s = time.perf_counter() - wall0
    columns = dict(drive.columns)
    target_z = np.array(columns["target_z"])
    uav_z = uav_altitudes(target_z, cfg.altitude_mode, cfg.limits.altitude_m,
                          sea_level if sea_level is not None else math.nan)
    view = view_metrics(np.column_stack([result.uav_pose[:, :2], uav_z]), np.column_stack([target_pose[:, :2], target_z]),
                        target_pose[:, 2], np.array(columns["target_pitch"]), cfg.eta, cfg.limits.slot_s)
    columns["uav_z"] = uav_z.tolist()
    columns.update(d_3d=view.slant_m.tolist(), elevation=view.elevation_rad.tolist())
    for name in ("abs_dalpha_3d", "abs_dd_3d", "disguise_3d", "climb_rate_mps"):  # per slot: none after the last pose
        columns[name] = [*getattr(view, name).tolist(), None]
    columns["uav_lon"] = [ll[0] for ll in drive.uav_lonlat]
    columns["uav_lat"] = [ll[1] for ll in drive.uav_lonlat]
    k_slots = len(drive.decisions)
    deviation = None
    if recorded is not None:
        n = min(len(recorded.poses), len(drive.poses))
        deviation = float(np.max(np.hypot(*(np.array(recorded.poses)[:n, :2] - target_pose[:n, :2]).T)))
        if len(recorded.poses) != len(drive.poses):
            deviation = math.inf
    speeds = np.array(columns["target_speed"])
    columns["target_faster_than_vmax"] = [bool(v > cfg.limits.v_max) for v in speeds]
    run_info: dict[str, Any] = {
        "end_reason": drive.end_reason,
        "end_detail": drive.end_detail or _END_DETAILS.get(drive.end_reason, ""),
        "interrupted": drive.end_reason in ("teleported", "removed", "sumo-died"),
        "target_faster_than_vmax_slots": int(np.sum(speeds[:-1] > cfg.limits.v_max)),
        "sim_seconds": k_slots * cfg.limits.slot_s,
        "wall_s": wall_s,
        "real_time_factor": (k_slots * cfg.limits.slot_s) / wall_s if wall_s > 0 else math.inf,
        "network": net_path,
        "from_osm": osm is not None or network_is_from_osm(net_path),
        "route_label": cfg.route_label,
        "route": list(route),
        "route_length_m": route_aware.route_length_m,
        "planner": cfg.planner,
        "predictor": cfg.predictor,
        "prediction_speed_model": cfg.prediction_speed_model if cfg.predictor == "route-aware" else None,
        "prediction_signal_timing": (cfg.predictor == "route-aware" and cfg.prediction_speed_model == "driver"
                                     and cfg.prediction_signal_timing),
        "replan_mode": cfg.replan,
        "seed": cfg.seed,
        "lambda": cfg.lam,
        "target_nominal_speed_mps": drive.nominal_speed_mps,
        "target_stopped_slots": int(np.sum(speeds[:-1] < STOPPED_SPEED_MPS)),
        "background_vehicles": drive.background,
        "predictor_fallbacks": route_aware.fallbacks if predictor is route_aware else 0,
        "oracle_max_track_deviation_m": deviation,
        "first_time_s": columns["time_s"][0],
        "altitude_mode": cfg.altitude_mode,
        "altitude_m": cfg.limits.altitude_m if cfg.altitude_mode == "above-target" else None,
        "altitude_asl_m": sea_level,
        **view_summary(view, int(result.summary["approach_slots"]), cfg.limits.slot_s, RotorcraftModel().weight_n),
    }
    result = dataclasses.replace(result, summary={**result.summary, **run_info})
    return result, columns
