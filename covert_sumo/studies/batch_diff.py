"""Did a batch made again fly as before? Two ``runs.csv`` files compared run by run, matched by their labels.

``python -m covert_sumo.studies.batch_diff BEFORE.csv AFTER.csv [--where LABEL=VALUE ...]`` matches each
finished run of AFTER with the run of BEFORE that has the same values of the label columns both files
have (numbers by value; a run key changes with every new mission key, so keys are not compared), and
counts the runs that are the same in every metric column but the wall-clock ones, the same in the
discrete ones (:data:`DISCRETE`: the same plans flown, other last digits) and those that flew otherwise.
``--where`` keeps only BEFORE's runs with that label value (a label AFTER has not got: a batch made again
from part of a scenario's grid, at its defaults). This is how the README's set-up paragraph counts the
runs that another processor or numpy's paths flew otherwise. A file that is missing or has no label column
in common, or a run of AFTER without exactly one twin, is a one-line error (exit 2).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from covert_sumo.batch.aggregate import NONDETERMINISTIC, RUN_METRICS
from covert_sumo.errors import InputFileError

DISCRETE = ("slots", "approach_slots", "replans", "recovery_replans", "out_of_zone_physics", "out_of_zone_planning",
            "in_zone_share")  # equal where the same plans were flown (in zone share: covered slots over slots)
WALL_CLOCK = (*NONDETERMINISTIC, "wall_s")


def _value(text: str) -> str:
    """A label cell compared by value: '5' and '5.0' alike, 'True' and 'true' alike."""
    try:
        return repr(float(text))
    except ValueError:
        return text.lower() if text in ("True", "False") else text


def read_runs(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    """(the label columns, the finished runs) of a ``runs.csv``."""
    try:
        with path.open(encoding="utf-8", newline="") as stream:
            reader = csv.DictReader(stream)
            columns, rows = list(reader.fieldnames or []), list(reader)
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read it ({exc.strerror}); expected a batch's runs.csv") from exc
    if not {"key", "state"} <= set(columns):
        raise InputFileError(f"{path}: no 'key' and 'state' columns; expected a batch's runs.csv")
    labels = [c for c in columns if c not in ("key", "state", "error", *RUN_METRICS, *WALL_CLOCK)]
    return labels, [r for r in rows if r["state"] == "done"]


def compare(before: Path, after: Path, where: dict[str, str] | None = None) -> dict[str, int]:
    """Counts of AFTER's runs: ``same``, ``last_digits`` (same discrete metrics), ``otherwise`` (see the module)."""
    before_labels, before_rows = read_runs(before)
    after_labels, after_rows = read_runs(after)
    for label, value in (where or {}).items():
        if label not in before_labels:
            raise InputFileError(f"{before}: --where {label}: no such label column; it has {', '.join(before_labels)}")
        before_rows = [r for r in before_rows if _value(r[label]) == _value(value)]
    common = [c for c in after_labels if c in before_labels]
    if not common:
        raise InputFileError(f"{after}: no label column in common with {before}")
    twins: dict[tuple[str, ...], list[dict[str, str]]] = {}
    for r in before_rows:
        twins.setdefault(tuple(_value(r[c]) for c in common), []).append(r)
    metrics = [m for m in RUN_METRICS if m not in WALL_CLOCK]
    counts = {"same": 0, "last_digits": 0, "otherwise": 0}
    for r in after_rows:
        found = twins.get(tuple(_value(r[c]) for c in common), [])
        if len(found) != 1:
            why = "no run with those labels" if not found else f"{len(found)} with them; narrow them with --where"
            raise InputFileError(f"{after}: run {r['key']} ({', '.join(f'{c}={r[c]}' for c in common)}): "
                                 f"{before} has {why}")
        twin = found[0]
        if all(r.get(m, "") == twin.get(m, "") for m in metrics):
            counts["same"] += 1
        elif all(r.get(m, "") == twin.get(m, "") for m in DISCRETE):
            counts["last_digits"] += 1
        else:
            counts["otherwise"] += 1
    return counts


def main(argv: list[str] | None = None) -> int:
    """Print the counts of :func:`compare`; exit 2 with a one-line error on bad input."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--where", action="append", default=[], metavar="LABEL=VALUE")
    args = parser.parse_args(argv)
    where = {}
    for item in args.where:
        label, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--where {item!r}: expected LABEL=VALUE")
        where[label] = value
    try:
        counts = compare(args.before, args.after, where)
    except InputFileError as exc:
        print(f"batch_diff: error: {exc}", file=sys.stderr)
        return 2
    total = sum(counts.values())
    print(f"of {total} runs: {counts['same']} the same, {counts['last_digits']} the same but in the last digits, "
          f"{counts['otherwise']} flew otherwise")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
