"""Flying over terrain in the co-simulation: the hill network, both altitude modes, the 3-D metrics.

The paper (Figs. 13-14) reports that keeping the height above the target barely changes |ḋ|
but matters for |α̇|. With this package's 3-D definitions (slant distance d3 and the angle the
UAV's direction turns through in the target's frame, :mod:`covert_sumo.terrain`) we measured
the opposite ordering on the hill road: height-keeping changes |Δd3| more than |Δα3| (relative
to the height-kept values, over the slots on the hill), and both changes grow with the hill's
height. ``test_height_keeping_changes_the_view_as_measured`` pins that measurement.
"""

import csv
import math
import re

import numpy as np
import pytest

from covert_sumo.errors import ConfigError
from covert_sumo.model import sumo
from covert_sumo.sim import synthetic
from covert_sumo.sim.cosim import run_mission
from covert_sumo.sim.output import write_run
from covert_sumo.studies.report import write_report
from covert_sumo.studies.terrain_study import markdown, run_hill, study_rows, terrain_study


@pytest.fixture(scope="module")
def hills(tmp_path_factory):
    folder = tmp_path_factory.mktemp("hills")
    return {h: run_hill(h, network_dir=folder) for h in (0.0, 5.0, 20.0)}


def test_hill_network_has_the_elevation_sumo_reports(tmp_path) -> None:
    net, route = synthetic.hill_road(tmp_path, 5.0)
    record = run_mission(sumo({"net": str(net), "route": tuple(route), "max_slots": 40}))
    columns = record.columns
    z, pitch = np.array(columns["target_z"]), np.array(columns["target_pitch"])
    assert z.max() == pytest.approx(5.0, abs=0.05) and z.min() == pytest.approx(0.0, abs=1e-9)
    assert np.degrees(pitch).max() == pytest.approx(math.degrees(math.atan(math.pi * 5.0 / 200.0)), abs=0.5)
    assert pitch.min() < -0.05  # and down again
    assert np.corrcoef(pitch[1:-1], np.diff(z)[1:])[0, 1] > 0.9  # pitch up where z rises: the sign is right
    assert np.allclose(np.array(columns["uav_z"]) - z, 40.0)  # above-target: h kept


def test_both_modes_fly_the_same_horizontal_track(hills) -> None:
    for hill in hills.values():
        assert hill.horizontal_equal
        kept, level = hill.series["above-target"], hill.series["sea-level"]
        assert np.allclose(kept["uav_z"] - kept["target_z"], 40.0)
        assert np.all(level["uav_z"] == level["uav_z"][0]) and level["uav_z"][0] == pytest.approx(40.0)


def test_flat_road_gives_the_same_view_in_both_modes(hills) -> None:
    flat = hills[0.0]
    for column in ("d_3d", "elevation", "abs_dd_3d", "abs_dalpha_3d"):
        assert np.array_equal(flat.series["above-target"][column], flat.series["sea-level"][column], equal_nan=True)
    assert study_rows([flat])[0]["dd3_change"] == 0.0


def test_height_keeping_changes_the_view_as_measured(hills) -> None:
    rows = {r["hill_m"]: r for r in study_rows([hills[5.0], hills[20.0]])}
    for row in rows.values():
        assert row["slots_on_hill"] >= 10 and row["in_zone_share"] == 1.0
        assert row["dd3_change"] > row["dalpha3_change"] > 0.0  # measured: |dd3| changes more (paper: |dalpha|)
    assert rows[20.0]["dd3_change"] > rows[5.0]["dd3_change"]  # both grow with the hill, as the paper says
    assert rows[20.0]["dalpha3_change"] > rows[5.0]["dalpha3_change"]
    assert "| 5 m |" in markdown(list(rows.values()))


def test_sea_level_altitude_below_the_road_is_refused_before_sumo(tmp_path) -> None:
    net, route = synthetic.hill_road(tmp_path, 45.0)
    with pytest.raises(ConfigError,
                       match=r"default altitude .* = 40\.0 m: not above the route's highest point, 45\.0 m"):
        run_mission(sumo({"net": str(net), "route": tuple(route), "altitude_mode": "sea-level"}))
    with pytest.raises(ConfigError, match=r"altitude_asl_m = 44\.0 m: not above the route's highest point"):
        run_mission(sumo({"net": str(net), "route": tuple(route), "altitude_mode": "sea-level",
                          "altitude_asl_m": 44.0}))
    record = run_mission(sumo({"net": str(net), "route": tuple(route), "altitude_mode": "sea-level",
                               "altitude_asl_m": 60.0, "max_slots": 30}))
    columns = record.columns
    assert set(columns["uav_z"]) == {60.0}
    assert record.to_summary()["altitude_asl_m"] == 60.0 and record.to_summary()["altitude_m"] is None


