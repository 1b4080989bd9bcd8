"""``datapackage.json``: the schemas of ``steps.csv`` (a team's ``team.csv``, ``targets.csv``), a Frictionless package.

Generated from the column schemas (:data:`covert_sumo.results.schema.COLUMNS`, ``TEAM_COLUMNS``,
``TARGET_COLUMNS``), in the order
of the file's own header: each field's name, type (``number``, ``integer``, ``boolean`` with
``True``/``False`` cells, ``string``), ``description`` and ``unit`` (a custom property:
``m``, ``m/s``, ``rad``, ...; absent when dimensionless or text). Empty cells are missing
values (the slot columns of the last row, lon/lat without a geo projection). Any Frictionless
tool (``frictionless validate datapackage.json``) checks the CSV against it.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path
from typing import Any

from covert_sumo.atomic import write_text_atomic
from covert_sumo.results.reader import RunData
from covert_sumo.results.schema import (
    COLUMN,
    OSM_ATTRIBUTION,
    STEPS_CSV,
    TARGET_COLUMNS,
    TARGETS_CSV,
    TEAM_COLUMNS,
    TEAM_CSV,
    Column,
)

TEAM_COLUMN = {c.name: c for c in TEAM_COLUMNS}
TARGET_COLUMN = {c.name: c for c in TARGET_COLUMNS}
FIELD_TYPES = {"float": "number", "int": "integer", "bool": "boolean", "str": "string"}  # column dtype -> Table Schema


def _fields(names: list[str], columns: dict[str, Column]) -> list[dict[str, Any]]:
    """Table Schema fields of a CSV header ``names`` from its declared ``columns`` (an unknown one as ``any``)."""
    fields: list[dict[str, Any]] = []
    for name in names:
        column = columns.get(name)
        if column is None:  # a column this version does not know: described as what it is
            fields.append({"name": name, "type": "any"})
            continue
        field: dict[str, Any] = {"name": name, "type": FIELD_TYPES[column.dtype], "description": column.description}
        if column.unit:
            field["unit"] = column.unit
        if column.dtype == "bool":
            field.update(trueValues=["True"], falseValues=["False"])
        fields.append(field)
    return fields


def _resource(name: str, path: str, description: str, fields: list[dict[str, Any]],
              key: list[str]) -> dict[str, Any]:
    return {"name": name, "path": path, "profile": "tabular-data-resource", "format": "csv", "mediatype": "text/csv",
            "encoding": "utf-8", "description": description,
            "schema": {"fields": fields, "missingValues": [""], "primaryKey": key}}


def datapackage_dict(run: RunData) -> dict[str, Any]:
    """The data package of a run folder's ``steps.csv`` and, for a team, ``team.csv`` and ``targets.csv``."""
    resources = [_resource("steps", STEPS_CSV, "one row per observation k = 0..K: the state at t_k and the slot "
                           "[t_k, t_k+1] flown from it", _fields(list(run.steps.names), COLUMN), ["slot"])]
    tables = ((TEAM_CSV, "team", "one row per observation k = 0..K and UAV of the team: its state at t_k and the "
               "slot flown from it", TEAM_COLUMN, ["slot", "uav"]),
              (TARGETS_CSV, "targets", "one row per observation k = 0..K and target: its pose at t_k and who "
               "covers it over the slot from there", TARGET_COLUMN, ["slot", "target"]))
    for file_name, name, description, columns, key in tables:
        path = run.folder / file_name
        if path.is_file():
            with path.open(encoding="utf-8", newline="") as stream:
                header = next(csv.reader(stream), [])
            resources.append(_resource(name, file_name, description, _fields(header, columns), key))
    package: dict[str, Any] = {
        "profile": "tabular-data-package",
        "name": re.sub(r"[^a-z0-9._-]+", "-", run.folder.name.lower()).strip("-") or "run",
        "title": run.title,
        "resources": resources,
    }
    if run.from_osm:
        package["sources"] = [{"title": f"OpenStreetMap road network, {OSM_ATTRIBUTION}",
                               "path": "https://www.openstreetmap.org/copyright"}]
    return package


def write_datapackage(run: RunData, path: Path) -> Path:
    """Write :func:`datapackage_dict` to ``path`` atomically; returns ``path``."""
    return write_text_atomic(path, json.dumps(datapackage_dict(run), indent=1, ensure_ascii=False) + "\n")
