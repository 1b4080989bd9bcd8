"""``[[team.uav]]``: UAVs of a team with their own vehicle model, limits and start (issue 14's mission model)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import SMALL_PLANNER, cli, one_error

from covert_sumo.errors import ConfigError
from covert_sumo.mission import PAPER_START
from covert_sumo.model import Mission, mission_dict, synthetic
from covert_sumo.planners.plan import UavState
from covert_sumo.roads import paper_road
from covert_sumo.sim import synthetic as synthetic_net
from covert_sumo.team.metrics import flown_tracks, team_summary
from covert_sumo.team.separation import min_distance_per_slot
from covert_sumo.team.tracker import fly_team_synthetic, team_starts
from covert_sumo.vehicles import vehicle

SMALL = {"planner.grid_radial": 6, "planner.grid_angular": 7, "planner.heading_bins": 8, "planner.beam": 150,
         "planner.lookahead_slots": 3}


def test_an_entry_gives_its_own_model_and_limits_and_the_rest_fly_uav_0s() -> None:
    mission = synthetic("road1", 30, {"team.uavs": 4, "team.start_spacing_m": 45.0,
                                      "team.uav": [{"model": "fixed-wing"}, {"v_max": 15.0, "w_max": 0.8}]})
    limits = mission.team_limits()
    fixed = vehicle("fixed-wing")
    assert (limits[1].model, limits[1].v_min, limits[1].v_max, limits[1].w_max) == \
        ("fixed-wing", fixed.v_min_mps, fixed.v_max_mps, fixed.w_max_rad_s)
    assert (limits[2].model, limits[2].v_max, limits[2].w_max) == ("multicopter", 15.0, 0.8)
    assert limits[0] == limits[3] == mission.uav
    assert all(lim.slot_s == mission.uav.slot_s and lim.altitude_m == mission.uav.altitude_m for lim in limits)
    assert Mission.from_mapping(mission_dict(mission), "round trip") == mission
    two = synthetic("road1", 30, {"team.uavs": 2, "team.uav": [{"model": "fixed-wing"}, {"v_max": 15.0}]})
    assert [lim.model for lim in two.team_limits()] == ["multicopter", "fixed-wing"]  # UAV 2 is not flown


def test_entries_at_uav_0s_values_fly_exactly_the_team_without_entries() -> None:
    values = {"team.uavs": 3, "seed": 4, **SMALL}
    plain = fly_team_synthetic(synthetic("turn90", 40, values), paper_road("turn90"))
    same = {"team.uav": [{"model": "multicopter", "v_max": 20.0}, {"start_left_m": 80.0, "start_forward_m": 0.0}]}
    listed = fly_team_synthetic(synthetic("turn90", 40, {**values, **same}), paper_road("turn90"))
    for a, b in zip(plain.results, listed.results, strict=True):
        assert np.array_equal(a.uav_pose, b.uav_pose)
    assert plain.roles == listed.roles


def test_starts_are_offsets_in_uav_0s_frame() -> None:
    lead = UavState(10.0, -5.0, math.pi / 2)  # heading north: forward is +y, left is -x
    (a, b) = team_starts(lead, [(0.0, 0.0, 0.0), (30.0, 20.0, -math.pi / 2)])
    assert (a.x, a.y, a.heading) == (10.0, -5.0, math.pi / 2)
    assert (b.x, b.y, b.heading) == pytest.approx((10.0 - 20.0, -5.0 + 30.0, 0.0))


@pytest.mark.parametrize("seed", range(4))
def test_a_fixed_wing_beside_a_multicopter_keeps_its_own_limits_and_the_separation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    road = str(rng.choice(["road1", "road2", "road3", "turn90"]))
    separation = float(rng.uniform(0.0, 15.0))
    values = {"team.uavs": 2, "team.separation_m": separation, "seed": seed,
              "team.uav": [{"model": "fixed-wing", "start_left_m": separation + 35.0 + float(rng.uniform(0, 20))}],
              **SMALL}
    mission = synthetic(road, 50, values)
    flight = fly_team_synthetic(mission, paper_road(road))
    wing = mission.uav_limits(1)
    speeds = np.array([d.speed for d in flight.results[1].decisions])
    assert np.all(speeds >= wing.v_min - 1e-9) and np.all(speeds <= wing.v_max + 1e-9)
    assert np.all(np.abs([d.arc_angle for d in flight.results[1].decisions]) <= wing.w_max * wing.slot_s + 1e-9)
    assert float(np.max(speeds)) > mission.uav.v_max or float(np.min(speeds)) > 0.0  # it flies as a fixed-wing
    assert float(min_distance_per_slot(flown_tracks(flight, mission)).min()) >= separation - 1e-6
    summary = team_summary(flight, mission)
    per_uav = summary["uav_metrics"]
    assert isinstance(per_uav, list) and [u["model"] for u in per_uav] == ["multicopter", "fixed-wing"]
    power = vehicle("fixed-wing").power
    expected = float(np.sum(power.energy_j(speeds, wing.slot_s)))
    assert per_uav[1]["energy_j"] == pytest.approx(expected, rel=1e-9)  # its own power model


@pytest.mark.parametrize(("values", "needles"), [
    ({"team.uavs": 2, "team.uav": [{"model": "fixed-wing", "v_min": 0.0}]}, ["[[team.uav]] #1", "cannot hover"]),
    ({"team.uavs": 2, "team.uav": [{"model": "glider"}]}, ["[[team.uav]] #1", "model = 'glider'", "fixed-wing"]),
    ({"team.uavs": 2, "team.uav": [{"speed": 3.0}]}, ["[[team.uav]] #1", "unknown key 'speed'", "v_max"]),
    ({"team.uavs": 2, "team.uav": {"v_max": 3.0}}, ["'uav'", "list of tables [[team.uav]]"]),
    ({"team.uavs": 3, "team.uav": [{}, {"start_left_m": 50.0}]}, ["[[team.uav]] #2", "from UAV 1", "30 m"]),
    ({"team.uavs": 2, "team.start_spacing_m": 35.0, "team.uav": [{"model": "fixed-wing"}]},
     ["start_spacing_m = 35 m", "= 40 m"]),  # the fixed-wing's Vmax, 30 m/s: 10 + 30 m
    ({"team.uavs": 2, "team.uav": [{"v_max": 5.0}], "wind.speed_mps": 8.0},
     ["[[team.uav]] #1", "wind.speed_mps = 8.0", "v_max = 5 m/s"]),
    ({"team.uavs": 1, "team.uav": [{"v_min": 25.0, "v_max": 15.0}]}, ["[[team.uav]] #1", "v_min = 25"]),  # not flown
    ({"team.uavs": 3, "team.uav": [{"start_left_m": 80.0}]}, ["[[team.uav]] #1", "0 m from UAV 2"]),  # the moved one
    ({"team.routes": ("W2C C2E",)}, ["team.routes", "synthetic road"]),
])
def test_bad_entries_are_refused_in_one_line_naming_the_entry(values: dict[str, object], needles: list[str]) -> None:
    with pytest.raises(ConfigError) as caught:
        synthetic("road1", 30, values)
    text = str(caught.value)
    assert "\n" not in text and all(n in text for n in needles), text


def test_a_mission_file_with_a_mixed_team_runs_in_sumo_and_a_bad_one_exits_2_writing_nothing(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    net, route = synthetic_net.t_intersection(tmp_path / "net")
    good = tmp_path / "mixed.toml"
    good.write_text(f"[sim]\nnet = '{net}'\nroute = {list(route)!r}\nmax_slots = 30\n\n[team]\nuavs = 2\n\n"
                    f"[[team.uav]]\nmodel = \"fixed-wing\"\nstart_left_m = -45.0\n{SMALL_PLANNER}")
    out = tmp_path / "run"
    code, _, err = cli(capsys, "run", "--config", good, "--out", out, "--quiet", "--no-export")
    assert code == 0, err
    team = json.loads((out / "summary.json").read_text(encoding="utf-8"))["metrics"]["team"]
    assert [u["model"] for u in team["uav_metrics"]] == ["multicopter", "fixed-wing"]
    assert team["slots_below_separation"] == 0
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text().replace('model = "fixed-wing"', 'model = "fixed-wing"\nv_min = 40.0'))
    one_error(cli(capsys, "run", "--config", bad, "--out", tmp_path / "bad-run"), "[[team.uav]] #1", "v_min = 40")
    assert not (tmp_path / "bad-run").exists()


def test_uav_0_start_is_the_papers() -> None:
    (first,) = team_starts(PAPER_START, [(0.0, 0.0, 0.0)])
    assert first == PAPER_START
