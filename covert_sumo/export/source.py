"""The run folder as the export reads it: the files and columns it needs, its vehicles and their altitudes.

:func:`vehicles` gives every target and UAV of a run with its rows, one per observation k. A
single UAV's run has two, target 0 and UAV 0, whose rows are those of ``steps.csv``. A team's run
(``team.csv``, and ``targets.csv`` where written) has one per UAV i and target j: UAV 0 and
target 0 keep their ``steps.csv`` rows, with the columns of their ``team.csv``/``targets.csv``
row that ``steps.csv`` has not; the others have their ``team.csv``/``targets.csv`` row with the
observation's ``time_s``, their ``*_lon``/``*_lat`` [deg] from their network x/y [m] through the
network's projection (:mod:`covert_sumo.export.georef`) and their z [m] from their own row
(``team.csv``'s ``uav_z``, ``targets.csv``'s ``target_z``; a synthetic run has none; a ``team.csv``
written before ``uav_z``: UAV 0's ``uav_z`` plus the UAV's altitude layer ``uav_layer_m``).
``team.csv``'s ``role`` (assigned or relay) is ``team_role`` there, since the exports' ``role`` is
the vehicle's kind (target or UAV).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import cast

from covert_sumo.export.georef import NetGeo
from covert_sumo.export.style import is_finite, target_colour, uav_colour
from covert_sumo.results.reader import RunData
from covert_sumo.results.reader import read_run as read_run_folder
from covert_sumo.results.schema import FCD_XML, STEPS_CSV, SUMMARY_JSON, vehicle_id
from covert_sumo.results.table import StepRow, StepTable

RUN_FILES = (STEPS_CSV, SUMMARY_JSON, FCD_XML)  # what an export needs of a run folder
REQUIRED_COLUMNS = ("time_s", "slot", "target_x", "target_y", "target_heading", "uav_x", "uav_y", "uav_heading")
ROLES = ("target", "uav")
ROLE_LABELS = {"target": "target", "uav": "UAV"}
RENAMED = {"role": "team_role"}  # team.csv column -> its name in a vehicle's rows


def read_run(run_dir: str | os.PathLike[str]) -> RunData:
    """Read ``steps.csv`` and ``summary.json`` of a run folder; :class:`InputFileError` if unusable."""
    return read_run_folder(run_dir, files=RUN_FILES, columns=REQUIRED_COLUMNS)


@dataclass(frozen=True)
class Vehicle:
    """One target or UAV of a run and its rows, one per observation (see the module docstring)."""

    role: str  # "target" or "uav"
    index: int  # target j or UAV i (0: the one of steps.csv)
    team: bool  # the run is a team's (its tables name the vehicles by index)
    rows: list[StepRow]  # time_s [s], slot, {role}_x/_y [m], {role}_heading [rad], {role}_lon/_lat [deg], ...

    @property
    def id(self) -> str:
        """Its id in every format and ``uav_fcd.xml``: ``target``, ``uav`` for index 0, else ``uav1``, ..."""
        return vehicle_id(self.role, self.index)

    @property
    def name(self) -> str:
        """Its display name: ``UAV``, ``target (SUMO vehicle)``; in a team ``UAV 1``, ``target 0 (SUMO vehicle)``."""
        label = f"{ROLE_LABELS[self.role]} {self.index}" if self.team else ROLE_LABELS[self.role]
        return f"{label} (SUMO vehicle)" if self.role == "target" else label

    @property
    def colour(self) -> str:
        """Its ``#rrggbb`` colour (:func:`~covert_sumo.export.style.uav_colour`, ``target_colour``)."""
        return uav_colour(self.index) if self.role == "uav" else target_colour(self.index)

    def located(self) -> list[StepRow]:
        """The rows with a finite lon/lat."""
        return [r for r in self.rows if is_finite(r.get(f"{self.role}_lon"), r.get(f"{self.role}_lat"))]


