"""Plain JSON values and CSV cells of result records (run summaries, ``steps.csv`` rows).

Both writers of run folders (:mod:`covert_sumo.sim.output` and the batch executor) use these,
so a value is written the same way wherever it appears: non-finite floats become JSON
``null`` and empty CSV cells, floats keep 10 significant digits, booleans are ``True``/``False``.
"""

from __future__ import annotations

import math
import os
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
