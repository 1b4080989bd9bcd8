"""The replay page of a team's run: every target's zone in its colour, whether it is covered and by which UAV.

One 30-slot mission on the shipped West-Oakland extract (route west-oakland-2, seed 1, two targets,
two UAVs, a small planner grid) is run once for the module and exported as HTML. Checked: the
embedded data has one zone entry per target, whose coverage at observation k is recomputed here
from ``team.csv``'s UAV positions and ``targets.csv``'s pose at k (so it is ``targets.csv`` row
k-1's, not row k's); in headless Chromium, at a slot where one target is covered and at one where
two UAVs cover one each, each target's zone is Φ(q_j[k]) (its outline's vertices at R1 or R2 from
the pose, within μ/2 of the heading's opposite) in the target's colour, filled or dashed, its sight
line goes to the covering UAV in that UAV's colour, and the info line and the status name that UAV;
the same folder without the team's tables draws a single UAV's one zone and sight line; the curves
are UAV 0's against the target it serves at each slot (κ from ``team.csv``, d to that target's pose).
"""

from __future__ import annotations

import csv
import json
import math
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from covert_sumo import export
from covert_sumo.export.style import ZONE_COLOUR, target_colour, uav_colour
from covert_sumo.model import sumo
from covert_sumo.results.colours import OUT_OF_ZONE_COLOUR
from covert_sumo.results.schema import TARGETS_CSV, TEAM_CSV, vehicle_id
from covert_sumo.sim.cosim import run_mission
from covert_sumo.sim.output import write_run
from covert_sumo.zones import ZoneShape, feasible_zone

SMALL = {"planner.grid_radial": 6, "planner.grid_angular": 7, "planner.heading_bins": 8, "planner.beam": 150,
         "planner.lookahead_slots": 3}
SLOTS = 30
TARGETS = ("target", "target1")  # vehicle ids of targets 0 and 1
UAVS = {vehicle_id("uav", i): (f"UAV {i}", uav_colour(i)) for i in range(2)}  # id: name, colour
CHROMIUM = Path("/usr/bin/chromium")
VERTEX_TOL_M = 0.02  # the page writes the outline's vertices with 2 decimals [m]

