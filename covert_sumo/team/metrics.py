"""A team's metrics (issue 14, SPEC §11): per target coverage, gaps, hand-offs, exposure; per UAV kappa and energy.

For target j with true poses q_j[k] and UAV u's flown positions p_u[k] (k = 0..K), slot k
(from t_k to t_k+1) is *covered* when some UAV ends it in the nominal zone Phi(q_j[k+1]) (the
single-UAV ``in_zone`` of :mod:`covert_sumo.metrics`). A target's *tracked* slots run from its
first covered slot on (the approach before is not counted, as for one UAV). Per target:
``coverage`` (share of tracked slots covered), ``longest_gap_slots`` (longest stretch of tracked
slots uncovered), ``hand_offs`` (changes of its assigned UAV after the first assignment),
``exposure_mean`` / ``exposure_max`` (UAVs in its zone per tracked slot: more than one watch
it), and with targets that part (SUMO splits, :mod:`covert_sumo.sim.split`) ``coverage_after_split``:
the share of the slots covered from the one that ends at its first observation past the parting
(target 0: the first parting of any other) to the end, tracked or not (a target never covered after
its split scores 0), and ``predictor_resets`` (its road-network predictor's fresh enumerations; None
with another predictor; the run's own ``predictor_resets`` is target 0's). ``coverage_share`` pools the
targets: covered over tracked slots, summed over targets. Per
UAV: its vehicle ``model``, ``mean_disguise`` (kappa over the slots it was assigned, against the target it was assigned
to in each; NaN if never), ``energy_j`` (its own power model) and ``length_m`` over the mission, ``slots_assigned``,
``in_zone_share`` (its own, against target 0, as a single UAV's) and the least sub-slot distance to
another UAV, ``min_separation_m``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt

from ..metrics import slot_metrics
from ..mission import planning_w_max
from ..model import Mission
from ..planners.plan import UavState
from ..zones import ZoneShape, feasible_zone
from .separation import flown_samples, min_distance_per_slot
from .tracker import TeamFlight

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def presence(uav_xy: FloatArray, target_pose: FloatArray, shape: ZoneShape) -> BoolArray:
    """(U, K): UAV u ends slot k in the nominal zone of the target's pose k+1 (uav_xy (U, K+1, 2), target (K+1, 3))."""
    zones = [feasible_zone(pose[:2], float(pose[2]), shape) for pose in target_pose[1:]]
    return np.array([[bool(z.contains(*xy[k + 1])) for k, z in enumerate(zones)] for xy in uav_xy], dtype=bool)


def longest_run(flags: BoolArray) -> int:
    """Length of the longest stretch of True in ``flags``."""
    best = run = 0
    for f in flags.tolist():
        run = run + 1 if f else 0
        best = max(best, run)
    return best


@dataclass(frozen=True)
class TargetCoverage:
    """One target's coverage (the module docstring)."""

    target: int
    tracked_slots: int
    covered_slots: int
    coverage: float  # share of tracked slots (NaN if never covered)
    longest_gap_slots: int
    hand_offs: int
    exposure_mean: float  # UAVs in its zone per tracked slot
    exposure_max: int
    coverage_after_split: float | None = None  # share of the slots from its split on covered (None: no split)
    predictor_resets: int | None = None  # its road-network predictor's fresh enumerations (None: another predictor)


@dataclass(frozen=True)
class UavTeamMetrics:
    """One UAV's part (the module docstring)."""

    uav: int
    model: str  # its vehicle model (covert_sumo.vehicles)
    slots_assigned: int
    mean_disguise: float  # kappa per slot over its assigned slots (NaN if never assigned)
    energy_j: float  # [J]
    length_m: float  # [m]
    in_zone_share: float
    min_separation_m: float  # [m] least sub-slot distance to another UAV (inf alone)


def target_coverage(target: int, present: BoolArray, hand_offs: int, split_slot: int | None = None) -> TargetCoverage:
    """Coverage of ``target`` from the (U, K) presence of every UAV in its zone (``split_slot``: where it parted)."""
    covered: BoolArray = np.asarray(present.any(axis=0), dtype=bool)
    first = int(np.argmax(covered)) if covered.any() else len(covered)
    tracked = covered[first:]
    exposure = present[:, first:].sum(axis=0)
    after = covered[max(split_slot - 1, 0):] if split_slot is not None else None  # slot s - 1 ends at the parting
    return TargetCoverage(target, len(tracked), int(tracked.sum()),
                          float(tracked.mean()) if len(tracked) else math.nan, longest_run(~tracked), hand_offs,
                          float(exposure.mean()) if len(tracked) else math.nan,
                          int(exposure.max()) if len(tracked) else 0,
                          None if after is None else float(after.mean()) if len(after) else math.nan)


def flown_tracks(flight: TeamFlight, mission: Mission) -> list[tuple[FloatArray, FloatArray]]:
    """Per UAV, the (slots, samples) positions [m] along its flown manoeuvres (calm air; arcs at its planning Wmax)."""
    return [flown_samples(UavState(*r.uav_pose[0]), r.decisions, planning_w_max(mission, u), mission.uav.slot_s)
            for u, r in enumerate(flight.results)]


