"""The team's online loop: K :class:`~covert_sumo.mission.CovertTracker`s, M targets, one observation each per slot.

:class:`TeamTracker` is called once per slot with the measured target (or one observation per
target, with one predictor per target), like the single tracker.

- **Replans.** Every member keeps its own replan rules (:meth:`~covert_sumo.mission.CovertTracker.replan_due`)
  on the target it serves. When a UAV assigned to a target has a reason (or at the first slot) it is a *team replan*:
  the assignment is decided again; a member whose role changed, or that was probed for the
  target it is now assigned to, replans this slot (``team`` when it has no reason of its own).
- **Assignment** (:mod:`covert_sumo.team.assignment`): at a team replan each incumbent probes the
  plan it would make in its target's zones (:meth:`~covert_sumo.mission.CovertTracker.probe`);
  while every such plan stays in its zones the assignment stands (hysteresis). Otherwise every
  member probes every target, the cost C[uav, target] is that plan's objective plus the off-zone
  penalty, and the optimal assignment with the switching penalty ``team.switch_penalty_m`` picks
  a UAV per target. A change is a hand-off: the UAV whose plan leaves the target's zones hands over
  to one whose plan does not. A member assigned to a target it probed flies that probe (it is
  the plan it would make), unless it has discs to keep and the probe is a recovery or enters one.
- **Roles** (:mod:`covert_sumo.team.relay`): an assigned UAV plans in its target's zones (predicted
  by that target's predictor, which the member then holds), the others are relays, dealt to the
  targets least covered so far first (``team.relay_by_coverage``; the team counts each target's
  covered slots from the measured poses, as the team metrics do).
- **Separation** (:mod:`covert_sumo.team.separation`): members plan in priority order, the
  assigned ones first (by target), then the relays in UAV order. A member that replans plans in
  zones less the discs around the plans in force of the members before it, and around the point
  where each later member's plan in force ends the coming slot (a UAV cannot turn away from a
  plan it is already flying within one slot); a member that does not replan but whose plan in
  force comes within the disc radius of the plans before it replans (``team``). So the plans in
  force keep the separation, and a plan yields to a later member's only over the coming slot.
  With altitude layers (``team.layer_spacing_m`` >= ``separation_m``) the separation is vertical:
  every member plans in the plain zones and none replans for coming near another.
- **Cores.** Members probe and plan one after the other; each plan's DP stages run on all of
  numba's threads (:func:`covert_sumo.planners.dp.relax_stage`), with the same result on any number.
- **Gaps** (``team.relay_fill_gaps``): a relay steps after the UAV assigned to its target; when that
  UAV's decision this slot is not in its zone (its plan ends the coming slot outside it), the relay
  plans in that coming zone held (:mod:`covert_sumo.team.relay`, rule 0), replanning every slot
  of the gap and once when it closes.

With one UAV and one target there is no probe and no constraint, and the member's decisions are
exactly those of a lone :class:`~covert_sumo.mission.CovertTracker` (tested). :meth:`TeamTracker.step`
returns UAV 0's decision (the run's ``steps.csv`` is UAV 0's); every member's are in
:attr:`TeamTracker.decisions`. Several targets are SUMO vehicles (:mod:`covert_sumo.sim.cosim`, one
predictor per target) or known tracks (:func:`fly_team_track` with a list of tracks and predictors).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from ..config import Disguise, UavLimits
from ..control import Flight, make_flight
from ..mission import PAPER_START, CovertTracker, MissionResult, SlotDecision, finish_mission, planning_w_max
from ..model import Mission
from ..planners import make_planner
from ..planners.plan import TRACK, Plan, Planner, UavState, WarmStart
from ..prediction import PREDICTORS, Prediction, PredictionContext, Predictor, RoadAheadPredictor, TargetObservation
from ..roads import Polyline, constant_speed_track
from ..zones import FlightZone, ZoneShape, feasible_zone
from .assignment import Assignment, assign, hand_offs, leaves_zones, plan_cost
from .params import Team
from .relay import relay_order, relay_target, relay_zones
from .separation import clear_of, disc_penetration_m, planned_points, planning_radius_m, separated, strict

FloatArray = npt.NDArray[np.float64]
TEAM_REPLAN = "team"  # replan reason of a member that replans because the team does
ROAD_STEP_M = 5.0  # [m] between the poses a relay looks at on its target's road ahead


@dataclass
class Seat:
    """One member's place in the team: the zones it plans in and the separation it keeps (a ``ZonePolicy``)."""

    radius_m: float  # disc radius D around the other UAVs' waypoints [m]
    offset_m: float  # a relay's offset along the target's heading [m]
    turn_rad: float  # a relay waits behind the road after a coming turn sharper than this [rad]
    ahead_mps: float  # a relay waits ahead of a target predicted faster than this [m/s] (inf: never)
    slot_s: float  # [s]
    turn_ahead_m: float = 0.0  # a relay also looks this far along the target's road for a sharp turn [m] (0: not)
    branch_turns: bool = True  # relays of a mixture wait past its branches' sharp turns first (relay_branch_turns)
    gap: bool = False  # a relay: its target's assigned UAV plans to miss the coming zone (relay_fill_gaps)
    target: int = 0
    rank: int = 0  # 0: assigned to ``target``; r >= 1: relay of rank r (covert_sumo.team.relay)
    others: list[tuple[FloatArray, FloatArray]] = field(default_factory=list)  # other plans' points per stage

    def road(self, tracker: CovertTracker, observation: TargetObservation,
             branch: tuple[str, ...] | None = None) -> FloatArray | None:
        """A relay's poses ahead on its target's road, every :data:`ROAD_STEP_M` up to ``turn_ahead_m`` (None: none).

        ``branch``: along the branch of the target's mixture that drives these roads (None: the most probable).
        """
        if self.rank == 0 or self.turn_ahead_m <= 0.0 or not isinstance(tracker.predictor, RoadAheadPredictor):
            return None
        steps = np.arange(1, math.ceil(self.turn_ahead_m / ROAD_STEP_M) + 1, dtype=np.float64)
        return tracker.predictor.road_ahead(observation, steps * ROAD_STEP_M, branch)

    def zones(self, tracker: CovertTracker, observation: TargetObservation, prediction: Prediction) -> list[FlightZone]:
        """The target's zones when assigned, a relay's otherwise."""
        if self.rank == 0:
            return tracker.zones_for(observation, prediction)
        # looked up once per branch, only if a rule needs it
        road = functools.cache(lambda branch=None: self.road(tracker, observation, branch))
        return relay_zones(tracker, observation, prediction, self.rank, self.offset_m, self.turn_rad,
                           self.ahead_mps, self.slot_s, tracker.plan_wind_mps, road, gap=self.gap,
                           branch_turns=self.branch_turns)

    def constrain(self, zones: list[FlightZone]) -> list[FlightZone]:
        """The zones less the discs around the other members' planned points."""
        return separated(zones, self.others, self.radius_m)


