"""Forward dynamic programming over gridded zones (paper §III-B, (13)-(16)).

Stage k holds *labels*: a waypoint with the exact heading and cost of the best path
that reaches it. Transition cost (13): c_ij = nu_ij*delta - lam*eta*|alpha_j - alpha_i|
- lam*|d_j - d_i|, with nu_ij from the exact one-slot solver, so a plan is flyable as
planned. Two state models, selected by name:

- ``paper``: one label per candidate point (position-only DP, faithful to the paper).
  The heading at a point is the one of its best predecessor, so the DP is a heuristic
  and can trap itself (SPEC §5).
- ``heading``: one label per (candidate point, heading bin), *plus* the paper's own
  label at each point (the best extension of paper labels). Because the paper's labels
  are always among the heading DP's labels, on identical candidates its objective is
  never worse than ``paper``'s.

Feasibility measures (``heading`` by default; all switchable in ``PlannerConfig``):
candidates of stage k include motion-primitive successors (a fan of speeds and arc
angles) of spread-out labels of stage k-1, so slow flight is never starved by the
grid spacing; ``lookahead_slots`` zero-weight stages beyond the horizon keep only
plans that can stay in the predicted zones for at least a U-turn longer. When the
hard-constrained search finds no plan, a soft search (same DP, zones as penalties,
``recovery_penalty_per_m``) gives the best-effort manoeuvre towards the zones; its
slots are flagged recovery, or approach when the start is outside the current zone.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt

from .. import _kernels
from ..config import Disguise, PlannerConfig, UavLimits
from ..geometry import wrap_angle
from ..kinematics import (
    _solver_args,
    arc_for_bearing,
    max_turn_per_slot,
    primitive_endpoints,
    primitive_fan,
    solve_slots,
)
from ..zones import FlightZone, branch_pairs
from .plan import Plan, PlanDiagnostics, UavState, plan_from_waypoints

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

_BEARING_MARGIN_RAD = 1e-9  # transitions this close to the one-slot bearing limit count as infeasible
_SPEED_MARGIN = 1e-9  # relative margin below Vmax, so re-solving a plan never flips feasibility
_RECOVERY_PARENTS = 8  # fewest labels per stage expanded by primitives in the soft search


@dataclass(frozen=True)
class _Labels:
    """The labels of one stage (parallel arrays)."""

    x: FloatArray
    y: FloatArray
    heading: FloatArray
    cost: FloatArray
    alpha: FloatArray  # (rows of the stage zone's ``relative``, n): one row per distinct branch pose
    dist: FloatArray  # (rows, n)
    parent: IntArray  # index into the previous stage's labels
    paper: npt.NDArray[np.bool_]  # this label is the paper DP's label at its point

    def __len__(self) -> int:
        return len(self.x)


def argmin_per_key(key: IntArray, cost: FloatArray, n_keys: int) -> IntArray:
    """Index of the smallest cost for each distinct key in [0, n_keys) (ties: the lowest index). O(n)."""
    if len(key) == 0:
        return np.empty(0, dtype=np.int64)
    best = np.full(n_keys, np.inf)
    np.minimum.at(best, key, cost)
    tied = np.flatnonzero(cost == best[key])
    first = np.full(n_keys, len(key), dtype=np.int64)
    np.minimum.at(first, key[tied], tied)
    return first[first < len(key)]


def argmin_per_key_reference(key: IntArray, cost: FloatArray) -> IntArray:
    """Slow obvious version of :func:`argmin_per_key` (test reference)."""
    best: dict[int, int] = {}
    for i, (k, c) in enumerate(zip(key.tolist(), cost.tolist(), strict=True)):
        if k not in best or c < cost[best[k]]:
            best[k] = i
    return np.array(sorted(best.values()), dtype=np.int64)


def _search_args(bearing_limit_rad: float, limits: UavLimits) -> tuple[float, float, float, float]:
    """Tangent of the bearing cut-off, reach [m] and speed limits [m/s] (least, largest) of the transition search.

    The speed limits are pulled in by the numerical margin, so re-solving a plan never flips feasibility.
    """
    return (math.tan(bearing_limit_rad - _BEARING_MARGIN_RAD), limits.v_max * limits.slot_s,
            limits.v_min * (1.0 + _SPEED_MARGIN), limits.v_max * (1.0 - _SPEED_MARGIN))


def _cone_args(total_turn: float, limits: UavLimits, bearing_limit_rad: float | None,
               ) -> tuple[float, float, float, float, float, float, float, FloatArray, FloatArray]:
    """Trailing arguments of the compiled transition search: cut-off, reach [m] and solver arguments.

    ``bearing_limit_rad``: as in :func:`cone_pairs` (None: the exact limit T/2).
    """
    cut = total_turn / 2.0 if bearing_limit_rad is None else bearing_limit_rad
    tan_cut, reach, v_floor, v_cap = _search_args(cut, limits)
    return (tan_cut, reach, *_solver_args(total_turn, v_cap, limits.w_max, v_floor))


def cone_pairs(prev: _Labels, cand_x: FloatArray, cand_y: FloatArray, total_turn: float,
               limits: UavLimits, bearing_limit_rad: float | None = None,
               ) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """Feasible transitions label i -> candidate j: (i, j, speed [m/s], final heading [rad]), compiled.

    ``bearing_limit_rad``: the largest bearing a transition may have (default the exact limit T/2;
    a planning margin lowers it, :meth:`~covert_sumo.config.PlannerConfig.bearing_limit_rad`).
    """
    return _kernels.cone_pairs(prev.x, prev.y, prev.heading, cand_x, cand_y,
                               *_cone_args(total_turn, limits, bearing_limit_rad))


def cone_pairs_reference(prev: _Labels, cand_x: FloatArray, cand_y: FloatArray, total_turn: float,
                         limits: UavLimits, bearing_limit_rad: float | None = None,
                         ) -> tuple[IntArray, IntArray, FloatArray, FloatArray]:
    """Slow obvious version of :func:`cone_pairs`: dense numpy over all pairs, then the batch solver."""
    cut = total_turn / 2.0 if bearing_limit_rad is None else bearing_limit_rad
    tan_half, reach, v_floor, v_cap = _search_args(cut, limits)
    dx = cand_x[None, :] - prev.x[:, None]
    dy = cand_y[None, :] - prev.y[:, None]
    cos_h, sin_h = np.cos(prev.heading)[:, None], np.sin(prev.heading)[:, None]
    ahead = dx * cos_h + dy * sin_h
    left = dy * cos_h - dx * sin_h
    mask = (ahead > 0.0) & (np.abs(left) <= tan_half * ahead) & (dx * dx + dy * dy <= reach * reach)
    li, mj = np.nonzero(mask)
    sol = solve_slots(prev.x[li], prev.y[li], prev.heading[li], cand_x[mj], cand_y[mj],
                      slot_s=limits.slot_s, v_max=v_cap, w_max=limits.w_max, v_min=v_floor)
    ok = sol.feasible
    return li[ok], mj[ok], sol.speed[ok], sol.final_heading[ok]


@dataclass(frozen=True)
class _StageCost:
    """What a DP stage's transition cost (13) reads besides the transitions: see :func:`relax_stage`."""

    alpha: FloatArray  # (rows, candidates) [rad]: the stage zone's ``relative`` of the candidates
    dist: FloatArray  # (rows, candidates) [m]
    pairs: list[tuple[int, int, float]]  # (row of the previous labels' alpha/dist, row of this stage's, weight)
    eta: float  # [m/rad]
    length_w: float  # weight of the path length
    penalty: FloatArray | None  # per candidate, added in the soft search


