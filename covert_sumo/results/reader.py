"""The one reader of a run folder: typed ``steps.csv`` and a checked ``summary.json``, as a :class:`RunData`.

``steps.csv`` becomes a :class:`~covert_sumo.results.table.StepTable` (numpy columns typed by the
schema) and ``summary.json`` is checked to be a JSON object. A team's ``team.csv`` and
``targets.csv`` (:meth:`RunData.team`, :meth:`RunData.targets`) are tables of the same kind, typed
by their own schemas (:data:`~covert_sumo.results.schema.TEAM_COLUMNS`, ``TARGET_COLUMNS``).

Used by the export, the plots, the report and the terrain study, for the folders of
``covert-sumo run`` and the run folders of a batch (``runs/<key>``, synthetic or SUMO). A missing,
damaged or truncated file is a one-line :class:`~covert_sumo.errors.InputFileError` that names
the file, never a ``TypeError`` later on.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from covert_sumo.errors import InputFileError
from covert_sumo.results.schema import (
    BRANCH_COLUMNS,
    BRANCHES_CSV,
    STEPS_CSV,
    SUMMARY_JSON,
    TARGET_COLUMNS,
    TARGETS_CSV,
    TEAM_COLUMNS,
    TEAM_CSV,
    TEAM_Z_COLUMNS,
    Column,
    DType,
)
from covert_sumo.results.table import CellError, StepRow, StepTable, dtype_of

RUN_EXPECTED = "a folder written by `covert-sumo run`"
_OBJECT_KEYS = ("config", "metrics", "labels", "run")  # summary.json keys that hold an object (or null) if present
_PAPER_SHAPE = (50.0, 80.0, math.pi / 4.0)  # R1 [m], R2 [m], mu [rad] of a run that does not record its zone


def read_steps(path: str | os.PathLike[str], required: Sequence[str] = (), *,
               expected: str = "the steps.csv of a run") -> StepTable:
    """``steps.csv`` (or another table of a run folder, e.g. ``branches.csv``) as a typed table.

    Parameters
    ----------
    path : path-like
        The ``steps.csv`` file.
    required : sequence of str
        Columns that must be in the header.
    expected : str
        What the file should have been, for the error messages.

    Returns
    -------
    StepTable
        One row per observation.

    Raises
    ------
    InputFileError
        Unreadable, no header, a row with another number of cells than the header (a file cut
        mid-row), a cell that is not of its column's type, or a required column missing.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as stream:
            lines = list(csv.reader(stream))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputFileError(f"{path}: unreadable ({exc}); expected {expected}") from None
    if not lines or not lines[0]:
        raise InputFileError(f"{path}: empty; expected a header line and one row per observation")
    header, rows = lines[0], lines[1:]
    for k, row in enumerate(rows):
        if len(row) != len(header):
            raise InputFileError(f"{path}: row {k + 2} has {len(row)} cells, the header {len(header)} (a file cut "
                                 f"short?); expected {expected}")
    missing = sorted(set(required) - set(header))
    if missing:
        raise InputFileError(f"{path}: columns {', '.join(missing)} missing; expected steps.csv of "
                             "covert_sumo.sim.output")
    try:
        return StepTable.from_text(header, rows)
    except CellError as exc:
        raise InputFileError(f"{path}: {exc}; expected {expected}") from None


def _as_dtype(dtype: DType, values: npt.NDArray[Any], missing: npt.NDArray[np.bool_]) -> npt.NDArray[Any]:
    """A column read outside the ``steps.csv`` schema (float or str, :mod:`~covert_sumo.results.table`) as ``dtype``.

    Raises ValueError for a present cell that is not of ``dtype``.
    """
    if dtype == "str":
        out = np.empty(len(values), dtype=object)
        out[:] = ["" if m else (f"{v:g}" if isinstance(v, float) else str(v)) for v, m in zip(values, missing,
                                                                                                strict=True)]
        return out
    if dtype == "bool":
        texts = np.where(missing, "False", values.astype(str))
        if not np.isin(texts, ("True", "False")).all():
            raise ValueError("a cell that is not True or False")
        return texts == "True"
    numbers = np.where(missing, 0.0, values).astype(np.float64)  # ValueError for a cell that is not a number
    if dtype == "int":
        if not np.all(np.mod(numbers, 1.0) == 0.0):
            raise ValueError("a cell that is not an integer")
        return numbers.astype(np.int64)
    return np.where(missing, np.nan, numbers)