class _Probed:
    """A member's planner that answers its next call with a plan probed for the same inputs (one shot).

    At a team replan a UAV assigned to the target it probed plans in that probe's zones with its
    warm start: its plan is the probe's, when the probe keeps clear of the discs it plans against.
    """

    def __init__(self, inner: Planner) -> None:
        self.inner, self.name = inner, inner.name
        self.ready: Plan | None = None

    @property
    def zones_per_replan(self) -> int:
        """The inner planner's."""
        return self.inner.zones_per_replan

    def plan(self, start: UavState, zones: Sequence[FlightZone], warm_start: WarmStart | None = None) -> Plan:
        """The probed plan if one is ready, else the inner planner's.

        A plan whose waypoints enter the discs (a recovery: the search only pays a penalty for them) is
        planned again with the discs outweighing any zone (:func:`~covert_sumo.team.separation.strict`),
        and the one less inside them is flown.
        """
        ready, self.ready = self.ready, None
        if ready is not None:
            return ready
        plan = self.inner.plan(start, zones, warm_start)
        inside = disc_penetration_m(plan, zones)
        if inside <= 0.0:
            return plan
        retry = self.inner.plan(start, strict(zones), warm_start)
        best = retry if disc_penetration_m(retry, zones) < inside else plan
        total_ms = plan.diagnostics.time_ms + retry.diagnostics.time_ms
        return dataclasses.replace(best, diagnostics=dataclasses.replace(best.diagnostics, time_ms=total_ms))


