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
from covert_sumo.sim.cosim import RunConfig, run_mission, uav_start
from covert_sumo.sim.output import NONDETERMINISTIC_COLUMNS, STEP_COLUMNS, write_run
from covert_sumo.sim.run_cli import add_run_arguments, config_from_args, run_command

U_TURN_SLOTS = 4  # ceil(pi / (Wmax * delta)) with the paper's Wmax = 1 rad/s, delta = 1 s
SMALL = PlannerConfig(grid_radial=8, grid_angular=10)


def _config(nets, name: str, **kw) -> RunConfig:
    path, route = nets[name]
    return RunConfig(net=str(path), route=tuple(route), **kw)


def _rows(out_dir: Path) -> list[dict[str, str]]:
    return list(csv.DictReader((out_dir / "steps.csv").open()))


@pytest.fixture(scope="module")
def straight_run(nets, tmp_path_factory):
    config = _config(nets, "straight", slots_to_finish=30)
    result, columns = run_mission(config)
    out = write_run(config, result, columns, tmp_path_factory.mktemp("straight") / "run")
    return config, result, columns, out


def test_straight_in_zone_after_approach(straight_run) -> None:
    config, result, columns, out = straight_run
    s = result.summary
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
    assert np.allclose(columns["uav_z"], np.array(columns["target_z"]) + config.limits.altitude_m)


