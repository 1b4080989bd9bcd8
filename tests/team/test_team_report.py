"""The report's team sections read team batches: one row per prediction and team size, separation kept."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from cli_helpers import t_junction_batch

from covert_sumo.studies.report.analysis import load_batch
from covert_sumo.studies.report.team import (
    _after_split,
    section_team,
    section_team_ahead,
    section_team_best,
    section_team_branch_turns,
    section_team_hedge,
    section_team_layers,
    section_team_layers_seeds,
    section_team_margin,
    section_team_mixed,
    section_team_prediction,
    section_team_relay,
    section_team_rules,
    section_team_split,
    section_team_split_other_seeds,
    section_team_split_prediction,
    section_team_split_seeds,
    section_team_switch,
    section_team_turn_ahead,
    section_team_turn_ahead_hidden,
)


@pytest.fixture(scope="module")
def same_team(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A `team` batch on the T junction, route known, one and two UAVs: the twin the other sections pair with."""
    return t_junction_batch(tmp_path_factory.mktemp("same"), "team", ["route", "predictor", "team.uavs"],
                            'seed = [1]\npredictor = ["route-aware"]\n"team.uavs" = [1, 2]', max_slots=25)


def test_the_team_section_pools_a_team_batch(tmp_path) -> None:
    results = t_junction_batch(tmp_path, "team", ["route", "predictor", "team.uavs"],
                               'seed = [1]\npredictor = ["route-aware", "road-network"]\n"team.uavs" = [1, 2]',
                               max_slots=30)
    lines, claims = section_team(load_batch(results, "team"))
    rows = [line.split(" | ") for line in lines if line.startswith("| five routes |")]
    assert [(row[1], row[2], row[3]) for row in rows] == [("route known", "1", "1"), ("route known", "2", "1"),
                                                          ("route hidden", "1", "1"), ("route hidden", "2", "1")]
    assert claims == []
    for row in rows:
        coverage = float(row[4].rstrip(" %"))
        assert 0.0 < coverage <= 100.0
        if row[2] == "2":
            assert 0.0 < float(row[8]) <= 2.0  # exposure: UAVs in the zone per tracked slot
            assert row[9] in ("0 of 1", "1 of 1") and row[10].endswith(" m") and row[11].startswith("0 ")
        else:
            assert row[5] == "–" and row[8] == "–" and row[9] == "–"
    verdict = next(line for line in lines if line.startswith("The issue's target"))
    two = [float(row[4].rstrip(" %")) for row in rows if row[2] == "2"]
    for label, value in zip(("route known", "route hidden"), two, strict=True):
        assert f"{label}: {value:.2f} % ({'met' if value >= 99.5 else 'not met'})" in verdict
    assert section_team(None)[0][2].startswith("Not measured")


