"""Toy plug-ins for tests/test_extending.py: a planner and a predictor with parameters, as README "Extending" shows.

Importing this module registers both (that is what a plug-in module does; a scenario's spawned
batch workers import it by name); :func:`unregister` takes them out again so that other test
modules, which sample every registered planner, never see them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from covert_sumo.config import PlannerConfig
from covert_sumo.params import Section, param
from covert_sumo.planners import PLANNERS, PlannerContext
from covert_sumo.planners.baselines import FollowMe
from covert_sumo.planners.plan import Plan, UavState, WarmStart
from covert_sumo.prediction import PREDICTORS, Prediction, PredictionContext, TargetObservation
from covert_sumo.zones import Zone


# -- the toy planner: fly to each zone's centre, planning `slots` slots per replan ---------------------------------
@dataclass(frozen=True)
class CentreParams(Section):
    """Parameters of the toy planner."""

    slots: int = param(3, ge=1, unit="slots", help="slots planned per replan")


class CentrePlanner:
    """Follow-Me with its own horizon."""

    name = "toy-centre"

    def __init__(self, params: Section, ctx: PlannerContext) -> None:
        assert isinstance(params, CentreParams)
        self.slots = params.slots
        self._follow = FollowMe(ctx.limits, ctx.disguise, PlannerConfig(horizon_slots=params.slots, lookahead_slots=0))

    @property
    def zones_per_replan(self) -> int:
        return self.slots

    def plan(self, start: UavState, zones: Sequence[Zone], warm_start: WarmStart | None = None) -> Plan:
        assert len(zones) == self.slots + 1  # the current zone and one per predicted slot asked for
        return self._follow.plan(start, list(zones))


# -- the toy predictor: the target stands where it was seen, within `radius_m` -------------------------------------
@dataclass(frozen=True)
class StandParams(Section):
    """Parameters of the toy predictor."""

    radius_m: float = param(1.0, unit="m", ge=0.0, help="uncertainty radius")


@dataclass
class StandStill:
    """Predicts no motion; records the horizons it is asked for in CALLS."""

    radius_m: float
    name: str = "toy-stand"

    def predict(self, observation: TargetObservation, horizon: int) -> Prediction:
        CALLS.append(horizon)
        poses = np.tile([observation.x, observation.y, observation.heading], (horizon, 1))
        return Prediction(poses, np.full(horizon, self.radius_m), np.zeros(horizon))


def _stand(params: Section, ctx: PredictionContext) -> StandStill:
    assert isinstance(params, StandParams)
    return StandStill(params.radius_m)


CALLS: list[int] = []  # horizons the toy predictor was asked for


def register() -> None:
    """The registration lines of the two plug-ins."""
    PLANNERS.register("toy-centre", CentreParams, CentrePlanner, summary="toy: fly to each zone's centre")
    PREDICTORS.register("toy-stand", StandParams, _stand, summary="toy: the target stands still")


def unregister() -> None:
    """Take the two plug-ins out of the registries."""
    PLANNERS.unregister("toy-centre")
    PREDICTORS.unregister("toy-stand")


register()
