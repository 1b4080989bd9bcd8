"""Replanning policy of the co-simulation on top of the core tracker.

:class:`SumoTracker` is :class:`~covert_sumo.mission.CovertTracker`, which replans when the
measured target leaves its predicted region (``left-prediction``: off the predicted pose by
more than the uncertainty radius e_k), at the horizon's end, after an off-zone slot, or every
slot in receding mode, with two earlier triggers:

- ``deviation``: the measured target is off the pose predicted for this slot (that of the
  nearest branch, under several) by more than ``deviation_share`` (default 1/4) of e_k. It is
  still inside its predicted region, so the plan in force is still safe for this slot, but the
  prediction it rests on is going stale (the target brakes, starts or turns earlier than
  predicted); replanning at once with the fresh observation leaves more slots to react. 1/4 was
  chosen over 1 (the core rule alone), 1/2 and 1/10 on seeds 1-5 of the six known routes and
  confirmed against 1 on seeds 6-10 (README, "The default mission in SUMO").
- ``signal-change``: the nearest traffic light ahead turns from stop to go or back (red /
  red-yellow, yellow and green classes): the link the route takes where the predictor knows the
  route, else any signal head of the car's lane (``route_known``). The "driver" prediction
  assumes the light's state holds, so a switch makes it stale before the target has even moved:
  a target waiting at a red light starts about one slot after the light turns green.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from covert_sumo.errors import ConfigError
from covert_sumo.mission import CovertTracker, SlotDecision
from covert_sumo.model import DEFAULT_DEVIATION_SHARE
from covert_sumo.planners.plan import Plan
from covert_sumo.prediction import TargetObservation

DEVIATION, SIGNAL_CHANGE = "deviation", "signal-change"


def signal_class(state: str) -> str:
    """``stop`` (red, red-yellow), ``yellow`` or ``go`` (green, off, ...) of a SUMO signal state character."""
    c = state[:1]
    if c in "rRu":
        return "stop"
    if c in "yY":
        return "yellow"
    return "go"


def nearest_signal(observation: TargetObservation, route_known: bool = True) -> str | None:
    """Class of the nearest traffic light ahead, None without one.

    With the route known, that of the link the route takes (``road.signals_ahead``); without it,
    those of the signal heads of the car's lane (``road.lane_signals``), joined.
    """
    road = observation.road
    if road is None:
        return None
    if not route_known:
        return ",".join(signal_class(state) for _, state in road.lane_signals) or None
    return signal_class(road.signals_ahead[0].state) if road.signals_ahead else None


@dataclass
class SumoTracker(CovertTracker):
    """The core tracker plus the ``deviation`` and ``signal-change`` replan triggers (see module docstring)."""

    deviation_share: float = DEFAULT_DEVIATION_SHARE  # >= 1: only the core's left-prediction rule
    signal_trigger: bool = True
    route_known: bool = True  # the signal-change trigger may watch the light of the route's link
    on_slot: Callable[[TargetObservation, SlotDecision], None] | None = None  # told of every slot (a progress line)
    _signal_at_plan: str | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (math.isfinite(self.deviation_share) and self.deviation_share > 0.0):
            raise ConfigError(f"deviation_share = {self.deviation_share!r}: accepted is a finite number > 0")

    def extra_replan_reason(self, observation: TargetObservation, prediction_error_m: float) -> str:
        """Replan reason of the SUMO triggers: ``deviation`` or ``signal-change``, "" for none.

        Parameters
        ----------
        observation : TargetObservation
            The observation of this slot.
        prediction_error_m : float
            Distance [m] between the observed and the predicted target position.

        Returns
        -------
        str
            ``deviation`` if the error exceeds ``deviation_share`` of the predicted uncertainty,
            ``signal-change`` if the nearest light's class changed since the plan (with ``signal_trigger``), else "".
        """
        if prediction_error_m > self.deviation_share * self.predicted_radius_m:  # False with NaN (no prediction)
            return DEVIATION
        if self.signal_trigger and nearest_signal(observation, self.route_known) != self._signal_at_plan:
            return SIGNAL_CHANGE
        return ""

    def end_step(self, air_plan: Plan | None) -> SlotDecision:
        """The core tracker's slot end; on a replan, remember the nearest light's class; tell ``on_slot``.

        ``on_slot`` is told of the observation given to :meth:`~covert_sumo.mission.CovertTracker.begin_step`
        and the decision (:meth:`~covert_sumo.mission.CovertTracker.end_step`).
        """
        assert self._begun is not None, "end_step without begin_step"
        given = self._begun[0]
        decision = super().end_step(air_plan)
        if decision.replan_reason:
            self._signal_at_plan = nearest_signal(given, self.route_known)
        if self.on_slot is not None:
            self.on_slot(given, decision)
        return decision
