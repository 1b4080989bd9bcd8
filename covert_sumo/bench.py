"""``covert-sumo bench``: throughput of the one-slot solvers and replan latency of the DP planner.

Measures, in one run on this machine (single process; the DP stage runs on numba's threads, one per core):
transitions per second of the fast batch solver and of the brentq reference, their
ratio, the replan latency (median, p95) of the ``heading`` DP in the default and a
fine configuration, over the replans of a 90-slot mission on the paper's Road 1, and the
default SUMO mission (helsinki-1, seed 1) as it is (``route-aware``) and in the variants of
:data:`SUMO_CASES`: the route hidden (``road-network``, planning under every kept branch), the
fixed-wing vehicle model and 5 % planning margins, each with its median's ratio to the default's; and
the team case: :data:`TEAM_UAVS` UAVs and :data:`TEAM_TARGETS` targets that part on the default mission
(its route and a split, :mod:`covert_sumo.sim.split`), at one altitude and in altitude layers
(:data:`TEAM_CASES`; at one altitude also on one thread), the per-slot wall time of their decisions (the
probes, the assignment, the plans in priority order, :mod:`covert_sumo.team.tracker`) and the mission's
real-time factor.
Prints figures only; nothing here asserts a timing.
"""

from __future__ import annotations

import json
import platform
import time
from typing import Any

import numba
import numpy as np

from . import __version__
from .config import FINE_PLANNER, Disguise, PlannerConfig, UavLimits
from .experiments import synthetic_mission
from .kinematics import solve_slot_reference, solve_slots
from .model import Mission, PlannerChoice, SyntheticRoad, sumo
from .sim.cosim import run_mission
from .versions import describe, software_versions


