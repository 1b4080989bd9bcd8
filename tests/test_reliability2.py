"""Issue 15, reliability round two: adversarial input that fails before a SUMO mission runs.

Each case checks the exit code, that stderr is exactly one line ``covert-sumo: error: ...`` naming
what was wrong, and that nothing was written (or nothing already there was lost). The CLI is
called in-process from a scratch working folder. The cases that fly a mission in SUMO are in
``tests/sim/test_reliability2_sim.py``; the last test draws random TOML configurations
(hypothesis) and checks that each loads or is refused in one line.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from cli_helpers import SMALL_PLANNER, cli, one_error
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from covert_sumo import run_cli
from covert_sumo.batch import RunStore, load_scenario, run_batch
from covert_sumo.batch import runner as batch_runner
from covert_sumo.batch.aggregate import write_aggregate
from covert_sumo.batch.runner import held_signals
from covert_sumo.config import MAX_DP_TRANSITIONS
from covert_sumo.errors import CovertSumoError
from covert_sumo.params import fields_of
from covert_sumo.sim.output import run_folder_lock

TWO_RUNS = """
[scenario]
name = "paper-fig6"
[run]
road = "road1"
slots = 15
[grid]
lambda = [1, 5]
""" + SMALL_PLANNER


@pytest.fixture(autouse=True)
def scratch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Work in a scratch folder (the default output folder results/ is tmp_path/results)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def tree(folder: Path) -> dict[str, bytes | None]:
    """Every path under ``folder`` (hidden ones too) with its bytes (None for a folder)."""
    return {str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes()) for p in sorted(folder.rglob("*"))}


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


# -- broken promise 2: --scheduler ----------------------------------------------------------------------------------

@pytest.mark.parametrize("address, needles", [
    ("foo://bar", ["--scheduler 'foo://bar'", "accepted are 'local' or a scheduler address tcp://HOST:PORT"]),
    ("tcp://", ["--scheduler 'tcp://'", "tcp://HOST:PORT"]),
    ("tcp://127.0.0.1:1", ["--scheduler tcp://127.0.0.1:1", "cannot connect to a Dask scheduler within 5 s"]),
])
def test_a_bad_or_unreachable_scheduler_fails_fast_and_writes_nothing(scratch, capsys, address, needles) -> None:
    scenario = write(scratch, "s.toml", TWO_RUNS)
    before = tree(scratch)
    t0 = time.monotonic()
    one_error(cli(capsys, "batch", scenario, "--scheduler", address), *needles)
    assert time.monotonic() - t0 < 15.0
    assert tree(scratch) == before  # no results/batch/<name>, no .lock, no batch.json


# -- broken promise 4 and risk 1: values that crash, exhaust memory or make no sense ---------------------------------

@pytest.mark.parametrize("toml, needles", [
    ("[limits]\nv_max = 1e-300\n", ["[limits]", "v_max = 1e-300", "accepted is a finite number >= 1 and <= 150"]),
    ("[limits]\nv_max = 1e-3\n", ["v_max = 0.001", ">= 1"]),
    ("[limits]\nv_max = 0.01\n", ["v_max = 0.01", ">= 1"]),
    ("[uav]\nv_max = 1e6\n", ["v_max = 1000000.0", "<= 150"]),
    ("[planner_config]\ngrid_radial = 100000\n", ["[planner_config]", "grid_radial = 100000", "<= 1024"]),
    ("[planner_config]\ngrid_radial = 1000\n", ["grid_radial * grid_angular = 16000",
                                                 f"<= {MAX_DP_TRANSITIONS}", "MAX_DP_TRANSITIONS"]),
    ("[planner]\nbeam = 100000\nheading_bins = 360\ngrid_radial = 40\ngrid_angular = 40\n", ["DP transitions"]),
    ("[planner]\nhorizon_slots = 1000\n", ["horizon_slots = 1000", "<= 50"]),
    ("lambda = 1e4\n", ["lambda = 10000.0", "<= 1000"]),
    ("lambda = 1e200\n", ["lambda = 1e+200", "<= 1000"]),
    ("lambda = 1e308\n", ["lambda = 1e+308", "<= 1000"]),
    ("[disguise]\neta = 1e300\n", ["eta = 1e+300", "<= 10000"]),
    ("altitude_mode = 'sea-level'\naltitude_asl_m = 1e308\n", ["altitude_asl_m = 1e+308", "<= 10000"]),
    ("[uav]\naltitude_m = 1e9\n", ["altitude_m = 1000000000.0", "<= 10000"]),
    ("slots_to_finish = 1000000000\n", ["slots_to_finish = 1000000000", "<= 86400"]),
    ("max_slots = 1000000000\n", ["max_slots = 1000000000", "<= 86400"]),
    ("background_traffic = 100000000\n", ["background_traffic = 100000000", "<= 10000"]),
    ("[uav]\nslot_s = 1e-9\n", ["slot_s = 1e-09", ">= 0.001"]),  # broken promise 10: SUMO's smallest step
    ("[uav]\nslot_s = 1e6\n", ["slot_s = 1000000.0", "<= 60"]),
    ("[uav]\nslot_s = 0.001\n", ["zone.r2_m = 80 m with uav.v_max * uav.slot_s = 0.02 m", "slot_s >= 0.01 s"]),
    ("[zone]\nr2_m = 391705.0\n", ["zone.r2_m = 391705 m", "r2_m <= 8000 m"]),
    ("[uav]\nw_max = 2.2e-16\n", ["w_max = 2.2e-16", ">= 0.01"]),
])
def test_out_of_range_values_are_refused_up_front(scratch, capsys, monkeypatch, toml, needles) -> None:
    monkeypatch.setattr(run_cli, "run_mission", _never)
    config = write(scratch, "run.toml", toml)
    before = tree(scratch)
    one_error(cli(capsys, "run", "--config", config), "run.toml", *needles)
    assert tree(scratch) == before


def test_out_of_range_flags_are_refused_up_front(scratch, capsys, monkeypatch) -> None:
    monkeypatch.setattr(run_cli, "run_mission", _never)
    one_error(cli(capsys, "run", "--lambda", "1e308"), "lambda = 1e+308", "<= 1000")
    one_error(cli(capsys, "run", "--altitude-mode", "sea-level", "--altitude-asl-m", "1e308"), "<= 10000")
    one_error(cli(capsys, "run", "--slots-to-finish", "1000000000"), "slots_to_finish = 1000000000")
    one_error(cli(capsys, "run", "--uav-slot-s", "1e-9"), "slot_s = 1e-09", ">= 0.001")
    assert list(scratch.iterdir()) == []


def _never(*args: Any, **kwargs: Any) -> Any:
    raise AssertionError("the mission must not start: the input is refused before")


@pytest.mark.parametrize("grid, needles", [
    ("seed = {start = 0, count = 1000000000}", ["[grid] seed", "count = 1000000000", "cap of 20000",
                                                "COVERT_SUMO_MAX_RUNS"]),
    ("seed = {start = 0, count = 1000}\nlambda = {start = 0, count = 1000}",
     ["the grid declares 1000000 runs", "cap of 20000"]),
    ("seed = [" + ", ".join(str(i) for i in range(30_000)) + "]", ["a list of 30000 values", "cap of 20000"]),
])
def test_a_huge_grid_is_refused_at_once_even_for_list(scratch, capsys, grid, needles) -> None:
    scenario = write(scratch, "big.toml", f"[scenario]\nname = 'big'\n[grid]\n{grid}\n")
    t0 = time.monotonic()
    one_error(cli(capsys, "batch", scenario, "--list"), "big.toml", *needles)
    assert time.monotonic() - t0 < 10.0
    assert sorted(p.name for p in scratch.iterdir()) == ["big.toml"]


def test_the_grid_cap_can_be_raised(scratch, monkeypatch) -> None:
    scenario = write(scratch, "s.toml", "[grid]\nroad = ['road1']\nseed = {start = 1, count = 30}\n")
    monkeypatch.setenv("COVERT_SUMO_MAX_RUNS", "20")
    with pytest.raises(CovertSumoError, match="30 runs, more than the cap of 20"):
        load_scenario(scenario)
    monkeypatch.setenv("COVERT_SUMO_MAX_RUNS", "30")
    assert len(load_scenario(scenario)) == 30


def test_the_duplicate_check_is_linear(scratch, capsys) -> None:
    values = [str(i) for i in range(19_999)] + ["7"]  # 20,000 values, the last one a duplicate
    scenario = write(scratch, "dup.toml", f"[grid]\nseed = [{', '.join(values)}]\n")
    t0 = time.monotonic()
    one_error(cli(capsys, "batch", scenario, "--list"), "[grid] seed: value 7 appears twice")
    assert time.monotonic() - t0 < 5.0  # quadratic: 20,000 values took 15 s


# -- broken promise 8, risk 8: unreadable TOML -----------------------------------------------------------------------

@pytest.mark.parametrize("data, needles", [
    (b"\xff\xfe[uav]\n", ["bad.toml: not UTF-8 text", "at byte 0"]),
    (b"seed = 1\n# caf\xe9\n", ["bad.toml: not UTF-8 text"]),
    (b"\xef\xbb\xbfseed = 1\n", ["bad.toml: starts with a UTF-8 byte-order mark", "without BOM"]),
])
def test_a_config_file_that_is_not_utf8_or_has_a_bom_is_one_line(scratch, capsys, data, needles) -> None:
    (scratch / "bad.toml").write_bytes(data)
    one_error(cli(capsys, "run", "--config", "bad.toml"), *needles)
    one_error(cli(capsys, "batch", "bad.toml"), *needles)
    assert sorted(p.name for p in scratch.iterdir()) == ["bad.toml"]


# -- risk 2: output folders that are not run folders ------------------------------------------------------------------

def test_out_into_a_folder_that_is_not_a_run_folder_is_refused_and_kept(scratch, capsys, monkeypatch) -> None:
    monkeypatch.setattr(run_cli, "run_mission", _never)
    mine = scratch / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("my notes")
    (mine / "tracks.geojson").write_text("{}")
    before = tree(scratch)
    one_error(cli(capsys, "run", "--out", mine, "--no-export"), f"--out {mine}", "'notes.txt'",
              "which covert-sumo did not write", "accepted is a new or empty folder")
    networks = scratch / "networks"
    networks.mkdir()
    (networks / "Helsinki.osm.gz").write_bytes(b"x")
    one_error(cli(capsys, "run", "--out", "networks"), "--out networks", "'Helsinki.osm.gz'")
    one_error(cli(capsys, "run", "--out", "."), "--out .", "is the working folder or one of its parents")
    one_error(cli(capsys, "run", "--out", ".."), "--out ..", "working folder or one of its parents")
    assert tree(scratch) == {**before, "networks": None, "networks/Helsinki.osm.gz": b"x"}


def test_an_empty_out_is_refused_naming_where_it_came_from(scratch, capsys, monkeypatch) -> None:
    monkeypatch.setattr(run_cli, "run_mission", _never)
    one_error(cli(capsys, "run", "--out", ""), "--out ''", "accepted is a folder path")
    write(scratch, "run.toml", 'out = ""\n')
    one_error(cli(capsys, "run", "--config", "run.toml"), "run.toml: out = ''", "accepted is a folder path")
    one_error(cli(capsys, "run", "--config", "run.toml", "--out", " "), "--out ' '")
    assert sorted(p.name for p in scratch.iterdir()) == ["run.toml"]


# -- risk 3: two runs into one folder ----------------------------------------------------------------------------------

def test_a_second_run_into_a_folder_being_written_is_refused(scratch, capsys, monkeypatch) -> None:
    monkeypatch.setattr(run_cli, "run_mission", _never)
    with run_folder_lock(scratch / "results" / "run"):
        one_error(cli(capsys, "run", "--out", "results/run"), "--out results/run",
                  "another covert-sumo run is writing this folder")
    assert list(scratch.iterdir()) == []  # the lock file and the folders made for it are gone


# -- broken promise 10: --gui without a display-------------------------------------------------------------------------

def test_gui_without_a_display_is_refused_before_sumo_starts(scratch, capsys, monkeypatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(run_cli, "run_mission", _never)
    t0 = time.monotonic()
    one_error(cli(capsys, "run", "--gui"), "--gui", "no display", "DISPLAY")
    assert time.monotonic() - t0 < 10.0
    assert list(scratch.iterdir()) == []


# -- broken promise 9, risk 8: damaged batch runs are rerun; a .lock that is a folder-----------------------------------

@pytest.fixture(scope="module")
def two_runs(tmp_path_factory: pytest.TempPathFactory) -> tuple[Any, Path]:
    """The TWO_RUNS synthetic batch, run once (2 runs, one worker)."""
    base = tmp_path_factory.mktemp("two-runs")
    scenario = load_scenario(write(base, "s.toml", TWO_RUNS))
    result = run_batch(scenario, base / "out", jobs=1, progress=False)
    assert (result.total, result.failed) == (2, 0)
    return scenario, result.folder


@pytest.mark.parametrize("damage, state", [
    ("metrics-not-a-table", "partial"), ("summary-a-list", "partial"), ("steps-deleted", "partial"),
    ("steps-cut-mid-row", "partial"), ("steps-empty", "partial"), ("none", "done"),
])
def test_a_damaged_batch_run_is_not_done_and_is_rerun(two_runs, scratch, damage, state) -> None:
    import shutil

    scenario, folder = two_runs
    copy = scratch / "out" / folder.name
    shutil.copytree(folder, copy)
    key = sorted(r.key for r in scenario.runs)[0]
    run = copy / "runs" / key
    summary = json.loads((run / "summary.json").read_text())
    steps = (run / "steps.csv").read_bytes()
    if damage == "metrics-not-a-table":
        (run / "summary.json").write_text(json.dumps({**summary, "metrics": [1, 2]}))
    elif damage == "summary-a-list":
        (run / "summary.json").write_text("[1, 2]")
    elif damage == "steps-deleted":
        (run / "steps.csv").unlink()
    elif damage == "steps-cut-mid-row":
        (run / "steps.csv").write_bytes(steps[: len(steps) // 2 + 3])
    elif damage == "steps-empty":
        (run / "steps.csv").write_bytes(b"")
    store = RunStore(copy)
    assert store.state(key) == state
    write_aggregate(copy)  # never raises on a damaged run: it is left out, counted as not run
    again = run_batch(scenario, scratch / "out", jobs=1, progress=False)
    assert (again.ran, again.failed) == ((1, 0) if state == "partial" else (0, 0))
    assert store.state(key) == "done"
    assert json.loads((run / "summary.json").read_text())["metrics"]["slots"] == 15


def test_a_lock_that_is_a_folder_is_one_line(scratch, capsys) -> None:
    scenario = write(scratch, "s.toml", TWO_RUNS)
    (scratch / "results" / "batch" / "paper-fig6" / ".lock").mkdir(parents=True)
    one_error(cli(capsys, "batch", scenario), ".lock: cannot open the batch lock file", "delete it")


# -- risk 4: --jobs is capped-------------------------------------------------------------------------------------------

def test_jobs_is_capped_at_the_machine_with_a_warning(two_runs, scratch, capsys, monkeypatch) -> None:
    monkeypatch.setattr(batch_runner, "available_workers", lambda: (2, 2, 4000))
    scenario, _ = two_runs
    result = run_batch(scenario, scratch / "out", jobs=1000, progress=False)
    err = capsys.readouterr().err
    assert "--jobs 1000 capped at 2 worker(s) (2 usable core(s), 4000 MB available" in err
    assert result.failed == 0
    assert json.loads((result.folder / "sessions.jsonl").read_text().splitlines()[-1])["jobs"] == 2


def test_available_workers_respects_cores_and_memory() -> None:
    from covert_sumo.batch.runner import WORKER_MEMORY_MB, available_workers

    workers, cores, memory_mb = available_workers()
    assert 1 <= workers <= max(1, cores)
    if memory_mb >= 0:
        assert workers <= max(1, memory_mb // WORKER_MEMORY_MB)


# -- risk 5: SIGTERM to a batch ----------------------------------------------------------------------------------------

SLOW = """
[scenario]
name = "slow"
[run]
slots = 40
lambda = 5
[grid]
road = ["road1", "road2"]
seed = {start = 1, count = 8}
"""


def test_sigterm_stops_a_batch_like_ctrl_c(scratch) -> None:
    scenario = write(scratch, "slow.toml", SLOW)
    log = scratch / "log.txt"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with open(log, "w") as stream:
        proc = subprocess.Popen([sys.executable, "-m", "covert_sumo.cli", "batch", str(scenario), "--out",
                                 str(scratch / "out"), "--jobs", "2"], stdout=stream, stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)
    try:
        runs = scratch / "out" / "slow" / "runs"
        t0 = time.monotonic()
        # the first finished run: the batch process holds signals while it moves a run's folder into runs/ and
        # counts it (session "ran"), so a SIGTERM as soon as the folder appears still finds it counted
        while not (runs.is_dir() and any(not p.name.startswith(".") for p in runs.iterdir())):
            assert proc.poll() is None and time.monotonic() - t0 < 120, log.read_text()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 143
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    text = log.read_text()
    assert "covert-sumo: terminated (SIGTERM)" in text
    assert "leaked semaphore" not in text and "Traceback" not in text
    session = json.loads((scratch / "out" / "slow" / "sessions.jsonl").read_text().splitlines()[-1])
    assert session["interrupted"] is True and session["ran"] >= 1
    assert not [p for p in runs.iterdir() if p.name.startswith(".")]  # no staging left


class _Stop(Exception):
    pass


def test_held_signals_act_when_the_block_ends() -> None:
    def stop(signum: int, frame: object) -> None:
        raise _Stop(signum)

    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    try:
        for interrupt in (signal.default_int_handler, signal.SIG_IGN):  # SIG_IGN: a batch started with & by a script
            signal.signal(signal.SIGINT, interrupt)
            signal.signal(signal.SIGTERM, stop)  # as the CLI's SIGTERM handler raises Terminated
            done: list[str] = []
            with pytest.raises(_Stop if interrupt is signal.SIG_IGN else KeyboardInterrupt), held_signals():
                os.kill(os.getpid(), signal.SIGINT)
                os.kill(os.getpid(), signal.SIGTERM)
                done.append("stored")
                time.sleep(0.01)  # without the hold, a handler raises here at the latest
                done.append("counted")
            assert done == ["stored", "counted"]  # then the first signal acts; an ignored one lets SIGTERM act
            assert signal.getsignal(signal.SIGINT) is interrupt and signal.getsignal(signal.SIGTERM) is stop
    finally:
        signal.signal(signal.SIGINT, before[0])
        signal.signal(signal.SIGTERM, before[1])


# -- risk 7: report from incomplete data--------------------------------------------------------------------------------

def test_report_names_the_runs_left_out_and_marks_the_verdict(two_runs, scratch, capsys) -> None:
    import shutil

    from covert_sumo.studies.report import write_report

    scenario, folder = two_runs
    shutil.copytree(folder, scratch / "results" / "batch" / "paper-fig6")
    key = sorted(r.key for r in scenario.runs)[0]
    (scratch / "results" / "batch" / "paper-fig6" / "runs" / key / "summary.json").write_text("{\"key\": ")
    capsys.readouterr()
    text = write_report(scratch / "results").read_text()
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("covert-sumo report: warning: batch paper-fig6: 1 of 2 runs left out")
    assert f"{key} (damaged or incomplete files)" in err[0]
    assert f"**Incomplete data: batch paper-fig6: 1 of 2 runs left out: {key}" in text
    verdict = next(line for line in text.splitlines() if line.startswith("| Larger λ"))
    assert "(incomplete data: 1 of 2 runs of paper-fig6)" in verdict


# -- hypothesis: random TOML values through the config loader -------------------------------------------------------

def _toml_value(value: Any) -> str:
    """``value`` as a TOML value (floats incl. nan and inf, strings, booleans, arrays, inline tables)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + "}"


