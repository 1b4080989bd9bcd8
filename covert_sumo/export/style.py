"""Colours and coordinate precision shared by the export formats (GeoJSON, KML, the replay page).

The colours are those of every output, :mod:`covert_sumo.results.colours` (matplotlib's
``tab:red`` target, ``tab:blue`` UAV, ``tab:green`` zone), as in ``tracks.png``, the study
figures and sumo-gui, so a vehicle has one colour in every output.

A team (``team.csv``, ``targets.csv``) gives each UAV i and each target j a colour of its own
(:func:`~covert_sumo.results.colours.uav_colour`, ``target_colour``, as in sumo-gui).
"""

from __future__ import annotations

import math

from covert_sumo.results.colours import (
    TARGET_COLOUR,
    TARGET_PALETTE,
    UAV_COLOUR,
    UAV_PALETTE,
    ZONE_COLOUR,
    target_colour,
    uav_colour,
)

__all__ = ["COORD_DECIMALS", "TARGET_COLOUR", "TARGET_PALETTE", "UAV_COLOUR", "UAV_PALETTE", "ZONE_COLOUR",
           "is_finite", "kml_colour", "round_coord", "target_colour", "uav_colour"]

COORD_DECIMALS = 7  # lon/lat decimals [deg], ~1 cm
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
