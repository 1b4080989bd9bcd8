"""``covert-sumo report``: ``results/REPORT.md`` from the batch outputs, next to the paper's numbers (SPEC §7).

Reads the batch folders ``<results>/batch/{paper-fig6, paper-fig8, turns, real-roads, planners, co-sim-seeds,
junctions, city-sample, vehicles, team, team-split, team-relay, team-layers, team-ahead, team-mixed,
team-turn-ahead, team-best, team-split-best, team-rules, team-margin, team-switch, team-prediction,
team-hedge-seeds, team-hedge-hidden, team-branch-turns, team-branch-turns-three, team-layers-seeds,
team-turn-ahead-hidden, team-split-prediction, team-split-seeds, team-split-other-seeds}`` (whichever exist),
recomputes their group tables from the run folders (:mod:`covert_sumo.batch.aggregate`), draws their figures
(:mod:`covert_sumo.studies.plots`) into each batch's ``figures/`` and writes one Markdown file: our Table II
and Fig. 8 numbers beside the paper's, each of the paper's claims with the comparison that decides it and a
verdict computed from the numbers (never typed in), the batches' wall times from their session logs, and the
figures. A claim whose batch is missing is reported as not measured; one whose batch has runs that are not
finished (failed, missing, or damaged: a ``summary.json`` or ``steps.csv`` that does not read back) gets its
verdict marked as from incomplete data, and the section and a warning on stderr name the runs left out. The
terrain claim (Figs. 13-14) is read from ``<results>/terrain/terrain.json`` (``covert-sumo terrain``), the
wind tables from ``<results>/wind/wind.md`` (``python -m covert_sumo.studies.wind_study``).

The data and numbers live in :mod:`~covert_sumo.studies.report.analysis`, the Markdown of each
section in :mod:`~covert_sumo.studies.report.sections` (the team's in
:mod:`~covert_sumo.studies.report.team`); this module assembles the document.
"""

from __future__ import annotations

import os
import re
import sys
from datetime import UTC, datetime
from pathlib import Path

from covert_sumo.atomic import write_text_atomic
from covert_sumo.errors import InputFileError
from covert_sumo.studies.report._format import _cell
from covert_sumo.studies.report.analysis import Batch, load_batch, planning_before_swing
from covert_sumo.studies.report.sections import (
    Claim,
    section_city_sample,
    section_fig6,
    section_fig8,
    section_junctions,
    section_planners,
    section_seeds,
    section_terrain,
    section_turns,
    section_vehicles,
    section_wind,
)
from covert_sumo.studies.report.team import (
    section_team,
    section_team_ahead,
    section_team_best,
    section_team_branch_turns,
    section_team_hedge,
    section_team_layers,
    section_team_layers_seeds,
    section_team_margin,
    section_team_mixed,
    section_team_prediction,
    section_team_relay,
    section_team_rules,
    section_team_split,
    section_team_split_other_seeds,
    section_team_split_prediction,
    section_team_split_seeds,
    section_team_switch,
    section_team_turn_ahead,
    section_team_turn_ahead_hidden,
)

__all__ = ["Batch", "planning_before_swing", "write_report"]
LEFT_OUT_SHOWN = 5  # runs named in a note on an incomplete batch (the rest are counted)
TITLE = "# covert_sumo: our measurements against the paper"


def _left_out(batch: Batch) -> str:
    """'batch NAME: K of N runs left out: KEY (state), ...' for a batch whose runs are not all finished."""
    why = {"failed": "failed", "missing": "not run", "partial": "damaged or incomplete files"}
    out = [row for row in batch.rows if row["state"] != "done"]
    named = ", ".join(f"{row['key']} ({why.get(row['state'], row['state'])})" for row in out[:LEFT_OUT_SHOWN])
    more = f" and {len(out) - LEFT_OUT_SHOWN} more" if len(out) > LEFT_OUT_SHOWN else ""
    return f"batch {batch.manifest['name']}: {len(out)} of {batch.total} runs left out: {named}{more}"


