"""The team in SUMO: one UAV is exactly today's co-simulated mission; two UAVs at a junction write team.csv."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from pathlib import Path

import pytest

from covert_sumo.control import make_flight
from covert_sumo.export.datapackage import write_datapackage
from covert_sumo.mission import CovertTracker, SlotDecision, planning_w_max
from covert_sumo.model import Mission, sumo
from covert_sumo.planners import UavState, make_planner
from covert_sumo.prediction import PREDICTORS
from covert_sumo.results.reader import read_run
from covert_sumo.results.schema import TARGET_COLUMNS, TARGETS_CSV, TEAM_COLUMNS, TEAM_CSV
from covert_sumo.run_cli import summary_lines, team_lines
from covert_sumo.sim import synthetic
from covert_sumo.sim.cosim import _session, prepare, run_mission
from covert_sumo.sim.output import write_run
from covert_sumo.sim.predictor import SumoPredictionContext
from covert_sumo.sim.session import SlotTracker, default_connection
from covert_sumo.sim.tracking import SumoTracker
from covert_sumo.team.tracker import TeamTracker

SMALL = {"planner.grid_radial": 6, "planner.grid_angular": 7, "planner.heading_bins": 8, "planner.beam": 150,
         "planner.lookahead_slots": 3}


@pytest.fixture(scope="module")
def t_net(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    """A T junction: the route turns left from W to N (a road-network target may also go straight on)."""
    return synthetic.t_intersection(tmp_path_factory.mktemp("team-t"))


def _mission(t_net: tuple[Path, list[str]], **values: object) -> Mission:
    path, route = t_net
    return sumo({"net": str(path), "route": tuple(route), "sim.max_slots": 45, **SMALL, **values})


def _decisions(mission: Mission, wrap: Callable[[CovertTracker], SlotTracker]) -> list[SlotDecision]:
    """Drive the mission's SUMO session with a tracker made as run_mission makes it, wrapped by ``wrap``."""
    world = prepare(mission)
    entry = PREDICTORS.get(mission.prediction.name)
    predictor = entry.factory(mission.prediction.options, SumoPredictionContext(
        mission.uav, mission.zone, None, net=world.net, route=tuple(world.route)))

    def make(start: UavState) -> SlotTracker:
        planner = make_planner(mission.planner.name, mission.uav, mission.disguise, mission.planner.options,
                               mission.seed)
        flight = make_flight(mission.uav, planning_w_max(mission), mission.control, mission.wind, mission.seed)
        return wrap(SumoTracker(planner, predictor, mission.zone, start, mission.replanning.mode, flight=flight,
                                deviation_share=mission.replanning.deviation_share))

    return _session(default_connection(False), mission, world, gui=False).run(make).decisions


@pytest.mark.parametrize("predictor", ["route-aware", "road-network"])
def test_one_uav_team_in_sumo_decides_exactly_as_the_single_tracker(t_net: tuple[Path, list[str]],
                                                                    predictor: str) -> None:
    mission = _mission(t_net, **{"prediction.name": predictor})
    single = _decisions(mission, lambda tracker: tracker)
    team = _decisions(mission, lambda tracker: TeamTracker([tracker], mission.team, mission.uav))
    assert len(single) == len(team) > 30
    fields = ("uav_next", "speed", "turn_sign", "arc_angle", "phase", "replan_reason", "prediction_error_m")
    assert [[getattr(d, f) for f in fields] for d in team] == [[getattr(d, f) for f in fields] for d in single]


