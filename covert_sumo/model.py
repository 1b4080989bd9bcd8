"""The mission model: one tree of frozen, declared sections that every entry point takes.

::

    Mission
      seed                      SUMO --seed, background traffic, randomised planners
      uav        UavLimits      vehicle model, slot, v_min, Vmax, Wmax, height   [uav]       (alias [limits])
      disguise   Disguise       eta, lambda                                     [disguise]
      zone       ZoneShape      R1, R2, mu                                      [zone]
      planner    PlannerChoice  name + that planner's own parameters            [planner]   (alias [planner_config])
      prediction PredictionChoice name + that predictor's own parameters        [prediction]
      replanning Replanning     mode, deviation share, signal-change trigger    [replanning]
      altitude   Altitude       above-target | sea-level, sea-level altitude    [altitude]
      wind       Wind           steady wind, Dryden turbulence level            [wind]
      control    Control        exact flight or a tracking controller, noise    [control]
      team       Team           UAVs, separation, hysteresis, starts, relays    [team]
      sim        Simulation     map, route, traffic, GUI (SUMO missions only)   [sim]
      road       SyntheticRoad  a synthetic road and its duration (no SUMO)     [road]

The field names are the TOML keys (``lambda`` is the one exception, the key of
``Disguise.lam``); the dotted path of a value (``disguise.lambda``, ``planner.grid_radial``,
``prediction.speed_model``, ``sim.route``) is its name in a scenario's ``[run]``/``[grid]`` and,
with dashes, its command-line flag (:mod:`covert_sumo.flags`). The keys of earlier versions
(``lambda``, ``eta``, ``planner``, ``predictor``, ``prediction_*``, ``replan*``, ``altitude_*``,
the map keys at top level, ``road``/``slots``, ``[planner_config]``, ``[limits]``) are accepted as
documented aliases, all in :data:`ALIASES`. Where an alias names a parameter that the chosen
predictor does not have (``prediction_signal_timing`` with the oracle), it is ignored, as before;
the new-style keys are strict.

Defaults live in the declarations, once. The predictor's default depends on the world: where
SUMO drives the target the ``route-aware`` predictor, on a synthetic road the true track
(``oracle``, the paper's perfect prediction): :func:`default_predictor`.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import datetime
from typing import Any, ClassVar

from .config import Disguise, PlannerConfig, UavLimits
from .control import MAX_ZONE_MARGIN_M, Control
from .errors import ConfigError
from .params import Section, build, fields_of, merge, nest, param, section, to_dict
from .planners import PLANNERS
from .prediction import PREDICTORS, ROAD_MAP, UncertaintyParams
from .registry import Registry
from .team.params import ZONE_BLIND_PLANNERS, Team
from .terrain import ALTITUDE_MODES, DEFAULT_ALTITUDE_MODE
from .vehicles import DEFAULT_VEHICLE, vehicle, vehicle_names
from .wind import Wind
from .zones import ZoneShape

REPLAN_MODES = ("horizon", "receding")
DEFAULT_DEVIATION_SHARE = 0.25  # see covert_sumo.sim.tracking
SEED_LIMIT = 2 ** 31
MIN_ASL_M, MAX_ASL_M = -500.0, 10_000.0  # sea-level altitude [m]
MAX_MISSION_SLOTS = 86_400  # [slots]: a day of 1-s slots
MAX_BACKGROUND_TRAFFIC = 10_000  # [cars]
# The DP buckets candidates in cells of a quarter of the one-slot reach v_max * slot_s: a zone of
# R2 = 400 reaches has (8 * 400)^2 = 10 million cells (80 MB); the default zone has 4 reaches.
MAX_ZONE_TO_REACH = 400
DEFAULT_ROUTE = "helsinki-1"  # the default mission's route (covert_sumo.sim.routes.KNOWN_ROUTES)
DEFAULT_GUI_DELAY_MS = 100.0  # sumo-gui delay per step [ms]: a 1 s slot shown in 0.1 s
DEFAULT_START_TIME = "2000-01-01T00:00:00+00:00"  # SUMO time 0 in the exports: fixed, so bytes repeat


def default_predictor(has_sim: bool) -> str:
    """The predictor of a mission that names none: route-aware where SUMO drives, the true track elsewhere."""
    return "route-aware" if has_sim else "oracle"


@dataclass(frozen=True)
class Choice(Section):
    """A plug-in chosen by name, with the parameters of that plug-in (``params``, its own dataclass).

    In TOML the name and the parameters share one table: ``[planner] name = "heading"`` and
    ``grid_radial = 16``; in paths ``planner.name`` and ``planner.grid_radial``.
    """

    registry: ClassVar[Registry[Any]]
    name: str = ""
    params: Section | None = None  # None: the plug-in's defaults

    def check(self) -> None:
        """The name is registered and ``params`` are that plug-in's parameters (defaults filled in)."""
        if not self.name:
            return  # resolved by the Mission (default_predictor)
        entry = self.registry.get(self.name)
        if self.params is None:
            object.__setattr__(self, "params", entry.params())
        elif not isinstance(self.params, entry.params):
            raise ConfigError(f"{self.registry.what} {self.name!r}: its parameters are a {entry.params.__name__}, "
                              f"got a {type(self.params).__name__}")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str) -> Choice:
        """``{"name": ..., <parameter keys>}``; errors name ``where`` and the key."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: {data!r} must be a table with a name and that {cls.registry.what}'s keys")
        name = data.get("name", cls.name)
        if not isinstance(name, str):
            raise ConfigError(f"{where}: name = {name!r}: accepted are {', '.join(cls.registry.names())}")
        if not name:
            return cls()
        try:
            entry = cls.registry.get(name)
        except ConfigError as exc:
            raise ConfigError(f"{where}: name = {name!r}: {str(exc).split(': ', 1)[1]}") from None
        params = build(entry.params, {k: v for k, v in data.items() if k != "name"}, f"{where} ({cls.registry.what} "
                       f"{name})")
        return cls(name, params)

    @property
    def options(self) -> Section:
        """The plug-in's parameters (filled in when the choice is built)."""
        if self.params is None:
            raise ConfigError(f"{self.registry.what}: no name given; accepted are {', '.join(self.registry.names())}")
        return self.params

    def to_mapping(self) -> dict[str, Any]:
        """``{"name": ..., **params}``."""
        return {"name": self.name, **(self.params.to_mapping() if self.params is not None else {})}