def write_report(results: str | os.PathLike[str] = "results", out: str | os.PathLike[str] | None = None,
                 update: bool = False) -> Path:
    """Write the report (see the module docstring); returns its path.

    A section the existing report at the path measured and this one cannot make in full (no finished run folders
    of a batch it reads) is refused (:class:`InputFileError`); with ``update`` it is kept as it is, with its
    claims' verdicts, and the header says which sections were made again.
    """
    results = Path(results)
    path = Path(out) if out else results / "REPORT.md"
    report_dir = path.resolve().parent
    batches = {name: load_batch(results, name)
               for name in ("paper-fig6", "paper-fig8", "turns", "real-roads", "planners", "co-sim-seeds", "junctions",
                            "city-sample", "vehicles", "team", "team-split", "team-relay", "team-layers", "team-ahead",
                            "team-mixed", "team-turn-ahead", "team-best", "team-split-best", "team-rules",
                            "team-margin", "team-switch", "team-prediction", "team-hedge-seeds",
                            "team-hedge-hidden", "team-branch-turns", "team-branch-turns-three", "team-layers-seeds",
                            "team-turn-ahead-hidden",
                            "team-split-prediction", "team-split-seeds",
                            "team-split-other-seeds")}
    if not any(batches.values()) and not (results / "terrain" / "terrain.json").is_file():
        raise InputFileError(f"{results / 'batch'}: no batch folders (nor {results / 'terrain' / 'terrain.json'}); run "
                             "e.g. `covert-sumo batch scenarios/paper-fig8.toml` or `covert-sumo terrain` first")
    sections: list[list[str]] = []
    partial: list[str] = []  # per batch section: its note on the batches it reads that are not here ('' none)
    claims: list[Claim] = []
    owners: list[int] = []  # per claim, the index of its section
    uses = (("paper-fig6",), ("paper-fig8", "planners"), ("turns",), ("real-roads",), ("planners",), ("co-sim-seeds",),
            ("junctions",), ("city-sample",), ("vehicles",), ("team",), ("team-split",), ("team-relay",),
            ("team-layers", "team"), ("team-ahead",), ("team-mixed", "team"),
            ("team-turn-ahead",), ("team-best", "team"), ("team-split-best",),
            ("team-rules", "team"), ("team-margin", "team", "team-split", "team-split-best"),
            ("team-switch", "team-best"), ("team-prediction",), ("team-hedge-seeds",), ("team-hedge-hidden",),
            ("team-branch-turns",), ("team-branch-turns-three",), ("team-layers-seeds",), ("team-turn-ahead-hidden",),
            ("team-split-prediction",), ("team-split-seeds",), ("team-split-other-seeds",))
    for names, part in zip(uses, (section_fig6(batches["paper-fig6"], report_dir),
                 section_fig8(batches["paper-fig8"], report_dir, batches["planners"]),
                 section_turns(batches["turns"], report_dir, "## Figs. 9–10: hand-made roads with large turns "
                                "(120 slots, λ = 10)",
                               "The UAV keeps consistent disguise through large turns (Figs. 9–10)", "road"),
                 section_turns(batches["real-roads"], report_dir, "## Fig. 11: real roads in SUMO (Helsinki, "
                                "West-Oakland; route-aware predictor)",
                               "Real roads: consistent disguise through the turn at an intersection (Fig. 11)",
                               "route"),
                 section_planners(batches["planners"], report_dir),
                 section_seeds(batches["co-sim-seeds"]), section_junctions(batches["junctions"]),
                 section_city_sample(batches["city-sample"]), section_vehicles(batches["vehicles"]),
                 section_team(batches["team"]), section_team_split(batches["team-split"]),
                 section_team_relay(batches["team-relay"]),
                 section_team_layers(batches["team-layers"], batches["team"]),
                 section_team_ahead(batches["team-ahead"]),
                 section_team_mixed(batches["team-mixed"], batches["team"]),
                 section_team_turn_ahead(batches["team-turn-ahead"]),
                 section_team_best(batches["team-best"], batches["team"]),
                 section_team_split(batches["team-split-best"], "team-split-best",
                                    "The UAVs fly in 10 m altitude layers (`scenarios/team-split-best.toml`). "),
                 section_team_rules(batches["team-rules"], batches["team"]),
                 section_team_margin(batches["team-margin"], batches["team"], batches["team-split"],
                                     batches["team-split-best"]),
                 section_team_switch(batches["team-switch"], batches["team-best"]),
                 section_team_prediction(batches["team-prediction"]),
                 section_team_hedge(batches["team-hedge-seeds"]),
                 section_team_hedge(batches["team-hedge-hidden"], "team-hedge-hidden"),
                 section_team_branch_turns(batches["team-branch-turns"]),
                 section_team_branch_turns(batches["team-branch-turns-three"], "team-branch-turns-three"),
                 section_team_layers_seeds(batches["team-layers-seeds"]),
                 section_team_turn_ahead_hidden(batches["team-turn-ahead-hidden"]),
                 section_team_split_prediction(batches["team-split-prediction"]),
                 section_team_split_seeds(batches["team-split-seeds"]),
                 section_team_split_other_seeds(batches["team-split-other-seeds"])), strict=True):
        missing = [name for name in names[1:] if batches[name] is None] if batches[names[0]] is not None else []
        if missing:  # made without a batch it sets beside its own: say so, and what is left out
            part = ([*_trimmed(part[0]), "", without_note(missing), ""], part[1])
        partial.append(without_note(missing) if missing else "")
        incomplete = [batch for batch in (batches[name] for name in names) if batch is not None and not batch.complete]
        if not incomplete:
            sections.append(part[0])
            claims += part[1]
            owners += [len(sections) - 1] * len(part[1])
            continue
        notes = [_left_out(batch) for batch in incomplete]
        for note in notes:
            print(f"covert-sumo report: warning: {note}", file=sys.stderr)
        sections.append([*part[0][:2], *(f"**Incomplete data: {note}; the verdicts below are from the finished "
                                         "runs only.**" for note in notes), "", *part[0][2:]])
        runs = ", ".join(f"{batch.done} of {batch.total} runs of {batch.manifest['name']}" for batch in incomplete)
        claims += [(name, verdict if verdict == "not measured" else f"{verdict} (incomplete data: {runs})", detail)
                   for name, verdict, detail in part[1]]
        owners += [len(sections) - 1] * len(part[1])
    sections.append(section_wind(results)[0])
    terrain_lines, terrain_claims = section_terrain(results, report_dir)
    sections.append(terrain_lines)
    claims += terrain_claims
    owners += [len(sections) - 1] * len(terrain_claims)
    now = datetime.now(UTC).isoformat(timespec="seconds")
    generated = (f"Generated by `covert-sumo report` at {now} from the run folders under `{results / 'batch'}` "
                 "(every number below is recomputed from the runs' `summary.json`; none is typed in) and the terrain "
                 f"study `{results / 'terrain' / 'terrain.json'}`. Paper: Huang, Savkin "
                 "& Ni, Section IV (SPEC §7). Missions on synthetic roads fly with perfect prediction from the "
                 "paper's start p[0] = (60, 0), θ[0] = π; means are over the slots after the approach phase.")
    old = read_sections(path)
    # a section measured in the old report that this one cannot make as it was: not measured, or without a batch
    # it sets beside its own that the old one was made with (its tables of that batch would be left out)
    kept = [i for i, section in enumerate(sections)
            if section and section[0] in old and not _unmeasured(old[section[0]])
            and (_unmeasured(section) or (i < len(partial) and partial[i] and partial[i] not in old[section[0]]))]
    if kept and not update:
        titles = "; ".join(sections[i][0].removeprefix("## ") for i in kept[:LEFT_OUT_SHOWN])
        raise InputFileError(
            f"{path}: {len(kept)} section(s) measured there lack the run folders of a batch they read under "
            f"{results / 'batch'} ({titles}{'; ...' if len(kept) > LEFT_OUT_SHOWN else ''}), so this report would "
            "give them as not measured or in part; accepted is --update (keep them as they are), --out to another "
            "file, or what they read made first (`covert-sumo batch scenarios/<name>.toml`, `covert-sumo terrain`, "
            "`python -m covert_sumo.studies.wind_study`; the shipped batch folders have no run folders)")
    ours = old.get("", [""])[0] == TITLE and "## Claims at a glance" in old
    if update and not ours:
        print(f"covert-sumo report: warning: --update: {path} is not a report of this command (none, or another "
              "file), so nothing is kept from it", file=sys.stderr)
    if update and ours and kept:
        made = ", ".join('"' + s[0].removeprefix("## ") + '"' for i, s in enumerate(sections)
                         if s and i not in kept and not _unmeasured(s) and s[0].startswith("## "))
        generated = (f"{old_header(old)} On {now[:10]}, `covert-sumo report --update` made again "
                     f"{made or 'no section'} and kept the others.")
        verdicts = old_claims(old)
        claims = [(name, verdicts.get(name, verdict) if owner in kept else verdict, detail)
                  for (name, verdict, detail), owner in zip(claims, owners, strict=True)]
        for i in kept:
            sections[i] = [*_trimmed(old[sections[i][0]]), ""]
    head = [TITLE, "", generated, "",
            "## Claims at a glance", "", "| paper's claim | verdict |", "|---|---|"]
    head += [f"| {_cell(name)} | {_cell(verdict)} |" for name, verdict, _ in claims]
    head += [""]
    body = [line for section in sections for line in section]
    write_text_atomic(path, "\n".join(head + body).rstrip() + "\n")
    return path


