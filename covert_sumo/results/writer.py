"""The one writer of ``steps.csv`` (and ``steps.parquet``), for co-simulated and synthetic missions.

A row per observation k = 0..K of a :class:`~covert_sumo.mission.MissionResult`: the state at t_k,
and the slot [t_k, t_k+1] flown from it (the schema's per-slot columns, empty in the last row).
A co-simulated run passes the per-observation SUMO columns its co-simulation recorded
(``columns``: ``time_s``, ``target_z``, lon/lat, lanes, the 3-D metrics, ...) and the zone shape
(so row 0 has the in-zone flag of the start); its header is
:data:`~covert_sumo.results.schema.STEP_COLUMNS`. A synthetic mission passes neither; its header is
:data:`~covert_sumo.results.schema.SYNTHETIC_STEP_COLUMNS` and row 0 has no in-zone flag. Values
are written by :func:`covert_sumo.serialise.csv_cell`.

A team's ``team.csv`` and ``targets.csv`` (:func:`team_files`) follow the same rule: with the
co-simulation's columns (UAV 0's ``uav_z``) and every target's observations they have ``uav_z``
and ``target_z`` [m]; a synthetic team's leave those empty.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from covert_sumo.geometry import relative_angle, relative_distance
from covert_sumo.metrics import CAUSE_APPROACH
from covert_sumo.mission import MissionResult, SlotDecision
from covert_sumo.model import Mission
from covert_sumo.prediction import TargetObservation
from covert_sumo.results.schema import (
    BRANCH_COLUMNS,
    COLUMN,
    STEP_COLUMNS,
    SYNTHETIC_STEP_COLUMNS,
    TARGET_COLUMNS,
    TARGETS_CSV,
    TEAM_COLUMNS,
    TEAM_CSV,
)
from covert_sumo.results.table import StepTable
from covert_sumo.serialise import csv_table_text
from covert_sumo.team.metrics import disguise_per_target, flown_tracks, separation_per_uav_slot, target_presence
from covert_sumo.team.separation import nearest_other_m
from covert_sumo.team.tracker import TeamFlight
from covert_sumo.zones import ZoneShape, feasible_zone

SumoColumns = Mapping[str, Sequence[Any]]  # per-observation values recorded by the co-simulation, by name
Row = dict[str, Any]  # one row being built: column name -> Python or numpy value (None: empty)


def header_of(columns: SumoColumns | None) -> tuple[str, ...]:
    """Return the ``steps.csv`` header: the co-simulated one with SUMO columns, else the synthetic one."""
    return STEP_COLUMNS if columns is not None else SYNTHETIC_STEP_COLUMNS


def step_rows(result: MissionResult, columns: SumoColumns | None = None, *, w_max: float,
              shape: ZoneShape | None = None) -> list[Row]:
    """Return the rows of ``steps.csv`` (see the module docstring).

    Parameters
    ----------
    result : MissionResult
        The flown mission (K+1 poses, K decisions and slot metrics).
    columns : mapping of str to sequence, optional
        The co-simulation's per-observation columns (K+1 values each); None for a synthetic mission.
    w_max : float
        The UAV's Wmax [rad/s] (the turn rate of an arc).
    shape : ZoneShape, optional
        The zone, for the in-zone flag of row 0 (left empty without it).

    Returns
    -------
    list of dict
        One dict per observation, column name to value (absent: empty).
    """
    m, dec = result.metrics, result.decisions
    target, uav = result.target_pose, result.uav_pose
    d = relative_distance(uav[:, :2], target[:, :2])
    alpha = relative_angle(uav[:, :2], target[:, :2], target[:, 2])
    inside0 = (bool(feasible_zone(target[0, :2], float(target[0, 2]), shape).contains(uav[0, 0], uav[0, 1]))
               if shape is not None else None)
    rows = []
    for k in range(len(target)):
        row: Row = {"slot": k, "target_x": target[k, 0], "target_y": target[k, 1], "target_heading": target[k, 2],
                    "uav_x": uav[k, 0], "uav_y": uav[k, 1], "uav_heading": uav[k, 2], "d": d[k], "alpha": alpha[k]}
        if k >= 1:
            row.update({"in_zone": bool(m.in_zone[k - 1]), "out_cause": m.out_cause[k - 1]})
        elif inside0 is not None:
            row.update({"in_zone": inside0, "out_cause": "" if inside0 else CAUSE_APPROACH})
        if k < len(dec):
            dk = dec[k]
            row.update({"uav_speed": dk.speed, "turn_rate": dk.turn_sign * w_max if dk.arc_angle > 0 else 0.0,
                        "arc_angle": dk.arc_angle, "phase": dk.phase, "replanned": bool(dk.replan_reason),
                        "replan_reason": dk.replan_reason, "prediction_error_m": dk.prediction_error_m,
                        "prediction_branches": dk.prediction.branch_count,
                        "planner_ms": dk.planner_ms, "abs_dalpha": m.abs_dalpha[k], "abs_dd": m.abs_dd[k],
                        "disguise": m.disguise[k], "objective_term": m.objective[k], "energy_j": m.energy_j[k],
                        "zone_speed": m.zone_speed[k], **_flight_cells(dk)})
        if columns is not None:
            row.update(_sumo_cells(columns, k, slot=k < len(dec)))
        rows.append(row)
    return rows


def _flight_cells(decision: SlotDecision) -> Row:
    """Return the flight cells of a slot: from how it was flown, or those of an exact flight in calm air."""
    flown = decision.flown
    if flown is None:
        return {"tracking_error_m": 0.0, "airspeed_mps": decision.speed, "ground_speed_mps": decision.speed,
                "wind_x_mps": 0.0, "wind_y_mps": 0.0}
    return {"tracking_error_m": flown.tracking_error_m, "airspeed_mps": flown.airspeed_mps,
            "ground_speed_mps": flown.ground_speed_mps, "wind_x_mps": flown.wind_x_mps, "wind_y_mps": flown.wind_y_mps}


def _sumo_cells(columns: SumoColumns, k: int, *, slot: bool) -> Row:
    """Return the co-simulation's cells of row k (its per-slot ones only when a slot is flown from k)."""
    cells: Row = {name: columns[name][k] for name in (
        "time_s", "target_z", "target_pitch", "target_lon", "target_lat", "target_speed", "target_edge",
        "target_lane", "uav_z", "uav_lon", "uav_lat", "d_3d", "elevation")}
    faster = columns.get("target_faster_than_vmax")
    cells["target_faster_than_vmax"] = faster[k] if faster is not None else None
    if slot:
        true_weight = columns.get("prediction_true_branch_weight")
        cells.update({"prediction_true_branch_weight": true_weight[k] if true_weight is not None else None,
                      "abs_dalpha_3d": columns["abs_dalpha_3d"][k], "abs_dd_3d": columns["abs_dd_3d"][k],
                      "disguise_3d": columns["disguise_3d"][k], "uav_climb_rate": columns["climb_rate_mps"][k]})
    return cells


