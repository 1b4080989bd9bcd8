"""What a UAV without a target flies: the relay rule (SPEC §11, issue 14).

At every team replan the UAVs that no target was assigned to are relays, numbered r = 0, 1, ...
in UAV order; relay r serves the target ``order[r mod M]`` (M targets) with rank ``r // M + 1``
(:func:`relay_target`). With ``[team] relay_by_coverage`` (the default) ``order`` is the targets by
the share of their slots some UAV covered so far, the least covered first (:func:`relay_order`: the
team's own count from the measured target poses; a target never covered yet counts 0, ties go to
the lower target index), so a spare UAV helps the target the team is losing; off, it is 0, 1, ...
(relay 0 always serves target 0). Three UAVs, two targets that part, in 10 m layers (the
``team-split-best`` routes and seeds, the packages of ``constraints.txt``): both targets >= 95 %
after the split in 15 of 15 runs over the five routes other than west-oakland-3 against 13 of 15,
63 against 72 slots lost of 4,995; on west-oakland-3, whose target 0 outruns Vmax, 47 lost either
way. That was seeds 1-3: over seeds 1-10, with the 2 m margin, 42 of 49
(``scenarios/team-split-seeds.toml``; 47 of 49 with the prediction's radius growing 0.5 m per slot,
:mod:`covert_sumo.sim.predictor`), over seeds 11-20 42 and 44 of 49 (``team-split-other-seeds.toml``).
(Measured and not kept: dealing the relays first to the targets whose relay would have a branch, a
turn or a road turn to cover, keeping its target otherwise: three
UAVs in 10 m layers on the ``team-split-best`` routes and seeds, with the packages of 15 December, not
recorded: both targets >= 95 % after the split in 13 of 15 runs over the five routes either way, pooled
98.86 % against 98.58 %, and west-oakland-3's lesser target 57.6 % against 66.1 %.) It plans in:

0. **the target's coming zone, while the UAV assigned to it misses it** (with ``[team]
   relay_fill_gaps``): when the assigned UAV's decision, stepped before the relay's this slot, ends
   the coming slot outside the zone it planned in (its phase is not ``track``: a recovery, where the
   zone swings faster than it can follow or it comes back from a hand-off, or its approach; at one
   altitude that zone is the target's less the separation discs), the zone of the target's
   predicted pose at the coming slot, held for every slot, so that a relay near it covers that slot
   (a plan in the moving zones would trade it for the later slots it cannot reach either). Each held
   slot keeps the uncertainty of the target's prediction for that slot (measured and not kept: slot
   1's for every held slot, so that the later held zones do not shrink by the heading spread of poses
   the target is not at; two UAVs in 10 m layers, the five routes, seeds 1-10, with the packages of
   15 December, not recorded: 52 against 50 slots lost of 8,542). It comes before the branch rule,
   for every rank. The relay replans every slot the gap lasts, and when it closes. (Measured and
   not kept, two UAVs in 10 m layers, the five routes, seeds 1-10, with the packages of
   ``constraints.txt``, against 57 slots lost of 8,542 by this rule: a gap foreseen, the relay
   holding the zone of the first later slot the assigned UAV's plan in force misses, 71; the gap
   rule after the turn and road-turn rules, so that a relay waiting past a turn stays there, 73.)
1. **a branch**, when the target's prediction is a mixture over routes
   (:meth:`~covert_sumo.prediction.Prediction.mixture`, a road-network predictor; the start hedge's
   branches are of timing, not of route: a relay does not take them). The relays of a mixture take
   its branches in rank order (:func:`relay_branches`):

   a. first (with ``[team] relay_branch_turns``, the default) the heaviest branch that turns more
      than ``turn_rad`` from the target's heading now, in its predicted poses or within
      ``relay_turn_ahead_m`` along its own road (a target waiting at a light before the junction):
      the relay waits in the zone past that turn, as rule 2 does for one route. Only one relay per
      target waits so: three UAVs on the six routes, seeds 1-10, at one altitude covered 98.85 % over
      the five routes with every sharp branch waited past, against 99.29 % with one (an experiment).
      The UAV assigned to the target plans in the branch-weighted zones, in which the most probable
      branch always counts, so it follows the heaviest branch where the branches part, but no more
      than a lone UAV can it follow a sharp turn, the heaviest branch's included;
   b. then the other branches but the heaviest, heaviest first: the zones of that branch alone
      (where its zones and the heaviest's still overlap, both UAVs are in them).

   Rank r takes entry r of that list; a relay of a rank beyond it follows the rules below (of the
   heaviest branch), but not rule 2 when its turn is the one rank 1 waits past (the heaviest branch's
   predicted turn, or a turn on the road ahead when that road is the heaviest branch's), so that no
   two relays wait past the same turn (only with three relays or more per target). A
   branch's road is looked up by the roads it drives (edge IDs), so two kept branches that part
   only at a later junction (and share a name) each have their own. With the route hidden, two UAVs
   in 10 m layers, the five routes other than west-oakland-3, two UAVs lost 63 slots of 8,542 with
   rule a against 121 with b alone on seeds 1-10, 78 of 8,869 against 130 on seeds 11-20
   (``scenarios/team-branch-turns.toml``; README, "The relays' branch turns");
2. **otherwise, the far side of a coming turn**, when the target's predicted heading (of the
   heaviest branch) differs from its heading now by more than ``turn_rad`` (``[team]
   relay_turn_rad``) at some predicted slot t: up to t the zone of the predicted pose at t (a
   fixed zone on the road after the turn, where the turn swings the target's zone to, faster than
   a UAV can follow it), from t on the predicted zones: the relay waits there and then follows;
   With ``[team] relay_turn_ahead_m`` > 0 and a predictor that knows the road ahead
   (:class:`~covert_sumo.prediction.RoadAheadPredictor`: route-aware, or road-network along its most
   probable branch), a turn that sharp within that driving
   distance on the road counts too, when the prediction does not reach it (a target stopped at a
   red light before a turn): the relay waits in the zone of the first pose past it on the road, held;
3. **otherwise, ahead on a road faster than Vmax** (with ``[team] relay_ahead``), when the target's
   mean predicted speed over the horizon exceeds the UAV's Vmax: the zone of the last predicted
   pose, for every slot (the relay waits there for the target the assigned UAV cannot keep up with);
4. **otherwise, a zone offset along the target's track**: the zones of a virtual target ``offset_m``
   [m] along the target's predicted heading from each predicted pose of the heaviest branch (and from
   the measured pose now), negative behind it (the ``[team] relay_offset_m`` parameter). At 0 the relay flies in
   the target's own zones beside the assigned UAV, kept apart by the separation.

The relay's replan rules are the tracker's own (its prediction is the target's); its zones
carry the team's separation like every UAV's (:mod:`covert_sumo.team.separation`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np

from ..geometry import wrap_angle
from ..mission import CovertTracker
from ..prediction import FloatArray, PredictedBranch, Prediction, TargetObservation
from ..zones import FlightZone


def relay_order(covered: Sequence[int], tracked: Sequence[int]) -> list[int]:
    """The targets in the order relays are dealt to them: the least covered share ``covered / tracked`` first.

    Per target, ``covered`` slots of its ``tracked`` ones (0 tracked: never covered yet, share 0);
    equal shares keep the lower target index first.
    """
    return sorted(range(len(covered)), key=lambda j: (covered[j] / tracked[j] if tracked[j] else 0.0, j))


def relay_target(relay: int, targets: int, order: Sequence[int] = ()) -> tuple[int, int]:
    """(target, rank) of relay ``relay`` (0-based among the UAVs without a target) of ``targets`` targets.

    ``order``: the targets in the order relays are dealt to them (:func:`relay_order`; default 0, 1, ...).
    """
    return (order[relay % targets] if order else relay % targets), relay // targets + 1


def offset_prediction(prediction: Prediction, offset_m: float) -> Prediction:
    """The heaviest branch's poses moved ``offset_m`` [m] along their own headings (one route, no branches)."""
    p = prediction.poses
    poses = np.column_stack([p[:, 0] + offset_m * np.cos(p[:, 2]), p[:, 1] + offset_m * np.sin(p[:, 2]), p[:, 2]])
    return Prediction(poses, prediction.uncertainty_m, prediction.heading_uncertainty_rad)


