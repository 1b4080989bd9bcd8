"""The replay page of a run: the data it embeds (lanes, tracks, zones, kept branches, curves) and the page.

The page is the package data ``replay.html`` with ``replay.css``, ``error_hook.js`` and
``replay.js`` put inline (read with :mod:`importlib.resources`), the colours and the title filled
in and the data embedded as JSON: one self-contained file, no network access. On the map the
wheel zooms about the pointer, a drag pans and a double-click shows the whole run again (the SVG
``viewBox``; lines and markers keep their size on screen), a scale bar gives a round length
(1, 2 or 5 x 10^n m), and while it plays (or the slider moves) the URL hash follows the slot
(``#t=K``), so the address opens the slot shown.

Every vehicle (:func:`covert_sumo.export.source.vehicles`: the target and the UAV; a team's every
target and UAV) is drawn in its own colour, its whole track faint, its trail up to the slot shown
and a marker with its heading, named in the legend; the data's ``vehicles`` list holds each one's
``id``, ``name``, ``colour`` and ``pose`` [x m, y m, heading rad] per observation (null where its
table has no row).

The zones at the slot shown k (the data's ``shape``: R1, R2 [m], μ [rad]; Φ(q) is the sector μ of
the annulus R1..R2 behind the pose q, :func:`covert_sumo.zones.feasible_zone`): a single UAV's run
draws its target's Φ(q[k]), green while the UAV is in it and orange while it is not (``steps.csv``'s
``in_zone`` at row k: the UAV in Φ(q[k]) at t_k), and the sight line from the target to the UAV. A
team's run (``team.csv``) draws every target j's Φ(q_j[k]) in the target's colour instead, filled
(opacity 0.22) while a UAV covers the target, with a sight line in that UAV's colour from the target
to it, and dashed, nearly empty (opacity 0.05), while none does or it is not known; the info line
names, per target, the UAV covering it. Its data's ``zones`` (a team's only: a single UAV's data is
unchanged) hold per target the vehicle id ``target``, a ``label`` and per observation k ``covered``
and ``covered_by`` (that UAV's id): ``targets.csv`` row k-1's, since its row k is the slot from t_k
to t_k+1 (:func:`_coverage`). A team's info line gives every UAV's phase, role and replan reason at
the slot shown (its data's ``members``: per UAV its ``uav`` id and per observation ``phase``, ``role``
and ``replan``, from its ``team.csv`` rows, :func:`_members`); a single UAV's gives its own
(``steps.csv``). The kept branches' zones are UAV 0's (``branches.csv``), the curves UAV 0's against
the target it serves at each slot (:func:`_curves`).
"""

from __future__ import annotations

import json
import math
from functools import cache
from importlib.resources import files
from pathlib import Path
from typing import Any, cast

import sumolib

from covert_sumo.export.source import Vehicle, vehicles
from covert_sumo.export.style import TARGET_COLOUR, UAV_COLOUR, ZONE_COLOUR, is_finite
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import OSM_ATTRIBUTION, vehicle_id
from covert_sumo.results.table import StepRow

VIEW_MARGIN_M = 250.0  # network drawn this far around the tracks in the replay [m]
ZONE_PAD_M = 20.0  # view padding beyond R2 around the tracks [m]
SYNTHETIC_ATTRIBUTION = "synthetic road network (no map data)"
SUMMARY_KEYS = ("slots", "approach_slots", "in_zone_share", "mean_speed", "mean_disguise", "mean_abs_dd",
                "mean_abs_dalpha", "end_reason")


@cache
def _asset(name: str) -> str:
    """Return a file of this package's data (``replay.html``, ``replay.css``, ``error_hook.js``, ``replay.js``)."""
    return files(__package__).joinpath(name).read_text(encoding="utf-8")


def page_template() -> str:
    """``replay.html`` with its style and scripts inline; placeholders ``@@TITLE@@``, colours and ``@@DATA@@``."""
    return (_asset("replay.html").replace("@@ERROR_HOOK@@", _asset("error_hook.js"))
            .replace("@@STYLE@@", _asset("replay.css")).replace("@@SCRIPT@@", _asset("replay.js")))


def _lane_shapes(net_path: Path, bounds: tuple[float, float, float, float]) -> list[list[float]]:
    """Non-internal lane polylines [m] (flattened x0,y0,x1,y1,..., 0.1 m) that touch ``bounds``."""
    xmin, ymin, xmax, ymax = bounds
    net = sumolib.net.readNet(str(net_path))
    lanes = []
    for edge in net.getEdges(withInternal=False):
        for lane in edge.getLanes():
            shape = lane.getShape()
            xs, ys = [p[0] for p in shape], [p[1] for p in shape]
            if max(xs) < xmin or min(xs) > xmax or max(ys) < ymin or min(ys) > ymax:
                continue
            lanes.append([round(v, 1) for p in shape for v in (p[0], p[1])])
    return lanes