@dataclass(frozen=True)
class PlannerChoice(Choice):
    """The planner (a :data:`~covert_sumo.planners.PLANNERS` entry) and its parameters."""

    registry: ClassVar[Registry[Any]] = PLANNERS
    name: str = param("heading", flag="--planner", help="planner", choices=PLANNERS.names)


@dataclass(frozen=True)
class PredictionChoice(Choice):
    """The target predictor (a :data:`~covert_sumo.prediction.PREDICTORS` entry) and its parameters."""

    registry: ClassVar[Registry[Any]] = PREDICTORS
    name: str = param("", flag="--predictor", help="target predictor (default: route-aware with SUMO, oracle on "
                      "synthetic roads)")


@dataclass(frozen=True)
class Replanning(Section):
    """When the online loop replans besides the core rules.

    See :mod:`covert_sumo.mission` and :mod:`covert_sumo.sim.tracking`.
    """

    mode: str = param("horizon", flag="--replan", choices=REPLAN_MODES,
                      help="replan when the plan runs out (horizon) or every slot (receding)")
    deviation_share: float = param(DEFAULT_DEVIATION_SHARE, gt=0.0,
                                   help="replan when the target is off its predicted pose by this share of e_k "
                                        "(1 or more: only the left-prediction rule)")
    on_signal_change: bool = param(True, help="replan when the nearest traffic light ahead changes between stop and go")


@dataclass(frozen=True)
class Altitude(Section):
    """The UAV's altitude policy (:mod:`covert_sumo.terrain`); the planner itself is horizontal."""

    mode: str = param(DEFAULT_ALTITUDE_MODE, flag="--altitude-mode", choices=ALTITUDE_MODES,
                      help="above-target (uav.altitude_m above the target, following the terrain) or sea-level")
    asl_m: float | None = param(None, unit="m", ge=MIN_ASL_M, le=MAX_ASL_M, flag="--altitude-asl-m",
                                help="sea-level mode: the UAV's altitude (default altitude_m above the route's start; "
                                     "from the Dead Sea shore, -500 m, to 10 km, above which no UAV flies)")

    def check(self) -> None:
        """A sea-level altitude only in sea-level mode."""
        if self.asl_m is not None and self.mode != "sea-level":
            raise ConfigError(f"asl_m = {self.asl_m!r} with mode = {self.mode!r}: accepted only with "
                              "mode = 'sea-level'")