def test_two_uavs_at_a_junction_keep_apart_cover_the_other_branch_and_write_team_csv(
        t_net: tuple[Path, list[str]], tmp_path: Path) -> None:
    mission = _mission(t_net, **{"prediction.name": "road-network", "team.uavs": 2})
    record = run_mission(mission)
    assert record.team is not None and len(record.team.results) == 2
    summary = record.to_summary()["team"]
    assert isinstance(summary, dict)
    assert summary["slots_below_separation"] == 0 and summary["min_separation_m"] >= mission.team.separation_m
    ranks = {role.rank for roles in record.team.roles for role in roles if not role.assigned}
    assert 1 in ranks  # a relay flew, for the branch the assigned UAV does not cover or the offset track
    assert record.team.results[0].summary == record.result.summary  # steps.csv is UAV 0's
    out = write_run(record, tmp_path / "run")
    with (out / TEAM_CSV).open(encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    assert list(rows[0]) == [c.name for c in TEAM_COLUMNS]
    assert len(rows) == 2 * (record.result.metrics.speed.size + 1)
    assert {r["role"] for r in rows if r["role"]} <= {"assigned", "relay"}
    written = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert TEAM_CSV in written["files"] and TARGETS_CSV in written["files"]
    team = written["metrics"]["team"]
    assert 0.0 <= team["coverage_share"] <= 1.0 and len(team["targets"]) == 1 and len(team["uav_metrics"]) == 2
    lines = summary_lines(written["metrics"], mission.uav.slot_s, out)  # what `covert-sumo run` prints
    t0 = team["targets"][0]
    assert any(line.startswith("in zone after approach (UAV 0): ") for line in lines)
    assert any(line.startswith(f"team: 2 UAVs, 1 target: coverage {100 * team['coverage_share']:.2f} % "
                               f"({t0['covered_slots']} of {t0['tracked_slots']} tracked slots)") for line in lines)
    assert [line.split(" (")[0] for line in lines if line.startswith("  UAV ")] == ["  UAV 0", "  UAV 1"]
    with (out / TARGETS_CSV).open(encoding="utf-8") as stream:
        targets = list(csv.DictReader(stream))
    assert len(targets) == record.result.metrics.speed.size + 1 and {r["target"] for r in targets} == {"0"}
    covered = [r["covered"] == "True" for r in targets if r["covered"]]
    assert sum(covered) == team["targets"][0]["covered_slots"]  # no slot before the first covered one counts
    assert all((r["covered_by"] != "") == (r["covered"] == "True") for r in targets if r["covered"])
    # the data package describes team.csv too, and Frictionless validates both tables against it
    frictionless = pytest.importorskip("frictionless")
    package = write_datapackage(read_run(out), out / "datapackage.json")
    resources = json.loads(package.read_text(encoding="utf-8"))["resources"]
    assert [r["path"] for r in resources] == ["steps.csv", TEAM_CSV, TARGETS_CSV]
    assert [f["name"] for f in resources[1]["schema"]["fields"]] == [c.name for c in TEAM_COLUMNS]
    assert [f["name"] for f in resources[2]["schema"]["fields"]] == [c.name for c in TARGET_COLUMNS]
    report = frictionless.validate(package)
    assert report.valid, report.flatten(["rowNumber", "fieldName", "type", "note"])[:5]


def test_the_run_lines_of_two_targets_name_each_target_and_its_split() -> None:
    target = {"tracked_slots": 100, "covered_slots": 97, "coverage": 0.97, "longest_gap_slots": 1, "hand_offs": 2}
    team = {"uavs": 3, "targets_followed": 2, "coverage_share": 0.955, "coverage_after_split_min": 0.9,
            "longest_gap_slots": 5, "hand_offs": 4, "exposure_mean": 1.25, "min_separation_m": 12.5,
            "slots_below_separation": 0, "team_energy_j": 90_000.0,
            "targets": [{**target, "target": 0, "coverage_after_split": 0.95},
                        {**target, "target": 1, "covered_slots": 94, "coverage": 0.94, "coverage_after_split": 0.9}],
            "uav_metrics": [{"uav": u, "model": "multicopter", "slots_assigned": 100, "mean_disguise": 10.0,
                             "energy_j": 30_000.0, "length_m": 2000.0} for u in range(3)]}
    lines = team_lines(team)
    assert lines[0] == ("team: 3 UAVs, 2 targets: coverage 95.50 % (191 of 200 tracked slots), the least after a "
                        "split 90.0 %, longest gap 5 slots, hand-offs 4, exposure 1.25 UAVs in the zone per slot; "
                        "least separation 12.5 m, 0 slots below it; energy 90.0 kJ")
    assert lines[1:3] == ["  target 0: coverage 97.0 % (97 of 100), after its split 95.0 %, longest gap 1 slot, "
                          "hand-offs 2",
                          "  target 1: coverage 94.0 % (94 of 100), after its split 90.0 %, longest gap 1 slot, "
                          "hand-offs 2"]
    assert len(lines) == 6 and lines[3].startswith("  UAV 0 (multicopter): assigned 100 slots")
    team["coverage_after_split_min"] = None
    assert ", the least after a split" not in team_lines(team)[0]
    # JSON's NaN is null: a target never covered, a UAV never assigned
    team.update(coverage_share=None, exposure_mean=None)
    team["uav_metrics"][2].update(slots_assigned=1, mean_disguise=None)
    lines = team_lines(team)
    assert "coverage n/a (191 of 200 tracked slots)" in lines[0] and "exposure n/a in the zone" in lines[0]
    assert lines[5] == "  UAV 2 (multicopter): assigned 1 slot, kappa n/a, energy 30.0 kJ over 2000 m"