def separation_per_uav_slot(tracks: Sequence[tuple[FloatArray, FloatArray]],
                            heights_m: Sequence[float] | None = None) -> FloatArray:
    """(U, K): per UAV and slot, the least sub-slot distance [m] to any other UAV (inf alone; ``heights_m``: layers)."""
    out = np.full((len(tracks), len(tracks[0][0]) if tracks else 0), np.inf)
    heights = list(heights_m) if heights_m is not None else [0.0] * len(tracks)
    for u, v in itertools.combinations(range(len(tracks)), 2):
        d = min_distance_per_slot([tracks[u], tracks[v]], [heights[u], heights[v]])
        out[u] = np.minimum(out[u], d)
        out[v] = np.minimum(out[v], d)
    return out


def disguise_per_target(flight: TeamFlight, mission: Mission) -> FloatArray:
    """(U, M, K): kappa per slot of every UAV against every target (:func:`~covert_sumo.metrics.slot_metrics`)."""
    out = []
    for u, result in enumerate(flight.results):
        speed = np.array([d.speed for d in result.decisions])
        phase = [d.phase for d in result.decisions]
        out.append([result.metrics.disguise if j == 0 else
                    slot_metrics(result.uav_pose[:, :2], pose, speed, phase, mission.uav_limits(u), mission.disguise,
                                 mission.zone).disguise for j, pose in enumerate(flight.target_poses)])
    return np.array(out, dtype=float).reshape(len(flight.results), len(flight.target_poses), -1)


def target_presence(flight: TeamFlight, shape: ZoneShape) -> BoolArray:
    """(M, U, K): UAV u ends slot k in target j's nominal zone."""
    uav_xy = np.array([r.uav_pose[:, :2] for r in flight.results])
    return np.array([presence(uav_xy, pose, shape) for pose in flight.target_poses], dtype=bool)


def team_metrics(flight: TeamFlight, mission: Mission) -> tuple[list[TargetCoverage], list[UavTeamMetrics]]:
    """Per target and per UAV metrics of a flown team."""
    present = target_presence(flight, mission.zone)
    splits = flight.split_slots or (None,) * len(flight.target_poses)
    resets = flight.predictor_resets or (None,) * len(flight.target_poses)
    targets = [dataclasses.replace(target_coverage(j, present[j], flight.hand_offs[j], splits[j]),
                                   predictor_resets=resets[j]) for j in range(len(flight.target_poses))]
    heights = mission.team.layer_heights_m(len(flight.results))
    separation = separation_per_uav_slot(flown_tracks(flight, mission),
                                         heights).min(axis=1, initial=math.inf).tolist()
    kappa = disguise_per_target(flight, mission)
    uavs = []
    for u, (result, roles) in enumerate(zip(flight.results, flight.roles, strict=True)):
        mine = [kappa[u, role.target, k] for k, role in enumerate(roles) if role.assigned]
        share = result.summary["in_zone_share"]
        uavs.append(UavTeamMetrics(u, mission.uav_limits(u).model, len(mine),
                                   float(np.mean(mine)) if mine else math.nan,
                                   float(np.sum(result.metrics.energy_j)), float(np.sum(result.metrics.length_m)),
                                   float(share) if isinstance(share, (int, float)) else math.nan, separation[u]))
    return targets, uavs


def coverage_share(targets: Sequence[TargetCoverage]) -> float:
    """Covered over tracked slots, pooled over the targets (NaN if none was ever covered)."""
    tracked = sum(t.tracked_slots for t in targets)
    return sum(t.covered_slots for t in targets) / tracked if tracked else math.nan


# the team summary's numbers that a run's flat metrics also carry
TEAM_NUMBERS = ("coverage_share", "coverage_after_split_min", "exposure_mean", "longest_gap_slots", "hand_offs",
                "team_energy_j", "min_separation_m", "slots_below_separation")


def team_summary(flight: TeamFlight, mission: Mission) -> dict[str, object]:
    """``summary.json``'s team part: ``coverage_share``, the separation flown and the per-target and per-UAV lists.

    ``slots_below_separation``: slots in which two UAVs came closer than ``team.separation_m`` (sub-slot
    samples of the manoeuvres, flown with the planning Wmax); ``exposure_mean``: UAVs in a target's
    zone per tracked slot, pooled over the targets; ``coverage_after_split_min``: the least
    ``coverage_after_split`` of the targets (None without splits).
    """
    targets, uavs = team_metrics(flight, mission)
    heights = mission.team.layer_heights_m(len(flight.results))
    slots_below = int(np.sum(min_distance_per_slot(flown_tracks(flight, mission), heights)
                             < mission.team.separation_m))
    tracked = sum(t.tracked_slots for t in targets)
    after = [t.coverage_after_split for t in targets
             if t.coverage_after_split is not None and not math.isnan(t.coverage_after_split)]
    return {"uavs": len(uavs), "targets_followed": len(targets), "coverage_share": coverage_share(targets),
            "coverage_after_split_min": min(after) if after else None,
            "exposure_mean": sum(t.exposure_mean * t.tracked_slots for t in targets if t.tracked_slots) / tracked
            if tracked else math.nan,
            "min_separation_m": min((u.min_separation_m for u in uavs), default=math.inf),
            "slots_below_separation": slots_below,
            "longest_gap_slots": max((t.longest_gap_slots for t in targets), default=0),
            "hand_offs": sum(t.hand_offs for t in targets),
            "team_energy_j": sum(u.energy_j for u in uavs),
            "targets": [asdict(t) for t in targets], "uav_metrics": [asdict(u) for u in uavs]}
