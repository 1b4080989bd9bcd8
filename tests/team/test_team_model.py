"""The ``[team]`` section: defaults leave the mission single-UAV, bad values are refused in one line naming the key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from cli_helpers import cli, one_error

from covert_sumo.errors import ConfigError
from covert_sumo.model import Mission, mission_dict, synthetic
from covert_sumo.roads import paper_road
from covert_sumo.team.params import MAX_UAVS, Team
from covert_sumo.team.tracker import fly_team_synthetic, member_flight


def test_default_team_is_one_uav_and_round_trips() -> None:
    mission = synthetic()
    assert mission.team == Team() and mission.team.uavs == 1
    values = {"team.uavs": 3, "team.separation_m": 5.0, "team.start_spacing_m": 30.0, "team.relay_offset_m": -20.0}
    team = synthetic("road1", 90, values)
    assert Mission.from_mapping(mission_dict(team), "round trip") == team


@pytest.mark.parametrize(("values", "needles"), [
    ({"team.uavs": 0}, ["uavs = 0", ">= 1"]),
    ({"team.uavs": MAX_UAVS + 1}, [f"uavs = {MAX_UAVS + 1}", f"<= {MAX_UAVS}"]),
    ({"team.separation_m": -1.0}, ["separation_m = -1.0", ">= 0"]),
    ({"team.uavs": 2, "team.start_spacing_m": 20.0}, ["team.start_spacing_m = 20 m", "= 30 m"]),
    ({"team.uavs": 2, "planner.name": "follow-me"}, ["planner = 'follow-me'", "team.uavs = 2", "heading"]),
    ({"team.relay_offset_m": 5000.0}, ["relay_offset_m = 5000.0", "<= 1000"]),
    ({"team.zone_margin_m": 20.0}, ["zone_margin_m = 20.0", "<= 15"]),
    ({"team.uavs": 2, "team.zone_margin_m": 14.0, "control.zone_margin_m": 3.0},
     ["team.zone_margin_m = 14 m", "control.zone_margin_m = 3 m", "team.zone_margin_m <= 12"]),
])
def test_bad_team_values_are_refused_in_one_line_naming_the_key(values: dict[str, object],
                                                                needles: list[str]) -> None:
    with pytest.raises(ConfigError) as info:
        synthetic("road1", 90, values)
    text = str(info.value)
    assert "\n" not in text and all(n in text for n in needles), text


def test_team_start_closer_than_one_uav_is_fine() -> None:
    assert synthetic("road1", 90, {"team.start_spacing_m": 0.0}).team.start_spacing_m == 0.0  # K = 1: no check
    alone = synthetic("road1", 90, {"team.zone_margin_m": 15.0, "control.zone_margin_m": 15.0})
    assert member_flight(alone, 0).zone_margin_m == 15.0  # K = 1: the lone UAV's own margin, no team margin


@pytest.mark.parametrize(("values", "margin_m"), [
    ({"team.uavs": 1}, None),  # a lone UAV: exact flight, no margin (the paper)
    ({"team.uavs": 2}, None),  # the team's default: no margin
    ({"team.uavs": 2, "team.zone_margin_m": 2.0}, 2.0),
    ({"team.uavs": 3, "team.zone_margin_m": 1.5, "control.zone_margin_m": 3.0}, 4.5),
    ({"team.uavs": 2, "control.mode": "tracking", "team.zone_margin_m": 2.0}, 3.0),  # tracking's 1 m + the team's
])
def test_every_uav_of_a_team_plans_with_the_team_margin_added_to_its_own(values: dict[str, object],
                                                                         margin_m: float | None) -> None:
    mission = synthetic("road1", 90, values)
    flights = [member_flight(mission, i) for i in range(mission.team.uavs)]
    assert [None if f is None else f.zone_margin_m for f in flights] == [margin_m] * mission.team.uavs


def test_the_team_margin_shrinks_the_zones_the_team_plans_in_as_the_control_margin_does() -> None:
    values = {"team.uavs": 2, "seed": 3, "planner.grid_radial": 6, "planner.grid_angular": 7,
              "planner.heading_bins": 8, "planner.beam": 150, "planner.lookahead_slots": 3}
    road = paper_road("turn90")

    def poses(extra: dict[str, object]) -> list[np.ndarray]:
        return [r.uav_pose for r in fly_team_synthetic(synthetic("turn90", 40, {**values, **extra}), road).results]

    team_margin = poses({"team.zone_margin_m": 4.0})
    control_margin = poses({"team.zone_margin_m": 0.0, "control.zone_margin_m": 4.0})
    plain = poses({"team.zone_margin_m": 0.0})
    assert all(np.array_equal(a, b) for a, b in zip(team_margin, control_margin, strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(team_margin, plain, strict=True))


@pytest.mark.parametrize(("argv", "needles"), [
    (["--uavs", "9"], ["uavs = 9", "<= 8"]),
    (["--uavs", "0"], ["uavs = 0", ">= 1"]),
    (["--uavs", "2", "--team-start-spacing-m", "5"], ["team.start_spacing_m = 5 m"]),
])
def test_bad_team_flags_exit_2_in_one_line_writing_nothing(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                                           argv: list[str], needles: list[str]) -> None:
    out = tmp_path / "run"
    one_error(cli(capsys, "run", *argv, "--out", out), *needles)
    assert not out.exists()