def _model_keys() -> dict[str, list[str]]:
    """Table -> its keys in the mission model (and a few keys no table has)."""
    from covert_sumo.config import PlannerConfig
    from covert_sumo.model import Mission
    from covert_sumo.prediction import UncertaintyParams

    out: dict[str, list[str]] = {}
    for info in fields_of(Mission):
        section = info.section_type
        if section is not None:
            out[info.key] = [i.key for i in fields_of(section)] + ["name", "bogus"]
    out["planner"] += [i.key for i in fields_of(PlannerConfig)]
    out["prediction"] += [i.key for i in fields_of(UncertaintyParams)]
    out["limits"], out["planner_config"] = out["uav"], out["planner"]
    return out


MODEL_KEYS = _model_keys()
SCALARS = st.one_of(
    st.integers(min_value=-(2 ** 63), max_value=2 ** 63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e-3, 1e308, -1e308, 2 ** 31, 10 ** 9]),
    st.text(max_size=8),
    st.sampled_from(["", "auto", "heading", "oracle", "sea-level", "receding", "E1,E2"]),
    st.booleans(),
)
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=3), st.dictionaries(st.sampled_from(["a", "name"]), SCALARS,
                                                                           max_size=2))
TOP_LEVEL = ["seed", "lambda", "eta", "planner", "predictor", "route", "max_slots", "slots_to_finish", "out", "export",
             "altitude_mode", "altitude_asl_m", "gui", "colour"]


