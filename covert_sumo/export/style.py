"""Colours and coordinate precision shared by the export formats (GeoJSON, KML, the replay page).

The colours are those of every output, :mod:`covert_sumo.results.colours` (matplotlib's
``tab:red`` target, ``tab:blue`` UAV, ``tab:green`` zone), as in ``tracks.png``, the study
figures and sumo-gui, so a vehicle has one colour in every output.

A team (``team.csv``, ``targets.csv``) gives each UAV i and each target j a colour of its own:
:func:`uav_colour` and :func:`target_colour` take them from two disjoint palettes of matplotlib's
``tab10``/``tab20`` hex values, without the zone's green and the out-of-zone orange, so UAV 0 keeps
``tab:blue`` and target 0 ``tab:red``; past eight the palette starts again.
"""

from __future__ import annotations

import math

from covert_sumo.results.colours import TARGET_COLOUR, UAV_COLOUR, ZONE_COLOUR

__all__ = ["COORD_DECIMALS", "TARGET_COLOUR", "TARGET_PALETTE", "UAV_COLOUR", "UAV_PALETTE", "ZONE_COLOUR",
           "is_finite", "kml_colour", "round_coord", "target_colour", "uav_colour"]

COORD_DECIMALS = 7  # lon/lat decimals [deg], ~1 cm
# tab:blue, tab:purple, tab:cyan, tab:olive, then their tab20 light variants
UAV_PALETTE = (UAV_COLOUR, "#9467bd", "#17becf", "#bcbd22", "#aec7e8", "#c5b0d5", "#9edae5", "#dbdb8d")
# tab:red, tab:brown, tab:pink, tab:gray, then their tab20 light variants
TARGET_PALETTE = (TARGET_COLOUR, "#8c564b", "#e377c2", "#7f7f7f", "#ff9896", "#c49c94", "#f7b6d2", "#c7c7c7")


def uav_colour(i: int) -> str:
    """``#rrggbb`` of UAV ``i`` (UAV 0: :data:`UAV_COLOUR`)."""
    return UAV_PALETTE[i % len(UAV_PALETTE)]


def target_colour(j: int) -> str:
    """``#rrggbb`` of target ``j`` (target 0: :data:`TARGET_COLOUR`)."""
    return TARGET_PALETTE[j % len(TARGET_PALETTE)]


def kml_colour(colour: str, opacity: float = 1.0) -> str:
    """KML ``aabbggrr`` of a ``#rrggbb`` colour with ``opacity`` in [0, 1]."""
    rr, gg, bb = colour[1:3], colour[3:5], colour[5:7]
    return f"{round(opacity * 255):02x}{bb}{gg}{rr}".lower()


def round_coord(value: float) -> float:
    """Return a lon/lat [deg] rounded to :data:`COORD_DECIMALS`."""
    return round(float(value), COORD_DECIMALS)


def is_finite(*values: object) -> bool:
    """Every value is a finite float (a missing ``steps.csv`` cell is None)."""
    return all(isinstance(v, float) and math.isfinite(v) for v in values)
