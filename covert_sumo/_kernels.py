"""Compiled (numba) kernels of the one-slot manoeuvre and of the DP's transition search.

Private module: ``kinematics.solve_slots`` and ``planners.dp`` call these. The maths is
the one in ``kinematics`` (module docstring there); ``kinematics.solve_slot_reference``
(brentq on (25)) and ``planners.dp.cone_pairs_reference`` (dense numpy) are the slow
references they are tested against. They release the GIL (``nogil``), so a team's planners
can run in threads at once (:mod:`covert_sumo.team.tracker`).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def solve_local(ahead: float, left: float, tan_half: float, v_min: float, v_max: float, w_max: float, v_step: float,
                tau_grid: np.ndarray, inv_c_grid: np.ndarray) -> tuple[float, float, float]:
    """(speed [m/s], turn sign, arc angle [rad]) to a point ``ahead`` [m] and ``left`` [m] of the heading.

    Reachable iff ahead > 0 and |left|/ahead <= tan(T/2). tau and 1/|C(tau)| are read from
    tables on a uniform grid of v = sqrt(tan(T/2) - |left|/ahead), a variable in which both
    are smooth up to the bearing limit; no transcendental call. Speed NaN where infeasible: outside
    the bearing limit, or a speed outside [v_min, v_max] (v_min 0 for a multicopter).
    """
    if not ahead > 0.0:
        return math.nan, math.nan, math.nan
    ratio = abs(left) / ahead
    if ratio > tan_half:
        return math.nan, math.nan, math.nan
    pos = math.sqrt(tan_half - ratio) / v_step
    i = min(int(pos), len(tau_grid) - 2)
    frac = pos - i
    tau = tau_grid[i] + frac * (tau_grid[i + 1] - tau_grid[i])
    inv_c = inv_c_grid[i] + frac * (inv_c_grid[i + 1] - inv_c_grid[i])
    speed = w_max * math.hypot(ahead, left) * inv_c
    if not v_min <= speed <= v_max:
        return math.nan, math.nan, math.nan
    sign = 0.0
    if tau > 0.0:
        sign = 1.0 if left > 0.0 else (-1.0 if left < 0.0 else 0.0)
    return speed, sign, tau


@numba.njit(cache=True, nogil=True)
def solve_one(x: float, y: float, heading: float, x_next: float, y_next: float, tan_half: float,
              v_min: float, v_max: float, w_max: float, v_step: float, tau_grid: np.ndarray,
              inv_c_grid: np.ndarray) -> tuple[float, float, float]:
    """:func:`solve_local` from world coordinates [m] and heading [rad]."""
    dx, dy = x_next - x, y_next - y
    cos_h, sin_h = math.cos(heading), math.sin(heading)
    return solve_local(dx * cos_h + dy * sin_h, dy * cos_h - dx * sin_h, tan_half, v_min, v_max, w_max, v_step,
                       tau_grid, inv_c_grid)


@numba.njit(cache=True, nogil=True)
def solve_many(x: np.ndarray, y: np.ndarray, heading: np.ndarray, x_next: np.ndarray, y_next: np.ndarray,
               tan_half: float, v_min: float, v_max: float, w_max: float, v_step: float, tau_grid: np.ndarray,
               inv_c_grid: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """solve_one over flat arrays of equal length."""
    n = len(x)
    speed, sign, tau = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        speed[k], sign[k], tau[k] = solve_one(x[k], y[k], heading[k], x_next[k], y_next[k],
                                              tan_half, v_min, v_max, w_max, v_step, tau_grid, inv_c_grid)
    return speed, sign, tau


@numba.njit(cache=True, nogil=True)
def cone_pairs(px: np.ndarray, py: np.ndarray, ph: np.ndarray, cx: np.ndarray, cy: np.ndarray,
               tan_cut: float, reach: float, tan_half: float, v_min: float, v_max: float, w_max: float,
               v_step: float, tau_grid: np.ndarray, inv_c_grid: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All feasible (label i, candidate j) transitions: indices, speed [m/s], final heading [rad].

    Candidates are bucketed in square cells of reach/4 [m]; a label scans only the cells
    under its reachability cone's bounding box. A pair is solved only inside the exact
    cone (in front, |left| <= tan_cut*ahead, within reach) and kept when v_min <= nu <= v_max.
    Pairs come out ordered by label, then by cell, then by candidate index.
    """
    n_l, n_c = len(px), len(cx)
    li = np.empty(0, dtype=np.int64)
    if n_c == 0 or n_l == 0:
        return li, li.copy(), np.empty(0), np.empty(0)
    cell = reach / 4.0
    x0, y0 = cx.min(), cy.min()
    nx = int((cx.max() - x0) / cell) + 1
    ny = int((cy.max() - y0) / cell) + 1
    cell_of = np.empty(n_c, dtype=np.int64)
    for j in range(n_c):
        cell_of[j] = int((cx[j] - x0) / cell) * ny + int((cy[j] - y0) / cell)
    order = np.argsort(cell_of, kind="mergesort")
    sx, sy = cx[order], cy[order]  # candidates contiguous by cell
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for j in range(n_c):
        start[cell_of[j] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    reach2 = reach * reach
    half_cone = math.atan(tan_cut)
    cap = 1024
    li = np.empty(cap, dtype=np.int64)
    mj = np.empty(cap, dtype=np.int64)
    sp = np.empty(cap)
    fh = np.empty(cap)
    n = 0
    for i in range(n_l):
        ch, sh = math.cos(ph[i]), math.sin(ph[i])
        # bounding box of the cone: apex, both edge ends, and the arc's points on the axes it crosses
        lo_x = min(px[i], px[i] + reach * math.cos(ph[i] - half_cone), px[i] + reach * math.cos(ph[i] + half_cone))
        hi_x = max(px[i], px[i] + reach * math.cos(ph[i] - half_cone), px[i] + reach * math.cos(ph[i] + half_cone))
        lo_y = min(py[i], py[i] + reach * math.sin(ph[i] - half_cone), py[i] + reach * math.sin(ph[i] + half_cone))
        hi_y = max(py[i], py[i] + reach * math.sin(ph[i] - half_cone), py[i] + reach * math.sin(ph[i] + half_cone))
        for quarter in range(4):
            axis = quarter * math.pi / 2.0
            off = (axis - ph[i] + math.pi) % (2.0 * math.pi) - math.pi
            if abs(off) <= half_cone:
                ax, ay = px[i] + reach * math.cos(axis), py[i] + reach * math.sin(axis)
                lo_x, hi_x, lo_y, hi_y = min(lo_x, ax), max(hi_x, ax), min(lo_y, ay), max(hi_y, ay)
        ix0 = max(int(math.floor((lo_x - x0) / cell)), 0)
        ix1 = min(int(math.floor((hi_x - x0) / cell)), nx - 1)
        iy0 = max(int(math.floor((lo_y - y0) / cell)), 0)
        iy1 = min(int(math.floor((hi_y - y0) / cell)), ny - 1)
        for ix in range(ix0, ix1 + 1):
            for iy in range(iy0, iy1 + 1):
                c = ix * ny + iy
                for k in range(start[c], start[c + 1]):
                    dx, dy = sx[k] - px[i], sy[k] - py[i]
                    ahead = dx * ch + dy * sh
                    if ahead <= 0.0 or dx * dx + dy * dy > reach2:
                        continue
                    left = dy * ch - dx * sh
                    if abs(left) > tan_cut * ahead:
                        continue
                    speed, sign, tau = solve_local(ahead, left, tan_half, v_min, v_max, w_max, v_step, tau_grid,
                                                   inv_c_grid)
                    if not speed <= v_max:
                        continue
                    if n == cap:
                        cap *= 2
                        li, mj, sp, fh = _grow(li, cap), _grow(mj, cap), _grow(sp, cap), _grow(fh, cap)
                    li[n], mj[n], sp[n], fh[n] = i, order[k], speed, ph[i] + sign * tau
                    n += 1
    return li[:n], mj[:n], sp[:n], fh[:n]


@numba.njit(cache=True, nogil=True)
def _grow(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty(cap, dtype=a.dtype)
    out[: len(a)] = a
    return out