def _num(v: Any, digits: int = 3) -> float | None:
    return round(float(v), digits) if is_finite(v) else None


def _branches_per_slot(run: RunData, n_rows: int) -> list[list[list[float | None]]]:
    """Per row k, the kept branches' poses predicted for observation k: [x, y, heading, weight] (none: [])."""
    table = run.branches()
    out: list[list[list[float | None]]] = [[] for _ in range(n_rows)]
    if table is None:
        return out
    for row in table.rows():
        k = row["slot"]
        if isinstance(k, int) and 0 <= k < n_rows:
            out[k].append([_num(row["x"], 2), _num(row["y"], 2), _num(row["heading"], 4), _num(row["weight"])])
    return out


def _poses(vehicle: Vehicle, rows: list[StepRow]) -> list[list[float | None]]:
    """[x m, y m, heading rad] of ``vehicle`` at each ``steps.csv`` row's observation ([null] * 3 where it has none)."""
    by_slot = {r["slot"]: r for r in vehicle.rows}
    poses = [by_slot.get(r["slot"]) for r in rows]
    return [[None, None, None] if p is None else
            [_num(p[f"{vehicle.role}_{n}"], digits) for n, digits in (("x", 2), ("y", 2), ("heading", 4))]
            for p in poses]


def _coverage(fleet: list[Vehicle], rows: list[StepRow]) -> list[dict[str, Any]]:
    """A team's zones: per target, at each ``steps.csv`` row's observation k, covered or not and by which UAV.

    ``targets.csv`` row k's ``covered``/``covered_by`` are the slot from t_k to t_k+1 (some UAV ends it
    in Φ(q_j[k+1])), so the target is covered at t_k as row k-1 says: the time ``steps.csv``'s
    ``in_zone`` at row k (the UAV in Φ(q[k]) at t_k) and the drawn poses are of. Null at k = 0 and
    where the target has no row k-1 (or no ``targets.csv``).
    """
    out = []
    for target in (v for v in fleet if v.role == "target"):
        by_slot = {r["slot"]: r for r in target.rows}
        ended = [by_slot.get(cast(int, r["slot"]) - 1, {}) for r in rows]  # the row of the slot ending at t_k
        by = [e.get("covered_by") for e in ended]
        out.append({"target": target.id, "label": f"target {target.index}",
                    "covered": [e.get("covered") for e in ended],
                    "covered_by": [vehicle_id("uav", u) if isinstance(u, int) else None for u in by]})
    return out


def _members(fleet: list[Vehicle], rows: list[StepRow]) -> list[dict[str, Any]]:
    """A team's UAVs: per UAV, at each ``steps.csv`` row's observation, its phase, role and replan reason.

    Phase and replan reason are those of the slot from t_k (``team.csv`` row k; empty where the UAV has
    none); the role names the target: ``covers target j`` (``team_role`` assigned) or ``relay r for
    target j`` (rank r), empty where the row has no role (the last observation, an older ``team.csv``).
    """
    out = []
    for uav in (v for v in fleet if v.role == "uav"):
        by_slot = {r["slot"]: r for r in uav.rows}
        own = [by_slot.get(r["slot"], {}) for r in rows]
        out.append({"uav": uav.id, "phase": [str(o.get("phase") or "") for o in own],
                    "role": [_role(o) for o in own], "replan": [str(o.get("replan_reason") or "") for o in own]})
    return out


def _role(row: StepRow) -> str:
    """``covers target j``, ``relay r for target j`` or empty (a row without ``team_role`` and ``target``)."""
    role, target, rank = row.get("team_role"), row.get("target"), row.get("relay_rank")
    if not isinstance(target, int) or role not in ("assigned", "relay"):
        return ""
    return f"covers target {target}" if role == "assigned" else f"relay {rank} for target {target}"


def _float(row: StepRow | None, name: str) -> float | None:
    """A row's finite float value of column ``name`` (None: no row, missing or not finite)."""
    value = row.get(name) if row is not None else None
    return value if isinstance(value, float) and is_finite(value) else None