def turn_slot(observation: TargetObservation, prediction: Prediction, turn_rad: float) -> int | None:
    """The first predicted slot whose heading differs from the heading now by more than ``turn_rad`` (None: none)."""
    turned = np.abs(wrap_angle(prediction.poses[:, 2] - observation.heading)) > turn_rad
    return int(np.argmax(turned)) if turned.any() else None


def after_turn(observation: TargetObservation, prediction: Prediction, turn: int,
               wind_mps: tuple[float, float] = (0.0, 0.0), slot_s: float = 1.0) -> tuple[TargetObservation,
                                                                                           Prediction]:
    """The observation and prediction held at the pose of predicted slot ``turn`` until then, as predicted after.

    A relay planning in these zones waits in the zone the target turns into (on the road after
    the turn, where a sharp turn swings the zone faster than Vmax) and then follows the target.
    ``prediction`` is in the replan's air-mass frame (slot k's pose less w (k+1) delta, ``wind_mps``
    [m/s], ``slot_s`` [s]): the pose held is the ground one, so slot k < ``turn`` gets the held pose
    plus w (turn - k) delta, and the observation (now) plus w (turn + 1) delta.
    """
    poses = prediction.poses.copy()
    wx, wy = wind_mps
    ahead_s = (turn - np.arange(turn)) * slot_s
    poses[:turn] = poses[turn]
    poses[:turn, 0] += wx * ahead_s
    poses[:turn, 1] += wy * ahead_s
    x, y, heading = (float(v) for v in poses[turn])
    now_s = (turn + 1) * slot_s
    return (dataclasses.replace(observation, x=x + wx * now_s, y=y + wy * now_s, heading=heading),
            Prediction(poses, prediction.uncertainty_m, prediction.heading_uncertainty_rad))


