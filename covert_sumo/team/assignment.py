"""Which UAV covers which target (SPEC §11): the cost of a UAV for a target and the optimal assignment with hysteresis.

Cost (:func:`plan_cost`): the UAV's own planned objective (11) for the target's coming zones,
sum of nu delta - lambda kappa over the planned slots [m] (lower is better), plus
:data:`OFF_ZONE_PENALTY_M` for every planned slot that ends outside its zone (an infeasible or
recovery plan). The penalty dwarfs any objective difference of feasible plans (|lambda kappa|
is a few hundred metres over a horizon with the paper's parameters), so a UAV whose plan leaves
the target's zones always costs more than one whose plan stays in them.

Assignment (:func:`assign`): the cost matrix C[uav, target] plus the switching penalty
(hysteresis, ``switch_penalty_m`` [m], the team section's parameter) on every pair that is not
in the current assignment, minimised by :func:`scipy.optimize.linear_sum_assignment` (the
Hungarian method; K UAVs, M targets, min(K, M) pairs). So the team hands a target over only
when the new UAV's plan is better by more than the penalty: with a penalty below
:data:`OFF_ZONE_PENALTY_M`, a UAV whose plan leaves its target's zones hands off to one whose
plan does not. :func:`assign_reference` is the brute force over permutations (test reference).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from scipy.optimize import linear_sum_assignment

from ..planners.plan import TRACK, Plan

FloatArray = npt.NDArray[np.float64]
OFF_ZONE_PENALTY_M = 1.0e4  # [m] added to a plan's objective per planned slot that ends out of its zone
Assignment = tuple[int | None, ...]  # per target: the index of the UAV covering it (None: no UAV)


def leaves_zones(plan: Plan) -> bool:
    """True when some planned slot of ``plan`` ends out of its zone (a recovery or approach slot)."""
    return any(phase != TRACK for phase in plan.phase)


def plan_cost(plan: Plan) -> float:
    """A UAV's cost [m] for a target: its plan's objective plus the off-zone penalty per slot out of zone."""
    off = sum(phase != TRACK for phase in plan.phase)
    return float(plan.objective) + OFF_ZONE_PENALTY_M * off


def _with_hysteresis(cost: FloatArray, current: Assignment | None, switch_penalty_m: float) -> FloatArray:
    """C[uav, target] plus the switching penalty where the pair is not the current one (none before the first)."""
    c = np.array(cost, dtype=float)
    if current is None:
        return c
    keep = np.zeros_like(c, dtype=bool)
    for target, uav in enumerate(current):
        if uav is not None:
            keep[uav, target] = True
    return np.where(keep, c, c + switch_penalty_m)


def assign(cost: npt.ArrayLike, current: Assignment | None = None, switch_penalty_m: float = 0.0) -> Assignment:
    """The assignment of least total cost (plus hysteresis) of a (K UAVs, M targets) cost matrix [m].

    Every target gets a UAV when K >= M; with K < M, M - K targets get None. Costs must be finite.
    """
    c = _with_hysteresis(np.asarray(cost, dtype=float), current, switch_penalty_m)
    if c.ndim != 2 or not np.all(np.isfinite(c)):
        raise ValueError(f"assign: expected a finite (uavs, targets) matrix, got shape {c.shape}")
    rows, cols = linear_sum_assignment(c)
    out: list[int | None] = [None] * c.shape[1]
    for uav, target in zip(rows.tolist(), cols.tolist(), strict=True):
        out[target] = uav
    return tuple(out)


def assignment_cost(cost: npt.ArrayLike, assignment: Assignment, current: Assignment | None = None,
                    switch_penalty_m: float = 0.0) -> float:
    """Total cost [m] of ``assignment`` under ``cost`` plus hysteresis."""
    c = _with_hysteresis(np.asarray(cost, dtype=float), current, switch_penalty_m)
    return float(sum(c[uav, target] for target, uav in enumerate(assignment) if uav is not None))


def assign_reference(cost: npt.ArrayLike, current: Assignment | None = None,
                     switch_penalty_m: float = 0.0) -> float:
    """Slow obvious optimum of :func:`assign`: the least total cost [m] over every injective UAV choice."""
    c = np.asarray(cost, dtype=float)
    n_uav, n_target = c.shape
    best = math.inf
    if n_uav >= n_target:
        for uavs in itertools.permutations(range(n_uav), n_target):
            best = min(best, assignment_cost(c, tuple(uavs), current, switch_penalty_m))
        return best
    for targets in itertools.permutations(range(n_target), n_uav):
        choice: list[int | None] = [None] * n_target
        for uav, target in enumerate(targets):
            choice[target] = uav
        best = min(best, assignment_cost(c, tuple(choice), current, switch_penalty_m))
    return best


def hand_offs(before: Assignment | None, after: Assignment) -> Sequence[int]:
    """The targets whose UAV changed from ``before`` to ``after`` (none at the first assignment)."""
    if before is None:
        return ()
    return tuple(t for t, (a, b) in enumerate(zip(before, after, strict=True)) if a != b)