def rows_csv_text(rows: Sequence[Mapping[str, Any]], header: Sequence[str]) -> str:
    """``steps.csv`` text of built rows under ``header``."""
    return csv_table_text(rows, header)


def steps_csv_text(result: MissionResult, columns: SumoColumns | None = None, *, w_max: float,
                   shape: ZoneShape | None = None) -> str:
    """``steps.csv`` as text (arguments as :func:`step_rows`)."""
    return rows_csv_text(step_rows(result, columns, w_max=w_max, shape=shape), header_of(columns))


def steps_csv_bytes(result: MissionResult, columns: SumoColumns | None = None, *, w_max: float,
                    shape: ZoneShape | None = None) -> bytes:
    """``steps.csv`` as UTF-8 bytes, as a batch run folder stores it (arguments as :func:`step_rows`)."""
    return steps_csv_text(result, columns, w_max=w_max, shape=shape).encode("utf-8")


def step_table(result: MissionResult, columns: SumoColumns | None = None, *, w_max: float,
               shape: ZoneShape | None = None) -> StepTable:
    """Return the typed table of the rows ``steps.csv`` would hold, at full precision (no 10-digit rounding)."""
    return StepTable.from_values(header_of(columns), step_rows(result, columns, w_max=w_max, shape=shape))


def branch_rows(result: MissionResult) -> list[Row]:
    """Rows of ``branches.csv`` (:data:`~covert_sumo.results.schema.BRANCH_COLUMNS`); empty without branches.

    For each slot k flown under a prediction over several branches, one row per branch with the
    pose it predicted for observation k + 1, heaviest first.
    """
    rows: list[Row] = []
    for k, d in enumerate(result.decisions):
        i = k - d.prediction_slot  # index of observation k + 1 in the prediction's poses
        if len(d.prediction.branches) < 2 or not 0 <= i < len(d.prediction.poses):
            continue
        for b in d.prediction.branches:
            x, y, heading = b.poses[i]
            rows.append({"slot": k + 1, "predicted_at_slot": d.prediction_slot, "branch": b.name, "weight": b.weight,
                         "x": x, "y": y, "heading": heading, "uncertainty_m": b.uncertainty_m[i],
                         "heading_uncertainty_rad": b.heading_uncertainty_rad[i]})
    return rows


def branches_csv_text(result: MissionResult) -> str | None:
    """``branches.csv`` as text, None when no slot was flown under several branches."""
    rows = branch_rows(result)
    return csv_table_text(rows, [c.name for c in BRANCH_COLUMNS]) if rows else None


def write_steps_parquet(path: str | os.PathLike[str], table: StepTable) -> bool:
    """Write ``table`` as Parquet typed by the schema (null where empty); False if pyarrow is missing.

    Types: ``int`` int64, ``bool`` bool, ``str`` string, ``float`` float64 (NaN as null).
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    kinds = {"int": pa.int64(), "bool": pa.bool_(), "str": pa.string(), "float": pa.float64()}
    schema = pa.schema([(name, kinds[COLUMN[name].dtype if name in COLUMN else "float"]) for name in table.names])
    rows = table.rows()
    data = {name: [row[name] for row in rows] for name in table.names}
    pq.write_table(pa.table(data, schema=schema), path)
    return True


def target_z_m(observation: TargetObservation) -> float:
    """SUMO's z [m] of an observed target (``getPosition3D``)."""
    assert observation.road is not None  # a co-simulation's observation has its road
    return observation.road.z_m


