"""The typed ``steps.csv`` table: one numpy array per column, typed by the schema, with its missing cells.

Arrays by :data:`~covert_sumo.results.schema.Column.dtype`: ``float`` float64 (NaN where missing),
``int`` int64 (0 where missing), ``bool`` bool (False where missing), ``str`` object arrays of
str ("" where missing). :meth:`StepTable.missing` tells which cells were empty; :meth:`StepTable.rows`
gives Python values with None there. Columns outside the schema are float when every cell
parses as a number, else str.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from covert_sumo.results.schema import COLUMN, DType

Value = float | int | bool | str | None  # one cell as a Python value (None: empty)
StepRow = dict[str, Value]


class CellError(ValueError):
    """A cell that does not hold a value of its column's type (the reader names the file)."""


def dtype_of(name: str) -> DType | None:
    """Return the schema's dtype of column ``name`` (None outside the schema)."""
    column = COLUMN.get(name)
    return column.dtype if column is not None else None


def _parse(dtype: DType, text: str) -> Value:
    if text == "":
        return None
    if dtype == "str":
        return text
    if dtype == "bool":
        if text not in ("True", "False"):
            raise CellError(f"{text!r} is not True or False")
        return text == "True"
    if dtype == "int":
        try:
            return int(text)
        except ValueError:
            raise CellError(f"{text!r} is not an integer") from None
    try:
        return float(text)
    except ValueError:
        raise CellError(f"{text!r} is not a number") from None


def _guess(texts: Sequence[str]) -> DType:
    """Dtype of a column outside the schema: float if every non-empty cell is a number, else str."""
    try:
        for t in texts:
            if t != "":
                float(t)
    except ValueError:
        return "str"
    return "float"


def _array(dtype: DType, values: Sequence[Value]) -> tuple[npt.NDArray[Any], npt.NDArray[np.bool_]]:
    """(values, missing) arrays of one column; NaN floats count as missing (they are written empty)."""
    missing = np.array([_is_missing(v) for v in values], dtype=bool)
    if dtype == "float":
        return np.array([math.nan if m else float(v) for v, m in zip(values, missing, strict=True)],  # type: ignore[arg-type]
                        dtype=np.float64), missing
    if dtype == "int":
        return np.array([0 if m else int(v) for v, m in zip(values, missing, strict=True)], dtype=np.int64), missing  # type: ignore[arg-type]
    if dtype == "bool":
        return np.array([False if m else bool(v) for v, m in zip(values, missing, strict=True)], dtype=bool), missing
    out = np.empty(len(values), dtype=object)
    out[:] = ["" if m else str(v) for v, m in zip(values, missing, strict=True)]
    return out, missing


@dataclass(frozen=True)
class StepTable:
    """A ``steps.csv`` table: one row per observation k = 0..K, typed columns (see the module docstring).

    ``table["uav_x"]`` is the column's array; ``"d_3d" in table`` tests for a column.
    """

    names: tuple[str, ...]
    values: Mapping[str, npt.NDArray[Any]]
    missing_cells: Mapping[str, npt.NDArray[np.bool_]]

    @classmethod
    def from_values(cls, names: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> StepTable:
        """Return the table of in-memory rows (Python or numpy values; None or NaN where missing)."""
        values: dict[str, npt.NDArray[Any]] = {}
        missing: dict[str, npt.NDArray[np.bool_]] = {}
        for name in names:
            column = [_plain(r.get(name)) for r in rows]
            dtype = dtype_of(name) or ("str" if any(isinstance(v, str) for v in column) else "float")
            values[name], missing[name] = _array(dtype, column)
        return cls(tuple(names), values, missing)

    @classmethod
    def from_text(cls, names: Sequence[str], rows: Sequence[Sequence[str]]) -> StepTable:
        """Return the table of CSV cells; :class:`CellError` names the row and column of a bad cell."""
        values: dict[str, npt.NDArray[Any]] = {}
        missing: dict[str, npt.NDArray[np.bool_]] = {}
        for i, name in enumerate(names):
            texts = [r[i] for r in rows]
            dtype = dtype_of(name) or _guess(texts)
            parsed: list[Value] = []
            for k, text in enumerate(texts):
                try:
                    parsed.append(_parse(dtype, text))
                except CellError as exc:
                    raise CellError(f"row {k + 2}, column {name}: {exc} (a {dtype} column)") from None
            values[name], missing[name] = _array(dtype, parsed)
        return cls(tuple(names), values, missing)

    def __len__(self) -> int:
        return len(self.values[self.names[0]]) if self.names else 0

    def __getitem__(self, name: str) -> npt.NDArray[Any]:
        return self.values[name]

    def __contains__(self, name: object) -> bool:
        return name in self.values

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def missing(self, name: str) -> npt.NDArray[np.bool_]:
        """Return True where column ``name``'s cell is empty."""
        return self.missing_cells[name]

    def present(self, name: str) -> bool:
        """Column ``name`` exists and has at least one value."""
        return name in self.values and not bool(np.all(self.missing_cells[name]))

    @cached_property
    def _rows(self) -> list[StepRow]:
        columns = {n: [None if m else v
                       for v, m in zip(self.values[n].tolist(), self.missing_cells[n].tolist(), strict=True)]
                   for n in self.names}
        return [{n: columns[n][k] for n in self.names} for k in range(len(self))]

    def rows(self) -> list[StepRow]:
        """Return the rows as dicts of Python values in header order (None where empty); do not modify them."""
        return self._rows

    def to_pandas(self) -> Any:
        """Return the table as a pandas DataFrame (nullable dtypes: Int64, boolean, string; float NaN where empty)."""
        import pandas as pd

        data: dict[str, Any] = {}
        for name in self.names:
            dtype = dtype_of(name) or ("str" if self.values[name].dtype == object else "float")
            if dtype == "float":
                data[name] = pd.array(self.values[name], dtype="Float64").astype("float64")
            else:
                kind = {"int": "Int64", "bool": "boolean", "str": "string"}[dtype]
                series = pd.Series(self.values[name], dtype=object if dtype == "str" else None)
                data[name] = series.astype(kind).mask(self.missing_cells[name])
        return pd.DataFrame(data, columns=list(self.names))


def _is_missing(value: Value) -> bool:
    """Written as an empty cell: None, "", NaN or an infinite float (see :func:`covert_sumo.serialise.csv_cell`)."""
    return value is None or value == "" or (isinstance(value, float) and not math.isfinite(value))


def _plain(value: Any) -> Any:
    """Numpy scalars as Python values."""
    return value.item() if isinstance(value, np.generic) else value
