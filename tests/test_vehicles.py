"""Vehicle models: the fixed-wing's limits, defaults and power model, and that it never flies below v_min."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import refused_mission, refused_run_in_process

from covert_sumo.config import PlannerConfig, UavLimits
from covert_sumo.energy import FixedWingModel, RotorcraftModel
from covert_sumo.errors import ConfigError
from covert_sumo.kinematics import primitive_fan
from covert_sumo.mission import MissionResult, fly_synthetic
from covert_sumo.model import synthetic, with_values
from covert_sumo.roads import paper_road
from covert_sumo.vehicles import vehicle, vehicle_names


@functools.cache
def _flown(road: str, model: str) -> MissionResult:
    """``fly_synthetic`` of the 90-slot mission of ``road`` with ``model`` (``""``: the default multicopter), flown
    once for the tests that read it (the same mission flies the same way)."""
    mission = synthetic(road, 90, {"uav.model": model}) if model else synthetic(road, 90)
    return fly_synthetic(mission, paper_road(road))


def test_the_two_models_and_their_defaults() -> None:
    assert vehicle_names() == ("multicopter", "fixed-wing")
    assert synthetic().uav == UavLimits()  # the multicopter's limits are the field defaults
    fixed = synthetic("road1", 90, {"uav.model": "fixed-wing"}).uav
    assert (fixed.v_min, fixed.v_max, fixed.w_max) == (12.0, 30.0, 0.5)
    kept = synthetic("road1", 90, {"uav.model": "fixed-wing", "uav.v_max": 25.0}).uav
    assert (kept.v_min, kept.v_max) == (12.0, 25.0)


def test_changing_the_model_of_a_mission_takes_the_new_defaults_and_keeps_set_limits() -> None:
    mission = synthetic("road1", 90, {"uav.v_max": 24.0})
    fixed = with_values(mission, {"uav.model": "fixed-wing"}, "test").uav
    assert (fixed.v_min, fixed.v_max, fixed.w_max) == (12.0, 24.0, 0.5)
    back = with_values(with_values(synthetic(), {"uav.model": "fixed-wing"}, "test"), {"uav.model": "multicopter"},
                       "test").uav
    assert back == UavLimits()
    for values in ({"uav.v_max": 20.0, "uav.model": "fixed-wing"}, {"uav.model": "fixed-wing", "uav.v_max": 20.0}):
        assert synthetic("road1", 90, values).uav.v_max == 20.0  # a limit given beside the model stays, in any order


def test_fixed_wing_power_is_c1_v3_plus_c2_over_v_with_its_least_power_at_30_mps() -> None:
    model = FixedWingModel()
    v = np.linspace(12.0, 30.0, 7)
    assert np.allclose(model.power_w(v), 9.26e-4 * v ** 3 + 2250.0 / v)
    speeds = np.linspace(5.0, 60.0, 5501)
    assert speeds[np.argmin(model.power_w(speeds))] == pytest.approx((2250.0 / (3 * 9.26e-4)) ** 0.25, abs=0.01)
    assert model.energy_j(20.0, 2.0) == pytest.approx(2.0 * float(model.power_w(20.0)))


def test_speed_margin_raises_v_min_and_leaves_a_band() -> None:
    fixed = synthetic("road1", 90, {"uav.model": "fixed-wing"}).uav
    planning = PlannerConfig(speed_margin=0.1).planning_limits(fixed)
    assert planning.v_min == pytest.approx(13.2) and planning.v_max == pytest.approx(27.0)
    with pytest.raises(ConfigError, match=r"speed_margin = 0.2 .* accepted is a smaller speed_margin"):
        synthetic("road1", 90, {"uav.model": "fixed-wing", "uav.v_max": 14.0, "planner.speed_margin": 0.2})


def test_primitive_fan_starts_at_v_min_and_is_unchanged_without_one() -> None:
    speeds, _ = primitive_fan(30.0, 0.5, 5, 3, v_min=12.0)
    assert speeds.min() > 12.0 and speeds.max() < 30.0
    before = np.meshgrid(np.geomspace(0.02, 1.0, 5) * 20.0 * (1.0 - 1e-3), np.zeros(3))[0].ravel()  # as before v_min
    assert np.array_equal(primitive_fan(20.0, 1.0, 5, 3)[0], before)


@pytest.mark.parametrize("road", ["road1", "road3"])
def test_a_fixed_wing_mission_never_flies_below_v_min_and_pays_fixed_wing_power(road: str) -> None:
    result = _flown(road, "fixed-wing")
    speed = np.array([d.speed for d in result.decisions])
    assert speed.min() >= 12.0 and speed.max() <= 30.0
    assert result.summary["energy_j"] == pytest.approx(float(np.sum(FixedWingModel().power_w(speed))))
    copter = _flown(road, "")
    copter_speed = np.array([d.speed for d in copter.decisions])
    assert copter_speed.min() < 12.0  # the multicopter does slow down here: the bound is the fixed-wing's
    assert copter.summary["energy_j"] == pytest.approx(float(np.sum(RotorcraftModel().power_w(copter_speed))))


def test_a_zone_slower_than_v_min_counts_as_physics_for_the_fixed_wing_only() -> None:
    fixed_run = _flown("road1", "fixed-wing")
    copter_run = _flown("road1", "")
    fixed, copter = fixed_run.summary, copter_run.summary
    assert fixed["zone_slower_than_vmin_slots"] > 0 and copter["zone_slower_than_vmin_slots"] == 0
    assert fixed["out_of_zone_physics"] > 0 and fixed["out_of_zone_planning"] <= fixed["out_of_zone_physics"]
    slow = sum(c == "zone-slower-than-vmin" for c in fixed_run.metrics.out_cause)
    assert 0 < slow <= fixed["out_of_zone_physics"]  # road 1's target is slower than 12 m/s, never faster than 20
    assert "zone-slower-than-vmin" not in copter_run.metrics.out_cause


@pytest.mark.parametrize(("values", "key", "accepted"), [
    ({"uav.model": "glider"}, "model", "multicopter, fixed-wing"),
    ({"uav.v_min": 20.0}, "v_min", "v_min < v_max (1 - 0.01)"),
    ({"uav.model": "fixed-wing", "uav.v_min": 30.0}, "v_min", "v_min < v_max"),
    ({"uav.model": "fixed-wing", "uav.v_min": 29.99}, "v_min", "motion primitives"),  # a band too thin to plan in
    ({"uav.model": "fixed-wing", "uav.v_min": 0.0}, "v_min", "v_min > 0"),
    ({"uav.v_min": -1.0}, "v_min", ">= 0"),
])
def test_bad_vehicle_input_is_refused_naming_the_key(values: dict[str, object], key: str, accepted: str) -> None:
    text = refused_mission(values)
    assert key in text and accepted in text


@pytest.mark.parametrize(("flags", "key"), [
    (["--uav", "glider"], "--uav"),
    (["--uav", "fixed-wing", "--uav-v-min", "40"], "v_min"),
])
def test_bad_vehicle_flags_exit_2_in_one_line_writing_nothing(flags: list[str], key: str, tmp_path: Path,
                                                              capfd: pytest.CaptureFixture[str]) -> None:
    assert key in refused_run_in_process(capfd, tmp_path, *flags)


def test_wind_must_stay_below_the_chosen_models_vmax() -> None:
    synthetic("road1", 90, {"uav.model": "fixed-wing", "wind.speed_mps": 25.0})  # below its 30 m/s
    with pytest.raises(ConfigError, match="30 m/s"):
        synthetic("road1", 90, {"uav.model": "fixed-wing", "wind.speed_mps": 30.0})
    assert math.isclose(vehicle("fixed-wing").v_max_mps, 30.0)
