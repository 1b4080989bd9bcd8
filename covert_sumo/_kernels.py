"""Compiled (numba) kernels of the one-slot manoeuvre and of the DP's transition search and stage selection.

Private module: ``kinematics.solve_slots`` and ``planners.dp`` call these. The maths is
the one in ``kinematics`` (module docstring there); ``kinematics.solve_slot_reference``
(brentq on (25)), ``planners.dp.cone_pairs_reference`` (dense numpy) and
``planners.dp.relax_stage_reference`` (numpy over :func:`cone_pairs`' transitions) are the slow
references they are tested against. The DP stage (:func:`relax_stage`) runs on numba's threads
(``parallel``; ``numba.set_num_threads`` sets how many); its result does not depend on how many, and
:data:`relax_stage_one_thread` is the same stage on the calling thread alone.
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
def _buckets(cx: np.ndarray, cy: np.ndarray, cell: float
             ) -> tuple[float, float, int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Candidates bucketed in square cells of ``cell`` [m]: (x0, y0 [m], nx, ny, order, sx, sy, start).

    Cell (ix, iy) is number ix * ny + iy; ``order`` lists the candidates by cell, then by index (sx, sy [m] their
    positions in that order), and cell c holds entries start[c] .. start[c + 1] - 1 of it.
    """
    n_c = len(cx)
    x0, y0 = cx.min(), cy.min()
    nx = int((cx.max() - x0) / cell) + 1
    ny = int((cy.max() - y0) / cell) + 1
    cell_of = np.empty(n_c, dtype=np.int64)
    for j in range(n_c):
        cell_of[j] = int((cx[j] - x0) / cell) * ny + int((cy[j] - y0) / cell)
    order = np.argsort(cell_of, kind="mergesort")
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for j in range(n_c):
        start[cell_of[j] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    return x0, y0, nx, ny, order, cx[order], cy[order], start


@numba.njit(cache=True, nogil=True)
def _cone_cells(x: float, y: float, heading: float, half_cone: float, reach: float, x0: float, y0: float,
                cell: float, nx: int, ny: int) -> tuple[int, int, int, int]:
    """Cells (ix0, ix1, iy0, iy1), inclusive, under the bounding box of the cone of a label at x, y [m], heading [rad].

    The box holds the apex, both edge ends (``half_cone`` [rad] either side, ``reach`` [m] long) and the arc's points
    on the axes it crosses.
    """
    lo_x = min(x, x + reach * math.cos(heading - half_cone), x + reach * math.cos(heading + half_cone))
    hi_x = max(x, x + reach * math.cos(heading - half_cone), x + reach * math.cos(heading + half_cone))
    lo_y = min(y, y + reach * math.sin(heading - half_cone), y + reach * math.sin(heading + half_cone))
    hi_y = max(y, y + reach * math.sin(heading - half_cone), y + reach * math.sin(heading + half_cone))
    for quarter in range(4):
        axis = quarter * math.pi / 2.0
        off = (axis - heading + math.pi) % (2.0 * math.pi) - math.pi
        if abs(off) <= half_cone:
            ax, ay = x + reach * math.cos(axis), y + reach * math.sin(axis)
            lo_x, hi_x, lo_y, hi_y = min(lo_x, ax), max(hi_x, ax), min(lo_y, ay), max(hi_y, ay)
    ix0 = max(int(math.floor((lo_x - x0) / cell)), 0)
    ix1 = min(int(math.floor((hi_x - x0) / cell)), nx - 1)
    iy0 = max(int(math.floor((lo_y - y0) / cell)), 0)
    iy1 = min(int(math.floor((hi_y - y0) / cell)), ny - 1)
    return ix0, ix1, iy0, iy1


@numba.njit(cache=True, nogil=True)
def _label_pairs(x: float, y: float, heading: float, half_cone: float, tan_cut: float, reach: float,
                 buckets: tuple[float, float, int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray], cell: float,
                 tan_half: float, v_min: float, v_max: float, w_max: float, v_step: float, tau_grid: np.ndarray,
                 inv_c_grid: np.ndarray, out_k: np.ndarray, out_speed: np.ndarray, out_heading: np.ndarray,
                 part: int = 0, parts: int = 1) -> int:
    """Feasible transitions of one label at x, y [m], heading [rad] into the bucketed candidates (:func:`_buckets`).

    Writes the candidate's position in the buckets' ``order``, speed [m/s] and final heading [rad] of each to the
    front of the ``out_*`` arrays (room for every candidate), ordered by cell, then by candidate index (so by
    position); returns how many. A pair is solved only inside the exact cone (in front, |left| <= tan_cut * ahead,
    within reach [m]) and kept when v_min <= nu <= v_max. Only the cell columns ix = part (mod parts) are searched.
    """
    x0, y0, nx, ny, order, sx, sy, start = buckets
    ix0, ix1, iy0, iy1 = _cone_cells(x, y, heading, half_cone, reach, x0, y0, cell, nx, ny)
    ch, sh = math.cos(heading), math.sin(heading)
    reach2 = reach * reach
    n = 0
    for ix in range(ix0 + (part - ix0) % parts, ix1 + 1, parts):
        for iy in range(iy0, iy1 + 1):
            c = ix * ny + iy
            for k in range(start[c], start[c + 1]):
                dx, dy = sx[k] - x, sy[k] - y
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
                out_k[n], out_speed[n], out_heading[n] = k, speed, heading + sign * tau
                n += 1
    return n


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
    buckets = _buckets(cx, cy, cell)
    half_cone = math.atan(tan_cut)
    one_k, one_speed, one_heading = np.empty(n_c, dtype=np.int64), np.empty(n_c), np.empty(n_c)  # one label's
    cap = 1024
    li = np.empty(cap, dtype=np.int64)
    mj = np.empty(cap, dtype=np.int64)
    sp = np.empty(cap)
    fh = np.empty(cap)
    n = 0
    for i in range(n_l):
        m = _label_pairs(px[i], py[i], ph[i], half_cone, tan_cut, reach, buckets, cell, tan_half, v_min, v_max,
                         w_max, v_step, tau_grid, inv_c_grid, one_k, one_speed, one_heading)
        if n + m > cap:
            cap = max(2 * cap, n + m)
            li, mj, sp, fh = _grow(li, cap), _grow(mj, cap), _grow(sp, cap), _grow(fh, cap)
        li[n:n + m] = i
        mj[n:n + m] = buckets[4][one_k[:m]]
        sp[n:n + m] = one_speed[:m]
        fh[n:n + m] = one_heading[:m]
        n += m
    return li[:n], mj[:n], sp[:n], fh[:n]


@numba.njit(cache=True, nogil=True)
def _grow(a: np.ndarray, cap: int) -> np.ndarray:
    out = np.empty(cap, dtype=a.dtype)
    out[: len(a)] = a
    return out


@numba.njit(cache=True, nogil=True)
def _relax_part(part: int, parts: int, px: np.ndarray, py: np.ndarray, ph: np.ndarray, prev_cost: np.ndarray,
                prev_paper: np.ndarray, prev_alpha: np.ndarray, prev_dist: np.ndarray, alpha_c: np.ndarray,
                dist_c: np.ndarray, rows_prev: np.ndarray, rows_cur: np.ndarray, lam_w: np.ndarray, eta: float,
                length_w: float, slot_s: float, penalty_c: np.ndarray, n_bins: int, bin_scale: float,
                buckets: tuple[float, float, int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray], cell: float,
                half_cone: float, tan_cut: float, reach: float, tan_half: float, v_min: float, v_max: float,
                w_max: float, v_step: float, tau_grid: np.ndarray, inv_c_grid: np.ndarray, key_i: np.ndarray,
                key_cost: np.ndarray, key_heading: np.ndarray, key_nan: np.ndarray, pap_i: np.ndarray,
                pap_cost: np.ndarray, pap_heading: np.ndarray, pap_nan: np.ndarray) -> int:
    """:func:`relax_stage`'s transitions into the candidates of cell columns ix = part (mod parts); returns how many.

    Each is folded into the winner of its key (``key_*``, per candidate * n_bins + bin: label, cost, heading, NaN
    seen; label -1: none yet) and, from a paper label, of its candidate (``pap_*``). A key's transitions come
    label by label, so the first cheapest is the first in :func:`cone_pairs`' order. Parts touch disjoint keys.
    """
    order = buckets[4]
    one_k, one_speed, one_heading = np.empty(len(order), dtype=np.int64), np.empty(len(order)), np.empty(len(order))
    two_pi = 2.0 * math.pi
    soft = len(penalty_c) > 0
    n = 0
    for i in range(len(px)):
        m = _label_pairs(px[i], py[i], ph[i], half_cone, tan_cut, reach, buckets, cell, tan_half, v_min, v_max,
                         w_max, v_step, tau_grid, inv_c_grid, one_k, one_speed, one_heading, part, parts)
        for q in range(m):
            j, heading = order[one_k[q]], one_heading[q]
            c = prev_cost[i] + length_w * one_speed[q] * slot_s
            for p in range(len(lam_w)):
                dalpha = abs(alpha_c[rows_cur[p], j] - prev_alpha[rows_prev[p], i])
                ddist = abs(dist_c[rows_cur[p], j] - prev_dist[rows_prev[p], i])
                c = c - lam_w[p] * (eta * min(dalpha, two_pi - dalpha) + ddist)
            if soft:
                c = c + penalty_c[j]
            k = j * n_bins + np.int64(math.floor((heading + math.pi) * bin_scale)) % n_bins
            if c != c:
                key_nan[k] = True
            elif key_i[k] < 0 or c < key_cost[k]:
                key_i[k], key_cost[k], key_heading[k] = i, c, heading
            if prev_paper[i]:
                if c != c:
                    pap_nan[j] = True
                elif pap_i[j] < 0 or c < pap_cost[j]:
                    pap_i[j], pap_cost[j], pap_heading[j] = i, c, heading
        n += m
    return n


@numba.njit(cache=True, nogil=True, parallel=True)
def relax_stage(px: np.ndarray, py: np.ndarray, ph: np.ndarray, prev_cost: np.ndarray, prev_paper: np.ndarray,
                prev_alpha: np.ndarray, prev_dist: np.ndarray, cx: np.ndarray, cy: np.ndarray, alpha_c: np.ndarray,
                dist_c: np.ndarray, rows_prev: np.ndarray, rows_cur: np.ndarray, lam_w: np.ndarray, eta: float,
                length_w: float, slot_s: float, penalty_c: np.ndarray, n_bins: int, bin_scale: float, beam: int,
                tan_cut: float, reach: float, tan_half: float, v_min: float, v_max: float, w_max: float,
                v_step: float, tau_grid: np.ndarray, inv_c_grid: np.ndarray, parts: int
                ) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One DP stage: :func:`cone_pairs`' transitions, their costs and the ones kept, without storing them all.

    Returns (transitions, then of the kept ones: label index, candidate index, final heading [rad], cost, paper flag).
    Cost (13) of transition label i -> candidate j: prev_cost[i] + length_w * speed [m/s] * slot_s [s], minus, per
    branch pair p, lam_w[p] * (eta [m/rad] * wrapped |d alpha| [rad] + |d d| [m]) between row rows_prev[p] of
    prev_alpha, prev_dist and row rows_cur[p] of alpha_c, dist_c; plus penalty_c[j] when penalty_c is not empty.
    Kept: the cheapest transition per (candidate, heading bin) (bin floor((final heading + pi) * bin_scale) mod n_bins)
    and the cheapest per candidate among those from paper labels; ties go to the first transition in
    :func:`cone_pairs`' order, and a key with a NaN cost keeps none (numpy's ``minimum.at`` semantics). When more
    than ``beam`` are kept: the ``beam`` cheapest (stable order) and every paper one. Kept ones come out in
    transition order.

    The candidates are dealt to ``parts`` searches by cell column (:func:`_relax_part`), run in parallel; they
    touch disjoint keys, so the result does not depend on ``parts``.
    """
    n_l, n_c = len(px), len(cx)
    if n_c == 0 or n_l == 0:
        return 0, np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64), np.empty(0), np.empty(0), \
            np.empty(0, dtype=np.bool_)
    cell = reach / 4.0
    buckets = _buckets(cx, cy, cell)
    half_cone = math.atan(tan_cut)
    n_keys = n_c * n_bins
    key_i, key_cost, key_heading, key_nan = _winners(n_keys)  # per key: candidate * n_bins + heading bin
    pap_i, pap_cost, pap_heading, pap_nan = _winners(n_c)  # the paper DP's, per candidate
    counts = np.empty(parts, dtype=np.int64)
    for part in numba.prange(parts):
        counts[part] = _relax_part(part, parts, px, py, ph, prev_cost, prev_paper, prev_alpha, prev_dist, alpha_c,
                                   dist_c, rows_prev, rows_cur, lam_w, eta, length_w, slot_s, penalty_c, n_bins,
                                   bin_scale, buckets, cell, half_cone, tan_cut, reach, tan_half, v_min, v_max,
                                   w_max, v_step, tau_grid, inv_c_grid, key_i, key_cost, key_heading, key_nan,
                                   pap_i, pap_cost, pap_heading, pap_nan)
    return (counts.sum(),) + _kept(buckets[4], key_i, key_cost, key_heading, key_nan, pap_i, pap_cost, pap_heading,
                                   pap_nan, n_bins, beam)


# The same stage without numba's threads (its prange a plain range), for callers off the main thread: where
# neither TBB nor OpenMP is installed numba's threads are its workqueue layer, which aborts the process when two
# threads launch parallel work at once. Not cached: its cache entry would share the name of relax_stage's.
relax_stage_one_thread = numba.njit(nogil=True)(relax_stage.py_func)


@numba.njit(cache=True, nogil=True)
def _winners(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Empty winners of :func:`_relax_part`, n of them: label (-1: none yet), cost, heading [rad], NaN seen."""
    return np.full(n, -1, dtype=np.int64), np.empty(n), np.empty(n), np.zeros(n, dtype=np.bool_)