def without_note(missing: list[str]) -> str:
    """The line of a section made without the batches ``missing`` (no run folders) that it sets beside its own."""
    names = ", ".join(f"`{name}`" for name in missing)
    return f"*Made without {names} (no run folders here): what this section sets beside it is left out.*"


def read_sections(path: Path) -> dict[str, list[str]]:
    """The report at ``path`` (if any) by part: its header (key ''), each '## ' section's lines by its title line."""
    if not path.is_file():
        return {}
    try:
        text = path.read_text("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{path}: the existing report cannot be read ({exc}); accepted is a UTF-8 report, or "
                             "--out to another file") from exc
    parts = re.split(r"(?m)^(?=## )", text)
    return {("" if not part.startswith("## ") else part.split("\n", 1)[0]): part.split("\n") for part in parts}


def old_header(old: dict[str, list[str]]) -> str:
    """The generated paragraph of a report's header (:func:`read_sections`): its first paragraph after the title."""
    lines = _trimmed(old.get("", []))
    paragraphs = [p for p in "\n".join(lines[1:]).split("\n\n") if p.strip()]
    return " ".join(paragraphs[0].split()) if paragraphs else ""


def old_claims(old: dict[str, list[str]]) -> dict[str, str]:
    """The verdicts of a report's claims table (:func:`read_sections`), by claim (cells unescaped as written)."""
    rows = [line for line in old.get("## Claims at a glance", []) if line.startswith("| ") and " | " in line]
    cells = [[c.strip() for c in row.strip("|").split(" | ")] for row in rows[1:]]  # past the head row
    return {_uncell(c[0]): _uncell(c[-1]) for c in cells if len(c) >= 2}


def _uncell(text: str) -> str:
    return text.replace("\\|", "|")


def _trimmed(lines: list[str]) -> list[str]:
    """``lines`` without their trailing empty lines."""
    end = len(lines)
    while end and not lines[end - 1].strip():
        end -= 1
    return lines[:end]


def _unmeasured(lines: list[str]) -> bool:
    return any(line.startswith("Not measured") for line in lines)
