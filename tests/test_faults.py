"""Issue 5, faults during a run: the run ends cleanly and keeps its metrics; results are written atomically.

Faults are injected with :class:`FaultyConnection`, a stand-in for the ``libsumo`` module
(``run_mission(connection=...)``, or ``cosim.default_connection`` patched for the CLI and the
batch worker) that makes SUMO teleport or remove the target, never insert it, or lose the
connection at a chosen SUMO step. Interrupted writes are simulated by making one step of a
writer raise ``KeyboardInterrupt``.
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

import libsumo
import pytest

from covert_sumo.cli import main
from covert_sumo.config import PlannerConfig
from covert_sumo.model import Mission, sumo
from covert_sumo.sim import cosim, output, session, synthetic
from covert_sumo.sim.cosim import run_mission

SMALL = PlannerConfig(grid_radial=6, grid_angular=8, heading_bins=6, beam=200, lookahead_slots=3)
TARGET = session.TARGET_ID
FAULT_STEP = 12  # SUMO step at which the fault starts (the target is inserted at step 1)


class FaultyConnection:
    """``libsumo`` with one injected fault from SUMO step ``at`` on.

    ``teleport``: SUMO reports that the target starts a teleport; ``remove``: the target is taken
    out of the simulation (no arrival); ``never-departs``: the target never shows up in the
    vehicle list; ``die``: ``simulationStep`` raises ``FatalTraCIError`` (sumo-gui closed, TraCI
    connection lost).
    """

    def __init__(self, fault: str, at: int = FAULT_STEP) -> None:
        self.fault, self.at, self.steps = fault, at, 0
        conn = self

        class _Vehicle:
            def getIDList(self) -> tuple[str, ...]:  # noqa: N802 - TraCI's name
                ids = libsumo.vehicle.getIDList()
                return tuple(v for v in ids if v != TARGET) if conn.fault == "never-departs" else ids

            def __getattr__(self, name: str) -> Any:
                return getattr(libsumo.vehicle, name)

        class _Simulation:
            def getStartingTeleportIDList(self) -> tuple[str, ...]:  # noqa: N802
                if conn.fault == "teleport" and conn.steps >= conn.at:
                    return (TARGET,)
                return libsumo.simulation.getStartingTeleportIDList()

            def __getattr__(self, name: str) -> Any:
                return getattr(libsumo.simulation, name)

        self.vehicle, self.simulation = _Vehicle(), _Simulation()

    def simulationStep(self, *args: Any) -> Any:  # noqa: N802
        self.steps += 1
        if self.fault == "die" and self.steps >= self.at:
            raise libsumo.FatalTraCIError("connection closed by SUMO (injected)")
        if self.fault == "remove" and self.steps == self.at:
            libsumo.vehicle.remove(TARGET)
        return libsumo.simulationStep(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(libsumo, name)


@pytest.fixture(scope="module")
def road(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[str]]:
    return synthetic.straight_road(tmp_path_factory.mktemp("faults-net"), 400.0)


def _config(road: tuple[Path, list[str]], **kw: Any) -> Mission:
    net, route = road
    return sumo({"net": str(net), "route": tuple(route), "slots_to_finish": 30, "planner": "follow-me",
                 "predictor": "constant-velocity", "planner_config": SMALL, **kw})


def _inject(monkeypatch: pytest.MonkeyPatch, fault: str, at: int = FAULT_STEP) -> None:
    monkeypatch.setattr(cosim, "default_connection", lambda gui: FaultyConnection(fault, at))


def _run_cli(road, out: Path, capsys) -> tuple[int, str, list[str]]:
    net, route = road
    capsys.readouterr()
    code = main(["run", "--net", str(net), "--route", ",".join(route), "--slots-to-finish", "30", "--planner",
                 "follow-me", "--predictor", "constant-velocity", "--out", str(out)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err.splitlines()


def _no_staging_left(folder: Path) -> None:
    assert not [p.name for p in folder.iterdir() if p.name.startswith(".")], "a temporary file or folder was left"


# -- the target leaves the simulation early -----------------------------------------------------------------------
@pytest.mark.parametrize("fault, reason", [("teleport", "teleported"), ("remove", "removed")])
def test_target_leaving_early_ends_the_run_cleanly_with_its_metrics(road, fault, reason) -> None:
    record = run_mission(_config(road), connection=FaultyConnection(fault))
    result, columns = record.result, record.columns
    s = record.to_summary()
    assert s["end_reason"] == reason
    assert 5 <= s["slots"] <= FAULT_STEP  # the slots before the fault, and no more
    assert len(columns["time_s"]) == s["slots"] + 1 == len(result.target_pose)
    assert math.isfinite(s["mean_speed"]) and s["length_m"] > 0


@pytest.mark.parametrize("fault, reason", [("teleport", "teleported"), ("remove", "removed")])
def test_cli_keeps_and_marks_the_results_of_a_run_cut_short(road, tmp_path, monkeypatch, capsys, fault, reason) -> None:
    _inject(monkeypatch, fault)
    code, out, err = _run_cli(road, tmp_path / "run", capsys)
    assert code == 0 and err == []
    assert f"end: {reason}" in out
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["end_reason"] == reason and summary["metrics"]["slots"] <= FAULT_STEP
    rows = list(csv.DictReader((tmp_path / "run" / "steps.csv").open()))
    assert len(rows) == summary["metrics"]["slots"] + 1
    _no_staging_left(tmp_path)


def test_target_that_never_departs_is_one_line_exit_2_and_no_output(road, tmp_path, monkeypatch, capsys) -> None:
    _inject(monkeypatch, "never-departs")
    code, out, err = _run_cli(road, tmp_path / "run", capsys)
    assert code == 2 and len(err) == 1 and "Traceback" not in err[0]
    assert "the target could not enter route edge 'W2E'" in err[0] and "expected a free first edge" in err[0]
    assert not (tmp_path / "run").exists()
    _no_staging_left(tmp_path)


def test_batch_run_whose_target_is_teleported_is_kept_and_marked(road, tmp_path, monkeypatch) -> None:
    from covert_sumo.batch.execute import execute

    _inject(monkeypatch, "teleport")
    outcome = execute(_batch_payload(road, tmp_path))
    assert outcome["status"] == "ok"
    summary = json.loads(outcome["files"]["summary.json"])
    assert summary["metrics"]["end_reason"] == "teleported" and summary["metrics"]["slots"] <= FAULT_STEP
    assert {"steps.csv", "uav_fcd.xml", "tracks.png"} <= set(outcome["files"])


def test_batch_run_whose_target_never_departs_is_recorded_as_failed(road, tmp_path, monkeypatch) -> None:
    from covert_sumo.batch.execute import execute

    _inject(monkeypatch, "never-departs")
    outcome = execute(_batch_payload(road, tmp_path))
    assert outcome["status"] == "failed" and "RouteError" in outcome["error"] and "W2E" in outcome["error"]


def _batch_payload(road, tmp_path: Path) -> dict[str, Any]:
    from covert_sumo.batch import load_scenario

    net, route = road
    scenario = tmp_path / "faults.toml"
    scenario.write_text(f"""
