"""The nominal zone Φ(q[k]) at each replan in lon/lat, and how long it was the current one, for GeoJSON and KML.

Φ(q[k]) is the annulus R1..R2, sector μ behind the measured target at observation k (the zone
the in-zone flag is measured against), drawn at each replan; its outline
(:func:`covert_sumo.outline.zone_outline_xy`) is converted from network x/y [m] with the
network's own projection (:mod:`covert_sumo.export.georef`). A zone is current from its replan
to the next one (the last until the end of the run).

A single UAV's run draws the replans of ``steps.csv`` (the UAV against its target). A team's run
(``team.csv``) draws, for every target j, the zone Φ(q_j[k]) at each replan of the UAV assigned to
it (``team.csv`` rows with role ``assigned``, target j and a replan reason; target j's pose q_j[k]
from ``targets.csv`` row k, or ``steps.csv``'s for target 0 in a folder without it), current until
j's next one, or until the first slot after it in which no UAV is assigned to j (more targets than
UAVs); whether that UAV was in it is measured here, since ``team.csv``'s ``in_zone`` is
"in *some* target's zone".
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

from covert_sumo.export.georef import NetGeo
from covert_sumo.export.style import round_coord
from covert_sumo.outline import zone_outline_xy
from covert_sumo.results.reader import RunData
from covert_sumo.results.table import StepRow
from covert_sumo.zones import ZoneShape, feasible_zone

POSE_COLUMNS = ("target_x", "target_y", "target_heading")  # the target's pose q[k] in a replan's row


@dataclass(frozen=True)
class ZoneRing:
    """The zone drawn at one replan: its slot, SUMO times [s], why it was replanned, and its ring [deg]."""

    slot: int
    begin_s: float  # SUMO time of the replan [s]
    end_s: float  # SUMO time of the next replan (a team's: the same target's, or its first slot without a UAV),
    # or of the last observation [s]
    replan_reason: str | None
    uav_in_zone: bool | None  # the UAV in this zone at the replan (None: not measured)
    ring: list[tuple[float, float]]  # closed, counter-clockwise (RFC 7946's right-hand rule), [lon, lat] [deg]
    target: int | None = None  # a team's: the target j the zone is of (None: a single UAV's run)
    uav: int | None = None  # a team's: the UAV assigned to it that replanned


def rings(replans: Sequence[StepRow], last_s: float, shape: tuple[float, float, float], geo: NetGeo, *,
          team: bool = False) -> list[ZoneRing]:
    """One :class:`ZoneRing` per row of ``replans`` (in time order), each current until the next row's.

    A row has ``slot``, ``time_s`` [s], the target's pose (:data:`POSE_COLUMNS`, [m], [rad]),
    ``replan_reason`` and ``in_zone``, and with ``team`` the ``target`` and ``uav``; ``last_s`` [s]
    ends the last zone; a row's ``until_s`` [s], if it has one, ends its zone sooner; ``shape`` is
    (R1 [m], R2 [m], μ [rad]).
    """
    r1, r2, mu = shape
    out = []
    for i, r in enumerate(replans):
        x, y, heading = (cast(float, r[name]) for name in POSE_COLUMNS)
        ring_xy = zone_outline_xy(x, y, heading, r1, r2, mu)
        lon, lat = geo.lonlat([p[0] for p in ring_xy], [p[1] for p in ring_xy])
        end_s = min(cast(float, replans[i + 1]["time_s"]) if i + 1 < len(replans) else last_s,
                    cast(float, r.get("until_s", last_s)))
        reason, inside = r.get("replan_reason"), r.get("in_zone")
        out.append(ZoneRing(cast(int, r["slot"]), cast(float, r["time_s"]), end_s,
                            reason if isinstance(reason, str) else None, inside if isinstance(inside, bool) else None,
                            [(round_coord(a), round_coord(b)) for a, b in zip(lon, lat, strict=True)],
                            cast("int | None", r["target"]) if team else None,
                            cast("int | None", r["uav"]) if team else None))
    return out


def team_replans(run: RunData) -> dict[int, list[StepRow]] | None:
    """Per target j (ascending), the replans of the UAV assigned to it, in time order (module docstring).

    Each row is the ``team.csv`` row with the observation's ``time_s``, target j's pose
    (:data:`POSE_COLUMNS`), ``in_zone``: that UAV in Φ(q_j[k]) at t_k, and, when j is left without a UAV
    later, ``until_s``: the time of the first such slot. None for a run that is no team's.
    """
    team = run.team()
    if team is None:
        return None
    steps = {cast(int, r["slot"]): r for r in run.rows}
    covered = {(cast(int, row["slot"]), row["target"]) for row in team.rows() if row["role"] == "assigned"}
    slots = sorted(steps)
    uncovered = {j: [k for k in slots if (k, j) not in covered] for j in {j for _, j in covered}}  # ascending
    table = run.targets()
    poses = ({(cast(int, r["slot"]), cast(int, r["target"])): r for r in table.rows()} if table is not None
             else {(slot, 0): r for slot, r in steps.items()})
    r1, r2, mu = run.shape
    shape = ZoneShape(r1_m=r1, r2_m=r2, mu_rad=mu)
    out: dict[int, dict[int, StepRow]] = {}
    for row in team.rows():
        slot, j = cast(int, row["slot"]), row["target"]
        if row["role"] != "assigned" or not row["replan_reason"] or not isinstance(j, int):
            continue
        pose, step = poses.get((slot, j)), steps.get(slot)
        if pose is None or step is None or slot in out.get(j, {}):  # one zone per target and slot: the lowest UAV's
            continue
        x, y, heading = (cast(float, pose[name]) for name in POSE_COLUMNS)
        inside = bool(feasible_zone((x, y), heading, shape).contains(cast(float, row["uav_x"]),
                                                                      cast(float, row["uav_y"])))
        gaps = uncovered[j]
        first = bisect.bisect_right(gaps, slot)  # j's first slot without a UAV after this replan
        out.setdefault(j, {})[slot] = {**row, "time_s": step["time_s"], "target_x": x, "target_y": y,
                                       "target_heading": heading, "in_zone": inside,
                                       **({"until_s": steps[gaps[first]]["time_s"]} if first < len(gaps) else {})}
    return {j: [by_slot[k] for k in sorted(by_slot)] for j, by_slot in sorted(out.items())}


def zone_rings(run: RunData, geo: NetGeo) -> list[ZoneRing]:
    """The zones of a run: one per replanned row of ``steps.csv``, in time order; a team's by target, then time."""
    last_s = cast(float, run.rows[-1]["time_s"])
    by_target = team_replans(run)
    if by_target is None:
        return rings([r for r in run.rows if r.get("replanned")], last_s, run.shape, geo)
    return [z for replans in by_target.values() for z in rings(replans, last_s, run.shape, geo, team=True)]