@dataclass(frozen=True)
class SlotRole:
    """What a member was in one slot: the target it served and its rank (0: assigned to it; r >= 1: its relay)."""

    target: int
    rank: int

    @property
    def assigned(self) -> bool:
        """True when the member covered ``target`` itself (not as a relay)."""
        return self.rank == 0


def team_starts(lead: UavState, offsets: Sequence[tuple[float, float, float]]) -> list[UavState]:
    """Every UAV's start from the lead's (UAV 0's) and its offset (forward [m], left [m], heading [rad]) from it.

    The offsets are :meth:`~covert_sumo.team.params.Team.start_offsets_m`: by default UAV i starts
    ``i * start_spacing_m`` to the left of the lead, with the same heading.
    """
    cos, sin = math.cos(lead.heading), math.sin(lead.heading)
    return [UavState(lead.x + forward * cos - left * sin, lead.y + forward * sin + left * cos,
                     lead.heading + turn) for forward, left, turn in offsets]


Observations = TargetObservation | Sequence[TargetObservation]  # one target's, or one per target


@dataclass
class TeamTracker:
    """K trackers following M targets as a team (the rules in the module docstring).

    ``predictors``: one per target, in the order of the observations :meth:`step` is given; empty
    for one target, which the members' own predictor predicts. A member assigned to (or relaying
    for) target j predicts with ``predictors[j]`` from j's observation.
    """

    members: Sequence[CovertTracker]
    team: Team
    limits: UavLimits | Sequence[UavLimits]  # one for every member, or one each: v_max and slot_s of the discs
    wind_mps: tuple[float, float] = (0.0, 0.0)  # steady wind [m/s]: the plans' air-mass frame
    predictors: Sequence[Predictor] = ()
    assignment: Assignment | None = None  # per target, the member covering it
    hand_offs_per_target: list[int] = field(default_factory=list)
    decisions: list[list[SlotDecision]] = field(default_factory=list)  # per member, per slot
    roles: list[list[SlotRole]] = field(default_factory=list)  # per member, per slot
    starts: list[UavState] = field(default_factory=list)
    step_ms: list[float] = field(default_factory=list)  # per slot: wall time of the team's step (probes, plans) [ms]
    # per target, from the measured poses: slots some member ended in its nominal zone, and slots since it first did
    covered_seen: list[int] = field(default_factory=list)
    tracked_seen: list[int] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.member_limits = member_limits(self.limits, len(self.members))
        self.slot_s = self.member_limits[0].slot_s
        # one disc radius for every pair: the separation plus a slot at the team's largest Vmax (separation module)
        radius = planning_radius_m(self.team.separation_m, max(lim.v_max for lim in self.member_limits), self.slot_s)
        self.seats = [Seat(radius, self.team.relay_offset_m, self.team.relay_turn_rad,
                           lim.v_max if self.team.relay_ahead else math.inf, self.slot_s, self.team.relay_turn_ahead_m,
                           self.team.relay_branch_turns)
                      for lim in self.member_limits]
        self._probed = [_Probed(m.planner) for m in self.members]
        for member, seat, probed in zip(self.members, self.seats, self._probed, strict=True):
            member.zone_policy = seat
            if len(self.members) > 1 or self.targets > 1:  # probes are made: a member may fly one
                member.planner = probed
        self.decisions = [[] for _ in self.members]
        self.roles = [[] for _ in self.members]
        self.starts = [m.state for m in self.members]
        self.hand_offs_per_target = [0] * self.targets
        self.covered_seen, self.tracked_seen = [0] * self.targets, [0] * self.targets

    @property
    def targets(self) -> int:
        """M, the targets followed."""
        return max(len(self.predictors), 1)

    @property
    def hand_off_count(self) -> int:
        """Hand-offs over every target."""
        return sum(self.hand_offs_per_target)

    @property
    def uav_states(self) -> list[UavState]:
        """Every member's state now (UAV 0 first)."""
        return [m.state for m in self.members]

    @property
    def recovery_replans(self) -> int:
        """UAV 0's recovery replans (what a single-UAV run reports)."""
        return self.members[0].recovery_replans

    def _predictor(self, target: int) -> Predictor:
        return self.predictors[target] if self.predictors else self.members[0].predictor

    def _assign(self, observations: Sequence[TargetObservation]) -> None:
        """Decide the assignment and every seat's role (and predictor); mark the probes a member may fly."""
        new = (0,) if len(self.members) == 1 and self.targets == 1 else self._decide(observations)
        for target in hand_offs(self.assignment, new):
            self.hand_offs_per_target[target] += 1
        self.assignment = new
        relays = [i for i in range(len(self.members)) if i not in new]
        for target, uav in enumerate(new):
            if uav is not None:
                self.seats[uav].target, self.seats[uav].rank = target, 0
        order = relay_order(self.covered_seen, self.tracked_seen) if self.team.relay_by_coverage else ()
        for r, uav in enumerate(relays):
            self.seats[uav].target, self.seats[uav].rank = relay_target(r, self.targets, order)
        if self.predictors:
            for member, seat in zip(self.members, self.seats, strict=True):
                member.predictor = self.predictors[seat.target]

    def _decide(self, observations: Sequence[TargetObservation]) -> Assignment:
        """The new assignment: the incumbents' while their probes stay in their targets' zones, else the optimum.

        Each incumbent probes its own target first; only when one of those plans leaves its zones
        (or at the first replan) does every member probe every target for the optimal assignment
        with the switching penalty. A probe of the UAV a target is then assigned to is kept as
        that UAV's plan, if it stays clear of the plans made before it this slot (:meth:`step`).
        """
        current = self.assignment
        incumbents = [(u, j) for j, u in enumerate(current or ()) if u is not None]
        probes = self._probes(incumbents, observations)
        if current is None or any(leaves_zones(probes[pair]) for pair in incumbents):
            probes |= self._probes([(u, j) for u in range(len(self.members)) for j in range(self.targets)
                                    if (u, j) not in probes], observations)
            cost = np.array([[plan_cost(probes[u, j]) for j in range(self.targets)] for u in range(len(self.members))])
            new = assign(cost, current, self.team.switch_penalty_m)
        else:
            new = current
        for target, uav in enumerate(new):
            if uav is not None:
                self._probed[uav].ready = probes.get((uav, target))
        return new

    def _probes(self, pairs: Sequence[tuple[int, int]], observations: Sequence[TargetObservation]
                ) -> dict[tuple[int, int], Plan]:
        """The probe of each (uav, target) pair: every prediction first, then the plans."""
        inputs = {(u, j): self.members[u].probe_inputs(observations[j], self._predictor(j)) for u, j in pairs}
        return {(u, j): self.members[u].probe_plan(*inputs[u, j]) for u, j in pairs}

    def order(self) -> list[int]:
        """Members in planning priority: the assigned ones by target, then the relays in UAV order."""
        assigned = [u for u in (self.assignment or ()) if u is not None]
        return assigned + [i for i in range(len(self.members)) if i not in assigned]

    def step(self, observations: Observations) -> SlotDecision:
        """Decide and fly one slot for every member (one observation per target); returns UAV 0's decision."""
        t0 = time.perf_counter()
        seen = [observations] if isinstance(observations, TargetObservation) else list(observations)
        if len(seen) != self.targets:
            raise ValueError(f"TeamTracker.step: {len(seen)} observations for {self.targets} targets")
        if self.decisions[0]:
            self._count_coverage(seen)
        reasons = [m.replan_due(seen[seat.target]) for m, seat in zip(self.members, self.seats, strict=True)]
        if self.assignment is None or any(reasons[u] for u in self.assignment if u is not None):
            roles = [(seat.target, seat.rank) for seat in self.seats]
            self._assign(seen)
            for i, (member, seat) in enumerate(zip(self.members, self.seats, strict=True)):
                if not reasons[i] and (roles[i] != (seat.target, seat.rank) or self._probed[i].ready is not None):
                    member.force_replan(TEAM_REPLAN)  # a new role, or a fresh plan already made
                    reasons[i] = TEAM_REPLAN
        now = seen[0].slot
        earlier: list[int] = []  # members stepped before this one this slot (higher priority)
        for i in self.order():
            self._seat(i, earlier, now, reasons[i])
            self.decisions[i].append(self.members[i].step(seen[self.seats[i].target]))
            self._probed[i].ready = None
            self.roles[i].append(SlotRole(self.seats[i].target, self.seats[i].rank))
            earlier.append(i)
        self.step_ms.append((time.perf_counter() - t0) * 1e3)
        return self.decisions[0][-1]

    def _count_coverage(self, seen: Sequence[TargetObservation]) -> None:
        """Count the slot just flown for each target: covered if some member is now in its pose's nominal zone.

        As the team metrics count it (:func:`covert_sumo.team.metrics.presence`), from the measured
        poses: what the relays are dealt by (:func:`~covert_sumo.team.relay.relay_order`).
        """
        shape = self.members[0].shape
        for j, observation in enumerate(seen):
            zone = feasible_zone((observation.x, observation.y), observation.heading, shape)
            covered = any(bool(zone.contains(m.state.x, m.state.y)) for m in self.members)
            if covered or self.tracked_seen[j]:
                self.tracked_seen[j] += 1
                self.covered_seen[j] += covered

    def _seat(self, i: int, earlier: Sequence[int], now: int, reason: str) -> None:
        """Member ``i``'s seat before it steps: the discs it keeps, a replan it must make, the probe it may fly."""
        seat, member = self.seats[i], self.members[i]
        later = [j for j in range(len(self.members)) if j != i and j not in earlier and self.decisions[j]]
        seat.others = [] if self.team.layered else \
            self._points(i, earlier, now) + [_first_only(self._in_force(j, now, i)) for j in later]
        if not reason and self.decisions[i] and not self.team.layered and not clear_of(
                self._in_force(i, now, i), self._points(i, earlier, now), seat.radius_m):
            member.force_replan(TEAM_REPLAN)  # its plan in force comes too close to a new one (no layers)
        ready = self._probed[i].ready
        if ready is not None and seat.others and not (ready.diagnostics.feasible and clear_of(
                _own_points(ready, member.planner.zones_per_replan), seat.others, seat.radius_m)):
            self._probed[i].ready = None  # with discs to keep: only an in-zone probe clear of them is the plan
        if seat.rank and self.team.relay_fill_gaps:
            self._watch_gap(i, reason)

    def _watch_gap(self, i: int, reason: str) -> None:
        """Relay ``i``: whether its target's assigned UAV, stepped already this slot, misses the coming zone.

        A relay replans (``team``) every slot of a gap and when it closes (the gap rule holds one slot's zone).
        """
        seat = self.seats[i]
        uav = self.assignment[seat.target] if self.assignment else None
        gap = uav is not None and self.decisions[uav][-1].phase != TRACK
        if (gap or seat.gap) and not reason:
            self.members[i].force_replan(TEAM_REPLAN)
        seat.gap = gap

    def _points(self, i: int, members: Sequence[int], now: int) -> list[tuple[FloatArray, FloatArray]]:
        """The planned points of ``members``' plans in force, in the air-mass frame member ``i`` plans in."""
        return [self._in_force(j, now, i) for j in members]

    def _in_force(self, j: int, now: int, i: int) -> tuple[FloatArray, FloatArray]:
        """Member ``j``'s plan in force at ``now``: its points at slots now+1.. in member ``i``'s planning frame."""
        stages = self.members[i].planner.zones_per_replan
        flight = self.members[i].flight  # i plans in the air mass of its wind estimate (the steady wind without one)
        wind = flight.planning_wind_mps if flight is not None else self.wind_mps
        last = self.decisions[j][-1]
        return planned_points(last.plan, last.prediction_slot, now, stages, wind, self.slot_s)


