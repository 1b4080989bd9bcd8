"""Colours and coordinate precision shared by the export formats (GeoJSON styling, the replay page)."""

from __future__ import annotations

import math

TARGET_COLOUR = "#d62728"
UAV_COLOUR = "#1f77b4"
ZONE_COLOUR = "#2ca02c"
COORD_DECIMALS = 7  # lon/lat decimals [deg], ~1 cm


def round_coord(value: float) -> float:
    """Return a lon/lat [deg] rounded to :data:`COORD_DECIMALS`."""
    return round(float(value), COORD_DECIMALS)


def is_finite(*values: object) -> bool:
    """Every value is a finite float (a missing ``steps.csv`` cell is None)."""
    return all(isinstance(v, float) and math.isfinite(v) for v in values)
