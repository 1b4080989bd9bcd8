"""The online predict-plan-fly loop (paper Fig. 1, Remark III.1), independent of the simulator.

:class:`CovertTracker` is called once per slot with the measured target state. It replans when
there is no plan left, when the measured target has left the region predicted for this slot
("left-prediction"), when the last slot was not a tracking slot (approach/recovery: replan at
once), every slot in receding-horizon mode, or when a branching predictor's kept branches change
("branch-change": one pruned, a new one in reach, a blinker reordering them;
:class:`~covert_sumo.prediction.BranchingPredictor`); otherwise it flies the next slot of the
plan in force. A prediction over several routes (or timings) gives each slot a
:class:`~covert_sumo.zones.BranchZone` (the zones of every kept branch, the rule in
:mod:`covert_sumo.zones`), so every planner plans under the branches through the same seam; when
the planner finds no feasible plan in the intersections, the tracker plans once more with the most
probable branch's zones alone and flies that plan if it is feasible. The target has left its
predicted region when it is outside every branch's disc. Subclasses add triggers of their own through
:meth:`CovertTracker.extra_replan_reason` (the co-simulation's ``deviation`` and
``signal-change``, :mod:`covert_sumo.sim.tracking`). :func:`fly_track` runs the loop against a
known target track (synthetic roads, perfect or imperfect prediction); the SUMO co-simulation
in ``covert_sumo.sim`` drives the same tracker.

In the real air (``flight``, a :class:`~covert_sumo.control.Flight`; None is the paper's exact flight
in calm air): the tracker observes the target through the camera's noise, plans each replan in the
air-mass frame of that replan (the predicted target poses of slot k shifted by -w k delta,
:mod:`covert_sumo.wind`), keeps the plan over the ground (waypoints + w k delta) for the replan rules,
the warm start and the GUI, and flies every slot through :meth:`~covert_sumo.control.Flight.fly`
(exactly, or with the tracking controller); the next slot, and the next plan, start from the UAV's
true state.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from .config import Disguise, PlannerConfig, UavLimits
from .control import Flight, FlownSlot, SlotManoeuvre, make_flight
from .errors import ConfigError
from .metrics import SlotMetrics, slot_metrics, summarise
from .model import REPLAN_MODES, Mission
from .planners import make_planner
from .planners.plan import APPROACH, RECOVERY, TRACK, Plan, Planner, UavState, WarmStart
from .prediction import (
    PREDICTORS,
    BranchingPredictor,
    OraclePredictor,
    Prediction,
    PredictionContext,
    Predictor,
    TargetObservation,
    true_branch_weight,
)
from .roads import Polyline, constant_speed_track
from .wind import to_air_frame, to_ground_frame
from .zones import BranchZone, FlightZone, ZoneShape, branch_zone, feasible_zone

FloatArray = npt.NDArray[np.float64]
BRANCH_CHANGE = "branch-change"  # replan reason: a branching predictor's kept branches changed
WIND_CHANGE = "wind-change"  # replan reason: the wind estimate has left the plan's wind (control.Flight.wind_changed)
PAPER_START = UavState(60.0, 0.0, math.pi)  # p[0] = (60, 0) m, theta[0] = pi (paper §IV)


@dataclass(frozen=True)
class SlotDecision:
    """What the tracker flies in one slot and why."""

    uav_next: UavState
    speed: float  # nu [m/s]
    turn_sign: float  # +1 left, -1 right, 0 straight
    arc_angle: float  # tau [rad]
    phase: str  # track / approach / recovery
    replan_reason: str  # "" when no replan happened
    planner_ms: float
    prediction_error_m: float  # measured target vs the nearest branch's pose predicted for it (NaN after a replan)
    plan: Plan  # plan in force
    prediction: Prediction  # the prediction the plan in force rests on
    prediction_slot: int  # the slot that prediction was made at
    flown: FlownSlot | None = None  # how the slot was flown in the air (None: exactly, in calm air)


class ZonePolicy(Protocol):
    """What a team changes in the zones a member plans in (:mod:`covert_sumo.team`; None: the target's own zones)."""

    def zones(self, tracker: CovertTracker, observation: TargetObservation,
              prediction: Prediction) -> list[FlightZone]:
        """The zones to plan in at a replan (the target's are ``tracker.zones_for(observation, prediction)``)."""
        ...

    def constrain(self, zones: list[FlightZone]) -> list[FlightZone]:
        """The zones with the team's constraints (separation) added; called on every zone list planned in."""
        ...


@dataclass
class CovertTracker:
    """Per-slot decision logic around a planner and a predictor."""

    planner: Planner
    predictor: Predictor
    shape: ZoneShape
    state: UavState
    replan_mode: str = "horizon"
    _plan: Plan | None = None
    _step: int = 0
    _prediction: Prediction | None = None
    recovery_replans: int = 0  # replans that found no feasible plan from inside the zone
    _branches: tuple[str, ...] = ()  # a branching predictor's branch set the plan in force rests on
    _tracked: bool = False  # some slot has ended in its zone: later approach slots are recoveries
    _prediction_slot: int = 0
    _radius_m: float = math.nan  # the uncertainty radius e of the branch nearest the target this slot [m]
    flight: Flight | None = None  # wind, controller, camera noise (None: exact flight in calm air)
    _air_plan: Plan | None = None  # the plan in force in its air-mass frame (the plan itself without wind)
    _plan_wind: tuple[float, float] = (0.0, 0.0)  # the wind [m/s] the plan in force is made in (its air-mass frame)
    zone_policy: ZonePolicy | None = None  # a team's change of the zones planned in (None: the target's zones)
    _pending: tuple[TargetObservation, TargetObservation, str, float] | None = None  # replan_due's (given, seen, ...)
    _forced: str = ""  # replan reason forced on the next step (force_replan)
    _begun: tuple[TargetObservation, str, float] | None = None  # begin_step's (observation given, reason, error)
    _views: dict[int, tuple[TargetObservation, TargetObservation]] = field(default_factory=dict)  # this slot's

    def __post_init__(self) -> None:
        if self.replan_mode not in REPLAN_MODES:
            raise ConfigError(f"replan_mode = {self.replan_mode!r}: accepted are {', '.join(REPLAN_MODES)}")

    def zones_for(self, observation: TargetObservation, prediction: Prediction) -> list[FlightZone]:
        """zones[0] around the measured target, zones[k] around predicted slot k (a BranchZone over several branches).

        The predicted zones are shrunk by the flight's ``zone_margin_m`` (added to the radius e).
        """
        now: FlightZone = feasible_zone((observation.x, observation.y), observation.heading, self.shape)
        routes = prediction.branches or (prediction,)
        margin = self.flight.zone_margin_m if self.flight is not None else 0.0  # [m], added to e
        per_route = [[feasible_zone(pose[:2], pose[2], self.shape, float(e) + margin if margin else float(e),
                                    float(sigma))
                      for pose, e, sigma in zip(r.poses, r.uncertainty_m, r.heading_uncertainty_rad, strict=False)]
                     for r in routes]
        if len(per_route) == 1:
            return [now, *per_route[0]]
        weights = [b.weight for b in prediction.branches]
        return [now, *(branch_zone(slot, weights) for slot in zip(*per_route, strict=True))]

    def _plan_under_branches(self, zones: list[FlightZone]) -> Plan:
        """The planner's plan; under several branches, with the most probable zones alone if it found none.

        When no plan stays in the intersections, the plan for the most probable zones is flown
        (feasible or the best effort towards them: the intersection may be out of reach).
        """
        warm = self._unflown_waypoints()
        policy = self.zone_policy
        plan = self.planner.plan(self.state, policy.constrain(zones) if policy else zones, warm_start=warm)
        if plan.diagnostics.feasible or not any(isinstance(z, BranchZone) and z.required > 1 for z in zones):
            return plan
        relaxed: list[FlightZone] = [z.relaxed() if isinstance(z, BranchZone) else z for z in zones]
        retry = self.planner.plan(self.state, policy.constrain(relaxed) if policy else relaxed, warm_start=warm)
        total_ms = plan.diagnostics.time_ms + retry.diagnostics.time_ms
        return dataclasses.replace(retry, diagnostics=dataclasses.replace(retry.diagnostics, time_ms=total_ms))

    @property
    def prediction(self) -> Prediction | None:
        """The prediction the plan in force rests on (None before the first plan)."""
        return self._prediction

    @property
    def predicted_index(self) -> int:
        """Index into ``prediction.poses`` of the slot being observed now (-1 right after a replan)."""
        return self._step - 1

    @property
    def predicted_radius_m(self) -> float:
        """Uncertainty radius e [m] of the branch nearest the target at this slot (NaN without one)."""
        return self._radius_m

    def extra_replan_reason(self, observation: TargetObservation, prediction_error_m: float) -> str:
        """A replan trigger of a subclass: its reason, or "" for none (the core never has one).

        Called once per slot while a plan is in force and none of the core rules asks for a
        replan; ``prediction_error_m`` is the measured target's distance from the pose predicted
        for this slot (NaN when there is none).
        """
        return ""

    def _replan_reason(self, observation: TargetObservation) -> tuple[str, float]:
        if self._plan is None:
            return "initial", math.nan
        assert self._prediction is not None
        k = self._step - 1  # predicted index of the current slot
        err = self._radius_m = math.nan
        if 0 <= k < len(self._prediction.poses):
            err, self._radius_m = self._prediction.nearest(k, observation.x, observation.y)
            if err > self._radius_m + 1e-6:
                return "left-prediction", err
        if self._step >= self._plan.n_slots:
            return "horizon-end", err
        if self._plan.phase[self._step - 1] != TRACK:
            return "off-zone", err
        if self.replan_mode == "receding":
            return "receding", err
        if isinstance(self.predictor, BranchingPredictor) and \
                self.predictor.branch_set(observation, self.planner.zones_per_replan) != self._branches:
            return BRANCH_CHANGE, err
        if self.flight is not None and self.flight.wind_changed(self._plan_wind):
            return WIND_CHANGE, err
        return self.extra_replan_reason(observation, err), err

    def _unflown_waypoints(self) -> WarmStart | None:
        """Waypoints of the plan in force not flown yet, then its look-ahead tail (in the next plan's air frame)."""
        if self._plan is None:
            return None
        plan, k = self._plan, self._step
        x = np.concatenate([plan.x[k + 1:], plan.lookahead_x])
        y = np.concatenate([plan.y[k + 1:], plan.lookahead_y])
        if self.flight is None or self._plan_wind == (0.0, 0.0):
            return x, y
        return to_air_frame(x, y, np.arange(1, len(x) + 1) * self.flight.slot_s, self._plan_wind)

    def _in_air_frame(self, prediction: Prediction) -> Prediction:
        """The prediction with slot k's poses shifted by -w k delta (the replan's air-mass frame); as is in calm air."""
        if self.flight is None or self._plan_wind == (0.0, 0.0):
            return prediction
        wind, slot_s = self._plan_wind, self.flight.slot_s

        def shifted(poses: FloatArray) -> FloatArray:
            x, y = to_air_frame(poses[:, 0], poses[:, 1], np.arange(1, len(poses) + 1) * slot_s, wind)
            return np.column_stack([x, y, poses[:, 2]])

        branches = tuple(dataclasses.replace(b, poses=shifted(b.poses)) for b in prediction.branches)
        return dataclasses.replace(prediction, poses=shifted(prediction.poses), branches=branches)

    def _over_ground(self, plan: Plan) -> Plan:
        """An air-frame plan over the ground: waypoint k + w k delta (look-ahead too); itself in calm air.

        The tangent points move by w (k delta + t_arc), t_arc = tau / Wplan the time on the arc.
        """
        if self.flight is None or self._plan_wind == (0.0, 0.0):
            return plan
        wind, slot_s = self._plan_wind, self.flight.slot_s
        t = np.arange(len(plan.x)) * slot_s
        x, y = to_ground_frame(plan.x, plan.y, t, wind)
        tx, ty = to_ground_frame(plan.tangent_x, plan.tangent_y, t[:-1] + plan.arc_angle / self.flight.plan_w_max, wind)
        t_tail = (len(plan.x) + np.arange(len(plan.lookahead_x))) * slot_s
        lx, ly = to_ground_frame(plan.lookahead_x, plan.lookahead_y, t_tail, wind)
        return dataclasses.replace(plan, x=x, y=y, tangent_x=tx, tangent_y=ty, lookahead_x=lx, lookahead_y=ly)

    def replan_due(self, observation: TargetObservation) -> str:
        """The reason this tracker replans at ``observation`` ("" for none); :meth:`step` on it then uses the same.

        The camera's noise is drawn once per observation (:meth:`view`), and the next :meth:`step`
        on the same observation reuses it (a team decides on its members' reasons before they fly,
        :mod:`covert_sumo.team`).
        """
        seen = self.view(observation)
        reason, err = self._replan_reason(seen)
        self._pending = (observation, seen, reason, err)
        return reason

    def view(self, observation: TargetObservation) -> TargetObservation:
        """``observation`` as this UAV's camera sees it: its noise drawn once per observation (a slot's cache)."""
        if self.flight is None or not self.flight.camera_sigma_m:
            return observation
        if any(given.slot != observation.slot for given, _ in self._views.values()):
            self._views.clear()  # a new slot
        if id(observation) not in self._views:  # the cache holds the observation: its id stays its own
            noisy = self.flight.observe(observation.x, observation.y)
            self._views[id(observation)] = (observation, dataclasses.replace(observation, x=noisy[0], y=noisy[1]))
        return self._views[id(observation)][1]

    def probe(self, observation: TargetObservation, predictor: Predictor | None = None) -> Plan:
        """The plan this tracker would make now in a target's own zones (no zone policy); changes no state.

        What a team's assignment costs rest on (:mod:`covert_sumo.team.assignment`): the prediction
        of ``predictor`` (default the tracker's own) for ``observation`` (as :meth:`replan_due` saw
        it), the zones of :meth:`zones_for`, the plan in force's unflown waypoints as the warm start.
        """
        return self.probe_plan(*self.probe_inputs(observation, predictor))

    def probe_inputs(self, observation: TargetObservation, predictor: Predictor | None = None
                     ) -> tuple[list[FlightZone], WarmStart | None]:
        """:meth:`probe`'s zones and warm start (the prediction is made here, on the caller's thread)."""
        seen = self.view(observation)  # the camera's view the step on it will see too
        prediction = (predictor or self.predictor).predict(seen, self.planner.zones_per_replan)
        kept = self._plan_wind
        if self.flight is not None:  # in the air mass a replan now plans in, so the probe can become the plan
            self._plan_wind = self.flight.planning_wind_mps
        try:
            return self.zones_for(seen, self._in_air_frame(prediction)), self._unflown_waypoints()
        finally:
            self._plan_wind = kept

    def probe_plan(self, zones: list[FlightZone], warm_start: WarmStart | None) -> Plan:
        """:meth:`probe`'s plan for its inputs: only this tracker's planner runs (one thread per tracker is safe)."""
        return self.planner.plan(self.state, zones, warm_start=warm_start)

    @property
    def plan_wind_mps(self) -> tuple[float, float]:
        """The wind [m/s] of the air-mass frame the tracker plans in now (its last replan's; calm: 0)."""
        return self._plan_wind

    @property
    def uav_states(self) -> list[UavState]:
        """The UAV's state now, as a one-UAV list (a team's has every member's)."""
        return [self.state]

    def force_replan(self, reason: str) -> None:
        """Replan at the next :meth:`step` with ``reason`` if none of the tracker's own rules does."""
        self._forced = reason

    def step(self, observation: TargetObservation) -> SlotDecision:
        """Decide and fly one slot; advances the tracker's UAV state (:meth:`begin_step`, :meth:`plan_in`, ...).

        A subclass extends those three (as ``SumoTracker`` extends :meth:`end_step`).
        """
        zones = self.begin_step(observation)
        return self.end_step(self.plan_in(zones) if zones is not None else None)

    def begin_step(self, observation: TargetObservation) -> list[FlightZone] | None:
        """A slot up to its plan: the zones to plan in if it replans (the prediction is made here), else None.

        :meth:`end_step` then flies the slot, given :meth:`plan_in`'s plan for these zones (None when
        none were returned).
        """
        if self._pending is None or self._pending[0] is not observation:
            self.replan_due(observation)
        assert self._pending is not None
        given, observation, reason, err = self._pending
        self._pending = None
        reason, self._forced = reason or self._forced, ""
        self._begun = (given, reason, err)
        if not reason:
            return None
        self._prediction = self.predictor.predict(observation, self.planner.zones_per_replan)
        if isinstance(self.predictor, BranchingPredictor):
            self._branches = self.predictor.branch_set(observation, self.planner.zones_per_replan)
        self._prediction_slot = observation.slot
        if self.flight is not None:
            self._plan_wind = self.flight.planning_wind_mps
        air_prediction = self._in_air_frame(self._prediction)
        return self.zone_policy.zones(self, observation, air_prediction) if self.zone_policy else \
            self.zones_for(observation, air_prediction)

    def plan_in(self, zones: list[FlightZone]) -> Plan:
        """The plan (air-mass frame) for :meth:`begin_step`'s zones; uses only this tracker's planner and state."""
        return self._plan_under_branches(zones)

    def end_step(self, air_plan: Plan | None) -> SlotDecision:
        """Fly the slot :meth:`begin_step` began, with ``air_plan`` (:meth:`plan_in`'s) when it replans."""
        assert self._begun is not None, "end_step without begin_step"
        _, reason, err = self._begun
        self._begun = None
        if (air_plan is None) == bool(reason):
            raise ValueError("end_step: a plan is given exactly when begin_step returned zones")
        ms = 0.0
        if air_plan is not None:
            self._air_plan = air_plan
            self._plan = self._over_ground(self._air_plan)
            self._step = 0
            ms = self._plan.diagnostics.time_ms
            diag = self._plan.diagnostics
            self.recovery_replans += int(diag.recovery_used and (self._tracked or not diag.approach))
        plan, k = self._plan, self._step
        assert plan is not None
        speed, flown, start = float(plan.speed[k]), None, self.state
        self.state = UavState(float(plan.x[k + 1]), float(plan.y[k + 1]), float(plan.heading[k + 1]))  # as planned
        if self.flight is not None:
            air = self._air_plan
            assert air is not None
            slot = SlotManoeuvre(float(air.x[k]), float(air.y[k]), float(air.heading[k]), speed,
                                 float(air.turn_sign[k]), float(air.arc_angle[k]), self.flight.plan_w_max)
            flown = self.flight.fly(start, slot, k, self._plan_wind)
            if self.flight.flyer is not None:  # the controller's flight: where the UAV really is, its mean airspeed
                self.state, speed = flown.end, flown.airspeed_mps
        self._step += 1
        phase = plan.phase[k]
        if phase == APPROACH and self._tracked:  # once it has tracked, leaving the zone is a recovery
            phase = RECOVERY
        self._tracked |= phase == TRACK
        assert self._prediction is not None
        return SlotDecision(self.state, speed, float(plan.turn_sign[k]), float(plan.arc_angle[k]),
                            phase, reason, ms, err, plan, self._prediction, self._prediction_slot, flown)


@dataclass(frozen=True)
class MissionResult:
    """A flown mission: tracks (K+1 rows), per-slot decisions and metrics (K rows), summary."""

    target_pose: FloatArray  # (K+1, 3)
    uav_pose: FloatArray  # (K+1, 3) x [m], y [m], heading [rad]
    decisions: list[SlotDecision]
    metrics: SlotMetrics
    summary: dict[str, object] = field(default_factory=dict)


def finish_mission(target_pose: FloatArray, start: UavState, decisions: list[SlotDecision], limits: UavLimits,
                   disguise: Disguise, shape: ZoneShape, recovery_replans: int,
                   wind_mps: tuple[float, float] = (0.0, 0.0)) -> MissionResult:
    """Assemble tracks, metrics and summary from the per-slot decisions.

    ``wind_mps``: the steady wind [m/s] (a zone out of reach is one faster than Vmax relative to
    the air). Where the slots were flown in the air (:attr:`SlotDecision.flown`), the summary also
    has their flight statistics (:func:`flight_summary`).
    """
    uav = np.array([[start.x, start.y, start.heading]] +
                   [[d.uav_next.x, d.uav_next.y, d.uav_next.heading] for d in decisions])
    phase = [d.phase for d in decisions]
    m = slot_metrics(uav[:, :2], target_pose, np.array([d.speed for d in decisions]), phase, limits, disguise, shape,
                     wind_mps=wind_mps)
    summary = summarise(m, phase, [d.replan_reason for d in decisions],
                        [d.planner_ms for d in decisions if d.replan_reason], recovery_replans, limits)
    flown = [d.flown for d in decisions if d.flown is not None]
    if flown:
        summary.update(flight_summary(flown))
    return MissionResult(target_pose, uav, decisions, m, summary)


def flight_summary(flown: Sequence[FlownSlot]) -> dict[str, float]:
    """Tracking error at the slots' ends (median, p95, max) [m] and mean airspeed and ground speed [m/s]."""
    err = np.array([f.tracking_error_m for f in flown])
    return {"tracking_error_m_median": float(np.median(err)), "tracking_error_m_p95": float(np.percentile(err, 95)),
            "tracking_error_m_max": float(np.max([f.max_tracking_error_m for f in flown])),
            "mean_airspeed_mps": float(np.mean([f.airspeed_mps for f in flown])),
            "mean_ground_speed_mps": float(np.mean([f.ground_speed_mps for f in flown]))}


def true_branch_weights(decisions: Sequence[SlotDecision], roads: Sequence[str]) -> list[float | None]:
    """Per slot, the weight its prediction gave the branch the target then took (None: no branches with roads).

    ``roads``: the road (edge ID) the target was on at each observation 0..K. The prediction in
    force at slot k was made at slot r; the target's roads over slots r..r+H (H predicted slots)
    decide which branches it took (:func:`~covert_sumo.prediction.true_branch_weight`). For
    evaluation only: it reads the future.
    """
    found: dict[int, float | None] = {}
    weights = []
    for d in decisions:
        r = d.prediction_slot
        if r not in found:
            found[r] = true_branch_weight(d.prediction, roads[r: r + len(d.prediction.poses) + 1])
        weights.append(found[r])
    return weights


def fly_track(
    track: FloatArray,
    planner: Planner,
    limits: UavLimits,
    disguise: Disguise,
    shape: ZoneShape,
    start: UavState,
    predictor: Predictor | None = None,
    replan_mode: str = "horizon",
    flight: Flight | None = None,
) -> MissionResult:
    """Fly the online loop against a known target track (K+1 poses); oracle prediction by default.

    ``flight``: wind, controller and camera noise (None: exact flight in calm air).
    """
    tracker = CovertTracker(planner, predictor or OraclePredictor(track), shape, start, replan_mode, flight=flight)
    speeds = np.concatenate([np.hypot(*np.diff(track[:, :2], axis=0).T) / limits.slot_s, [0.0]])
    decisions = [tracker.step(TargetObservation(k, track[k, 0], track[k, 1], track[k, 2], speed=float(speeds[k])))
                 for k in range(len(track) - 1)]
    return finish_mission(track, start, decisions, limits, disguise, shape, tracker.recovery_replans,
                          wind_mps=flight.wind_mps if flight is not None else (0.0, 0.0))


def planning_w_max(mission: Mission, uav: int = 0) -> float:
    """The turn rate [rad/s] UAV ``uav``'s planner plans its arcs with (its Wmax less a built-in planner's margin)."""
    options, own = mission.planner.options, mission.uav_limits(uav)
    return (options.planning_limits(own) if isinstance(options, PlannerConfig) else own).w_max


def fly_synthetic(mission: Mission, road: Polyline, start: UavState = PAPER_START) -> MissionResult:
    """Fly ``mission`` on a synthetic ``road`` covered in ``mission.road.slots`` slots (the paper's start by default).

    The predictor is the mission's (the true track by default, the paper's perfect prediction);
    a predictor that needs a road map is refused, and so is a team (``team.uavs`` > 1: its flight
    is :func:`covert_sumo.team.tracker.fly_team_synthetic`).
    """
    if mission.team.uavs > 1:
        raise ConfigError(f"team.uavs = {mission.team.uavs}: fly_synthetic flies one UAV; accepted is team.uavs = 1 "
                          "(a team flies with covert_sumo.team.tracker.fly_team_synthetic)")
    slots = mission.road.slots if mission.road is not None else 90
    track = constant_speed_track(road, slots)
    planner = make_planner(mission.planner.name, mission.uav, mission.disguise, mission.planner.options, mission.seed)
    entry = PREDICTORS.get(mission.prediction.name)  # one that needs a road map is refused by Mission.check
    predictor = entry.factory(mission.prediction.options, PredictionContext(mission.uav, mission.zone, track))
    flight = make_flight(mission.uav, planning_w_max(mission), mission.control, mission.wind, mission.seed)
    return fly_track(track, planner, mission.uav, mission.disguise, mission.zone, start, predictor,
                     mission.replanning.mode, flight)
