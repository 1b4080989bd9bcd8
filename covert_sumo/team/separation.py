"""A minimum horizontal separation between the UAVs of a team, as a hard constraint of their plans (SPEC §11).

The UAVs plan one after another (:mod:`covert_sumo.team.tracker`: the assigned ones first, then
the relays); a UAV plans in its zones wrapped by :class:`SeparatedZone`, which excludes a disc
of radius D around every other UAV's planned waypoint of the same slot, so its candidate points,
its motion-primitive successors and its warm start all keep that distance (the DP reads the zone
only through :class:`~covert_sumo.zones.FlightZone`: ``contains``, ``polar_grid``,
``violation_m``, ``relative``, ``rows``, ``weights``, ``nominal``, ``empty``).

The disc radius is ``D = separation_m + v_max * slot_s`` (:func:`planning_radius_m`; v_max the
team's largest, with UAVs of different limits): if two UAVs are at least D apart at both ends of
a slot, each flying at most Vmax, then at any time t
of the slot their distance is at least D - (t_to_nearer_end) * 2 Vmax >= D - Vmax delta =
separation_m (triangle inequality from the nearer end, which is at most delta / 2 away). So the
planned waypoints being D apart gives the separation over the whole flown slot, not only at the
slot ends. The recovery (soft) search reads :meth:`SeparatedZone.violation_m`, to which a disc
penetration adds :data:`DISC_PENALTY_WEIGHT` times its depth: a best-effort plan leaves its zone
long before it enters a disc. That is a penalty, not a guarantee; and planning in priority order
can leave a later UAV no point outside the discs (an earlier one's plan heads at it, and the
earlier one did not know where the later one would go). So the separation is hard for every plan
the DP finds in its zones, and measured, not proven, otherwise: ``slots_below_separation`` of every
run (0 in the 36 two-UAV SUMO runs of the README and in the random missions of ``tests/team``).
:func:`min_distance_per_slot` measures what was flown, at sub-slot samples of each slot's exact
arc+line manoeuvre (:func:`~covert_sumo.kinematics.sample_manoeuvre`; exact in calm air and in a
steady wind, which moves both UAVs alike; approximate with the tracking controller or gusts).
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..kinematics import sample_manoeuvre
from ..mission import SlotDecision
from ..planners.plan import Plan, UavState
from ..zones import FlightZone, Zone, ZoneShape

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
DISC_PENALTY_WEIGHT = 100.0  # a metre inside a disc costs the recovery search as much as 100 m out of the zone
STRICT_DISC_WEIGHT = 1.0e6  # the retry of a recovery plan that entered a disc: a disc outweighs any zone
SUB_SLOT_SAMPLES = 21  # samples per slot (both ends included) of the flown separation


def planning_radius_m(separation_m: float, v_max: float, slot_s: float) -> float:
    """Radius D [m] of the disc around another UAV's waypoint: separation plus one slot at Vmax (module docstring)."""
    return separation_m + v_max * slot_s