def member_limits(limits: UavLimits | Sequence[UavLimits], members: int) -> list[UavLimits]:
    """Per member, its limits: ``limits`` itself for every one, or one each (ValueError if the counts differ)."""
    if isinstance(limits, UavLimits):
        return [limits] * members
    if len(limits) != members:
        raise ValueError(f"{len(limits)} UAV limits for {members} team members")
    return list(limits)


def _first_only(points: tuple[FloatArray, FloatArray]) -> tuple[FloatArray, FloatArray]:
    """Planned points with only the first (the end of the coming slot) kept: NaN after it."""
    x, y = np.full_like(points[0], np.nan), np.full_like(points[1], np.nan)
    x[:1], y[:1] = points[0][:1], points[1][:1]
    return x, y


def _own_points(plan: Plan, stages: int) -> tuple[FloatArray, FloatArray]:
    """A plan just made (in its own air-mass frame): its points at the ends of slots 1..stages (NaN past its end)."""
    return planned_points(plan, 0, 0, stages, (0.0, 0.0), 1.0)


@dataclass(frozen=True)
class TeamFlight:
    """A flown team: the targets' tracks and per UAV its :class:`~covert_sumo.mission.MissionResult` and roles.

    Each UAV's result (its metrics, summary and ``steps.csv``) is against target 0; the per-target
    metrics are :mod:`covert_sumo.team.metrics`'.
    """

    target_poses: list[FloatArray]  # per target (K+1, 3)
    results: list[MissionResult]  # per UAV: tracks, decisions, metrics, summary (against target 0)
    roles: list[list[SlotRole]]  # per UAV, per slot
    hand_offs: list[int]  # per target
    step_ms: list[float]  # per slot: wall time of the team's decisions (probes, assignment, plans) [ms]
    split_slots: tuple[int | None, ...] = ()  # per target: the slot its route parts from the others' (SUMO splits)
    predictor_resets: tuple[int | None, ...] = ()  # per target: its road-network predictor's fresh enumerations

    @property
    def target_pose(self) -> FloatArray:
        """Target 0's track (K+1, 3)."""
        return self.target_poses[0]


