"""Several targets in SUMO (``[team] targets``, ``--targets M``): two targets part, a team follows both.

One two-target mission on the shipped West-Oakland extract (route west-oakland-2, seed 1: target 1
parts after the route's fifth edge) is run twice with two UAVs and once with one UAV, once per
module. Checked against the written files: targets.csv's coverage and exposure recomputed from
team.csv and the nominal zones, the summary's per-target numbers, the parting itself, that the
runs repeat exactly, and the data package; bad ``--targets`` input is refused in one line.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_helpers import refused_run_in_process
from sumolib.geomhelper import distancePointToPolygon

from covert_sumo.export.datapackage import write_datapackage
from covert_sumo.model import Mission, sumo
from covert_sumo.results.reader import read_run
from covert_sumo.results.schema import TARGET_COLUMNS, TARGETS_CSV, TEAM_COLUMNS, TEAM_CSV
from covert_sumo.sim.cosim import prepare, run_mission
from covert_sumo.sim.output import write_run
from covert_sumo.sim.record import MissionRecord
from covert_sumo.sim.routes import KNOWN_ROUTES
from covert_sumo.zones import feasible_zone

SMALL = {"planner.grid_radial": 6, "planner.grid_angular": 7, "planner.heading_bins": 8, "planner.beam": 150,
         "planner.lookahead_slots": 3}
ROUTE = "west-oakland-2"

Rows = list[dict[str, str]]


def _mission(uavs: int) -> Mission:
    return sumo({"route": ROUTE, "seed": 1, "team.targets": 2, "team.uavs": uavs, "sim.max_slots": 200, **SMALL})


def _rows(path: Path) -> Rows:
    with path.open(encoding="utf-8", newline="") as stream:
        return list(csv.DictReader(stream))


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[MissionRecord, Path]]:
    """The two-UAV mission twice ("two", "again") and the one-UAV mission ("one"): (record, run folder)."""
    base = tmp_path_factory.mktemp("targets")
    out = {}
    for key, uavs in (("two", 2), ("again", 2), ("one", 1)):
        record = run_mission(_mission(uavs))
        out[key] = (record, write_run(record, base / key))
    return out


def _by_slot(rows: Rows, key: str) -> dict[int, dict[int, dict[str, str]]]:
    out: dict[int, dict[int, dict[str, str]]] = {}
    for r in rows:
        out.setdefault(int(r["slot"]), {})[int(r[key])] = r
    return out


def _check_targets_csv(record: MissionRecord, out: Path) -> tuple[Rows, dict[str, Any]]:
    """targets.csv against team.csv, the nominal zones and summary.json (any UAV count): (rows, summary)."""
    mission = record.mission
    targets, team = _rows(out / TARGETS_CSV), _rows(out / TEAM_CSV)
    assert list(targets[0]) == [c.name for c in TARGET_COLUMNS] and list(team[0]) == [c.name for c in TEAM_COLUMNS]
    slots = record.result.metrics.speed.size  # K
    assert len(targets) == 2 * (slots + 1)
    by_target, by_uav = _by_slot(targets, "target"), _by_slot(team, "uav")
    assert sorted(by_target) == list(range(slots + 1)) and all(set(v) == {0, 1} for v in by_target.values())
    assert all(set(v) == set(range(mission.team.uavs)) for v in by_uav.values())
    for k in range(slots + 1):
        for j in (0, 1):
            row = by_target[k][j]
            if k == slots:  # the last observation closes no slot
                assert row["covered"] == row["covered_by"] == row["exposure"] == ""
                continue
            nxt = by_target[k + 1][j]
            zone = feasible_zone((float(nxt["target_x"]), float(nxt["target_y"])), float(nxt["target_heading"]),
                                 mission.zone)
            inside = [u for u, r in sorted(by_uav[k + 1].items())
                      if zone.contains(float(r["uav_x"]), float(r["uav_y"]))]
            assert int(row["exposure"]) == len(inside), (k, j)
            assert (row["covered"] == "True") == bool(inside), (k, j)
            assert (row["covered_by"] != "") == (row["covered"] == "True"), (k, j)
            if inside:
                assigned = int(row["assigned_uav"]) if row["assigned_uav"] else None
                assert int(row["covered_by"]) == (assigned if assigned in inside else inside[0]), (k, j)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    part = summary["metrics"]["team"]
    assert part["targets_followed"] == 2 and len(part["targets"]) == 2
    splits = record.team.split_slots if record.team is not None else ()
    assert len(splits) == 2 and splits[1] is not None and splits[0] == splits[1]  # target 0 parts when target 1 does
    for j, split in enumerate(splits):
        covered = np.array([by_target[k][j]["covered"] == "True" for k in range(slots)])
        stats = part["targets"][j]
        assert int(covered.sum()) == stats["covered_slots"]
        first = int(np.argmax(covered)) if covered.any() else slots
        assert stats["tracked_slots"] == slots - first
        after = stats["coverage_after_split"]
        assert 0.0 <= after <= 1.0
        # from the slot that ends at the first observation past the parting, on to the end
        assert after == pytest.approx(float(covered[split - 1:].mean()))
    assert part["coverage_after_split_min"] == min(t["coverage_after_split"] for t in part["targets"])
    return targets, summary


def _dist(rows: Mapping[int, dict[str, str]]) -> float:
    return math.hypot(float(rows[0]["target_x"]) - float(rows[1]["target_x"]),
                      float(rows[0]["target_y"]) - float(rows[1]["target_y"]))


def test_two_uavs_follow_two_targets_that_part(runs: dict[str, tuple[MissionRecord, Path]]) -> None:
    record, out = runs["two"]
    targets, summary = _check_targets_csv(record, out)
    part = summary["metrics"]["team"]
    assert part["slots_below_separation"] == 0
    assert 0.0 <= part["exposure_mean"] <= 2.0
    assert part["coverage_after_split_min"] > 0.5  # two UAVs, two targets: both followed after the parting
    route = summary["metrics"]["route"]
    others = summary["metrics"]["other_routes"]
    assert route == list(KNOWN_ROUTES[ROUTE]) and len(others) == 1 and others[0] != route
    assert others[0] == list(prepare(record.mission).other_routes[0])
    # the run ends with the first target to leave the road: target 0's arrival, or the other's ("target-left")
    metrics = summary["metrics"]
    assert (metrics["end_reason"], metrics["end_detail"].startswith("target_1: ")) in {("arrived", False),
                                                                                       ("target-left", True)}
    # the second target really parts: close while on the shared edges, far apart at the end
    by_target = _by_slot(targets, "target")
    split = record.team.split_slots[1] if record.team is not None else None
    assert split is not None
    shared = max(_dist(by_target[k]) for k in range(split - 5))  # one follows the other on the shared edges
    assert shared < 100.0
    assert _dist(by_target[max(by_target)]) > max(100.0, 3 * shared)
    # at the split slot target 1 drives on the first edge of its own that is not route 0's
    net = prepare(record.mission).net
    p = next(i for i, (a, b) in enumerate(zip(route, others[0], strict=False)) if a != b)
    lanes = [lane.getShape() for lane in net.getEdge(others[0][p]).getLanes()]

    def off_edge_m(j: int) -> float:  # target j's distance [m] at the split slot to that edge's lanes
        xy = (float(by_target[split][j]["target_x"]), float(by_target[split][j]["target_y"]))
        return min(distancePointToPolygon(xy, shape) for shape in lanes)

    assert off_edge_m(1) < 1.0 and off_edge_m(0) > 10.0
    # the data package describes targets.csv, and Frictionless validates it
    frictionless = pytest.importorskip("frictionless")
    package = write_datapackage(read_run(out), out / "datapackage.json")
    resources = json.loads(package.read_text(encoding="utf-8"))["resources"]
    assert [r["path"] for r in resources] == ["steps.csv", TEAM_CSV, TARGETS_CSV]
    assert [f["name"] for f in resources[2]["schema"]["fields"]] == [c.name for c in TARGET_COLUMNS]
    report = frictionless.validate(package)
    assert report.valid, report.flatten(["rowNumber", "fieldName", "type", "note"])[:5]


def test_each_target_reports_its_own_predictors_resets(runs: dict[str, tuple[MissionRecord, Path]]) -> None:
    """Route known: None for every target; route hidden: each target's road-network predictor's own count."""
    record, _ = runs["two"]
    assert [t["predictor_resets"] for t in record.to_summary()["team"]["targets"]] == [None, None]  # type: ignore
    hidden = run_mission(sumo({"route": ROUTE, "seed": 1, "team.targets": 2, "team.uavs": 2, "sim.max_slots": 60,
                               "prediction.name": "road-network", **SMALL}))
    summary = hidden.to_summary()
    resets = [t["predictor_resets"] for t in summary["team"]["targets"]]  # type: ignore[index]
    assert all(isinstance(r, int) and r >= 1 for r in resets)  # the first prediction of each is a fresh one
    assert resets[0] == summary["predictor_resets"]  # the run's own number is target 0's


def test_one_uav_for_two_targets_leaves_one_uncovered_after_the_parting(
        runs: dict[str, tuple[MissionRecord, Path]]) -> None:
    record, out = runs["one"]
    targets, summary = _check_targets_csv(record, out)
    assert all(r["exposure"] in ("", "0", "1") for r in targets)
    by_target = _by_slot(targets, "target")
    far = [k for k in range(max(by_target)) if _dist(by_target[k + 1]) > 200.0]
    assert far  # the targets end far apart: one UAV cannot be in both zones
    assert all(sum(by_target[k][j]["covered"] == "True" for j in (0, 1)) <= 1 for k in far)
    assert summary["metrics"]["team"]["coverage_after_split_min"] < 1.0
    assert summary["metrics"]["team"]["slots_below_separation"] == 0


def test_the_two_target_mission_repeats_exactly(runs: dict[str, tuple[MissionRecord, Path]]) -> None:
    (_, first), (_, again) = runs["two"], runs["again"]
    assert _rows(first / TARGETS_CSV) == _rows(again / TARGETS_CSV)
    numeric = [c.name for c in TEAM_COLUMNS if c.dtype in ("int", "float")]
    assert len(numeric) > 5
    assert [[r[c] for c in numeric] for r in _rows(first / TEAM_CSV)] == \
        [[r[c] for c in numeric] for r in _rows(again / TEAM_CSV)]
    assert [r["role"] for r in _rows(first / TEAM_CSV)] == [r["role"] for r in _rows(again / TEAM_CSV)]


@pytest.mark.parametrize(("flags", "needles"), [
    (["--targets", "0"], ["[team]", "targets = 0", "<= 4"]),
    (["--targets", "5"], ["[team]", "targets = 5", "<= 4"]),
    ([f"--route={KNOWN_ROUTES['helsinki-1'][0]},{KNOWN_ROUTES['helsinki-1'][1]}", "--targets", "2"],
     ["team.targets = 2", "0 usable partings", "accepted is team.targets <= 1"]),
    (["--targets", "2", "--team-routes", "no-such-edge"], ["team.routes #1 (target 1)", "no-such-edge"]),
    (["--targets", "3", "--team-routes", "helsinki-2"], ["routes has 1 entries", "targets - 1 = 2"]),
    (["--targets", "3", "--team-routes", "helsinki-2,auto"], ["routes = ", "not 'auto'"]),
    # an edge the network does not have (West Oakland's on the Helsinki network)
    (["--targets", "2", "--team-routes", f"{KNOWN_ROUTES['helsinki-1'][0]} {KNOWN_ROUTES['west-oakland-1'][0]}"],
     ["team.routes #1 (target 1)"]),
])
def test_bad_targets_are_refused_in_one_line_writing_nothing(flags: list[str], needles: list[str], tmp_path: Path,
                                                             capfd: pytest.CaptureFixture[str]) -> None:
    line = refused_run_in_process(capfd, tmp_path, *flags)
    for needle in needles:
        assert needle in line, (needle, line)


def test_several_targets_on_a_synthetic_road_are_refused(tmp_path: Path) -> None:
    """``sweep`` flies synthetic roads: --targets 2 is refused in one line before anything is flown or written."""
    proc = subprocess.run([sys.executable, "-m", "covert_sumo.cli", "sweep", "--road", "road1", "--slots", "5",
                           "--targets", "2"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    assert "team.targets = 2 on a synthetic road" in lines[0] and "accepted is team.targets = 1" in lines[0]
    assert proc.stdout == "" and not list(tmp_path.iterdir())


def test_targets_drive_the_routes_the_mission_gives_them(tmp_path: Path) -> None:
    """``team.routes``: target 1 goes straight on where target 0 turns left, on the routes as given."""
    from covert_sumo.sim import synthetic

    net, route = synthetic.t_intersection(tmp_path)
    mission = sumo({"net": str(net), "route": tuple(route), "team.targets": 2, "team.uavs": 2,
                    "team.routes": ("W2C C2E",), "sim.max_slots": 40, **SMALL})
    assert prepare(mission).other_routes == (["W2C", "C2E"],)
    record = run_mission(mission)
    assert record.facts.other_routes == (("W2C", "C2E"),)
    assert record.team is not None and len(record.team.target_poses) == 2
    far = record.team.target_poses[1][-1]
    assert far[0] > 20.0 and abs(far[1]) < 10.0  # target 1 drove east along the E arm, not north


HILL_M = 5.0  # the hill road's top [m]: the two targets, one behind the other, are at different heights on it
LAYER_M = 10.0  # UAV 1 flies this far above UAV 0 [m]
FCD_IDS = ["uav", "uav1", "target", "target1"]  # uav_fcd.xml's vehicles in each timestep: every UAV, every target


@pytest.fixture(scope="module")
def hill_team(tmp_path_factory: pytest.TempPathFactory) -> tuple[MissionRecord, Path]:
    """Two UAVs in 10 m layers following two targets over the hill road (target 1 drives behind target 0)."""
    from covert_sumo.sim import synthetic

    base = tmp_path_factory.mktemp("hill-team")
    net, route = synthetic.hill_road(base / "net", HILL_M)
    mission = sumo({"net": str(net), "route": tuple(route), "team.targets": 2, "team.uavs": 2,
                    "team.routes": (" ".join(route),), "team.layer_spacing_m": LAYER_M, "sim.max_slots": 40, **SMALL})
    record = run_mission(mission)
    return record, write_run(record, base / "run")


def test_targets_csv_has_sumos_z_of_every_target_and_team_csv_every_uavs(
        hill_team: tuple[MissionRecord, Path]) -> None:
    from covert_sumo.sim.synthetic import hill_profile_z

    _, out = hill_team
    steps = {int(r["slot"]): r for r in _rows(out / "steps.csv")}
    targets = _by_slot(_rows(out / TARGETS_CSV), "target")
    for k, row in steps.items():
        assert targets[k][0]["target_z"] == row["target_z"]  # target 0's is steps.csv's
        for j in (0, 1):  # SUMO's z of the front bumper on the lane: the hill's profile there
            x, z = float(targets[k][j]["target_x"]), float(targets[k][j]["target_z"])
            assert z == pytest.approx(hill_profile_z(x, HILL_M, 100.0, 200.0), abs=0.05), (k, j)
    apart = [abs(float(targets[k][0]["target_z"]) - float(targets[k][1]["target_z"])) for k in targets]
    assert max(apart) > 1.0  # target 1 is not at target 0's height (nor on the ground)
    for r in _rows(out / TEAM_CSV):
        assert float(r["uav_z"]) == pytest.approx(float(steps[int(r["slot"])]["uav_z"]) + float(r["uav_layer_m"]))
    assert {float(r["uav_layer_m"]) for r in _rows(out / TEAM_CSV) if r["uav"] == "1"} == {LAYER_M}


def test_uav_fcd_xml_has_every_uav_and_target_and_is_valid(hill_team: tuple[MissionRecord, Path]) -> None:
    from lxml import etree

    from covert_sumo.sim.network import SUMO_HOME

    record, out = hill_team
    schema = etree.XMLSchema(file=str(Path(SUMO_HOME) / "data" / "xsd" / "fcd_file.xsd"))
    doc = etree.parse(str(out / "uav_fcd.xml"))
    assert schema.validate(doc), schema.error_log
    timesteps = doc.getroot().findall("timestep")
    team, targets = _by_slot(_rows(out / TEAM_CSV), "uav"), _by_slot(_rows(out / TARGETS_CSV), "target")
    assert len(timesteps) == len(team) == record.result.metrics.speed.size + 1
    lanes = set()
    for k, step in enumerate(timesteps):
        vehicles = {v.get("id"): v for v in step.findall("vehicle")}
        assert [v.get("id") for v in step.findall("vehicle")] == FCD_IDS
        for vid, row in (("uav", team[k][0]), ("uav1", team[k][1]), ("target", targets[k][0]),
                         ("target1", targets[k][1])):
            role = vid.rstrip("1")
            got = [float(vehicles[vid].get(a)) for a in ("x", "y", "z")]
            assert got == pytest.approx([float(row[f"{role}_{a}"]) for a in ("x", "y", "z")], abs=1e-4), (k, vid)
            assert vehicles[vid].get("type") == ("uav" if role == "uav" else "covert_target")
        assert vehicles["uav1"].get("lane") == ""
        lanes.add(vehicles["target1"].get("lane"))
    assert lanes == {"W2E_0"}  # the targets' lanes are SUMO's


def test_the_data_package_describes_the_z_columns(hill_team: tuple[MissionRecord, Path]) -> None:
    _, out = hill_team
    frictionless = pytest.importorskip("frictionless")
    package = write_datapackage(read_run(out), out / "datapackage.json")
    resources = {r["name"]: r for r in json.loads(package.read_text(encoding="utf-8"))["resources"]}
    fields = {name: {f["name"]: f for f in resources[name]["schema"]["fields"]} for name in ("team", "targets")}
    assert fields["team"]["uav_z"]["type"] == fields["targets"]["target_z"]["type"] == "number"
    assert fields["team"]["uav_z"]["unit"] == fields["targets"]["target_z"]["unit"] == "m"
    report = frictionless.validate(package)
    assert report.valid, report.flatten(["rowNumber", "fieldName", "type", "note"])[:5]


def test_a_synthetic_teams_tables_have_no_z() -> None:
    from covert_sumo.model import synthetic
    from covert_sumo.results.writer import team_files
    from covert_sumo.roads import paper_road
    from covert_sumo.team.tracker import fly_team_synthetic

    mission = synthetic("road1", 10, {"team.uavs": 2, **SMALL})
    files = team_files(fly_team_synthetic(mission, paper_road("road1")), mission)
    team, targets = (list(csv.DictReader(files[name].splitlines())) for name in (TEAM_CSV, TARGETS_CSV))
    assert list(team[0]) == [c.name for c in TEAM_COLUMNS] and list(targets[0]) == [c.name for c in TARGET_COLUMNS]
    assert {r["uav_z"] for r in team} == {r["target_z"] for r in targets} == {""}  # as steps.csv, no z
