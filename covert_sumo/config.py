"""The UAV's, the disguise's and the DP planner's parameters (frozen, declared sections), and output paths.

Defaults are the paper's simulation set-up (Section IV): slot 1 s, Vmax 20 m/s,
Wmax 1 rad/s, eta 50, R1 50 m, R2 80 m, mu pi/4, N 5, h 40 m.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError, OutputError
from .params import Section, param


@dataclass(frozen=True)
class UavLimits(Section):
    """UAV model (1): slot length, speed and turn-rate limits, flight height."""

    slot_s: float = param(1.0, unit="s", gt=0.0, help="slot length delta (also SUMO's step length)")
    v_max: float = param(20.0, unit="m/s", gt=0.0, help="Vmax, the UAV's largest speed")
    w_max: float = param(1.0, unit="rad/s", gt=0.0, help="Wmax, the UAV's largest turn rate")
    altitude_m: float = param(40.0, unit="m", ge=0.0, help="flight height h above the target")

    def check(self) -> None:
        """One slot turns less than a half turn."""
        if self.w_max * self.slot_s >= math.pi:
            raise ConfigError(
                f"w_max * slot_s = {self.w_max * self.slot_s!r} rad: accepted is < pi "
                "(one slot turns less than a half turn)"
            )


@dataclass(frozen=True)
class Disguise(Section):
    """Weights of the disguise metric (6) and objective (11)."""

    eta: float = param(50.0, unit="m/rad", ge=0.0, help="weight of |d alpha| against |d d| in the disguise metric")
    lam: float = param(5.0, ge=0.0, key="lambda", flag="--lambda",
                       help="lambda: weight of the disguise against trajectory length")


@dataclass(frozen=True)
class PlannerConfig(Section):
    """Candidate set, state and look-ahead of the forward DP (see ``planners.dp``).

    These are the built-in planners' parameters.
    """

    horizon_slots: int = param(5, ge=1, unit="slots", help="N: slots with the disguise objective")
    lookahead_slots: int = param(5, ge=0, unit="slots",
                                 help="extra zero-weight viability stages (>= a U-turn, pi / (Wmax*delta))")
    grid_radial: int = param(12, ge=1, help="polar grid: radii per zone")
    grid_angular: int = param(16, ge=1, help="polar grid: bearings per radius")
    heading_bins: int = param(12, ge=1, help="labels per candidate point (heading mode)")
    primitive_parents: int = param(24, ge=0, help="labels per stage whose motion primitives become candidates")
    primitive_speeds: int = param(5, ge=1, help="speeds in the primitive fan (geometric, 2 %..100 % of Vmax)")
    primitive_arcs: int = param(5, ge=1, help="signed arc angles in the fan, -T..T")
    beam: int = param(600, ge=1, help="most labels kept per stage (paper-chain labels always kept)")
    lookahead_grid_radial: int = param(6, ge=1, help="radii of the coarser look-ahead grid")
    lookahead_grid_angular: int = param(8, ge=1, help="bearings of the coarser look-ahead grid")
    recovery_penalty_per_m: float = param(1000.0, gt=0.0, unit="1/m", help="soft DP: cost per metre outside a zone")

    @property
    def zones_per_replan(self) -> int:
        """Zones a replan needs: N objective stages plus the look-ahead."""
        return self.horizon_slots + self.lookahead_slots


FINE_PLANNER = PlannerConfig(grid_radial=32, grid_angular=32, heading_bins=16, beam=1500)


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists (``.`` for a relative path with none)."""
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path(".")


def check_output_dir(path: str | os.PathLike[str], key: str = "--out") -> Path:
    """Check, without creating anything, that folder ``path`` exists or can be created and written.

    Raises :class:`OutputError` naming ``key`` and the path when ``path`` is a file, when an
    existing part of it is a regular file (so the folder cannot be created) or when the nearest
    existing folder is not writable. Returns ``path`` as a Path.
    """
    folder = Path(path)
    existing = _nearest_existing(folder)
    accepted = "accepted is a folder path whose existing parts are folders you can write to"
    if existing == folder and not folder.is_dir():
        raise OutputError(f"{key} {folder}: exists and is not a folder; {accepted}")
    if not existing.is_dir():
        raise OutputError(f"{key} {folder}: cannot create the folder, {existing} is a file, not a folder; {accepted}")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(f"{key} {folder}: folder {existing} is not writable; {accepted}")
    return folder


def check_output_file(path: str | os.PathLike[str], key: str = "--out") -> Path:
    """Like :func:`check_output_dir` for a file ``path``: not a folder, and its folder can be written."""
    file = Path(path)
    if file.is_dir():
        raise OutputError(f"{key} {file}: is a folder; accepted is a file path in a folder you can write to")
    check_output_dir(file.parent, f"{key} {file}: folder")
    return file