def finish_team(target_poses: FloatArray | Sequence[FloatArray], tracker: TeamTracker, disguise: Disguise,
                shape: ZoneShape, wind_mps: tuple[float, float] = (0.0, 0.0),
                split_slots: Sequence[int | None] = (), predictor_resets: Sequence[int | None] = ()) -> TeamFlight:
    """Every member's :func:`~covert_sumo.mission.finish_mission` (against target 0, with its own limits).

    Over the K slots of K+1 poses; ``split_slots``: per target, the first slot after its route
    parted from the others' (None: never); ``predictor_resets``: per target, its predictor's fresh
    enumerations (None: not a road-network predictor).
    """
    poses = [target_poses] if isinstance(target_poses, np.ndarray) else list(target_poses)
    for name, per_target in (("split_slots", split_slots), ("predictor_resets", predictor_resets)):
        if per_target and len(per_target) != len(poses):
            raise ValueError(f"finish_team: {len(per_target)} {name} for {len(poses)} targets")
    k_slots = len(poses[0]) - 1
    results = [finish_mission(poses[0], start, decisions[:k_slots], limits, disguise, shape,
                              member.recovery_replans, wind_mps=wind_mps)
               for start, decisions, member, limits in zip(tracker.starts, tracker.decisions, tracker.members,
                                                            tracker.member_limits, strict=True)]
    return TeamFlight(poses, results, [r[:k_slots] for r in tracker.roles], list(tracker.hand_offs_per_target),
                      tracker.step_ms[:k_slots], tuple(split_slots), tuple(predictor_resets))