needs_chromium = pytest.mark.skipif(not CHROMIUM.is_file(), reason="chromium not installed (/usr/bin/chromium)")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The exported folder of a 30-slot two-UAV, two-target mission on West-Oakland."""
    record = run_mission(sumo({"route": "west-oakland-2", "seed": 1, "team.targets": 2, "team.uavs": 2,
                               "sim.max_slots": SLOTS, **SMALL}))
    out = write_run(record, tmp_path_factory.mktemp("replay-team") / "run")
    export.export_run(out, formats=["html"])
    return out


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(encoding="utf-8", newline="") as stream:
        return list(csv.DictReader(stream))


def _data(run_dir: Path) -> dict:
    html = (run_dir / "replay.html").read_text(encoding="utf-8")
    found = re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', html, re.S)
    assert found
    return json.loads(found.group(1).replace("<\\/", "</"))


def _measured(run_dir: Path) -> dict[str, list[set[str]]]:
    """Per target id and observation k, the ids of the UAVs in Φ(q_j[k]) at t_k (team.csv, targets.csv)."""
    r1, r2, mu = export.read_run(run_dir).shape
    shape = ZoneShape(r1_m=r1, r2_m=r2, mu_rad=mu)
    uavs: dict[int, list[tuple[str, float, float]]] = {}
    for r in _rows(run_dir / TEAM_CSV):
        uavs.setdefault(int(r["slot"]), []).append((vehicle_id("uav", int(r["uav"])), float(r["uav_x"]),
                                                    float(r["uav_y"])))
    out: dict[str, list[set[str]]] = {t: [] for t in TARGETS}
    for r in _rows(run_dir / TARGETS_CSV):
        zone = feasible_zone((float(r["target_x"]), float(r["target_y"])), float(r["target_heading"]), shape)
        out[TARGETS[int(r["target"])]].append({u for u, x, y in uavs[int(r["slot"])] if zone.contains(x, y)})
    return out


def test_the_data_has_a_zone_per_target_covered_at_the_slot_shown(run_dir: Path, tmp_path: Path) -> None:
    data = _data(run_dir)
    zones = data["zones"]
    assert [z["target"] for z in zones] == list(TARGETS) and [z["label"] for z in zones] == ["target 0", "target 1"]
    assert all(len(z["covered"]) == len(z["covered_by"]) == len(data["time"]) == SLOTS + 1 for z in zones)
    measured = _measured(run_dir)
    assigned = {(int(r["slot"]), int(r["target"])): r["assigned_uav"] for r in _rows(run_dir / TARGETS_CSV)}
    for j, z in enumerate(zones):
        assert z["covered"][0] is None and z["covered_by"][0] is None  # no slot has ended at t_0
        inside = measured[z["target"]]
        assert z["covered"][1:] == [bool(u) for u in inside[1:]]  # the UAVs drawn at t_k in the zone drawn at k
        for k in range(1, SLOTS + 1):
            mine = vehicle_id("uav", int(assigned[k - 1, j])) if assigned[k - 1, j] else None
            expected = mine if mine in inside[k] else min(inside[k], default=None)
            assert z["covered_by"][k] == expected, k
        assert True in z["covered"] and False in z["covered"][1:]
    # targets.csv row k is the slot from t_k on: read at k itself, some slots would show the wrong state
    own_row = {(int(r["slot"]), r["target"]): r["covered"] == "True" for r in _rows(run_dir / TARGETS_CSV)}
    assert any(z["covered"][k] != own_row[k, str(j)] for j, z in enumerate(zones) for k in range(1, SLOTS))
    # UAV 0 in target 0's zone at t_k (steps.csv in_zone, the single UAV's flag): target 0 covered then
    assert all(zones[0]["covered"][k] for k, inside in enumerate(data["in_zone"]) if inside and k)
    # a team's folder written without targets.csv: target 0's zone only, its coverage unknown
    bare = tmp_path / "run"
    shutil.copytree(run_dir, bare)
    (bare / TARGETS_CSV).unlink()
    (only,) = export.replay_data(export.read_run(bare), None)["zones"]
    assert only["target"] == "target" and set(only["covered"]) == set(only["covered_by"]) == {None}


def _member_text(members: list[dict], k: int) -> str:
    """What the info line says of the UAVs at observation k, from team.csv's rows (as the page should)."""
    return "; ".join(f"{UAVS[m['uav']][0]}: {m['phase'][k] or 'end'}" + (f" ({m['role'][k]})" if m["role"][k] else "")
                     + (f", replan: {m['replan'][k]}" if m["replan"][k] else "") for m in members)


def test_the_data_has_every_uavs_phase_role_and_replan_per_slot(run_dir: Path) -> None:
    members = _data(run_dir)["members"]
    assert [m["uav"] for m in members] == list(UAVS)
    team = {(int(r["uav"]), int(r["slot"])): r for r in _rows(run_dir / TEAM_CSV)}
    for i, m in enumerate(members):
        assert len(m["phase"]) == len(m["role"]) == len(m["replan"]) == SLOTS + 1
        for k in range(SLOTS + 1):
            row = team[i, k]
            assert m["phase"][k] == row["phase"] and m["replan"][k] == row["replan_reason"]
            expected = "" if not row["role"] else f"covers target {row['target']}" if row["role"] == "assigned" \
                else f"relay {row['relay_rank']} for target {row['target']}"
            assert m["role"][k] == expected, (i, k)
    roles = {r for m in members for r in m["role"]}
    assert {"covers target 0", "covers target 1"} <= roles  # two UAVs, two targets: both assigned
    assert any(m["phase"][k] != members[0]["phase"][k] for m in members[1:] for k in range(SLOTS))


