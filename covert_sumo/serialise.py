"""Plain JSON values and CSV cells of result records (run summaries, ``steps.csv`` rows).

Both writers of run folders (:mod:`covert_sumo.sim.output` and the batch executor) use these,
so a value is written the same way wherever it appears: non-finite floats become JSON
``null`` and empty CSV cells, floats keep 10 significant digits, booleans are ``True``/``False``.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np


def json_safe(value: Any) -> Any:
    """``value`` as plain JSON types (dicts, lists, str, int, float, bool, None); NaN/inf become None."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(float(value)) else None
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def csv_cell(value: Any) -> str:
    """CSV text of a value: '' for None/NaN, 10 significant digits for floats, True/False for booleans."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "True" if value else "False"
    if isinstance(value, (float, np.floating)):
        return "" if not math.isfinite(float(value)) else format(float(value), ".10g")
    return str(value)


def csv_table_text(rows: Sequence[Mapping[str, Any]], header: Sequence[str],
                   cell: Callable[[Any], str] = csv_cell) -> str:
    """CSV text (Unix line ends) of ``rows`` under ``header``; a missing key is an empty cell, values by ``cell``."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([cell(row.get(c)) for c in header])
    return buf.getvalue()
