"""Batch experiments: scenario grids (TOML), resumable parallel runs (local processes or Dask), aggregates.

- :mod:`~covert_sumo.batch.scenario`: load a ``scenarios/*.toml`` file, validate it, expand its grid
  into runs keyed by a stable configuration hash;
- :mod:`~covert_sumo.batch.execute`: run one mission (synthetic road or SUMO) in a worker;
- :mod:`~covert_sumo.batch.store`: the batch folder, atomic per-run folders, resume states, lock;
- :mod:`~covert_sumo.batch.runner`: local process pool or Dask, progress bar with ETA;
- :mod:`~covert_sumo.batch.aggregate`: per-run and per-group tables with mean and 95 % CI.
"""

from .aggregate import METRICS, group_rows, mean_ci95, read_aggregate_csv, run_rows, write_aggregate
from .runner import BatchResult, batch_folder, run_batch, sessions
from .scenario import RunSpec, Scenario, config_hash, load_scenario
from .store import RunStore

__all__ = ["METRICS", "BatchResult", "RunSpec", "RunStore", "Scenario", "batch_folder", "config_hash",
           "group_rows", "load_scenario", "mean_ci95", "read_aggregate_csv", "run_batch", "run_rows", "sessions",
           "write_aggregate"]