def test_the_split_and_relay_sections_read_their_batches(tmp_path) -> None:
    results = t_junction_batch(tmp_path / "split", "team-split", ["route", "team.uavs"],
                               'seed = [1]\n"team.uavs" = [2]\n"team.targets" = [2]', max_slots=40)
    lines, _ = section_team_split(load_batch(results, "team-split"))
    row = next(line.split(" | ") for line in lines if line.startswith("| all routes |"))
    assert row[1] == "2" and row[2] == "–" and row[3] == "1"  # two UAVs for two targets: no relay
    lesser, least = (float(v.rstrip(" %")) for v in row[4].split(", "))
    assert lesser == least and 0.0 <= lesser <= 100.0  # one run: its mean is its least
    each = [float(v.rstrip(" %")) for v in row[5].split(", ")]  # target 0's and target 1's, one run each
    assert len(each) == 2 and min(each) == lesser
    assert row[6] == ("1 of 1" if lesser >= 95.0 else "0 of 1") and row[11].startswith("0")
    assert any(line.startswith("The issue's target, each target ≥ 95 %") for line in lines)
    results = t_junction_batch(tmp_path / "predicted", "team-split-prediction", ["route", "predictor"],
                               '[[grid]]\nseed = [1]\n"team.uavs" = [2]\n"team.targets" = [2]\n'
                               'predictor = "route-aware"\n"prediction.start_hedge_slots" = [0, 1]\n'
                               '[[grid]]\nseed = [1]\n"team.uavs" = [2]\n"team.targets" = [2]\npredictor = "oracle"',
                               max_slots=40)
    lines, _ = section_team_split_prediction(load_batch(results, "team-split-prediction"))
    rows = [line.split(" | ") for line in lines if line.startswith("| five routes |")]
    assert [(row[1], row[2]) for row in rows] == [("routes known", "1"), ("routes known, start hedge", "1"),
                                                  ("perfect prediction", "1")]
    for row in rows:  # one run each: its lesser target's mean is its least, and it meets the target or not
        lesser, least = (float(v.rstrip(" %")) for v in row[3].split(", "))
        assert lesser == least and row[5] == ("1 of 1" if lesser >= 95.0 else "0 of 1")
    assert next(line for line in lines if line.startswith("The issue's target over the five routes")).count(
        " of 1 runs") == 3
    assert section_team_split_prediction(None)[0][2].startswith("Not measured")
    results = t_junction_batch(tmp_path / "dealt", "team-split", ["route", "team.uavs", "team.relay_by_coverage"],
                               'seed = [1]\n"team.uavs" = [3]\n"team.targets" = [2]\n'
                               '"team.relay_by_coverage" = [true, false]', max_slots=20)
    lines, _ = section_team_split(load_batch(results, "team-split"))
    rows = [line.split(" | ") for line in lines if line.startswith("| all routes |")]
    assert [(row[1], row[2], row[3]) for row in rows] == [("3", "by coverage", "1"), ("3", "r mod M", "1")]
    verdict = next(line for line in lines if line.startswith("The issue's target"))
    assert "3 UAVs, relays by coverage: " in verdict and "3 UAVs, relays r mod M: " in verdict
    results = t_junction_batch(tmp_path / "relay", "team-relay", ["team.relay_offset_m", "team.relay_turn_rad"],
                               'seed = [1]\n"team.uavs" = [2]\n"team.relay_offset_m" = [0.0, -60.0]\n'
                               '"team.relay_turn_rad" = [0.7853981633974483, 3.141592653589793]', max_slots=20)
    lines, _ = section_team_relay(load_batch(results, "team-relay"))
    rows = [line.split(" | ") for line in lines if line.startswith("| 0 m |") or line.startswith("| -60 m |")]
    assert [(row[0], row[1], row[2]) for row in rows] == [("| 0 m", "45°", "1"), ("| 0 m", "never (π)", "1"),
                                                          ("| -60 m", "45°", "1"), ("| -60 m", "never (π)", "1")]
    assert all(0.0 <= float(row[3].rstrip(" %")) <= 100.0 and float(row[6].rstrip(" |")) > 0.0 for row in rows)
    assert section_team_split(None)[0][2].startswith("Not measured")
    assert section_team_relay(None)[0][2].startswith("Not measured")


def _one_parted_run_each(rows: list[list[str]]) -> None:
    """Rows of a split-arms table over one run each on the T junction, whose targets part."""
    for row in rows:
        assert row[5] in ("1 of 1", "0 of 1") and row[7] == "0 |"  # parted, no slot below the separation
        lesser, least = (float(v.rstrip(" %")) for v in row[3].split(", "))  # one run: its mean is its least
        assert lesser == least and (row[5] == "1 of 1") == (lesser >= 95.0)
        assert min(float(v.rstrip(" %")) for v in row[4].split(", ")) == lesser  # the lesser of each target's


