"""The REPORT's team sections (issue 14): 1-3 UAVs, two targets that part, relays, altitude layers, a mixed team.

From the batches of ``scenarios/team.toml``, ``team-split.toml``, ``team-relay.toml``, ``team-layers.toml``,
``team-ahead.toml``, ``team-mixed.toml``, ``team-turn-ahead.toml``, ``team-best.toml``, ``team-rules.toml``,
``team-margin.toml``, ``team-switch.toml``, ``team-prediction.toml`` and the other ``team-*.toml``;
each table
is recomputed from the runs' ``summary.json`` (``metrics.team``, :mod:`covert_sumo.team.metrics`),
and the issue's targets are stated beside the numbers with a verdict computed from them.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from covert_sumo.sim.predictor import RouteAwareParams
from covert_sumo.studies.report.analysis import Batch, labels_equal, tracked_slots
from covert_sumo.studies.report.sections import OUTRUN_ROUTE, Claim
from covert_sumo.team.params import Team

TEAM_PREDICTORS = (("route-aware", "route known"), ("road-network", "route hidden"))
COVERAGE_TARGET = 0.995  # issue 14: two UAVs, one target, the five routes other than west-oakland-3, pooled
SPLIT_TARGET = 0.95  # issue 14: two targets that part, each target's coverage after the split
SPLIT_COLUMNS = (f"lesser target after the split (mean, least) | each target after the split (mean) | "
                 f"both ≥ {100 * SPLIT_TARGET:.0f} %")


def _covered(m: dict[str, Any]) -> tuple[int, int]:
    """(covered, tracked) slots of a run: its team's target 0, or a single UAV's slots in zone."""
    team = m.get("team")
    if team:
        target = team["targets"][0]
        return int(target["covered_slots"]), int(target["tracked_slots"])
    return round(float(m["in_zone_share"]) * tracked_slots(m)), tracked_slots(m)


def _share(covered_tracked: tuple[int, int]) -> float:
    covered, tracked = covered_tracked
    return covered / tracked if tracked else math.nan


def _pooled(ms: list[dict[str, Any]]) -> float:
    """Covered over tracked slots of target 0, pooled over runs."""
    covered, tracked = (sum(c) for c in zip(*(_covered(m) for m in ms), strict=True))
    return covered / tracked if tracked else math.nan


def _separation(ms: list[dict[str, Any]]) -> tuple[str, int]:
    """('least distance m' or '–', slots below the separation) over runs."""
    least = [float(m["min_separation_m"]) for m in ms if m.get("min_separation_m") is not None]
    return (f"{min(least):.1f} m" if least else "–"), sum(int(m.get("slots_below_separation", 0)) for m in ms)


def _route_groups(routes: list[str]) -> list[tuple[str, list[str]]]:
    """'five routes' (all but west-oakland-3), west-oakland-3, then each route."""
    return [("five routes", [r for r in routes if r != OUTRUN_ROUTE]),
            *([(OUTRUN_ROUTE, [OUTRUN_ROUTE])] if OUTRUN_ROUTE in routes else []),
            *((r, [r]) for r in routes if r != OUTRUN_ROUTE)]


def _head(title: str, scenario: str, b: Batch | None) -> list[str]:
    """A team section's heading and the batch's status line, or how to measure it when there is no batch."""
    status = b.status_line() if b is not None else f"Not measured: run `covert-sumo batch scenarios/{scenario}.toml`."
    return [f"## A team of UAVs: {title}", "", status, ""]


def _intro(title: str, scenario: str, b: Batch | None, text: str) -> list[str]:
    """:func:`_head`, then ``text`` (what the batch flies and how the table reads it) when there is a batch."""
    return _head(title, scenario, b) + ([text, ""] if b is not None else [])


def _paired(arm: str, than: str, column: str = "on ≥ off") -> str:
    """How a table of arms paired by seed reads: coverage pooled, hand-offs per run, the pairing ``column``."""
    return (f"Coverage pooled, hand-offs per run (mean); '{column}': seeds whose coverage with {arm} is at least "
            f"that {than}.")


def _hand_offs(ms: list[dict[str, Any]]) -> float:
    """Hand-offs per run (mean)."""
    return float(np.mean([float(m.get("hand_offs", 0)) for m in ms]))


def _exposure(ms: list[dict[str, Any]]) -> str:
    values = [float(m["exposure_mean"]) for m in ms if isinstance(m.get("exposure_mean"), (int, float))]
    return f"{np.mean(values):.2f}" if len(values) == len(ms) and values else "–"


def section_team(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return one target followed by 1, 2 and 3 UAVs: coverage, longest gap, hand-offs, energy, separation."""
    out = _head("one target, 1 vs 2 vs 3 UAVs", "team", b)
    if b is None:
        return out, []
    out += [
            "The six known routes × the scenario's seeds, SUMO's default car, the `[team]` defaults "
            "(`covert_sumo.team`; separation 10 m). Coverage: share of the tracked slots in which some UAV is in "
            "the target's zone, pooled; 'five routes' leaves out west-oakland-3, whose target outruns Vmax. "
            "Longest gap: the longest uncovered stretch of any run [slots]; hand-offs and team energy per run; "
            "exposure: UAVs in the target's zone per tracked slot (mean of runs); "
            "'≥ one UAV': runs whose coverage is at least that of the one-UAV run of the same route, seed and "
            "predictor; least distance: between any two UAVs at 21 samples per slot, and slots below the "
            "separation, over all runs.", "",
            "| routes | prediction | UAVs | runs | coverage | longest gap | hand-offs / run | team energy / run | "
            "exposure | ≥ one UAV | least distance | slots below separation |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    verdicts = []
    for name, members in _route_groups([str(r) for r in b.values("route")]):
        for predictor, label in TEAM_PREDICTORS:
            single = {(r["labels"]["route"], r["labels"]["seed"]): _covered(r["metrics"])
                      for r in b.finished_rows(predictor=predictor, **{"team.uavs": 1})
                      if r["labels"]["route"] in members}
            for uavs in b.values("team.uavs"):
                runs = [r for r in b.finished_rows(predictor=predictor, **{"team.uavs": uavs})
                        if r["labels"]["route"] in members]
                if not runs:
                    continue
                ms = [r["metrics"] for r in runs]
                coverage = _pooled(ms)
                paired = [(r, single[key]) for r in runs if (key := (r["labels"]["route"], r["labels"]["seed"]))
                          in single]  # runs whose one-UAV run has finished
                at_least = sum(_share(_covered(r["metrics"])) >= _share(one) for r, one in paired)
                gaps = [int(m["longest_gap_slots"]) for m in ms if "longest_gap_slots" in m]
                gap = str(max(gaps)) if len(gaps) == len(ms) else "–"  # a one-UAV run has no team metrics
                hand_offs = _hand_offs(ms)
                energy = float(np.mean([float(m.get("team_energy_j", m["energy_j"])) for m in ms])) / 1e3
                least, below = _separation(ms)
                out.append(f"| {name} | {label} | {uavs} | {len(runs)} | {100 * coverage:.2f} % | "
                           f"{gap} | {hand_offs:.1f} | {energy:.1f} kJ | {_exposure(ms) if int(uavs) > 1 else '–'} | "
                           f"{'–' if int(uavs) == 1 else f'{at_least} of {len(paired)}'} | {least} | {below} |")
                if name == "five routes" and int(uavs) == 2:
                    met = "met" if coverage >= COVERAGE_TARGET else "not met"
                    verdicts.append(f"{label}: {100 * coverage:.2f} % ({met})")
    if verdicts:
        out += ["", f"The issue's target, two UAVs ≥ {100 * COVERAGE_TARGET:.1f} % pooled over the five routes: "
                + "; ".join(verdicts) + "."]
    return out + [""], []


def section_team_split(b: Batch | None, scenario: str = "team-split", flown: str = "") -> tuple[list[str],
                                                                                            list[Claim]]:
    """Return two targets that part at an intersection, followed by 2 and 3 UAVs: coverage after the split.

    ``scenario``: the batch's name; ``flown``: how its team flies, when not at the defaults (a sentence).
    """
    title = "two targets that part at an intersection" + (", in altitude layers" if flown else "")
    out = _head(title, scenario, b)
    if b is None:
        return out, []
    out += [
            f"{flown}Target 1 leaves with target 0 on the known route and parts from it at a seeded junction "
            "(`covert_sumo.sim.split`); both routes known to the team (route-aware). After the split: the slots "
            "from the one that ends at the first observation past the parting to the end, tracked or not. 'Lesser "
            "target': per run the lower of the two targets' coverage after the split (mean and least over runs); "
            "'each target': target 0's and target 1's coverage after the split, each averaged over the runs; "
            "'both ≥ 95 %': runs in which each target is covered in at least 95 % of its slots after the split, of "
            "the runs whose targets parted before the first one arrived; "
            "coverage: both targets' tracked slots, pooled over runs; relays dealt: to the target least covered "
            "so far (`relay_by_coverage`, the default) or relay r to target r mod M (–: no relay).", "",
            "| routes | UAVs | relays dealt | runs | " + SPLIT_COLUMNS + " | "
            "coverage | hand-offs / run | exposure | least distance | slots below separation |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    met = []
    for name, members in [("all routes", [str(r) for r in b.values("route")]),
                          *_route_groups([str(r) for r in b.values("route")])]:
        for uavs, dealt in itertools.product(b.values("team.uavs"), b.values("team.relay_by_coverage")):
            ms = [r["metrics"] for r in b.finished_rows(**{"team.uavs": uavs, "team.relay_by_coverage": dealt})
                  if r["labels"]["route"] in members]
            if not ms:
                continue
            relays = int(uavs) > len(ms[0]["team"]["targets"])  # more UAVs than targets: some relay
            how = ("by coverage" if dealt else "r mod M") if relays and isinstance(dealt, bool) else "–"
            cells, runs_met = _after_split(ms)
            least, below = _separation(ms)
            out.append(f"| {name} | {uavs} | {how} | {len(ms)} | {' | '.join(cells)} | "
                       f"{_hand_offs(ms):.1f} | {_exposure(ms)} | {least} | "
                       f"{below} |")
            if name == "all routes":
                met.append(f"{uavs} UAVs{'' if how == '–' else f', relays {how}'}: {runs_met}")
    if met:
        out += ["", f"The issue's target, each target ≥ {100 * SPLIT_TARGET:.0f} % after the split (per run: the runs "
                "meeting it; over the runs: each target's mean): "
                + "; ".join(met) + "."]
    return out + [""], []


def section_team_relay(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return where a relay waits (``[team] relay_offset_m``, ``relay_turn_rad``): coverage, exposure, speed."""
    out = _head("where the relay waits", "team-relay", b)
    if b is None:
        return out, []
    out += [
            "Two UAVs, one target, the route known; the five routes other than west-oakland-3 × the scenario's "
            "seeds. Offset: the relay flies the zones of a virtual target that far along the target's heading "
            "(0: the target's own zone, beside the assigned UAV); turn rule: before a coming turn sharper than "
            "this the relay waits in the zone the turn swings to (π: never). Measured with the road look-ahead "
            "and gap filling off (pinned in the scenario: they were not the defaults then). Coverage pooled; "
            "exposure and hand-offs per run (mean); real-time factor: median over runs.", "",
            "| relay offset | turn rule | runs | coverage | exposure | hand-offs / run | real-time factor |",
            "|---|---|---|---|---|---|---|"]
    for offset in b.values("team.relay_offset_m"):
        for turn in b.values("team.relay_turn_rad"):
            ms = [r["metrics"] for r in b.finished_rows(**{"team.relay_offset_m": offset,
                                                            "team.relay_turn_rad": turn})]
            if not ms:
                continue
            rule = "never (π)" if float(turn) >= math.pi - 1e-9 else f"{math.degrees(float(turn)):.0f}°"
            out.append(f"| {float(offset):g} m | {rule} | {len(ms)} | {100 * _pooled(ms):.2f} % | {_exposure(ms)} | "
                       f"{_hand_offs(ms):.1f} | "
                       f"{np.median([float(m['real_time_factor']) for m in ms]):.1f} |")
    return out + [""], []


def section_team_layers(b: Batch | None, one_altitude: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return 2 and 3 UAVs in altitude layers beside the same routes and seeds at one altitude (``team``)."""
    out = _head("altitude layers instead of horizontal separation", "team-layers", b)
    if b is None:
        return out, []
    out += [
            "UAV i flies i × `layer_spacing_m` above UAV 0, so the separation is vertical and every UAV plans in "
            "the target's plain zones. 'One altitude' is the `team` batch's runs of the same routes, seeds, "
            "prediction and team size (horizontal separation). Coverage pooled over the five routes other than "
            "west-oakland-3; least distance in 3-D between any two UAVs over all six routes.", "",
            "| prediction | UAVs | layers: runs | layers: coverage | layers: exposure | least distance | "
            "slots below separation | one altitude: runs | one altitude: coverage | one altitude: exposure |",
            "|---|---|---|---|---|---|---|---|---|---|"]
    five = [str(r) for r in b.values("route") if r != OUTRUN_ROUTE]
    for predictor, label in TEAM_PREDICTORS:
        for uavs in b.values("team.uavs"):
            rows = b.finished_rows(predictor=predictor, **{"team.uavs": uavs})
            if not rows:
                continue
            layered = [r["metrics"] for r in rows if r["labels"]["route"] in five]
            least, below = _separation([r["metrics"] for r in rows])
            wanted = {(r["labels"]["route"], r["labels"]["seed"]) for r in rows if r["labels"]["route"] in five}
            flat = [r["metrics"] for r in (one_altitude.finished_rows(predictor=predictor, **{"team.uavs": uavs})
                                           if one_altitude is not None else [])
                    if (r["labels"]["route"], r["labels"]["seed"]) in wanted]
            flat_cells = (f"{len(flat)} | {100 * _pooled(flat):.2f} % | {_exposure(flat)}" if flat else "0 | – | –")
            out.append(f"| {label} | {uavs} | {len(layered)} | {100 * _pooled(layered):.2f} % | {_exposure(layered)} | "
                       f"{least} | {below} | {flat_cells} |")
    return out + [""], []


def section_team_ahead(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return a relay that waits ahead of a target faster than Vmax (``[team] relay_ahead``), off against on."""
    out = _head("a relay ahead of a target faster than Vmax", "team-ahead", b)
    if b is None:
        return out, []
    out += [
            "Two UAVs on the scenario's route and seeds, route known. With `relay_ahead` the relay, when no branch "
            "or turn needs it, waits in the zone of the last predicted pose while the target is predicted faster "
            "than Vmax. Measured with the road look-ahead and gap filling off (pinned in the scenario: they were "
            "not the defaults then). Coverage pooled; hand-offs and exposure per run (mean); 'on ≥ off': seeds "
            "whose coverage with the rule is at least that without.", ""]
    return out + _off_on(b, "team.relay_ahead", "relay ahead", lambda on: "on" if on else "off") + [""], []


def section_team_mixed(b: Batch | None, same: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return a multicopter and a fixed-wing (``[[team.uav]]``) beside two multicopters and one (``team``)."""
    out = _head("a multicopter and a fixed-wing", "team-mixed", b)
    if b is None:
        return out, []
    out += [
            "UAV 0 the paper's multicopter (20 m/s, hovers), UAV 1 the fixed-wing of `covert_sumo.vehicles` "
            "(12–30 m/s, 0.5 rad/s, never hovers), one target, the route known. Beside them the `team` batch's "
            "runs of the same routes and seeds with two multicopters and with one (route known). Coverage pooled; "
            "energy per run, the team's; 'fixed-wing assigned': the share of the slots the fixed-wing was the "
            "UAV assigned to the target; 'mixed ≥ two multicopters': seeds whose coverage with the fixed-wing is "
            "at least that with two multicopters.", "",
            "| routes | runs | mixed: coverage | fixed-wing assigned | team energy / run | two multicopters: coverage "
            "| one multicopter: coverage | mixed ≥ two multicopters | least distance | slots below separation |",
            "|---|---|---|---|---|---|---|---|---|---|"]

    for name, ms, paired in _beside_team(b, same):
        slots = [(u["slots_assigned"], sum(v["slots_assigned"] for v in m["team"]["uav_metrics"]))
                 for m in ms for u in m["team"]["uav_metrics"] if u["model"] == "fixed-wing"]
        assigned = sum(s for s, _ in slots) / max(sum(t for _, t in slots), 1)
        energy = float(np.mean([float(m["team_energy_j"]) for m in ms])) / 1e3
        least, below = _separation(ms)
        out.append(f"| {name} | {len(ms)} | {100 * _pooled(ms):.2f} % | {100 * assigned:.0f} % | {energy:.1f} kJ | "
                   f"{paired.cells} | {least} | {below} |")
    return out + [""], []


def section_team_best(b: Batch | None, same: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return two UAVs in altitude layers, per zone margin gap filling on and off, beside one altitude (``team``)."""
    out = _head("altitude layers, zone margin and gap filling, the route known", "team-best", b)
    if b is None:
        return out, []
    out += [
            "Two UAVs, one target, the route known, in 10 m altitude layers (the relay may share the target's "
            "zone) at the `[team]` defaults, with gap filling off, and with the team's 2 m zone margin "
            "(`zone_margin_m`: every UAV plans in zones shrunk by 2 m more). Beside them the `team` batch's runs of "
            "the same routes and seeds with two UAVs at one altitude (the defaults). '≥ one altitude' pairs each "
            "run with its twin at one altitude.", ""]
    rows = same.finished_rows(predictor="route-aware") if same is not None else []
    arms: list[Arm] = [("one altitude", [r for r in rows if int(r["labels"]["team.uavs"]) == 2])]
    for margin in b.values("team.zone_margin_m"):  # None: a batch made before the team's zone margin
        pinned = {} if margin is None else {"team.zone_margin_m": margin}
        named = f"zone margin {margin:g} m, " if margin else ""
        arms += [(f"layers, {named}gap filling {'on' if fill else 'off'}", runs)
                 for fill in b.values("team.relay_fill_gaps")
                 if (runs := b.finished_rows(**pinned, **{"team.relay_fill_gaps": fill}))]
    verdict = _verdict(arms)
    return out + _arms(arms, "one altitude") + ([""] + [verdict] if verdict else []) + [""], []


def section_team_switch(b: Batch | None, best: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return two UAVs in layers with the 2 m zone margin per switching penalty, beside the default (``team-best``)."""
    out = _head("the switching penalty", "team-switch", b)
    if b is None:
        return out, []
    out += [
            "Two UAVs, one target, the route known, in 10 m altitude layers with the team's 2 m zone margin "
            "(`team-best`'s best arm), per `[team] switch_penalty_m`: the objective another UAV must gain over an "
            "incumbent whose probe leaves its target's zones to take the target. The default, 5000 m, is the "
            "`team-best` batch's runs of the same routes and seeds; '≥ 5000 m' pairs each run with that twin.", ""]
    default = f"switch penalty {Team().switch_penalty_m:g} m (default)"
    twins = best.finished_rows(**{"team.zone_margin_m": 2.0, "team.relay_fill_gaps": True}) if best is not None else []
    arms: list[Arm] = [(default, twins)]
    arms += [(f"switch penalty {penalty:g} m", runs) for penalty in b.values("team.switch_penalty_m")
             if (runs := b.finished_rows(**{"team.switch_penalty_m": penalty}))]
    verdict = _verdict(arms)
    return out + _arms(arms, default, better=f"≥ {Team().switch_penalty_m:g} m", hand_offs=True) + \
        ([""] + [verdict] if verdict else []) + [""], []


_ROUTE_KNOWN = {"predictor": "route-aware", "prediction_signal_timing": False, "prediction.start_hedge_slots": 0,
                "prediction.base_m": RouteAwareParams().base_m,
                "prediction.growth_m_per_slot": RouteAwareParams().growth_m_per_slot}  # the route-aware defaults
_EXACT = {**_ROUTE_KNOWN, "prediction.base_m": 0.0, "prediction.growth_m_per_slot": 0.0,
          "prediction.heading_spread": False}  # the route-aware prediction taken as exact (no radius e, no spread)
_SLOW_GROWTH = {**_ROUTE_KNOWN, "prediction.growth_m_per_slot": 0.5}  # the radius e growing 0.5 m per slot
_ORACLE = {"predictor": "oracle", "prediction_signal_timing": False, "prediction.base_m": None}
PREDICTION_ARMS = ((_ROUTE_KNOWN, "route known"),
                   ({**_ROUTE_KNOWN, "prediction_signal_timing": True}, "route and light timing known"),
                   ({**_ROUTE_KNOWN, "prediction.start_hedge_slots": 1}, "route known, start hedge"),
                   (_EXACT, "route known, taken as exact"),
                   (_SLOW_GROWTH, "route known, radius growth 0.5 m/slot"),
                   ({**_ORACLE, "prediction.start_hedge_slots": None}, "perfect prediction"))  # team-prediction


def section_team_prediction(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return one and two UAVs per prediction: the route known, the lights' timing, the start hedge, exact, perfect."""
    out = _head("the route known, the lights' timing known, the start hedge, taken as exact, perfect prediction",
                "team-prediction", b)
    if b is None:
        return out, []
    out += [
            "One target followed by one UAV and by two in 10 m altitude layers with the team's 2 m zone margin "
            "(`team-best`'s best arm; a lone UAV flies without it, as in the `team` batch), per predictor: the "
            "route known (route-aware, the default), the route and the lights' switching times known "
            "(`prediction_signal_timing`: a connected intersection's signal phase and timing broadcast), the route "
            "known with the start hedge (`prediction.start_hedge_slots` 1: where the target waits at a red light, "
            "the zones also hold, where they can, for it one slot gone), the route known with the prediction taken "
            "as exact (no radius e: `prediction.base_m` and `growth_m_per_slot` 0, no `heading_spread`; a team "
            "keeps its 2 m margin), the route known with the radius e growing 0.5 m per slot "
            "(`prediction.growth_m_per_slot` 0.5, against 1 by default: e_k = 0.5 + 0.5 k m), and the `oracle` "
            "(SUMO drives the mission once without the UAVs to record the target's track, which the planner then "
            "reads ahead: the paper's perfect prediction). Only the "
            "prediction differs between twins; "
            "'≥ route known' pairs each run with the route-known run of the same UAVs, route and seed. Pooled over "
            "routes, what perfect prediction gains indicates what a better predictor could; it is no bound per run "
            "or route: a run with perfect prediction may cover less than its twin (another prediction, another "
            "plan).", ""]
    tables, realisable, perfect = [], [], []
    for uavs in b.values("team.uavs"):
        team = f"{uavs} UAV" if int(uavs) == 1 else f"{uavs} UAVs in layers"
        arms = [(f"{name}, {team}", labels["predictor"], b.finished_rows(**labels, **{"team.uavs": uavs}))
                for labels, name in PREDICTION_ARMS]
        tables += _arms([(label, runs) for label, _, runs in arms], f"route known, {team}",
                        better="≥ route known") + [""]
        if int(uavs) == 2:
            realisable += [(label, runs) for label, predictor, runs in arms if predictor != "oracle"]
            perfect += [runs for _, predictor, runs in arms if predictor == "oracle" and runs]
    verdict = _verdict(realisable)
    if verdict and perfect:
        verdict += f" With perfect prediction, which no UAV has: {100 * _pooled(_five_routes(perfect[0])):.2f} %."
    return out + tables + ([verdict, ""] if verdict else []), []


HEDGE_BATCHES = {  # the start hedge's batches: scenario -> (title, what they fly)
    "team-hedge-seeds": ("the start hedge on other seeds",
                         "Two UAVs in 10 m altitude layers with the team's 2 m zone margin, the route known, on seeds "
                         "11-20: the route-aware predictor's start hedge (`prediction.start_hedge_slots`) off and at "
                         "1 slot, the count picked on seeds 1-10 in ad-hoc runs (README, 'The start hedge'; the "
                         "section above has the 1-slot arm), and the hedge off with the radius e growing 0.5 m per "
                         "slot (`prediction.growth_m_per_slot`, 1 by default; the section above has that arm too)."),
    "team-hedge-hidden": ("the start hedge with the route hidden",
                          "Two UAVs in 10 m altitude layers with the team's 2 m zone margin, the route hidden (the "
                          "road-network predictor: each route branch standing at a red light gets a twin one slot "
                          "gone), the six known routes x seeds 1-10: the start hedge off and at 1 slot."),
}


def section_team_hedge(b: Batch | None, scenario: str = "team-hedge-seeds") -> tuple[list[str], list[Claim]]:
    """Return the start hedge off and on, two UAVs in layers (``scenario``: one of :data:`HEDGE_BATCHES`)."""
    title, flown = HEDGE_BATCHES[scenario]
    out = _intro(title, scenario, b, f"{flown} {_paired('the arm', 'with the hedge off')}")
    if b is None:
        return out, []
    key, growth = "prediction.start_hedge_slots", "prediction.growth_m_per_slot"
    default_growth = RouteAwareParams().growth_m_per_slot

    def label(m: Any, g: Any) -> str:  # g None: a batch without the growth as a grid key (at its default)
        hedge = f"{int(m)} slot{'s' * (int(m) > 1)}" if m else "off"
        return hedge if g is None or labels_equal(g, default_growth) else f"{hedge}, radius growth {float(g):g} m/slot"

    arms = [(label(m, g), runs) for m, g in itertools.product(b.values(key), b.values(growth))
            if (runs := b.finished_rows(**{key: m, growth: g}))]
    baseline = "off" if any(name == "off" for name, _ in arms) else None  # none finished yet: nothing paired
    verdict = _verdict(arms)
    return (out + _arms(arms, baseline, "start hedge", "on ≥ off", hand_offs=True)
            + ([""] + [verdict] if verdict else []) + [""]), []


SEED_SETS = (("seeds 1-10", 1, 10), ("seeds 11-20", 11, 20))  # the seed sets the branch-turn and layer-seed batches fly
_BRANCH_TURN_RULE = ("With `relay_branch_turns` the first relay waits past the sharp turn (sharper than "
                     "`relay_turn_rad`, in the branch's prediction or within `relay_turn_ahead_m` along its road) of "
                     "the heaviest branch that has one; off, it flies the zones of the most probable branch but the "
                     "heaviest, as before.")
BRANCH_TURN_BATCHES = {  # the relays' branch-turn batches: scenario -> (title, what they fly)
    "team-branch-turns": ("the relays' branch turns, the route hidden",
                          "Two UAVs in 10 m altitude layers, the route hidden (the road-network predictor's mixture "
                          "over the roads the car may take)."),
    "team-branch-turns-three": ("the relays' branch turns, three UAVs",
                                "Three UAVs at one altitude, the route hidden, on seeds 11-20 (seeds 1-10: the "
                                "`team` batch); the second relay flies a branch's zones."),
}


def section_team_branch_turns(b: Batch | None, scenario: str = "team-branch-turns") -> tuple[list[str], list[Claim]]:
    """Return the relays' branch turns (``[team] relay_branch_turns``) off and on, per zone margin and seed set.

    ``scenario``: one of :data:`BRANCH_TURN_BATCHES`.
    """
    title, flown = BRANCH_TURN_BATCHES[scenario]
    out = _intro(title, scenario, b, f"{flown} {_BRANCH_TURN_RULE} {_paired('the rule', 'without')}")
    if b is None:
        return out, []
    key, margin_key = "team.relay_branch_turns", "team.zone_margin_m"
    for margin in b.values(margin_key):
        for seeds, arms in _seed_set_arms(b, key, lambda on: "on" if on else "off", **{margin_key: margin}):
            where = f"{seeds}, zone margin {float(margin or 0.0):g} m"
            baseline = "off" if any(name == "off" for name, _ in arms) else None
            out += [f"{where}:", "", *_arms(arms, baseline, "branch turns", "on ≥ off", hand_offs=True), "",
                    _lost(arms), _verdict(arms), ""]
    return out, []


def section_team_layers_seeds(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return two and three UAVs in 10 m layers with the 2 m zone margin, per prediction and seed set."""
    out = _intro("two and three UAVs in altitude layers with the zone margin, seeds 1-20", "team-layers-seeds", b,
                 "Two and three UAVs in 10 m altitude layers with the team's 2 m zone margin, the relays' rules at "
                 f"their defaults, the six known routes. {_paired('three UAVs', 'with two', '≥ two UAVs')} The "
                 "issue's target is for two UAVs.")
    if b is None:
        return out, []
    for predictor, prediction in TEAM_PREDICTORS:
        for seeds, arms in _seed_set_arms(b, "team.uavs", lambda k: f"{int(k)} UAV{'s' * (int(k) != 1)}",
                                          predictor=predictor):
            two = [arm for arm in arms if arm[0] == "2 UAVs"]
            out += [f"{prediction}, {seeds}:", "",
                    *_arms(arms, "2 UAVs" if two else None, "UAVs", "≥ two UAVs", hand_offs=True), "", _lost(arms),
                    *([_verdict(two)] if two else []), ""]
    return out, []


def _seed_set_arms(b: Batch, key: str, label: Callable[[Any], str], **labels: Any) -> list[tuple[str, list[Arm]]]:
    """Per seed set of :data:`SEED_SETS` with finished runs (with ``labels``): its name, an arm per value of ``key``."""
    sets = []
    for seeds, first, last in SEED_SETS:
        arms = [(label(value), runs) for value in b.values(key) if (runs := [
            r for r in b.finished_rows(**{key: value}, **labels) if first <= int(r["labels"]["seed"]) <= last])]
        if arms:
            sets.append((seeds, arms))
    return sets


def section_team_turn_ahead_hidden(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return the relay's look along the road (``[team] relay_turn_ahead_m``) with the route hidden, per seed set."""
    default = f"{Team().relay_turn_ahead_m:g} m"
    out = _intro("a relay's look along the road, the route hidden", "team-turn-ahead-hidden", b,
                 "Two UAVs in 10 m altitude layers with the team's 2 m zone margin, the route hidden (the first relay "
                 "looks along each branch's own road for its sharp turn, `relay_branch_turns`), the six known routes: "
                 f"`relay_turn_ahead_m` at its default {default} and farther. Coverage pooled, hand-offs per run "
                 f"(mean); '≥ {default}': seeds whose coverage is at least that at {default}.")
    if b is None:
        return out, []
    for seeds, arms in _seed_set_arms(b, "team.relay_turn_ahead_m", lambda m: f"{float(m):g} m"):
        baseline = default if any(name == default for name, _ in arms) else None
        out += [f"{seeds}:", "", *_arms(arms, baseline, "look-ahead", f"≥ {default}", hand_offs=True), "",
                _lost(arms), _verdict(arms), ""]
    return out, []


def _lost(arms: list[Arm]) -> str:
    """The slots each arm lost over the five routes other than west-oakland-3 (tracked less covered)."""
    counts = []
    for label, runs in arms:
        slots = [_covered(m) for m in _five_routes(runs)]
        covered, tracked = sum(c for c, _ in slots), sum(t for _, t in slots)
        counts.append(f"{label} {tracked - covered:,} of {tracked:,}")
    return f"Slots lost over the five routes: {'; '.join(counts)}."


SPLIT_PREDICTION_ARMS = (({"predictor": "route-aware", "prediction.start_hedge_slots": 0}, "routes known"),
                         ({"predictor": "route-aware", "prediction.start_hedge_slots": 1}, "routes known, start hedge"),
                         ({"predictor": "oracle", "prediction.start_hedge_slots": None}, "perfect prediction"))
SPLIT_SEEDS_ARMS = (({"team.uavs": 2, **_ROUTE_KNOWN}, "two UAVs"), ({"team.uavs": 3, **_ROUTE_KNOWN}, "three UAVs"),
                    ({"team.uavs": 2, **_ROUTE_KNOWN, "prediction_signal_timing": True},
                     "two UAVs, light timing known"),
                    ({"team.uavs": 2, **_ROUTE_KNOWN, "prediction.start_hedge_slots": 1}, "two UAVs, start hedge"),
                    ({"team.uavs": 2, **_EXACT}, "two UAVs, prediction taken as exact"),
                    ({"team.uavs": 3, **_EXACT}, "three UAVs, prediction taken as exact"),
                    ({"team.uavs": 2, **_SLOW_GROWTH}, "two UAVs, radius growth 0.5 m/slot"),
                    ({"team.uavs": 3, **_SLOW_GROWTH}, "three UAVs, radius growth 0.5 m/slot"),
                    ({"team.uavs": 2, **_ORACLE}, "two UAVs, perfect prediction"),
                    ({"team.uavs": 3, **_ORACLE}, "three UAVs, perfect prediction"))  # team-split-seeds
_OTHER_KNOWN = {"predictor": "route-aware", "prediction.growth_m_per_slot": RouteAwareParams().growth_m_per_slot}
_OTHER_SLOW = {"predictor": "route-aware", "prediction.growth_m_per_slot": 0.5}
SPLIT_OTHER_SEEDS_ARMS = (({"team.uavs": 2, **_OTHER_KNOWN}, "two UAVs"),
                          ({"team.uavs": 3, **_OTHER_KNOWN}, "three UAVs"),
                          ({"team.uavs": 2, **_OTHER_SLOW}, "two UAVs, radius growth 0.5 m/slot"),
                          ({"team.uavs": 3, **_OTHER_SLOW}, "three UAVs, radius growth 0.5 m/slot"),
                          ({"team.uavs": 2, "predictor": "oracle"}, "two UAVs, perfect prediction"),
                          ({"team.uavs": 3, "predictor": "oracle"}, "three UAVs, perfect prediction"),
                          )  # team-split-other-seeds: its runs carry only these labels (and route, seed)


def section_team_split_prediction(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return two targets that part followed by two UAVs, per predictor: coverage after the split."""
    return _split_arms(b, "two targets that part, per predictor", "team-split-prediction", "predictor",
                       "Two targets that part (as `team-split-best`), two UAVs in 10 m altitude layers with the team's "
                       "2 m zone margin, per predictor: the routes known (route-aware), with the start hedge "
                       "(`prediction.start_hedge_slots` 1), and the `oracle`'s perfect prediction. Columns as in the "
                       "split sections above.", SPLIT_PREDICTION_ARMS)


def section_team_split_seeds(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return two targets that part on the robustness table's seeds, two and three UAVs: coverage after the split."""
    return _split_arms(b, "two targets that part, seeds 1-10", "team-split-seeds", "arm",
                       "Two targets that part (as `team-split-best`, on the robustness table's seeds 1-10 rather than "
                       "1-3), routes known, the UAVs in 10 m altitude layers with the team's 2 m zone margin: two "
                       "UAVs (each alone with its target after the split) and three (the spare one dealt by "
                       "coverage, the default); two UAVs with the lights' switching times known "
                       "(`prediction_signal_timing`) and with the start hedge (`prediction.start_hedge_slots` 1); "
                       "two and three UAVs taking the route-aware prediction as exact "
                       "(no radius e: `prediction.base_m` and `growth_m_per_slot` 0, no `heading_spread`; the 2 m "
                       "margin kept); two and three UAVs with the radius e growing 0.5 m per slot "
                       "(`prediction.growth_m_per_slot` 0.5, against 1); and two and three UAVs with the `oracle`'s "
                       "perfect prediction (SUMO drives "
                       "the mission once without the UAVs to record the targets' tracks). Columns as in the split "
                       "sections above.", SPLIT_SEEDS_ARMS)


def section_team_split_other_seeds(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return two targets that part on seeds 11-20, two and three UAVs: the radius growing 1 and 0.5 m/slot, perfect."""
    return _split_arms(b, "two targets that part, seeds 11-20", "team-split-other-seeds", "arm",
                       "The default, slower-growth and perfect-prediction arms of the section above (routes known, "
                       "the UAVs in 10 m altitude layers with the team's 2 m zone margin, two and three UAVs: the "
                       "radius e growing 1 and 0.5 m per slot, and the `oracle`) on other seeds, 11-20: whether what "
                       "seeds 1-10 show holds up. Columns as in the split sections above.", SPLIT_OTHER_SEEDS_ARMS)


def _split_arms(b: Batch | None, title: str, scenario: str, what: str, intro: str,
                arms: tuple[tuple[dict[str, Any], str], ...]) -> tuple[list[str], list[Claim]]:
    """A split section of one row per route group and arm (the labels its runs carry, its name in column ``what``)."""
    out = _head(title, scenario, b)
    if b is None:
        return out, []
    out += [intro, "", f"| routes | {what} | runs | {SPLIT_COLUMNS} | "
            "coverage | slots below separation |", "|---|---|---|---|---|---|---|---|"]
    met = []
    for name, members in _route_groups([str(r) for r in b.values("route")]):
        for labels, label in arms:
            ms = [r["metrics"] for r in b.finished_rows(**labels) if r["labels"]["route"] in members]
            if not ms:
                continue
            cells, runs_met = _after_split(ms)
            out.append(f"| {name} | {label} | {len(ms)} | {' | '.join(cells)} | {_separation(ms)[1]} |")
            if name == "five routes":
                met.append(f"{label}: {runs_met}")
    if met:
        out += ["", f"The issue's target over the five routes, each target ≥ {100 * SPLIT_TARGET:.0f} % after the "
                "split (per run: the runs meeting it; over the runs: each target's mean): " + "; ".join(met) + "."]
    return out + [""], []


def section_team_margin(b: Batch | None, same: Batch | None, split: Batch | None = None,
                        split_layers: Batch | None = None) -> tuple[list[str], list[Claim]]:
    """Return two UAVs with the team's 2 m zone margin beside none: one target, and two that part.

    The runs without the margin at one altitude are ``same``'s (``team``), with two targets ``split``'s
    (``team-split``) and ``split_layers``' (``team-split-best``).
    """
    out = _head("the team's zone margin", "team-margin", b)
    if b is None:
        return out, []
    out += [
            "Two UAVs with `[team] zone_margin_m` 2 m (every UAV plans in predicted zones shrunk by 2 m more, "
            "added to the prediction's radius e) and without (0, the default). One target: at one altitude the "
            "margin's runs beside the `team` batch's two-UAV runs of the same routes and seeds, and in 10 m "
            "altitude layers with the route hidden (route known in layers: the section above); '≥ no margin' "
            "pairs each run with its twin without the margin. Two targets that part (routes known): beside the "
            "two-UAV runs of `team-split` (one altitude) and `team-split-best` (layers), as their sections count "
            "them.", ""]
    rows = [r for r in b.finished_rows() if _targets(r) == 1]
    twins = same.finished_rows() if same is not None else []
    for layers, predictor, label in ((0.0, "route-aware", "one target, one altitude, route known"),
                                     (0.0, "road-network", "one target, one altitude, route hidden"),
                                     (10.0, "road-network", "one target, 10 m layers, route hidden")):
        margin = {f"{m:g} m": [r for r in rows if r["labels"].get("predictor") == predictor
                               and labels_equal(r["labels"].get("team.layer_spacing_m"), layers)
                               and labels_equal(r["labels"].get("team.zone_margin_m"), m)]
                  for m in b.values("team.zone_margin_m")}
        if not layers:
            margin["0 m"] = [r for r in twins if r["labels"]["predictor"] == predictor
                             and int(r["labels"]["team.uavs"]) == 2]
        arms: list[Arm] = [(name, runs) for name, runs in sorted(margin.items(), key=lambda kv: float(kv[0][:-2]))
                           if runs]  # by margin, the 0 m twin first
        if len(arms) < 2 or arms[0][0] != "0 m":  # nothing to set beside the runs without a margin
            continue
        out += [f"{label}:", "", *_arms(arms, "0 m", title="zone margin", better="≥ no margin"), ""]
    parted = [r for r in b.finished_rows() if _targets(r) == 2]
    table = []
    for layers, twin in ((0.0, split), (10.0, split_layers)):
        without = twin.finished_rows(**{"team.uavs": 2}) if twin is not None else []
        with_margin = [r for r in parted if labels_equal(r["labels"].get("team.layer_spacing_m"), layers)]
        if not (without and with_margin):
            continue
        where = "10 m layers" if layers else "one altitude"
        routes = list(dict.fromkeys(str(r["labels"]["route"]) for r in with_margin))
        for name, members in _route_groups(routes):
            for named, runs in (("0 m", without), ("2 m", with_margin)):
                ms = [r["metrics"] for r in runs if r["labels"]["route"] in members]
                if ms:
                    table.append(f"| {name} | {where} | {named} | {len(ms)} | {' | '.join(_after_split(ms)[0])} | "
                                 f"{_separation(ms)[1]} |")
    if table:
        out += ["two targets that part:", "",
                "| routes | team | zone margin | runs | " + SPLIT_COLUMNS + " | "
                "coverage | slots below separation |", "|---|---|---|---|---|---|---|---|---|", *table, ""]
    return out, []


def _after_split(ms: list[dict[str, Any]]) -> tuple[tuple[str, str, str, str], str]:
    """Two targets that part: the cells (lesser target, each target, both >= 95 %, coverage) and the verdict.

    Lesser: per run the lower of the two targets' coverage after the split (mean and least over runs; a run
    whose targets did not part before the first one arrived, its ``coverage_after_split_min`` None, has none);
    each target: target j's coverage after the split, averaged over the runs that parted (the issue's "coverage
    of each after the split" read over the batch, where 'both >= 95 %' reads it per run); coverage: both
    targets' covered over tracked slots, pooled over runs. The verdict gives both readings.
    """
    parted = [m for m in ms if isinstance(m.get("coverage_after_split_min"), (int, float))]
    lesser = [float(m["coverage_after_split_min"]) for m in parted]
    each = []  # per target, the mean of its coverage after the split over the runs where it has one
    for j in range(len(parted[0]["team"]["targets"]) if parted else 0):
        shares = [v for m in parted if (v := _share_of(m["team"]["targets"][j])) is not None]
        each.append(float(np.mean(shares)) if shares else math.nan)
    both = sum(v >= SPLIT_TARGET for v in lesser)
    covered = sum(t["covered_slots"] for m in ms for t in m["team"]["targets"])
    tracked = sum(t["tracked_slots"] for m in ms for t in m["team"]["targets"])
    cell = f"{100 * np.mean(lesser):.1f} %, {100 * min(lesser):.1f} %" if lesser else "–"
    per_target = ", ".join("–" if math.isnan(v) else f"{100 * v:.1f} %" for v in each) or "–"
    unparted = f" ({len(ms) - len(lesser)} not parted)" if len(lesser) < len(ms) else ""  # both count those that did
    verdict = f"{both} of {len(lesser)} runs{unparted}" + (f", each target {per_target} averaged over runs"
                                                           if each else "")
    return (cell, per_target, f"{both} of {len(lesser)}{unparted}", f"{100 * covered / max(tracked, 1):.2f} %"), verdict


def _share_of(target: dict[str, Any]) -> float | None:
    """A target's ``coverage_after_split``, or None where it has none (no split, or no slot after it: null or NaN)."""
    v = target.get("coverage_after_split")
    return float(v) if isinstance(v, (int, float)) and not math.isnan(v) else None


def _targets(row: dict[str, Any]) -> int:
    """The run's number of targets (a run labelled before ``team.targets`` was a group key: one)."""
    value = row["labels"].get("team.targets")
    return 1 if value is None else int(value)


@dataclass(frozen=True)
class _Paired:
    """A group's runs set beside the ``team`` batch's of the same routes and seeds (route known)."""

    two: list[dict[str, Any]]  # the two-UAV runs' metrics
    one: list[dict[str, Any]]  # the one-UAV runs'
    better: int  # runs at least as covered as their two-UAV twin

    @property
    def cells(self) -> str:
        """'two-UAV coverage (runs) | one-UAV coverage (runs) | better of pairs' table cells."""
        pooled = [f"{100 * _pooled(x):.2f} % ({len(x)})" if x else "–" for x in (self.two, self.one)]
        return f"{pooled[0]} | {pooled[1]} | {self.better} of {len(self.two)}"


def _beside_team(b: Batch, same: Batch | None) -> list[tuple[str, list[dict[str, Any]], _Paired]]:
    """Per route group of ``b``: (name, its runs' metrics, the ``team`` batch's route-known runs of its seeds)."""

    def by_seed(uavs: int, members: list[str]) -> dict[tuple[str, int], dict[str, Any]]:
        rows = same.finished_rows(predictor="route-aware", **{"team.uavs": uavs}) if same is not None else []
        return {(r["labels"]["route"], r["labels"]["seed"]): r["metrics"] for r in rows
                if r["labels"]["route"] in members}

    out = []
    for name, members in _route_groups([str(r) for r in b.values("route")]):
        runs = [r for r in b.finished_rows() if r["labels"]["route"] in members]
        if not runs:
            continue
        ms = [r["metrics"] for r in runs]
        keys = [(r["labels"]["route"], r["labels"]["seed"]) for r in runs]
        two, one = by_seed(2, members), by_seed(1, members)
        better = sum(_share(_covered(m)) >= _share(_covered(two[k])) for m, k in zip(ms, keys, strict=True)
                     if k in two)
        out.append((name, ms, _Paired([two[k] for k in keys if k in two], [one[k] for k in keys if k in one],
                                      better)))
    return out


def section_team_turn_ahead(b: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return the relay's look along the road for the next sharp turn (``[team] relay_turn_ahead_m``), off and on."""
    out = _head("a relay that looks along the road for the next sharp turn", "team-turn-ahead", b)
    if b is None:
        return out, []
    out += [
            "Two UAVs, one target, the route known (route-aware, which knows the road). With `relay_turn_ahead_m` "
            "the relay also looks that far along the target's road for a turn sharper than `relay_turn_rad` that "
            "the prediction does not reach (a target stopped at a light before a turn) and waits in the zone past "
            "it. Measured with gap filling off (pinned in the scenario: it was not the default then; both are "
            "now, see the `team` batch). Coverage pooled; 'on ≥ off': seeds whose coverage with the look-ahead "
            "is at least that without.", ""]
    return out + _off_on(b, "team.relay_turn_ahead_m", "look-ahead", lambda m: f"{float(m):g} m") + [""], []


def _off_on(b: Batch, key: str, title: str, label: Callable[[Any], str]) -> list[str]:
    """:func:`_arms` over the values of ``key``, each run paired with the 'off' run (false or 0) of its seed."""
    values = b.values(key)
    off = next((label(value) for value in values if not value), None)
    return _arms([(label(value), b.finished_rows(**{key: value})) for value in values], off, title, "on ≥ off",
                 hand_offs=True)


Arm = tuple[str, list[dict[str, Any]]]  # a table row's label and its runs (rows of Batch.finished_rows)


def _arms(arms: list[Arm], baseline: str | None, title: str = "team", better: str | None = None,
          hand_offs: bool = False) -> list[str]:
    """One table, a row per route group and arm: coverage, exposure, runs at least as covered as their baseline twin.

    Each arm's runs are paired with the ``baseline`` arm's run of the same route and seed (None: no
    baseline, nothing paired); ``title`` and ``better`` head the arm and pairing columns (``better``
    default '≥ baseline'); ``hand_offs`` adds the hand-offs per run.
    """
    base = dict(arms)[baseline] if baseline is not None else []
    extra = " hand-offs / run |" if hand_offs else ""
    out = [f"| routes | {title} | runs | coverage |{extra} exposure | {better or f'≥ {baseline}'} | "
           "slots below separation |", "|---|---|---|---|" + ("---|" if hand_offs else "") + "---|---|---|"]
    routes = list(dict.fromkeys(str(r["labels"]["route"]) for _, runs in arms for r in runs))
    for name, members in _route_groups(routes):
        twin = {(r["labels"]["route"], r["labels"]["seed"]): _share(_covered(r["metrics"])) for r in base
                if r["labels"]["route"] in members}
        for label, runs in arms:
            mine = [r for r in runs if r["labels"]["route"] in members]
            if not mine:
                continue
            ms = [r["metrics"] for r in mine]
            paired = [(r, twin[k]) for r in mine if (k := (r["labels"]["route"], r["labels"]["seed"])) in twin]
            wins = "–" if label == baseline else \
                f"{sum(_share(_covered(r['metrics'])) >= t for r, t in paired)} of {len(paired)}"
            moves = f" {_hand_offs(ms):.1f} |" if hand_offs else ""
            out.append(f"| {name} | {label} | {len(ms)} | {100 * _pooled(ms):.2f} % |{moves} {_exposure(ms)} | "
                       f"{wins} | {_separation(ms)[1]} |")
    return out


def _five_routes(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The metrics of the runs on the five routes other than west-oakland-3 (:data:`OUTRUN_ROUTE`)."""
    return [r["metrics"] for r in runs if r["labels"]["route"] != OUTRUN_ROUTE]


def _verdict(arms: list[Arm]) -> str:
    """The issue's coverage target against the best arm over the five routes."""
    five = {label: _pooled(_five_routes(runs)) for label, runs in arms if runs}
    if not five:
        return ""
    label, best = max(five.items(), key=lambda item: item[1])
    met = "met" if best >= COVERAGE_TARGET else "not met"
    return f"The issue's target, ≥ {100 * COVERAGE_TARGET:.1f} % over the five routes: best {100 * best:.2f} % " \
           f"({label}; {met})."


def section_team_rules(rules: Batch | None, same: Batch | None) -> tuple[list[str], list[Claim]]:
    """Return two UAVs at the defaults (``team``) beside the relay rules before them (``team-rules``)."""
    out = _head("the relay rules before the road look-ahead, gap filling and branch turns", "team-rules", rules)
    if rules is None:
        return out, []
    out += [
            "Two UAVs at one altitude (horizontal separation, 10 m), one target: the `team` batch's runs at the "
            "defaults (the relay's 80 m road look-ahead, with the route hidden along the road-network "
            "predictor's most probable branch, gap filling, and with the route hidden the relay waiting past a "
            "branch's sharp turn) beside the same routes and seeds with none of them (`relay_turn_ahead_m` 0, "
            "`relay_fill_gaps` and `relay_branch_turns` off). '≥ rules before' pairs each run at the defaults "
            "with its twin.", ""]
    for predictor, label in TEAM_PREDICTORS:
        arms: list[Arm] = [
            ("rules before", rules.finished_rows(predictor=predictor)),
            ("defaults", same.finished_rows(predictor=predictor, **{"team.uavs": 2}) if same is not None else [])]
        out += [f"{label.capitalize()}:", "", *_arms(arms, "rules before"), ""]
    return out, []