def _chromium(tmp_path: Path, page: Path, k: int) -> str:
    profile = tmp_path / f"profile-{k}"
    result = subprocess.run([str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                             "--disable-background-networking", f"--user-data-dir={profile}",
                             "--virtual-time-budget=3000", "--dump-dom", f"{page.as_uri()}#t={k}"],
                            capture_output=True, text=True, timeout=90, check=False)
    shutil.rmtree(profile, ignore_errors=True)
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def _tag(dom: str, tag: str, element_id: str) -> dict[str, str] | None:
    """The attributes of the element ``<tag id=element_id>`` in the DOM (None if absent)."""
    found = re.search(rf'<{tag} id="{element_id}"[^>]*>', dom)
    return dict(re.findall(r'([\w-]+)="([^"]*)"', found.group(0))) if found else None


def _status(dom: str) -> dict[str, str]:
    status = _tag(dom, "output", "status")
    assert status is not None
    return {name.removeprefix("data-"): value for name, value in status.items()}


def _check_zone(d: str, pose: tuple[float, float, float], shape: tuple[float, float, float]) -> None:
    """The outline ``d`` is Φ(pose): every vertex at R1 or R2 [m], within μ/2 of the heading + π."""
    r1, r2, mu = shape
    points = [tuple(map(float, p.split(","))) for p in re.findall(r"[-\d.]+,[-\d.]+", d)]
    assert len(points) == 48 and d.endswith("Z")
    for x, y in points:
        r = math.hypot(x - pose[0], y - pose[1])
        off = (math.atan2(y - pose[1], x - pose[0]) - pose[2]) % (2 * math.pi) - math.pi  # from heading + π
        assert min(abs(r - r1), abs(r - r2)) < VERTEX_TOL_M and abs(off) <= mu / 2 + 1e-3


@needs_chromium
def test_the_page_draws_every_targets_zone_and_the_uav_covering_it(run_dir: Path, tmp_path: Path) -> None:
    data = _data(run_dir)
    zones, shape = data["zones"], tuple(data["shape"][n] for n in ("r1", "r2", "mu"))
    poses = {v["id"]: v["pose"] for v in data["vehicles"]}
    one = next(k for k in range(1, SLOTS + 1) if sorted(z["covered"][k] for z in zones) == [False, True])
    both = next(k for k in range(1, SLOTS + 1) if {z["covered_by"][k] for z in zones} == {"uav", "uav1"})
    for k in (one, both):
        dom = _chromium(tmp_path, run_dir / "replay.html", k)
        status = _status(dom)
        assert status["ready"] == "1" and status["errors"] == "0" and status["slot"] == str(k)
        assert status["coverage"] == " ".join(f"{z['target']}:{z['covered_by'][k] or 'none'}" for z in zones)
        info = re.search(r'<span id="info">([^<]*)</span>', dom).group(1)
        assert ", ".join(f"{z['label']}: " + (f"covered by {UAVS[z['covered_by'][k]][0]}" if z["covered"][k]
                                               else "not covered") for z in zones) in info
        assert info.endswith("; " + _member_text(data["members"], k))  # every UAV's phase, role, replan
        assert _tag(dom, "path", "zone") is None and _tag(dom, "line", "sight") is None  # UAV 0's zone: not drawn
        for j, z in enumerate(zones):
            zone, line = _tag(dom, "path", f"{z['target']}-zone"), _tag(dom, "line", f"{z['target']}-sight")
            assert zone is not None and line is not None
            assert zone["fill"] == zone["stroke"] == target_colour(j) and zone["visibility"] == "visible"
            _check_zone(zone["d"], poses[z["target"]][k], shape)
            by = z["covered_by"][k]
            if by is None:
                assert zone["fill-opacity"] == "0.05" and zone["stroke-dasharray"] == "4 3"
                assert line["visibility"] == "hidden"
                continue
            assert zone["fill-opacity"] == "0.22" and zone["stroke-dasharray"] == "none"
            assert line["visibility"] == "visible" and line["stroke"] == UAVS[by][1]
            ends = [float(line[a]) for a in ("x1", "y1", "x2", "y2")]
            assert ends == pytest.approx([*poses[z["target"]][k][:2], *poses[by][k][:2]], abs=0.01)
        assert re.search(r'<span id="legend-out" hidden="">', dom)
        legend = re.search(r'<span id="legend-zones">(.*?)</span>(?=<span class="sw" style="border)', dom).group(1)
        assert [f"background:{target_colour(j)};opacity:.5" for j in range(2)] == re.findall(r'style="([^"]*)"',
                                                                                              legend)


