"""Tests of covert_sumo.results: the steps.csv schema, its one writer and its one typed reader.

A short synthetic mission (no SUMO) gives the MissionResult; the co-simulation's per-observation
columns are made up here with values of every type, so every schema column is written and read.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from covert_sumo.errors import InputFileError
from covert_sumo.experiments import synthetic_mission
from covert_sumo.outline import ARC_POINTS, zone_outline, zone_outline_xy
from covert_sumo.results import (
    COLUMN,
    COLUMNS,
    STEP_COLUMNS,
    SYNTHETIC_STEP_COLUMNS,
    StepTable,
    read_run,
    read_steps,
    read_summary,
    step_table,
    steps_csv_bytes,
    steps_csv_text,
)
from covert_sumo.zones import ZoneShape, feasible_zone

SLOTS = 12
NUMPY_KIND = {"float": "f", "int": "i", "bool": "b", "str": "O"}


@pytest.fixture(scope="module")
def mission():
    try:  # the mission model (issue 10, item 1); before it, synthetic_mission took (road, lambda, slots)
        from covert_sumo.model import synthetic
    except ImportError:
        return synthetic_mission("road1", 5.0, SLOTS)
    return synthetic_mission(synthetic("road1", SLOTS, {"lambda": 5.0}))


def _sumo_columns(n: int) -> dict[str, list]:
    """Made-up co-simulation columns for n observations (lon/lat with 9 decimals, a lane per row, ...)."""
    k = np.arange(n, dtype=float)
    last_nan = [float(v) for v in k[:-1] * 0.25] + [math.nan]
    return {
        "time_s": list(1.0 + k), "target_z": list(0.1 * k), "target_pitch": list(0.01 * k),
        "target_lon": list(-122.3 + 1e-6 * k), "target_lat": list(37.8 + 1e-6 * k), "target_speed": list(8.0 + k),
        "target_edge": [f"e{i}" for i in range(n)], "target_lane": [f"e{i}_0" for i in range(n)],
        "target_lane_pos": list(k), "target_faster_than_vmax": [i % 3 == 0 for i in range(n)],
        "uav_z": list(40.0 + 0.1 * k), "uav_lon": list(-122.3 + 2e-6 * k), "uav_lat": list(37.8 + 2e-6 * k),
        "d_3d": list(70.0 + k), "elevation": list(0.5 + 0.01 * k), "abs_dalpha_3d": last_nan, "abs_dd_3d": last_nan,
        "disguise_3d": last_nan, "climb_rate_mps": last_nan,
    }


def test_schema_covers_both_headers_once() -> None:
    assert len(set(STEP_COLUMNS)) == len(STEP_COLUMNS) == len(COLUMNS)
    assert set(SYNTHETIC_STEP_COLUMNS) < set(STEP_COLUMNS)
    # the synthetic header is the co-simulated one without the SUMO-only columns, in the same order
    assert [c for c in STEP_COLUMNS if c in SYNTHETIC_STEP_COLUMNS] == list(SYNTHETIC_STEP_COLUMNS)
    assert all(c.dtype in NUMPY_KIND and c.description for c in COLUMNS)
    assert COLUMN["slot"].dtype == "int" and COLUMN["in_zone"].dtype == "bool" and COLUMN["phase"].dtype == "str"
    assert COLUMN["uav_speed"].per_slot and not COLUMN["uav_x"].per_slot
    assert COLUMN["uav_speed"].unit == "m/s" and COLUMN["abs_dd"].unit == "m/slot"


def test_synthetic_and_sumo_writers_share_the_header_order(mission) -> None:
    n = len(mission.target_pose)
    synthetic = steps_csv_bytes(mission, w_max=1.0).decode().splitlines()
    sumo = steps_csv_text(mission, _sumo_columns(n), w_max=1.0, shape=ZoneShape()).splitlines()
    assert synthetic[0].split(",") == list(SYNTHETIC_STEP_COLUMNS)
    assert sumo[0].split(",") == list(STEP_COLUMNS)
    shared = [c for c in sumo[0].split(",") if c in synthetic[0].split(",")]
    assert shared == synthetic[0].split(",")
    assert len(synthetic) == len(sumo) == n + 1


def test_written_rows_follow_the_mission(mission) -> None:
    """Row k: the poses at t_k, the in-zone flag of t_k, the slot flown from k (empty in the last row)."""
    n = len(mission.target_pose)
    table = step_table(mission, _sumo_columns(n), w_max=1.0, shape=ZoneShape())
    assert len(table) == n and list(table["slot"]) == list(range(n))
    assert np.array_equal(table["uav_x"], mission.uav_pose[:, 0])
    assert np.array_equal(table["in_zone"][1:], mission.metrics.in_zone)
    inside0 = bool(feasible_zone(mission.target_pose[0, :2], float(mission.target_pose[0, 2]), ZoneShape())
                   .contains(mission.uav_pose[0, 0], mission.uav_pose[0, 1]))
    assert bool(table["in_zone"][0]) == inside0 and not table.missing("in_zone")[0]
    for c in COLUMNS:
        assert table.missing(c.name)[-1] == (c.per_slot or c.name == "prediction_error_m"), c.name
    synthetic = step_table(mission, w_max=1.0)
    assert synthetic.names == SYNTHETIC_STEP_COLUMNS
    assert synthetic.missing("in_zone")[0] and synthetic.missing("out_cause")[0]  # no start flag without a zone


def test_reader_round_trips_every_column_with_its_dtype(mission, tmp_path) -> None:
    n = len(mission.target_pose)
    columns = _sumo_columns(n)
    path = tmp_path / "steps.csv"
    path.write_text(steps_csv_text(mission, columns, w_max=1.0, shape=ZoneShape()), encoding="utf-8")
    read = read_steps(path)
    exact = step_table(mission, columns, w_max=1.0, shape=ZoneShape())
    assert read.names == STEP_COLUMNS == exact.names
    for c in COLUMNS:
        values = read[c.name]
        assert values.dtype.kind == NUMPY_KIND[c.dtype], c.name
        assert np.array_equal(read.missing(c.name), exact.missing(c.name)), c.name
        ok = ~read.missing(c.name)
        if c.dtype == "float":
            assert values[ok] == pytest.approx(exact[c.name][ok], rel=1e-9, abs=1e-12), c.name  # 10 digits kept
        else:
            assert list(values[ok]) == list(exact[c.name][ok]), c.name
    assert read.present("target_lane") and read["target_lane"][3] == "e3_0"
    rows = read.rows()
    assert rows[-1]["uav_speed"] is None and isinstance(rows[0]["slot"], int) and isinstance(rows[1]["in_zone"], bool)
    assert json.dumps(rows)  # Python values only: JSON-serialisable as GeoJSON properties
    frame = read.to_pandas()
    assert list(frame.columns) == list(STEP_COLUMNS) and len(frame) == n
    assert str(frame["slot"].dtype) == "Int64" and str(frame["in_zone"].dtype) == "boolean"
    assert frame["uav_speed"].isna().iloc[-1] and str(frame["uav_speed"].dtype) == "float64"


def test_synthetic_file_reads_back(mission, tmp_path) -> None:
    (tmp_path / "steps.csv").write_bytes(steps_csv_bytes(mission, w_max=1.0))
    (tmp_path / "summary.json").write_text(json.dumps({"status": "ok", "config": {"planner": "heading"},
                                                       "labels": {"road": "road1"}, "metrics": {}}))
    run = read_run(tmp_path)
    assert run.steps.names == SYNTHETIC_STEP_COLUMNS and len(run.steps) == SLOTS + 1
    assert run.planner == "heading" and run.labels == {"road": "road1"} and run.network is None
    assert run.shape == (50.0, 80.0, pytest.approx(math.pi / 4)) and math.isnan(run.v_max)


def _run_folder(tmp_path, mission, steps: str | None = None, summary: str | None = None):
    folder = tmp_path / "run"
    folder.mkdir(exist_ok=True)
    (folder / "steps.csv").write_text(steps if steps is not None else steps_csv_bytes(mission, w_max=1.0).decode())
    (folder / "summary.json").write_text(summary if summary is not None else '{"metrics": {}}')
    return folder


def _one_line(exc: pytest.ExceptionInfo, *parts: str) -> None:
    text = str(exc.value)
    assert "\n" not in text
    for part in parts:
        assert part in text, text


def test_damaged_steps_csv_is_an_input_file_error(mission, tmp_path) -> None:
    text = steps_csv_bytes(mission, w_max=1.0).decode()
    cut = text[: text.index("\n", len(text) // 2) + 15]  # cut mid-row
    folder = _run_folder(tmp_path, mission, steps=cut)
    with pytest.raises(InputFileError) as exc:
        read_run(folder)
    _one_line(exc, str(folder / "steps.csv"), "cells", "cut short")
    header, first, rest = text.split("\n", 2)
    bad = first.split(",")
    bad[SYNTHETIC_STEP_COLUMNS.index("slot")] = "zero"
    _run_folder(tmp_path, mission, steps="\n".join([header, ",".join(bad), rest]))
    with pytest.raises(InputFileError) as exc:
        read_run(folder)
    _one_line(exc, str(folder / "steps.csv"), "column slot", "'zero'", "row 2")
    _run_folder(tmp_path, mission, steps=text.replace("True", "yes", 1))
    with pytest.raises(InputFileError, match="True or False"):
        read_run(folder)
    for empty in ("", header + "\n"):
        _run_folder(tmp_path, mission, steps=empty)
        with pytest.raises(InputFileError, match="steps.csv"):
            read_run(folder)
    (folder / "steps.csv").write_bytes(b"\xff\xfe slot\n")
    with pytest.raises(InputFileError, match="unreadable"):
        read_run(folder)


def test_summary_must_be_a_json_object(mission, tmp_path) -> None:
    for text, words in (("[1, 2]", ("a JSON list", "not an object")), ('{"metrics": [1]}', ("'metrics'", "list")),
                        ('{"config": "x"}', ("'config'", "str")), ('{"metrics": {', ("unreadable",))):
        folder = _run_folder(tmp_path, mission, summary=text)
        with pytest.raises(InputFileError) as exc:
            read_run(folder)
        _one_line(exc, str(folder / "summary.json"), *words)
        with pytest.raises(InputFileError):
            read_summary(folder / "summary.json")


def test_missing_files_name_the_folder(mission, tmp_path) -> None:
    with pytest.raises(InputFileError, match="run folder not found"):
        read_run(tmp_path / "nowhere")
    folder = _run_folder(tmp_path, mission, summary='{"status": "failed"}')
    (folder / "steps.csv").unlink()
    with pytest.raises(InputFileError) as exc:
        read_run(folder)
    _one_line(exc, str(folder), "no steps.csv", "a failed run has none")
    with pytest.raises(InputFileError, match="columns time_s missing"):
        read_steps(_run_folder(tmp_path, mission) / "steps.csv", required=("time_s", "slot"))


def test_table_from_values_types_unknown_columns() -> None:
    table = StepTable.from_values(("slot", "extra", "note"), [{"slot": 0, "extra": 1.5, "note": "a"},
                                                             {"slot": 1, "extra": None, "note": None}])
    assert table["extra"].dtype.kind == "f" and math.isnan(table["extra"][1])
    assert table.rows()[1] == {"slot": 1, "extra": None, "note": None}
    parsed = StepTable.from_text(("slot", "extra", "note"), [["0", "1.5", "a"], ["1", "", "2x"]])
    assert parsed["extra"].dtype.kind == "f" and parsed["note"].dtype.kind == "O"


def test_zone_outline_is_one_ring() -> None:
    ring = zone_outline_xy(10.0, 20.0, 0.5, 50.0, 80.0, math.pi / 4)
    assert len(ring) == 2 * ARC_POINTS + 1 and ring[0] == ring[-1]
    dist = [math.dist(p, (10.0, 20.0)) for p in ring]
    assert dist[:ARC_POINTS] == pytest.approx([80.0] * ARC_POINTS)
    assert dist[ARC_POINTS:-1] == pytest.approx([50.0] * ARC_POINTS)
    zone = feasible_zone(np.array([10.0, 20.0]), 0.5, ZoneShape())
    drawn = zone_outline(zone, points=16)
    assert len(drawn) == 33 and drawn[0] == pytest.approx(zone_outline_xy(10.0, 20.0, 0.5, 50.0, 80.0, math.pi / 4,
                                                                          16)[0])
    outer, inner = drawn[7], drawn[2 * 16 - 1 - 7]  # the same bearing on both arcs
    assert bool(zone.contains((outer[0] + inner[0]) / 2, (outer[1] + inner[1]) / 2))  # radius 65 m: inside