@dataclass(frozen=True)
class SeparatedZone:
    """A :class:`~covert_sumo.zones.FlightZone` less the discs of ``radius_m`` [m] around ``disc_x, disc_y`` [m]."""

    inner: FlightZone
    disc_x: FloatArray
    disc_y: FloatArray
    radius_m: float
    disc_weight: float = DISC_PENALTY_WEIGHT  # violation per metre inside a disc [m/m]

    @property
    def qx(self) -> float:
        """Predicted target x [m] (the inner zone's)."""
        return self.inner.qx

    @property
    def qy(self) -> float:
        """Predicted target y [m]."""
        return self.inner.qy

    @property
    def heading(self) -> float:
        """Predicted target heading [rad]."""
        return self.inner.heading

    @property
    def shape(self) -> ZoneShape:
        """The zone's shape."""
        return self.inner.shape

    @property
    def inner_m(self) -> float:
        """Safe inner radius [m] of the inner zone."""
        return self.inner.inner_m

    @property
    def outer_m(self) -> float:
        """Safe outer radius [m] of the inner zone."""
        return self.inner.outer_m

    @property
    def axis(self) -> float:
        """Sector axis [rad]."""
        return self.inner.axis

    @property
    def empty(self) -> bool:
        """True if the inner zone is empty (the discs may also cover it all: the search then finds no label)."""
        return self.inner.empty

    @property
    def centre(self) -> tuple[float, float]:
        """The inner zone's centre [m] (it may lie in a disc)."""
        return self.inner.centre

    @property
    def weights(self) -> FloatArray:
        """Branch probabilities of the inner zone."""
        return self.inner.weights

    @property
    def rows(self) -> IntArray:
        """Rows of :meth:`relative` per branch."""
        return self.inner.rows

    def half_width(self, rho: npt.ArrayLike) -> FloatArray:
        """The inner zone's safe half-width [rad] at distance rho [m]."""
        return self.inner.half_width(rho)

    def penetration_m(self, x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray:
        """How far [m] points lie inside the nearest disc (0 outside every disc)."""
        px, py = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
        if len(self.disc_x) == 0:
            return np.zeros(np.shape(px))
        dist = np.hypot(px[..., None] - self.disc_x, py[..., None] - self.disc_y)
        out: FloatArray = np.maximum(self.radius_m - dist.min(axis=-1), 0.0)
        return out

    def violation_m(self, x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray:
        """The inner zone's violation [m] plus ``disc_weight`` times the disc penetration.

        A sum, not the larger: far out of its zone (a recovery) a UAV must still pay for a disc.
        """
        out: FloatArray = self.inner.violation_m(x, y) + self.disc_weight * self.penetration_m(x, y)
        return out

    def contains(self, x: npt.ArrayLike, y: npt.ArrayLike, tol_m: float = 1e-9) -> npt.NDArray[np.bool_]:
        """True where points lie in the inner zone and outside every disc."""
        return self.violation_m(x, y) <= tol_m

    def polar_grid(self, n_radial: int, n_angular: int) -> tuple[FloatArray, FloatArray]:
        """The inner zone's candidate points outside the discs."""
        gx, gy = self.inner.polar_grid(n_radial, n_angular)
        keep = self.penetration_m(gx, gy) <= 0.0
        return gx[keep], gy[keep]

    def nominal(self) -> Zone:
        """The inner zone without prediction uncertainty (what an empty zone aims at)."""
        return self.inner.nominal()

    def relative(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Alpha [rad] and d [m] from the inner zone's branch poses."""
        return self.inner.relative(x, y)


def planned_points(plan: Plan, planned_at: int, now: int, stages: int, wind_mps: tuple[float, float],
                   slot_s: float) -> tuple[FloatArray, FloatArray]:
    """Where a plan in force (made at slot ``planned_at``) puts its UAV at the ends of slots now+1..now+stages.

    Waypoints, then the look-ahead tail; NaN where the plan ends first. In the air-mass frame
    of a replan at ``now`` (the ground point of stage k less w k delta [m]), where its zones are.
    """
    x = np.concatenate([plan.x, plan.lookahead_x])
    y = np.concatenate([plan.y, plan.lookahead_y])
    index = now - planned_at + np.arange(1, stages + 1)
    ok = index < len(x)
    px = np.where(ok, x[np.minimum(index, len(x) - 1)], np.nan)
    py = np.where(ok, y[np.minimum(index, len(y) - 1)], np.nan)
    t_s = np.arange(1, stages + 1) * slot_s
    return px - wind_mps[0] * t_s, py - wind_mps[1] * t_s


def clear_of(points: tuple[FloatArray, FloatArray], others: Sequence[tuple[FloatArray, FloatArray]],
             radius_m: float) -> bool:
    """True when every point k of ``points`` is at least ``radius_m`` [m] from every other UAV's point k (NaN: none).

    All as :func:`planned_points` gives them (one frame, stages 1..N): what a plan in zones
    :func:`separated` by ``others`` keeps.
    """
    px, py = points
    for ox, oy in others:
        n = min(len(px), len(ox))
        d = np.hypot(px[:n] - ox[:n], py[:n] - oy[:n])
        if np.any(d[np.isfinite(d)] < radius_m):
            return False
    return True


def disc_penetration_m(plan: Plan, zones: Sequence[FlightZone]) -> float:
    """How far [m] a plan's waypoints lie inside the discs of its zones, summed over the stages (0: clear)."""
    return float(sum(np.sum(z.penetration_m(plan.x[k:k + 1], plan.y[k:k + 1]))
                     for k, z in enumerate(zones) if isinstance(z, SeparatedZone) and 0 < k < len(plan.x)))


def strict(zones: Sequence[FlightZone]) -> list[FlightZone]:
    """``zones`` with every disc weighted :data:`STRICT_DISC_WEIGHT` (a recovery that must not enter one)."""
    return [dataclasses.replace(z, disc_weight=STRICT_DISC_WEIGHT) if isinstance(z, SeparatedZone) else z
            for z in zones]


def separated(zones: Sequence[FlightZone], others: Sequence[tuple[FloatArray, FloatArray]],
              radius_m: float) -> list[FlightZone]:
    """``zones`` with zone k (k >= 1) less the discs around each other UAV's point k (``planned_points``)."""
    if not others:
        return list(zones)
    out: list[FlightZone] = [zones[0]]
    for k, zone in enumerate(zones[1:]):
        xs = np.array([ox[k] for ox, _ in others if k < len(ox)], dtype=float)
        ys = np.array([oy[k] for _, oy in others if k < len(oy)], dtype=float)
        keep = np.isfinite(xs) & np.isfinite(ys)
        out.append(SeparatedZone(zone, xs[keep], ys[keep], radius_m) if keep.any() else zone)
    return out


def flown_samples(start: UavState, decisions: Sequence[SlotDecision], w_max: float, slot_s: float,
                  samples: int = SUB_SLOT_SAMPLES) -> tuple[FloatArray, FloatArray]:
    """Positions [m] (slots, samples) along each flown slot's arc+line manoeuvre (calm air, exact flight).

    ``w_max``: the turn rate the plans' arcs were flown with (the planning Wmax).
    """
    t = np.linspace(0.0, slot_s, samples)
    xs, ys = np.empty((len(decisions), samples)), np.empty((len(decisions), samples))
    state = start
    for k, d in enumerate(decisions):
        xs[k], ys[k], _ = sample_manoeuvre(state.x, state.y, state.heading, d.speed, d.turn_sign, d.arc_angle, t,
                                           w_max=w_max)
        state = d.uav_next
    return xs, ys


def min_distance_per_slot(tracks: Sequence[tuple[FloatArray, FloatArray]],
                          heights_m: Sequence[float] | None = None) -> FloatArray:
    """Per slot, the least distance [m] between any two UAVs over the sub-slot samples (inf for one UAV).

    ``tracks``: per UAV the (slots, samples) positions of :func:`flown_samples`, sampled at the same times;
    ``heights_m``: per UAV its altitude layer [m] (none: one altitude, the horizontal distance).
    """
    n_slots = len(tracks[0][0]) if tracks else 0
    heights = list(heights_m) if heights_m is not None else [0.0] * len(tracks)
    out = np.full(n_slots, np.inf)
    for (a, (ax, ay)), (b, (bx, by)) in itertools.combinations(enumerate(tracks), 2):
        out = np.minimum(out, np.hypot(np.hypot(ax - bx, ay - by), heights[a] - heights[b]).min(axis=1))
    return out


def nearest_other_m(positions: FloatArray) -> FloatArray:
    """Per UAV, the distance [m] to the nearest other UAV (positions (U, 2); inf for one UAV)."""
    d = np.hypot(positions[:, None, 0] - positions[None, :, 0], positions[:, None, 1] - positions[None, :, 1])
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


__all__ = ["DISC_PENALTY_WEIGHT", "STRICT_DISC_WEIGHT", "SeparatedZone", "clear_of", "disc_penetration_m",
           "flown_samples", "min_distance_per_slot", "nearest_other_m", "planned_points", "planning_radius_m",
           "separated", "strict"]