@dataclass(frozen=True)
class Simulation(Section):
    """The SUMO part of a mission: the map, the target's route and traffic, the GUI."""

    osm: str | None = param(None, flag="--osm", help="OSM extract (.osm, .osm.gz, .osm.bz2, .osm.pbf)")
    net: str | None = param(None, flag="--net", help="ready SUMO network (.net.xml) instead of osm")
    heightmap: str | None = param(None, flag="--heightmap",
                                  help="GeoTIFF elevation model [m] (WGS 84 lon/lat) giving the roads of osm their z")
    route: str | tuple[str, ...] | None = param(
        None, flag="--route",
        help=f"auto | EDGE,EDGE,... | known route name (default {DEFAULT_ROUTE} on the shipped extract; "
             "auto with osm or net)")
    slots_to_finish: int | None = param(None, ge=1, le=MAX_MISSION_SLOTS, unit="slots", flag="--slots-to-finish",
                                        help="drive the route at the constant nominal speed that covers it in N slots "
                                             "(up to a day of 1-s slots: beyond, the target hardly moves)")
    background_traffic: int = param(0, ge=0, le=MAX_BACKGROUND_TRAFFIC, flag="--background-traffic",
                                    help="other cars on random routes (up to 10,000: a city's rush hour)")
    gui: bool = param(False, flag="--gui", help="show the mission in sumo-gui, the view following the target (the UAV, "
                                               "its zone, planned path and predicted zones drawn)")
    gui_delay_ms: float = param(DEFAULT_GUI_DELAY_MS, ge=0.0, le=60_000.0, unit="ms", flag="--gui-delay",
                                help="sumo-gui's delay per simulation step, so a mission can be watched (at most a "
                                     "minute a step)")
    gui_quit: bool = param(False, flag="--gui-quit",
                           help="close sumo-gui when the mission ends (default: it stays open)")
    start_time: str = param(DEFAULT_START_TIME, flag="--start-time",
                            help="wall-clock time of SUMO time 0 (ISO 8601 text, quoted in TOML; UTC unless an offset "
                                 "is given) for the times in GPX, KML and GeoJSON: the same inputs give the same bytes")
    max_slots: int = param(3600, ge=1, le=MAX_MISSION_SLOTS, unit="slots", flag="--max-slots",
                           help="safety bound on the mission length (up to a day of 1-s slots, one steps.csv row each)")
    cache_dir: str | None = param(None, flag="--cache-dir",
                                  help="network cache folder (default: covert_sumo.settings.cache_dir(), "
                                       "networks/.cache in a checkout)")

    def check(self) -> None:
        """At most one map source; a heightmap only with an OSM extract; the route's default filled in."""
        if self.osm is not None and self.net is not None:
            raise ConfigError(f"osm = {self.osm!r}, net = {self.net!r}: give at most one of them")
        if self.heightmap is not None and self.net is not None:
            raise ConfigError(f"heightmap = {self.heightmap!r} with net = {self.net!r}: a heightmap gives the roads "
                              "their elevation while the network is built; accepted with osm (an OSM extract)")
        try:
            datetime.fromisoformat(self.start_time)
        except ValueError:
            raise ConfigError(f"start_time = {self.start_time!r}: accepted is an ISO 8601 date and time such as "
                              f"{DEFAULT_START_TIME!r}") from None
        if self.route is None:  # auto on a given map, the default route on the shipped one
            object.__setattr__(self, "route", "auto" if (self.osm or self.net) else DEFAULT_ROUTE)


@dataclass(frozen=True)
class SyntheticRoad(Section):
    """A synthetic road (no SUMO) driven at constant speed (:mod:`covert_sumo.roads`)."""

    name: str = param("road1", flag="--road", help="straight, road1..road3, turn90, or a [roads.NAME] of a scenario")
    slots: int = param(90, ge=1, unit="slots", flag="--slots",
                       help="slots the target takes to cover the road (its speed)")


