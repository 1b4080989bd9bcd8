"""Planners behind one seam, :class:`~covert_sumo.planners.plan.Planner`, registered by name in :data:`PLANNERS`.

A planner is a factory ``(params, context) -> Planner`` registered with the dataclass of
its own parameters (a :class:`~covert_sumo.params.Section`); the built-in ones all take
:class:`~covert_sumo.config.PlannerConfig`. A new planner is one module and one line::

    PLANNERS.register("mpc", MpcParams, lambda params, ctx: Mpc(params, ctx.limits, ctx.disguise))

and then ``--planner mpc``, ``[planner] name = "mpc"`` with its keys, and scenario grid
paths ``planner.<key>`` all accept it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..config import Disguise, PlannerConfig, UavLimits
from ..params import Section
from ..registry import Registry
from .baselines import FollowMe, Orbit, RandomWaypoint
from .dp import ForwardDP
from .plan import Plan, PlanDiagnostics, Planner, UavState


@dataclass(frozen=True)
class PlannerContext:
    """What a planner factory may use besides its parameters."""

    limits: UavLimits
    disguise: Disguise
    seed: int = 1  # for randomised planners


PlannerFactory = Callable[[Section, PlannerContext], Planner]
PLANNERS: Registry[PlannerFactory] = Registry("planner")


def _dp(mode: str) -> PlannerFactory:
    def factory(params: Section, ctx: PlannerContext) -> Planner:
        assert isinstance(params, PlannerConfig)
        return ForwardDP(mode, ctx.limits, ctx.disguise, params)
    return factory


def _random(params: Section, ctx: PlannerContext) -> Planner:
    assert isinstance(params, PlannerConfig)
    return RandomWaypoint(ctx.limits, ctx.disguise, params, ctx.seed)


def _follower(cls: type[FollowMe] | type[Orbit]) -> PlannerFactory:
    def factory(params: Section, ctx: PlannerContext) -> Planner:
        assert isinstance(params, PlannerConfig)
        return cls(ctx.limits, ctx.disguise, params)
    return factory


PLANNERS.register("heading", PlannerConfig, _dp("heading"), summary="forward DP over (point, heading bin) labels")
PLANNERS.register("paper", PlannerConfig, _dp("paper"), summary="the paper's position-only forward DP (14)-(16)")
PLANNERS.register("random", PlannerConfig, _random, summary="the paper's random benchmark (seeded)")
PLANNERS.register("follow-me", PlannerConfig, _follower(FollowMe), summary="baseline: fly to the zone centre")
PLANNERS.register("orbit", PlannerConfig, _follower(Orbit), summary="baseline: circle the target")


def make_planner(name: str, limits: UavLimits, disguise: Disguise, params: Section, seed: int = 1) -> Planner:
    """The planner ``name`` (a :data:`PLANNERS` entry) with its parameters ``params``."""
    entry = PLANNERS.get(name)
    if not isinstance(params, entry.params):
        raise TypeError(f"planner {name!r}: params must be a {entry.params.__name__}, got {type(params).__name__}")
    return entry.factory(params, PlannerContext(limits, disguise, seed))


__all__ = ["PLANNERS", "ForwardDP", "Plan", "PlanDiagnostics", "Planner", "PlannerContext", "UavState",
           "make_planner"]
