"""Scenario files (``scenarios/*.toml``): a grid of missions, expanded into runs with stable keys.

A scenario declares what every run shares and which keys vary::

    [scenario]
    name = "paper-fig8"              # output folder name (default: the file's stem)
    kind = "synthetic"               # synthetic (numpy roads, no SUMO) | sumo (co-simulation)
    description = "..."
    group_by = ["road", "slots", "planner"]   # aggregate groups (default: every grid key but seed)

    [run]                            # values shared by every run
    lambda = 10.0

    [grid]                           # the runs are the Cartesian product of these lists
    road = ["road1", "road2", "road3"]
    slots = [60, 90, 120]
    planner = ["heading", "random"]
    seed = { start = 1, count = 100 }   # a range: start, count (, step)

    [planner_config]                 # covert_sumo.config.PlannerConfig keys, for every run
    [limits]                         # covert_sumo.config.UavLimits keys
    [zone]                           # covert_sumo.zones.ZoneShape keys (sumo runs only)
    [roads.road4]                    # hand-made road (synthetic runs only), see batch._roads
    points = [[-100, 0], [100, 0], [100, -200]]
    turn_radius_m = 15

``[[grid]]`` (an array of tables) declares several products whose union is the grid, e.g.
one seed for a deterministic planner and many for the random benchmark; in a grid block a
scalar is a one-value axis. Run keys:

- ``synthetic`` (:func:`covert_sumo.experiments.synthetic_mission`, perfect prediction, the
  paper's start p[0] = (60, 0), θ[0] = π): ``road`` (straight, road1..road3, turn90 or a
  ``[roads.NAME]``), ``slots`` (slots to cover the road, i.e. target speed), ``lambda``,
  ``planner``, ``seed``, ``replan``.
- ``sumo`` (:func:`covert_sumo.sim.cosim.run_mission`): the fields of
  :class:`~covert_sumo.sim.cosim.RunConfig` (``lambda`` for ``lam``) except ``gui``, ``out``,
  ``cache_dir`` and the tables; relative ``osm``/``net`` paths are relative to the scenario file.

Every value is checked when the file is loaded, before any run starts; unknown keys, bad
values, empty lists, duplicate runs and an empty grid raise :class:`ConfigError` naming the
file and the key.

Each run's key is a stable hash (:func:`config_hash`) of its fully resolved configuration
(defaults filled in, numbers compared as numbers, network files by content), so the same
mission always lands in the same folder, whichever scenario or machine declared it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import Disguise, PlannerConfig, UavLimits, from_dict
from ..errors import ConfigError, CovertSumoError, InputFileError
from ..mission import REPLAN_MODES
from ..planners import PLANNERS
from ..zones import ZoneShape
from ._roads import validate_road

SCHEMA_VERSION = 1  # part of every run key: bump when a run's meaning changes
KINDS = ("synthetic", "sumo")
TOP_KEYS = ("scenario", "run", "grid", "planner_config", "limits", "zone", "roads")
SCENARIO_KEYS = ("name", "kind", "description", "group_by")
PAPER_ROADS = ("straight", "road1", "road2", "road3", "turn90")
SYNTHETIC_DEFAULTS: dict[str, Any] = {"road": "road1", "slots": 90, "lambda": 5.0, "planner": "heading",
                                      "seed": 0, "replan": "horizon"}
_SUMO_EXCLUDED = ("gui", "out", "cache_dir", "planner_config", "limits", "shape")
RANGE_KEYS = ("start", "count", "step")


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def sumo_run_keys() -> dict[str, str]:
    """Scenario key -> RunConfig field for sumo runs."""
    from ..sim.cosim import RunConfig

    keys = {}
    for f in dataclasses.fields(RunConfig):
        if f.name not in _SUMO_EXCLUDED:
            keys["lambda" if f.name == "lam" else f.name] = f.name
    return keys


def canonical(value: Any) -> Any:
    """JSON-ready form used for hashing: sorted dicts, lists, every number as a float."""
    if isinstance(value, dict):
        return {str(k): canonical(v) for k, v in sorted(value.items(), key=lambda kv: str(kv[0]))}
    if isinstance(value, (list, tuple)):
        return [canonical(v) for v in value]
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        f = float(value)
        if not math.isfinite(f):
            return repr(f)
        return 0.0 if f == 0.0 else f
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"cannot hash a value of type {type(value).__name__}: {value!r}")


def config_hash(identity: dict[str, Any]) -> str:
    """16 hex digits of SHA-256 over the canonical JSON of ``identity`` (stable across runs and machines)."""
    text = json.dumps(canonical(identity), sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()[:16]


def file_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes (network files are keyed by content, not by where they lie)."""
    h = hashlib.sha256()
    with open(path, "rb") as stream:
        for chunk in iter(lambda: stream.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One run of a scenario: its key, kind, grid labels and resolved configuration (what a worker runs)."""

    key: str  # config_hash of the run's identity
    kind: str  # synthetic | sumo
    labels: dict[str, Any]  # values of the grid keys for this run
    config: dict[str, Any]  # resolved configuration, JSON-ready

    def payload(self, scenario: str) -> dict[str, Any]:
        """Picklable, JSON-ready description sent to a worker."""
        return {"key": self.key, "kind": self.kind, "labels": dict(self.labels), "config": self.config,
                "scenario": scenario}


@dataclass(frozen=True, eq=False)
class Scenario:
    """A loaded scenario file and its expanded grid."""

    name: str
    path: Path
    kind: str
    description: str
    axes: tuple[str, ...]  # grid keys in file order
    group_by: tuple[str, ...]
    runs: tuple[RunSpec, ...]
    text: str = field(repr=False, default="")  # the file as read

    def __len__(self) -> int:
        return len(self.runs)


def _read(path: Path) -> tuple[str, dict[str, Any]]:
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{path}: scenario file not found; expected an existing TOML file "
                             "(e.g. scenarios/paper-fig6.toml)") from None
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); expected a TOML "
                             "scenario file") from None
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read scenario file ({exc.strerror or exc}); expected a readable "
                             "TOML file") from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc}); expected a scenario file as in scenarios/*.toml") from None


def _axis_values(where: str, key: str, value: Any) -> list[Any]:
    """A grid entry as its list of values: a list, a {start, count, step} range, or a scalar."""
    if isinstance(value, list):
        if not value:
            raise ConfigError(f"{where} {key} = []: empty list; accepted is a non-empty list of values")
        return list(value)
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(RANGE_KEYS))
        if unknown or "start" not in value or "count" not in value:
            raise ConfigError(f"{where} {key} = {value!r}: a range needs integer keys start and count "
                              f"(and optionally step); got {', '.join(unknown) or 'no count/start'}")
        start, count, step = value["start"], value["count"], value.get("step", 1)
        if not (_is_int(start) and _is_int(count) and _is_int(step) and step != 0):
            raise ConfigError(f"{where} {key} = {value!r}: accepted are integers start, count and step != 0")
        if count < 1:
            raise ConfigError(f"{where} {key} = {value!r}: count = {count}: empty range; accepted is count >= 1")
        return [start + i * step for i in range(count)]
    return [value]


def _table(cls: type, tables: dict[str, Any], name: str, path: Path) -> Any:
    """Dataclass ``cls`` from table [name]; errors name the file and the table."""
    where = f"{path} [{name}]"
    try:
        return from_dict(cls, tables.get(name, {}), where)
    except ConfigError as exc:
        text = str(exc)
        raise ConfigError(text if text.startswith(where) else f"{where}: {text}") from None


class _Resolver:
    """Turns the run keys of one run into its resolved configuration and identity."""

    def __init__(self, path: Path, kind: str, tables: dict[str, Any], roads: dict[str, dict[str, Any]]) -> None:
        self.path, self.kind, self.roads = path, kind, roads
        self.where = str(path)
        self.planner_config = _table(PlannerConfig, tables, "planner_config", path)
        self.limits = _table(UavLimits, tables, "limits", path)
        self.shape = _table(ZoneShape, tables, "zone", path)
        self._digests: dict[str, str] = {}
        if kind == "synthetic":
            if "zone" in tables:
                raise ConfigError(f"{path}: [zone] applies to sumo runs only (synthetic missions use the paper's "
                                  "zone, R1 50 m, R2 80 m, mu pi/4)")
            self.keys = dict.fromkeys(SYNTHETIC_DEFAULTS)
        else:
            if roads:
                raise ConfigError(f"{path}: [roads] applies to synthetic runs only; sumo runs take osm/net and route")
            self.keys = sumo_run_keys()

    def check_key(self, key: str, section: str) -> None:
        if key not in self.keys:
            raise ConfigError(f"{self.where}: {section} unknown key {key!r}; accepted keys for {self.kind} runs: "
                              f"{', '.join(sorted(self.keys))}")

    # -- synthetic ------------------------------------------------------------------------------------------
    def _synthetic(self, values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        v = {**SYNTHETIC_DEFAULTS, **values}
        road = v["road"]
        if not isinstance(road, str) or not (road in PAPER_ROADS or road in self.roads):
            extra = f", or a [roads.NAME] of this file ({', '.join(sorted(self.roads))})" if self.roads else \
                ", or a hand-made road declared as [roads.NAME]"
            raise ConfigError(f"road = {road!r}: accepted are {', '.join(PAPER_ROADS)}{extra}")
        if not (_is_int(v["slots"]) and v["slots"] >= 1):
            raise ConfigError(f"slots = {v['slots']!r}: accepted is an integer >= 1")
        lam = v["lambda"]
        if not _is_number(lam):
            raise ConfigError(f"lambda = {lam!r}: accepted is a finite number >= 0")
        Disguise(lam=float(lam))
        if v["planner"] not in PLANNERS:
            raise ConfigError(f"planner = {v['planner']!r}: accepted are {', '.join(PLANNERS)}")
        if not (_is_int(v["seed"]) and 0 <= v["seed"] < 2 ** 31):
            raise ConfigError(f"seed = {v['seed']!r}: accepted is an integer in [0, 2^31)")
        if v["replan"] not in REPLAN_MODES:
            raise ConfigError(f"replan = {v['replan']!r}: accepted are {', '.join(REPLAN_MODES)}")
        config = {"road": road, "road_def": self.roads.get(road), "slots": v["slots"], "lambda": float(lam),
                  "planner": v["planner"], "seed": v["seed"], "replan": v["replan"],
                  "planner_config": dataclasses.asdict(self.planner_config),
                  "limits": dataclasses.asdict(self.limits)}
        return config, {"schema": SCHEMA_VERSION, "kind": "synthetic", **config}

    # -- sumo -----------------------------------------------------------------------------------------------
    def _file_path(self, key: str, value: Any) -> str:
        if not isinstance(value, str) or not value:
            raise ConfigError(f"{key} = {value!r}: accepted is a path to an existing file")
        p = Path(value)
        if not p.is_absolute():
            p = self.path.resolve().parent / p
        if not p.is_file():
            raise InputFileError(f"{key} = {value!r}: file {p} not found; relative paths are relative to the "
                                 "scenario file's folder")
        return str(p)

    def _digest(self, path: str) -> str:
        if path not in self._digests:
            self._digests[path] = file_digest(path)
        return self._digests[path]

    def _sumo(self, values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        from ..sim.cosim import RunConfig

        kwargs: dict[str, Any] = {}
        for key, value in values.items():
            if key in ("osm", "net", "heightmap") and value is not None:
                value = self._file_path(key, value)
            if key == "route" and isinstance(value, list):
                value = tuple(value)
            kwargs[self.keys[key]] = value
        if kwargs.get("route") is None:
            kwargs["route"] = "auto" if (kwargs.get("osm") or kwargs.get("net")) else RunConfig.route
        run = RunConfig(planner_config=self.planner_config, limits=self.limits, shape=self.shape, **kwargs)
        config = run.to_dict()
        for name in ("gui", "out", "cache_dir"):
            config.pop(name, None)
        osm, net = run.network_source()
        identity = {k: v for k, v in config.items() if k not in ("osm", "net", "heightmap")}
        identity["network"] = {"kind": "osm" if osm else "net",
                               "sha256": self._digest(osm or net) if (osm or net) else None}
        if run.heightmap is not None:  # keyed by content, as the network files (older keys stay valid without one)
            identity["network"]["heightmap_sha256"] = self._digest(run.heightmap)
        return config, {"schema": SCHEMA_VERSION, "kind": "sumo", **identity}

    def resolve(self, values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        """(config, identity) of one run's key values; ConfigError/InputFileError on a bad value."""
        return self._synthetic(values) if self.kind == "synthetic" else self._sumo(values)


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read, validate and expand a scenario file (see the module docstring)."""
    file = Path(path)
    text, data = _read(file)
    where = str(file)
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; accepted top-level keys/tables: {', '.join(TOP_KEYS)}")
    for table in ("scenario", "run", "planner_config", "limits", "zone", "roads"):
        if table in data and not isinstance(data[table], dict):
            raise ConfigError(f"{where}: key {table!r} must be a table [{table}]")
    head = data.get("scenario", {})
    bad = sorted(set(head) - set(SCENARIO_KEYS))
    if bad:
        raise ConfigError(f"{where}: [scenario] unknown key {bad[0]!r}; accepted keys: {', '.join(SCENARIO_KEYS)}")
    name = head.get("name", file.stem)
    if not (isinstance(name, str) and name and all(ch.isalnum() or ch in "-_." for ch in name) and name[0] != "."):
        raise ConfigError(f"{where}: [scenario] name = {name!r}: accepted is a non-empty file-name-safe string "
                          "(letters, digits, '-', '_', '.')")
    kind = head.get("kind", "synthetic")
    if kind not in KINDS:
        raise ConfigError(f"{where}: [scenario] kind = {kind!r}: accepted are {', '.join(KINDS)}")
    description = head.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{where}: [scenario] description = {description!r}: accepted is a string")
    roads = {}
    for road_name, table in data.get("roads", {}).items():
        if road_name in PAPER_ROADS:
            raise ConfigError(f"{where}: [roads.{road_name}]: the name is a built-in road; choose another name")
        roads[road_name] = validate_road(road_name, table, where)

    resolver = _Resolver(file, kind, data, roads)
    base = data.get("run", {})
    for key in base:
        resolver.check_key(key, "[run]")
    blocks = data.get("grid")
    if blocks is None:
        raise ConfigError(f"{where}: no [grid]; accepted is a [grid] table (or [[grid]] tables) with at least one "
                          "key, e.g. seed = [1, 2, 3]")
    if isinstance(blocks, dict):
        blocks, section = [blocks], "[grid]"
    elif isinstance(blocks, list) and blocks and all(isinstance(b, dict) for b in blocks):
        section = "[[grid]]"
    else:
        raise ConfigError(f"{where}: grid must be a [grid] table or a non-empty array of [[grid]] tables")
    axes: list[str] = []
    expanded: list[dict[str, list[Any]]] = []
    for i, block in enumerate(blocks):
        label = section if len(blocks) == 1 else f"[[grid]] #{i + 1}"
        if not block:
            raise ConfigError(f"{where}: {label} is empty; accepted is at least one key, e.g. seed = [1, 2, 3]")
        lists = {}
        for key, value in block.items():
            resolver.check_key(key, label)
            if key in base:
                raise ConfigError(f"{where}: key {key!r} is in both [run] and {label}; give it in one of them")
            values = _axis_values(f"{where}: {label}", key, value)
            seen = []
            for v in values:
                if any(type(v) is type(s) and v == s for s in seen):
                    raise ConfigError(f"{where}: {label} {key}: value {v!r} appears twice; accepted are distinct values")
                seen.append(v)
            lists[key] = values
            if key not in axes:
                axes.append(key)
        expanded.append(lists)

    def resolve(values: dict[str, Any], culprit: str | None) -> tuple[dict[str, Any], dict[str, Any]]:
        try:
            return resolver.resolve(values)
        except CovertSumoError as exc:
            place = f"[run] {culprit}" if culprit in base else (f"{section} {culprit}" if culprit else "a run")
            raise type(exc)(f"{where}: {place}: {exc}") from None

    # Check every key and value on its own first, so an error names the key that is wrong.
    for key in base:
        resolve({key: base[key]}, key)
    for lists in expanded:
        for key, values in lists.items():
            for v in values:
                resolve({**base, key: v}, key)

    group_by = head.get("group_by", [a for a in axes if a != "seed"])
    if not (isinstance(group_by, list) and all(isinstance(g, str) for g in group_by)):
        raise ConfigError(f"{where}: [scenario] group_by = {group_by!r}: accepted is a list of run keys")
    for g in group_by:
        if g not in resolver.keys:
            raise ConfigError(f"{where}: [scenario] group_by: unknown key {g!r}; accepted keys for {kind} runs: "
                              f"{', '.join(sorted(resolver.keys))}")

    runs: list[RunSpec] = []
    seen_keys: dict[str, dict[str, Any]] = {}
    for lists in expanded:
        for combo in itertools.product(*lists.values()):
            values = {**base, **dict(zip(lists.keys(), combo))}
            config, identity = resolve(values, None)
            key = config_hash(identity)
            labels = {a: _label(a, values, config) for a in axes}
            for g in group_by:
                labels.setdefault(g, _label(g, values, config))
            if key in seen_keys:
                raise ConfigError(f"{where}: the runs {seen_keys[key]} and {labels} are the same mission "
                                  "(same resolved configuration); accepted is a grid without duplicates")
            seen_keys[key] = labels
            runs.append(RunSpec(key, kind, labels, config))
    if not runs:
        raise ConfigError(f"{where}: the grid has no runs")
    return Scenario(name, file, kind, description, tuple(axes), tuple(group_by), tuple(runs), text)


def _label(key: str, values: dict[str, Any], config: dict[str, Any]) -> Any:
    """Value of run key ``key`` for labels: as given, else the resolved default."""
    if key in values:
        v = values[key]
        return list(v) if isinstance(v, tuple) else v
    field_name = "lam" if key == "lambda" else key
    v = config.get(key, config.get(field_name))
    return list(v) if isinstance(v, tuple) else v