@dataclass(frozen=True)
class Mission(Section):
    """One mission: what the UAV is, how it plans and predicts, and the world it flies in (module docstring)."""

    seed: int = param(1, ge=0, lt=SEED_LIMIT, flag="--seed", help="SUMO and planner seed")
    uav: UavLimits = section(UavLimits, help="the UAV's limits and flight height")
    disguise: Disguise = section(Disguise)
    zone: ZoneShape = section(ZoneShape)
    planner: PlannerChoice = section(PlannerChoice)
    prediction: PredictionChoice = section(PredictionChoice)
    replanning: Replanning = section(Replanning)
    altitude: Altitude = section(Altitude)
    wind: Wind = section(Wind, help="steady wind and turbulence (covert_sumo.wind)")
    control: Control = section(Control, help="how the plan is flown and sensed (covert_sumo.control)")
    team: Team = section(Team, help="a team of UAVs (covert_sumo.team)")
    sim: Simulation | None = param(None)
    road: SyntheticRoad | None = param(None)

    def check(self) -> None:
        """One world at most; the predictor resolved; its first slot's uncertainty leaves a zone; a wind below Vmax.

        Turbulence and navigation noise need ``control.mode = "tracking"``.
        """
        if self.sim is not None and self.road is not None:
            raise ConfigError("sim and road: a mission runs in SUMO ([sim]) or on a synthetic road ([road]), "
                              "not both")
        if not self.prediction.name:
            object.__setattr__(self, "prediction", PredictionChoice(default_predictor(self.sim is not None)))
        if self.sim is None and ROAD_MAP in PREDICTORS.get(self.prediction.name).needs:
            usable = [n for n in PREDICTORS.names() if ROAD_MAP not in PREDICTORS.get(n).needs]
            raise ConfigError(f"predictor = {self.prediction.name!r} needs a SUMO road network, which a synthetic road "
                              f"does not have; accepted here are {', '.join(usable)}")
        params = self.prediction.params
        if isinstance(params, UncertaintyParams):
            params.check_zone(self.zone)
        # every UAV's limits, flown or not (one fleet across a grid over team.uavs)
        for n in range(max(self.team.uavs, len(self.team.uav) + 1)):
            limits, key = self.uav_limits(n), "v_max" if n else "uav.v_max"  # an entry's errors are prefixed
            try:
                self.wind.check_wind(limits.v_max, key)
                if isinstance(self.planner.params, PlannerConfig):
                    self.planner.params.planning_limits(limits)  # the margins leave a speed band
                self._check_reach(limits, key)
            except ConfigError as exc:
                raise ConfigError(f"[[team.uav]] #{n}: {exc}" if n else str(exc)) from None
        self.control.check_with(self.wind)
        self._check_team()

    def _check_team(self) -> None:
        """A team plans with a planner that keeps to its zones; its UAVs start the planning separation apart.

        (:mod:`covert_sumo.team.separation`).
        """
        team = self.team
        if team.routes and self.sim is None:
            raise ConfigError(f"team.routes = {list(team.routes)!r} on a synthetic road: the routes are a SUMO "
                              "network's; accepted is no team.routes here, or a SUMO mission ([sim] section)")
        if team.targets > 1 and self.sim is None:
            raise ConfigError(f"team.targets = {team.targets} on a synthetic road: several targets are SUMO vehicles; "
                              "accepted is team.targets = 1 here, or a SUMO mission ([sim] section)")
        if (team.uavs > 1 or team.targets > 1) and self.planner.name in ZONE_BLIND_PLANNERS:
            usable = [n for n in PLANNERS.names() if n not in ZONE_BLIND_PLANNERS]
            raise ConfigError(f"planner = {self.planner.name!r} with team.uavs = {team.uavs}: the baselines fly "
                              "towards points outside the zones they are given, so they keep no separation between "
                              f"UAVs; accepted are {', '.join(usable)} (or team.uavs = team.targets = 1)")
        if team.layered and team.layer_spacing_m < team.separation_m:
            raise ConfigError(f"team.layer_spacing_m = {team.layer_spacing_m:g} m with team.separation_m = "
                              f"{team.separation_m:g} m: layers closer than the separation do not separate the UAVs; "
                              "accepted is layer_spacing_m = 0 (one altitude, horizontal separation) or "
                              f"layer_spacing_m >= {team.separation_m:g}")
        margin = self.control.planning_margin_m + team.zone_margin_m
        if team.uavs > 1 and margin > MAX_ZONE_MARGIN_M:
            raise ConfigError(f"team.zone_margin_m = {team.zone_margin_m:g} m with control.zone_margin_m = "
                              f"{self.control.planning_margin_m:g} m: a team's UAVs plan in zones shrunk by both, "
                              f"{margin:g} m, more than the {MAX_ZONE_MARGIN_M:g} m that leave a zone; accepted is "
                              f"team.zone_margin_m <= {MAX_ZONE_MARGIN_M - self.control.planning_margin_m:g}")
        if team.uavs > 1 and not team.layered:
            self._check_starts()

    def _check_starts(self) -> None:
        """Without layers, every two UAVs start at least the planning disc radius apart.

        The radius is the separation plus one slot at the team's largest Vmax
        (:func:`covert_sumo.team.separation.planning_radius_m`).
        """
        team = self.team
        fastest = max(limits.v_max for limits in self.team_limits())
        least = team.separation_m + fastest * self.uav.slot_s
        offsets = team.start_offsets_m()
        placed = {n for n, e in enumerate(team.uav, start=1) if e.start_left_m is not None or e.start_forward_m}
        for a, b in itertools.combinations(range(team.uavs), 2):
            gap = math.dist(offsets[a][:2], offsets[b][:2])
            if gap >= least:
                continue
            if not {a, b} & placed:
                raise ConfigError(f"team.start_spacing_m = {team.start_spacing_m:g} m with team.separation_m = "
                                  f"{team.separation_m:g} m: the UAVs would start closer than the separation their "
                                  "plans keep; accepted is start_spacing_m >= separation_m + v_max * uav.slot_s = "
                                  f"{least:g} m (v_max the team's largest)")
            moved, other = (b, a) if b in placed else (a, b)
            raise ConfigError(f"[[team.uav]] #{moved}: starts {gap:.3g} m from UAV {other} (start_forward_m, "
                              f"start_left_m); accepted is at least team.separation_m + v_max * uav.slot_s = "
                              f"{least:g} m apart (v_max the team's largest)")

    def uav_limits(self, n: int = 0) -> UavLimits:
        """UAV n's limits: ``[uav]`` for UAV 0 and the UAVs past ``[[team.uav]]``, else that entry's over them.

        An entry with another vehicle model than ``[uav]``'s starts from that model's default
        limits (:mod:`covert_sumo.vehicles`); the slot and flight height are ``[uav]``'s.
        """
        if n == 0 or n > len(self.team.uav):
            return self.uav
        entry = self.team.uav[n - 1]
        data: dict[str, Any] = to_dict(self.uav)
        if entry.model is not None and entry.model != self.uav.model:
            data.update(vehicle(entry.model).default_limits(), model=entry.model)
        data.update({k: v for k, v in (("v_min", entry.v_min), ("v_max", entry.v_max), ("w_max", entry.w_max))
                     if v is not None})
        return build(UavLimits, data, f"[[team.uav]] #{n}")

    def team_limits(self) -> list[UavLimits]:
        """Every UAV's limits (UAV 0 first; one entry without a team)."""
        return [self.uav_limits(n) for n in range(self.team.uavs)]

    def fastest_v_max(self) -> float:
        """[m/s] the largest Vmax of the team's UAVs (UAV 0's without a team): the targets some UAV can follow."""
        return max(limits.v_max for limits in self.team_limits())

    def fastest_v_max_name(self) -> str:
        """What :meth:`fastest_v_max` is, for messages: the UAV's v_max, or the team's largest."""
        return "the UAV's v_max" if self.team.uavs == 1 else "the team's largest v_max"

    def _check_reach(self, limits: UavLimits, v_max_key: str = "uav.v_max") -> None:
        """The zone is at most :data:`MAX_ZONE_TO_REACH` one-slot reaches across (the DP's search grid fits)."""
        reach_m = limits.v_max * limits.slot_s
        if self.zone.r2_m > MAX_ZONE_TO_REACH * reach_m:
            slot_s = self.zone.r2_m / (MAX_ZONE_TO_REACH * limits.v_max)
            raise ConfigError(
                f"zone.r2_m = {self.zone.r2_m:g} m with {v_max_key} * uav.slot_s = {reach_m:g} m flown per slot: the "
                f"planner's search grid (cells of a quarter of that) would not fit in memory; accepted is r2_m <= "
                f"{MAX_ZONE_TO_REACH} * v_max * slot_s, here slot_s >= {slot_s:.3g} s or r2_m <= "
                f"{MAX_ZONE_TO_REACH * reach_m:g} m")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], where: str) -> Mission:
        """A mission from TOML-style ``data`` (aliases resolved first, see :func:`normalise`)."""
        nested, legacy = normalise(data, where)
        try:
            return cls._build(nested, legacy, where)
        except ConfigError as exc:
            raise ConfigError(_as_given(str(exc), [key for key in data if key in ALIASES])) from None

    @classmethod
    def _build(cls, nested: dict[str, Any], legacy: set[str], where: str) -> Mission:
        has_sim = nested.get("sim") is not None
        prediction = nested.get("prediction")
        if isinstance(prediction, Mapping):
            name = prediction.get("name") or default_predictor(has_sim)
            entry = PREDICTORS.get(name) if isinstance(name, str) and name in PREDICTORS else None
            if entry is not None:  # aliases of parameters this predictor does not have are ignored, as before
                keys = {info.key for info in fields_of(entry.params)}
                prediction = {k: v for k, v in prediction.items() if k == "name" or k in keys or k not in legacy}
            nested["prediction"] = {**prediction, "name": name}
        uav = nested.get("uav")
        model = uav.get("model", DEFAULT_VEHICLE) if isinstance(uav, Mapping) else DEFAULT_VEHICLE
        if isinstance(model, str) and model in vehicle_names():  # the vehicle model's limits where none are given
            nested["uav"] = {**vehicle(model).default_limits(), **(uav if isinstance(uav, Mapping) else {})}
        return build(cls, nested, where)


