"""Feasible flight zone behind the target (paper §II-B, constraints (2)-(3)).

Phi(q): the part of the annulus R1 <= |p - q| <= R2 whose bearing from q lies within
mu/2 of phi + pi (the direction opposite to the target's motion). Under prediction
uncertainty the target lies anywhere in a disc gamma of radius e around the predicted
q, and its heading within +-sigma of the predicted phi; the safe inner set used here is

    R1 + e <= rho <= R2 - e,   |bearing - (phi + pi)| <= mu/2 - asin(e / rho) - sigma,

with rho = |p - q|. The zone is empty when no rho admits a positive half-width; that
is an explicit outcome (``Zone.empty``), not an error.

Under a prediction over several routes (issue 11), or timings (the start hedge), a slot has one zone
per branch, and
:class:`BranchZone` is the zone the planners see (:func:`branch_zone` builds it). The rule: the
distinct zones of the branches are ordered by probability (the summed weight of the branches
that share one); the UAV must be in the intersection of the largest prefix of them that has a
common point (so it covers every outcome of a junction while their zones overlap, and the most
probable ones where they no longer do); the disguise objective is the branch-weighted sum of the
branches' terms (:func:`branch_pairs`). Where the planner finds no plan in that intersection the
online loop retries with the most probable zone alone (:meth:`BranchZone.relaxed`). A plain
:class:`Zone` is the one-branch case of the same interface (:class:`FlightZone`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from .errors import ConfigError
from .geometry import relative_angle, wrap_angle
from .params import Section, param

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
_PROBE_GRID = 9  # radii x bearings of the grid that looks for a common point of branch zones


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
        total: FloatArray = radial + angular
        return total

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

    def nominal(self) -> Zone:
        """The zone without prediction uncertainty (what an empty safe zone aims at)."""
        return dataclasses.replace(self, uncertainty_m=0.0, heading_uncertainty_rad=0.0)

    def relative(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Angle alpha [rad] (eq. (5)) and distance d [m] (eq. (4)) of points from the target, as rows (1, n)."""
        px, py = np.atleast_1d(np.asarray(x, dtype=float)), np.atleast_1d(np.asarray(y, dtype=float))
        alpha = relative_angle(np.stack([px, py], axis=-1), (self.qx, self.qy), self.heading)
        return alpha[None, :], np.hypot(px - self.qx, py - self.qy)[None, :]

    @property
    def weights(self) -> FloatArray:
        """Branch probabilities: one branch, weight 1."""
        return np.ones(1)

    @property
    def rows(self) -> IntArray:
        """Row of :meth:`relative` of each branch: the one row."""
        return np.zeros(1, dtype=np.int64)