def test_the_split_seeds_section_has_a_row_per_team_size(tmp_path) -> None:
    arm = '[[grid]]\nseed = [1]\n"team.targets" = [2]\nprediction_signal_timing = false\n'
    results = t_junction_batch(tmp_path, "team-split-seeds",
                               ["predictor", "prediction_signal_timing", "prediction.start_hedge_slots",
                                "prediction.base_m", "team.uavs", "route"],
                               arm + '"team.uavs" = [2, 3]\npredictor = "route-aware"\n'
                               '"prediction.start_hedge_slots" = [0, 1]\n'
                               + arm + '"team.uavs" = [2]\npredictor = "route-aware"\n"prediction.base_m" = 0.0\n'
                               '"prediction.growth_m_per_slot" = 0.0\n"prediction.heading_spread" = false\n'
                               + arm + '"team.uavs" = [2]\npredictor = "oracle"', max_slots=30)
    lines, _ = section_team_split_seeds(load_batch(results, "team-split-seeds"))
    rows = [line.split(" | ") for line in lines if line.startswith("| five routes |")]
    assert [(row[1], row[2]) for row in rows] == [("two UAVs", "1"), ("three UAVs", "1"),
                                                  ("two UAVs, start hedge", "1"),
                                                  ("two UAVs, prediction taken as exact", "1"),
                                                  ("two UAVs, perfect prediction", "1")]
    _one_parted_run_each(rows)
    verdict = next(line for line in lines if line.startswith("The issue's target over the five routes"))
    assert "two UAVs: " in verdict and "three UAVs: " in verdict and "perfect prediction: " in verdict
    assert section_team_split_seeds(None)[0][2].startswith("Not measured")


def test_the_split_other_seeds_section_pairs_team_size_with_the_radius_growth(tmp_path) -> None:
    grid = '[[grid]]\nseed = [1]\n"team.targets" = [2]\n"team.uavs" = [2, 3]\n'
    results = t_junction_batch(tmp_path, "team-split-other-seeds",
                               ["predictor", "prediction.growth_m_per_slot", "team.uavs", "route"],
                               grid + 'predictor = "route-aware"\n"prediction.growth_m_per_slot" = [1.0, 0.5]\n'
                               + grid + 'predictor = "oracle"', max_slots=30)
    lines, _ = section_team_split_other_seeds(load_batch(results, "team-split-other-seeds"))
    rows = [line.split(" | ") for line in lines if line.startswith("| five routes |")]
    assert [(row[1], row[2]) for row in rows] == [("two UAVs", "1"), ("three UAVs", "1"),
                                                  ("two UAVs, radius growth 0.5 m/slot", "1"),
                                                  ("three UAVs, radius growth 0.5 m/slot", "1"),
                                                  ("two UAVs, perfect prediction", "1"),
                                                  ("three UAVs, perfect prediction", "1")]
    _one_parted_run_each(rows)
    verdict = next(line for line in lines if line.startswith("The issue's target over the five routes"))
    assert verdict.count(" of 1 runs") == 6
    assert section_team_split_other_seeds(None)[0][2].startswith("Not measured")


def test_the_split_cells_count_only_the_runs_whose_targets_parted() -> None:
    def run(after: tuple[float | None, float | None]) -> dict:
        targets = [{"covered_slots": 9, "tracked_slots": 10, "coverage_after_split": a} for a in after]
        least = None if None in after else min(after)
        return {"coverage_after_split_min": least, "team": {"targets": targets}}

    ms = [run((1.0, 0.97)), run((0.90, 0.98)), run((None, None))]  # the third never parted
    assert _after_split(ms) == (("93.5 %, 90.0 %", "95.0 %, 97.5 %", "1 of 2 (1 not parted)", "90.00 %"),
                                "1 of 2 runs (1 not parted), each target 95.0 %, 97.5 % averaged over runs")
    assert _after_split(ms[:2])[1] == "1 of 2 runs, each target 95.0 %, 97.5 % averaged over runs"
    assert _after_split(ms[2:])[0][:3] == ("–", "–", "0 of 0 (1 not parted)")
    assert _after_split(ms[2:])[1] == "0 of 0 runs (1 not parted)"
    three = run((0.96, 0.99)), run((0.98, 0.97))  # a third target: never parted in one run (null), no slot in the other
    three[0]["team"]["targets"].append({"covered_slots": 9, "tracked_slots": 10, "coverage_after_split": None})
    three[1]["team"]["targets"].append({"covered_slots": 9, "tracked_slots": 10, "coverage_after_split": math.nan})
    assert _after_split(list(three))[0][1] == "97.0 %, 98.0 %, –"