def held_at(observation: TargetObservation, prediction: Prediction, pose: FloatArray,
            wind_mps: tuple[float, float] = (0.0, 0.0), slot_s: float = 1.0) -> tuple[TargetObservation, Prediction]:
    """The observation and ``prediction`` held at the ground ``pose`` (x, y, heading) for every slot.

    As :func:`after_turn` holds a predicted pose: a fixed ground point, in the replan's air-mass frame.
    """
    h = len(prediction.poses)
    held = np.tile(np.asarray(pose, dtype=float), (h, 1))
    held[-1, 0] -= wind_mps[0] * h * slot_s  # the ground pose in the air-mass frame of slot h - 1
    held[-1, 1] -= wind_mps[1] * h * slot_s
    return after_turn(observation, Prediction(held, prediction.uncertainty_m, prediction.heading_uncertainty_rad),
                      h - 1, wind_mps, slot_s)


def predicted_speed_mps(observation: TargetObservation, prediction: Prediction, slot_s: float) -> float:
    """The target's mean predicted speed over the horizon [m/s]: path length from now to the last pose / time."""
    xy = np.vstack([[observation.x, observation.y], prediction.poses[:, :2]])
    return float(np.hypot(*np.diff(xy, axis=0).T).sum()) / (len(prediction.poses) * slot_s)


GAP, BRANCH_TURN, BRANCH, TURN, ROAD_TURN, AHEAD, OFFSET = ("gap", "branch-turn", "branch", "turn", "road-turn",
                                                             "ahead", "offset")  # rules 0, 1a, 1b, 2, 2, 3, 4

# poses ahead on the target's most probable road, or what gives them for a branch's roads (None: the most probable)
Road = FloatArray | Callable[[tuple[str, ...] | None], FloatArray | None] | None
Sharp = int | FloatArray | None  # where a branch turns sharply: a predicted slot, a pose on its road, or None


def road_turn(observation: TargetObservation, road: Road, turn_rad: float,
              branch: tuple[str, ...] | None = None) -> FloatArray | None:
    """The first pose of ``road`` (poses ahead on the target's road) turned more than ``turn_rad`` from now (None).

    ``branch``: a branch's :attr:`~covert_sumo.prediction.PredictedBranch.roads`, to look along it (None: the most
    probable). A callable ``road`` is called (with ``branch``) only when the turn rule can use it (``turn_rad``
    < pi); an array is the most probable road's, so it has no pose for a ``branch``.
    """
    if road is None or turn_rad >= math.pi:
        return None
    if callable(road):
        road = road(branch)
    elif branch is not None:
        return None
    if road is None:
        return None
    turned = np.abs(wrap_angle(road[:, 2] - observation.heading)) > turn_rad
    return road[int(np.argmax(turned))] if turned.any() else None


def branch_prediction(branch: PredictedBranch) -> Prediction:
    """One branch of a mixture as a prediction of one route."""
    return Prediction(branch.poses, branch.uncertainty_m, branch.heading_uncertainty_rad)


def same_road(road: Road, branch: PredictedBranch) -> bool:
    """True if the most probable road ahead is ``branch``'s own (a callable ``road`` asked for both)."""
    if not callable(road):
        return False
    mine, top = road(branch.roads), road(None)
    return mine is not None and top is not None and np.array_equal(mine, top)


def relay_branches(observation: TargetObservation, prediction: Prediction, turn_rad: float = math.pi,
                   road: Road = None) -> list[tuple[PredictedBranch, Sharp]]:
    """The route branches the relays of a mixture take, rank 1 first, each with where it turns sharply.

    First the heaviest branch that turns more than ``turn_rad`` from the heading now, in its predicted
    poses (the slot) or within the road looked along (``road`` for the branch's roads; the pose past the
    turn): the UAV assigned to the target plans in the heaviest branch's zones where the branches part,
    and cannot follow a sharp turn (not even the heaviest's). Then the others but the heaviest, with None
    (relays that fly their zones). ``turn_rad`` = pi: no branch is sharp, so the relays take the branches
    but the heaviest in order.
    """
    branches = prediction.route_branches
    sharp: list[tuple[PredictedBranch, Sharp]] = []
    if turn_rad < math.pi:
        for b in branches:
            turn: Sharp = turn_slot(observation, branch_prediction(b), turn_rad)
            if turn is None:
                turn = road_turn(observation, road, turn_rad, b.roads)
            if turn is not None:
                sharp.append((b, turn))
                break
    taken = {id(b) for b, _ in sharp}
    return sharp + [(b, None) for b in branches[1:] if id(b) not in taken]