def team_uav_z_m(flight: TeamFlight, mission: Mission, columns: SumoColumns) -> npt.NDArray[np.float64]:
    """Every UAV's z [m] per observation, (U, K+1): UAV 0's (``columns["uav_z"]``) plus the UAV's altitude layer."""
    layers = np.array(mission.team.layer_heights_m(len(flight.results)), dtype=np.float64)
    return np.array(columns["uav_z"], dtype=np.float64)[None, :] + layers[:, None]


def team_rows(flight: TeamFlight, mission: Mission, columns: SumoColumns | None = None) -> list[Row]:
    """Rows of ``team.csv`` (:data:`~covert_sumo.results.schema.TEAM_COLUMNS`): per observation k, per UAV.

    ``columns``: the co-simulation's (they give ``uav_z``); None for a synthetic run (``uav_z`` empty).
    """
    poses = np.array([r.uav_pose for r in flight.results])  # (U, K+1, 3)
    starts = [feasible_zone(t[0, :2], float(t[0, 2]), mission.zone) for t in flight.target_poses]
    at_start = np.array([[bool(z.contains(*poses[u, 0, :2])) for z in starts] for u in range(len(poses))])
    in_zone = np.concatenate([at_start.T[:, :, None], target_presence(flight, mission.zone)], axis=2)  # (M, U, K+1)
    separation = separation_per_uav_slot(flown_tracks(flight, mission),
                                         mission.team.layer_heights_m(len(flight.results)))
    layers = mission.team.layer_heights_m(len(flight.results))
    uav_z = team_uav_z_m(flight, mission, columns) if columns is not None else None
    kappa = disguise_per_target(flight, mission)
    rows: list[Row] = []
    for k in range(len(flight.target_pose)):
        nearest = nearest_other_m(poses[:, k, :2])
        for u, result in enumerate(flight.results):
            row: Row = {"slot": k, "uav": u, "uav_x": poses[u, k, 0], "uav_y": poses[u, k, 1],
                        "uav_layer_m": layers[u], "uav_heading": poses[u, k, 2],
                        "in_zone": bool(in_zone[:, u, k].any()),
                        "nearest_uav_m": nearest[u] if np.isfinite(nearest[u]) else None}
            if uav_z is not None:
                row["uav_z"] = uav_z[u, k]
            if k < len(result.decisions):
                d, role, m = result.decisions[k], flight.roles[u][k], result.metrics
                row.update({"role": "assigned" if role.assigned else "relay", "target": role.target,
                            "relay_rank": None if role.assigned else role.rank, "min_separation_m": separation[u, k],
                            "uav_speed": d.speed, "disguise": kappa[u, role.target, k], "energy_j": m.energy_j[k],
                            "phase": d.phase, "replan_reason": d.replan_reason})
            rows.append(row)
    return rows


def target_rows(flight: TeamFlight, mission: Mission,
                observed: Sequence[Sequence[TargetObservation]] = ()) -> list[Row]:
    """Rows of ``targets.csv`` (:data:`~covert_sumo.results.schema.TARGET_COLUMNS`): per observation k, per target.

    ``observed``: per target its co-simulated observations (they give ``target_z``); empty for a synthetic
    run (``target_z`` empty).
    """
    present = target_presence(flight, mission.zone)  # (M, U, K)
    rows: list[Row] = []
    for k in range(len(flight.target_pose)):
        for j, pose in enumerate(flight.target_poses):
            row: Row = {"slot": k, "target": j, "target_x": pose[k, 0], "target_y": pose[k, 1],
                        "target_heading": pose[k, 2]}
            if observed:
                row["target_z"] = target_z_m(observed[j][k])
            if k < present.shape[2]:
                assigned = [u for u, roles in enumerate(flight.roles) if roles[k].assigned and roles[k].target == j]
                inside = [int(u) for u in np.flatnonzero(present[j, :, k])]
                by = assigned[0] if assigned and assigned[0] in inside else (inside[0] if inside else None)
                row.update({"assigned_uav": assigned[0] if assigned else None, "covered": bool(inside),
                            "covered_by": by, "exposure": len(inside)})
            rows.append(row)
    return rows


def team_files(flight: TeamFlight, mission: Mission, columns: SumoColumns | None = None,
               observed: Sequence[Sequence[TargetObservation]] = ()) -> dict[str, str]:
    """A team's tables as text by file name: ``team.csv`` (per UAV) and ``targets.csv`` (per target).

    ``columns`` and ``observed`` (per target its observations): the co-simulation's; without them (a
    synthetic run) ``uav_z`` and ``target_z`` are empty.
    """
    return {TEAM_CSV: csv_table_text(team_rows(flight, mission, columns), [c.name for c in TEAM_COLUMNS]),
            TARGETS_CSV: csv_table_text(target_rows(flight, mission, observed), [c.name for c in TARGET_COLUMNS])}
