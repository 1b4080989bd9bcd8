"""The optimal assignment with hysteresis against brute force, and the plan cost it rests on."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from covert_sumo.model import synthetic
from covert_sumo.planners import make_planner
from covert_sumo.planners.plan import RECOVERY, TRACK, Plan, UavState
from covert_sumo.team.assignment import (
    OFF_ZONE_PENALTY_M,
    assign,
    assign_reference,
    assignment_cost,
    hand_offs,
    leaves_zones,
    plan_cost,
)
from covert_sumo.zones import feasible_zone


@pytest.mark.parametrize("seed", range(300))
def test_assignment_is_optimal_against_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n_uav, n_target = int(rng.integers(1, 6)), int(rng.integers(1, 5))
    cost = rng.normal(0.0, 100.0, (n_uav, n_target))
    if seed % 3 == 0:  # ties and off-zone plans
        cost = np.round(cost / 50.0) * 50.0 + OFF_ZONE_PENALTY_M * rng.integers(0, 2, cost.shape)
    current = None
    if seed % 2:
        uavs = rng.permutation(n_uav)[: min(n_uav, n_target)].tolist()
        current = tuple(uavs[t] if t < len(uavs) else None for t in range(n_target))
    penalty = float(rng.choice([0.0, 30.0, 1e3]))
    got = assign(cost, current, penalty)
    assert len(got) == n_target and sum(u is not None for u in got) == min(n_uav, n_target)
    assert len({u for u in got if u is not None}) == min(n_uav, n_target)  # no UAV covers two targets
    assert assignment_cost(cost, got, current, penalty) == pytest.approx(assign_reference(cost, current, penalty),
                                                                         abs=1e-9)


def test_hysteresis_keeps_the_current_uav_until_the_gain_exceeds_the_penalty() -> None:
    cost = np.array([[0.0], [-40.0]])  # UAV 1 is 40 m better
    assert assign(cost, (0,), switch_penalty_m=50.0) == (0,)
    assert assign(cost, (0,), switch_penalty_m=30.0) == (1,)
    assert assign(cost, None, switch_penalty_m=50.0) == (1,)  # no current assignment: no penalty
    assert hand_offs((0,), (1,)) == (0,) and hand_offs(None, (1,)) == () and hand_offs((1,), (1,)) == ()


def test_a_plan_that_leaves_the_zones_hands_off_under_the_default_penalty() -> None:
    cost = np.array([[-300.0 + OFF_ZONE_PENALTY_M], [-10.0]])  # UAV 0: better objective, one slot out of zone
    assert assign(cost, (0,), switch_penalty_m=100.0) == (1,)


def test_assign_refuses_infinite_costs() -> None:
    with pytest.raises(ValueError, match="finite"):
        assign(np.array([[np.inf]]))


def test_plan_cost_is_the_objective_plus_the_penalty_per_slot_out_of_zone() -> None:
    mission = synthetic()
    planner = make_planner("heading", mission.uav, mission.disguise, mission.planner.options)
    zones = [feasible_zone((10.0 * k, 0.0), 0.0, mission.zone) for k in range(planner.zones_per_replan + 1)]
    plan: Plan = planner.plan(UavState(-65.0, 0.0, 0.0), zones)
    assert plan.diagnostics.feasible and all(p == TRACK for p in plan.phase)
    assert plan_cost(plan) == plan.objective
    off = dataclasses.replace(plan, phase=(RECOVERY, RECOVERY) + plan.phase[2:])
    assert plan_cost(off) == pytest.approx(plan.objective + 2 * OFF_ZONE_PENALTY_M)
    # the team's hysteresis asks whether a probe leaves its zones, not whether its cost reaches the penalty:
    # an objective below zero puts a plan with one slot out of zone under 1e4 m
    one = dataclasses.replace(plan, phase=(RECOVERY,) + plan.phase[1:])
    assert plan.objective < 0 and plan_cost(one) < OFF_ZONE_PENALTY_M
    assert leaves_zones(one) and leaves_zones(off) and not leaves_zones(plan)
