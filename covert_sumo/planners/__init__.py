"""Planners with one interface, ``plan(start, zones) -> Plan``, selectable by name."""

from __future__ import annotations

from ..config import Disguise, PlannerConfig, UavLimits
from ..errors import ConfigError
from .dp import ForwardDP
from .plan import Plan, PlanDiagnostics, UavState

PLANNERS = ("heading", "paper", "random", "follow-me", "orbit")


def make_planner(name: str, limits: UavLimits, disguise: Disguise, config: PlannerConfig, seed: int = 0) -> object:
    """The planner called ``name`` (one of PLANNERS)."""
    if name in ("heading", "paper"):
        return ForwardDP(name, limits, disguise, config)
    from . import baselines

    if name == "random":
        return baselines.RandomWaypoint(limits, disguise, config, seed)
    if name == "follow-me":
        return baselines.FollowMe(limits, disguise, config)
    if name == "orbit":
        return baselines.Orbit(limits, disguise, config)
    raise ConfigError(f"planner {name!r}: accepted are {', '.join(PLANNERS)}")


__all__ = ["PLANNERS", "ForwardDP", "Plan", "PlanDiagnostics", "UavState", "make_planner"]
