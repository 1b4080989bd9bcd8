"""Aggregate a batch: one row per run (``runs.csv``) and one per group with mean and 95 % CI.

Groups are the scenario's ``group_by`` keys (default: every grid key but ``seed``), in the
order the grid declares them. For each metric of :data:`METRICS` (per-run values from
``summary.json["metrics"]``; mission means are over the slots after the approach phase, see
:func:`covert_sumo.metrics.summarise`) a group row has the mean over its finished runs and the
half-width of the two-sided 95 % confidence interval of that mean, t·s/√n with Student's t at
n − 1 degrees of freedom (empty for n = 1; 0 when all runs agree, e.g. a deterministic planner
over seeds). Non-finite run values (a run that never reached its zone has no tracked mean) are
left out of that metric's n. Failed and missing runs are counted per group, never averaged.

Everything is read back from the run folders, so the table is the same however the runs were
executed (local processes or Dask) and however often the batch was interrupted. Only
``planner_ms_median`` is wall-clock time and differs between executions.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from ..atomic import write_text_atomic
from ..errors import InputFileError
from ..serialise import csv_table_text
from .store import DONE, RunStore

# (metric key in summary["metrics"], Markdown header, decimals)
METRICS: tuple[tuple[str, str, int], ...] = (
    ("mean_speed", "ν (m/s)", 2),
    ("mean_abs_dalpha", "\\|Δα\\| (rad/slot)", 4),
    ("mean_abs_dd", "\\|Δd\\| (m/slot)", 2),
    ("mean_disguise", "κ (/slot)", 2),
    ("mean_objective", "objective (/slot)", 1),
    ("energy_j", "energy (kJ)", 1),
    ("in_zone_share", "in zone (%)", 1),
    ("recovery_replans", "recovery replans", 2),
    ("planner_ms_median", "planner ms (median)", 0),
)
NONDETERMINISTIC = ("planner_ms_median",)
# sumo runs only (covert_sumo.terrain): the 3-D view beside the horizontal metrics, in runs.csv
# (empty for synthetic runs)
VIEW_3D_METRICS = ("mean_abs_dalpha_3d", "mean_abs_dd_3d", "mean_disguise_3d", "min_height_above_target_m",
                   "climb_energy_j")
_SCALE = {"energy_j": 1e-3, "in_zone_share": 100.0}
# runs.csv's metric columns, after the key, the state and the grid's label columns
RUN_METRICS = (*(m for m, _, _ in METRICS), "approach_slots", "replans", "out_of_zone_physics", "out_of_zone_planning",
               "slots", "length_m", *VIEW_3D_METRICS)


def mean_ci95(values: list[float]) -> tuple[float, float, int]:
    """(mean, 95 % CI half-width, n) over the finite values; NaN where undefined."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    n = len(v)
    if n == 0:
        return math.nan, math.nan, 0
    mean = float(np.mean(v))
    if n == 1:
        return mean, math.nan, 1
    sd = float(np.std(v, ddof=1))
    return mean, float(stats.t.ppf(0.975, n - 1) * sd / math.sqrt(n)), n


def _number(value: Any) -> float:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)):
        return float(value)
    return math.nan


def _label_text(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return f"{value:g}"
    if isinstance(value, (list, dict)):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if not math.isfinite(value) else format(value, ".10g")
    return str(value)


def _csv_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return _cell(value)
    return _label_text(value)


def load_manifest(batch_dir: str | Path) -> dict[str, Any]:
    """``batch.json`` of a batch folder."""
    path = Path(batch_dir) / "batch.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputFileError(f"{path}: not found; expected the folder of a batch "
                             "(covert-sumo batch writes it)") from None
    except (OSError, ValueError) as exc:
        raise InputFileError(f"{path}: unreadable batch manifest ({exc})") from None


