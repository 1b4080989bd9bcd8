"""Feasible flight zone behind the target (paper §II-B, constraints (2)-(3)).

Phi(q): the part of the annulus R1 <= |p - q| <= R2 whose bearing from q lies within
mu/2 of phi + pi (the direction opposite to the target's motion). Under prediction
uncertainty the target lies anywhere in a disc gamma of radius e around the predicted
q, and its heading within +-sigma of the predicted phi; the safe inner set used here is

    R1 + e <= rho <= R2 - e,   |bearing - (phi + pi)| <= mu/2 - asin(e / rho) - sigma,

with rho = |p - q|. The zone is empty when no rho admits a positive half-width; that
is an explicit outcome (``Zone.empty``), not an error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import ConfigError
from .geometry import wrap_angle
from .params import Section, param

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ZoneShape(Section):
    """Size of the zone: radii [m] and sector width mu [rad] (paper: 50 m, 80 m, pi/4)."""

    r1_m: float = param(50.0, unit="m", ge=0.0, help="R1, the zone's inner radius")
    r2_m: float = param(80.0, unit="m", help="R2, the zone's outer radius (> R1)")
    mu_rad: float = param(math.pi / 4.0, unit="rad", gt=0.0, lt=2.0 * math.pi, help="mu, the zone's sector width")

    def check(self) -> None:
        """R2 > R1."""
        if not self.r2_m > self.r1_m:
            raise ConfigError(f"r2_m = {self.r2_m!r}, r1_m = {self.r1_m!r}: accepted is r2_m > r1_m")


@dataclass(frozen=True)
class Zone:
    """Phi(gamma(q)) for one slot: predicted target pose, its uncertainty and the safe bounds."""

    qx: float  # predicted target x [m]
    qy: float  # predicted target y [m]
    heading: float  # predicted target heading phi [rad]
    shape: ZoneShape
    uncertainty_m: float = 0.0  # radius e of the prediction disc [m]
    heading_uncertainty_rad: float = 0.0  # sigma [rad]

    @property
    def inner_m(self) -> float:
        """Inner radius [m] of the safe zone: R1 + e."""
        return self.shape.r1_m + self.uncertainty_m

    @property
    def outer_m(self) -> float:
        """Outer radius [m] of the safe zone: R2 - e."""
        return self.shape.r2_m - self.uncertainty_m

    @property
    def axis(self) -> float:
        """Bearing of the sector's axis, phi + pi [rad]."""
        return self.heading + math.pi

    def half_width(self, rho: npt.ArrayLike) -> FloatArray:
        """Safe angular half-width [rad] at distance rho [m] from q; negative means none."""
        rho_m = np.maximum(np.asarray(rho, dtype=float), 1e-9)
        shrink = np.arcsin(np.minimum(self.uncertainty_m / rho_m, 1.0))
        width: FloatArray = self.shape.mu_rad / 2.0 - shrink - self.heading_uncertainty_rad
        return width

    @property
    def empty(self) -> bool:
        """True if no point is safe (radii crossed or no angular width left at R2 - e)."""
        return self.inner_m > self.outer_m or float(self.half_width(self.outer_m)) <= 0.0

    def polar(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Distance rho [m] from q and bearing offset from the axis [rad] of points."""
        dx, dy = np.asarray(x, dtype=float) - self.qx, np.asarray(y, dtype=float) - self.qy
        return np.hypot(dx, dy), wrap_angle(np.arctan2(dy, dx) - self.axis)

    def violation_m(self, x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray:
        """How far [m] points lie outside the zone (radial excess plus arc-length excess); 0 inside."""
        rho, offset = self.polar(x, y)
        if self.empty:  # no safe set: distance to the nominal mid-circle on the axis
            mid = 0.5 * (self.shape.r1_m + self.shape.r2_m)
            return np.abs(rho - mid) + rho * np.abs(offset)
        radial = np.maximum(self.inner_m - rho, 0.0) + np.maximum(rho - self.outer_m, 0.0)
        clamped = np.clip(rho, self.inner_m, self.outer_m)
        angular = np.maximum(np.abs(offset) - self.half_width(clamped), 0.0) * rho
        return radial + angular

    def contains(self, x: npt.ArrayLike, y: npt.ArrayLike, tol_m: float = 1e-9) -> npt.NDArray[np.bool_]:
        """True where points lie in the safe zone (within tol_m)."""
        return self.violation_m(x, y) <= tol_m

    def polar_grid(self, n_radial: int, n_angular: int) -> tuple[FloatArray, FloatArray]:
        """Candidate points: n_radial radii x n_angular bearings spanning the safe zone (empty if none)."""
        if self.empty:
            return np.empty(0), np.empty(0)
        rho = np.linspace(self.inner_m, self.outer_m, n_radial)
        half = self.half_width(rho)
        rho, half = rho[half > 0.0], half[half > 0.0]  # radii where the sector has width
        frac = np.linspace(-1.0, 1.0, n_angular) if n_angular > 1 else np.zeros(1)
        bearing = self.axis + half[:, None] * frac[None, :]
        x = self.qx + rho[:, None] * np.cos(bearing)
        y = self.qy + rho[:, None] * np.sin(bearing)
        return x.ravel(), y.ravel()

    @property
    def centre(self) -> tuple[float, float]:
        """Centre of the nominal sector, on the axis at (R1 + R2) / 2 [m]."""
        mid = 0.5 * (self.shape.r1_m + self.shape.r2_m)
        return self.qx + mid * math.cos(self.axis), self.qy + mid * math.sin(self.axis)


def feasible_zone(
    q_xy: tuple[float, float] | FloatArray,
    heading: float,
    shape: ZoneShape,
    uncertainty_m: float = 0.0,
    heading_uncertainty_rad: float = 0.0,
) -> Zone:
    """Phi(gamma(q)) for a target predicted at q_xy [m] (a pair or an array (2,)) with heading [rad] and uncertainty."""
    if uncertainty_m < 0.0 or heading_uncertainty_rad < 0.0:
        raise ConfigError(
            f"uncertainty_m = {uncertainty_m!r}, heading_uncertainty_rad = {heading_uncertainty_rad!r}: "
            "accepted is >= 0"
        )
    return Zone(float(q_xy[0]), float(q_xy[1]), float(heading), shape, float(uncertainty_m),
                float(heading_uncertainty_rad))


def max_uncertainty_m(shape: ZoneShape, heading_uncertainty_rad: float = 0.0) -> float:
    """Largest disc radius e [m] for which the zone of ``shape`` is not empty (-1 if none is).

    The zone keeps radii R1 + e..R2 - e (needs e <= (R2 - R1) / 2) and, at the outer radius
    R2 - e, a half-width mu/2 - asin(e / (R2 - e)) - sigma > 0 (needs e < R2 s / (1 + s),
    s = sin(mu/2 - sigma)); the bound returned is the smaller of the two (the angular one is
    strict).
    """
    radial = 0.5 * (shape.r2_m - shape.r1_m)
    half = shape.mu_rad / 2.0 - heading_uncertainty_rad
    if half <= 0.0:
        return -1.0
    if half >= math.pi / 2.0:
        return radial
    s = math.sin(half)
    return min(radial, shape.r2_m * s / (1.0 + s))


def check_uncertainty(shape: ZoneShape, uncertainty_m: float, heading_uncertainty_rad: float = 0.0,
                      what: str = "e1") -> None:
    """Raise :class:`ConfigError` if a prediction's uncertainty empties the zone.

    The uncertainty is a disc of ``uncertainty_m`` [m] (and the heading uncertainty ``heading_uncertainty_rad``).

    ``what`` names the uncertainty in the message (e.g. ``prediction_base_m + prediction_growth_m_per_slot``).
    """
    zone = feasible_zone((0.0, 0.0), 0.0, shape, uncertainty_m, heading_uncertainty_rad)
    if not zone.empty:
        return
    why = (f"R1 + e1 = {zone.inner_m:g} m > R2 - e1 = {zone.outer_m:g} m" if zone.inner_m > zone.outer_m
           else "the sector has no angular width left")
    bound = max_uncertainty_m(shape, heading_uncertainty_rad)
    accepted = (f"accepted is e1 up to about {bound:.3g} m for this zone and heading uncertainty" if bound > 0.0
                else f"accepted is heading uncertainty < mu/2 = {shape.mu_rad / 2.0:.4g} rad")
    raise ConfigError(
        f"{what} = {uncertainty_m:g} m with zone r1_m = {shape.r1_m:g}, r2_m = {shape.r2_m:g}, "
        f"mu_rad = {shape.mu_rad:.4g} and heading uncertainty {heading_uncertainty_rad:g} rad: every zone is empty "
        f"({why}); {accepted}")
