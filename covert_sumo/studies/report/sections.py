"""The report's sections in Markdown: each paper claim's table, the comparison that decides it and its verdict.

Each ``section_*`` function returns (Markdown lines, claims) where a claim is (name, verdict,
detail); verdicts are computed from the numbers of :mod:`covert_sumo.studies.report.analysis`,
never typed in.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from covert_sumo.results.schema import WIND_TABLES_MD
from covert_sumo.studies.plots import batch_figures, load_run
from covert_sumo.studies.report._format import _ci, _f, _text
from covert_sumo.studies.report.analysis import (
    COMPARABLE,
    IN_ZONE_TARGET,
    PAPER_FIG8,
    PAPER_TABLE_II,
    PLANNING_TARGET,
    PROPOSED,
    SPEED_BANDS_MPS,
    SWING_AHEAD_SLOTS,
    TURN_RATE,
    TURN_WINDOW,
    Batch,
    in_zone_by_zone_speed,
    meets_targets,
    monotone,
    planning_before_swing,
    pooled_shares,
    record_mean,
    target_speed,
    tracked_slots,
    turn_split,
)
from covert_sumo.studies.terrain_study import markdown

Claim = tuple[str, str, str]  # (paper's claim, verdict, detail)


def _figures(batch: Batch, report_dir: Path) -> list[str]:
    lines = []
    try:
        paths = batch_figures(batch.folder)
    except Exception as exc:  # noqa: BLE001 - a figure that cannot be drawn is reported, not fatal
        return [f"(figures not drawn: {type(exc).__name__}: {exc})"]
    for p in paths:
        rel = os.path.relpath(Path(p).resolve(), report_dir)
        lines.append(f"![{batch.manifest['name']} {p.stem}]({rel})")
    return lines


def section_fig6(b: Batch | None, report_dir: Path) -> tuple[list[str], list[Claim]]:
    """Table II / Fig. 6: disguise against λ on Road 1, against the paper's table."""
    claims: list[Claim] = []
    out = ["## Table II / Fig. 6: disguise against λ (Road 1, 90 slots)", ""]
    if b is None:
        out += ["Not measured: run `covert-sumo batch scenarios/paper-fig6.toml`.", ""]
        claims.append(("Larger λ → larger ν, |α̇|, |ḋ| (Table II, Fig. 6)", "not measured", ""))
        return out, claims
    out += [b.status_line(), "",
            "Ours: `heading` DP, perfect prediction, means over the slots after the approach phase "
            "(δ = 1 s, so per slot = per second). Paper: Table II.", "",
            "| λ | ν (m/s) | \\|Δα\\| (rad/slot) | \\|Δd\\| (m/slot) | κ | in zone | paper ν | paper \\|α̇\\| "
            "| paper \\|ḋ\\| |",
            "|---|---|---|---|---|---|---|---|---|"]
    lams = sorted(float(v) for v in b.values("lambda"))
    for lam in lams:
        rec = b.find(**{"lambda": lam})
        paper = PAPER_TABLE_II.get(lam)
        p = [f"{paper[0]:.2f}", f"{paper[1]:.3f}", f"{paper[2]:.2f}"] if paper else ["", "", ""]
        out.append(f"| {_text(lam)} | {_ci(rec, 'mean_speed')} | {_ci(rec, 'mean_abs_dalpha', 3)} | "
                   f"{_ci(rec, 'mean_abs_dd')} | {_ci(rec, 'mean_disguise')} | {_ci(rec, 'in_zone_share', 1, 100)} % | "
                   + " | ".join(p) + " |")
    out.append("")
    metrics = (("mean_speed", "ν"), ("mean_abs_dalpha", "|Δα|"), ("mean_abs_dd", "|Δd|"))
    paper_lams = [lam for lam in lams if lam in PAPER_TABLE_II]
    series = {m: [record_mean(b.find(**{"lambda": lam}), m) for lam in lams] for m, _ in metrics}
    on_paper = {m: [record_mean(b.find(**{"lambda": lam}), m) for lam in paper_lams] for m, _ in metrics}
    holds_paper = all(monotone(v) for v in on_paper.values()) if len(paper_lams) >= 2 else False
    holds_all = all(monotone(v) for v in series.values())
    # where does the curve stop rising? first lambda after which nu changes by < 5 %
    knee = None
    nu = series["mean_speed"]
    for i in range(1, len(lams)):
        if all(abs(nu[j] - nu[i]) <= 0.05 * max(abs(nu[i]), 1e-9) for j in range(i, len(lams))):
            knee = lams[i]
            break
    ratio = {m: (on_paper[m][-1] / PAPER_TABLE_II[paper_lams[-1]][i]) if paper_lams else math.nan
             for i, (m, _) in enumerate(metrics)}
    detail = (f"Ours over λ = {', '.join(_text(x) for x in lams)}: "
              f"ν = {', '.join(_f(v) for v in series['mean_speed'])} m/s; "
              f"|Δd| = {', '.join(_f(v) for v in series['mean_abs_dd'])} m/slot; "
              f"|Δα| = {', '.join(_f(v, 3) for v in series['mean_abs_dalpha'])} rad/slot. ")
    if knee is not None:
        detail += (f"ν is within 5 % of its final value from λ = {_text(knee)} on: above that the disguise term "
                   "dominates the length term and the DP already flies about the largest disguise the manoeuvre limits "
                   "allow. ")
    if paper_lams:
        detail += (f"At λ = {_text(paper_lams[-1])} ours are {ratio['mean_speed']:.1f}× (ν), "
                   f"{ratio['mean_abs_dalpha']:.1f}× (|Δα|) and {ratio['mean_abs_dd']:.1f}× (|Δd|) the paper's: "
                   "with dense "
                   "candidates (grid + motion primitives) and exact headings our DP finds far more disguise than the "
                   "paper's coarse position-only DP, so it saturates early.")
    verdict = ("holds" if holds_all else
               "holds on the paper's λ = 5–15" if holds_paper else
               "holds only at small λ (saturates)" if monotone(series["mean_speed"][:3]) else "does not hold")
    claims.append(("Larger λ → larger ν, |α̇|, |ḋ| (Table II, Fig. 6)", verdict, detail))
    out += [f"**Claim: larger λ → larger ν, |α̇|, |ḋ|. Verdict: {verdict}.** {detail}", ""]
    out += _figures(b, report_dir) + [""]
    return out, claims