@pytest.mark.parametrize("kwargs, message", [
    ({"altitude_mode": "agl"}, "altitude_mode = 'agl': accepted are above-target, sea-level"),
    ({"altitude_asl_m": 50.0}, "accepted only with altitude_mode = 'sea-level'"),
    ({"altitude_mode": "sea-level", "altitude_asl_m": math.nan}, "altitude_asl_m = nan: accepted is a finite number"),
])
def test_bad_altitude_settings(kwargs, message) -> None:
    with pytest.raises(ConfigError, match=message):
        sumo({**kwargs})


def test_run_folder_has_the_3d_columns(tmp_path) -> None:
    net, route = synthetic.hill_road(tmp_path / "net", 5.0)
    config = sumo({"net": str(net), "route": tuple(route), "altitude_mode": "sea-level"})
    record = run_mission(config)
    out = write_run(record, tmp_path / "run")
    with (out / "steps.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    for name in ("target_pitch", "d_3d", "elevation", "abs_dalpha_3d", "abs_dd_3d", "disguise_3d", "uav_climb_rate"):
        assert rows[0][name] != "", name
    assert rows[-1]["abs_dalpha_3d"] == ""  # a slot column: empty in the last row
    d, d3 = float(rows[20]["d"]), float(rows[20]["d_3d"])
    dz = float(rows[20]["uav_z"]) - float(rows[20]["target_z"])
    assert d3 == pytest.approx(math.hypot(d, dz), rel=1e-8)
    s = record.to_summary()
    assert s["altitude_mode"] == "sea-level" and s["climb_m"] == 0.0
    assert s["min_height_above_target_m"] == pytest.approx(35.0, abs=0.05)


def test_terrain_study_writes_its_outputs(tmp_path, hills) -> None:
    rows, out = terrain_study([5.0], tmp_path / "terrain")
    assert rows == study_rows([hills[5.0]])  # deterministic
    assert sorted(p.name for p in out.iterdir()) == ["terrain.csv", "terrain.json", "terrain.md", "terrain.png"]
    with (out / "terrain.csv").open() as stream:
        table = list(csv.DictReader(stream))
    assert {r["mode"] for r in table} == {"above-target", "sea-level"}
    assert len(table) == 2 * len(hills[5.0].series["sea-level"]["d"])
    report = write_report(tmp_path).read_text()  # the terrain claim of results/REPORT.md comes from terrain.json
    line = next(x for x in report.splitlines() if x.startswith("| Terrain"))
    assert "does not hold with our 3-D definitions" in line and "in 1 of 1 (hill, seed) studies (5 m hills)" in line
    assert "![terrain](terrain/terrain.png)" in report
    with pytest.raises(ConfigError, match=r"--heights \[50\.0\]: accepted are hill heights in \[0, 35\] m"):
        terrain_study([50.0], tmp_path / "other")


def _terrain_claim(tmp_path, rows) -> str:
    import json

    folder = tmp_path / "terrain"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "terrain.json").write_text(json.dumps({"seeds": [1], "lambda": 5, "rows": rows}))
    text = write_report(tmp_path).read_text()
    return next(x for x in text.splitlines() if x.startswith("| Terrain"))


def _row(hill, dd, da, seed=1):
    return {"hill_m": hill, "seed": seed, "slots_on_hill": 14, "horizontal_equal": True, "in_zone_share": 1.0,
            "dd3_kept": 5.0, "dd3_sea_level": 5.1, "dd3_change": dd, "dalpha3_kept": 0.1, "dalpha3_sea_level": 0.1,
            "dalpha3_change": da}


@pytest.mark.parametrize("rows, verdict", [
    ([_row(5, 0.01, 0.03), _row(20, 0.02, 0.10)], "| holds |"),
    ([_row(5, 0.01, 0.03), _row(20, 0.20, 0.10)],
     "partly: height-keeping changes \\|Δd3\\| more than \\|Δα3\\| in 1 of 2"),
    ([_row(20, 0.20, 0.10), _row(5, 0.05, 0.03), _row(0, 0.0, 0.0), _row(8, None, None)],
     "does not hold with our 3-D definitions: height-keeping changes \\|Δd3\\| more than \\|Δα3\\| in 2 of 2"),
])
def test_terrain_verdicts(tmp_path, rows, verdict) -> None:
    """The verdict follows the numbers; rows in any order, the flat control and null (NaN) changes left out."""
    assert verdict in _terrain_claim(tmp_path, rows)
    report = (tmp_path / "REPORT.md").read_text()
    assert "Both changes grow with the hill's height" in report


def test_terrain_study_refuses_a_bad_lambda_before_any_run(tmp_path, capsys) -> None:
    from covert_sumo.cli import main

    assert main(["terrain", "--heights", "5", "--lambda", "nan", "--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and re.search(r"lambda = nan: accepted is a finite number >= 0", err[0]), err
    assert not (tmp_path / "t").exists()
    with pytest.raises(ConfigError, match=r"lambda = nan: accepted is a finite number >= 0"):
        terrain_study([5.0], tmp_path / "t", mission=sumo({"lambda": math.nan}))
    assert not (tmp_path / "t").exists()