# Old key (top level of a run TOML or scenario) -> dotted path in the mission model.
ALIASES: dict[str, str] = {
    "lambda": "disguise.lambda", "eta": "disguise.eta", "planner_config": "planner", "limits": "uav",
    "planner": "planner.name", "predictor": "prediction.name",
    "prediction_base_m": "prediction.base_m", "prediction_growth_m_per_slot": "prediction.growth_m_per_slot",
    "prediction_heading_uncertainty_rad": "prediction.heading_uncertainty_rad",
    "prediction_speed_model": "prediction.speed_model", "prediction_heading_spread": "prediction.heading_spread",
    "prediction_signal_timing": "prediction.signal_timing",
    "replan": "replanning.mode", "replan_deviation_share": "replanning.deviation_share",
    "replan_on_signal_change": "replanning.on_signal_change",
    "altitude_mode": "altitude.mode", "altitude_asl_m": "altitude.asl_m",
    **{key: f"sim.{key}" for key in ("osm", "net", "heightmap", "route", "slots_to_finish", "background_traffic",
                                     "gui", "max_slots", "cache_dir")},
    "road": "road.name", "slots": "road.slots",
}


def _as_given(text: str, aliases: list[str]) -> str:
    """An error message with the keys named as the file gave them (``[limits]``, ``prediction_base_m = ...``)."""
    choice = r"(?: \((?:planner|predictor) [^)]*\))?"
    fields: dict[str, dict[str, str]] = {}  # section -> field -> alias
    for key in aliases:
        section, _, field = path_of(key).partition(".")
        if field:
            fields.setdefault(section, {})[field] = key
        else:  # a table alias: [limits] for [uav]
            text = re.sub(rf"\[{section}\]{choice}", f"[{key}]", text)
    for section in fields:  # a file in the old keys: every old key of that section named the old way
        names = {path.split(".", 1)[1]: key for key, path in ALIASES.items() if path.startswith(section + ".")}
        marker = re.search(rf" ?\[{section}\]{choice}: ", text)
        if marker is None:
            continue
        rest = text[marker.end():]
        if any(re.search(rf"(?<![\w.]){field} = ", rest) for field in names):
            for field, key in names.items():
                rest = re.sub(rf"(?<![\w.]){field} = ", f"{key} = ", rest)
            text = f"{text[:marker.start()]}: {rest}"
    for key in aliases:  # a dotted path in a message across sections (e1 = prediction.base_m + ...)
        if "." in path_of(key):
            text = re.sub(rf"(?<![\w.]){re.escape(path_of(key))}(?![\w])", key, text)
    return text


