"""The run folder: its schema (``steps.csv`` columns, file names, attribution), its one writer and its one reader.

Layer: above the numerical core (it writes a :class:`~covert_sumo.mission.MissionResult`), below
the SUMO layer and everything that reads run folders (export, studies, CLI). Imports nothing
from SUMO; matplotlib only inside :mod:`covert_sumo.results.figure`'s functions.

- :mod:`~covert_sumo.results.schema`: :class:`Column`, :data:`COLUMNS`, :data:`STEP_COLUMNS`,
  :data:`SYNTHETIC_STEP_COLUMNS`, the file names, :data:`OSM_ATTRIBUTION`;
- :mod:`~covert_sumo.results.writer`: :func:`steps_csv_bytes`, :func:`steps_csv_text`,
  :func:`step_table`, :func:`write_steps_parquet`;
- :mod:`~covert_sumo.results.reader`: :func:`read_run` → :class:`RunData`, :func:`read_steps` →
  :class:`StepTable`, :func:`read_summary`;
- :mod:`~covert_sumo.results.figure`: ``tracks.png`` and :func:`draw_network`.
"""

from covert_sumo.results.reader import RunData, read_run, read_steps, read_summary
from covert_sumo.results.schema import (
    COLUMN,
    COLUMNS,
    EXPORT_FILES,
    NONDETERMINISTIC_COLUMNS,
    OSM_ATTRIBUTION,
    RUN_FILES,
    STEP_COLUMNS,
    STEPS_CSV,
    STEPS_PARQUET,
    SUMMARY_JSON,
    SYNTHETIC_STEP_COLUMNS,
    Column,
)
from covert_sumo.results.table import StepRow, StepTable
from covert_sumo.results.writer import step_rows, step_table, steps_csv_bytes, steps_csv_text, write_steps_parquet

__all__ = [
    "COLUMN", "COLUMNS", "EXPORT_FILES", "NONDETERMINISTIC_COLUMNS", "OSM_ATTRIBUTION", "RUN_FILES", "STEPS_CSV",
    "STEPS_PARQUET", "STEP_COLUMNS", "SUMMARY_JSON", "SYNTHETIC_STEP_COLUMNS", "Column", "RunData", "StepRow",
    "StepTable", "read_run", "read_steps", "read_summary", "step_rows", "step_table", "steps_csv_bytes",
    "steps_csv_text", "write_steps_parquet",
]
