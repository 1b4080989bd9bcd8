"""The team's loop on synthetic roads: one UAV is today's mission, separation holds, a forced hand-off, determinism."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pytest

from covert_sumo.errors import ConfigError
from covert_sumo.mission import CovertTracker, SlotDecision, fly_synthetic
from covert_sumo.model import Mission, synthetic
from covert_sumo.planners.plan import RECOVERY, Plan, Planner, UavState, WarmStart
from covert_sumo.prediction import FloatArray, PredictedBranch, Prediction, TargetObservation
from covert_sumo.roads import paper_road
from covert_sumo.team.metrics import flown_tracks, presence, team_summary
from covert_sumo.team.relay import (
    AHEAD,
    BRANCH,
    BRANCH_TURN,
    GAP,
    OFFSET,
    ROAD_TURN,
    TURN,
    branch_prediction,
    relay_branches,
    relay_order,
    relay_rule,
    relay_target,
    relay_zones,
)
from covert_sumo.team.separation import min_distance_per_slot
from covert_sumo.team.tracker import (
    TEAM_REPLAN,
    TeamFlight,
    finish_team,
    fly_team_synthetic,
    fly_team_track,
    team_starts,
)
from covert_sumo.zones import FlightZone, feasible_zone

SMALL = {"planner.grid_radial": 6, "planner.grid_angular": 7, "planner.heading_bins": 8, "planner.beam": 150,
         "planner.lookahead_slots": 3}  # a small DP: fast test missions


def _decision_fields(decisions: Sequence[SlotDecision]) -> list[tuple[object, ...]]:
    return [(d.uav_next, d.speed, d.turn_sign, d.arc_angle, d.phase, d.replan_reason, d.prediction_error_m)
            for d in decisions]


@pytest.mark.parametrize(("road", "values"), [
    ("road2", {}),
    ("road3", {"replanning.mode": "receding", **SMALL}),
    ("turn90", {"control.camera_sigma_m": 1.5, "prediction.name": "constant-velocity", **SMALL}),
])
def test_one_uav_team_flies_exactly_the_single_uav_mission(road: str, values: dict[str, object]) -> None:
    mission = synthetic(road, 60, values)
    single = fly_synthetic(mission, paper_road(road))
    team = fly_team_synthetic(mission, paper_road(road))
    (result,) = team.results
    assert _decision_fields(result.decisions) == _decision_fields(single.decisions)
    assert np.array_equal(result.uav_pose, single.uav_pose)
    drop = ("planner_ms_median", "planner_ms_p95")
    assert {k: v for k, v in result.summary.items() if k not in drop} == \
        {k: v for k, v in single.summary.items() if k not in drop}
    assert team.hand_offs == [0] and all(role.assigned and role.target == 0 for role in team.roles[0])


def _min_separation(mission: Mission, flight: TeamFlight) -> float:
    return float(min_distance_per_slot(flown_tracks(flight, mission)).min())


@pytest.mark.parametrize("seed", range(16))
def test_random_team_missions_never_fly_closer_than_the_separation(seed: int) -> None:
    rng = np.random.default_rng(seed)
    road = str(rng.choice(["road1", "road2", "road3", "turn90", "straight"]))
    uavs = int(rng.integers(2, 4))
    separation = float(rng.uniform(0.0, 25.0))
    values = {"team.uavs": uavs, "team.separation_m": separation,
              "team.start_spacing_m": separation + 20.0 + float(rng.uniform(0.0, 30.0)),
              "team.relay_offset_m": float(rng.choice([0.0, -30.0, 40.0])),
              "team.relay_turn_rad": float(rng.choice([np.pi, np.pi / 4])),
              "planner.name": str(rng.choice(["heading", "heading", "paper"])),
              "disguise.lambda": float(rng.choice([1.0, 5.0, 10.0])), "seed": seed, **SMALL}
    mission = synthetic(road, int(rng.integers(30, 70)), values)
    flight = fly_team_synthetic(mission, paper_road(road))
    assert len(flight.results) == uavs
    assert _min_separation(mission, flight) >= separation - 1e-6


def test_team_runs_are_deterministic_and_cover_at_least_as_much_as_one_uav() -> None:
    mission = synthetic("turn90", 60, {"team.uavs": 2, **SMALL})
    a, b = (fly_team_synthetic(mission, paper_road("turn90")) for _ in range(2))
    for ra, rb in zip(a.results, b.results, strict=True):
        assert np.array_equal(ra.uav_pose, rb.uav_pose)
    assert a.roles == b.roles
    single = fly_synthetic(dataclasses.replace(mission, team=dataclasses.replace(mission.team, uavs=1)),
                           paper_road("turn90"))
    summary = team_summary(a, mission)
    assert summary["slots_below_separation"] == 0
    coverage, alone = summary["coverage_share"], single.summary["in_zone_share"]
    assert isinstance(coverage, float) and isinstance(alone, float) and coverage >= alone


class _LosesTheZoneAfter:
    """A planner whose plans, from a slot on, are marked out of zone (as if the target outran this UAV)."""

    def __init__(self, inner: Planner, from_x: float) -> None:
        self.inner, self.from_x, self.name = inner, from_x, "loses-zone"

    @property
    def zones_per_replan(self) -> int:
        return self.inner.zones_per_replan

    def plan(self, start: UavState, zones: Sequence[FlightZone], warm_start: WarmStart | None = None) -> Plan:
        plan = self.inner.plan(start, zones, warm_start)
        if zones[0].qx >= self.from_x:
            return dataclasses.replace(plan, phase=(RECOVERY,) * plan.n_slots)
        return plan


def test_a_uav_whose_plan_leaves_the_zones_hands_off_to_one_whose_plan_does_not() -> None:
    from covert_sumo.planners import make_planner
    from covert_sumo.prediction import OraclePredictor
    from covert_sumo.roads import constant_speed_track

    mission = synthetic("straight", 60, {"team.uavs": 2, **SMALL})
    track = constant_speed_track(paper_road("straight"), 60)
    predictor = OraclePredictor(track)
    planners = [make_planner("heading", mission.uav, mission.disguise, mission.planner.options, i) for i in range(2)]
    start = UavState(track[0, 0] - 65.0, track[0, 1], float(track[0, 2]))  # UAV 0 starts in the zone behind
    starts = team_starts(start, mission.team.start_offsets_m())
    x_lost = float(track[25, 0])
    members = [CovertTracker(_LosesTheZoneAfter(planners[0], x_lost), predictor, mission.zone, starts[0]),
               CovertTracker(planners[1], predictor, mission.zone, starts[1])]
    flight = fly_team_track(track, members, mission.team, mission.uav, mission.disguise, mission.zone)
    assert all(r.assigned for r in flight.roles[0][:20])  # UAV 0 starts in the zone: it is assigned first
    assert flight.hand_offs[0] >= 1  # ... and hands the target to UAV 1 once its plans fail
    assert all(r.assigned for r in flight.roles[1][30:]) and not any(r.assigned for r in flight.roles[0][30:])
    assert TEAM_REPLAN in {d.replan_reason for d in flight.results[1].decisions}


def test_relay_rule_takes_the_next_branch_else_the_offset_track() -> None:
    mission = synthetic()
    tracker = CovertTracker(None, None, mission.zone, UavState(0.0, 0.0, 0.0))  # type: ignore[arg-type]
    obs = TargetObservation(0, 0.0, 0.0, 0.0, 5.0)
    h = 3
    straight = np.column_stack([np.arange(1, h + 1) * 5.0, np.zeros(h), np.zeros(h)])
    left = np.column_stack([np.full(h, 5.0), np.arange(1, h + 1) * 5.0, np.full(h, np.pi / 2)])
    e = np.zeros(h)
    mixture = Prediction.mixture([PredictedBranch("straight", 0.7, straight, e, e),
                                  PredictedBranch("left", 0.3, left, e, e)])
    zones = relay_zones(tracker, obs, mixture, rank=1, offset_m=0.0)
    assert [(z.qx, z.qy, z.heading) for z in zones[1:]] == [tuple(p) for p in left.tolist()]
    one = Prediction(straight, e, e)
    zones = relay_zones(tracker, obs, one, rank=1, offset_m=-30.0)
    assert zones[0].qx == pytest.approx(-30.0) and [z.qx for z in zones[1:]] == pytest.approx([-25.0, -20.0, -15.0])
    assert zones[1] == feasible_zone((-25.0, 0.0), 0.0, mission.zone)
    assert relay_target(0, 1) == (0, 1) and relay_target(1, 1) == (0, 2) and relay_target(3, 2) == (1, 2)
    assert relay_target(0, 2, [1, 0]) == (1, 1) and relay_target(3, 2, [1, 0]) == (0, 2)
    assert relay_order([9, 5], [10, 10]) == [1, 0] and relay_order([5, 5], [10, 10]) == [0, 1]  # ties: lower index
    assert relay_order([5, 0], [10, 0]) == [1, 0] and relay_order([0, 9], [0, 10]) == [0, 1]  # never covered: 0
    assert relay_order([3, 3, 2], [3, 4, 2]) == [1, 0, 2]
    after = np.array([[5.0, 20.0, np.pi / 2]])
    turning = Prediction(np.vstack([straight[:2], left[2:], after]), np.zeros(h + 1), np.zeros(h + 1))  # turns left
    zones = relay_zones(tracker, obs, turning, rank=1, offset_m=0.0, turn_rad=np.pi / 4)
    assert all(z.heading == pytest.approx(np.pi / 2) for z in zones)  # behind the target on the road after the turn
    # it waits in the zone of the first pose past the turn (slot 2, (5, 15)), then follows the prediction
    assert [(z.qx, z.qy) for z in zones] == [(5.0, 15.0)] * 4 + [(5.0, 20.0)]
    zones = relay_zones(tracker, obs, turning, rank=1, offset_m=0.0, turn_rad=np.pi / 2)  # not sharper: own zones
    assert [z.heading for z in zones[1:]] == turning.poses[:, 2].tolist()
    # ahead of a target faster than Vmax: the straight prediction drives 5 m/slot, i.e. 5 m/s with 1 s slots
    zones = relay_zones(tracker, obs, one, rank=1, offset_m=0.0, ahead_mps=4.9, slot_s=1.0)
    assert [(z.qx, z.qy) for z in zones] == [(15.0, 0.0)] * 4  # the last predicted pose's zone, held
    zones = relay_zones(tracker, obs, one, rank=1, offset_m=0.0, ahead_mps=5.1, slot_s=1.0)  # not faster
    assert [z.qx for z in zones] == [0.0, 5.0, 10.0, 15.0]
    assert [relay_rule(obs, p, 1, np.pi / 4, 4.9) for p in (mixture, turning, one)] == [BRANCH_TURN, TURN, AHEAD]
    assert relay_rule(obs, mixture, 1, np.pi / 4, branch_turns=False) == relay_rule(obs, mixture, 1) == BRANCH
    assert relay_rule(obs, one, 1, np.pi / 4, 5.1) == relay_rule(obs, turning, 1) == OFFSET  # no turn rule at pi
    # a branch of timing (the start hedge) is not a route: the relay keeps its own rules, the count is of routes
    hedged = Prediction.mixture([PredictedBranch("waits", 0.75, turning.poses, turning.uncertainty_m,
                                                 turning.heading_uncertainty_rad),
                                 PredictedBranch("starts", 0.25, np.tile(after, (h + 1, 1)), turning.uncertainty_m,
                                                 turning.heading_uncertainty_rad, timing=True)])
    assert relay_rule(obs, hedged, 1, np.pi / 4) == TURN and hedged.branch_count == 1 and mixture.branch_count == 2
    assert hedged.route_branches == hedged.branches[:1] and len(hedged.branches) == 2
    # a turn on the road ahead that the prediction does not reach (a target waiting before it): held past it
    road = np.array([[10.0, 0.0, 0.0], [15.0, 2.0, 0.5], [16.0, 8.0, np.pi / 2], [16.0, 13.0, np.pi / 2]])
    assert relay_rule(obs, one, 1, np.pi / 4, road=road) == ROAD_TURN
    assert relay_rule(obs, turning, 1, np.pi / 4, road=road) == TURN  # the prediction's own turn comes first
    assert relay_rule(obs, one, 1, np.pi / 2, road=road) == OFFSET  # not sharper than the rule
    zones = relay_zones(tracker, obs, one, rank=1, offset_m=0.0, turn_rad=np.pi / 4, road=road)
    assert [(z.qx, z.qy) for z in zones] == [(16.0, 8.0)] * 4 and all(z.heading == np.pi / 2 for z in zones)
    zones = relay_zones(tracker, obs, one, rank=1, offset_m=0.0, turn_rad=np.pi / 4, wind_mps=(2.0, 0.0), road=road)
    assert [z.qx for z in zones] == pytest.approx([16.0, 14.0, 12.0, 10.0])  # a ground point in the air mass


def test_relays_of_a_mixture_wait_past_its_sharp_turns_first() -> None:
    mission = synthetic()
    tracker = CovertTracker(None, None, mission.zone, UavState(0.0, 0.0, 0.0))  # type: ignore[arg-type]
    obs = TargetObservation(0, 0.0, 0.0, 0.0, 0.0)  # waiting at a light: no branch's prediction reaches its turn
    h, e = 3, np.zeros(3)
    waits = np.tile([0.0, 0.0, 0.0], (h, 1))
    mixture = Prediction.mixture([PredictedBranch(name, w, waits, e, e, roads=("in", name))
                                  for name, w in (("right", 0.5), ("straight", 0.3), ("left", 0.2))])
    roads = {("in", "right"): np.array([[10.0, 0.0, 0.0], [14.0, -4.0, -1.2], [15.0, -9.0, -np.pi / 2]]),
             ("in", "straight"): np.array([[10.0, 0.0, 0.0], [20.0, 0.0, 0.1]]),
             ("in", "left"): np.array([[10.0, 0.0, 0.0], [14.0, 4.0, 1.2]]), None: None}
    asked: list[tuple[str, ...] | None] = []

    def road(branch: tuple[str, ...] | None) -> FloatArray | None:
        asked.append(branch)
        return roads[branch]

    entries = relay_branches(obs, mixture, np.pi / 4, road)
    # the heaviest sharp one (the heaviest branch too: its zones swing round as the others'), then the rest but
    # the heaviest branch: one relay waits past a turn, the others fly branches' zones
    assert [(b.name, None if t is None else tuple(t)) for b, t in entries] == [
        ("right", (14.0, -4.0, -1.2)), ("straight", None), ("left", None)]
    assert asked == [("in", "right")]  # by the branch's roads; the first sharp branch ends the look-up
    assert [relay_rule(obs, mixture, r, np.pi / 4, road=road) for r in (1, 2, 3)] == [BRANCH_TURN, BRANCH, BRANCH]
    assert relay_rule(obs, mixture, 4, np.pi / 4, road=road) == OFFSET  # more relays than branches: rules 2-5
    # the most probable road is the heaviest branch's, which rank 1 waits past: rank 4 does not wait there again
    roads[None] = roads[("in", "right")].copy()
    assert relay_rule(obs, mixture, 4, np.pi / 4, road=road) == OFFSET
    assert relay_rule(obs, branch_prediction(mixture.route_branches[0]), 1, np.pi / 4, road=road) == ROAD_TURN
    roads[None] = roads[("in", "left")]  # another road (the heaviest leaf is not the heaviest branch's): its turn
    assert relay_rule(obs, mixture, 4, np.pi / 4, road=road) == ROAD_TURN
    roads[None] = None
    lighter = Prediction.mixture([dataclasses.replace(b, name=n, roads=("in", n)) for b, n in zip(
        mixture.route_branches, ("straight", "right", "left"), strict=True)])  # the sharp ones lighter
    assert [b.name for b, _ in relay_branches(obs, lighter, np.pi / 4, road)] == ["right", "left"]
    zones = relay_zones(tracker, obs, mixture, rank=1, offset_m=0.0, turn_rad=np.pi / 4, road=road)
    assert [(z.qx, z.qy, z.heading) for z in zones] == [(14.0, -4.0, -1.2)] * (h + 1)  # held past the turn
    # rule 1a off, or no turn rule: relay r flies branch r's zones, the heaviest left to the assigned UAV
    assert [(b.name, t) for b, t in relay_branches(obs, mixture, np.pi, road)] == [("straight", None), ("left", None)]
    assert relay_rule(obs, mixture, 1, np.pi / 4, road=road, branch_turns=False) == BRANCH
    assert relay_rule(obs, mixture, 1, road=road) == BRANCH
    # a branch whose own prediction turns: it waits at the first predicted pose past the turn, then follows
    moving = TargetObservation(0, 0.0, 0.0, 0.0, 5.0)
    straight = np.column_stack([np.arange(1, h + 1) * 5.0, np.zeros(h), np.zeros(h)])
    left = np.array([[5.0, 0.0, 0.0], [8.0, 3.0, 1.0], [8.0, 8.0, np.pi / 2]])
    forks = Prediction.mixture([PredictedBranch("straight", 0.6, straight, e, e), PredictedBranch("left", 0.4, left,
                                                                                                  e, e)])
    zones = relay_zones(tracker, moving, forks, rank=1, offset_m=0.0, turn_rad=np.pi / 4)
    assert [(z.qx, z.qy) for z in zones] == [(8.0, 3.0)] * 3 + [(8.0, 8.0)]
    # the heaviest branch's prediction turns: rank 1 waits past that turn, a relay beyond the list not again
    heavy_left = Prediction.mixture([PredictedBranch("left", 0.6, left, e, e), PredictedBranch("straight", 0.4,
                                                                                               straight, e, e)])
    assert [relay_rule(moving, heavy_left, r, np.pi / 4) for r in (1, 2, 3)] == [BRANCH_TURN, BRANCH, OFFSET]
    assert relay_rule(moving, branch_prediction(heavy_left.route_branches[0]), 1, np.pi / 4) == TURN


def test_a_gap_holds_the_coming_zone() -> None:
    mission = synthetic()
    tracker = CovertTracker(None, None, mission.zone, UavState(0.0, 0.0, 0.0))  # type: ignore[arg-type]
    obs = TargetObservation(0, 0.0, 0.0, 0.0, 5.0)
    h = 4
    poses = np.column_stack([np.arange(1, h + 1) * 5.0, np.zeros(h), np.linspace(0.0, 0.3, h)])
    e = 0.5 + np.arange(1, h + 1) * 1.0
    one = Prediction(poses, e, np.zeros(h))
    # a gap: the coming slot's predicted zone, for every slot (a ground point: in wind, moving in the air mass)
    assert relay_rule(obs, one, 1, np.pi / 4, road=poses, gap=True) == GAP
    held = relay_zones(tracker, obs, one, rank=1, offset_m=0.0, gap=True)
    assert [(z.qx, z.qy, z.heading) for z in held[1:]] == [tuple(poses[0])] * h
    windy = relay_zones(tracker, obs, one, rank=1, offset_m=0.0, gap=True, wind_mps=(2.0, 0.0))
    assert [z.qx for z in windy[1:]] == pytest.approx([5.0, 3.0, 1.0, -1.0])  # ground x 7 less 2 m/s * k s


class _MissesTheZoneBetween:
    """A planner whose plans are marked out of zone while the target is between two x (the assigned UAV's gap)."""

    def __init__(self, inner: Planner, from_x: float, to_x: float) -> None:
        self.inner, self.from_x, self.to_x, self.name = inner, from_x, to_x, "misses-zone"

    @property
    def zones_per_replan(self) -> int:
        return self.inner.zones_per_replan

    def plan(self, start: UavState, zones: Sequence[FlightZone], warm_start: WarmStart | None = None) -> Plan:
        plan = self.inner.plan(start, zones, warm_start)
        if self.from_x <= zones[0].qx < self.to_x:
            return dataclasses.replace(plan, phase=(RECOVERY,) * plan.n_slots)
        return plan


@pytest.mark.parametrize("fill", [False, True])
def test_a_relay_fills_the_assigned_uavs_gap_replanning_every_slot_of_it(fill: bool,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from covert_sumo.planners import make_planner
    from covert_sumo.prediction import OraclePredictor
    from covert_sumo.roads import constant_speed_track
    from covert_sumo.team import tracker as team_tracker

    values = {"team.uavs": 2, "team.switch_penalty_m": 1.0e6,
              "team.relay_fill_gaps": fill, **SMALL}
    mission = synthetic("straight", 50, values)
    track = constant_speed_track(paper_road("straight"), 50)
    predictor = OraclePredictor(track)
    planners = [make_planner("heading", mission.uav, mission.disguise, mission.planner.options, i) for i in range(2)]
    start = UavState(track[0, 0] - 65.0, track[0, 1], float(track[0, 2]))  # UAV 0 starts in the zone behind
    starts = team_starts(start, mission.team.start_offsets_m())
    members = [CovertTracker(_MissesTheZoneBetween(planners[0], float(track[20, 0]), float(track[28, 0])), predictor,
                             mission.zone, starts[0]),
               CovertTracker(planners[1], predictor, mission.zone, starts[1])]
    gaps: list[tuple[int, bool]] = []
    relay_zones_ = team_tracker.relay_zones

    def recorded(tracker: CovertTracker, observation: TargetObservation, *args: object, **kwargs: object
                 ) -> list[FlightZone]:
        gaps.append((observation.slot, bool(kwargs["gap"])))
        return relay_zones_(tracker, observation, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(team_tracker, "relay_zones", recorded)
    flight = fly_team_track(track, members, mission.team, mission.uav, mission.disguise, mission.zone)
    assert all(r.assigned for r in flight.roles[0]) and flight.hand_offs == [0]  # the penalty keeps UAV 0 on it
    missed = [k for k, d in enumerate(flight.results[0].decisions) if d.phase != "track" and k > 5]
    assert missed and missed == list(range(missed[0], missed[-1] + 1))  # one gap, after the approach
    relay = flight.results[1].decisions
    if fill:  # the relay replans every slot of the gap in the held zone, and once more when it closes
        assert all(relay[k].replan_reason for k in [*missed, missed[-1] + 1])
        assert sorted(k for k, gap in gaps if gap) == missed
    else:
        assert gaps and not any(gap for _, gap in gaps)


def test_a_synthetic_batch_run_of_a_team_has_its_numbers_and_team_csv() -> None:
    from covert_sumo.batch.execute import run_synthetic
    from covert_sumo.model import mission_dict
    from covert_sumo.results.schema import TEAM_COLUMNS, TEAM_CSV

    mission = synthetic("road1", 30, {"team.uavs": 2, **SMALL})
    metrics, files, _ = run_synthetic(mission_dict(mission))
    assert 0.0 <= metrics["coverage_share"] <= 1.0 and metrics["slots_below_separation"] == 0
    assert len(metrics["team"]["uav_metrics"]) == 2
    header = files[TEAM_CSV].decode("utf-8").splitlines()[0]
    assert header == ",".join(c.name for c in TEAM_COLUMNS)
    with pytest.raises(ConfigError, match="team.uavs = 2"):
        fly_synthetic(mission, paper_road("road1"))


def test_reusing_the_probe_as_the_first_plan_changes_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    from covert_sumo.team import tracker as team_tracker

    # in altitude layers no member keeps discs, so a probe is exactly the plan its member would make
    # (with discs, a probe is flown only when it is in zone and clear of them: the separation tests check those)
    mission = synthetic("turn90", 40, {"team.uavs": 2, "team.layer_spacing_m": 10.0, **SMALL})
    reused = fly_team_synthetic(mission, paper_road("turn90"))
    calls = []

    def always_plan(self: team_tracker._Probed, start: UavState, zones: Sequence[FlightZone],
                    warm_start: WarmStart | None = None) -> Plan:
        calls.append(self.ready is not None)
        self.ready = None
        return self.inner.plan(start, zones, warm_start)

    monkeypatch.setattr(team_tracker._Probed, "plan", always_plan)
    planned = fly_team_synthetic(mission, paper_road("turn90"))
    assert any(calls)  # probes were ready to be reused ...
    for a, b in zip(reused.results, planned.results, strict=True):  # ... and planning again gives the same flight
        assert _decision_fields(a.decisions) == _decision_fields(b.decisions)


def test_two_targets_that_split_get_their_own_uavs_and_keep_the_separation() -> None:
    from covert_sumo.mission import PAPER_START
    from covert_sumo.planners import make_planner
    from covert_sumo.prediction import OraclePredictor
    from covert_sumo.roads import constant_speed_track

    mission = synthetic("straight", 50, {"team.uavs": 2, **SMALL})
    tracks = [constant_speed_track(paper_road(road), 50) for road in ("straight", "turn90")]  # part at x = 100 m
    predictors = [OraclePredictor(t) for t in tracks]
    shares = {}
    for uavs in (1, 2, 3):
        members = [CovertTracker(make_planner("heading", mission.uav, mission.disguise, mission.planner.options, i),
                                 predictors[0], mission.zone, start)
                   for i, start in enumerate(team_starts(PAPER_START, [(0.0, j * mission.team.start_spacing_m, 0.0)
                                                                  for j in range(uavs)]))]
        flight = fly_team_track(tracks, members, mission.team, mission.uav, mission.disguise, mission.zone,
                                predictors=predictors)
        summary = team_summary(flight, mission)
        targets = summary["targets"]
        assert isinstance(targets, list) and len(targets) == 2 and len(flight.hand_offs) == 2
        for k in range(len(tracks[0]) - 1):  # every slot: min(K, M) targets covered, each by one UAV
            covering = [flight.roles[u][k].target for u in range(uavs) if flight.roles[u][k].assigned]
            assert len(covering) == len(set(covering)) == min(uavs, 2)
        assert summary["slots_below_separation"] == 0
        if uavs >= 2:  # measured 0.84 (the UAV of the turning target keeps apart from the other until they part)
            assert min(t["coverage"] for t in targets) >= 0.8
        if uavs == 3:  # the spare UAV relays for the target covered least so far, counted from the flown poses
            uav_xy = np.stack([r.uav_pose[:, :2] for r in flight.results])
            covered = [presence(uav_xy, t, mission.zone).any(axis=0) for t in tracks]  # per target, per slot
            dealt = 0
            for k in range(1, len(tracks[0]) - 1):  # a relay's new target is dealt at a team replan at slot k
                for u in range(uavs):
                    now, before = flight.roles[u][k], flight.roles[u][k - 1]
                    if now.assigned or (now.target, now.rank) == (before.target, before.rank):
                        continue
                    firsts = [int(np.argmax(c[:k])) if c[:k].any() else k for c in covered]  # first covered slot
                    order = relay_order([int(c[f:k].sum()) for c, f in zip(covered, firsts, strict=True)],
                                        [k - f for f in firsts])
                    assert now.target == order[0], (k, u, order)
                    dealt += 1
            assert dealt >= 1
        shares[uavs] = summary["coverage_share"]
    # measured 0.67, 0.98, 0.94: a third UAV (a relay of target 0) costs the assigned ones the coming slot's disc
    # around its plan in force (covert_sumo.team.tracker, Separation), so it need not add coverage here
    assert shares[1] < min(shares[2], shares[3])


def test_the_relay_waits_at_a_fixed_ground_point_past_the_turn_in_wind() -> None:
    from covert_sumo.team.relay import after_turn

    wind, slot_s, turn = (3.0, -2.0), 1.0, 2
    ground = np.array([[5.0, 0.0, 0.0], [10.0, 0.0, 0.0], [10.0, 5.0, np.pi / 2], [10.0, 10.0, np.pi / 2]])
    t = np.arange(1, len(ground) + 1)[:, None] * slot_s
    air = ground.copy()
    air[:, :2] -= t * np.array(wind)  # what the replan's air-mass frame holds
    e = np.zeros(len(ground))
    obs, held = after_turn(TargetObservation(0, 0.0, 0.0, 0.0, 5.0), Prediction(air, e, e), turn, wind, slot_s)
    back = held.poses[:, :2] + t * np.array(wind)  # over the ground again
    assert np.allclose(back[:turn + 1], ground[turn, :2]) and np.allclose(back[turn + 1:], ground[turn + 1:, :2])
    assert (obs.x, obs.y, obs.heading) == pytest.approx((10.0, 5.0, np.pi / 2))  # now: the same ground point


def test_finish_team_refuses_per_target_lists_of_another_length() -> None:
    poses = [np.zeros((3, 3))] * 2  # two targets
    for key in ("split_slots", "predictor_resets"):
        with pytest.raises(ValueError, match=f"1 {key} for 2 targets"):
            finish_team(poses, None, None, None, **{key: (1,)})  # type: ignore[arg-type]