def path_of(key: str) -> str:
    """The dotted path of a key: itself, or what its alias stands for."""
    return ALIASES.get(key, key)


def normalise(data: Mapping[str, Any], where: str) -> tuple[dict[str, Any], set[str]]:
    """``data`` with every alias moved to its path, and the parameter keys that came from aliases.

    A value given both under its alias and under its path is refused (one line naming both).
    """
    out: dict[str, Any] = {}
    legacy: set[str] = set()
    seen: dict[str, str] = {}
    for key, value in data.items():
        path = _key_path(key, value)  # [planner] is the table, planner = "x" the alias of planner.name
        if isinstance(value, Mapping) and value and "." not in path:  # a table: key by key, so both forms meet
            pieces = {f"{path}.{k}": (v, f"[{key}] {k}") for k, v in value.items()}
        else:
            pieces = {path: (value, key)}
        for p, (v, given_as) in pieces.items():
            earlier = seen.get(p)
            if earlier is not None:
                raise ConfigError(f"{where}: {earlier} and {given_as} both set {p}; give it once")
            seen[p] = given_as
            if key in ALIASES and p.startswith("prediction."):
                legacy.add(p.split(".", 1)[1])
            out = merge(out, nest(p, v)) if "." in p else merge(out, {p: v})
    return out, legacy