def section_fig8(b: Batch | None, report_dir: Path, planners: Batch | None = None
                  ) -> tuple[list[str], list[Claim]]:
    """Fig. 8: the proposed planner against the random benchmark on Roads 1-3."""
    claims: list[Claim] = []
    out = ["## Fig. 8: proposed vs random benchmark (Roads 1–3, 60/90/120 slots, λ = 10, 100 seeds)", ""]
    names = ("Faster target → larger ν and disguise (Fig. 8)", "Curvier road → larger ν and disguise (Fig. 8)",
             "Proposed vs random: comparable disguise (Fig. 8a)", "Proposed vs random: lower average speed (Fig. 8b)",
             "Proposed vs random: lower objective (Fig. 8c)", "Values at λ = 10: κ ≈ 6.5–8.5, ν ≈ 7–11 m/s, "
             "objective ≈ −55…−75 per slot")
    if b is None:
        out += ["Not measured: run `covert-sumo batch scenarios/paper-fig8.toml`.", ""]
        claims += [(n, "not measured", "") for n in names]
        return out, claims
    out += [b.status_line() + f". Full table (also |Δα|, |Δd|, energy, recoveries, planner time): "
            f"[`aggregate.md`]({os.path.relpath((b.folder / 'aggregate.md').resolve(), report_dir)}).", ""]
    if not b.complete:
        out += [f"**Incomplete batch: {b.total - b.done} runs not finished; the numbers below cover the finished runs "
                "only.**", ""]
    roads = b.values("road")
    slots = sorted(b.values("slots"))
    out += ["Mean ± 95 % CI over the seeds (the proposed `heading` DP is deterministic on a fixed road: its 100 seeds "
            "repeat one mission, CI 0). Means over the slots after the approach phase.", "",
            "| road | slots | target (m/s) | κ proposed | κ random | ν proposed (m/s) | ν random (m/s) "
            "| objective proposed | objective random | in zone proposed | in zone random |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for road in roads:
        for n in slots:
            p, r = b.find(road=road, slots=n, planner=PROPOSED), b.find(road=road, slots=n, planner="random")
            speed = target_speed(b, road, n)
            out.append(f"| {road} | {n} | {_f(speed)} | {_ci(p, 'mean_disguise')} | {_ci(r, 'mean_disguise')} | "
                       f"{_ci(p, 'mean_speed')} | {_ci(r, 'mean_speed')} | {_ci(p, 'mean_objective', 1)} | "
                       f"{_ci(r, 'mean_objective', 1)} | {_ci(p, 'in_zone_share', 1, 100)} % | "
                       f"{_ci(r, 'in_zone_share', 1, 100)} % |")
    out += ["", "Paper (Fig. 8, read from the bar charts; SPEC §7): disguise ≈ 6.5–8.5, average speed ≈ 7–11 m/s, "
            "objective ≈ −55…−75 per slot, for both methods.", ""]

    def trend_count(planner: str, metric: str, over: str) -> tuple[int, int, list[str]]:
        hits, total, notes = 0, 0, []
        if over == "speed":  # fewer slots = faster target: values should fall as slots grow
            for road in roads:
                vals = [record_mean(b.find(road=road, slots=n, planner=planner), metric) for n in slots]
                total += 1
                ok = monotone(vals, increasing=False)
                hits += ok
                notes.append(f"{road}: " + " > ".join(_f(v) for v in vals) + ("" if ok else " ✗"))
        else:
            for n in slots:
                vals = [record_mean(b.find(road=road, slots=n, planner=planner), metric) for road in roads]
                total += 1
                ok = monotone(vals)
                hits += ok
                notes.append(f"{n} slots: " + " < ".join(_f(v) for v in vals) + ("" if ok else " ✗"))
        return hits, total, notes

    for over, name in (("speed", names[0]), ("curvature", names[1])):
        parts, verdict_bits = [], []
        for planner in (PROPOSED, "random"):
            for metric, label in (("mean_speed", "ν"), ("mean_disguise", "κ")):
                hits, total, notes = trend_count(planner, metric, over)
                verdict_bits.append(hits == total)
                parts.append(f"{planner} {label} ({hits}/{total}: {'; '.join(notes)})")
        proposed_ok = all(verdict_bits[:2])
        random_ok = all(verdict_bits[2:])
        verdict = ("holds" if proposed_ok and random_ok else "holds for the proposed method" if proposed_ok else
                   "holds for the random benchmark only" if random_ok else "partly" if any(verdict_bits) else
                   "does not hold")
        detail = ("Ordered " + ("from 60 to 120 slots (faster target first)" if over == "speed" else
                                "Road 1 → Road 2 → Road 3") + ": " + "; ".join(parts) + ".")
        claims.append((name, verdict, detail))

    def versus(metric: str, test: Any) -> tuple[int, int, list[str]]:
        hits, total, notes = 0, 0, []
        for road in roads:
            for n in slots:
                p, r = b.find(road=road, slots=n, planner=PROPOSED), b.find(road=road, slots=n, planner="random")
                if not (p and r):
                    continue
                total += 1
                ok = test(record_mean(p, metric), record_mean(r, metric))
                hits += ok
                notes.append(f"{road}/{n}: {_f(record_mean(p, metric))} vs {_f(record_mean(r, metric))}")
        return hits, total, notes

    hits, total, notes = versus("mean_disguise", lambda p, r: abs(p - r) <= COMPARABLE * abs(r))
    higher, _, _ = versus("mean_disguise", lambda p, r: p > r)
    ratios = [record_mean(b.find(road=road, slots=n, planner=PROPOSED), "mean_disguise") /
              record_mean(b.find(road=road, slots=n, planner="random"), "mean_disguise")
              for road in roads for n in slots
              if b.find(road=road, slots=n, planner=PROPOSED) and b.find(road=road, slots=n, planner="random")]
    verdict = ("holds" if hits == total else "does not hold: ours is higher" if higher == total else
               "partly" if hits else "does not hold")
    claims.append((names[2], verdict, f"Within ±{COMPARABLE:.0%} of the random benchmark in {hits}/{total} "
                   f"configurations; proposed/random κ ratio {min(ratios):.2f}–{max(ratios):.2f}. "
                   f"({'; '.join(notes)})" if ratios else "no data"))
    hits, total, notes = versus("mean_speed", lambda p, r: p < r)
    verdict = "holds" if hits == total else "does not hold" if hits == 0 else "partly"
    claims.append((names[3], verdict, f"Proposed ν below random in {hits}/{total} configurations ({'; '.join(notes)}). "
                   "At λ = 10 the disguise term outweighs the length term about 10:1 in our DP, which then flies fast "
                   "to change d and α; the random benchmark's waypoints are uniform in the zone and need less speed."))
    hits, total, notes = versus("mean_objective", lambda p, r: p < r)
    verdict = "holds" if hits == total else "does not hold" if hits == 0 else "partly"
    claims.append((names[4], verdict, f"Proposed objective below random in {hits}/{total} configurations "
                   f"({'; '.join(notes)}); the proposed method minimises exactly this objective."))
    ranges = []
    for planner in (PROPOSED, "random"):
        bits = []
        for metric, label in (("mean_disguise", "κ"), ("mean_speed", "ν"), ("mean_objective", "objective")):
            vals = [record_mean(b.find(road=road, slots=n, planner=planner), metric) for road in roads for n in slots]
            vals = [v for v in vals if math.isfinite(v)]
            lo, hi = PAPER_FIG8[metric]
            inside = sum(lo <= v <= hi for v in vals)
            bits.append(f"{label} {_f(min(vals), 1)}…{_f(max(vals), 1)} ({inside}/{len(vals)} in the paper's "
                        f"{lo:g}…{hi:g})" if vals else f"{label} n/a")
        ranges.append(f"{planner}: " + ", ".join(bits))
    def share_in(planner: str) -> float:
        hits = [PAPER_FIG8[m][0] <= record_mean(b.find(road=road, slots=n, planner=planner), m) <= PAPER_FIG8[m][1]
                for m in PAPER_FIG8 for road in roads for n in slots if b.find(road=road, slots=n, planner=planner)]
        return sum(hits) / len(hits) if hits else math.nan

    prop_in, rand_in = share_in(PROPOSED), share_in("random")
    verdict = ("holds" if prop_in == 1 and rand_in == 1 else
               f"does not hold for the proposed method ({prop_in:.0%} of its values in range); the random benchmark "
               f"is closer ({rand_in:.0%} in range)" if rand_in > prop_in else
               f"does not hold ({prop_in:.0%} / {rand_in:.0%} of proposed / random values in range)")
    evidence = ""
    if planners is not None:
        pk = [(road, record_mean(planners.find(road=road, planner="paper", **{"lambda": 10}), "mean_disguise"),
               record_mean(planners.find(road=road, planner="paper", **{"lambda": 10}), "mean_speed"))
              for road in roads]
        pk = [x for x in pk if math.isfinite(x[1])]
        if pk:
            evidence = (" The paper-faithful position-only DP (`planner = \"paper\"`, same candidates, batch "
                        "`planners`, 90 slots) gets κ " + ", ".join(f"{_f(k)}" for _, k, _v in pk) + " and ν "
                        + ", ".join(f"{_f(v)}" for _, _k, v in pk) + f" m/s on {', '.join(r for r, _, _ in pk)} at "
                        "λ = 10, much nearer the paper's values.")
    claims.append((names[5], verdict, "; ".join(ranges) + ". Likely reason: the proposed `heading` DP searches a "
                   "dense candidate set (polar grid + motion primitives, heading bins, look-ahead stages) with exact "
                   "headings and finds about twice the disguise the paper reports, flying faster to get it; our random "
                   "benchmark follows the paper's definition and lands nearer the paper's values." + evidence))
    for name, verdict, detail in claims:
        out += [f"**Claim: {name}. Verdict: {verdict}.** {detail}", ""]
    out += _figures(b, report_dir) + [""]
    return out, claims


def section_turns(b: Batch | None, report_dir: Path, title: str, claim: str, key: str
                   ) -> tuple[list[str], list[Claim]]:
    """Figs. 9-11: κ at the target's turns and elsewhere, per road or route."""
    out = [title, ""]
    if b is None:
        out += [f"Not measured: run `covert-sumo batch scenarios/{'turns' if key == 'road' else 'real-roads'}.toml`.",
                ""]
        return out, [(claim, "not measured", "")]
    out += [b.status_line(), "",
            f"Turn slots: the target's heading changes by more than {TURN_RATE} rad in a slot, ±{TURN_WINDOW} slots. "
            "κ and in-zone share over the tracked slots (after the approach).", "",
            f"| {key} | planner | runs | κ | ν (m/s) | in zone | out of zone: physics / planning | κ at turns "
            "| κ elsewhere | in zone at turns |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    ratios = []
    for place in b.values(key):
        for planner in b.values("planner"):
            rec = b.find(**{key: place, "planner": planner})
            if rec is None:
                continue
            kt, ko, nt, _no, zt, _zo = turn_split(b, **{key: place, "planner": planner})
            rows = b.finished_rows(**{key: place, "planner": planner})
            phys = np.mean([r["metrics"].get("out_of_zone_physics", 0) for r in rows]) if rows else math.nan
            plan = np.mean([r["metrics"].get("out_of_zone_planning", 0) for r in rows]) if rows else math.nan
            if planner == PROPOSED and math.isfinite(kt) and math.isfinite(ko) and ko > 0:
                ratios.append((place, kt / ko))
            out.append(f"| {_text(place)} | {planner} | {rec['done']} | {_ci(rec, 'mean_disguise')} | "
                       f"{_ci(rec, 'mean_speed')} | {_ci(rec, 'in_zone_share', 1, 100)} % | "
                       f"{_f(phys, 1)} / {_f(plan, 1)} | "
                       f"{_f(kt)} ({nt} slots) | {_f(ko)} | {_f(100 * zt, 1)} % |")
    out.append("")
    if ratios:
        lo, hi = min(r for _, r in ratios), max(r for _, r in ratios)
        consistent = all(0.67 <= r <= 1.5 for _, r in ratios)
        verdict = "holds" if consistent else "partly" if any(0.67 <= r <= 1.5 for _, r in ratios) else "does not hold"
        within = sum(0.67 <= r <= 1.5 for _, r in ratios)
        rows = b.finished_rows(planner=PROPOSED)
        phys = sum(int(r["metrics"].get("out_of_zone_physics", 0)) for r in rows)
        plan = sum(int(r["metrics"].get("out_of_zone_planning", 0)) for r in rows)
        tracked = sum(int(r["metrics"].get("slots", 0)) - int(r["metrics"].get("approach_slots", 0)) for r in rows)
        detail = (f"Proposed method, κ at turns / κ elsewhere: {lo:.2f}–{hi:.2f} "
                  f"({', '.join(f'{_text(p)} {r:.2f}' for p, r in ratios)}); within a factor 1.5 either way (our "
                  f"reading of 'consistent') on {within}/{len(ratios)}. "
                  + ("κ is higher at turns: the zone is defined by the target's heading, so a turn swings it and "
                     "changes α. " if lo > 1.0 else "")
                  + f"Out of zone after the approach: {phys} physics slots (the zone centre outran Vmax) and {plan} "
                  f"planning/prediction slots over {tracked} tracked slots of the proposed method's runs.")
    else:
        verdict, detail = "not measured", "no proposed-method run finished"
    out += [f"**Claim: {claim}. Verdict: {verdict}.** {detail}", ""]
    out += _figures(b, report_dir) + [""]
    return out, [(claim, verdict, detail)]


def section_planners(b: Batch | None, report_dir: Path) -> tuple[list[str], list[Claim]]:
    """Compare the paper's position-only DP with the exact-heading DP on the same instances."""
    out = ["## `paper` (position-only) vs `heading` DP on the same instances", ""]
    claim = "Exact-heading DP never worse than the paper's position-only DP (this project, SPEC §5)"
    if b is None:
        out += ["Not measured: run `covert-sumo batch scenarios/planners.toml`.", ""]
        return out, [(claim, "not measured", "")]
    out += [b.status_line(), "",
            "Same road, λ and candidate configuration; one mission each (both deterministic). Gap = heading − paper "
            "mission objective per slot (negative: heading better). Mission-level: after the first replan the two "
            "UAVs are in different states, so this is the closed-loop effect, not a per-replan DP gap.", "",
            "| road | λ | objective paper | objective heading | gap | κ paper | κ heading | in zone paper | in zone "
            "heading | recovery replans paper / heading | planner ms paper / heading |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    gaps = []
    for road in b.values("road"):
        for lam in b.values("lambda"):
            p, h = b.find(road=road, planner="paper", **{"lambda": lam}), b.find(road=road, planner="heading",
                                                                                   **{"lambda": lam})
            if not (p and h):
                continue
            gap = record_mean(h, "mean_objective") - record_mean(p, "mean_objective")
            gaps.append(gap)
            out.append(f"| {road} | {_text(lam)} | {_f(record_mean(p, 'mean_objective'), 1)} "
                       f"| {_f(record_mean(h, 'mean_objective'), 1)} "
                       f"| {_f(gap, 1)} | {_f(record_mean(p, 'mean_disguise'))} "
                       f"| {_f(record_mean(h, 'mean_disguise'))} | "
                       f"{_f(100 * record_mean(p, 'in_zone_share'), 1)} % "
                       f"| {_f(100 * record_mean(h, 'in_zone_share'), 1)} % | "
                       f"{_f(record_mean(p, 'recovery_replans'), 0)} / {_f(record_mean(h, 'recovery_replans'), 0)} | "
                       f"{_f(record_mean(p, 'planner_ms_median'), 0)} / {_f(record_mean(h, 'planner_ms_median'), 0)} |")
    out.append("")
    if gaps:
        better = sum(g <= 1e-9 for g in gaps)
        verdict = "holds" if better == len(gaps) else "partly"
        detail = (f"heading's mission objective is at most the paper DP's in {better}/{len(gaps)} instances "
                  f"(gap {min(gaps):.1f} … {max(gaps):.1f} per slot). Per replan the heading DP is never worse on "
                  "identical candidates (tests/test_planners.py); over a mission the trajectories diverge.")
    else:
        verdict, detail = "not measured", ""
    out += [f"**{claim}. Verdict: {verdict}.** {detail}", ""]
    out += _figures(b, report_dir) + [""]
    return out, [(claim, verdict, detail)]


OUTRUN_ROUTE = "west-oakland-3"  # its target drives faster than Vmax: out of zone whatever the prediction


def section_seeds(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return the six known routes x seeds: pooled in-zone share, physics/planning shares, runs meeting both targets."""
    out = ["## Co-simulation over seeds: the six known routes, SUMO seeds 1–10", ""]
    if b is None:
        return out + ["Not measured: run `covert-sumo batch scenarios/co-sim-seeds.toml`.", ""], []
    out += [b.status_line(), "",
            f"Per run the targets are ≥ {100 * IN_ZONE_TARGET:.0f} % of the slots after the approach in zone and "
            f"≤ {100 * PLANNING_TARGET:.0f} % of them out of zone for planning/prediction. Pooled over the runs: in "
            "zone, physics / planning as shares of the tracked slots, and the runs meeting both targets. 'Before a "
            f"swing': planning slots of out-of-zone stretches that start at most {SWING_AHEAD_SLOTS} slots before the "
            "zone moves faster than Vmax (the metric looks back only, so it counts them as planning); 'if physics': "
            "the runs meeting both targets if those were counted as physics.", "",
            "| route | predictor | runs | in zone | physics / planning | runs meeting both | planning slots | "
            "before a swing | runs meeting, if physics |", "|---|---|---|---|---|---|---|---|---|"]
    settings: list[tuple[str, dict[str, Any], str]] = [  # (predictor, labels that tell its runs apart, row label)
        ("route-aware", {"prediction_signal_timing": False}, "route-aware (driver)"),
        ("route-aware", {"prediction_signal_timing": True}, "route-aware + signal timing"),
        ("oracle", {}, "oracle"),
        ("road-network", {"prediction.mixture": True}, "road-network (route hidden), every branch"),
        ("road-network", {"prediction.mixture": False}, "road-network (route hidden), heaviest branch only"),
        ("constant-velocity", {}, "constant velocity (no map)")]
    for predictor, wanted, label in settings:
        totals = [0, 0, 0, 0, 0, 0, 0, 0]  # runs, tracked, inside, physics, planning, meeting, before, if-physics
        outrun = [0] * 8  # the same for the route whose target outruns Vmax (its own row, and left out of 'five')
        routes = b.values("route")
        for route in [*routes, None, *([""] if OUTRUN_ROUTE in routes else [])]:
            if route is None:
                rows_t = totals
                name = "**all**"
            elif route == "":
                rows_t = [a - v for a, v in zip(totals, outrun, strict=True)]
                name = f"**all but {OUTRUN_ROUTE}**"
            else:
                runs = b.finished_rows(route=route, predictor=predictor, **wanted)
                if not runs:
                    continue
                rows_t = [0] * 8
                for r in runs:
                    m = r["metrics"]
                    run = load_run(b.folder / "runs" / r["key"])
                    before = planning_before_swing(run.steps, run.v_max)
                    values = (1, tracked_slots(m), round(float(m["in_zone_share"]) * tracked_slots(m)),
                              int(m["out_of_zone_physics"]), int(m["out_of_zone_planning"]), int(meets_targets(m)),
                              before,
                              int(meets_targets(m, int(m["out_of_zone_planning"]) - before)))
                    rows_t = [a + v for a, v in zip(rows_t, values, strict=False)]
                totals = [a + v for a, v in zip(totals, rows_t, strict=False)]
                if route == OUTRUN_ROUTE:
                    outrun = rows_t
                name = str(route)
            n, tracked, inside, phys, plan, meeting, before, if_phys = rows_t
            if n == 0:
                continue
            out.append(f"| {name} | {label} | {n} | {100 * inside / tracked:.1f} % | {100 * phys / tracked:.1f} % / "
                       f"{100 * plan / tracked:.1f} % | {meeting} | {plan} | {before} | {if_phys} |")
    return out + [""], []


JUNCTION_NETS = {"four_way.net.xml": "four-way", "four_way_tls.net.xml": "four-way, traffic light",
                 "t_intersection.net.xml": "T (from the stem)"}
JUNCTION_TURNS = {"W2C,C2N": "left", "W2C,C2E": "straight", "W2C,C2S": "right", "N2C,C2E": "left",
                  "N2C,C2W": "right"}  # the routes of scenarios/junctions.toml by the turn they make
JUNCTION_PREDICTORS = (  # (label, run labels) in table order
    ("route-aware (route known)", {"predictor": "route-aware"}),
    ("road-network, every branch", {"predictor": "road-network", "prediction.mixture": True,
                                    "prediction.blinker_weight": 4.0}),
    ("road-network, heaviest branch only", {"predictor": "road-network", "prediction.mixture": False,
                                            "prediction.blinker_weight": 4.0}),
    ("road-network, blinkers ignored", {"predictor": "road-network", "prediction.mixture": True,
                                        "prediction.blinker_weight": 1.0}),
    ("road-network, blinkers ignored, heaviest only", {"predictor": "road-network", "prediction.mixture": False,
                                                       "prediction.blinker_weight": 1.0}),
    ("constant velocity (no map)", {"predictor": "constant-velocity"}),
)


def section_junctions(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return the synthetic junctions per turn: in zone, physics/planning, runs meeting both, per predictor."""
    out = ["## The route hidden at a junction: synthetic four-way and T, each turn direction", ""]
    if b is None:
        return out + ["Not measured: run `covert-sumo batch scenarios/junctions.toml`.", ""], []
    out += [b.status_line(), "",
            "SUMO's default car through one junction (400 m arms; `scenarios/junctions.toml`), seeds pooled. "
            "'Every branch': the planner keeps the UAV in the zones of every kept branch where they overlap "
            "(`covert_sumo.zones.BranchZone`); 'heaviest only': the most probable branch is handed to the planner "
            "as one route. 'Blinkers ignored': `prediction.blinker_weight = 1`, as for a car that does not signal. "
            "In zone, physics / planning as shares of the tracked slots; runs meeting both targets (≥ "
            f"{100 * IN_ZONE_TARGET:.0f} % in zone, ≤ {100 * PLANNING_TARGET:.0f} % planning); 'true branch': the "
            "mean weight the prediction gave the branch the car then took.", "",
            "| junction | turn | predictor | runs | in zone | physics / planning | runs meeting both | true branch |",
            "|---|---|---|---|---|---|---|---|"]
    def row(junction: str, turn: str, label: str, runs: list[dict[str, Any]]) -> str:
        ms = [r["metrics"] for r in runs]
        weights = [float(m["true_branch_weight_mean"]) for m in ms if m.get("true_branch_weight_mean") is not None]
        true = f"{np.mean(weights):.2f}" if weights else "–"
        return f"| {junction} | {turn} | {label} | {len(runs)} | {pooled_shares(ms)} | {true} |"

    for net in b.values("net"):
        net_name = JUNCTION_NETS.get(Path(str(net)).name, str(net))
        for route in b.values("route"):
            for label, wanted in JUNCTION_PREDICTORS:
                runs = b.finished_rows(net=net, route=route, **wanted)
                if runs:
                    out.append(row(net_name, JUNCTION_TURNS.get(str(route), str(route)), label, runs))
    for label, wanted in JUNCTION_PREDICTORS:  # pooled over every junction and turn
        runs = b.finished_rows(**wanted)
        if runs:
            out.append(row("**all**", "every turn", label, runs))
    return out + [""], []


CITY_PLANNERS = ((PROPOSED, "heading DP (proposed)"), ("follow-me", "Follow-Me"))  # scenarios/city-sample.toml


def section_city_sample(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return the seeded auto routes per city and planner: in zone, physics/planning, κ, runs meeting both targets."""
    out = ["## Routes nobody picked: 20 seeded auto routes per city", ""]
    if b is None:
        return out + ["Not measured: run `covert-sumo batch scenarios/city-sample.toml`.", ""], []
    out += [b.status_line(), "",
            "Each seed draws its own `--route auto` route (600–1500 m, a turn > 60° at an intersection, none > "
            "150°, no lane faster than the UAV's Vmax; `covert-sumo routes networks/X.osm.gz` lists them) and "
            "drives SUMO's default car on it; route-aware predictor, λ = 5. In zone, physics / planning as shares "
            "of the tracked slots (pooled), κ the mean of the runs' means after the approach, and the runs meeting "
            f"both targets (≥ {100 * IN_ZONE_TARGET:.0f} % in zone, ≤ {100 * PLANNING_TARGET:.0f} % planning).", "",
            "| city | planner | runs | distinct routes | in zone | physics / planning | runs meeting both | κ |",
            "|---|---|---|---|---|---|---|---|"]
    for osm in b.values("osm"):
        city = Path(str(osm)).name.split(".")[0]
        for planner, label in CITY_PLANNERS:
            runs = b.finished_rows(osm=osm, planner=planner)
            if not runs:
                continue
            ms = [r["metrics"] for r in runs]
            routes = len({tuple(m.get("route") or ()) for m in ms})
            kappa = float(np.mean([float(m["mean_disguise"]) for m in ms]))
            out.append(f"| {city} | {label} | {len(runs)} | {routes} | {pooled_shares(ms)} | {kappa:.1f} |")
    return out + [""], []


VEHICLE_LABELS = (("multicopter", "multicopter (paper's model)"), ("fixed-wing", "fixed-wing"))


def section_vehicles(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return multicopter vs fixed-wing per route: in zone, physics/planning, runs meeting both, κ, energy, speeds."""
    out = ["## Vehicle models: the multicopter against a fixed-wing (route-aware)", ""]
    if b is None:
        return out + ["Not measured: run `covert-sumo batch scenarios/vehicles.toml`.", ""], []
    out += [b.status_line(), "",
            "The six known routes × SUMO seeds 1–10 of the robustness table, the default mission but for the "
            "vehicle (`covert_sumo.vehicles`): the multicopter (0–20 m/s, 1 rad/s, hovers) and the fixed-wing "
            "(12–30 m/s, 0.5 rad/s, never below 12 m/s). In zone, physics / planning as shares of the tracked "
            "slots (pooled; for the fixed-wing, physics includes a zone slower than v_min, which it cannot hold), "
            f"runs meeting both targets (≥ {100 * IN_ZONE_TARGET:.0f} % in zone, ≤ {100 * PLANNING_TARGET:.0f} % "
            "planning), κ the mean of the runs' means, energy the mean per run (each model's own power model), "
            "'zone slower than v_min' and 'target stopped' shares of all slots.", "",
            "| route | vehicle | runs | in zone | physics / planning | runs meeting both | κ | energy | "
            "zone slower than v_min | target stopped |", "|---|---|---|---|---|---|---|---|---|---|"]
    routes = b.values("route")
    for route in [*routes, None]:
        for model, label in VEHICLE_LABELS:
            runs = b.finished_rows(**{"uav.model": model}) if route is None else \
                b.finished_rows(route=route, **{"uav.model": model})
            if not runs:
                continue
            ms = [r["metrics"] for r in runs]
            slots = max(sum(int(m["slots"]) for m in ms), 1)
            slower = sum(int(m.get("zone_slower_than_vmin_slots", 0)) for m in ms)
            stopped = sum(int(m["target_stopped_slots"]) for m in ms)
            kappa = float(np.mean([float(m["mean_disguise"]) for m in ms]))
            energy_kj = float(np.mean([float(m["energy_j"]) for m in ms])) / 1e3
            name = "**all**" if route is None else str(route)
            out.append(f"| {name} | {label} | {len(runs)} | {pooled_shares(ms)} | {kappa:.1f} | {energy_kj:.1f} kJ | "
                       f"{100 * slower / slots:.0f} % | {100 * stopped / slots:.0f} % |")
    bands = [f"{lo:g}–{hi:g} m/s" if math.isfinite(hi) else f"≥ {lo:g} m/s" for lo, hi in SPEED_BANDS_MPS]
    out += ["", "In zone by the zone's speed over the slot (tracked slots of the band, pooled; the target's speed but "
            "at turns):", "", f"| routes | vehicle | {' | '.join(bands)} |", "|---|---|" + "---|" * len(bands)]
    for route in [None, *routes]:
        for model, label in VEHICLE_LABELS:
            wanted = {"uav.model": model} if route is None else {"route": route, "uav.model": model}
            cells = [f"{100 * share:.0f} % ({n})" if n else "–" for n, share in in_zone_by_zone_speed(b, **wanted)]
            out.append(f"| {'**all**' if route is None else route} | {label} | {' | '.join(cells)} |")
    return out + [""], []


WIND_SEEDS_DIR = "wind-seeds"  # <results>/wind-seeds/wind.md: the deciding configurations over seeds 1-10


def section_wind(results: Path) -> tuple[list[str], list[Claim]]:
    """Return the wind study's tables from ``<results>/wind/wind.md`` (``python -m covert_sumo.studies.wind_study``).

    With ``<results>/wind-seeds/wind.md`` (the same study over seeds 1-10, the configurations that decide
    the targets; README, "Flying in wind") its tables follow.
    """
    out = ["## Flying in wind: steady wind, turbulence, the tracking controller and plan margins (route-aware)", ""]
    path = results / "wind" / WIND_TABLES_MD
    try:
        tables = path.read_text(encoding="utf-8").strip()
    except OSError:
        return out + ["Not measured: run `python -m covert_sumo.studies.wind_study`.", ""], []
    out += [f"From `{path}` (the known routes × seeds 1–3; the README's \"Flying in wind\" says what each "
            "configuration is). 'Drop' is in points of in zone against 'tracking, calm', the same controller in "
            "calm air ('exact, calm' is the paper's flight); the issue's targets are a drop of at most 1 point "
            "in steady wind and 2 points in moderate turbulence.", "", tables, ""]
    seeds = results / WIND_SEEDS_DIR / WIND_TABLES_MD
    if seeds.is_file():
        out += [f"Over seeds 1–10, the configurations that decide the targets, from `{seeds}` (the README gives "
                "the command):", "", seeds.read_text(encoding="utf-8").strip(), ""]
    return out, []


def section_terrain(results: Path, report_dir: Path) -> tuple[list[str], list[Claim]]:
    """Return the terrain claim from ``<results>/terrain/terrain.json`` (``covert-sumo terrain``)."""
    claim = "Terrain (Figs. 13–14): keeping the height above the target barely changes |ḋ|, matters for |α̇|"
    title = "## Figs. 13–14: terrain (hill road in SUMO, UAV at sea-level altitude vs height above the target kept)"
    path = results / "terrain" / "terrain.json"
    try:
        study = json.loads(path.read_text(encoding="utf-8"))
        rows = sorted((r for r in study["rows"] if r["hill_m"] > 0 and r["slots_on_hill"] > 0
                       and all(isinstance(r.get(k), (int, float)) for k in ("dd3_change", "dalpha3_change"))),
                      key=lambda r: (str(r.get("seed")), r["hill_m"]))  # a NaN change is null in the JSON
    except (OSError, ValueError, KeyError, TypeError):
        return [title, "", "Not measured: run `covert-sumo terrain`.", ""], [
            (claim, "not measured (run `covert-sumo terrain`)", "")]
    if not rows:
        return [title, "", f"Not measured: no hill in `{path}`.", ""], [
            (claim, "not measured (no hill in the terrain study)", "")]
    dd_more = [r for r in rows if r["dd3_change"] > r["dalpha3_change"]]
    by_seed: dict[Any, list[dict[str, Any]]] = {}
    for r in rows:
        by_seed.setdefault(r.get("seed"), []).append(r)
    growing = all(b["dd3_change"] > a["dd3_change"] and b["dalpha3_change"] > a["dalpha3_change"]
                  for group in by_seed.values() for a, b in zip(group, group[1:], strict=False))
    hills = ", ".join(f"{h:g} m" for h in sorted({r["hill_m"] for r in dd_more}))
    where = f"in {len(dd_more)} of {len(rows)} (hill, seed) studies ({hills} hills)"
    verdict = ("holds" if not dd_more else "partly: height-keeping changes |Δd3| more than |Δα3| " + where
               if len(dd_more) < len(rows) else
               "does not hold with our 3-D definitions: height-keeping changes |Δd3| more than |Δα3| " + where)
    detail = (f"Both changes {'grow' if growing else 'do not all grow'} with the hill's height. The horizontal "
              "track, and with it the paper's horizontal κ, is the same in both modes; the 3-D view (slant distance "
              "d3, the angle α3 the UAV's direction turns through in the target's frame) is what differs.")
    figure = os.path.relpath((results / "terrain" / "terrain.png").resolve(), report_dir)
    out = [title, "",
           f"From `{path}` (seeds {study.get('seeds')}, λ = {study.get('lambda')}); change = mean over the slots "
           "with the target on the hill of |sea-level − kept| / mean kept.", "", markdown(rows),
           f"**{claim}. Verdict: {verdict}.** {detail}", "", f"![terrain]({figure})", ""]
    return out, [(claim, verdict, detail)]