def test_the_layers_section_sets_layered_runs_beside_one_altitude(tmp_path) -> None:
    grid = 'seed = [1]\npredictor = ["route-aware"]\n"team.uavs" = [2]'
    layered = t_junction_batch(tmp_path / "layers", "team-layers", ["route", "predictor", "team.uavs"],
                               grid + '\n"team.layer_spacing_m" = [10.0]', max_slots=25)
    flat = t_junction_batch(tmp_path / "flat", "team", ["route", "predictor", "team.uavs"], grid, max_slots=25)
    lines, _ = section_team_layers(load_batch(layered, "team-layers"), load_batch(flat, "team"))
    row = next(line.split(" | ") for line in lines if line.startswith("| route known |"))
    assert row[1] == "2" and row[2] == "1" and row[7] == "1"  # one layered run, its one-altitude twin
    assert float(row[5].rstrip(" m")) >= 10.0 and row[6] == "0"  # 3-D distance at least a layer apart
    assert 0.0 < float(row[3].rstrip(" %")) <= 100.0 and 0.0 < float(row[8].rstrip(" %")) <= 100.0
    assert section_team_layers(None, None)[0][2].startswith("Not measured")


def _rows(lines: list[str]) -> dict[str, list[str]]:
    """The rows of a team section's table for the T junction's route, by their second cell."""
    rows = [line.split(" | ") for line in lines if line.startswith("| five routes |")]
    return {row[1]: row for row in rows}


def test_the_ahead_sections_pair_the_seeds_with_and_without_the_rule(tmp_path) -> None:
    for case, (name, section, grid, labels) in enumerate((
            ("team-ahead", section_team_ahead, '"team.relay_ahead" = [false, true]', ("off", "on")),
            ("team-turn-ahead", section_team_turn_ahead, '"team.relay_turn_ahead_m" = [0.0, 80.0]', ("0 m", "80 m")),
            ("team-hedge-seeds", section_team_hedge, '"prediction.start_hedge_slots" = [0, 1]', ("off", "1 slot")),
            ("team-hedge-seeds", section_team_hedge, '"prediction.growth_m_per_slot" = [1.0, 0.5]',
             ("off", "off, radius growth 0.5 m/slot")),
            ("team-hedge-hidden", lambda b: section_team_hedge(b, "team-hedge-hidden"),
             '"prediction.start_hedge_slots" = [0, 1]\npredictor = "road-network"', ("off", "1 slot")),
            ("team-branch-turns", section_team_branch_turns,
             '"team.relay_branch_turns" = [false, true]\npredictor = "road-network"', ("off", "on")),
            ("team-branch-turns-three", lambda b: section_team_branch_turns(b, "team-branch-turns-three"),
             '"team.relay_branch_turns" = [false, true]\npredictor = "road-network"', ("off", "on")))):
        key = grid.split(" = ")[0].strip('"')
        results = t_junction_batch(tmp_path / str(case), name, ["route", key], f'seed = [1]\n"team.uavs" = [2]\n{grid}',
                                   max_slots=20)
        rows = _rows(section(load_batch(results, name))[0])
        off, on = labels
        assert set(rows) == {off, on} and rows[off][2] == rows[on][2] == "1"
        covered = {k: float(rows[k][3].rstrip(" %")) for k in labels}
        assert rows[on][6] == ("1 of 1" if covered[on] >= covered[off] else "0 of 1") and rows[off][6] == "–"
        assert rows[on][7] == rows[off][7] == "0 |"  # no slot below the separation
        assert section(None)[0][2].startswith("Not measured")
        if name.startswith("team-branch-turns"):  # a table per zone margin and seed set, each with the verdict
            lines = section(load_batch(results, name))[0]
            assert "seeds 1-10, zone margin 0 m:" in lines and "seeds 11-20, zone margin 0 m:" not in lines
            assert sum(line.startswith("The issue's target") for line in lines) == 1
            lost = next(line for line in lines if line.startswith("Slots lost over the five routes: off "))
            tracked = {r["labels"]["team.relay_branch_turns"]: r["metrics"]["team"]["targets"][0]
                       for r in load_batch(results, name).finished_rows()}
            assert lost == "Slots lost over the five routes: " + "; ".join(
                f"{'on' if on else 'off'} {t['tracked_slots'] - t['covered_slots']:,} of {t['tracked_slots']:,}"
                for on, t in sorted(tracked.items())) + "."
        if name == "team-hedge-seeds":  # while no 'off' run has finished, the other arms are shown unpaired
            batch = load_batch(results, name)
            assert batch is not None
            off_value = 0 if key == "prediction.start_hedge_slots" else 1.0
            batch.rows = [r for r in batch.rows if r["labels"].get(key) != off_value]
            assert set(_rows(section(batch)[0])) == {on} and _rows(section(batch)[0])[on][6] == "0 of 0"