@numba.njit(cache=True, nogil=True)
def _kept(order: np.ndarray, key_i: np.ndarray, key_cost: np.ndarray, key_heading: np.ndarray, key_nan: np.ndarray,
          pap_i: np.ndarray, pap_cost: np.ndarray, pap_heading: np.ndarray, pap_nan: np.ndarray, n_bins: int,
          beam: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`relax_stage`'s kept transitions: label, candidate, heading [rad], cost, paper flag, in transition order.

    A label's transitions come in the order of their candidates' positions in the buckets' ``order``, so a
    transition's place is (label, position).
    """
    n_keys, n_c = len(key_i), len(pap_i)
    position = np.empty(n_c, dtype=np.int64)
    position[order] = np.arange(n_c)
    n_kept = 0
    for k in range(n_keys):
        if key_i[k] >= 0 and not key_nan[k]:
            n_kept += 1
    for j in range(n_c):
        if pap_i[j] >= 0 and not pap_nan[j]:
            n_kept += 1
    t_all = np.empty(n_kept, dtype=np.int64)
    i_all, j_all = np.empty(n_kept, dtype=np.int64), np.empty(n_kept, dtype=np.int64)
    h_all, c_all, paper_all = np.empty(n_kept), np.empty(n_kept), np.zeros(n_kept, dtype=np.bool_)
    e = 0
    for k in range(n_keys):
        if key_i[k] >= 0 and not key_nan[k]:
            j = k // n_bins
            t_all[e], i_all[e], j_all[e], h_all[e], c_all[e] = key_i[k] * n_c + position[j], key_i[k], j, \
                key_heading[k], key_cost[k]
            e += 1
    for j in range(n_c):
        if pap_i[j] >= 0 and not pap_nan[j]:
            t_all[e], i_all[e], j_all[e], h_all[e], c_all[e], paper_all[e] = pap_i[j] * n_c + position[j], \
                pap_i[j], j, pap_heading[j], pap_cost[j], True
            e += 1
    by_t = np.argsort(t_all, kind="mergesort")
    unique = np.ones(n_kept, dtype=np.bool_)  # a transition kept twice (both winners) is one label, a paper one
    for r in range(1, n_kept):
        if t_all[by_t[r]] == t_all[by_t[r - 1]]:
            unique[r] = False
            paper_all[by_t[r - 1]] = paper_all[by_t[r - 1]] or paper_all[by_t[r]]
    chosen = by_t[unique]
    if len(chosen) > beam:
        order = np.argsort(c_all[chosen], kind="mergesort")
        cut = paper_all[chosen]
        cut[order[:beam]] = True
        chosen = chosen[cut]
    return i_all[chosen], j_all[chosen], h_all[chosen], c_all[chosen], paper_all[chosen]