def fly_team_track(tracks: FloatArray | Sequence[FloatArray], members: Sequence[CovertTracker], team: Team,
                   limits: UavLimits | Sequence[UavLimits], disguise: Disguise, shape: ZoneShape,
                   wind_mps: tuple[float, float] = (0.0, 0.0), predictors: Sequence[Predictor] = ()) -> TeamFlight:
    """Fly a team against known target tracks (K+1 poses each), as :func:`~covert_sumo.mission.fly_track` flies one UAV.

    ``members``: the trackers, each with its planner, predictor and start; ``limits``: one for all or
    one per member; ``predictors``: one per track (several targets; one track: the members' own).
    """
    poses = [tracks] if isinstance(tracks, np.ndarray) else list(tracks)
    tracker = TeamTracker(members, team, limits, wind_mps, predictors)
    speeds = [np.concatenate([np.hypot(*np.diff(t[:, :2], axis=0).T) / tracker.slot_s, [0.0]]) for t in poses]
    n = min(len(t) for t in poses)
    for k in range(n - 1):
        tracker.step([TargetObservation(k, t[k, 0], t[k, 1], t[k, 2], speed=float(v[k]))
                      for t, v in zip(poses, speeds, strict=True)])
    return finish_team([t[:n] for t in poses], tracker, disguise, shape, wind_mps)