def test_the_layer_seeds_section_sets_three_uavs_beside_two_per_prediction_and_seed_set(tmp_path) -> None:
    name = "team-layers-seeds"
    results = t_junction_batch(tmp_path, name, ["predictor", "team.uavs", "route"],
                               'seed = [1, 11]\n"team.uavs" = [2, 3]\npredictor = ["route-aware"]', max_slots=20)
    batch = load_batch(results, name)
    assert batch is not None
    lines = section_team_layers_seeds(batch)[0]
    heads = [i for i, line in enumerate(lines) if line.endswith(":")]
    assert [lines[i] for i in heads] == ["route known, seeds 1-10:", "route known, seeds 11-20:"]
    for (start, end), seed in zip(((heads[0], heads[1]), (heads[1], len(lines))), (1, 11), strict=True):
        block = lines[start:end]
        rows = _rows(block)
        assert set(rows) == {"2 UAVs", "3 UAVs"} and rows["2 UAVs"][6] == "–"
        covered = {k: float(rows[k][3].rstrip(" %")) for k in rows}
        assert rows["3 UAVs"][6] == ("1 of 1" if covered["3 UAVs"] >= covered["2 UAVs"] else "0 of 1")
        t = {int(r["labels"]["team.uavs"]): r["metrics"]["team"]["targets"][0] for r in batch.finished_rows()
             if int(r["labels"]["seed"]) == seed}
        assert "Slots lost over the five routes: " + "; ".join(
            f"{k} UAVs {t[k]['tracked_slots'] - t[k]['covered_slots']:,} of {t[k]['tracked_slots']:,}"
            for k in (2, 3)) + "." in block
        verdict = next(line for line in block if line.startswith("The issue's target"))
        assert "(2 UAVs; " in verdict  # the issue's target is two UAVs'
    assert section_team_layers_seeds(None)[0][2].startswith("Not measured")


def test_the_hidden_turn_ahead_section_pairs_each_look_ahead_with_the_default(tmp_path) -> None:
    name = "team-turn-ahead-hidden"
    results = t_junction_batch(tmp_path, name, ["team.relay_turn_ahead_m", "route"],
                               'seed = [1]\n"team.uavs" = [2]\npredictor = "road-network"\n'
                               '"team.relay_turn_ahead_m" = [80.0, 250.0]', max_slots=20)
    batch = load_batch(results, name)
    assert batch is not None
    lines = section_team_turn_ahead_hidden(batch)[0]
    assert [line for line in lines if line.endswith(":")] == ["seeds 1-10:"]  # no run of seeds 11-20
    rows = _rows(lines)
    assert set(rows) == {"80 m", "250 m"} and rows["80 m"][6] == "–"
    covered = {k: float(rows[k][3].rstrip(" %")) for k in rows}
    assert rows["250 m"][6] == ("1 of 1" if covered["250 m"] >= covered["80 m"] else "0 of 1")
    assert sum(line.startswith("The issue's target") for line in lines) == 1
    assert section_team_turn_ahead_hidden(None)[0][2].startswith("Not measured")


