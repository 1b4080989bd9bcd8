"""Altitude layers: the separation is vertical, the UAVs plan in the plain zones, and the metrics measure in 3-D."""

from __future__ import annotations

import csv

import numba
import numpy as np
import pytest

from covert_sumo.errors import ConfigError
from covert_sumo.model import synthetic
from covert_sumo.roads import paper_road
from covert_sumo.team import tracker as tracker_module
from covert_sumo.team.metrics import flown_tracks, team_summary
from covert_sumo.team.separation import min_distance_per_slot
from covert_sumo.team.separation import separated as plain_separated
from covert_sumo.team.tracker import fly_team_synthetic

SMALL = {"planner.grid_radial": 6, "planner.grid_angular": 7, "planner.heading_bins": 8, "planner.beam": 150,
         "planner.lookahead_slots": 3}


def test_layers_closer_than_the_separation_are_refused_and_layers_need_no_start_spacing() -> None:
    with pytest.raises(ConfigError, match=r"team.layer_spacing_m = 5 m .* accepted is layer_spacing_m = 0 .* >= 10"):
        synthetic("road1", 30, {"team.uavs": 2, "team.layer_spacing_m": 5.0})
    # vertical separation from the start: the UAVs may start side by side
    mission = synthetic("road1", 30, {"team.uavs": 3, "team.layer_spacing_m": 10.0, "team.start_spacing_m": 0.0})
    assert mission.team.layer_heights_m() == [0.0, 10.0, 20.0]
    with pytest.raises(ConfigError, match="start_spacing_m"):
        synthetic("road1", 30, {"team.uavs": 2, "team.start_spacing_m": 0.0})  # one altitude: they must not


@pytest.mark.parametrize("seed", range(4))
def test_layered_teams_plan_in_the_plain_zones_and_keep_the_separation_in_3d(seed: int, monkeypatch) -> None:
    rng = np.random.default_rng(seed)
    road = str(rng.choice(["road1", "road2", "turn90"]))
    values = {"team.uavs": int(rng.integers(2, 4)), "team.separation_m": 10.0, "team.layer_spacing_m": 12.0,
              "team.start_spacing_m": float(rng.uniform(0.0, 20.0)), "seed": seed, **SMALL}
    mission = synthetic(road, 40, values)
    discs: list[int] = []

    def separated(zones, others, radius_m):  # what a member's plan was constrained by
        discs.append(len(others))
        return plain_separated(zones, others, radius_m)

    monkeypatch.setattr(tracker_module, "separated", separated)
    flight = fly_team_synthetic(mission, paper_road(road))
    assert discs and set(discs) == {0}  # members planned, none around another's discs
    tracks = flown_tracks(flight, mission)
    heights = mission.team.layer_heights_m()
    three_d = min_distance_per_slot(tracks, heights)
    assert np.all(three_d >= 10.0 - 1e-9)  # a layer apart at least
    summary = team_summary(flight, mission)
    assert summary["slots_below_separation"] == 0
    assert summary["min_separation_m"] == pytest.approx(float(three_d.min()))
    flat = min_distance_per_slot(tracks)  # horizontally they may come closer than the separation
    assert np.all(three_d >= flat) and np.all(three_d ** 2 <= flat ** 2 + (heights[-1] - heights[0]) ** 2 + 1e-6)


@pytest.mark.parametrize(("road", "layers_m"), [("road1", 10.0), ("turn90", 10.0), ("turn90", 0.0)])
def test_team_decisions_are_the_same_on_one_thread_as_on_all(road: str, layers_m: float) -> None:
    """Three UAVs: the DP stages on numba's threads (candidates dealt by cell column) or on one, the same flight."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("one core: numba has one thread")
    mission = synthetic(road, 40, {"team.uavs": 3, "team.layer_spacing_m": layers_m, "seed": 3, **SMALL})

    def fly(threads: int) -> list[list[tuple[object, ...]]]:
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            flight = fly_team_synthetic(mission, paper_road(road))
        finally:
            numba.set_num_threads(before)
        return [[(d.uav_next.x, d.uav_next.y, d.uav_next.heading, d.speed, d.phase, d.replan_reason,
                  d.plan.objective, d.plan.diagnostics.transitions) for d in r.decisions] for r in flight.results]

    one = fly(1)
    assert fly(numba.config.NUMBA_NUM_THREADS) == one
    assert sum(bool(d[5]) for member in one for d in member) > 3  # members replanned


def test_team_csv_carries_each_uavs_layer(tmp_path) -> None:
    from covert_sumo.results.schema import TEAM_CSV
    from covert_sumo.results.writer import team_files

    mission = synthetic("road1", 20, {"team.uavs": 3, "team.layer_spacing_m": 15.0, "team.separation_m": 10.0,
                                      **SMALL})
    text = team_files(fly_team_synthetic(mission, paper_road("road1")), mission)[TEAM_CSV]
    rows = list(csv.DictReader(text.splitlines()))
    assert {(r["uav"], float(r["uav_layer_m"])) for r in rows} == {("0", 0.0), ("1", 15.0), ("2", 30.0)}
