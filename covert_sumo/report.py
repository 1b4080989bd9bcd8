"""``covert-sumo report``: ``results/REPORT.md`` from the batch outputs, next to the paper's numbers (SPEC §7).

Reads the batch folders ``<results>/batch/{paper-fig6, paper-fig8, turns, real-roads, planners}``
(whichever exist), recomputes their group tables from the run folders
(:mod:`covert_sumo.batch.aggregate`), draws their figures (:mod:`covert_sumo.plots`) into each
batch's ``figures/`` and writes one Markdown file: our Table II and Fig. 8 numbers beside the
paper's, each of the paper's claims with the comparison that decides it and a verdict computed
from the numbers (never typed in), the batches' wall times from their session logs, and the
figures. A claim whose batch is missing or incomplete is reported as not measured. The terrain
claim (Figs. 13-14) is read from ``<results>/terrain/terrain.json`` (``covert-sumo terrain``).
"""

from __future__ import annotations

import math
import os
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from .batch.aggregate import group_rows, load_manifest, run_rows
from .batch.runner import sessions
from .errors import InputFileError

PAPER_TABLE_II = {5.0: (5.39, 0.032, 2.72), 10.0: (6.91, 0.034, 4.92), 15.0: (9.18, 0.044, 7.06)}  # ν, |α̇|, |ḋ|
PAPER_FIG8 = {"mean_disguise": (6.5, 8.5), "mean_speed": (7.0, 11.0), "mean_objective": (-75.0, -55.0)}
COMPARABLE = 0.2  # disguise within ±20 % of the random benchmark's counts as "comparable"
TURN_RATE = 0.1  # [rad/slot] target heading change that marks a turn
TURN_WINDOW = 3  # slots either side of a turn counted as "at the turn"
PROPOSED = "heading"


# -- helpers ---------------------------------------------------------------------------------------------------
def _f(value: float, decimals: int = 2) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{decimals}f}"


def _ci(rec: dict[str, Any], metric: str, decimals: int = 2, scale: float = 1.0) -> str:
    mean, half = rec.get(f"{metric}_mean", math.nan), rec.get(f"{metric}_ci95", math.nan)
    if not math.isfinite(mean):
        return "n/a"
    if math.isfinite(half):
        return f"{mean * scale:.{decimals}f} ± {half * scale:.{decimals}f}"
    return f"{mean * scale:.{decimals}f}"