def read_table(path: str | os.PathLike[str], columns: Sequence[Column], *, expected: str,
               optional: frozenset[str] = frozenset()) -> StepTable:
    """A table of a run folder with a schema of its own (``team.csv``, ``targets.csv``), typed by ``columns``.

    Parameters
    ----------
    path : path-like
        The CSV file.
    columns : sequence of Column
        Its schema (e.g. :data:`~covert_sumo.results.schema.TEAM_COLUMNS`): each column of the header
        typed by its own dtype (other columns as :func:`read_steps` types them).
    expected : str
        What the file should have been, for the error messages.
    optional : frozenset of str
        Columns the header may lack (those added later, e.g.
        :data:`~covert_sumo.results.schema.TEAM_Z_COLUMNS`); every other column must be in it.

    Returns
    -------
    StepTable
        One row per line of the file.

    Raises
    ------
    InputFileError
        As :func:`read_steps`, and for a cell that is not of its column's type.
    """
    table = read_steps(path, [c.name for c in columns if c.name not in optional], expected=expected)
    values = dict(table.values)
    for column in columns:
        if column.name not in values or dtype_of(column.name) == column.dtype:  # absent, or typed already
            continue
        try:
            values[column.name] = _as_dtype(column.dtype, table[column.name], table.missing(column.name))
        except ValueError as exc:
            raise InputFileError(f"{path}: column {column.name}: {exc} (a {column.dtype} column); expected "
                                 f"{expected}") from None
    return StepTable(table.names, values, table.missing_cells)


def read_summary(path: str | os.PathLike[str]) -> dict[str, Any]:
    """``summary.json`` as a dict; :class:`InputFileError` unless it is a JSON object (with object sections)."""
    path = Path(path)
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputFileError(f"{path}: unreadable ({exc}); expected the summary.json of a run") from None
    if not isinstance(summary, dict):
        raise InputFileError(f"{path}: a JSON {type(summary).__name__}, not an object; expected the summary.json "
                             "of a run")
    for key in _OBJECT_KEYS:
        if summary.get(key) is not None and not isinstance(summary[key], dict):
            raise InputFileError(f"{path}: {key!r} is a JSON {type(summary[key]).__name__}, not an object; expected "
                                 "the summary.json of a run")
    return summary


def _section(mapping: Mapping[str, Any], key: str) -> dict[str, Any]:
    value = mapping.get(key)
    return value if isinstance(value, dict) else {}