def test_output_files(straight_run) -> None:
    config, result, columns, out = straight_run
    assert sorted(p.name for p in out.iterdir()) == ["steps.csv", "summary.json", "tracks.png", "uav_fcd.xml"]
    rows = _rows(out)
    assert list(rows[0]) == list(STEP_COLUMNS)
    assert len(rows) == result.summary["slots"] + 1
    assert rows[0]["replan_reason"] == "initial" and rows[0]["replanned"] == "True"
    assert rows[-1]["uav_speed"] == ""  # no slot flown from the last observation
    assert {r["phase"] for r in rows[:-1]} <= {"approach", "track", "recovery"}
    summary = json.loads((out / "summary.json").read_text())
    assert summary["versions"]["sumo"].startswith("1.28")
    assert summary["config"]["slots_to_finish"] == 30 and summary["seed"] == 1
    assert summary["metrics"]["in_zone_share"] == pytest.approx(result.summary["in_zone_share"])
    assert (out / "tracks.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not any(p.name.startswith(".") for p in out.parent.iterdir())  # staging folder gone


def test_fcd_parses_with_sumolib(straight_run) -> None:
    config, result, columns, out = straight_run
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
    config, _, _, out_a = straight_run
    result, columns = run_mission(config)
    out_b = write_run(config, result, columns, tmp_path / "again")

    def strip(path: Path) -> list[list[str]]:
        rows = list(csv.reader(io.StringIO((path / "steps.csv").read_text())))
        keep = [i for i, name in enumerate(rows[0]) if name not in NONDETERMINISTIC_COLUMNS]
        return [[row[i] for i in keep] for row in rows]

    assert strip(out_a) == strip(out_b)


def test_turn_constant_velocity_replans_at_junction(nets) -> None:
    """At the T junction's left turn the constant-velocity prediction breaks; the route-aware one holds."""
    cv, cv_cols = run_mission(_config(nets, "t", slots_to_finish=45, predictor="constant-velocity"))
    ra, ra_cols = run_mission(_config(nets, "t", slots_to_finish=45))

    def near_junction(result):
        return np.array([math.hypot(x, y) < 40.0 for x, y, _ in result.target_pose[:-1]])

    def at_junction(result, what):
        return [getattr(d, what) for d, near in zip(result.decisions, near_junction(result)) if near]

    cv_left = at_junction(cv, "replan_reason").count("left-prediction")
    ra_left = at_junction(ra, "replan_reason").count("left-prediction")
    assert cv_left >= 1 and ra_left < cv_left
    assert np.nanmax(at_junction(ra, "prediction_error_m")) < np.nanmax(at_junction(cv, "prediction_error_m"))
    assert ra.summary["in_zone_share"] >= cv.summary["in_zone_share"]
    # (the offline comparison over the whole horizon is in test_predictor: much smaller error at the turn)
    for result in (cv, ra):
        assert result.summary["end_reason"] == "arrived"
        assert any(edge == "C2N" for edge in (cv_cols if result is cv else ra_cols)["target_edge"])


def test_traffic_light_target_waits_uav_loiters(nets) -> None:
    """The target stops at the red light; the UAV (nu > 0) loiters in the zone while it waits."""
    result, columns = run_mission(_config(nets, "tls", slots_to_finish=50))
    speed = np.array(columns["target_speed"])
    stopped = np.flatnonzero(speed[:-1] < 0.01)
    assert len(stopped) >= 8
    assert np.all(np.diff(stopped)[: len(stopped) - 1] >= 1)
    waiting = stopped[U_TURN_SLOTS:]  # give the UAV a U-turn's time to settle after the braking
    in_zone = result.metrics.in_zone  # slot k ends at observation k+1
    assert all(in_zone[k - 1] for k in waiting if k >= 1)
    flown = np.array([d.speed for d in result.decisions])
    assert flown[stopped].min() > 0.0  # it cannot hover
    assert np.sum(flown[stopped]) > 20.0  # it moved while the target stood
    assert result.summary["target_stopped_slots"] == len(stopped)
    assert result.summary["end_reason"] == "arrived"


def test_oracle_predictor_replays_the_recorded_track(nets) -> None:
    result, _ = run_mission(_config(nets, "straight", slots_to_finish=25, predictor="oracle", planner_config=SMALL))
    s = result.summary
    assert s["oracle_max_track_deviation_m"] == 0.0
    assert "left-prediction" not in s["replans_by_reason"]
    assert np.nanmax([d.prediction_error_m for d in result.decisions]) == 0.0


def test_receding_replans_every_slot(nets) -> None:
    result, _ = run_mission(_config(nets, "straight", slots_to_finish=20, replan="receding", planner_config=SMALL,
                                    planner="follow-me"))
    assert all(d.replan_reason for d in result.decisions)
    assert result.summary["replans_by_reason"].get("receding", 0) >= 5


def test_max_slots_bound(nets) -> None:
    result, columns = run_mission(_config(nets, "straight", slots_to_finish=40, max_slots=6, planner="follow-me"))
    assert result.summary["end_reason"] == "max-slots"
    assert result.summary["slots"] == 6 and len(columns["time_s"]) == 7


def test_run_config_validation() -> None:
    for bad in ({"predictor": "psychic"}, {"replan": "sometimes"}, {"planner": "magic"}, {"seed": -1},
                {"slots_to_finish": 0}, {"background_traffic": -2}, {"osm": "a.osm", "net": "b.net.xml"},
                {"route": ""}, {"lam": math.nan}):
        with pytest.raises(ConfigError):
            RunConfig(**bad)
    assert RunConfig(route=["a", "b"]).route == ("a", "b")


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_run_arguments(parser)
    return parser.parse_args(argv)


def test_cli_defaults_and_toml(tmp_path) -> None:
    default = config_from_args(_parse([]))
    assert default.route == "helsinki-1" and default.network_source()[0].endswith("Helsinki.osm.gz")
    assert (default.lam, default.seed, default.predictor, default.planner) == (5.0, 1, "route-aware", "heading")
    toml = tmp_path / "run.toml"
    toml.write_text('net = "x.net.xml"\nroute = ["A", "B"]\nlambda = 10\nslots_to_finish = 40\n'
                    "[planner_config]\ngrid_radial = 8\n")
    config = config_from_args(_parse(["--config", str(toml), "--seed", "7"]))
    assert config.net == str(tmp_path / "x.net.xml") and config.route == ("A", "B")
    assert (config.lam, config.seed, config.slots_to_finish, config.planner_config.grid_radial) == (10.0, 7, 40, 8)
    assert config_from_args(_parse(["--config", str(toml), "--lambda", "15"])).lam == 15.0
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

    from covert_sumo.sim import cosim

    monkeypatch.setattr(cosim, "SUMO_GUI_BINARY", cosim.SUMO_BINARY)  # the GUI path without a display
    config = _config(nets, "straight", slots_to_finish=15, planner="follow-me", gui=True)
    spy = _Spy(traci)
    result, _ = run_mission(config, connection=spy)
    reference, _ = run_mission(dataclasses.replace(config, gui=False))  # libsumo
    assert np.array_equal(result.uav_pose, reference.uav_pose)
    assert np.array_equal(result.target_pose, reference.target_pose)
    assert spy.calls[:2] == ["poi.add", "polygon.add"]
    assert spy.calls.count("poi.setPosition") == spy.calls.count("polygon.setShape") >= result.summary["slots"]


def test_background_traffic_is_seeded(nets) -> None:
    config = _config(nets, "tls", slots_to_finish=40, planner="follow-me", background_traffic=6)
    a, _ = run_mission(config)
    b, _ = run_mission(config)
    assert a.summary["background_vehicles"] == 6
    assert np.array_equal(a.target_pose, b.target_pose)
