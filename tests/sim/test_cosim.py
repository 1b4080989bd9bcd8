"""Tests of the SUMO co-simulation (covert_sumo.sim.cosim, output, run_cli) on synthetic networks."""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
import sumolib

from covert_sumo.config import PlannerConfig
from covert_sumo.errors import ConfigError
from covert_sumo.geometry import heading_to_sumo_angle
from covert_sumo.model import Mission, sumo
from covert_sumo.run_cli import add_run_arguments, config_from_args, run_command
from covert_sumo.sim.cosim import network_source, run_mission
from covert_sumo.sim.output import NONDETERMINISTIC_COLUMNS, STEP_COLUMNS, write_run
from covert_sumo.sim.session import uav_start

U_TURN_SLOTS = 4  # ceil(pi / (Wmax * delta)) with the paper's Wmax = 1 rad/s, delta = 1 s
SMALL = PlannerConfig(grid_radial=8, grid_angular=10)


def _config(nets, name: str, **kw) -> Mission:
    path, route = nets[name]
    return sumo({"net": str(path), "route": tuple(route), **kw})


def _rows(out_dir: Path) -> list[dict[str, str]]:
    return list(csv.DictReader((out_dir / "steps.csv").open()))


@pytest.fixture(scope="module")
def straight_run(nets, tmp_path_factory):
    config = _config(nets, "straight", slots_to_finish=30)
    record = run_mission(config)
    out = write_run(record, tmp_path_factory.mktemp("straight") / "run")
    return config, record, out


def test_straight_in_zone_after_approach(straight_run) -> None:
    config, record, out = straight_run
    result, columns = record.result, record.columns
    s = record.to_summary()
    assert s["end_reason"] == "arrived"
    assert s["in_zone_share"] >= 0.95
    assert s["approach_slots"] <= 8
    assert 30 <= s["slots"] <= 40
    assert s["real_time_factor"] > 0 and s["wall_s"] > 0
    assert len(columns["time_s"]) == s["slots"] + 1 == len(result.target_pose)
    # the paper's relative start: 60 m ahead of the target, heading towards it
    q0 = result.target_pose[0]
    start = uav_start(tuple(q0))
    assert math.hypot(start.x - q0[0], start.y - q0[1]) == pytest.approx(60.0)
    assert result.uav_pose[0] == pytest.approx([start.x, start.y, start.heading])
    assert math.cos(start.heading - q0[2]) == pytest.approx(-1.0)
    assert np.allclose(columns["uav_z"], np.array(columns["target_z"]) + config.uav.altitude_m)