@dataclass(frozen=True)
class RunData:
    """A run folder read back: the typed ``steps.csv`` table and ``summary.json``.

    Attributes
    ----------
    folder : Path
        The run folder.
    steps : StepTable
        ``steps.csv``.
    summary : dict
        ``summary.json`` (a JSON object; use the properties below for its common fields).
    """

    folder: Path
    steps: StepTable
    summary: dict[str, Any]

    @property
    def run_dir(self) -> Path:
        """The run folder (the name the export uses)."""
        return self.folder

    @property
    def rows(self) -> list[StepRow]:
        """``steps.csv`` rows as Python values (None where empty); see :meth:`StepTable.rows`."""
        return self.steps.rows()

    def branches(self) -> StepTable | None:
        """``branches.csv`` (the kept branches' predicted poses per slot), None if the run has none."""
        path = self.folder / BRANCHES_CSV
        if not path.is_file():
            return None
        return read_steps(path, [c.name for c in BRANCH_COLUMNS], expected="the branches.csv of a run")

    def team(self) -> StepTable | None:
        """``team.csv`` (a row per observation k and UAV, :data:`TEAM_COLUMNS`), None if the run is no team's.

        One written before ``uav_z`` has none.
        """
        path = self.folder / TEAM_CSV
        return read_table(path, TEAM_COLUMNS, expected="the team.csv of a team's run",
                          optional=TEAM_Z_COLUMNS) if path.is_file() else None

    def targets(self) -> StepTable | None:
        """``targets.csv`` (a row per observation k and target, :data:`TARGET_COLUMNS`), None if there is none.

        One written before ``target_z`` has none.
        """
        path = self.folder / TARGETS_CSV
        return read_table(path, TARGET_COLUMNS, expected="the targets.csv of a team's run",
                          optional=TEAM_Z_COLUMNS) if path.is_file() else None

    @property
    def metrics(self) -> dict[str, Any]:
        """``summary.json["metrics"]`` ({} for a failed batch run)."""
        return _section(self.summary, "metrics")

    @property
    def config(self) -> dict[str, Any]:
        """``summary.json["config"]``: the run's resolved configuration."""
        return _section(self.summary, "config")

    @property
    def labels(self) -> dict[str, Any]:
        """The grid values of a batch run (``summary.json["labels"]``; {} for ``covert-sumo run``)."""
        return _section(self.summary, "labels")

    @cached_property
    def shape(self) -> tuple[float, float, float]:
        """Zone (R1 [m], R2 [m], μ [rad]) of the run (paper defaults if not recorded)."""
        s = _section(self.config, "zone") or _section(self.config, "shape")  # mission model; runs before it
        return (float(s.get("r1_m", _PAPER_SHAPE[0])), float(s.get("r2_m", _PAPER_SHAPE[1])),
                float(s.get("mu_rad", _PAPER_SHAPE[2])))

    @property
    def slot_s(self) -> float:
        """Slot length δ [s]."""
        return float(self._uav.get("slot_s", 1.0))

    @property
    def v_max(self) -> float:
        """The UAV's Vmax [m/s] (NaN if not recorded)."""
        return float(self._uav.get("v_max", math.nan))

    @property
    def _uav(self) -> dict[str, Any]:
        """The UAV's limits: ``config["uav"]`` (mission model), ``config["limits"]`` in runs before it."""
        return _section(self.config, "uav") or _section(self.config, "limits")

    @property
    def from_osm(self) -> bool:
        """The network was built from OpenStreetMap data (the attribution is due)."""
        return bool(self.metrics.get("from_osm", False))

    @property
    def planner(self) -> str:
        """Planner name ("" if not recorded)."""
        planner = self.config.get("planner")
        name = planner.get("name") if isinstance(planner, dict) else planner  # mission model: [planner] name
        return str(name or self.metrics.get("planner") or "")

    @property
    def network(self) -> str | None:
        """The SUMO network recorded by the run (a batch SUMO run records it under ``run``), if any."""
        net = self.metrics.get("network") or _section(_section(self.summary, "run"), "metrics").get("network")
        return net if isinstance(net, str) and net else None

    @property
    def title(self) -> str:
        """Route label (or folder name), planner, predictor, λ and seed, as a title line."""
        m = self.metrics
        parts = [str(m.get("route_label") or self.folder.name)]
        if m.get("planner"):
            parts.append(f"planner {m['planner']}")
        if m.get("predictor"):
            parts.append(f"predictor {m['predictor']}")
        if m.get("lambda") is not None:
            parts.append(f"lambda {m['lambda']:g}")
        if m.get("seed") is not None:
            parts.append(f"seed {m['seed']}")
        return ", ".join(parts)


def read_run(folder: str | os.PathLike[str], *, files: Sequence[str] = (SUMMARY_JSON, STEPS_CSV),
             columns: Sequence[str] = (), expected: str = RUN_EXPECTED) -> RunData:
    """Read a run folder.

    Parameters
    ----------
    folder : path-like
        A folder of ``covert-sumo run`` or a batch's ``runs/<key>``.
    files : sequence of str
        Files that must exist, checked in this order (``steps.csv`` and ``summary.json`` are read).
    columns : sequence of str
        ``steps.csv`` columns that must exist.
    expected : str
        What the folder should have been, for the error messages.

    Returns
    -------
    RunData
        The typed table and the summary.

    Raises
    ------
    InputFileError
        The folder or a file is missing, a file is damaged, or ``steps.csv`` has no rows.
    """
    path = Path(folder)
    if not path.is_dir():
        raise InputFileError(f"{path}: run folder not found; expected {expected}")
    for name in files:
        if not (path / name).is_file():
            hint = ""
            if name == STEPS_CSV and (path / SUMMARY_JSON).is_file():
                status = read_summary(path / SUMMARY_JSON).get("status")
                hint = " (a failed run has none)" if status == "failed" else ""
            raise InputFileError(f"{path}: no {name}{hint}; expected {expected} ({', '.join(files)})")
    summary = read_summary(path / SUMMARY_JSON)
    steps = read_steps(path / STEPS_CSV, columns)
    if len(steps) == 0:
        raise InputFileError(f"{path / STEPS_CSV}: no rows; expected at least one observation")
    return RunData(path, steps, summary)