def _by_index(table: StepTable, key: str) -> dict[int, dict[int, StepRow]]:
    """Rows of a team table by vehicle index (column ``key``) and slot, ``role`` renamed (:data:`RENAMED`)."""
    out: dict[int, dict[int, StepRow]] = {}
    for row in table.rows():
        renamed = {RENAMED.get(name, name): value for name, value in row.items()}
        out.setdefault(cast(int, row[key]), {})[cast(int, row["slot"])] = renamed
    return out


def _member_rows(role: str, own: dict[int, StepRow], steps: list[StepRow], geo: NetGeo | None) -> list[StepRow]:
    """The rows of a team member (index > 0), at the observations of ``steps.csv`` it has a row for."""
    pairs = [(step, own[cast(int, step["slot"])]) for step in steps if step["slot"] in own]
    xs = [cast(float, r[f"{role}_x"]) for _, r in pairs]
    ys = [cast(float, r[f"{role}_y"]) for _, r in pairs]
    lons, lats = geo.lonlat(xs, ys) if geo is not None and pairs else ([None] * len(pairs), [None] * len(pairs))
    return [{"time_s": step["time_s"], **r, f"{role}_lon": None if lon is None else float(lon),
             f"{role}_lat": None if lat is None else float(lat), f"{role}_z": _member_z(role, step, r)}
            for (step, r), lon, lat in zip(pairs, lons, lats, strict=True)]


def _member_z(role: str, step: StepRow, own: StepRow) -> float | None:
    """A member's z [m]: its own row's; in a ``team.csv`` without ``uav_z``, UAV 0's plus the UAV's altitude layer."""
    name = f"{role}_z"
    if name in own or role == "target":
        return cast("float | None", own.get(name))
    base, layer = step.get("uav_z"), own.get("uav_layer_m")  # a team.csv written before uav_z
    return base + layer if isinstance(base, float) and isinstance(layer, float) else None


def vehicles(run: RunData, geo: NetGeo | None = None) -> list[Vehicle]:
    """Every target, then every UAV of a run, by index (see the module docstring; lon/lat of members need ``geo``)."""
    steps = run.rows
    tables = {"target": run.targets(), "uav": run.team()}
    if tables["uav"] is None:
        return [Vehicle(role, 0, False, steps) for role in ROLES]
    out = []
    for role in ROLES:
        table = tables[role]
        members = _by_index(table, role) if table is not None else {}
        own = members.get(0, {})
        extra = [{n: v for n, v in own.get(cast(int, r["slot"]), {}).items() if n not in r} for r in steps]
        out.append(Vehicle(role, 0, True, [{**r, "vehicle": role, "index": 0, **e} for r, e in zip(steps, extra,
                                                                                                   strict=True)]))
        out += [Vehicle(role, i, True, [{**r, "vehicle": f"{role}{i}", "index": i}
                                        for r in _member_rows(role, members[i], steps, geo)])
                for i in sorted(members) if i != 0]
    return out


def track_altitudes(run: RunData) -> tuple[dict[str, list[float]], bool] | None:
    """Z [m] per observation of the ``target`` and the ``uav``, and whether the network has elevation.

    None when a z is missing. On a network without elevation (every target z is 0, a team's
    other targets' in ``targets.csv`` too) the values are heights above the ground; with
    elevation (a DEM, the hill road) they are above sea level.
    """
    tracks: dict[str, list[float]] = {}
    for role in ROLES:
        name = f"{role}_z"
        if name not in run.steps or run.steps.missing(name).any():
            return None
        tracks[role] = [float(z) for z in run.steps[name]]
    if not all(is_finite(z) for zs in tracks.values() for z in zs):
        return None
    targets = run.targets()
    others: list[float] = []  # every target's z [m] in targets.csv
    if targets is not None and "target_z" in targets:
        others = targets["target_z"][~targets.missing("target_z")].tolist()
    return tracks, any(z != 0.0 for z in [*tracks["target"], *others])
