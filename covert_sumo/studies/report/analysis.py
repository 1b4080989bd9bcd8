"""The report's data layer: batch folders, their group records, and the numbers computed from run folders.

Everything :mod:`covert_sumo.studies.report.sections` turns into Markdown: the paper's reference
values, the per-batch group tables (:mod:`covert_sumo.batch.aggregate`), the κ split at turns and
elsewhere, and the co-simulation targets per run. Run folders are read through
:mod:`covert_sumo.results`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from covert_sumo.batch.aggregate import group_rows, load_manifest, run_rows
from covert_sumo.batch.runner import package_changes, sessions
from covert_sumo.errors import InputFileError
from covert_sumo.geometry import wrap_angle
from covert_sumo.model import PlannerChoice
from covert_sumo.results.reader import read_steps
from covert_sumo.versions import describe

PAPER_TABLE_II = {5.0: (5.39, 0.032, 2.72), 10.0: (6.91, 0.034, 4.92), 15.0: (9.18, 0.044, 7.06)}  # ν, |α̇|, |ḋ|
PAPER_FIG8 = {"mean_disguise": (6.5, 8.5), "mean_speed": (7.0, 11.0), "mean_objective": (-75.0, -55.0)}
COMPARABLE = 0.2  # disguise within ±20 % of the random benchmark's counts as "comparable"
TURN_RATE = 0.1  # [rad/slot] target heading change that marks a turn
TURN_WINDOW = 3  # slots either side of a turn counted as "at the turn"
PROPOSED = PlannerChoice.name  # the proposed method: the default planner
IN_ZONE_TARGET = 0.95  # co-simulation targets per run: in zone after the approach ...
PLANNING_TARGET = 0.01  # ... and planning/prediction out-of-zone slots, as shares of the tracked slots
SWING_AHEAD_SLOTS = 2  # how far ahead of an out-of-zone stretch a zone faster than Vmax is looked for
Record = dict[str, Any]  # one group's aggregate record (:func:`covert_sumo.batch.aggregate.group_rows`)


class Columns(Protocol):
    """Named columns of a ``steps.csv`` table (a :class:`~covert_sumo.results.StepTable` or a dict of arrays)."""

    def __getitem__(self, name: str) -> npt.NDArray[Any]: ...


def record_mean(rec: Record | None, metric: str) -> float:
    """Return the group record's mean of ``metric`` (NaN without a record)."""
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
        """Every run of the batch finished."""
        return self.done == self.total

    def find(self, **labels: Any) -> Record | None:
        """Return the first group record with these label values (None if there is none)."""
        for rec in self.records:
            if all(labels_equal(rec.get(k), v) for k, v in labels.items()):
                return rec
        return None

    def values(self, key: str) -> list[Any]:
        """Return the distinct values of group key ``key``, in the records' order."""
        out: list[Any] = []
        for rec in self.records:
            if rec.get(key) not in out:
                out.append(rec.get(key))
        return out

    def status_line(self) -> str:
        """Return one line on the batch: runs finished and failed, sessions, wall time, code version."""
        wall = sum(float(s.get("wall_s", 0.0)) for s in self.sessions)
        runs = sum(int(s.get("ran", 0)) for s in self.sessions)
        n_sessions = len(self.sessions)
        interrupted = sum(bool(s.get("interrupted")) for s in self.sessions)
        code: dict[str, Any] = next((s.get("code") for s in reversed(self.sessions) if s.get("code")), {}) or {}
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
                f"({workers} on {last.get('host', '?')}); {where}; {packages_line(self.sessions)}")

    def finished_rows(self, **labels: Any) -> list[dict[str, Any]]:
        """Return the finished runs' rows (:func:`covert_sumo.batch.aggregate.run_rows`) with these labels."""
        return [r for r in self.rows if r["state"] == "done" and all(labels_equal(r["labels"].get(k), v)
                                                                      for k, v in labels.items())]


def packages_line(batch_sessions: list[dict[str, Any]]) -> str:
    """The packages and processor recorded by the sessions that ran runs (``code_version``'s ``versions``)."""
    ran = [s for s in batch_sessions if s.get("ran")]
    recorded = [s["code"]["versions"] for s in ran if (s.get("code") or {}).get("versions")]
    if not recorded:
        return "package versions not recorded"
    changes = package_changes(recorded[:-1], recorded[-1])
    line = f"packages differ between sessions: {', '.join(changes)}" if changes else describe(recorded[-1])
    unrecorded = len(ran) - len(recorded)
    return f"package versions not recorded by {unrecorded} of {len(ran)} sessions, the others': {line}" \
        if unrecorded else line


