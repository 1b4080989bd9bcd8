"""Scenario files (``scenarios/*.toml``): a grid of missions, expanded into runs with stable keys.

A scenario declares what every run shares and which keys vary::

    [scenario]
    name = "paper-fig8"              # output folder name (default: the file's stem)
    kind = "synthetic"               # synthetic (numpy roads, no SUMO) | sumo (co-simulation)
    description = "..."
    group_by = ["road", "slots", "planner"]   # aggregate groups (default: every grid key but seed)
    plugins = ["my_package.planners"]        # modules that register planners/predictors (covert_sumo.plugins)

    [run]                            # values shared by every run
    lambda = 10.0

    [grid]                           # the runs are the Cartesian product of these lists
    road = ["road1", "road2", "road3"]
    slots = [60, 90, 120]
    planner = ["heading", "random"]
    seed = { start = 1, count = 100 }   # a range: start, count (, step)

    [planner]                        # any section of the mission model (covert_sumo.model), for every run
    beam = 800                       # (the old [planner_config] and [limits] tables are accepted too)
    [roads.road4]                    # hand-made road (synthetic runs only), see batch._roads
    points = [[-100, 0], [100, 0], [100, -200]]
    turn_radius_m = 15

``[[grid]]`` (an array of tables) declares several products whose union is the grid, e.g.
one seed for a deterministic planner and many for the random benchmark; in a grid block a
scalar is a one-value axis. Run keys are the dotted paths of the mission model
(:mod:`covert_sumo.model`: ``disguise.lambda``, ``planner.name``, ``planner.beam``,
``prediction.speed_model``, ``sim.route``, ``road.name``, ...; in TOML ``disguise.lambda = [1, 5]``
works as written) and the old flat keys as aliases (``lambda``, ``planner``, ``predictor``,
``route``, ``road``, ``slots``, ...: :data:`covert_sumo.model.ALIASES`); the labels in
``runs.csv`` and ``group_by`` use the key as the file writes it. Kinds:

- ``synthetic`` (:func:`covert_sumo.mission.fly_synthetic`, perfect prediction by default, the
  paper's start p[0] = (60, 0), θ[0] = π): every path but ``sim.*``; ``road`` is straight,
  road1..road3, turn90 or a ``[roads.NAME]``, ``slots`` the slots to cover it (the target's speed).
- ``sumo`` (:func:`covert_sumo.sim.cosim.run_mission`): every path but ``road.*``,
  ``sim.gui`` and ``sim.cache_dir``; relative ``osm``/``net``/``heightmap`` paths are relative
  to the scenario file.

Every value is checked when the file is loaded, before any run starts; unknown keys, bad
values, empty lists, duplicate runs, an empty grid and a grid of more than :func:`max_runs` runs
(:data:`MAX_RUNS`, or ``$COVERT_SUMO_MAX_RUNS``) raise :class:`ConfigError` naming the file and
the key, before the grid is expanded.

Each run's key is a stable hash (:func:`config_hash`) of its fully resolved configuration
(defaults filled in, numbers compared as numbers, network files by content), so the same
mission always lands in the same folder, whichever scenario or machine declared it.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, CovertSumoError, InputFileError
from ..flags import model_flags, table_lists
from ..model import ALIASES, Mission, mission_dict, model_first, override, path_of
from ..params import flatten, is_int, merge
from ..plugins import load_plugins
from ..tomlfile import read_toml
from ._roads import validate_road

SCHEMA_VERSION = 2  # part of every run key: bump when a run's meaning changes (2: the mission model's keys)
KINDS = ("synthetic", "sumo")
SECTIONS = ("uav", "disguise", "zone", "planner", "prediction", "replanning", "altitude", "sim", "road")
TOP_KEYS = ("scenario", "run", "grid", "roads", "planner_config", "limits", *SECTIONS)
SCENARIO_KEYS = ("name", "kind", "description", "group_by", "plugins")
PAPER_ROADS = ("straight", "road1", "road2", "road3", "turn90")
_SUMO_EXCLUDED = ("sim.gui", "sim.cache_dir")  # how a run is watched or cached is not what it is
RANGE_KEYS = ("start", "count", "step")
# Most runs a scenario may declare: each is checked when the file is loaded (about 1 ms) and gets a
# folder; $COVERT_SUMO_MAX_RUNS raises it, or split the grid into several scenario files.
MAX_RUNS = 20_000
MAX_RUNS_ENV_VAR = "COVERT_SUMO_MAX_RUNS"


def max_runs() -> int:
    """The grid size cap: ``$COVERT_SUMO_MAX_RUNS`` if set, else :data:`MAX_RUNS`.

    Returns
    -------
    int
        The largest number of runs a scenario may declare.
    """
    text = os.environ.get(MAX_RUNS_ENV_VAR, "")
    if not text:
        return MAX_RUNS
    if not text.strip().isdigit() or int(text) < 1:
        raise ConfigError(f"${MAX_RUNS_ENV_VAR} = {text!r}: accepted is a positive integer (the most runs a scenario "
                          "may declare)")
    return int(text)


def _too_many(where: str, what: str, n: int, cap: int) -> ConfigError:
    return ConfigError(f"{where}: {what} {n} runs, more than the cap of {cap}; accepted is a grid of at most {cap} "
                       f"runs (split it into several scenario files, or raise the cap with {MAX_RUNS_ENV_VAR}=N)")


def _is_range(value: Any) -> bool:
    return isinstance(value, dict) and "start" in value and set(value) <= set(RANGE_KEYS)


def run_keys(kind: str) -> tuple[str, ...]:
    """The keys a scenario of ``kind`` accepts in [run]/[grid]: the model's dotted paths and the old aliases."""
    skip = ("sim",) if kind == "synthetic" else ("road", *_SUMO_EXCLUDED)
    paths = [*(flag.path for flag in model_flags(skip=skip)), *table_lists(skip=skip)]
    aliases = [key for key, path in ALIASES.items()
               if key not in ("planner_config", "limits") and any(p == path or p.startswith(path + ".") for p in paths)]
    return tuple(dict.fromkeys([*aliases, *paths]))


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
    plugins: tuple[str, ...] = ()  # modules the worker imports first (their planners and predictors)

    def payload(self, scenario: str) -> dict[str, Any]:
        """Picklable, JSON-ready description sent to a worker."""
        return {"key": self.key, "kind": self.kind, "labels": dict(self.labels), "config": self.config,
                "scenario": scenario, "plugins": list(self.plugins)}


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