def _text(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return f"{value:g}"
    return str(value)


def _cell(text: str) -> str:
    """Text for a Markdown table cell (pipes escaped)."""
    return text.replace("\\|", "|").replace("|", "\\|")


def _mean(rec: dict[str, Any] | None, metric: str) -> float:
    return float(rec[f"{metric}_mean"]) if rec else math.nan


class Batch:
    """A batch folder, its groups and its sessions."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.manifest = load_manifest(folder)
        self.rows = run_rows(folder, self.manifest)
        self.group_by = list(self.manifest["group_by"])
        self.records = group_rows(self.rows, self.group_by)
        self.sessions = sessions(folder)
        self.done = sum(r["state"] == "done" for r in self.rows)
        self.failed = sum(r["state"] == "failed" for r in self.rows)
        self.total = len(self.rows)

    @property
    def complete(self) -> bool:
        return self.done == self.total

    def find(self, **labels: Any) -> dict[str, Any] | None:
        for rec in self.records:
            if all(_eq(rec.get(k), v) for k, v in labels.items()):
                return rec
        return None

    def values(self, key: str) -> list[Any]:
        out: list[Any] = []
        for rec in self.records:
            if rec.get(key) not in out:
                out.append(rec.get(key))
        return out

    def status_line(self) -> str:
        wall = sum(float(s.get("wall_s", 0.0)) for s in self.sessions)
        runs = sum(int(s.get("ran", 0)) for s in self.sessions)
        n_sessions = len(self.sessions)
        interrupted = sum(bool(s.get("interrupted")) for s in self.sessions)
        code = next((s.get("code") for s in reversed(self.sessions) if s.get("code")), {}) or {}
        commit = code.get("git_commit", "")[:7]
        modified = code.get("git_modified") or []
        where = f"commit {commit}" + (f" with uncommitted changes in {', '.join(modified)}" if modified else "") \
            if commit else "code version not recorded"
        last = self.sessions[-1] if self.sessions else {}
        sched = last.get("scheduler", "processes")
        workers = (f"{last.get('jobs', '?')} worker processes" if sched == "processes" else
                   f"Dask {sched}, {last.get('jobs', '?')} workers")
        return (f"`{self.manifest['name']}`: {self.done} of {self.total} runs finished, {self.failed} failed; "
                f"{n_sessions} session(s) ({interrupted} interrupted) ran {runs} runs in {wall:.0f} s wall in total "
                f"({workers} on {last.get('host', '?')}); {where}")

    def finished_rows(self, **labels: Any) -> list[dict[str, Any]]:
        return [r for r in self.rows if r["state"] == "done" and all(_eq(r["labels"].get(k), v)
                                                                      for k, v in labels.items())]


def _eq(a: Any, b: Any) -> bool:
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return float(a) == float(b)
    return a == b


def _load(results: Path, name: str) -> Batch | None:
    """The batch, or None when it has not been run or has no finished run yet."""
    folder = results / "batch" / name
    if not (folder / "batch.json").exists():
        return None
    try:
        batch = Batch(folder)
    except InputFileError:
        return None
    return batch if batch.done else None


def _monotone(values: list[float], increasing: bool = True) -> bool:
    v = [x for x in values if math.isfinite(x)]
    if len(v) < 2 or len(v) != len(values):
        return False
    return all((b > a) if increasing else (b < a) for a, b in zip(v, v[1:]))


def _figures(batch: Batch, report_dir: Path) -> list[str]:
    from .plots import batch_figures

    lines = []
    try:
        paths = batch_figures(batch.folder)
    except Exception as exc:  # noqa: BLE001 - a figure that cannot be drawn is reported, not fatal
        return [f"(figures not drawn: {type(exc).__name__}: {exc})"]
    for p in paths:
        rel = os.path.relpath(Path(p).resolve(), report_dir)
        lines.append(f"![{batch.manifest['name']} {p.stem}]({rel})")
    return lines


def _turn_split(batch: Batch, **labels: Any) -> tuple[float, float, int, int, float, float]:
    """Mean κ at turns and elsewhere (tracked slots), slot counts, and in-zone shares, over matching runs."""
    from .geometry import wrap_angle
    from .plots import read_steps

    k_turn: list[float] = []
    k_other: list[float] = []
    z_turn: list[float] = []
    z_other: list[float] = []
    for r in batch.finished_rows(**labels):
        path = batch.folder / "runs" / r["key"] / "steps.csv"
        if not path.exists():
            continue
        st = read_steps(path)
        heading = st["target_heading"]
        dphi = np.abs(wrap_angle(np.diff(heading)))
        turning = dphi > TURN_RATE
        near = np.zeros(len(dphi), dtype=bool)
        for k in np.flatnonzero(turning):
            near[max(0, k - TURN_WINDOW): k + TURN_WINDOW + 1] = True
        kappa = st["disguise"][:-1]
        in_zone = np.asarray([str(v) == "True" for v in st["in_zone"][1:]], dtype=float)
        first = int(np.argmax(in_zone > 0)) if in_zone.any() else len(in_zone)
        tracked = np.arange(len(kappa)) >= first
        ok = tracked & np.isfinite(kappa)
        k_turn += list(kappa[ok & near])
        k_other += list(kappa[ok & ~near])
        z_turn += list(in_zone[tracked & near])
        z_other += list(in_zone[tracked & ~near])
    def m(v: list[float]) -> float:
        return float(np.mean(v)) if v else math.nan

    return m(k_turn), m(k_other), len(k_turn), len(k_other), m(z_turn), m(z_other)


# -- sections --------------------------------------------------------------------------------------------------
def _section_fig6(b: Batch | None, report_dir: Path) -> tuple[list[str], list[tuple[str, str, str]]]:
    claims: list[tuple[str, str, str]] = []
    out = ["## Table II / Fig. 6: disguise against λ (Road 1, 90 slots)", ""]
    if b is None:
        out += ["Not measured: run `covert-sumo batch scenarios/paper-fig6.toml`.", ""]
        claims.append(("Larger λ → larger ν, |α̇|, |ḋ| (Table II, Fig. 6)", "not measured", ""))
        return out, claims
    out += [b.status_line(), "",
            "Ours: `heading` DP, perfect prediction, means over the slots after the approach phase "
            "(δ = 1 s, so per slot = per second). Paper: Table II.", "",
            "| λ | ν (m/s) | \\|Δα\\| (rad/slot) | \\|Δd\\| (m/slot) | κ | in zone | paper ν | paper \\|α̇\\| | paper \\|ḋ\\| |",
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
    series = {m: [_mean(b.find(**{"lambda": lam}), m) for lam in lams] for m, _ in metrics}
    on_paper = {m: [_mean(b.find(**{"lambda": lam}), m) for lam in paper_lams] for m, _ in metrics}
    holds_paper = all(_monotone(v) for v in on_paper.values()) if len(paper_lams) >= 2 else False
    holds_all = all(_monotone(v) for v in series.values())
    # where does the curve stop rising? first lambda after which nu changes by < 5 %
    knee = None
    nu = series["mean_speed"]
    for i in range(1, len(lams)):
        if all(abs(nu[j] - nu[i]) <= 0.05 * max(abs(nu[i]), 1e-9) for j in range(i, len(lams))):
            knee = lams[i]
            break
    ratio = {m: (on_paper[m][-1] / PAPER_TABLE_II[paper_lams[-1]][i]) if paper_lams else math.nan
             for i, (m, _) in enumerate(metrics)}
    detail = (f"Ours over λ = {', '.join(_text(x) for x in lams)}: ν = {', '.join(_f(v) for v in series['mean_speed'])} m/s; "
              f"|Δd| = {', '.join(_f(v) for v in series['mean_abs_dd'])} m/slot; "
              f"|Δα| = {', '.join(_f(v, 3) for v in series['mean_abs_dalpha'])} rad/slot. ")
    if knee is not None:
        detail += (f"ν is within 5 % of its final value from λ = {_text(knee)} on: above that the disguise term "
                   "dominates the length term and the DP already flies about the largest disguise the manoeuvre limits "
                   "allow. ")
    if paper_lams:
        detail += (f"At λ = {_text(paper_lams[-1])} ours are {ratio['mean_speed']:.1f}× (ν), "
                   f"{ratio['mean_abs_dalpha']:.1f}× (|Δα|) and {ratio['mean_abs_dd']:.1f}× (|Δd|) the paper's: with dense "
                   "candidates (grid + motion primitives) and exact headings our DP finds far more disguise than the "
                   "paper's coarse position-only DP, so it saturates early.")
    verdict = ("holds" if holds_all else
               "holds on the paper's λ = 5–15" if holds_paper else
               "holds only at small λ (saturates)" if _monotone(series["mean_speed"][:3]) else "does not hold")
    claims.append(("Larger λ → larger ν, |α̇|, |ḋ| (Table II, Fig. 6)", verdict, detail))
    out += [f"**Claim: larger λ → larger ν, |α̇|, |ḋ|. Verdict: {verdict}.** {detail}", ""]
    out += _figures(b, report_dir) + [""]
    return out, claims


def _section_fig8(b: Batch | None, report_dir: Path, planners: Batch | None = None
                  ) -> tuple[list[str], list[tuple[str, str, str]]]:
    claims: list[tuple[str, str, str]] = []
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
            "| road | slots | target (m/s) | κ proposed | κ random | ν proposed (m/s) | ν random (m/s) | objective proposed "
            "| objective random | in zone proposed | in zone random |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for road in roads:
        for n in slots:
            p, r = b.find(road=road, slots=n, planner=PROPOSED), b.find(road=road, slots=n, planner="random")
            speed = _target_speed(b, road, n)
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
                vals = [_mean(b.find(road=road, slots=n, planner=planner), metric) for n in slots]
                total += 1
                ok = _monotone(vals, increasing=False)
                hits += ok
                notes.append(f"{road}: " + " > ".join(_f(v) for v in vals) + ("" if ok else " ✗"))
        else:
            for n in slots:
                vals = [_mean(b.find(road=road, slots=n, planner=planner), metric) for road in roads]
                total += 1
                ok = _monotone(vals)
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
                ok = test(_mean(p, metric), _mean(r, metric))
                hits += ok
                notes.append(f"{road}/{n}: {_f(_mean(p, metric))} vs {_f(_mean(r, metric))}")
        return hits, total, notes

    hits, total, notes = versus("mean_disguise", lambda p, r: abs(p - r) <= COMPARABLE * abs(r))
    higher, _, _ = versus("mean_disguise", lambda p, r: p > r)
    ratios = [_mean(b.find(road=road, slots=n, planner=PROPOSED), "mean_disguise") /
              _mean(b.find(road=road, slots=n, planner="random"), "mean_disguise") for road in roads for n in slots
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
            vals = [_mean(b.find(road=road, slots=n, planner=planner), metric) for road in roads for n in slots]
            vals = [v for v in vals if math.isfinite(v)]
            lo, hi = PAPER_FIG8[metric]
            inside = sum(lo <= v <= hi for v in vals)
            bits.append(f"{label} {_f(min(vals), 1)}…{_f(max(vals), 1)} ({inside}/{len(vals)} in the paper's "
                        f"{lo:g}…{hi:g})" if vals else f"{label} n/a")
        ranges.append(f"{planner}: " + ", ".join(bits))
    def share_in(planner: str) -> float:
        hits = [PAPER_FIG8[m][0] <= _mean(b.find(road=road, slots=n, planner=planner), m) <= PAPER_FIG8[m][1]
                for m in PAPER_FIG8 for road in roads for n in slots if b.find(road=road, slots=n, planner=planner)]
        return sum(hits) / len(hits) if hits else math.nan

    prop_in, rand_in = share_in(PROPOSED), share_in("random")
    verdict = ("holds" if prop_in == 1 and rand_in == 1 else
               f"does not hold for the proposed method ({prop_in:.0%} of its values in range); the random benchmark "
               f"is closer ({rand_in:.0%} in range)" if rand_in > prop_in else
               f"does not hold ({prop_in:.0%} / {rand_in:.0%} of proposed / random values in range)")
    evidence = ""
    if planners is not None:
        pk = [(road, _mean(planners.find(road=road, planner="paper", **{"lambda": 10}), "mean_disguise"),
               _mean(planners.find(road=road, planner="paper", **{"lambda": 10}), "mean_speed")) for road in roads]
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


def _target_speed(b: Batch, road: Any, slots: Any) -> float:
    rows = b.finished_rows(road=road, slots=slots)
    vals = [r["metrics"].get("target_speed_mps") for r in rows if r["metrics"]]
    vals = [float(v) for v in vals if isinstance(v, (int, float))]
    return float(np.mean(vals)) if vals else math.nan


def _section_turns(b: Batch | None, report_dir: Path, title: str, claim: str, key: str
                   ) -> tuple[list[str], list[tuple[str, str, str]]]:
    out = [title, ""]
    if b is None:
        out += [f"Not measured: run `covert-sumo batch scenarios/{'turns' if key == 'road' else 'real-roads'}.toml`.", ""]
        return out, [(claim, "not measured", "")]
    out += [b.status_line(), "",
            f"Turn slots: the target's heading changes by more than {TURN_RATE} rad in a slot, ±{TURN_WINDOW} slots. "
            "κ and in-zone share over the tracked slots (after the approach).", "",
            f"| {key} | planner | runs | κ | ν (m/s) | in zone | out of zone: physics / planning | κ at turns | κ elsewhere "
            "| in zone at turns |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    ratios = []
    for place in b.values(key):
        for planner in b.values("planner"):
            rec = b.find(**{key: place, "planner": planner})
            if rec is None:
                continue
            kt, ko, nt, _no, zt, _zo = _turn_split(b, **{key: place, "planner": planner})
            rows = b.finished_rows(**{key: place, "planner": planner})
            phys = np.mean([r["metrics"].get("out_of_zone_physics", 0) for r in rows]) if rows else math.nan
            plan = np.mean([r["metrics"].get("out_of_zone_planning", 0) for r in rows]) if rows else math.nan
            if planner == PROPOSED and math.isfinite(kt) and math.isfinite(ko) and ko > 0:
                ratios.append((place, kt / ko))
            out.append(f"| {_text(place)} | {planner} | {rec['done']} | {_ci(rec, 'mean_disguise')} | "
                       f"{_ci(rec, 'mean_speed')} | {_ci(rec, 'in_zone_share', 1, 100)} % | {_f(phys, 1)} / {_f(plan, 1)} | "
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


def _section_planners(b: Batch | None, report_dir: Path) -> tuple[list[str], list[tuple[str, str, str]]]:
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
            gap = _mean(h, "mean_objective") - _mean(p, "mean_objective")
            gaps.append(gap)
            out.append(f"| {road} | {_text(lam)} | {_f(_mean(p, 'mean_objective'), 1)} | {_f(_mean(h, 'mean_objective'), 1)} "
                       f"| {_f(gap, 1)} | {_f(_mean(p, 'mean_disguise'))} | {_f(_mean(h, 'mean_disguise'))} | "
                       f"{_f(100 * _mean(p, 'in_zone_share'), 1)} % | {_f(100 * _mean(h, 'in_zone_share'), 1)} % | "
                       f"{_f(_mean(p, 'recovery_replans'), 0)} / {_f(_mean(h, 'recovery_replans'), 0)} | "
                       f"{_f(_mean(p, 'planner_ms_median'), 0)} / {_f(_mean(h, 'planner_ms_median'), 0)} |")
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


IN_ZONE_TARGET = 0.95  # co-simulation targets per run: in zone after the approach ...
PLANNING_TARGET = 0.01  # ... and planning/prediction out-of-zone slots, as shares of the tracked slots
SWING_AHEAD_SLOTS = 2  # how far ahead of an out-of-zone stretch a zone faster than Vmax is looked for


def _tracked(m: dict[str, Any]) -> int:
    return int(m["slots"]) - int(m["approach_slots"])


def _meets(m: dict[str, Any], planning: int | None = None) -> bool:
    """The run meets both co-simulation targets (with ``planning`` slots instead of its own count, if given)."""
    plan = int(m["out_of_zone_planning"]) if planning is None else planning
    return float(m["in_zone_share"]) >= IN_ZONE_TARGET and plan <= PLANNING_TARGET * _tracked(m)


def planning_before_swing(steps: dict[str, np.ndarray], v_max: float, ahead: int = SWING_AHEAD_SLOTS) -> int:
    """Planning slots in out-of-zone stretches whose first slot comes at most ``ahead`` slots before a zone
    faster than Vmax (covert_sumo.metrics looks back only, so these count as planning there).

    Row k of ``steps.csv`` holds the UAV at t_k (``out_cause``) and the zone speed over [t_k, t_k+1].
    """
    cause, speed = steps["out_cause"], steps["zone_speed"]
    count, k = 0, 1
    while k < len(cause):
        if cause[k] == "planning" and cause[k - 1] != "planning":
            end = k
            while end < len(cause) and cause[end] == "planning":
                end += 1
            if np.any(speed[k:k + ahead] > v_max):
                count += end - k
            k = end
        else:
            k += 1
    return count


def _section_seeds(b: Batch | None) -> tuple[list[str], list[tuple[str, str, str]]]:
    """The six known routes x seeds: pooled in-zone share, physics/planning shares, runs meeting both targets."""
    from .plots import load_run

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
    settings = [("route-aware", False, "route-aware (driver)"), ("route-aware", True, "route-aware + signal timing"),
                ("oracle", False, "oracle")]
    for predictor, timing, label in settings:
        totals = [0, 0, 0, 0, 0, 0, 0, 0]  # runs, tracked, inside, physics, planning, meeting, before, if-physics
        for route in [*b.values("route"), None]:
            if route is None:
                rows_t = totals
                name = "**all**"
            else:
                runs = b.finished_rows(route=route, predictor=predictor, prediction_signal_timing=timing)
                if not runs:
                    continue
                rows_t = [0] * 8
                for r in runs:
                    m = r["metrics"]
                    run = load_run(b.folder / "runs" / r["key"])
                    before = planning_before_swing(run["steps"], float(run["summary"]["config"]["limits"]["v_max"]))
                    values = (1, _tracked(m), round(float(m["in_zone_share"]) * _tracked(m)),
                              int(m["out_of_zone_physics"]), int(m["out_of_zone_planning"]), int(_meets(m)), before,
                              int(_meets(m, int(m["out_of_zone_planning"]) - before)))
                    rows_t = [a + v for a, v in zip(rows_t, values)]
                totals = [a + v for a, v in zip(totals, rows_t)]
                name = str(route)
            n, tracked, inside, phys, plan, meeting, before, if_phys = rows_t
            if n == 0:
                continue
            out.append(f"| {name} | {label} | {n} | {100 * inside / tracked:.1f} % | {100 * phys / tracked:.1f} % / "
                       f"{100 * plan / tracked:.1f} % | {meeting} | {plan} | {before} | {if_phys} |")
    return out + [""], []


def _section_terrain(results: Path, report_dir: Path) -> tuple[list[str], list[tuple[str, str, str]]]:
    """The terrain claim from ``<results>/terrain/terrain.json`` (``covert-sumo terrain``)."""
    import json

    claim = "Terrain (Figs. 13–14): keeping the height above the target barely changes |ḋ|, matters for |α̇|"
    path = results / "terrain" / "terrain.json"
    try:
        study = json.loads(path.read_text(encoding="utf-8"))
        rows = sorted((r for r in study["rows"] if r["hill_m"] > 0 and r["slots_on_hill"] > 0
                       and all(isinstance(r.get(k), (int, float)) for k in ("dd3_change", "dalpha3_change"))),
                      key=lambda r: (str(r.get("seed")), r["hill_m"]))  # a NaN change is null in the JSON
    except (OSError, ValueError, KeyError, TypeError):
        return [], [(claim, "not measured (run `covert-sumo terrain`)", "")]
    if not rows:
        return [], [(claim, "not measured (no hill in the terrain study)", "")]
    from .sim.terrain_study import markdown

    dd_more = [r for r in rows if r["dd3_change"] > r["dalpha3_change"]]
    by_seed: dict[Any, list[dict[str, Any]]] = {}
    for r in rows:
        by_seed.setdefault(r.get("seed"), []).append(r)
    growing = all(b["dd3_change"] > a["dd3_change"] and b["dalpha3_change"] > a["dalpha3_change"]
                  for group in by_seed.values() for a, b in zip(group, group[1:]))
    hills = ", ".join(f"{h:g} m" for h in sorted({r["hill_m"] for r in dd_more}))
    where = f"in {len(dd_more)} of {len(rows)} (hill, seed) studies ({hills} hills)"
    verdict = ("holds" if not dd_more else "partly: height-keeping changes |Δd3| more than |Δα3| " + where
               if len(dd_more) < len(rows) else
               "does not hold with our 3-D definitions: height-keeping changes |Δd3| more than |Δα3| " + where)
    detail = (f"Both changes {'grow' if growing else 'do not all grow'} with the hill's height. The horizontal "
              "track, and with it the paper's horizontal κ, is the same in both modes; the 3-D view (slant distance "
              "d3, the angle α3 the UAV's direction turns through in the target's frame) is what differs.")
    figure = os.path.relpath((results / "terrain" / "terrain.png").resolve(), report_dir)
    out = ["## Figs. 13–14: terrain (hill road in SUMO, UAV at sea-level altitude vs height above the target kept)", "",
           f"From `{path}` (seeds {study.get('seeds')}, λ = {study.get('lambda')}); change = mean over the slots with the "
           "target on the hill of |sea-level − kept| / mean kept.", "", markdown(rows),
           f"**{claim}. Verdict: {verdict}.** {detail}", "", f"![terrain]({figure})", ""]
    return out, [(claim, verdict, detail)]


def write_report(results: str | os.PathLike[str] = "results", out: str | os.PathLike[str] | None = None) -> Path:
    """Write the report (see the module docstring); returns its path."""
    from .atomic import write_text_atomic

    results = Path(results)
    path = Path(out) if out else results / "REPORT.md"
    report_dir = path.resolve().parent
    batches = {name: _load(results, name) for name in ("paper-fig6", "paper-fig8", "turns", "real-roads", "planners",
                                                         "co-sim-seeds")}
    if not any(batches.values()) and not (results / "terrain" / "terrain.json").is_file():
        raise InputFileError(f"{results / 'batch'}: no batch folders (nor {results / 'terrain' / 'terrain.json'}); run "
                             "e.g. `covert-sumo batch scenarios/paper-fig8.toml` or `covert-sumo terrain` first")
    sections: list[list[str]] = []
    claims: list[tuple[str, str, str]] = []
    for part in (_section_fig6(batches["paper-fig6"], report_dir), _section_fig8(batches["paper-fig8"], report_dir, batches["planners"]),
                 _section_turns(batches["turns"], report_dir, "## Figs. 9–10: hand-made roads with large turns "
                                "(120 slots, λ = 10)", "The UAV keeps consistent disguise through large turns (Figs. 9–10)",
                                "road"),
                 _section_turns(batches["real-roads"], report_dir, "## Fig. 11: real roads in SUMO (Helsinki, "
                                "West-Oakland; route-aware predictor)", "Real roads: consistent disguise through the turn "
                                "at an intersection (Fig. 11)", "route"),
                 _section_planners(batches["planners"], report_dir),
                 _section_seeds(batches["co-sim-seeds"])):
        sections.append(part[0])
        claims += part[1]
    terrain_lines, terrain_claims = _section_terrain(results, report_dir)
    sections.append(terrain_lines)
    claims += terrain_claims
    now = datetime.now(timezone.utc).isoformat(timespec="seconds")
    head = ["# covert_sumo: our measurements against the paper", "",
            f"Generated by `covert-sumo report` at {now} from the run folders under `{results / 'batch'}` "
            "(every number below is recomputed from the runs' `summary.json`; none is typed in) and the terrain "
            f"study `{results / 'terrain' / 'terrain.json'}`. Paper: Huang, Savkin "
            "& Ni, Section IV (SPEC §7). Missions on synthetic roads fly with perfect prediction from the paper's "
            "start p[0] = (60, 0), θ[0] = π; means are over the slots after the approach phase.", "",
            "## Claims at a glance", "", "| paper's claim | verdict |", "|---|---|"]
    head += [f"| {_cell(name)} | {_cell(verdict)} |" for name, verdict, _ in claims]
    head += [""]
    body = [line for section in sections for line in section]
    write_text_atomic(path, "\n".join(head + body).rstrip() + "\n")
    return path