def labels_equal(a: Any, b: Any) -> bool:
    """Compare two label values, numbers by value (5 == 5.0)."""
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return float(a) == float(b)
    return a == b


def load_batch(results: Path, name: str) -> Batch | None:
    """Return the batch, or None when it has not been run or has no finished run yet."""
    folder = results / "batch" / name
    if not (folder / "batch.json").exists():
        return None
    try:
        batch = Batch(folder)
    except InputFileError:
        return None
    return batch if batch.done else None


def monotone(values: list[float], increasing: bool = True) -> bool:
    """Return whether ``values`` (at least two, all finite) rise (or fall) strictly."""
    v = [x for x in values if math.isfinite(x)]
    if len(v) < 2 or len(v) != len(values):
        return False
    return all((b > a) if increasing else (b < a) for a, b in zip(v, v[1:], strict=False))


def turn_split(batch: Batch, **labels: Any) -> tuple[float, float, int, int, float, float]:
    """Mean κ at turns and elsewhere (tracked slots), slot counts, and in-zone shares, over matching runs."""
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
        in_zone = st["in_zone"][1:].astype(float)  # an empty cell (no flag) counts as out of zone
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


SPEED_BANDS_MPS = ((0.0, 1.0), (1.0, 12.0), (12.0, 20.0), (20.0, 30.0), (30.0, math.inf))  # zone speed [m/s]


def in_zone_by_zone_speed(batch: Batch, **labels: Any) -> list[tuple[int, float]]:
    """(tracked slots, in-zone share) per :data:`SPEED_BANDS_MPS` band of the zone's speed, over matching runs."""
    counts = [[0, 0] for _ in SPEED_BANDS_MPS]  # slots, slots in zone
    for r in batch.finished_rows(**labels):
        path = batch.folder / "runs" / r["key"] / "steps.csv"
        if not path.exists():
            continue
        st = read_steps(path)
        in_zone = st["in_zone"][1:].astype(float)  # an empty cell (no flag) counts as out of zone
        speed = st["zone_speed"][1:]
        first = int(np.argmax(in_zone > 0)) if in_zone.any() else len(in_zone)
        for band, (lo, hi) in zip(counts, SPEED_BANDS_MPS, strict=True):
            chosen = (speed[first:] >= lo) & (speed[first:] < hi)
            band[0] += int(chosen.sum())
            band[1] += int(in_zone[first:][chosen].sum())
    return [(n, inside / n if n else math.nan) for n, inside in counts]


def target_speed(b: Batch, road: Any, slots: Any) -> float:
    """Return the mean target speed [m/s] over the finished runs of (road, slots)."""
    rows = b.finished_rows(road=road, slots=slots)
    vals = [r["metrics"].get("target_speed_mps") for r in rows if r["metrics"]]
    vals = [float(v) for v in vals if isinstance(v, (int, float))]
    return float(np.mean(vals)) if vals else math.nan


def tracked_slots(m: dict[str, Any]) -> int:
    """Return the slots after the approach phase of a run's metrics."""
    return int(m["slots"]) - int(m["approach_slots"])


def meets_targets(m: dict[str, Any], planning: int | None = None) -> bool:
    """Return the run meets both co-simulation targets (with ``planning`` slots instead of its own count, if given)."""
    plan = int(m["out_of_zone_planning"]) if planning is None else planning
    return float(m["in_zone_share"]) >= IN_ZONE_TARGET and plan <= PLANNING_TARGET * tracked_slots(m)


def pooled_shares(metrics: list[dict[str, Any]]) -> str:
    """'in zone | physics % / planning % | runs meeting both' cells of runs pooled over their tracked slots."""
    tracked = max(sum(tracked_slots(m) for m in metrics), 1)
    inside = sum(round(float(m["in_zone_share"]) * tracked_slots(m)) for m in metrics)
    phys = sum(int(m["out_of_zone_physics"]) for m in metrics)
    plan = sum(int(m["out_of_zone_planning"]) for m in metrics)
    return (f"{100 * inside / tracked:.1f} % | {100 * phys / tracked:.1f} % / {100 * plan / tracked:.1f} % | "
            f"{sum(meets_targets(m) for m in metrics)}")


def planning_before_swing(steps: Columns, v_max: float, ahead: int = SWING_AHEAD_SLOTS) -> int:
    """Count the planning slots of out-of-zone stretches that start at most ``ahead`` slots before a fast zone.

    A fast zone moves faster than Vmax [m/s]; :mod:`covert_sumo.metrics` looks back only, so these
    slots count as planning there.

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
