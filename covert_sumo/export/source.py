"""The run folder as the export reads it: the files and columns it needs, and the altitudes of both tracks."""

from __future__ import annotations

import os

from covert_sumo.export.style import is_finite
from covert_sumo.results.reader import RunData
from covert_sumo.results.reader import read_run as read_run_folder
from covert_sumo.results.schema import FCD_XML, STEPS_CSV, SUMMARY_JSON

RUN_FILES = (STEPS_CSV, SUMMARY_JSON, FCD_XML)  # what an export needs of a run folder
REQUIRED_COLUMNS = ("time_s", "slot", "target_x", "target_y", "target_heading", "uav_x", "uav_y", "uav_heading")
ROLES = ("target", "uav")


def read_run(run_dir: str | os.PathLike[str]) -> RunData:
    """Read ``steps.csv`` and ``summary.json`` of a run folder; :class:`InputFileError` if unusable."""
    return read_run_folder(run_dir, files=RUN_FILES, columns=REQUIRED_COLUMNS)


def track_altitudes(run: RunData) -> tuple[dict[str, list[float]], bool] | None:
    """Z [m] per observation of the ``target`` and the ``uav``, and whether the network has elevation.

    None when a z is missing. On a network without elevation (every target z is 0) the values
    are heights above the ground; with elevation (a DEM, the hill road) they are above sea level.
    """
    tracks: dict[str, list[float]] = {}
    for role in ROLES:
        name = f"{role}_z"
        if name not in run.steps or run.steps.missing(name).any():
            return None
        tracks[role] = [float(z) for z in run.steps[name]]
    if not all(is_finite(z) for zs in tracks.values() for z in zs):
        return None
    return tracks, any(z != 0.0 for z in tracks["target"])