class FlightZone(Protocol):
    """What a planner reads of a slot's zone: a :class:`Zone`, or a :class:`BranchZone` over several routes.

    The geometry (``qx`` ... ``half_width``) is that of the most probable branch; ``contains``,
    ``violation_m``, ``polar_grid``, ``centre`` and ``empty`` are those of the constraint;
    :meth:`relative` gives one row per distinct branch pose, ``rows`` the row of each branch and
    ``weights`` the branch probabilities (for :func:`branch_pairs`).
    """

    @property
    def qx(self) -> float: ...  # noqa: D102 (documented in the class)
    @property
    def qy(self) -> float: ...  # noqa: D102
    @property
    def heading(self) -> float: ...  # noqa: D102
    @property
    def shape(self) -> ZoneShape: ...  # noqa: D102
    @property
    def inner_m(self) -> float: ...  # noqa: D102
    @property
    def outer_m(self) -> float: ...  # noqa: D102
    @property
    def axis(self) -> float: ...  # noqa: D102
    @property
    def empty(self) -> bool: ...  # noqa: D102
    @property
    def centre(self) -> tuple[float, float]: ...  # noqa: D102
    @property
    def weights(self) -> FloatArray: ...  # noqa: D102
    @property
    def rows(self) -> IntArray: ...  # noqa: D102

    def half_width(self, rho: npt.ArrayLike) -> FloatArray: ...  # noqa: D102
    def violation_m(self, x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray: ...  # noqa: D102
    def contains(self, x: npt.ArrayLike, y: npt.ArrayLike, tol_m: float = 1e-9) -> npt.NDArray[np.bool_]: ...  # noqa: D102
    def polar_grid(self, n_radial: int, n_angular: int) -> tuple[FloatArray, FloatArray]: ...  # noqa: D102
    def nominal(self) -> Zone: ...  # noqa: D102
    def relative(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]: ...  # noqa: D102


@dataclass(frozen=True)
class BranchZone:
    """The zone of one slot under several predicted branches (the rule is in the module docstring).

    ``distinct`` holds the branches' distinct zones, most probable first; branch b's zone is
    ``distinct[rows[b]]`` and its probability ``weights[b]``. The UAV must be in
    ``distinct[:required]``; ``anchor`` is a point they share [m].
    """

    distinct: tuple[Zone, ...]
    rows: IntArray  # (B,)
    weights: FloatArray  # (B,) summing to 1
    required: int
    anchor: tuple[float, float]

    @property
    def primary(self) -> Zone:
        """The most probable zone."""
        return self.distinct[0]

    @property
    def qx(self) -> float:
        """Predicted x [m] of the most probable branch."""
        return self.primary.qx

    @property
    def qy(self) -> float:
        """Predicted y [m] of the most probable branch."""
        return self.primary.qy

    @property
    def heading(self) -> float:
        """Predicted heading [rad] of the most probable branch."""
        return self.primary.heading

    @property
    def shape(self) -> ZoneShape:
        """The zone's shape."""
        return self.primary.shape

    @property
    def inner_m(self) -> float:
        """Safe inner radius [m] of the most probable zone."""
        return self.primary.inner_m

    @property
    def outer_m(self) -> float:
        """Safe outer radius [m] of the most probable zone."""
        return self.primary.outer_m

    @property
    def axis(self) -> float:
        """Sector axis [rad] of the most probable zone."""
        return self.primary.axis

    def half_width(self, rho: npt.ArrayLike) -> FloatArray:
        """Safe half-width [rad] of the most probable zone at distance rho [m]."""
        return self.primary.half_width(rho)

    @property
    def empty(self) -> bool:
        """True if the most probable zone is empty (the required ones then share no point either)."""
        return self.primary.empty

    @property
    def centre(self) -> tuple[float, float]:
        """A point of the required intersection, the nearest found to the most probable zone's centre [m]."""
        return self.anchor

    def violation_m(self, x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray:
        """How far [m] points lie outside the required zones: the largest of their violations."""
        worst: FloatArray = np.max([z.violation_m(x, y) for z in self.distinct[: self.required]], axis=0)
        return worst

    def contains(self, x: npt.ArrayLike, y: npt.ArrayLike, tol_m: float = 1e-9) -> npt.NDArray[np.bool_]:
        """True where points lie in every required zone."""
        return self.violation_m(x, y) <= tol_m

    def polar_grid(self, n_radial: int, n_angular: int) -> tuple[FloatArray, FloatArray]:
        """The most probable zone's grid points in the intersection; where under half of them are, the others' too."""
        gx, gy = self.primary.polar_grid(n_radial, n_angular)
        inside = self.contains(gx, gy)
        if self.required == 1 or 2 * int(inside.sum()) >= len(gx):
            return gx[inside], gy[inside]
        grids = [(gx, gy)] + [z.polar_grid(n_radial, n_angular) for z in self.distinct[1: self.required]]
        ax, ay = np.concatenate([g[0] for g in grids]), np.concatenate([g[1] for g in grids])
        keep = self.contains(ax, ay)
        return ax[keep], ay[keep]

    def nominal(self) -> Zone:
        """The most probable zone without prediction uncertainty."""
        return self.primary.nominal()

    def relative(self, x: npt.ArrayLike, y: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Alpha [rad] and d [m] of points from each distinct branch pose: rows (len(distinct), n)."""
        parts = [z.relative(x, y) for z in self.distinct]
        return np.vstack([a for a, _ in parts]), np.vstack([d for _, d in parts])

    def relaxed(self) -> BranchZone:
        """The same branches with only the most probable zone required."""
        return dataclasses.replace(self, required=1, anchor=self.primary.centre)


def branch_zone(zones: Sequence[Zone], weights: Sequence[float]) -> BranchZone:
    """The :class:`BranchZone` of one slot from each branch's zone and probability (weights sum to 1).

    The required prefix is found on a probe grid: the most probable zone's grid points (and
    centre) kept while they lie in the next zones, and that zone's own grid points where none do.
    """
    w = np.asarray(weights, dtype=float)
    distinct: list[Zone] = []
    rows = np.empty(len(zones), dtype=np.int64)
    for b, z in enumerate(zones):
        if z not in distinct:
            distinct.append(z)
        rows[b] = distinct.index(z)
    mass = np.bincount(rows, weights=w, minlength=len(distinct))
    order = np.argsort(-mass, kind="stable")
    distinct = [distinct[i] for i in order]
    rows = np.argsort(order)[rows]
    first = distinct[0]
    px, py = first.polar_grid(_PROBE_GRID, _PROBE_GRID)
    cx, cy = first.centre
    px, py = np.append(px, cx), np.append(py, cy)
    common = first.contains(px, py)
    px, py = px[common], py[common]
    required = 1
    for j in range(1, len(distinct)):
        inside = distinct[j].contains(px, py)
        if inside.any():
            nx, ny = px[inside], py[inside]
        else:
            gx, gy = distinct[j].polar_grid(_PROBE_GRID, _PROBE_GRID)
            keep = np.all([z.contains(gx, gy) for z in distinct[: j + 1]], axis=0) if len(gx) else np.empty(0, bool)
            nx, ny = gx[keep], gy[keep]
        if len(nx) == 0:
            break  # px, py: the common points of the required zones
        px, py, required = nx, ny, j + 1
    zone = BranchZone(tuple(distinct), rows, w, required, first.centre)
    if required > 1 and len(px):
        near = int(np.argmin(np.hypot(px - cx, py - cy)))
        zone = dataclasses.replace(zone, anchor=(float(px[near]), float(py[near])))
    return zone


def branch_pairs(prev: FlightZone, cur: FlightZone) -> list[tuple[int, int, float]]:
    """(row of ``prev.relative``, row of ``cur.relative``, summed weight) of the branches from one slot to the next.

    A slot's disguise term under several branches is sum_b w_b (eta |alpha_b(k) - alpha_b(k-1)| +
    |d_b(k) - d_b(k-1)|); branches whose poses coincide in both slots share one pair. A one-branch
    zone next to a several-branch one is every branch's zone there.
    """
    n_prev, n_cur = len(prev.rows), len(cur.rows)
    if n_prev != n_cur and 1 not in (n_prev, n_cur):
        raise ValueError(f"branch_pairs: {n_prev} branches followed by {n_cur}; expected the same branches")
    n = max(n_prev, n_cur)
    weights = cur.weights if n_cur == n else prev.weights
    rp, rc = np.broadcast_to(prev.rows, n), np.broadcast_to(cur.rows, n)
    pairs: dict[tuple[int, int], float] = {}
    for a, b, w in zip(rp.tolist(), rc.tolist(), weights.tolist(), strict=True):
        pairs[(a, b)] = pairs.get((a, b), 0.0) + w
    return [(a, b, w) for (a, b), w in pairs.items()]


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