def test_the_mixed_and_best_sections_set_their_runs_beside_the_team_batch(tmp_path, same_team) -> None:
    mixed = t_junction_batch(tmp_path / "mixed", "team-mixed", ["route"],
                             'seed = [1]\n"team.uavs" = [2]\n"team.uav" = [[{model = "fixed-wing"}]]', max_slots=25)
    lines, _ = section_team_mixed(load_batch(mixed, "team-mixed"), load_batch(same_team, "team"))
    row = next(line.split(" | ") for line in lines if line.startswith("| five routes |"))
    assert row[1] == "1" and 0.0 < float(row[2].rstrip(" %")) <= 100.0
    assert 0 <= int(row[3].rstrip(" %")) <= 100  # the fixed-wing's share of the assigned slots
    assert row[5].endswith("(1)") and row[6].endswith("(1)") and row[7] in ("0 of 1", "1 of 1")
    assert row[9] == "0 |"
    assert section_team_mixed(None, None)[0][2].startswith("Not measured")
    best = t_junction_batch(tmp_path / "best", "team-best", ["team.zone_margin_m", "team.relay_fill_gaps", "route"],
                            'seed = [1]\n"team.uavs" = [2]\n"team.layer_spacing_m" = [10.0]\n'
                            '"team.zone_margin_m" = [2.0, 0.0]\n"team.relay_fill_gaps" = [true, false]', max_slots=25)
    lines, _ = section_team_best(load_batch(best, "team-best"), load_batch(same_team, "team"))
    rows = {row[1]: row for row in (line.split(" | ") for line in lines if line.startswith("| five routes |"))}
    assert list(rows) == ["one altitude", "layers, zone margin 2 m, gap filling on",
                          "layers, zone margin 2 m, gap filling off", "layers, gap filling on",
                          "layers, gap filling off"]  # no margin named at 0 m
    coverages = {k: float(row[3].rstrip(" %")) for k, row in rows.items()}
    assert all(row[2] == "1" and 0.0 < coverages[k] <= 100.0 and row[6] == "0 |" for k, row in rows.items())
    assert rows["one altitude"][5] == "–"
    assert rows["layers, zone margin 2 m, gap filling on"][5] in ("0 of 1", "1 of 1")
    verdict = next(line for line in lines if line.startswith("The issue's target"))
    top = max(coverages.values())
    assert f"best {top:.2f} %" in verdict and ("not met" in verdict) == (top < 99.5)


def test_the_rules_section_sets_the_defaults_beside_the_rules_before(tmp_path, same_team) -> None:
    before = t_junction_batch(tmp_path / "rules", "team-rules", ["route", "predictor"],
                              'seed = [1]\npredictor = ["route-aware"]\n"team.uavs" = [2]\n'
                              '"team.relay_turn_ahead_m" = [0.0]\n"team.relay_fill_gaps" = [false]', max_slots=25)
    lines, _ = section_team_rules(load_batch(before, "team-rules"), load_batch(same_team, "team"))
    rows = {row[1]: row for row in (line.split(" | ") for line in lines if line.startswith("| five routes |"))}
    assert set(rows) == {"rules before", "defaults"} and "Route known:" in lines
    assert rows["defaults"][2] == "1" and rows["defaults"][5] in ("0 of 1", "1 of 1")
    assert section_team_rules(None, None)[0][2].startswith("Not measured")


def test_the_margin_section_sets_each_margin_run_beside_its_twin_without(tmp_path, same_team) -> None:
    margin = t_junction_batch(tmp_path / "margin", "team-margin",
                              ["team.layer_spacing_m", "predictor", "team.zone_margin_m", "route"],
                              'seed = [1]\n"team.uavs" = [2]\npredictor = ["route-aware", "road-network"]\n'
                              '"team.zone_margin_m" = [2.0]', max_slots=25)
    lines, _ = section_team_margin(load_batch(margin, "team-margin"), load_batch(same_team, "team"))
    assert "one target, one altitude, route known:" in lines  # route hidden: no twin, no table
    assert "one target, one altitude, route hidden:" not in lines and "two targets that part:" not in lines
    table = lines[lines.index("one target, one altitude, route known:"):]
    rows = [line.split(" | ") for line in table if line.startswith("| five routes |")][:2]
    assert [row[1] for row in rows] == ["0 m", "2 m"] and all(row[2] == "1" for row in rows)
    assert rows[0][5] == "–" and rows[1][5] in ("0 of 1", "1 of 1")
    assert section_team_margin(None, None)[0][2].startswith("Not measured")


