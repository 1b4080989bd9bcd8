"""The "driver" speed model of the route-aware prediction: a car-following driver stepped once per slot.

:func:`simulate_driver` steps it along a :class:`~covert_sumo.sim.lanes.RoutePath`;
:func:`estimate_driver` takes its cruise ratio, top speed and acceleration from the measured speed
history; :func:`red_light_stop_m` is where it will stand for the lights ahead. The model and
what it may know are described in :mod:`covert_sumo.sim.predictor`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import sumolib

from covert_sumo.prediction import RoadObservation
from covert_sumo.sim.lanes import RoutePath

FloatArray = npt.NDArray[np.float64]

STOP_LINE_GAP_M = 1.0  # SUMO cars stop about this far before a red light's stop line
RED_STATES = frozenset("rRu")  # red, red-yellow: the driver stops
YELLOW_STATES = frozenset("yY")  # yellow: the driver stops if it comfortably can
# "driver" model priors (SUMO's default passenger car; a tracker would use typical car values)
DEFAULT_ACCEL_MPS2 = 2.6
DEFAULT_DECEL_MPS2 = 4.5
CRUISING_MIN_MPS = 2.0  # speed history: samples at least this fast ...
CRUISING_STEP_MPS2 = 1.0  # ... whose speed changes by at most this per second are steady ...
CRUISING_RUN = 3  # ... and a sample ending this many steady slots in a row under one limit is cruising
FOLLOWS_LIMITS_RATIO = 0.85  # median cruise speed / limit below this: the driver keeps its own speed
ACCELERATING_STEP_MPS2 = 0.5  # speed history: increments above this [m/s^2] ...
SPEEDING_UP_SHARE = 0.9  # ... below this share of the cruise speed estimate the acceleration


@dataclass(frozen=True)
class DriverEstimate:
    """What the "driver" speed model assumes about the target's driver (see :func:`estimate_driver`)."""

    speed_ratio: float  # cruise speed / lane speed limit [-]
    accel_mps2: float  # acceleration while speeding up [m/s^2]
    decel_mps2: float  # deceleration when braking for a lower limit or a stop line [m/s^2]
    speed_cap_mps: float = math.inf  # the driver's own top speed [m/s]

    def cruise_mps(self, limit_mps: npt.ArrayLike) -> FloatArray:
        """Cruise speed [m/s] on lanes with these speed limits."""
        return np.minimum(self.speed_ratio * np.asarray(limit_mps, dtype=float), self.speed_cap_mps)


def free_speed_mps(gap_m: float, target_mps: float, decel_mps2: float, dt_s: float) -> float:
    """Largest speed for the coming step from which braking reaches ``target_mps`` within ``gap_m``.

    For a driver who sets its speed once per step of ``dt_s`` and then moves ``speed * dt_s``
    (the explicit update SUMO uses by default), braking by ``decel_mps2 * dt_s`` per step: the
    closed form of the step count y with (y^2 + y)/2 * b + y * v = gap (b = decel * dt^2,
    v = target * dt), as in SUMO's ``MSCFModel::freeSpeed``. ``target_mps = 0`` is a stop.
    """
    v = target_mps * dt_s
    if gap_m < v:
        return target_mps
    b = decel_mps2 * dt_s * dt_s
    y = max(0.0, ((math.sqrt((b + 2.0 * v) ** 2 + 8.0 * b * gap_m) - b) * 0.5 - v) / b)
    y_full = math.floor(y)
    exact = (y_full * y_full + y_full) * 0.5 * b + y_full * v + (v if y > y_full else 0.0)
    return max(0.0, gap_m - exact) / (y_full + 1.0) / dt_s + y_full * decel_mps2 * dt_s + target_mps