@needs_chromium
def test_without_the_team_tables_the_page_draws_one_uavs_zone(run_dir: Path, tmp_path: Path) -> None:
    single = tmp_path / "run"
    shutil.copytree(run_dir, single)
    (single / TEAM_CSV).unlink()
    (single / TARGETS_CSV).unlink()
    export.export_run(single, formats=["html"])
    data = _data(single)
    assert "zones" not in data and [v["id"] for v in data["vehicles"]] == ["target", "uav"]
    k = SLOTS // 2
    dom = _chromium(tmp_path, single / "replay.html", k)
    status = _status(dom)
    assert status["errors"] == "0" and status["slot"] == str(k) and "coverage" not in status
    zone, line = _tag(dom, "path", "zone"), _tag(dom, "line", "sight")
    assert zone is not None and line is not None
    assert zone["fill"] == (ZONE_COLOUR if data["in_zone"][k] else OUT_OF_ZONE_COLOUR)
    assert zone["stroke"] == ZONE_COLOUR and zone["fill-opacity"] == "0.22"
    _check_zone(zone["d"], data["target"][k], tuple(data["shape"][n] for n in ("r1", "r2", "mu")))
    assert [float(line[a]) for a in ("x1", "y1", "x2", "y2")] == pytest.approx([*data["target"][k][:2],
                                                                                *data["uav"][k][:2]])
    assert re.search(r'<g id="zones"></g>', dom) and re.search(r'<g id="sights"[^>]*></g>', dom)
    assert re.search(r'<span id="legend-out">', dom) and "zone \u03a6(q[k])</span>" in dom
    info = re.search(r'<span id="info">([^<]*)</span>', dom).group(1)
    assert ("in zone" if data["in_zone"][k] else "out of zone") in info and "covered" not in info


def test_the_curves_are_uav_0_against_the_target_it_serves(run_dir: Path) -> None:
    """κ from UAV 0's team.csv rows and d from its distance to that slot's target (steps.csv's only for target 0)."""
    curves = _data(run_dir)["metrics"]
    team = {int(r["slot"]): r for r in _rows(run_dir / TEAM_CSV) if r["uav"] == "0"}
    targets = {(int(r["slot"]), int(r["target"])): r for r in _rows(run_dir / TARGETS_CSV)}
    served: list[int] = []
    for k, r in enumerate(_rows(run_dir / "steps.csv")):
        mine = team.get(int(r["slot"]))
        if mine is None or not mine["target"]:  # no role (the last observation): steps.csv's
            continue
        j = int(mine["target"])
        pose = targets[int(r["slot"]), j]
        d = math.hypot(float(r["uav_x"]) - float(pose["target_x"]), float(r["uav_y"]) - float(pose["target_y"]))
        assert curves["d"][k] == pytest.approx(d, abs=1e-3), k
        assert curves["kappa"][k] == (pytest.approx(float(mine["disguise"]), abs=1e-3) if mine["disguise"] else None)
        if j == 0:  # against target 0: steps.csv's own numbers
            assert curves["d"][k] == pytest.approx(float(r["d"]), abs=1e-3)
        served.append(j)
    assert 0 in served and 1 in served  # UAV 0 served each target in some slot: steps.csv's d is not the curve there