def relax_stage(prev: _Labels, cand_x: FloatArray, cand_y: FloatArray, stage: _StageCost, bins: int, beam: int,
                total_turn: float, limits: UavLimits, bearing_limit_rad: float | None = None, parts: int | None = None,
                ) -> tuple[int, IntArray, IntArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """One DP stage (15) over the transitions of :func:`cone_pairs`, compiled, without storing every transition.

    Returns the number of feasible transitions and, of those kept as labels: label index, candidate index, final
    heading [rad] (not wrapped), cost, paper flag. Cost (13) of transition i -> j: the label's cost plus
    ``stage.length_w`` * speed [m/s] * slot [s], minus, per ``stage.pairs`` entry, its weight times (eta [m/rad]
    |d alpha| [rad] + |d d| [m]) between the rows it names; plus ``stage.penalty[j]`` in the soft search. Kept: the
    cheapest transition per (candidate, heading bin of ``bins``) and the paper DP's cheapest per candidate (ties: the
    first in :func:`cone_pairs`' order); over ``beam``, the ``beam`` cheapest and every paper label.

    ``parts``: the searches the candidates are dealt to, run on numba's threads (None: one per thread); the
    result is the same for any. Off the main thread (a Dask worker's task, a user's thread) the stage runs on
    the calling thread alone (:data:`~covert_sumo._kernels.relax_stage_one_thread`), with the same result.
    """
    rows_prev = np.array([p[0] for p in stage.pairs], dtype=np.int64)
    rows_cur = np.array([p[1] for p in stage.pairs], dtype=np.int64)
    lam_w = np.array([p[2] for p in stage.pairs], dtype=np.float64)
    penalty = np.empty(0) if stage.penalty is None else stage.penalty
    main = threading.current_thread() is threading.main_thread()
    kernel = _kernels.relax_stage if main else _kernels.relax_stage_one_thread
    return kernel(prev.x, prev.y, prev.heading, prev.cost, prev.paper, prev.alpha, prev.dist, cand_x, cand_y,
                  stage.alpha, stage.dist, rows_prev, rows_cur, lam_w, stage.eta, stage.length_w, limits.slot_s,
                  penalty, bins, bins / (2.0 * math.pi), beam, *_cone_args(total_turn, limits, bearing_limit_rad),
                  parts if parts is not None else numba.get_num_threads() if main else 1)


def relax_stage_reference(prev: _Labels, cand_x: FloatArray, cand_y: FloatArray, stage: _StageCost, bins: int,
                          beam: int, total_turn: float, limits: UavLimits, bearing_limit_rad: float | None = None,
                          ) -> tuple[int, IntArray, IntArray, FloatArray, FloatArray, npt.NDArray[np.bool_]]:
    """Slow obvious version of :func:`relax_stage`: :func:`cone_pairs`, then numpy and :func:`argmin_per_key`."""
    li, mj, speed, final_heading = cone_pairs(prev, cand_x, cand_y, total_turn, limits, bearing_limit_rad)
    cost = prev.cost[li] + stage.length_w * speed * limits.slot_s
    for row_prev, row_cur, weight in stage.pairs:
        # both in (-pi, pi]: wrapped |d alpha| = min(x, 2pi - x)
        dalpha = np.abs(stage.alpha[row_cur, mj] - prev.alpha[row_prev, li])
        cost = cost - weight * (stage.eta * np.minimum(dalpha, 2.0 * math.pi - dalpha)
                                + np.abs(stage.dist[row_cur, mj] - prev.dist[row_prev, li]))
    if stage.penalty is not None:
        cost = cost + stage.penalty[mj]
    heading_bin = np.floor((final_heading + math.pi) * (bins / (2.0 * math.pi))).astype(np.int64) % bins
    best = np.zeros(len(li), dtype=bool)  # the transitions kept: the best per (candidate, heading bin) ...
    best[argmin_per_key(mj * bins + heading_bin, cost, len(cand_x) * bins)] = True
    paper_pairs = np.flatnonzero(prev.paper[li])
    paper = np.zeros(len(li), dtype=bool)  # ... and the paper DP's best per candidate
    paper[paper_pairs[argmin_per_key(mj[paper_pairs], cost[paper_pairs], len(cand_x))]] = True
    chosen = np.flatnonzero(best | paper)
    is_paper = paper[chosen]
    if len(chosen) > beam:  # keep the cheapest labels, and every paper-chain label
        order = np.argsort(cost[chosen], kind="stable")
        keep = np.zeros(len(chosen), dtype=bool)
        keep[order[:beam]] = True
        keep |= is_paper
        chosen, is_paper = chosen[keep], is_paper[keep]
    return len(li), li[chosen], mj[chosen], final_heading[chosen], cost[chosen], is_paper


class ForwardDP:
    """The forward DP planner; ``mode`` is ``"heading"`` or ``"paper"``.

    It plans with the configuration's margins (:meth:`~covert_sumo.config.PlannerConfig.planning_limits`,
    :meth:`~covert_sumo.config.PlannerConfig.bearing_limit_rad`): every slot of a plan has speed at most
    Vmax (1 - speed_margin), arcs at Wmax (1 - turn_margin) and a bearing at most (1 - bearing_margin)
    of that Wmax's limit; the motion primitives are cut at the same bearing. ``self.limits`` are the
    planning limits.
    """

    def __init__(self, mode: str, limits: UavLimits, disguise: Disguise, config: PlannerConfig) -> None:
        if mode not in ("heading", "paper"):
            raise ValueError(f"mode = {mode!r}: accepted is 'heading' or 'paper'")
        self.mode = mode
        self.name = mode
        self.limits = config.planning_limits(limits)
        self.disguise = disguise
        self.config = config
        self._total_turn = max_turn_per_slot(limits.slot_s, self.limits.w_max)
        self._bearing_limit = config.bearing_limit_rad(self._total_turn)
        self._arc_limit = arc_for_bearing(self._bearing_limit, self._total_turn)  # T without a bearing margin
        self._bins = config.heading_bins if mode == "heading" else 1
        self._fan = primitive_fan(self.limits.v_max, self._arc_limit, config.primitive_speeds, config.primitive_arcs,
                                  v_min=self.limits.v_min)  # motion primitives: speeds [m/s], signed arcs [rad]

    @property
    def zones_per_replan(self) -> int:
        """N objective stages plus the zero-weight look-ahead."""
        return self.config.zones_per_replan

    # ------------------------------------------------------------------ public
    def plan(self, start: UavState, zones: Sequence[FlightZone],
             warm_start: tuple[FloatArray, FloatArray] | None = None) -> Plan:
        """Plan the next ``horizon_slots`` slots from ``start``; zones[0] is the current zone.

        ``warm_start``: waypoints (x, y) [m] of the previous plan not flown yet (its look-ahead
        tail); point i becomes a candidate of stage i+1, so a previous viable continuation is
        always among the options.
        """
        t0 = time.perf_counter()
        cfg = self.config
        n_track = min(cfg.horizon_slots, len(zones) - 1)
        n_look = min(cfg.lookahead_slots, len(zones) - 1 - n_track)
        if n_track < 1:
            raise ValueError("plan: zones must hold the current zone and at least one predicted zone")
        zones = zones[: 1 + n_track + n_look]
        counts: dict[str, list[int]] = {"candidates": [], "labels": [], "transitions": [0]}
        approach = not bool(zones[0].contains(start.x, start.y))
        stages = self._search(start, zones, n_track, soft=False, counts=counts, warm_start=warm_start)
        recovery = stages is None
        if stages is None:
            counts = {"candidates": [], "labels": [], "transitions": counts["transitions"]}
            stages = self._search(start, zones, n_track, soft=True, counts=counts, warm_start=warm_start)
            assert stages is not None  # the soft search always has primitive successors
        xs, ys, hs = self._backtrack(stages)
        diagnostics = PlanDiagnostics(
            planner=self.name,
            feasible=not recovery,
            recovery_used=recovery,
            approach=approach,
            empty_zones=sum(z.empty for z in zones[1:]),
            candidates=tuple(counts["candidates"]),
            labels=tuple(counts["labels"]),
            transitions=counts["transitions"][0],
            time_ms=0.0,
        )
        plan = plan_from_waypoints(start, xs[:n_track], ys[:n_track], hs[:n_track], zones, self.limits,
                                   (self.disguise.lam, self.disguise.eta), diagnostics,
                                   lookahead=(xs[n_track:], ys[n_track:]))
        elapsed_ms = (time.perf_counter() - t0) * 1e3
        return dataclasses.replace(plan, diagnostics=dataclasses.replace(diagnostics, time_ms=elapsed_ms))

    # ----------------------------------------------------------------- search
    def _search(self, start: UavState, zones: Sequence[FlightZone], n_track: int, soft: bool,
                counts: dict[str, list[int]], warm_start: tuple[FloatArray, FloatArray] | None) -> list[_Labels] | None:
        """Run the DP over stages 1..K; None when some stage has no label (hard search only).

        A look-ahead stage without labels (e.g. an empty zone ahead) fails the hard search too,
        so the soft search plans instead: ending the look-ahead there and keeping the tracking
        stages (commit 7e2eb84, reverted in 9deb8eb) was measured worse with ``covert-sumo run
        --route R --seed S`` over seeds 1-10 of the six known routes (in zone 95.8 % against
        96.2 %, 33 against 37 runs meeting both targets, though 736 against 1119 recovery plans).
        Two UAVs following two targets that part (``scenarios/team-split-seeds.toml``, two-UAV arm, the
        five routes other than west-oakland-3): of the 335 slots a target lost after it was first
        covered, its assigned UAV flew 325 on a soft plan that ends it outside the zone planned in. Two
        variants of its penalty were measured in ad-hoc runs of that arm (not recorded) and not kept:
        each stage's penalty also counting the violation of the zone without uncertainty ten times, so
        that a recovery ends in the true zone where it can (both targets >= 95 % after the split in 38
        against 37 of 49 runs), and the look-ahead stages' penalties weighted 0.1, so that the coming
        slots count more (37 of 49).
        """
        alpha0, dist0 = zones[0].relative(start.x, start.y)
        stages = [_Labels(np.array([start.x]), np.array([start.y]), np.array([start.heading]),
                          np.zeros(1), alpha0, dist0, np.array([-1]), np.array([True]))]
        for k in range(1, len(zones)):
            tracking = k <= n_track
            cand_x, cand_y = self._candidates(zones[k], stages[-1], tracking, soft)
            if (warm_start is not None and k <= len(warm_start[0])
                    and (soft or zones[k].contains(*(w[k - 1] for w in warm_start)))):
                cand_x = np.append(cand_x, warm_start[0][k - 1])
                cand_y = np.append(cand_y, warm_start[1][k - 1])
            counts["candidates"].append(len(cand_x))
            labels = self._relax(stages[-1], cand_x, cand_y, (zones[k - 1], zones[k]), tracking, soft, counts)
            if labels is None:
                return None
            counts["labels"].append(len(labels))
            stages.append(labels)
        return stages

    def _candidates(self, zone: FlightZone, prev: _Labels, tracking: bool, soft: bool,
                    ) -> tuple[FloatArray, FloatArray]:
        """Grid points of the zone plus motion-primitive successors of spread-out labels."""
        cfg = self.config
        n_r, n_a = (cfg.grid_radial, cfg.grid_angular) if tracking else (
            cfg.lookahead_grid_radial, cfg.lookahead_grid_angular)
        grid_zone = zone.nominal() if soft and zone.empty else zone  # no safe set: aim at the nominal zone
        gx, gy = grid_zone.polar_grid(n_r, n_a)
        if not soft and (self.mode == "paper" or cfg.primitive_parents == 0):
            return gx, gy
        # the soft (recovery) search always uses primitives: they guarantee successors
        n_par = min(max(cfg.primitive_parents, _RECOVERY_PARENTS if soft else 0), len(prev))
        ranks = np.unique(np.linspace(0, len(prev) - 1, n_par).round().astype(int))
        parents = np.argsort(prev.cost, kind="stable")[ranks]  # spread over the cost order, best first
        lim = self.limits
        speeds, arcs = self._fan
        px, py, _ = primitive_endpoints(prev.x[parents, None], prev.y[parents, None],
                                        prev.heading[parents, None], speeds[None, :], arcs[None, :],
                                        slot_s=lim.slot_s, w_max=lim.w_max)
        px, py = px.ravel(), py.ravel()
        if not soft:
            inside = zone.contains(px, py)
            px, py = px[inside], py[inside]
        return np.concatenate([gx, px]), np.concatenate([gy, py])

    def _relax(self, prev: _Labels, cand_x: FloatArray, cand_y: FloatArray, zones: tuple[FlightZone, FlightZone],
               tracking: bool, soft: bool, counts: dict[str, list[int]]) -> _Labels | None:
        """One DP stage (15): best label per (candidate, heading bin) over all feasible transitions.

        ``zones``: those of the previous stage and of this one; the disguise term is weighted over
        their branches (:func:`~covert_sumo.zones.branch_pairs`).
        """
        if len(cand_x) == 0:
            return None
        cfg = self.config
        prev_zone, zone = zones
        alpha_c, dist_c = zone.relative(cand_x, cand_y)
        lam = self.disguise.lam if tracking else 0.0
        pairs = [(row_prev, row_cur, lam * weight) for row_prev, row_cur, weight in branch_pairs(prev_zone, zone)
                 ] if lam else []
        penalty = cfg.recovery_penalty_per_m * zone.violation_m(cand_x, cand_y) if soft else None
        stage = _StageCost(alpha_c, dist_c, pairs, self.disguise.eta, 1.0 if tracking else 0.0, penalty)
        beam = cfg.beam if tracking else max(cfg.beam // 4, 1)  # look-ahead only has to stay viable
        n, li, mj, final_heading, cost, is_paper = relax_stage(prev, cand_x, cand_y, stage, self._bins, beam,
                                                               self._total_turn, self.limits, self._bearing_limit)
        counts["transitions"][0] += n
        if n == 0:
            return None
        return _Labels(cand_x[mj], cand_y[mj], wrap_angle(final_heading), cost, alpha_c[:, mj], dist_c[:, mj], li,
                       is_paper)

    @staticmethod
    def _backtrack(stages: list[_Labels]) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Waypoints and headings of stages 1..K along the parents of the cheapest final label (16)."""
        idx = int(np.argmin(stages[-1].cost))
        path = []
        for labels in reversed(stages[1:]):
            path.append((labels.x[idx], labels.y[idx], labels.heading[idx]))
            idx = int(labels.parent[idx])
        xs, ys, hs = np.array(path[::-1]).T
        return xs, ys, hs