def test_the_margin_section_sets_two_targets_that_part_beside_the_split_batch(tmp_path) -> None:
    grid = 'seed = [1]\n"team.uavs" = [2]\n"team.targets" = [2]'
    margin = t_junction_batch(tmp_path / "margin", "team-margin",
                              ["team.targets", "team.layer_spacing_m", "predictor", "team.zone_margin_m", "route"],
                              grid + '\n"team.zone_margin_m" = [2.0]', max_slots=40)
    split = t_junction_batch(tmp_path / "split", "team-split", ["route", "team.uavs"], grid, max_slots=40)
    lines, _ = section_team_margin(load_batch(margin, "team-margin"), None, load_batch(split, "team-split"))
    assert not any(line.startswith("one target") for line in lines)  # no one-target runs: no such table
    rows = [line.split(" | ") for line in lines[lines.index("two targets that part:"):]
            if line.startswith("| five routes |")]
    assert [(row[1], row[2], row[3]) for row in rows] == [("one altitude", "0 m", "1"), ("one altitude", "2 m", "1")]
    twin = next(line.split(" | ") for line in section_team_split(load_batch(split, "team-split"))[0]
                if line.startswith("| five routes |"))
    assert rows[0][4:8] == twin[4:8]  # lesser, each target, both >= 95 %, both pooled
    assert rows[1][6] in ("0 of 1", "1 of 1") and rows[1][8] == "0 |"


def test_the_switch_section_sets_each_penalty_beside_the_default_in_team_best(tmp_path) -> None:
    layers = 'seed = [1]\n"team.uavs" = [2]\n"team.layer_spacing_m" = [10.0]\n"team.zone_margin_m" = [2.0]\n'
    best = t_junction_batch(tmp_path / "best", "team-best", ["team.zone_margin_m", "team.relay_fill_gaps", "route"],
                            layers + '"team.relay_fill_gaps" = [true, false]', max_slots=25)
    switch = t_junction_batch(tmp_path / "switch", "team-switch", ["team.switch_penalty_m", "route"],
                              layers + '"team.switch_penalty_m" = [0.0, 20000.0]', max_slots=25)
    lines, _ = section_team_switch(load_batch(switch, "team-switch"), load_batch(best, "team-best"))
    rows = {row[1]: row for row in (line.split(" | ") for line in lines if line.startswith("| five routes |"))}
    assert list(rows) == ["switch penalty 5000 m (default)", "switch penalty 0 m", "switch penalty 20000 m"]
    assert all(row[2] == "1" and 0.0 < float(row[3].rstrip(" %")) <= 100.0 for row in rows.values())
    assert rows["switch penalty 5000 m (default)"][6] == "–"  # the baseline is not paired with itself
    assert all(rows[k][6] in ("0 of 1", "1 of 1") for k in ("switch penalty 0 m", "switch penalty 20000 m"))
    assert any(line.startswith("The issue's target") for line in lines)
    assert section_team_switch(None, None)[0][2] == "Not measured: run `covert-sumo batch scenarios/team-switch.toml`."