def run_rows(batch_dir: str | Path, manifest: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """One dict per run of the manifest: key, state, labels, metrics (None when not done), error."""
    manifest = manifest or load_manifest(batch_dir)
    store = RunStore(batch_dir)
    rows = []
    for run in manifest["runs"]:
        key = run["key"]
        state = store.state(key)
        summary = store.read_summary(key) if state != "missing" else None
        rows.append({"key": key, "state": state, "labels": run["labels"],
                     "metrics": (summary or {}).get("metrics") if state == DONE else None,
                     "error": (summary or {}).get("error"), "wall_s": (summary or {}).get("wall_s")})
    return rows


def group_rows(rows: list[dict[str, Any]], group_by: list[str]) -> list[dict[str, Any]]:
    """Aggregate rows (see the module docstring), groups in first-appearance order."""
    groups: dict[str, dict[str, Any]] = {}
    for row in rows:
        labels = {g: row["labels"].get(g) for g in group_by}
        gkey = json.dumps(labels, sort_keys=True)
        g = groups.setdefault(gkey, {"labels": labels, "rows": []})
        g["rows"].append(row)
    out = []
    for g in groups.values():
        done = [r for r in g["rows"] if r["state"] == DONE]
        rec: dict[str, Any] = {**g["labels"], "runs": len(g["rows"]), "done": len(done),
                               "failed": sum(r["state"] == "failed" for r in g["rows"]),
                               "not_run": sum(r["state"] in ("missing", "partial") for r in g["rows"])}
        for metric, _, _ in METRICS:
            mean, half, _n = mean_ci95([_number(r["metrics"].get(metric)) for r in done])
            rec[f"{metric}_mean"] = mean
            rec[f"{metric}_ci95"] = half
        out.append(rec)
    return out


def aggregate_columns(group_by: list[str]) -> list[str]:
    """Columns of ``aggregate.csv``.

    Parameters
    ----------
    group_by : list of str
        The grouping keys (first columns).

    Returns
    -------
    list of str
        The group keys, the run counts, then ``<metric>_mean`` and ``<metric>_ci95`` per metric.
    """
    cols = [*group_by, "runs", "done", "failed", "not_run"]
    for metric, _, _ in METRICS:
        cols += [f"{metric}_mean", f"{metric}_ci95"]
    return cols


def csv_text(records: list[dict[str, Any]], columns: list[str]) -> str:
    """CSV text of ``records`` with a header row.

    Parameters
    ----------
    records : list of dict
        One row per record; a missing key is an empty cell.
    columns : list of str
        The columns, in order.

    Returns
    -------
    str
        The CSV text (Unix line ends).
    """
    return csv_table_text(records, columns, _csv_value)


def markdown_table(records: list[dict[str, Any]], group_by: list[str]) -> str:
    """Groups as a Markdown table, mean ± 95 % CI half-width."""
    header = [*group_by, "runs"] + [h for _, h, _ in METRICS]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for rec in records:
        runs = f"{rec['done']}"
        if rec["failed"] or rec["not_run"]:
            runs += f" ({rec['failed']} failed, {rec['not_run']} not run)"
        cells = [_label_text(rec[g]) for g in group_by] + [runs]
        for metric, _, decimals in METRICS:
            scale = _SCALE.get(metric, 1.0)
            mean, half = rec[f"{metric}_mean"], rec[f"{metric}_ci95"]
            if not math.isfinite(mean):
                cells.append("n/a")
            elif math.isfinite(half):
                cells.append(f"{mean * scale:.{decimals}f} ± {half * scale:.{decimals}f}")
            else:
                cells.append(f"{mean * scale:.{decimals}f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def runs_csv_text(rows: list[dict[str, Any]], axes: list[str]) -> str:
    """CSV text of ``runs.csv``: one row per run with its labels, state and metrics.

    Parameters
    ----------
    rows : list of dict
        Per run: ``key``, ``state``, ``labels``, ``metrics`` (None if none), ``wall_s``, ``error``.
    axes : list of str
        The grid keys, written as label columns.

    Returns
    -------
    str
        The CSV text; a metric that is not a number is an empty cell.
    """
    metric_keys = RUN_METRICS
    cols = ["key", "state", *axes, *metric_keys, "wall_s", "error"]
    recs = []
    for r in rows:
        m = r["metrics"] or {}
        recs.append({"key": r["key"], "state": r["state"], **{a: r["labels"].get(a) for a in axes},
                     **{k: (float(m[k]) if isinstance(m.get(k), (int, float)) and not isinstance(m.get(k), bool)
                            else None) for k in metric_keys},
                     "wall_s": r["wall_s"], "error": r["error"] or ""})
    return csv_text(recs, cols)


def write_aggregate(batch_dir: str | Path) -> dict[str, Any]:
    """Write ``runs.csv``, ``aggregate.csv`` and ``aggregate.md``; returns {records, rows, paths}."""
    batch_dir = Path(batch_dir)
    manifest = load_manifest(batch_dir)
    rows = run_rows(batch_dir, manifest)
    group_by = list(manifest["group_by"])
    records = group_rows(rows, group_by)
    cols = aggregate_columns(group_by)
    write_text_atomic(batch_dir / "runs.csv", runs_csv_text(rows, list(manifest["axes"])))
    write_text_atomic(batch_dir / "aggregate.csv", csv_text(records, cols))
    done = sum(r["state"] == DONE for r in rows)
    head = (f"# {manifest['name']}: aggregate\n\n{manifest.get('description', '')}\n\n"
            f"{done} of {len(rows)} runs finished; mean ± 95 % confidence half-width (Student t) over the finished "
            f"runs of each group; mission means are over the slots after the approach phase. "
            f"Energy is per mission, in zone is the share of tracked slots.\n\n")
    write_text_atomic(batch_dir / "aggregate.md", head + markdown_table(records, group_by))
    return {"records": records, "rows": rows, "group_by": group_by,
            "paths": [batch_dir / "runs.csv", batch_dir / "aggregate.csv", batch_dir / "aggregate.md"]}


def read_aggregate_csv(path: str | Path) -> list[dict[str, Any]]:
    """Rows of an ``aggregate.csv`` (numbers as floats where they parse)."""
    with open(path, encoding="utf-8", newline="") as stream:
        out = []
        for row in csv.DictReader(stream):
            rec: dict[str, Any] = {}
            for k, v in row.items():
                try:
                    rec[k] = float(v) if v != "" else math.nan
                except ValueError:
                    rec[k] = v
            out.append(rec)
        return out