def relay_rule(observation: TargetObservation, prediction: Prediction, rank: int, turn_rad: float = math.pi,
               ahead_mps: float = math.inf, slot_s: float = 1.0, road: Road = None, gap: bool = False,
               branch_turns: bool = True) -> str:
    """Which rule of the module docstring a relay of ``rank`` follows (:data:`GAP`, :data:`BRANCH`, ...).

    ``road``: poses ahead on the target's road (:class:`~covert_sumo.prediction.RoadAheadPredictor`), a callable
    giving them for a branch's roads (asked only for what a rule needs), or None;
    ``gap``: the assigned UAV's plan misses the target's coming zone (and the team fills gaps);
    ``branch_turns``: rule 1a (``[team] relay_branch_turns``).
    """
    if gap:
        return GAP
    waited: PredictedBranch | None = None  # the heaviest branch, when rank 1 waits past its turn
    if len(prediction.route_branches) > 1:
        entries = relay_branches(observation, prediction, turn_rad if branch_turns else math.pi, road)
        if rank <= len(entries):
            return BRANCH if entries[rank - 1][1] is None else BRANCH_TURN
        top, sharp = entries[0]
        waited = top if sharp is not None and top is prediction.route_branches[0] else None
    # rule 2, unless its turn is the one rank 1 waits past: the heaviest branch's predicted turn, or its road's
    if waited is None and turn_rad < math.pi and turn_slot(observation, prediction, turn_rad) is not None:
        return TURN
    if road_turn(observation, road, turn_rad) is not None and not (waited is not None and same_road(road, waited)):
        return ROAD_TURN
    if predicted_speed_mps(observation, prediction, slot_s) > ahead_mps:
        return AHEAD
    return OFFSET


def relay_zones(tracker: CovertTracker, observation: TargetObservation, prediction: Prediction, rank: int,
                offset_m: float, turn_rad: float = math.pi, ahead_mps: float = math.inf, slot_s: float = 1.0,
                wind_mps: tuple[float, float] = (0.0, 0.0), road: Road = None,
                gap: bool = False, branch_turns: bool = True) -> list[FlightZone]:
    """The zones relay of ``rank`` (>= 1) plans in for its target's ``prediction`` (the rule in the docstring).

    ``offset_m`` [m] and ``turn_rad`` [rad] are the ``[team]`` section's ``relay_offset_m`` and ``relay_turn_rad``;
    ``ahead_mps`` [m/s] the predicted speed above which the relay waits ahead (``relay_ahead``: the UAV's Vmax);
    ``wind_mps`` [m/s] the air mass ``prediction`` is in (:func:`after_turn`); ``road`` the poses ahead on
    the target's road and ``gap`` whether the assigned UAV misses the coming zone (:func:`relay_rule`).
    """
    rule = relay_rule(observation, prediction, rank, turn_rad, ahead_mps, slot_s, road, gap, branch_turns)
    if rule == GAP:
        coming = prediction.poses[0].copy()  # in the air-mass frame of slot 1: the ground pose less w delta
        coming[:2] += np.asarray(wind_mps) * slot_s
        obs, pred = held_at(observation, prediction, coming, wind_mps, slot_s)
    elif rule in (BRANCH_TURN, BRANCH):
        b, sharp = relay_branches(observation, prediction, turn_rad if branch_turns else math.pi, road)[rank - 1]
        obs, pred = observation, branch_prediction(b)
        if isinstance(sharp, int):
            obs, pred = after_turn(observation, pred, sharp, wind_mps, slot_s)
        elif sharp is not None:
            obs, pred = held_at(observation, pred, sharp, wind_mps, slot_s)
    elif rule == TURN:
        turn = turn_slot(observation, prediction, turn_rad)
        assert turn is not None
        obs, pred = after_turn(observation, prediction, turn, wind_mps, slot_s)
    elif rule == ROAD_TURN:
        past = road_turn(observation, road, turn_rad)
        assert past is not None
        obs, pred = held_at(observation, prediction, past, wind_mps, slot_s)
    elif rule == AHEAD:
        obs, pred = after_turn(observation, prediction, len(prediction.poses) - 1, wind_mps, slot_s)
    else:
        obs = dataclasses.replace(observation, x=observation.x + offset_m * math.cos(observation.heading),
                                  y=observation.y + offset_m * math.sin(observation.heading))
        pred = offset_prediction(prediction, offset_m)
    return tracker.zones_for(obs, pred)