def _key_path(key: str, value: Any) -> str:
    """The path a key of a file stands for: a section table itself, else its alias's path or itself."""
    sections = {info.key for info in fields_of(Mission) if info.section_type is not None}
    return key if key in sections and (value is None or isinstance(value, Mapping)) else path_of(key)


def _drop(data: Mapping[str, Any], path: str) -> dict[str, Any]:
    """``data`` without the value at dotted ``path`` (tables copied, not changed)."""
    head, _, rest = path.partition(".")
    out = dict(data)
    if not rest:
        out.pop(head, None)
    elif isinstance(out.get(head), Mapping):
        out[head] = _drop(out[head], rest)
    return out


def override(data: Mapping[str, Any], key: str, value: Any) -> dict[str, Any]:
    """``data`` (keys as a file writes them, aliases too) with ``key`` (a path or an alias) set over what it had.

    An alias stays an alias (so messages name it as given, and it is ignored where the chosen
    predictor lacks it, see :func:`normalise`); a dotted path is set in its table.
    """
    path = path_of(key)
    head, _, rest = path.partition(".")
    out = _drop({k: v for k, v in data.items() if _key_path(k, v) != path}, path)
    for k, v in list(out.items()):  # the same value inside a table alias ([limits] v_max for uav.v_max)
        if k in ALIASES and path_of(k) == head and isinstance(v, Mapping) and rest:
            out[k] = _drop(v, rest)
    if head in ("planner", "road") and isinstance(out.get(head), str):  # planner = "x" then planner.beam: one table
        out[head] = {"name": out[head]}
    if rest == "name" and head in ("planner", "prediction"):
        out = _keep_parameters_of(out, head, value)
    if path == "uav.model":
        out = _drop_vehicle_defaults(out, _vehicle_of(data), value)
    if key in ALIASES and "." in path and _key_path(key, {}) != key:  # not planner = "x", which names a table too
        out[key] = value
        return out
    return merge(out, nest(path, value))


def _uav_tables(data: Mapping[str, Any]) -> list[str]:
    """The keys of ``data`` that hold the ``[uav]`` table (or its alias ``[limits]``)."""
    return [k for k, v in data.items() if isinstance(v, Mapping) and path_of(k) == "uav"]


