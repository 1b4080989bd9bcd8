"""Configuration as frozen dataclasses with units; built from dicts (TOML) with unknown keys rejected.

Defaults are the paper's simulation set-up (Section IV): slot 1 s, Vmax 20 m/s,
Wmax 1 rad/s, eta 50, R1 50 m, R2 80 m, mu pi/4, N 5, h 40 m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, TypeVar

from .errors import ConfigError

T = TypeVar("T")


@dataclass(frozen=True)
class UavLimits:
    """UAV model (1): slot length, speed and turn-rate limits, flight height."""

    slot_s: float = 1.0  # delta [s]
    v_max: float = 20.0  # Vmax [m/s]
    w_max: float = 1.0  # Wmax [rad/s]
    altitude_m: float = 40.0  # h above the target [m]

    def __post_init__(self) -> None:
        for name in ("slot_s", "v_max", "w_max"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0.0 and math.isfinite(value)):
                raise ConfigError(f"{name} = {value!r}: accepted is a finite number > 0")
        if self.w_max * self.slot_s >= math.pi:
            raise ConfigError(
                f"w_max * slot_s = {self.w_max * self.slot_s!r} rad: accepted is < pi (one slot turns less than a half turn)"
            )


@dataclass(frozen=True)
class Disguise:
    """Weights of the disguise metric (6) and objective (11)."""

    eta: float = 50.0  # weight of |d alpha| against |d d| [m/rad]
    lam: float = 5.0  # lambda: disguise against trajectory length [-]

    def __post_init__(self) -> None:
        for name in ("eta", "lam"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value >= 0.0 and math.isfinite(value)):
                raise ConfigError(f"{name} = {value!r}: accepted is a finite number >= 0")


@dataclass(frozen=True)
class PlannerConfig:
    """Candidate set, state and look-ahead of the forward DP (see ``planners.dp``)."""

    horizon_slots: int = 5  # N: slots with the disguise objective
    lookahead_slots: int = 5  # extra zero-weight viability stages (>= a U-turn, pi / (Wmax*delta))
    grid_radial: int = 12  # polar grid: radii per zone
    grid_angular: int = 16  # polar grid: bearings per radius
    heading_bins: int = 12  # labels per candidate point (heading mode)
    primitive_parents: int = 24  # labels per stage whose motion primitives become candidates
    primitive_speeds: int = 5  # speeds in the primitive fan (geometric, 2 %..100 % of Vmax)
    primitive_arcs: int = 5  # signed arc angles in the fan, -T..T
    beam: int = 600  # most labels kept per stage (paper-chain labels always kept)
    lookahead_grid_radial: int = 6  # coarser grid for the look-ahead stages
    lookahead_grid_angular: int = 8
    recovery_penalty_per_m: float = 1000.0  # soft DP: cost per metre outside a zone

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name == "recovery_penalty_per_m":
                ok = isinstance(value, (int, float)) and value > 0
            elif f.name in ("lookahead_slots", "primitive_parents"):
                ok = isinstance(value, int) and value >= 0
            else:
                ok = isinstance(value, int) and not isinstance(value, bool) and value >= 1
            if not ok:
                raise ConfigError(f"{f.name} = {value!r}: accepted is an integer >= 1 (lookahead_slots, primitive_parents >= 0)")


FINE_PLANNER = PlannerConfig(grid_radial=32, grid_angular=32, heading_bins=16, beam=1500)


def from_dict(cls: type[T], data: dict[str, Any], where: str) -> T:
    """Build dataclass ``cls`` from ``data``; unknown keys raise ConfigError naming ``where``."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; accepted keys: {', '.join(sorted(names))}")
    try:
        return cls(**data)
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None