[scenario]
kind = "sumo"
[run]
net = "{net}"
route = "{",".join(route)}"
slots_to_finish = 30
planner = "follow-me"
predictor = "constant-velocity"
[grid]
seed = [1]
[planner_config]
grid_radial = 6
grid_angular = 8
""")
    return load_scenario(scenario).runs[0].payload("faults")


# -- SUMO / TraCI dies --------------------------------------------------------------------------------------------
def test_sumo_dying_mid_run_keeps_the_metrics_so_far(road) -> None:
    record = run_mission(_config(road), connection=FaultyConnection("die"))
    columns = record.columns
    s = record.to_summary()
    assert s["end_reason"] == "sumo-died" and s["interrupted"] is True
    assert "connection closed by SUMO (injected)" in s["end_detail"]
    assert 5 <= s["slots"] < FAULT_STEP and len(columns["time_s"]) == s["slots"] + 1


def test_cli_writes_and_marks_the_results_when_sumo_dies(road, tmp_path, monkeypatch, capsys) -> None:
    _inject(monkeypatch, "die")
    code, out, err = _run_cli(road, tmp_path / "run", capsys)
    assert code == 0 and err == []
    assert "end: sumo-died" in out and "connection closed by SUMO" in out
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["end_reason"] == "sumo-died" and summary["metrics"]["interrupted"] is True
    _no_staging_left(tmp_path)


def test_sumo_dying_before_the_mission_starts_is_one_line_exit_2(road, tmp_path, monkeypatch, capsys) -> None:
    _inject(monkeypatch, "die", at=1)
    code, _, err = _run_cli(road, tmp_path / "run", capsys)
    assert code == 2 and len(err) == 1 and "SUMO stopped" in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "run").exists()


def test_batch_run_whose_sumo_dies_is_kept_and_marked(road, tmp_path, monkeypatch) -> None:
    from covert_sumo.batch.execute import execute

    _inject(monkeypatch, "die")
    outcome = execute(_batch_payload(road, tmp_path))
    assert outcome["status"] == "ok"
    assert json.loads(outcome["files"]["summary.json"])["metrics"]["end_reason"] == "sumo-died"


# -- a target faster than the UAV, flagged per slot ---------------------------------------------------------------
def test_target_faster_than_vmax_is_flagged_per_slot(road, tmp_path) -> None:
    from covert_sumo.config import UavLimits

    net, route = road  # SUMO's default car at the 13.89 m/s lane limit against a 9 m/s UAV
    config = sumo({"net": str(net), "route": tuple(route), "planner": "follow-me", "predictor": "constant-velocity",
                   "planner_config": SMALL, "limits": UavLimits(v_max=9.0)})
    record = run_mission(config)
    columns = record.columns
    s = record.to_summary()
    fast = [v > 9.0 for v in columns["target_speed"]]
    assert s["target_faster_than_vmax_slots"] == sum(fast[:-1]) > 0
    folder = output.write_run(record, tmp_path / "run")
    rows = list(csv.DictReader((folder / "steps.csv").open()))
    assert [r["target_faster_than_vmax"] == "True" for r in rows] == fast


# -- results are written atomically -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def finished_run(road):
    config = _config(road)
    return run_mission(config)


def test_interrupted_run_output_leaves_no_folder(finished_run, tmp_path, monkeypatch) -> None:
    record = finished_run

    def interrupted(*args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt  # Ctrl-C while the figure is drawn: steps.csv is already written

    monkeypatch.setattr(output, "tracks_png", interrupted)
    with pytest.raises(KeyboardInterrupt):
        output.write_run(record, tmp_path / "run")
    assert not (tmp_path / "run").exists()
    _no_staging_left(tmp_path)


def test_run_output_under_a_regular_file_is_an_output_error(finished_run, tmp_path) -> None:
    from covert_sumo.errors import OutputError

    record = finished_run
    (tmp_path / "a-file").write_text("x")
    with pytest.raises(OutputError, match="a-file"):
        output.write_run(record, tmp_path / "a-file" / "run")


def _interrupt_fsync(monkeypatch: pytest.MonkeyPatch, after: int = 0) -> None:
    """Make the (after+1)-th ``os.fsync`` raise KeyboardInterrupt: the data is written but not yet renamed."""
    calls = {"n": 0}
    real = os.fsync

    def fsync(fd: int) -> None:
        calls["n"] += 1
        if calls["n"] > after:
            raise KeyboardInterrupt
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)


def test_interrupted_batch_run_write_leaves_no_run_folder(tmp_path, monkeypatch) -> None:
    from covert_sumo.batch.store import MISSING, RunStore

    store = RunStore(tmp_path / "batch")
    _interrupt_fsync(monkeypatch, after=1)  # the first file is whole, the second one is cut
    with pytest.raises(KeyboardInterrupt):
        store.write("k1", {"steps.csv": b"slot\n0\n", "summary.json": b'{"key": "k1", "status": "ok"}\n'})
    monkeypatch.undo()
    assert store.state("k1") == MISSING and not (store.runs / "k1").exists()
    _no_staging_left(store.runs)


def test_interrupted_atomic_writes_leave_no_file(tmp_path, monkeypatch) -> None:
    from covert_sumo.atomic import copy_atomic, current_umask, write_text_atomic

    source = tmp_path / "source.kml"
    source.write_text("<kml/>\n")
    writes = ((lambda path: write_text_atomic(path, "complete-looking text\n"), "aggregate.csv"),
              (lambda path: copy_atomic(source, path), "tracks.kml"))
    for write, name in writes:
        _interrupt_fsync(monkeypatch)
        with pytest.raises(KeyboardInterrupt):
            write(tmp_path / name)
        monkeypatch.undo()
        assert not (tmp_path / name).exists()
    _no_staging_left(tmp_path)
    for write, name in writes:  # and the normal case, with the usual permissions
        write(tmp_path / name)
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o666 & ~current_umask()
    assert (tmp_path / "aggregate.csv").read_text() == "complete-looking text\n"
    assert (tmp_path / "tracks.kml").read_text() == "<kml/>\n"
    _no_staging_left(tmp_path)


def test_interrupted_replacement_keeps_the_old_file(tmp_path, monkeypatch) -> None:
    from covert_sumo.atomic import write_atomic, write_text_atomic

    path = tmp_path / "tracks.geojson"
    write_text_atomic(path, '{"old": true}\n')
    _interrupt_fsync(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        write_text_atomic(path, '{"new": true}\n')
    monkeypatch.undo()

    def half_then_fail(tmp):
        tmp.write_text('{"ne')
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        write_atomic(path, half_then_fail)
    assert path.read_text() == '{"old": true}\n'
    _no_staging_left(tmp_path)


def test_interrupted_synthetic_network_build_leaves_no_network(tmp_path, monkeypatch) -> None:
    def killed(args: list[str], source: Path, cwd: Path | None = None, expected: str = "") -> None:
        out = Path(cwd or ".") / args[args.index("--output-file") + 1]
        out.write_text('<?xml version="1.0"?>\n<net version="1.20">\n    <edge id="W2E"')  # cut short
        raise KeyboardInterrupt

    monkeypatch.setattr(synthetic, "run_netconvert", killed)
    with pytest.raises(KeyboardInterrupt):
        synthetic.straight_road(tmp_path / "net", 300.0)
    assert not (tmp_path / "net" / "straight.net.xml").exists()
    _no_staging_left(tmp_path / "net")


def test_interrupted_osm_network_build_leaves_no_cache_entry(tmp_path, monkeypatch) -> None:
    from covert_sumo.sim import network

    def killed(args: list[str], source: Path, cwd: Path | None = None, expected: str = "") -> None:
        Path(args[args.index("--output-file") + 1]).write_text('<?xml version="1.0"?>\n<net version="1.20">\n')
        raise KeyboardInterrupt

    monkeypatch.setattr(network, "run_netconvert", killed)
    cache = tmp_path / "cache"
    with pytest.raises(KeyboardInterrupt):
        network.build_network(network.NETWORKS_DIR / "West-Oakland.osm.gz", cache_dir=cache)
    assert list(cache.iterdir()) == []