def _vehicle_of(data: Mapping[str, Any]) -> Any:
    """The vehicle model ``data`` names (the default if none)."""
    return next((data[k]["model"] for k in _uav_tables(data) if "model" in data[k]), DEFAULT_VEHICLE)


def _drop_vehicle_defaults(data: dict[str, Any], old: Any, model: Any) -> dict[str, Any]:
    """``data`` whose vehicle model changes from ``old`` to ``model``: the limits still at ``old``'s defaults dropped.

    So a flag or grid value ``uav.model = "fixed-wing"`` on a multicopter mission gets the
    fixed-wing's v_min, Vmax and Wmax, while limits the file set to other values stay.
    """
    tables = _uav_tables(data)
    if old == model or not isinstance(old, str) or old not in vehicle_names():
        return data
    defaults = vehicle(old).default_limits()
    out = dict(data)
    for k in tables:
        out[k] = {p: x for p, x in data[k].items() if not (p in defaults and x == defaults[p])}
    return out


def _keep_parameters_of(data: dict[str, Any], section: str, name: Any) -> dict[str, Any]:
    """``data`` where ``section`` names another plug-in than ``name``: only the parameters ``name`` has too.

    A flag or grid value that chooses another planner or predictor than the file's keeps the file's
    values that the new one also has (e.g. ``[planner] beam`` for any DP) and drops those that only
    other plug-ins have; a key no plug-in has stays, and is refused when the mission is built.
    """
    registry = PLANNERS if section == "planner" else PREDICTORS
    if not (isinstance(name, str) and name in registry):
        return data  # refused when the mission is built, naming the accepted ones
    keys = {info.key for info in fields_of(registry.get(name).params)}
    others = {info.key for n in registry.names() for info in fields_of(registry.get(n).params)} - keys
    out = dict(data)
    for k, v in data.items():
        if isinstance(v, Mapping) and (_key_path(k, v) == section or (k in ALIASES and path_of(k) == section)):
            out[k] = {p: x for p, x in v.items() if p not in others}
    return out


def mission_dict(mission: Mission) -> dict[str, Any]:
    """The JSON-ready form of a mission (TOML keys, nested; loading it gives the same mission)."""
    data: dict[str, Any] = to_dict(mission)
    return data


def with_values(mission: Mission, values: Mapping[str, Any], where: str) -> Mission:
    """``mission`` with the dotted paths (or aliases) in ``values`` set (e.g. ``{"disguise.lambda": 10}``)."""
    data = mission_dict(mission)
    for key, value in model_first(values):
        value = to_dict(value) if isinstance(value, Section) else value
        path = path_of(key)
        if isinstance(value, Mapping) and "." not in path:  # a table (or a table alias): key by key
            if "name" in value:
                data = override(data, f"{path}.name", value["name"])
            for sub, v in value.items():
                if sub != "name":
                    data = override(data, f"{path}.{sub}", v)
        else:
            data = override(data, key, value)
    return Mission.from_mapping(data, where)


def model_first(values: Mapping[str, Any]) -> list[tuple[str, Any]]:
    """``values`` with ``uav.model`` first: a vehicle model's defaults never replace a limit given beside it."""
    return sorted(values.items(), key=lambda item: path_of(item[0]) != "uav.model")


def synthetic(road: str = "road1", slots: int = 90, values: Mapping[str, Any] | None = None) -> Mission:
    """A synthetic-road mission with the dotted paths (or aliases) in ``values`` set."""
    return with_values(Mission(road=SyntheticRoad(road, slots)), values or {}, "synthetic mission")


def sumo(values: Mapping[str, Any] | None = None) -> Mission:
    """A SUMO mission (the default mission without ``values``) with the dotted paths (or aliases) in ``values`` set."""
    return with_values(Mission(sim=Simulation()), values or {}, "mission")


__all__ = ["ALIASES", "Altitude", "Choice", "Control", "Disguise", "Mission", "PlannerChoice", "PlannerConfig",
           "PredictionChoice", "Replanning", "Simulation", "SyntheticRoad", "Team", "UavLimits", "Wind", "ZoneShape",
           "default_predictor", "mission_dict", "model_first", "normalise", "override", "path_of", "sumo", "synthetic",
           "with_values"]
