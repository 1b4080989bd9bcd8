"""Outline of the nominal feasible zone Phi(q) (annulus R1..R2, sector mu behind the target) as a ring of points.

Used wherever a zone is drawn: the SUMO GUI polygon, the GeoJSON zones and the replay page.
Plain math only (core layer).
"""

from __future__ import annotations

import math

from covert_sumo.zones import Zone

ARC_POINTS = 24  # vertices per arc of an exported zone


def sector_outline(x: float, y: float, axis: float, r1: float, r2: float, mu: float,
                   n: int = ARC_POINTS) -> list[tuple[float, float]]:
    """Return the closed counter-clockwise ring [m] of the sector around ``axis``: outer arc R2, then inner arc R1.

    Parameters
    ----------
    x, y : float
        Centre (the target) [m].
    axis : float
        Bearing of the sector's axis [rad] (phi + pi: behind the target).
    r1, r2 : float
        Inner and outer radius [m]; with ``r1 = 0`` the ring closes through the centre.
    mu : float
        Sector width [rad].
    n : int
        Vertices per arc.

    Returns
    -------
    list of (float, float)
        ``2 n + 1`` points (``n + 2`` with ``r1 = 0``), the first repeated at the end.
    """
    angles = [axis - mu / 2.0 + mu * i / (n - 1) for i in range(n)]
    ring = [(x + r2 * math.cos(a), y + r2 * math.sin(a)) for a in angles]
    if r1 > 0.0:
        ring += [(x + r1 * math.cos(a), y + r1 * math.sin(a)) for a in reversed(angles)]
    else:
        ring.append((x, y))
    ring.append(ring[0])
    return ring


def zone_outline_xy(x: float, y: float, heading: float, r1: float, r2: float, mu: float,
                    n: int = ARC_POINTS) -> list[tuple[float, float]]:
    """Ring [m] of Phi(q) for a target at (x, y) [m] with ``heading`` [rad] (see :func:`sector_outline`)."""
    return sector_outline(x, y, heading + math.pi, r1, r2, mu, n)


def zone_outline(zone: Zone, points: int = 16) -> list[tuple[float, float]]:
    """Ring [m] of a zone's nominal sector (its prediction uncertainty not applied), for drawing."""
    return sector_outline(zone.qx, zone.qy, zone.axis, zone.shape.r1_m, zone.shape.r2_m, zone.shape.mu_rad, points)
