"""Online loop on synthetic roads with the paper's parameters, 90 slots, perfect prediction (issue: SPEC §5)."""

import functools

import numpy as np
import pytest

from covert_sumo.energy import RotorcraftModel
from covert_sumo.experiments import synthetic_mission
from covert_sumo.metrics import CAUSE_PHYSICS, CAUSE_PLANNING
from covert_sumo.model import synthetic

LAMBDAS = [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 15.0]


@functools.cache
def _flown(road, lam):
    """The 90-slot mission of ``road`` at ``lambda = lam``, flown once for the tests that read it."""
    return synthetic_mission(synthetic(road, 90, {"lambda": lam}))


@pytest.mark.parametrize("road", ["straight", "road1"])
@pytest.mark.parametrize("lam", LAMBDAS)
def test_uav_stays_in_zone_for_every_lambda(road, lam):
    res = _flown(road, lam)
    s = res.summary
    assert s["approach_slots"] < 15  # the paper's start (60, 0), heading pi, is outside the first zone
    assert s["in_zone_share"] >= 0.99
    assert s["recovery_replans"] <= 0.01 * s["replans"]
    assert s["mean_disguise"] > (3.0 if lam >= 5 else 1.0)  # not near zero: the candidate set is dense enough


@pytest.mark.parametrize("lam", LAMBDAS)
def test_sharp_turn_out_of_zone_slots_are_physics_not_planning(lam):
    res = synthetic_mission(synthetic("turn90", 90, {"lambda": lam}))
    m, s = res.metrics, res.summary
    assert s["zone_faster_than_vmax_slots"] >= 1  # the zone really swings faster than Vmax at the turn
    first = s["approach_slots"]
    out = [k for k in range(first, len(m.in_zone)) if not m.in_zone[k]]
    planning = [k for k in out if m.out_cause[k] == CAUSE_PLANNING]
    assert len(planning) <= 0.01 * (len(m.in_zone) - first)
    assert all(m.out_cause[k] in (CAUSE_PHYSICS, CAUSE_PLANNING) for k in out)


def test_disguise_grows_with_lambda_at_the_low_end():
    low = _flown("road1", 0.2).summary
    high = _flown("road1", 5.0).summary
    assert high["mean_disguise"] > low["mean_disguise"] and high["mean_speed"] > low["mean_speed"]


def test_receding_horizon_replans_every_slot_and_stays_feasible():
    res = synthetic_mission(synthetic("road1", 40, {"lambda": 5.0, "replan": "receding"}))
    reasons = [d.replan_reason for d in res.decisions]
    assert all(reasons)
    assert res.summary["in_zone_share"] >= 0.99


def test_metrics_are_consistent_with_the_flown_track():
    res = synthetic_mission(synthetic("road2", 60, {"lambda": 5.0}))
    m = res.metrics
    assert np.allclose(m.disguise, 50.0 * m.abs_dalpha + m.abs_dd)
    assert np.allclose(m.objective, m.speed - 5.0 * m.disguise)
    steps = np.hypot(*np.diff(res.uav_pose[:, :2], axis=0).T)
    assert np.all(steps <= m.speed + 1e-9)  # chord never longer than the flown arc+line
    assert np.all((m.speed > 0) & (m.speed <= 20.0))
    assert np.allclose(m.energy_j, RotorcraftModel().power_w(m.speed) * 1.0)  # 1 s slots


def test_subclass_replan_trigger_through_the_public_hook():
    """extra_replan_reason is asked only while a plan is in force and no core rule fires; its reason is recorded."""
    from dataclasses import dataclass

    from covert_sumo.config import Disguise, PlannerConfig, UavLimits
    from covert_sumo.mission import PAPER_START, CovertTracker
    from covert_sumo.planners import make_planner
    from covert_sumo.prediction import OraclePredictor, TargetObservation
    from covert_sumo.roads import constant_speed_track, paper_road
    from covert_sumo.zones import ZoneShape

    @dataclass
    class EveryThird(CovertTracker):
        asked: int = 0

        def extra_replan_reason(self, observation, prediction_error_m):
            self.asked += 1
            assert self.prediction is not None and 0 <= self.predicted_index < len(self.prediction.poses)
            assert prediction_error_m < 1e-6  # the oracle predicts the track exactly
            return "every-third" if observation.slot % 3 == 0 else ""

    config, limits = PlannerConfig(), UavLimits()
    track = constant_speed_track(paper_road("road1"), 30)
    tracker = EveryThird(make_planner("heading", limits, Disguise(lam=5.0), config, 0), OraclePredictor(track),
                         ZoneShape(), PAPER_START)
    reasons = [tracker.step(TargetObservation(k, *track[k], speed=10.0)).replan_reason for k in range(30)]
    assert reasons[0] == "initial"
    assert tracker.asked > 0
    custom = [k for k, r in enumerate(reasons) if r == "every-third"]
    assert custom and all(k % 3 == 0 for k in custom)
    assert set(reasons) <= {"", "initial", "every-third", "horizon-end", "off-zone"}


def test_branching_predictor_replans_when_its_branches_change():
    """A predictor that names its kept branches makes the loop replan (branch-change) when they change."""
    from dataclasses import dataclass

    from covert_sumo.config import Disguise, PlannerConfig, UavLimits
    from covert_sumo.mission import BRANCH_CHANGE, PAPER_START, CovertTracker
    from covert_sumo.planners import make_planner
    from covert_sumo.prediction import BranchingPredictor, OraclePredictor, TargetObservation
    from covert_sumo.roads import constant_speed_track, paper_road
    from covert_sumo.zones import ZoneShape

    @dataclass
    class TwoWays(OraclePredictor):
        """The oracle's poses; 'left' and 'right' kept until slot 12, then only 'left'."""

        asked: int = 0

        def branch_set(self, observation, horizon):
            self.asked += 1
            return ("left", "right") if observation.slot < 12 else ("left",)

    track = constant_speed_track(paper_road("road1"), 30)
    predictor = TwoWays(track)
    assert isinstance(predictor, BranchingPredictor)
    tracker = CovertTracker(make_planner("heading", UavLimits(), Disguise(), PlannerConfig(), 0), predictor,
                            ZoneShape(), PAPER_START)
    reasons = [tracker.step(TargetObservation(k, *track[k], speed=10.0)).replan_reason for k in range(30)]
    assert reasons.count(BRANCH_CHANGE) == 1 and reasons.index(BRANCH_CHANGE) == 12
    assert predictor.asked >= 20  # asked every slot while a plan is in force, so its weights follow the target
    plain = CovertTracker(make_planner("heading", UavLimits(), Disguise(), PlannerConfig(), 0), OraclePredictor(track),
                          ZoneShape(), PAPER_START)
    assert BRANCH_CHANGE not in [plain.step(TargetObservation(k, *track[k], speed=10.0)).replan_reason
                                 for k in range(30)]