def simulate_driver(path: RoutePath, s0_m: float, v0_mps: float, horizon: int, dt_s: float,
                    driver: DriverEstimate, stop_m: float | npt.ArrayLike | None = None) -> FloatArray:
    """Driving distance [m] after 1..H steps of a driver on ``path`` from (s0, v0).

    Each step the driver takes the largest speed that (a) exceeds the last one by at most
    ``accel * dt``, (b) is at most its cruise speed on the lane its front is on
    (:meth:`DriverEstimate.cruise_mps` of the lane's limit), (c) still lets it slow to the cruise
    speed of each slower lane ahead by that lane's start and
    (d) to a standstill at ``stop_m`` (a red light's stop position; one per step, NaN for none,
    when the light switches within the horizon), braking at ``decel``
    (:func:`free_speed_mps`); then it moves ``speed * dt``. At the path's end (the route's end,
    where SUMO removes the vehicle at speed) it stands.
    """
    starts = np.array([start for _, _, start in path.pieces])
    limits = driver.cruise_mps(path.piece_speed_mps) if len(path.piece_speed_mps) == len(starts) \
        else np.full(len(starts), driver.speed_cap_mps)
    if stop_m is None or np.ndim(stop_m) == 0:
        stops = np.full(horizon, math.inf if stop_m is None else float(stop_m))  # type: ignore[arg-type]
    else:
        stops = np.where(np.isnan(np.asarray(stop_m, dtype=float)), math.inf, np.asarray(stop_m, dtype=float))
    s, v = float(s0_m), max(float(v0_mps), 0.0)
    out = np.empty(horizon)
    for k in range(horizon):
        stop = float(stops[k])
        i = max(int(np.searchsorted(starts, s, side="right")) - 1, 0)
        cap = min(v + driver.accel_mps2 * dt_s, float(limits[i]))
        reach = cap * cap / (2.0 * driver.decel_mps2) + 2.0 * cap * dt_s  # beyond this nothing binds yet
        for j in range(i + 1, len(starts)):
            gap = starts[j] - s
            if gap > reach:
                break
            if limits[j] < cap:
                cap = min(cap, free_speed_mps(gap, float(limits[j]), driver.decel_mps2, dt_s))
        if stop - s <= reach:
            cap = min(cap, free_speed_mps(max(stop - s, 0.0), 0.0, driver.decel_mps2, dt_s))
        v = max(cap, 0.0)
        s = min(s + v * dt_s, max(stop, s), path.length_m)
        out[k] = s - s0_m
    return out


def estimate_driver(net: sumolib.net.Net, road: RoadObservation, slot_s: float) -> DriverEstimate:
    """The driver's cruise speeds and acceleration from the measured speed history (priors otherwise).

    ``road.speed_history_mps``: the measured speeds [m/s] of the last slots, oldest first, the
    current one last; ``road.lane_history``: the lanes the target was on then (map matching,
    for their speed limits). Cruising samples: the last of three slots in a row on lanes with the
    same limit, each at least 2 m/s and changing by at most 1 m/s per second. A driver whose
    median speed / limit ratio over them is at least 0.85 follows the limits at that ratio; one
    well below the limits drives at its own speed (the median cruising speed) and at most at the
    limit. Without samples: at the limit. The acceleration is the mean
    of the speed increments above 0.5 m/s^2 below 90 % of the cruise speed (prior
    ``road.max_accel_mps2``, else 2.6 m/s^2); the deceleration is ``road.max_decel_mps2`` (else
    4.5 m/s^2), the vehicle class's comfortable braking.
    """
    accel_prior = float(road.max_accel_mps2 or DEFAULT_ACCEL_MPS2)
    decel = float(road.max_decel_mps2 or DEFAULT_DECEL_MPS2)
    dt = float(slot_s)
    speeds = np.array([float(v) for v in road.speed_history_mps])
    limits = []
    for lane_id in road.lane_history[: len(speeds)]:
        try:
            limits.append(net.getLane(str(lane_id)).getSpeed())
        except KeyError:
            limits.append(math.nan)
    limit = np.array(limits, dtype=float)
    speeds = speeds[: len(limit)]
    step = np.concatenate([[0.0], np.diff(speeds) / dt]) if len(speeds) else speeds
    steady = (speeds >= CRUISING_MIN_MPS) & (np.abs(step) <= CRUISING_STEP_MPS2) & (limit > 0.0)
    cruising = steady.copy()  # steady for CRUISING_RUN slots in a row under the same limit
    for lag in range(1, CRUISING_RUN):
        cruising[lag:] &= steady[:-lag] & (limit[:-lag] == limit[lag:])
        cruising[:lag] = False
    ratio, cap = 1.0, math.inf
    if cruising.any():
        ratio = float(np.median(speeds[cruising] / limit[cruising]))
        if ratio < FOLLOWS_LIMITS_RATIO:
            ratio, cap = 1.0, float(np.median(speeds[cruising]))
    cruise = np.minimum(ratio * limit, cap)
    speeding_up = (step > ACCELERATING_STEP_MPS2) & (speeds < SPEEDING_UP_SHARE * cruise)
    speeding_up[:1] = False
    accel = float(np.mean(step[speeding_up])) if speeding_up.any() else accel_prior
    return DriverEstimate(ratio, accel, decel, cap)


def red_light_stop_m(signals: Sequence[tuple[float, str]], speed_mps: float, decel_mps2: float) -> float | None:
    """Distance ahead [m] where the driver will stand, from the traffic lights ahead, or None.

    ``signals``: (distance to the stop line [m], state) of the traffic lights ahead on
    the route, nearest first (SUMO ``vehicle.getNextTLS``). The first red (or red-yellow) light, or
    yellow light the driver can still stop at braking at ``decel``, is a stop 1 m before its line;
    the states are assumed to hold over the horizon (a change triggers a replan, see cosim).
    """
    for distance, state in signals:
        d, c = float(distance), str(state)[:1]
        if c in RED_STATES or (c in YELLOW_STATES and d >= speed_mps * speed_mps / (2.0 * decel_mps2)):
            return max(d - STOP_LINE_GAP_M, 0.0)
    return None