@st.composite
def toml_documents(draw: st.DrawFn) -> str:
    """A TOML document of random model keys with random values (types, magnitudes, NaN/inf, empty)."""
    lines = [f"{key} = {_toml_value(draw(VALUES))}"
             for key in draw(st.lists(st.sampled_from(TOP_LEVEL), max_size=3, unique=True))]
    for table in draw(st.lists(st.sampled_from(sorted(MODEL_KEYS)), max_size=3, unique=True)):
        lines.append(f"[{table}]")
        keys = draw(st.lists(st.sampled_from(MODEL_KEYS[table]), max_size=4, unique=True))
        lines += [f"{key} = {_toml_value(draw(VALUES))}" for key in keys]
    return "\n".join(lines) + "\n"


class _Reached(CovertSumoError):
    """The configuration was accepted: the mission would start here."""


def _reached(*args: Any, **kwargs: Any) -> Any:
    raise _Reached("accepted")


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(document=toml_documents())
def test_random_toml_values_load_or_are_refused_in_one_line(scratch, capsys, monkeypatch, document) -> None:
    monkeypatch.setattr(run_cli, "run_mission", _reached)
    (scratch / "run.toml").write_text(document, encoding="utf-8")
    code, _, err = cli(capsys, "run", "--config", "run.toml", "--no-export")
    assert code == 2, (document, err)  # accepted (the mission would start) or refused: never a bug (exit 1)
    errors = [line for line in err if not line.startswith("covert-sumo: warning: ")]
    assert len(errors) == 1 and errors[0].startswith("covert-sumo: error: "), (document, err)
    assert len(err) == 1 or errors[0] == "covert-sumo: error: accepted", (document, err)  # warnings: a mission starts
    assert "Traceback" not in errors[0]
    assert sorted(p.name for p in scratch.iterdir()) == ["run.toml"], document  # nothing written either way