def test_the_prediction_section_sets_each_predictor_beside_the_route_known_twin(tmp_path) -> None:
    results = t_junction_batch(tmp_path, "team-prediction", ["predictor", "prediction_signal_timing",
                                                             "prediction.start_hedge_slots", "prediction.base_m",
                                                             "prediction.growth_m_per_slot", "team.uavs", "route"],
                               '[[grid]]\nseed = [1]\n"team.uavs" = [1, 2]\n"team.layer_spacing_m" = [10.0]\n'
                               'predictor = "route-aware"\nprediction_signal_timing = [false, true]\n'
                               '[[grid]]\nseed = [1]\n"team.uavs" = [1, 2]\n"team.layer_spacing_m" = [10.0]\n'
                               'predictor = "route-aware"\nprediction_signal_timing = false\n'
                               '"prediction.start_hedge_slots" = 1\n'
                               '[[grid]]\nseed = [1]\n"team.uavs" = [1, 2]\n"team.layer_spacing_m" = [10.0]\n'
                               'predictor = "route-aware"\nprediction_signal_timing = false\n'
                               '"prediction.base_m" = 0.0\n"prediction.growth_m_per_slot" = 0.0\n'
                               '"prediction.heading_spread" = false\n'
                               '[[grid]]\nseed = [1]\n"team.uavs" = [1, 2]\n"team.layer_spacing_m" = [10.0]\n'
                               'predictor = "route-aware"\nprediction_signal_timing = false\n'
                               '"prediction.growth_m_per_slot" = 0.5\n'
                               '[[grid]]\nseed = [1]\n"team.uavs" = [1, 2]\n"team.layer_spacing_m" = [10.0]\n'
                               'predictor = "oracle"\nprediction_signal_timing = false', max_slots=25)
    batch = load_batch(results, "team-prediction")
    assert batch is not None
    # each run's coverage set so that every arm differs: the lone UAV and the oracle beat the predictors two UAVs have
    covered = {("route-aware", False, 0, 0.5, 1.0, 2): 90, ("route-aware", True, 0, 0.5, 1.0, 2): 95,
               ("route-aware", False, 1, 0.5, 1.0, 2): 92, ("route-aware", False, 0, 0.0, 0.0, 2): 93,
               ("route-aware", False, 0, 0.5, 0.5, 2): 94, ("oracle", False, None, None, None, 2): 99}
    for row in batch.rows:
        labels, metrics = row["labels"], row["metrics"]
        key = (labels["predictor"], labels["prediction_signal_timing"], labels["prediction.start_hedge_slots"],
               labels["prediction.base_m"], labels["prediction.growth_m_per_slot"], int(labels["team.uavs"]))
        if key[5] == 1:
            metrics.update(in_zone_share=1.0)
        else:
            metrics["team"]["targets"][0].update(covered_slots=covered[key], tracked_slots=100)
    lines, claims = section_team_prediction(batch)
    rows = {row[1]: row for row in (line.split(" | ") for line in lines if line.startswith("| five routes |"))}
    assert list(rows) == [f"{arm}, {team}" for team in ("1 UAV", "2 UAVs in layers")
                          for arm in ("route known", "route and light timing known", "route known, start hedge",
                                      "route known, taken as exact", "route known, radius growth 0.5 m/slot",
                                      "perfect prediction")]
    assert [rows[f"{arm}, 2 UAVs in layers"][3] for arm in ("route known", "route and light timing known",
                                                             "route known, start hedge", "route known, taken as exact",
                                                             "route known, radius growth 0.5 m/slot",
                                                             "perfect prediction")] == \
        ["90.00 %", "95.00 %", "92.00 %", "93.00 %", "94.00 %", "99.00 %"]
    for label, row in rows.items():  # each paired with the route-known run of its team, the baseline with none
        baseline = label in ("route known, 1 UAV", "route known, 2 UAVs in layers")
        assert row[5] == "–" if baseline else row[5] == "1 of 1"
    verdict = next(line for line in lines if line.startswith("The issue's target"))
    assert "best 95.00 % (route and light timing known, 2 UAVs in layers; not met)" in verdict and claims == []
    assert verdict.endswith("With perfect prediction, which no UAV has: 99.00 %.")  # never the lone UAV's 100 %
    batch.rows = [r for r in batch.rows if r["labels"]["predictor"] == "oracle"]  # a batch short of its baselines
    assert "| five routes | perfect prediction, 1 UAV | 1 | 100.00 % | – | 0 of 0 | 0 |" in \
        section_team_prediction(batch)[0]
    assert section_team_prediction(None)[0][2] == \
        "Not measured: run `covert-sumo batch scenarios/team-prediction.toml`."