def _axis_values(where: str, key: str, value: Any) -> list[Any]:
    """A grid entry as its list of values: a list, a {start, count, step} range, or a scalar."""
    if isinstance(value, list):
        if not value:
            raise ConfigError(f"{where} {key} = []: empty list; accepted is a non-empty list of values")
        if len(value) > max_runs():
            raise _too_many(f"{where} {key}", f"a list of {len(value)} values gives", len(value), max_runs())
        return list(value)
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(RANGE_KEYS))
        if unknown or "start" not in value or "count" not in value:
            raise ConfigError(f"{where} {key} = {value!r}: a range needs integer keys start and count "
                              f"(and optionally step); got {', '.join(unknown) or 'no count/start'}")
        start, count, step = value["start"], value["count"], value.get("step", 1)
        if not (is_int(start) and is_int(count) and is_int(step) and step != 0):
            raise ConfigError(f"{where} {key} = {value!r}: accepted are integers start, count and step != 0")
        if count < 1:
            raise ConfigError(f"{where} {key} = {value!r}: count = {count}: empty range; accepted is count >= 1")
        if count > max_runs():
            raise _too_many(f"{where} {key}", f"count = {count} gives", count, max_runs())
        return [start + i * step for i in range(count)]
    return [value]


class _Resolver:
    """Turns the run keys of one run into its mission, resolved configuration and identity."""

    def __init__(self, path: Path, kind: str, tables: dict[str, Any], roads: dict[str, dict[str, Any]]) -> None:
        self.path, self.kind, self.roads = path, kind, roads
        self.where = str(path)
        if kind == "sumo":
            from .. import sim  # noqa: F401  (registers the predictors that need a road network)
        self.keys = run_keys(kind)
        self._digests: dict[str, str] = {}
        if kind == "synthetic" and "sim" in tables:
            raise ConfigError(f"{path}: [sim] applies to sumo runs only; synthetic runs take road and slots")
        if kind == "sumo" and (roads or "road" in tables):
            raise ConfigError(f"{path}: [roads]/[road] apply to synthetic runs only; sumo runs take osm/net and route")
        self.tables = {key: tables[key] for key in (*SECTIONS, "planner_config", "limits") if key in tables}
        self.base: dict[str, Any] = {"road": {}} if kind == "synthetic" else {"sim": {}}
        if isinstance(self.tables.get("sim"), dict):  # map files relative to the scenario file, as in [run]
            self.tables["sim"] = {k: self._file_path(k, v) if k in ("osm", "net", "heightmap") and v is not None
                                  else v for k, v in self.tables["sim"].items()}

    def table_paths(self) -> dict[str, str]:
        """Dotted path -> how the scenario's section tables give it (``[limits] v_max``), to refuse a second one."""
        out = {}
        for table, values in self.tables.items():
            if isinstance(values, dict):
                for key in values:
                    out[f"{path_of(table) if table in ('planner_config', 'limits') else table}.{key}"] = \
                        f"[{table}] {key}"
        return out

    def check_key(self, key: str, section: str) -> None:
        if key not in self.keys:
            raise ConfigError(f"{self.where}: {section} unknown key {key!r}; accepted keys for {self.kind} runs: "
                              f"{', '.join(self.keys)}")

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

    def mission(self, values: dict[str, Any]) -> Mission:
        """The mission of one run's key values (aliases or dotted paths) over the scenario's tables."""
        raw = merge(self.base, self.tables)
        for key, value in model_first(values):
            if path_of(key) in ("sim.osm", "sim.net", "sim.heightmap") and value is not None:
                value = self._file_path(key, value)
            raw = override(raw, key, value)
        return Mission.from_mapping(raw, "run")

    def resolve(self, values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        """(config, identity) of one run's key values; ConfigError/InputFileError on a bad value."""
        mission = self.mission(values)
        config = mission_dict(mission)
        if self.kind == "synthetic":
            assert mission.road is not None
            road = mission.road.name
            if not (road in PAPER_ROADS or road in self.roads):
                extra = f", or a [roads.NAME] of this file ({', '.join(sorted(self.roads))})" if self.roads else \
                    ", or a hand-made road declared as [roads.NAME]"
                raise ConfigError(f"road = {road!r}: accepted are {', '.join(PAPER_ROADS)}{extra}")
            config["road_def"] = self.roads.get(road)
            return config, {"schema": SCHEMA_VERSION, "kind": "synthetic", **config}
        from ..sim.cosim import network_source

        assert mission.sim is not None
        for path in _SUMO_EXCLUDED:
            config["sim"].pop(path.split(".", 1)[1], None)
        osm, net = network_source(mission.sim)
        identity = {k: v for k, v in config.items() if k != "sim"}
        identity["sim"] = {k: v for k, v in config["sim"].items() if k not in ("osm", "net", "heightmap")}
        source = osm or net
        identity["network"] = {"kind": "osm" if osm else "net",
                               "sha256": self._digest(source) if source else None}
        if mission.sim.heightmap is not None:  # keyed by content, as the network files
            identity["network"]["heightmap_sha256"] = self._digest(mission.sim.heightmap)
        return config, {"schema": SCHEMA_VERSION, "kind": "sumo", **identity}


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Read, validate and expand a scenario file (see the module docstring)."""
    file = Path(path)
    text, data = read_toml(file, "scenario file", "scenarios/paper-fig6.toml")
    where = str(file)
    unknown = sorted(set(data) - set(TOP_KEYS))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; accepted top-level keys/tables: {', '.join(TOP_KEYS)}")
    for table in ("scenario", "run", "roads", "planner_config", "limits", *SECTIONS):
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
    plugins = head.get("plugins", [])
    if not (isinstance(plugins, list) and all(isinstance(m, str) and m for m in plugins)):
        raise ConfigError(f"{where}: [scenario] plugins = {plugins!r}: accepted is a list of module names, e.g. "
                          '["my_package.planners"]')
    load_plugins(plugins)
    description = head.get("description", "")
    if not isinstance(description, str):
        raise ConfigError(f"{where}: [scenario] description = {description!r}: accepted is a string")
    roads = {}
    for road_name, table in data.get("roads", {}).items():
        if road_name in PAPER_ROADS:
            raise ConfigError(f"{where}: [roads.{road_name}]: the name is a built-in road; choose another name")
        roads[road_name] = validate_road(road_name, table, where)

    resolver = _Resolver(file, kind, data, roads)
    base = flatten(data.get("run", {}))
    given = resolver.table_paths()  # dotted path -> where the file gives it: each path once, whatever its name
    for key in base:
        resolver.check_key(key, "[run]")
        _given_once(where, given, path_of(key), f"[run] {key}")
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
        in_block = dict(given)
        for key, value in flatten(block, leaf=_is_range).items():
            resolver.check_key(key, label)
            if key in base:
                raise ConfigError(f"{where}: key {key!r} is in both [run] and {label}; give it in one of them")
            _given_once(where, in_block, path_of(key), f"{label} {key}")
            values = _axis_values(f"{where}: {label}", key, value)
            seen: set[tuple[str, str]] = set()
            for v in values:
                as_written = (type(v).__name__, json.dumps(v, sort_keys=True, default=repr))
                if as_written in seen:
                    raise ConfigError(f"{where}: {label} {key}: value {v!r} appears twice; "
                                      "accepted are distinct values")
                seen.add(as_written)
            lists[key] = values
            if key not in axes:
                axes.append(key)
        expanded.append(lists)
    total = sum(math.prod(len(values) for values in lists.values()) for lists in expanded)
    if total > max_runs():
        raise _too_many(where, "the grid declares", total, max_runs())

    def resolve(values: dict[str, Any], culprit: str | None) -> tuple[dict[str, Any], dict[str, Any]]:
        try:
            return resolver.resolve(values)
        except CovertSumoError as exc:
            place = f"[run] {culprit}" if culprit in base else (f"{section} {culprit}" if culprit else "a run")
            raise type(exc)(f"{where}: {place}: {exc}") from None

    # Check every key and value on its own first, so an error names the key that is wrong (with the first
    # values of the keys before it in its block, already checked, so a plug-in's parameter meets its plug-in).
    for key in base:
        resolve({key: base[key]}, key)
    for lists in expanded:
        before: dict[str, Any] = {}
        for key, values in lists.items():
            for v in values:
                resolve({**base, **before, key: v}, key)
            before[key] = values[0]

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
            run_values = {**base, **dict(zip(lists.keys(), combo, strict=True))}
            config, identity = resolve(run_values, None)
            key = config_hash(identity)
            labels = {a: _label(a, run_values, config) for a in axes}
            for g in group_by:
                labels.setdefault(g, _label(g, run_values, config))
            if key in seen_keys:
                raise ConfigError(f"{where}: the runs {seen_keys[key]} and {labels} are the same mission "
                                  "(same resolved configuration); accepted is a grid without duplicates")
            seen_keys[key] = labels
            runs.append(RunSpec(key, kind, labels, config, tuple(plugins)))
    if not runs:
        raise ConfigError(f"{where}: the grid has no runs")
    return Scenario(name, file, kind, description, tuple(axes), tuple(group_by), tuple(runs), text)


def _given_once(where: str, given: dict[str, str], path: str, name: str) -> None:
    """Record that ``name`` gives ``path``; ConfigError if the file gives it already under another name."""
    if path in given:
        raise ConfigError(f"{where}: {given[path]} and {name} both set {path}; give it once")
    given[path] = name


def _label(key: str, values: dict[str, Any], config: dict[str, Any]) -> Any:
    """Value of run key ``key`` for labels: as given, else the resolved value at its path."""
    v: Any = values.get(key, config)
    if key not in values:
        for part in path_of(key).split("."):
            v = v.get(part) if isinstance(v, dict) else None
    return list(v) if isinstance(v, tuple) else v