def _random_transitions(n: int, seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    x, y, h = rng.uniform(-50, 50, n), rng.uniform(-50, 50, n), rng.uniform(-np.pi, np.pi, n)
    dist, bearing = rng.uniform(0, 25, n), h + rng.uniform(-0.75, 0.75, n)
    return x, y, h, x + dist * np.cos(bearing), y + dist * np.sin(bearing)


def solver_throughput(n_fast: int = 1_000_000, n_ref: int = 3_000, repeats: int = 3) -> dict[str, float]:
    """Transitions per second of the fast solver (best of ``repeats``) and of the reference."""
    lim = UavLimits()
    kw = dict(slot_s=lim.slot_s, v_max=lim.v_max, w_max=lim.w_max)
    args = _random_transitions(n_fast, 0)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        solve_slots(*args, **kw)
        best = min(best, time.perf_counter() - t0)
    ref_args = _random_transitions(n_ref, 1)
    t0 = time.perf_counter()
    for i in range(n_ref):
        x, y, heading, x_next, y_next = (float(a[i]) for a in ref_args)
        solve_slot_reference(x, y, heading, x_next, y_next, slot_s=lim.slot_s, v_max=lim.v_max, w_max=lim.w_max)
    ref_s = time.perf_counter() - t0
    fast_rate, ref_rate = n_fast / best, n_ref / ref_s
    return {"fast_transitions_per_s": fast_rate, "reference_transitions_per_s": ref_rate,
            "fast_over_reference": fast_rate / ref_rate}


def replan_latency(config: PlannerConfig, lam: float = Disguise.lam) -> dict[str, float]:
    """Median and p95 planner time [ms] over the replans of a 90-slot Road 1 mission."""
    res = synthetic_mission(Mission(road=SyntheticRoad("road1", 90), planner=PlannerChoice("heading", config),
                                    disguise=Disguise(lam=lam)))
    ms = np.array([d.planner_ms for d in res.decisions if d.replan_reason])
    transitions = [d.plan.diagnostics.transitions for d in res.decisions if d.replan_reason]
    candidates = [max(d.plan.diagnostics.candidates[: config.horizon_slots]) for d in res.decisions if d.replan_reason]
    return {"replans": int(len(ms)), "median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "transitions_per_replan": float(np.mean(transitions)),
            "max_candidates_per_stage": float(np.mean(candidates)),
            "in_zone_share": float(res.summary["in_zone_share"])}  # type: ignore[arg-type]


# The default SUMO mission's variants: the route hidden, the fixed-wing, planning margins (issue 13's 1.2x bound).
SUMO_CASES: dict[str, dict[str, Any]] = {
    "route-aware": {},
    "road-network": {"predictor": "road-network"},
    "fixed-wing": {"uav.model": "fixed-wing"},
    "margins 5 %": {"planner.speed_margin": 0.05, "planner.turn_margin": 0.05, "planner.bearing_margin": 0.05},
}
TEAM_UAVS = 3  # the team case (issue 14): K UAVs ...
TEAM_TARGETS = 2  # ... after M targets that part (the default mission's route and a split)
LAYERS = {"team.layer_spacing_m": 10.0}
# name: (mission values, numba threads of the DP stages: None as they are, one per core)
TEAM_CASES: dict[str, tuple[dict[str, Any], int | None]] = {
    "one altitude": ({}, None), "10 m layers": (LAYERS, None), "one altitude, one thread": ({}, 1)}


def team_latency(values: dict[str, Any], threads: int | None = None, uavs: int = TEAM_UAVS,
                 targets: int = TEAM_TARGETS) -> dict[str, float]:
    """Per-slot wall time [ms] of a team's decisions (probes, assignment, K plans) on the default SUMO mission.

    ``threads``: numba's threads while the mission runs, which the DP stages run on (None: as they are).
    """
    workers = numba.get_num_threads()
    numba.set_num_threads(workers if threads is None else threads)
    try:
        record = run_mission(sumo({"team.uavs": uavs, "team.targets": targets, **values}))
    finally:
        numba.set_num_threads(workers)
    assert record.team is not None
    step_ms = np.array(record.team.step_ms)
    replanned = np.array([any(d[k].replan_reason for d in (r.decisions for r in record.team.results))
                          for k in range(len(step_ms))])
    summary = record.to_summary()
    return {"uavs": uavs, "targets": targets, "slots": int(len(step_ms)), "median_ms": float(np.median(step_ms)),
            "p95_ms": float(np.percentile(step_ms, 95)),
            "replan_slot_median_ms": float(np.median(step_ms[replanned])),
            "real_time_factor": float(summary["real_time_factor"]),  # type: ignore[arg-type]
            "coverage_share": float(summary["coverage_share"])}  # type: ignore[arg-type]


def sumo_latency(values: dict[str, Any]) -> dict[str, float]:
    """Median and p95 planner time [ms] over the replans of the default SUMO mission with ``values`` set."""
    record = run_mission(sumo(values))
    decisions = record.result.decisions
    ms = np.array([d.planner_ms for d in decisions if d.replan_reason])
    return {"replans": int(len(ms)), "median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "branches_mean": float(np.mean([d.prediction.branch_count for d in decisions])),
            "in_zone_share": float(record.result.summary["in_zone_share"])}  # type: ignore[arg-type]


def run_bench(as_json: bool = False) -> int:
    """Run all measurements and print them (text or JSON)."""
    result: dict[str, Any] = {
        "covert_sumo": __version__, "python": platform.python_version(), "numpy": np.__version__,
        "machine": platform.machine(), "versions": software_versions(), "solver": solver_throughput(),
        "replan_default": replan_latency(PlannerConfig()), "replan_fine": replan_latency(FINE_PLANNER),
        "sumo": {name: sumo_latency(values) for name, values in SUMO_CASES.items()},
        "team": {name: team_latency(values, threads) for name, (values, threads) in TEAM_CASES.items()},
        "fine_config": {"grid": f"{FINE_PLANNER.grid_radial}x{FINE_PLANNER.grid_angular}",
                        "heading_bins": FINE_PLANNER.heading_bins, "horizon_slots": FINE_PLANNER.horizon_slots,
                        "lookahead_slots": FINE_PLANNER.lookahead_slots, "beam": FINE_PLANNER.beam},
    }
    if as_json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"covert_sumo {result['covert_sumo']}: {describe(result['versions'])}")
    s = result["solver"]
    print(f"one-slot solver: fast {s['fast_transitions_per_s']:,.0f} transitions/s, "
          f"reference {s['reference_transitions_per_s']:,.0f} transitions/s, ratio {s['fast_over_reference']:,.0f}x")
    for name in ("replan_default", "replan_fine"):
        r = result[name]
        print(f"{name}: median {r['median_ms']:.1f} ms, p95 {r['p95_ms']:.1f} ms over {r['replans']} replans "
              f"({r['transitions_per_replan']:,.0f} transitions/replan, ~{r['max_candidates_per_stage']:.0f} "
              f"candidates/stage, in zone {100 * r['in_zone_share']:.1f} %)")
    print(f"fine config: {result['fine_config']}")
    base = result["sumo"]["route-aware"]
    for name, r in result["sumo"].items():
        print(f"default SUMO mission, {name}: median {r['median_ms']:.1f} ms, p95 {r['p95_ms']:.1f} ms over "
              f"{r['replans']} replans ({r['branches_mean']:.2f} branches per slot, in zone "
              f"{100 * r['in_zone_share']:.1f} %)")
    for name in SUMO_CASES:
        if name != "route-aware":
            print(f"{name} median / default (route-aware) median = "
                  f"{result['sumo'][name]['median_ms'] / base['median_ms']:.2f}")
    for name, t in result["team"].items():
        print(f"team of {t['uavs']} UAVs, {t['targets']} targets on the default SUMO mission, {name}: per slot "
              f"median {t['median_ms']:.1f} ms, p95 {t['p95_ms']:.1f} ms over {t['slots']} slots (median "
              f"{t['replan_slot_median_ms']:.1f} ms over the slots some UAV replans); real-time factor "
              f"{t['real_time_factor']:.1f}, coverage {100 * t['coverage_share']:.1f} %")
    return 0