MEMORY_BOUND_MB = 1500  # a mission at the caps (MAX_DP_TRANSITIONS, the smallest v_max) stays under this


@pytest.mark.parametrize("flags", [
    ["--planner-grid-radial", "44", "--planner-grid-angular", "44", "--planner-beam", "2000",
     "--planner-heading-bins", "64", "--planner-primitive-parents", "0", "--planner-horizon-slots", "10"],
    ["--uav-v-max", "1"],
])
def test_a_mission_at_the_caps_stays_within_the_memory_bound(scratch, flags) -> None:
    import resource

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BOUND_MB << 20, MEMORY_BOUND_MB << 20))

    result = subprocess.run([sys.executable, "-m", "covert_sumo.cli", "sweep", "--road", "road1", "--slots", "4",
                             "--lambdas", "5", *flags], preexec_fn=limit, capture_output=True, text=True,
                            timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    assert "| 5 |" in result.stdout


NUMBERS = st.one_of(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6),
                    st.sampled_from([0.0, 1e-9, 1e-3, 0.01, 1.0, 150.0, 1000.0, 1e4, 1e308]))
MISSION_VALUES = {"uav.v_max": NUMBERS, "uav.w_max": NUMBERS, "uav.slot_s": NUMBERS, "uav.altitude_m": NUMBERS,
                  "disguise.lambda": NUMBERS, "disguise.eta": NUMBERS, "zone.r1_m": NUMBERS, "zone.r2_m": NUMBERS,
                  "zone.mu_rad": NUMBERS, "planner.grid_radial": st.integers(1, 2000),
                  "planner.beam": st.integers(1, 10 ** 6), "planner.heading_bins": st.integers(1, 400),
                  "planner.horizon_slots": st.integers(1, 60),
                  "planner.name": st.sampled_from(["heading", "paper", "random", "follow-me", "orbit"])}


@contextlib.contextmanager
def _address_space_bound(extra_mb: int) -> Iterator[None]:
    """Limit this process's address space to what it has now plus ``extra_mb`` (restored afterwards)."""
    import resource

    with open("/proc/self/status", encoding="ascii") as stream:
        size_kb = next(int(line.split()[1]) for line in stream if line.startswith("VmSize:"))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, ((size_kb >> 10) + extra_mb << 20, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@settings(max_examples=40, deadline=None)
@given(values=st.dictionaries(st.sampled_from(sorted(MISSION_VALUES)), st.none(), max_size=5).flatmap(
    lambda keys: st.fixed_dictionaries({k: MISSION_VALUES[k] for k in keys})))
def test_random_mission_values_are_refused_in_one_line_or_fly_within_the_memory_bound(values) -> None:
    from covert_sumo.experiments import synthetic_mission
    from covert_sumo.model import synthetic

    try:
        mission = synthetic("road1", 4, values)
    except CovertSumoError as exc:
        assert "\n" not in str(exc)
        return
    with _address_space_bound(MEMORY_BOUND_MB):
        result = synthetic_mission(mission)
    assert len(result.decisions) == 4
