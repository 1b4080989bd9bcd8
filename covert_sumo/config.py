"""Configuration as frozen dataclasses with units; built from dicts (TOML) with unknown keys rejected.

Defaults are the paper's simulation set-up (Section IV): slot 1 s, Vmax 20 m/s,
Wmax 1 rad/s, eta 50, R1 50 m, R2 80 m, mu pi/4, N 5, h 40 m.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from .errors import ConfigError, OutputError

T = TypeVar("T")


def is_number(value: Any) -> bool:
    """True for a finite int or float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_int(value: Any) -> bool:
    """True for an int that is not a bool."""
    return isinstance(value, int) and not isinstance(value, bool)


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
            if not (is_number(value) and value > 0.0):
                raise ConfigError(f"{name} = {value!r}: accepted is a finite number > 0")
        if not (is_number(self.altitude_m) and self.altitude_m >= 0.0):
            raise ConfigError(f"altitude_m = {self.altitude_m!r}: accepted is a finite number >= 0 [m]")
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
            if not (is_number(value) and value >= 0.0):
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
                if not (is_number(value) and value > 0):
                    raise ConfigError(f"{f.name} = {value!r}: accepted is a finite number > 0")
            elif f.name in ("lookahead_slots", "primitive_parents"):
                if not (is_int(value) and value >= 0):
                    raise ConfigError(f"{f.name} = {value!r}: accepted is an integer >= 0")
            elif not (is_int(value) and value >= 1):
                raise ConfigError(f"{f.name} = {value!r}: accepted is an integer >= 1")


FINE_PLANNER = PlannerConfig(grid_radial=32, grid_angular=32, heading_bins=16, beam=1500)


def from_dict(cls: type[T], data: dict[str, Any], where: str) -> T:
    """Build dataclass ``cls`` from ``data``; unknown keys raise ConfigError naming ``where``."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; accepted keys: {', '.join(sorted(names))}")
    try:
        return cls(**data)
    except ConfigError as exc:  # a value out of range: name the file and table too
        text = str(exc)
        raise ConfigError(text if text.startswith(where) else f"{where}: {text}") from None
    except TypeError as exc:
        raise ConfigError(f"{where}: {exc}") from None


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