def _has_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def test_output_files(straight_run) -> None:
    config, record, out = straight_run
    result = record.result
    expected = sorted(["steps.csv", "summary.json", "tracks.png", "uav_fcd.xml"]
                      + (["steps.parquet"] if _has_pyarrow() else []))
    assert sorted(p.name for p in out.iterdir()) == expected
    rows = _rows(out)
    assert list(rows[0]) == list(STEP_COLUMNS)
    assert len(rows) == result.summary["slots"] + 1
    assert rows[0]["replan_reason"] == "initial" and rows[0]["replanned"] == "True"
    assert rows[-1]["uav_speed"] == ""  # no slot flown from the last observation
    assert {r["phase"] for r in rows[:-1]} <= {"approach", "track", "recovery"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["versions"]["sumo"].startswith("1.28")
    import numba
    assert summary["versions"]["numba"] == numba.__version__ and "cpu" in summary["versions"]  # what computed it
    assert summary["config"]["sim"]["slots_to_finish"] == 30 and summary["seed"] == 1
    assert summary["metrics"]["in_zone_share"] == pytest.approx(result.summary["in_zone_share"])
    assert (out / "tracks.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not any(p.name.startswith(".") for p in out.parent.iterdir())  # staging folder gone


def test_steps_parquet_matches_csv(straight_run) -> None:
    """With pyarrow, steps.parquet holds the steps.csv table with types (null where the CSV is empty)."""
    pq = pytest.importorskip("pyarrow.parquet")
    config, record, out = straight_run
    result = record.result
    table = pq.read_table(out / "steps.parquet")
    assert table.column_names == list(STEP_COLUMNS)
    assert str(table.schema.field("slot").type) == "int64"
    assert str(table.schema.field("in_zone").type) == "bool"
    assert str(table.schema.field("phase").type) == "string"
    assert str(table.schema.field("uav_x").type) == "double"
    data = table.to_pydict()
    rows = _rows(out)
    assert len(rows) == table.num_rows == result.summary["slots"] + 1
    for name in STEP_COLUMNS:
        for row, value in zip(rows, data[name], strict=True):
            text = row[name]
            if text == "":
                assert value is None or value == "", (name, value)
            elif isinstance(value, bool):
                assert str(value) == text
            elif isinstance(value, (int, float)):
                assert value == pytest.approx(float(text), rel=1e-9, abs=1e-12), name
            else:
                assert value == text
    assert "steps.parquet" in json.loads((out / "summary.json").read_text())["files"]


def test_fcd_parses_with_sumolib(straight_run) -> None:
    config, record, out = straight_run
    result, columns = record.result, record.columns
    fcd = str(out / "uav_fcd.xml")
    vehicles = list(sumolib.xml.parse_fast(fcd, "vehicle", ["id", "x", "y", "angle", "speed"]))
    assert len(vehicles) == 2 * len(result.uav_pose)
    steps = list(sumolib.output.parse(fcd, "timestep"))
    assert len(steps) == len(result.uav_pose)
    uav = [v for step in steps for v in step.vehicle if v.id == "uav"]
    assert np.allclose([float(v.x) for v in uav], result.uav_pose[:, 0], atol=1e-4)
    assert np.allclose([float(v.angle) for v in uav], heading_to_sumo_angle(result.uav_pose[:, 2]), atol=1e-3)
    assert float(steps[0].time) == pytest.approx(columns["time_s"][0])


def test_deterministic_steps(nets, straight_run, tmp_path) -> None:
    """Same seed, same inputs: identical steps.csv apart from the wall-clock column planner_ms."""
    config, _, out_a = straight_run
    record = run_mission(config)
    out_b = write_run(record, tmp_path / "again")

    def strip(path: Path) -> list[list[str]]:
        rows = list(csv.reader(io.StringIO((path / "steps.csv").read_text())))
        keep = [i for i, name in enumerate(rows[0]) if name not in NONDETERMINISTIC_COLUMNS]
        return [[row[i] for i in keep] for row in rows]

    assert strip(out_a) == strip(out_b)


def _uncertainty_in_force(result, base_m: float = 0.5, growth_m_per_slot: float = 1.0) -> np.ndarray:
    """e_k of the pose predicted for each slot by the plan in force (NaN on replan slots)."""
    out, since = [], 0
    for d in result.decisions:
        since = 0 if d.replan_reason else since + 1
        out.append(math.nan if d.replan_reason else base_m + growth_m_per_slot * since)
    return np.array(out)


def test_turn_replans_at_junction(nets) -> None:
    """A replan is triggered at the T junction's left turn, and at once once the target deviates.

    The constant-velocity prediction runs straight on: on the first slot in the turn the measured
    target is off it by more than a quarter of its uncertainty and the tracker replans
    (``deviation``, then ``left-prediction``). The route-aware prediction follows the turn's
    internal lanes, so it deviates much less there and the UAV is more often in its zone. Both
    replan while the target is in the turn, and no slot is flown on a plan whose prediction the
    target has left by more than a quarter of e_k.
    """
    cv_record = run_mission(_config(nets, "t", slots_to_finish=45, predictor="constant-velocity"))
    cv, cv_cols = cv_record.result, cv_record.columns
    ra_record = run_mission(_config(nets, "t", slots_to_finish=45))
    ra, ra_cols = ra_record.result, ra_record.columns

    def in_turn(result) -> np.ndarray:  # the target is on the junction's internal lanes
        columns = cv_cols if result is cv else ra_cols
        return np.array([edge.startswith(":") for edge in columns["target_edge"][:-1]])

    for result, record in ((cv, cv_record), (ra, ra_record)):
        turn = in_turn(result)
        assert turn.sum() >= 2
        assert any(d.replan_reason for d, t in zip(result.decisions, turn, strict=True) if t)
        error = np.array([d.prediction_error_m for d in result.decisions])
        flown_on = ~np.isnan(_uncertainty_in_force(result))
        assert np.all(error[flown_on] <= 0.25 * _uncertainty_in_force(result)[flown_on] + 1e-9)
        assert record.to_summary()["end_reason"] == "arrived"
    cv_turn = [d.replan_reason for d, t in zip(cv.decisions, in_turn(cv), strict=True) if t]
    assert cv_turn[0] in ("deviation", "left-prediction")  # the first slot in the turn
    assert "left-prediction" in cv_turn
    ra_turn_error = [d.prediction_error_m for d, t in zip(ra.decisions, in_turn(ra), strict=True) if t]
    cv_turn_error = [d.prediction_error_m for d, t in zip(cv.decisions, in_turn(cv), strict=True) if t]
    assert np.nanmax(ra_turn_error) < np.nanmax(cv_turn_error)
    assert ra_record.to_summary()["in_zone_share"] >= cv_record.to_summary()["in_zone_share"]
    assert (any(edge == "C2N" for edge in ra_cols["target_edge"])
            and any(edge == "C2N" for edge in cv_cols["target_edge"]))


def test_traffic_light_target_waits_uav_loiters(nets) -> None:
    """The target stops at the red light's stop line; the UAV (nu > 0) loiters in the zone while it waits.

    SUMO's own traffic light (four-way junction, static program) holds the target for at
    least 8 slots about 1 m before the stop line (the end of lane W2C_0). The UAV is in its zone
    in every slot of the wait once it has had a U-turn's time to settle after the braking, no
    slot of the wait is out of zone for a planning reason, it flies (cannot hover) and moves
    while the target stands, and it replans on the first slot the target moves off.
    """
    path, _ = nets["tls"]
    lane_end = sumolib.net.readNet(str(path)).getLane("W2C_0").getLength()
    record = run_mission(_config(nets, "tls", slots_to_finish=50))
    result, columns = record.result, record.columns
    speed = np.array(columns["target_speed"])
    assert record.to_summary()["target_stopped_slots"] == np.sum(speed[:-1] < 0.01)  # the start and the wait
    stopped = np.flatnonzero(speed[1:-1] < 0.01) + 1  # the wait (the start from rest excluded)
    assert len(stopped) >= 8
    assert np.all(np.diff(stopped) == 1)  # one wait
    for k in stopped:
        assert columns["target_lane"][k] == "W2C_0"
        assert lane_end - 1.5 < columns["target_lane_pos"][k] < lane_end  # at the stop line
    waiting = stopped[U_TURN_SLOTS:]  # give the UAV a U-turn's time to settle after the braking
    in_zone = result.metrics.in_zone  # slot k ends at observation k+1
    assert all(in_zone[k - 1] for k in waiting if k >= 1)
    assert all(result.metrics.out_cause[k] != "planning" for k in stopped)
    flown = np.array([d.speed for d in result.decisions])
    assert flown[stopped].min() > 0.0  # it cannot hover
    assert np.sum(flown[stopped]) > 20.0  # it moved while the target stood
    assert np.ptp(result.uav_pose[stopped, 0]) + np.ptp(result.uav_pose[stopped, 1]) > 5.0
    start = stopped[-1] + 1  # first observation with the target moving again
    assert speed[start] > 0.5 and result.decisions[start].replan_reason
    assert record.to_summary()["end_reason"] == "arrived"
    assert record.to_summary()["in_zone_share"] >= 0.9


def test_oracle_predictor_replays_the_recorded_track(nets) -> None:
    record = run_mission(_config(nets, "straight", slots_to_finish=25, predictor="oracle", planner_config=SMALL))
    result = record.result
    s = record.to_summary()
    assert s["oracle_max_track_deviation_m"] == 0.0
    assert "left-prediction" not in s["replans_by_reason"]
    assert np.nanmax([d.prediction_error_m for d in result.decisions]) == 0.0


def test_receding_replans_every_slot(nets) -> None:
    record = run_mission(_config(nets, "straight", slots_to_finish=20, replan="receding", planner_config=SMALL,
                                    planner="follow-me"))
    result = record.result
    assert all(d.replan_reason for d in result.decisions)
    assert record.to_summary()["replans_by_reason"].get("receding", 0) >= 5


def test_max_slots_bound(nets) -> None:
    record = run_mission(_config(nets, "straight", slots_to_finish=40, max_slots=6, planner="follow-me"))
    columns = record.columns
    assert record.to_summary()["end_reason"] == "max-slots"
    assert record.to_summary()["slots"] == 6 and len(columns["time_s"]) == 7


def test_run_config_validation() -> None:
    for bad in ({"predictor": "psychic"}, {"replan": "sometimes"}, {"planner": "magic"}, {"seed": -1},
                {"slots_to_finish": 0}, {"background_traffic": -2}, {"osm": "a.osm", "net": "b.net.xml"},
                {"route": ""}, {"lambda": math.nan}, {"prediction_speed_model": "psychic"},
                {"prediction_heading_spread": 1}, {"prediction_signal_timing": "yes"},
                {"replan_on_signal_change": None}, {"replan_deviation_share": 0.0},
                {"replan_deviation_share": math.inf}):
        with pytest.raises(ConfigError):
            sumo({**bad})
    assert sumo({"route": ["a", "b"]}).sim.route == ("a", "b")


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_run_arguments(parser)
    return parser.parse_args(argv)


def test_cli_defaults_and_toml(tmp_path) -> None:
    default = config_from_args(_parse([]))
    assert default.sim.route == "helsinki-1" and network_source(default.sim)[0].endswith("Helsinki.osm.gz")
    assert (default.disguise.lam, default.seed, default.prediction.name, default.planner.name) == \
        (5.0, 1, "route-aware", "heading")
    params = default.prediction.params
    assert (params.speed_model, params.heading_spread, params.signal_timing, default.replanning.on_signal_change,
            default.replanning.deviation_share) == ("driver", True, False, True, 0.25)
    timed = config_from_args(_parse(["--prediction-signal-timing", "--prediction-speed-model", "driver"]))
    assert timed.prediction.params.signal_timing and timed.prediction.params.speed_model == "driver"
    toml = tmp_path / "run.toml"
    toml.write_text('net = "x.net.xml"\nroute = ["A", "B"]\nlambda = 10\nslots_to_finish = 40\n'
                    "[planner_config]\ngrid_radial = 8\n")
    config = config_from_args(_parse(["--config", str(toml), "--seed", "7"]))
    assert config.sim.net == str(tmp_path / "x.net.xml") and config.sim.route == ("A", "B")
    assert (config.disguise.lam, config.seed, config.sim.slots_to_finish, config.planner.params.grid_radial) == \
        (10.0, 7, 40, 8)
    assert config_from_args(_parse(["--config", str(toml), "--lambda", "15"])).disguise.lam == 15.0
    toml.write_text("prediction_heading_spread = false\nreplan_deviation_share = 1.0\nreplan_on_signal_change = false\n"
                    "prediction_signal_timing = true\n")
    config = config_from_args(_parse(["--config", str(toml)]))
    assert (config.prediction.params.heading_spread, config.replanning.deviation_share,
            config.replanning.on_signal_change, config.prediction.params.signal_timing) == (False, 1.0, False, True)
    toml.write_text('seed = 3\ncolour = "red"\n')
    with pytest.raises(ConfigError, match=r"run\.toml.*'colour'"):
        config_from_args(_parse(["--config", str(toml)]))
    toml.write_text("[planner_config]\ngrid = 3\n")
    with pytest.raises(ConfigError, match=r"run\.toml.*'grid'"):
        config_from_args(_parse(["--config", str(toml)]))


def test_run_command_prints_summary(nets, tmp_path, capsys) -> None:
    path, route = nets["straight"]
    code = run_command(_parse(["--net", str(path), "--route", ",".join(route), "--slots-to-finish", "20",
                               "--planner", "follow-me", "--out", str(tmp_path / "cli")]))
    assert code == 0
    text = capsys.readouterr().out
    for needle in ("in zone after approach", "out of zone after approach", "physics", "planning", "replans:",
                   "nu ", "|dalpha|", "|dd|", "kappa", "energy", "real-time factor", "wall", "output:"):
        assert needle in text
    assert "team:" not in text and "(UAV 0)" not in text  # one UAV: no team lines
    assert (tmp_path / "cli" / "summary.json").is_file()


class _Spy:
    """A connection module that records the GUI calls (POI and polygon) and delegates everything."""

    def __init__(self, module) -> None:
        self._module, self.calls = module, []
        spy = self

        class _Domain:
            def __init__(self, domain, name) -> None:
                self._domain, self._name = domain, name

            def __getattr__(self, attr):
                fn = getattr(self._domain, attr)

                def call(*args, **kwargs):
                    spy.calls.append(f"{self._name}.{attr}")
                    return fn(*args, **kwargs)
                return call

        self.poi, self.polygon = _Domain(module.poi, "poi"), _Domain(module.polygon, "polygon")

    def __getattr__(self, name):
        return getattr(self._module, name)


def test_gui_code_path_headless_with_traci(nets, monkeypatch) -> None:
    """--gui drives the same loop through traci, adds the UAV POI and the zone polygon, moves them each slot."""
    import dataclasses

    import traci

    from covert_sumo.sim import session

    monkeypatch.setattr(session, "SUMO_GUI_BINARY", session.SUMO_BINARY)  # the GUI path without a display
    config = _config(nets, "straight", slots_to_finish=15, planner="follow-me", gui=True)
    spy = _Spy(traci)
    record = run_mission(config, connection=spy)
    result = record.result
    # libsumo
    reference_record = run_mission(dataclasses.replace(config, sim=dataclasses.replace(config.sim, gui=False)))
    reference = reference_record.result
    assert np.array_equal(result.uav_pose, reference.uav_pose)
    assert np.array_equal(result.target_pose, reference.target_pose)
    assert spy.calls[:2] == ["poi.add", "polygon.add"]
    slots = record.to_summary()["slots"]
    # each slot moves the UAV POI and reshapes its arrow, its zone, the target's ring and the planned path (at least)
    assert spy.calls.count("poi.setPosition") >= slots and spy.calls.count("polygon.setShape") >= 4 * slots


def test_background_traffic_is_seeded(nets) -> None:
    config = _config(nets, "tls", slots_to_finish=40, planner="follow-me", background_traffic=6)
    a_record = run_mission(config)
    a = a_record.result
    b_record = run_mission(config)
    b = b_record.result
    assert a_record.to_summary()["background_vehicles"] == 6
    assert np.array_equal(a.target_pose, b.target_pose)