def _curves(run: RunData, rows: list[StepRow]) -> dict[str, list[float | None]]:
    """κ, d, ν and the height h of UAV 0 per ``steps.csv`` row, against the target it serves at that slot.

    A single UAV's are ``steps.csv``'s (its target). In a team's run UAV 0 may serve target j != 0
    (``team.csv``'s ``target``): κ is then its ``team.csv`` row's (against that target), d and h are
    measured to target j's pose and z in ``targets.csv`` at the same slot (None where a row is missing).
    """
    team, table = run.team(), run.targets()
    own = {cast(int, r["slot"]): r for r in team.rows() if r["uav"] == 0} if team is not None else {}
    poses = {(cast(int, r["slot"]), r["target"]): r for r in table.rows()} if table is not None else {}
    kappa, d, h = [], [], []
    for r in rows:
        slot = cast(int, r["slot"])
        mine = own.get(slot)
        j = mine.get("target") if mine is not None else None
        target = poses.get((slot, j)) if isinstance(j, int) and j != 0 else None
        if mine is None or target is None:  # UAV 0 against target 0: steps.csv's
            kappa.append(_float(r, "disguise"))
            d.append(_float(r, "d"))
            z, tz = _float(r, "uav_z"), _float(r, "target_z")
        else:
            kappa.append(_float(mine, "disguise"))
            x, y, tx, ty = (_float(r, "uav_x"), _float(r, "uav_y"), _float(target, "target_x"),
                            _float(target, "target_y"))
            d.append(math.hypot(x - tx, y - ty) if x is not None and y is not None and tx is not None
                     and ty is not None else None)
            z, tz = _float(r, "uav_z"), _float(target, "target_z")
        h.append(z - tz if z is not None and tz is not None else None)
    return {"kappa": [_num(v) for v in kappa], "d": [_num(v) for v in d],
            "nu": [_num(r.get("uav_speed")) for r in rows], "h": [_num(v) for v in h]}


def replay_data(run: RunData, net_path: Path | None) -> dict[str, Any]:
    """Return the JSON embedded in ``replay.html``."""
    rows = run.rows
    fleet = vehicles(run)
    # x, y are float columns of the run-folder schema (a row's type is the union of every column's)
    pts = [cast(tuple[float, float], (r[f"{v.role}_x"], r[f"{v.role}_y"])) for v in fleet for r in v.rows
           if is_finite(r.get(f"{v.role}_x"), r.get(f"{v.role}_y"))]
    r1, r2, mu = run.shape
    pad = r2 + ZONE_PAD_M
    xmin, xmax = min(p[0] for p in pts) - pad, max(p[0] for p in pts) + pad
    ymin, ymax = min(p[1] for p in pts) - pad, max(p[1] for p in pts) + pad
    lanes = _lane_shapes(net_path, (xmin - VIEW_MARGIN_M, ymin - VIEW_MARGIN_M, xmax + VIEW_MARGIN_M,
                                    ymax + VIEW_MARGIN_M)) if net_path is not None else []
    m = run.metrics
    attribution = OSM_ATTRIBUTION if run.from_osm else SYNTHETIC_ATTRIBUTION
    return {
        "title": run.title, "run": run.folder.name, "attribution": attribution, "from_osm": run.from_osm,
        "slot_s": run.slot_s, "shape": {"r1": r1, "r2": r2, "mu": mu},
        "view": [round(xmin, 1), round(ymin, 1), round(xmax, 1), round(ymax, 1)],
        "lanes": lanes,
        "time": [r["time_s"] for r in rows],
        "target": [[_num(r["target_x"], 2), _num(r["target_y"], 2), _num(r["target_heading"], 4)] for r in rows],
        "uav": [[_num(r["uav_x"], 2), _num(r["uav_y"], 2), _num(r["uav_heading"], 4)] for r in rows],
        "vehicles": [{"id": v.id, "name": v.name, "colour": v.colour, "role": v.role, "pose": _poses(v, rows)}
                     for v in fleet],
        **({"zones": _coverage(fleet, rows), "members": _members(fleet, rows)} if fleet[0].team else {}),
        "in_zone": [bool(r.get("in_zone")) for r in rows],
        "out_cause": [r.get("out_cause") or "" for r in rows],
        "phase": [r.get("phase") or "" for r in rows],
        "replan": [r.get("replan_reason") or "" for r in rows],
        "branches": _branches_per_slot(run, len(rows)),
        "metrics": _curves(run, rows),
        "summary": {k: m.get(k) for k in SUMMARY_KEYS},
    }


def replay_html(run: RunData, net_path: Path | None) -> str:
    """Return the self-contained HTML replay page of a run."""
    data = json.dumps(replay_data(run, net_path), ensure_ascii=False, allow_nan=False, separators=(",", ":"))
    data = data.replace("</", "<\\/").replace("<!--", "<\\!--")
    title = run.title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    page = (page_template().replace("@@TARGET@@", TARGET_COLOUR).replace("@@UAV@@", UAV_COLOUR)
            .replace("@@ZONE@@", ZONE_COLOUR).replace("@@TITLE@@", title))
    return page.replace("@@DATA@@", data)