def member_flight(mission: Mission, i: int) -> Flight | None:
    """UAV ``i``'s :class:`~covert_sumo.control.Flight` (None: exact flight in calm air).

    Its own limits and seed (``mission.seed + i``), the team's control
    (:meth:`~covert_sumo.team.params.Team.member_control`: with ``team.zone_margin_m`` for K >= 2).
    """
    control = mission.team.member_control(mission.control)
    return make_flight(mission.uav_limits(i), planning_w_max(mission, i), control, mission.wind, mission.seed + i)


def fly_team_synthetic(mission: Mission, road: Polyline, start: UavState = PAPER_START) -> TeamFlight:
    """Fly ``mission``'s team on a synthetic ``road`` (as :func:`~covert_sumo.mission.fly_synthetic` flies one UAV).

    UAV 0 starts at ``start``, UAV i at :func:`team_starts`; each has its own limits
    (:meth:`~covert_sumo.model.Mission.uav_limits`), planner and flight (seeds ``mission.seed + i``),
    all share the mission's predictor.
    """
    slots = mission.road.slots if mission.road is not None else 90
    track = constant_speed_track(road, slots)
    entry = PREDICTORS.get(mission.prediction.name)
    predictor = entry.factory(mission.prediction.options, PredictionContext(mission.uav, mission.zone, track))
    members = []
    for i, s in enumerate(team_starts(start, mission.team.start_offsets_m())):
        limits = mission.uav_limits(i)
        planner = make_planner(mission.planner.name, limits, mission.disguise, mission.planner.options,
                               mission.seed + i)
        members.append(CovertTracker(planner, predictor, mission.zone, s, mission.replanning.mode,
                                     flight=member_flight(mission, i)))
    return fly_team_track(track, members, mission.team, mission.team_limits(), mission.disguise, mission.zone,
                          mission.wind.velocity_mps)
