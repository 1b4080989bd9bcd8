"""Number and table-cell formatting of the report's Markdown."""

from __future__ import annotations

import math
from typing import Any


def _f(value: float, decimals: int = 2) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{decimals}f}"


def _ci(rec: dict[str, Any] | None, metric: str, decimals: int = 2, scale: float = 1.0) -> str:
    assert rec is not None, "no group record"  # the tables only ask for the groups the batch has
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
