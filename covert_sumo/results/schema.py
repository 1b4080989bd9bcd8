"""The run-folder schema: the ``steps.csv`` columns, the file names of a run folder, the map attribution.

One :class:`Column` per ``steps.csv`` column (name, dtype, unit, description, and whether it
describes the slot [t_k, t_k+1] flown from observation k, so that it is empty in the last row).
:data:`STEP_COLUMNS` is the header of a co-simulated (SUMO) run, in file order;
:data:`SYNTHETIC_STEP_COLUMNS` the header of a synthetic batch run, a subsequence of it (the
synthetic roads have no SUMO time, no z, no lon/lat, no lanes and no prediction error). A team's
``team.csv`` and ``targets.csv`` (:data:`TEAM_COLUMNS`, :data:`TARGET_COLUMNS`) have every column
in every run; a synthetic team's leaves their z (:data:`TEAM_Z_COLUMNS`) empty.

Serialisation (:mod:`covert_sumo.serialise`): an empty cell is a missing value (``None`` or
NaN), floats keep 10 significant digits, booleans are ``True``/``False``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

DType = Literal["int", "float", "bool", "str"]

# -- file names of a run folder -----------------------------------------------------------------------------------
STEPS_CSV = "steps.csv"
SUMMARY_JSON = "summary.json"
FCD_XML = "uav_fcd.xml"
TRACKS_PNG = "tracks.png"
STEPS_PARQUET = "steps.parquet"  # written too where pyarrow is importable
RUN_FILES = (STEPS_CSV, SUMMARY_JSON, FCD_XML, TRACKS_PNG)  # every co-simulated run folder, in this order
BRANCHES_CSV = "branches.csv"  # written where a prediction kept several branches (BRANCH_COLUMNS)
TEAM_CSV = "team.csv"  # written by a team's run (TEAM_COLUMNS)
TARGETS_CSV = "targets.csv"  # written beside team.csv (TARGET_COLUMNS)
GEOJSON_FILE = "tracks.geojson"
GEOJSON_LAYER_FILES = {"tracks": GEOJSON_FILE, "steps": "steps.geojson", "zones": "zones.geojson"}  # layer -> file
KML_FILE = "tracks.kml"
GPX_FILE = "tracks.gpx"
REPLAY_FILE = "replay.html"
DATAPACKAGE_FILE = "datapackage.json"  # Frictionless Data Package describing steps.csv
GEO_FCD_FILE = "uav_fcd_geo.xml"  # uav_fcd.xml with x = lon, y = lat (sumo --fcd-output.geo)
# by format (geojson: the first of its GEOJSON_LAYER_FILES)
EXPORT_FILES = {"datapackage": DATAPACKAGE_FILE, "fcd": GEO_FCD_FILE, "geojson": GEOJSON_FILE, "kml": KML_FILE,
                "gpx": GPX_FILE, "html": REPLAY_FILE}
EXPORT_FILE_NAMES = frozenset({*EXPORT_FILES.values(), *GEOJSON_LAYER_FILES.values()})  # every file an export writes

WIND_TABLES_MD = "wind.md"  # results/wind/: the wind study's pooled tables (covert_sumo.studies.wind_study)

OSM_ATTRIBUTION = "© OpenStreetMap contributors, ODbL 1.0"  # required wherever OSM-derived data is shown


@dataclass(frozen=True)
class Column:
    """One ``steps.csv`` column.

    Attributes
    ----------
    name : str
        Header name.
    dtype : {"int", "float", "bool", "str"}
        Type of the values (missing values are empty cells).
    unit : str
        Unit of the values ("" when dimensionless or text).
    description : str
        What the value is.
    per_slot : bool
        The value describes the slot [t_k, t_k+1] flown from observation k: empty in the last row.
    """

    name: str
    dtype: DType
    unit: str
    description: str
    per_slot: bool = False


def _c(name: str, dtype: DType, unit: str, description: str, per_slot: bool = False) -> Column:
    return Column(name, dtype, unit, description, per_slot)


COLUMNS: tuple[Column, ...] = (
    _c("time_s", "float", "s", "SUMO time t_k of observation k"),
    _c("slot", "int", "", "observation index k = 0..K"),
    _c("target_x", "float", "m", "target x (network coordinates)"),
    _c("target_y", "float", "m", "target y (network coordinates)"),
    _c("target_z", "float", "m", "target z (above sea level on networks with elevation, else 0)"),
    _c("target_pitch", "float", "rad", "the road's slope under the target, up positive"),
    _c("target_lon", "float", "deg", "target longitude (SUMO's conversion; empty without a geo projection)"),
    _c("target_lat", "float", "deg", "target latitude (SUMO's conversion; empty without a geo projection)"),
    _c("target_heading", "float", "rad", "target heading, counter-clockwise from +x"),
    _c("target_speed", "float", "m/s", "measured target speed"),
    _c("target_edge", "str", "", "SUMO edge of the target"),
    _c("target_lane", "str", "", "SUMO lane of the target"),
    _c("target_faster_than_vmax", "bool", "", "measured target speed > Vmax: the UAV cannot keep up"),
    _c("uav_x", "float", "m", "UAV x"),
    _c("uav_y", "float", "m", "UAV y"),
    _c("uav_z", "float", "m", "UAV z (same reference as target_z)"),
    _c("uav_lon", "float", "deg", "UAV longitude"),
    _c("uav_lat", "float", "deg", "UAV latitude"),
    _c("uav_heading", "float", "rad", "UAV heading, counter-clockwise from +x"),
    _c("uav_speed", "float", "m/s", "UAV linear speed nu over the slot", True),
    _c("uav_climb_rate", "float", "m/s", "UAV climb rate over the slot", True),
    _c("turn_rate", "float", "rad/s", "turn rate omega during the arc (+-Wmax or 0)", True),
    _c("arc_angle", "float", "rad", "arc angle tau of the slot's manoeuvre", True),
    _c("d", "float", "m", "horizontal UAV-target distance, eq. (4)"),
    _c("alpha", "float", "rad", "angle of the UAV in the target's frame, eq. (5)"),
    _c("d_3d", "float", "m", "slant UAV-target distance"),
    _c("elevation", "float", "rad", "elevation of the UAV seen from the target"),
    _c("abs_dalpha", "float", "rad/slot", "|delta alpha| over the slot", True),
    _c("abs_dd", "float", "m/slot", "|delta d| over the slot", True),
    _c("disguise", "float", "1/slot", "disguise kappa = eta |delta alpha| + |delta d|", True),
    _c("abs_dalpha_3d", "float", "rad/slot", "3-D |delta alpha3| over the slot", True),
    _c("abs_dd_3d", "float", "m/slot", "3-D |delta d3| over the slot", True),
    _c("disguise_3d", "float", "1/slot", "3-D disguise kappa3", True),
    _c("objective_term", "float", "m", "objective term nu delta - lambda kappa of the slot", True),
    _c("energy_j", "float", "J", "propulsion energy of the slot", True),
    _c("in_zone", "bool", "", "UAV in the nominal zone Phi(q[k]) at t_k"),
    _c("out_cause", "str", "", "empty when in zone; approach, zone-faster-than-vmax or zone-slower-than-vmin "
       "(physics), or planning"),
    _c("phase", "str", "", "approach, track or recovery", True),
    _c("replanned", "bool", "", "a replan was decided at t_k", True),
    _c("replan_reason", "str", "", "why the replan at t_k was made (empty: no replan)", True),
    _c("prediction_error_m", "float", "m", "measured target at t_k vs the pose predicted for t_k (nearest branch)",
       True),
    _c("prediction_branches", "int", "", "routes kept by the prediction the slot's plan rests on (1: one route)",
       True),
    _c("prediction_true_branch_weight", "float", "",
       "weight that prediction gave the branch the target then took (evaluation only; empty: no branches)", True),
    _c("planner_ms", "float", "ms", "planner wall time (the only non-deterministic column)", True),
    _c("zone_speed", "float", "m/s", "speed of the zone centre over the slot", True),
    _c("tracking_error_m", "float", "m",
       "UAV vs its planned path at the slot's end (0 when flown exactly; covert_sumo.control)", True),
    _c("airspeed_mps", "float", "m/s", "mean airspeed over the slot (uav_speed when flown exactly)", True),
    _c("ground_speed_mps", "float", "m/s", "mean ground speed over the slot", True),
    _c("wind_x_mps", "float", "m/s", "mean air velocity x over the slot (steady wind plus gusts)", True),
    _c("wind_y_mps", "float", "m/s", "mean air velocity y over the slot (steady wind plus gusts)", True),
)
COLUMN = {c.name: c for c in COLUMNS}
# branches.csv: per slot k flown, one row per branch of the prediction in force, its pose predicted for t_k+1
BRANCH_COLUMNS: tuple[Column, ...] = (
    _c("slot", "int", "", "observation index k + 1 the pose is predicted for"),
    _c("predicted_at_slot", "int", "", "observation index the prediction was made at"),
    _c("branch", "str", "", "the branch, by the road it takes next (the start hedge's: waits and starts, "
                            "or '<road> starts')"),
    _c("weight", "float", "", "the branch's probability (the slot's branches sum to 1)"),
    _c("x", "float", "m", "predicted target x"),
    _c("y", "float", "m", "predicted target y"),
    _c("heading", "float", "rad", "predicted target heading, counter-clockwise from +x"),
    _c("uncertainty_m", "float", "m", "radius e of the prediction disc"),
    _c("heading_uncertainty_rad", "float", "rad", "heading uncertainty sigma"),
)
# team.csv: a team's run ([team] uavs > 1), one row per observation k = 0..K and UAV (covert_sumo.team)
TEAM_COLUMNS: tuple[Column, ...] = (
    _c("slot", "int", "", "observation index k = 0..K"),
    _c("uav", "int", "", "the UAV, 0..K-1 (UAV 0 is the one of steps.csv)"),
    _c("uav_x", "float", "m", "UAV x"),
    _c("uav_y", "float", "m", "UAV y"),
    _c("uav_z", "float", "m", "UAV z: UAV 0's (steps.csv uav_z) plus uav_layer_m (same reference as target_z)"),
    _c("uav_layer_m", "float", "m", "height of the UAV's altitude layer above UAV 0's (0 without layers)"),
    _c("uav_heading", "float", "rad", "UAV heading, counter-clockwise from +x"),
    _c("in_zone", "bool", "", "UAV in some target's nominal zone Phi(q[k]) at t_k"),
    _c("nearest_uav_m", "float", "m", "horizontal distance to the nearest other UAV at t_k"),
    _c("role", "str", "", "assigned (covers a target) or relay over the slot", True),
    _c("target", "int", "", "the target the UAV covers (assigned) or relays for over the slot, 0..M-1", True),
    _c("relay_rank", "int", "", "a relay's rank (1: the first branch the assigned UAV does not cover)", True),
    _c("min_separation_m", "float", "m", "least distance to another UAV over the slot (sub-slot samples; 3-D with "
                                          "layers)", True),
    _c("uav_speed", "float", "m/s", "UAV linear speed nu over the slot", True),
    _c("disguise", "float", "1/slot", "disguise kappa against that target over the slot", True),
    _c("energy_j", "float", "J", "propulsion energy of the slot", True),
    _c("phase", "str", "", "approach, track or recovery (against the zones the UAV planned in)", True),
    _c("replan_reason", "str", "", "why the UAV replanned at t_k (team: because the team did; empty: none)", True),
)

TARGET_COLUMNS: tuple[Column, ...] = (
    _c("slot", "int", "", "observation index k = 0..K"),
    _c("target", "int", "", "the target, 0..M-1 (target 0 is the one of steps.csv)"),
    _c("target_x", "float", "m", "target x (SUMO's front bumper)"),
    _c("target_y", "float", "m", "target y"),
    _c("target_z", "float", "m", "target z: SUMO's (getPosition3D; above sea level on networks with elevation, "
                                 "else 0)"),
    _c("target_heading", "float", "rad", "target heading, counter-clockwise from +x"),
    _c("assigned_uav", "int", "", "the UAV assigned to the target over the slot (empty: none)", True),
    _c("covered", "bool", "", "some UAV ends the slot in the target's nominal zone Phi(q[k+1])", True),
    _c("covered_by", "int", "", "the UAV that covers it: the assigned one if in the zone, else the lowest-numbered "
                                "one in it (empty: uncovered)", True),
    _c("exposure", "int", "", "UAVs in the target's nominal zone at the slot's end", True),
)
STEP_COLUMNS: tuple[str, ...] = tuple(c.name for c in COLUMNS)  # header of a co-simulated run
_NOT_SYNTHETIC = frozenset({
    "time_s", "target_z", "target_pitch", "target_lon", "target_lat", "target_speed", "target_edge", "target_lane",
    "target_faster_than_vmax", "uav_z", "uav_lon", "uav_lat", "uav_climb_rate", "d_3d", "elevation",
    "abs_dalpha_3d", "abs_dd_3d", "disguise_3d", "prediction_error_m", "prediction_true_branch_weight"})
SYNTHETIC_STEP_COLUMNS: tuple[str, ...] = tuple(n for n in STEP_COLUMNS if n not in _NOT_SYNTHETIC)
# team.csv, targets.csv: columns empty in a synthetic run's (no z, as in steps.csv) and absent in earlier folders
TEAM_Z_COLUMNS = frozenset(c.name for c in (*TEAM_COLUMNS, *TARGET_COLUMNS) if c.name in _NOT_SYNTHETIC)
NONDETERMINISTIC_COLUMNS = ("planner_ms",)
POSE_COLUMNS = ("slot", "target_x", "target_y", "target_heading", "uav_x", "uav_y", "uav_heading")  # every run has


def vehicle_id(role: str, index: int) -> str:
    """A vehicle's id in ``uav_fcd.xml`` and the exports: ``uav``, ``target`` for index 0, else ``uav1``, ..."""
    return role if index == 0 else f"{role}{index}"


def columns_of(dtype: DType) -> frozenset[str]:
    """Names of the schema's columns of type ``dtype``."""
    return frozenset(c.name for c in COLUMNS if c.dtype == dtype)
