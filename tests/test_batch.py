"""Batch experiments: scenario validation, stable keys, atomic resumable runs, interruption, Dask = local."""

import csv
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from io import StringIO
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import SMALL_PLANNER
from scipy import stats

from covert_sumo.batch import RunStore, config_hash, load_scenario, mean_ci95, run_batch
from covert_sumo.batch.aggregate import NONDETERMINISTIC, read_aggregate_csv
from covert_sumo.batch.progress import Progress, _fmt_duration
from covert_sumo.batch.scenario import canonical
from covert_sumo.cli import main
from covert_sumo.errors import ConfigError, InputFileError

ROOT = Path(__file__).resolve().parents[1]
TINY = """
[scenario]
name = "paper-fig8"
description = "a miniature of paper-fig8"

[run]
lambda = 10

[grid]
road = ["road1", "road3"]
slots = [20, 30]
planner = ["heading", "random"]
seed = [1, 2, 3]
""" + SMALL_PLANNER


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- scenario files ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("path", sorted((ROOT / "scenarios").glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_scenario_loads_under_its_name_with_its_readme_run_count(path):
    sc = load_scenario(path)  # a grid with two runs of the same mission is refused
    assert sc.name == path.stem and len({r.key for r in sc.runs}) == len(sc) > 0
    assert f"| `{path.name}` | {len(sc):,} |" in (ROOT / "README.md").read_text(encoding="utf-8")  # README's table


def test_the_readme_scenario_table_names_only_shipped_scenarios():
    listed = re.findall(r"^\| `([\w-]+\.toml)` \| [\d,]+ \|", (ROOT / "README.md").read_text(encoding="utf-8"), re.M)
    assert len(listed) >= 20 and sorted(listed) == sorted(p.name for p in (ROOT / "scenarios").glob("*.toml"))


def test_fig8_grid_is_the_papers_protocol():
    sc = load_scenario(ROOT / "scenarios" / "paper-fig8.toml")
    combos = {(r.labels["road"], r.labels["slots"], r.labels["planner"]) for r in sc.runs}
    assert len(combos) == 18 and {r.labels["seed"] for r in sc.runs} == set(range(1, 101))
    assert all(r.config["disguise"]["lambda"] == 10.0 for r in sc.runs)


@pytest.mark.parametrize("text, words", [
    ("[grid]\nseed = [1]\nfoo = [1]\n", ["[grid]", "'foo'"]),
    ("[run]\nlamda = 5\n[grid]\nseed = [1]\n", ["[run]", "'lamda'"]),
    ("[grid]\nseed = [1]\n[planner_config]\ngrid_radail = 3\n", ["[planner_config]", "'grid_radail'"]),
    ("[scenario]\nkindd = 'sumo'\n[grid]\nseed = [1]\n", ["[scenario]", "'kindd'"]),
    ("[grdi]\nseed = [1]\n", ["'grdi'"]),
    ("[grid]\nlambda = [1, -2]\n", ["[grid] lambda", "-2"]),
    ("[grid]\nplanner = ['heading', 'dp']\n", ["[grid] planner", "'dp'"]),
    ("[run]\nslots = 0\n[grid]\nseed = [1]\n", ["[run] slots", "0"]),
    ("[grid]\nroad = ['road9']\n", ["[grid] road", "'road9'"]),
    ("[grid]\nseed = []\n", ["[grid] seed", "empty"]),
    ("[grid]\nseed = {start = 1, count = 0}\n", ["[grid] seed", "empty range"]),
    ("[grid]\n", ["[grid] is empty"]),
    ("[run]\nseed = 1\n", ["no [grid]"]),
    ("[grid]\nseed = [1, 1]\n", ["seed", "twice"]),
    ("[run]\nseed = 1\n[grid]\nseed = [2]\n", ["'seed'", "both"]),
    ("[grid]\nseed = [1]\n[limits]\nv_max = -1\n", ["[limits]", "v_max"]),
    ("[grid]\nseed = [1]\n[roads.r]\npoints = [[0, 0]]\n", ["[roads.r]", "points"]),
    ("[scenario]\nkind = 'sumo'\n[grid]\nroute = ['helsinki-1']\nosm = ['nope.osm']\n", ["[grid] osm", "not found"]),
    ("[scenario]\nkind = 'sumo'\n[grid]\nroad = ['road1']\n", ["[grid]", "'road'", "sumo runs"]),
    ("[scenario]\ngroup_by = ['colour']\n[grid]\nseed = [1]\n", ["group_by", "'colour'"]),
])
def test_bad_scenarios_name_file_and_key(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises((ConfigError, InputFileError)) as err:
        load_scenario(path)
    message = str(err.value)
    assert str(path) in message
    for w in words:
        assert w in message


def test_cli_rejects_a_bad_scenario_in_one_line(tmp_path, capsys):
    path = write(tmp_path, "[grid]\nlambda = ['x']\n")
    assert main(["batch", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("covert-sumo: error:") and "lambda" in err[0] and str(path) in err[0]
    assert main(["batch", str(tmp_path / "missing.toml")]) == 2


def test_grid_union_and_custom_roads(tmp_path):
    text = """
[run]
slots = 30
[roads.bend]
points = [[-100, 0], [50, 0], [50, -100]]
turn_radius_m = 15
[[grid]]
road = ["bend", "turn90"]
planner = "heading"
seed = [1]
[[grid]]
road = ["bend"]
planner = "random"
seed = {start = 5, count = 3}
"""
    sc = load_scenario(write(tmp_path, text))
    assert len(sc) == 5 and sc.axes == ("road", "planner", "seed") and sc.group_by == ("road", "planner")
    bend = next(r for r in sc.runs if r.labels["road"] == "bend")
    assert bend.config["road_def"]["turn_radius_m"] == 15.0
    from covert_sumo.batch._roads import custom_road
    road = custom_road(**bend.config["road_def"])
    import numpy as np
    h = road.heading_at(np.linspace(0, road.length - 1e-6, 400))
    assert abs(h[0]) < 1e-9 and abs(h[-1] + math.pi / 2) < 1e-9  # east, then south after a right turn
    assert np.max(np.abs(np.diff(h))) < 0.1  # filleted: the heading turns in small steps
    assert road.length == pytest.approx(150 + 100 - 2 * 15 + 15 * math.pi / 2, abs=0.1)


# -- stable keys -------------------------------------------------------------------------------------------------
def test_config_hash_is_stable_and_canonical():
    identity = {"schema": 1, "kind": "synthetic", "road": "road1", "slots": 90, "lambda": 10.0, "seed": 3,
                "planner_config": {"beam": 600, "grid_radial": 12}}
    assert config_hash(identity) == "94929a203ee0211d"  # pinned: the key of a run must never drift
    shuffled = {"planner_config": {"grid_radial": 12.0, "beam": 600}, "seed": 3, "lambda": 10, "slots": 90.0,
                "road": "road1", "kind": "synthetic", "schema": 1}
    assert config_hash(shuffled) == config_hash(identity)  # key order and 10 vs 10.0 do not matter
    assert config_hash({**identity, "seed": 4}) != config_hash(identity)
    assert canonical({"a": (1, 2), "b": -0.0}) == {"a": [1.0, 2.0], "b": 0.0}


def test_run_keys_do_not_depend_on_file_or_folder(tmp_path):
    a = load_scenario(write(tmp_path, TINY, "a.toml"))
    (tmp_path / "sub").mkdir()
    b = load_scenario(write(tmp_path / "sub", TINY.replace('name = "paper-fig8"', 'name = "other"'), "b.toml"))
    assert [r.key for r in a.runs] == [r.key for r in b.runs]
    c = load_scenario(write(tmp_path, TINY.replace("beam = 60", "beam = 61"), "c.toml"))
    assert not {r.key for r in a.runs} & {r.key for r in c.runs}  # a planner setting is part of the key


# -- aggregation -------------------------------------------------------------------------------------------------
def test_mean_ci95_is_student_t():
    values = [1.0, 2.0, 4.0, 7.0]
    mean, half, n = mean_ci95(values)
    lo, hi = stats.t.interval(0.95, 3, loc=3.5, scale=stats.sem(values))
    assert n == 4 and mean == pytest.approx(3.5) and half == pytest.approx((hi - lo) / 2, rel=1e-12)
    assert mean_ci95([5.0, 5.0, 5.0])[1] == 0.0
    assert math.isnan(mean_ci95([2.0])[1]) and mean_ci95([2.0, math.nan])[2] == 1


def test_progress_line_and_eta():
    sc = load_scenario(ROOT / "scenarios" / "paper-fig6.toml")
    out = StringIO()
    bar = Progress("x", list(sc.runs), 2, 10, workers=2, stream=out, every_s=0.0)
    assert "ETA --:--" in bar.line()
    for spec in sc.runs[:4]:
        bar.update(spec.key, "ok", 1.0)
    bar.update(sc.runs[4].key, "failed", 1.0)
    text = out.getvalue()
    assert ("7/10" in text and "1 failed" in text and "2 already done" in text
            and "ETA --:--" not in text.splitlines()[-1])
    assert _fmt_duration(3725) == "1:02:05" and _fmt_duration(65) == "01:05"


# -- running ------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny_batch(tmp_path_factory):
    """The TINY grid (24 short runs, small planner grids) run once with the local process pool."""
    base = tmp_path_factory.mktemp("tiny")
    path = base / "tiny.toml"
    path.write_text(TINY, encoding="utf-8")
    sc = load_scenario(path)
    result = run_batch(sc, base / "out", jobs=2, progress=False)
    return sc, result


def _run_folders(folder: Path) -> list[Path]:
    return sorted(p for p in (folder / "runs").iterdir())


def test_batch_writes_one_folder_per_run_and_the_aggregate(tiny_batch):
    sc, result = tiny_batch
    assert (result.total, result.ran, result.failed) == (24, 24, 0)
    folders = _run_folders(result.folder)
    assert sorted(p.name for p in folders) == sorted(r.key for r in sc.runs)
    for p in folders:
        summary = json.loads((p / "summary.json").read_text())
        assert summary["key"] == p.name and summary["status"] == "ok" and (p / "steps.csv").exists()
        assert summary["metrics"]["slots"] == summary["labels"]["slots"]
        assert len((p / "steps.csv").read_text().splitlines()) == summary["labels"]["slots"] + 2  # header, 0..K
    rows = read_aggregate_csv(result.folder / "aggregate.csv")
    assert [(r["road"], r["slots"], r["planner"]) for r in rows][:3] == [("road1", 20, "heading"),
                                                                         ("road1", 20, "random"),
                                                                         ("road1", 30, "heading")]
    assert len(rows) == 8 and all(r["done"] == 3 for r in rows)
    heading, random = rows[0], rows[1]
    assert heading["mean_disguise_ci95"] == 0.0  # deterministic over seeds
    assert random["mean_disguise_ci95"] > 0.0  # the random benchmark varies with the seed
    mean, half, _ = mean_ci95([json.loads((result.folder / "runs" / r.key / "summary.json").read_text())
                               ["metrics"]["mean_disguise"] for r in sc.runs
                               if (r.labels["road"], r.labels["slots"], r.labels["planner"])
                               == ("road1", 20, "random")])
    assert random["mean_disguise_mean"] == pytest.approx(mean, rel=1e-9)
    assert random["mean_disguise_ci95"] == pytest.approx(half, rel=1e-9)
    assert "± " in (result.folder / "aggregate.md").read_text()
    assert len((result.folder / "runs.csv").read_text().splitlines()) == 25


def test_rerun_skips_done_and_reruns_failed_partial_and_missing(tiny_batch, tmp_path):
    sc, result = tiny_batch
    folder = tmp_path / sc.name
    shutil.copytree(result.folder, folder)
    keys = sorted(r.key for r in sc.runs)
    shutil.rmtree(folder / "runs" / keys[0])  # missing
    (folder / "runs" / keys[1] / "summary.json").write_text("{\"key\": ")  # partial (unreadable)
    failed = json.loads((folder / "runs" / keys[2] / "summary.json").read_text())
    (folder / "runs" / keys[2] / "summary.json").write_text(json.dumps({**failed, "status": "failed"}))
    (folder / "runs" / f".stage-{keys[3]}-deadbeef").mkdir()  # left by a killed batch
    store = RunStore(folder)
    assert [store.state(k) for k in keys[:4]] == ["missing", "partial", "failed", "done"]
    again = run_batch(sc, tmp_path, jobs=1, progress=False)
    assert (again.skipped, again.ran, again.failed) == (21, 3, 0)
    assert sorted(p.name for p in _run_folders(folder)) == keys  # staging cleaned, nothing duplicated
    assert all(store.state(k) == "done" for k in keys)
    assert run_batch(sc, tmp_path, jobs=1, progress=False).ran == 0


def test_a_run_that_raises_is_recorded_as_failed_and_the_batch_goes_on(tmp_path):
    from covert_sumo.sim import synthetic

    net, route = synthetic.straight_road(tmp_path / "net", 300.0)
    text = f"""
[scenario]
kind = "sumo"
[run]
net = "{net}"
max_slots = 40
predictor = "constant-velocity"
[grid]
route = ["{",".join(route)}", "no-such-edge"]
""" + SMALL_PLANNER
    sc = load_scenario(write(tmp_path, text))
    result = run_batch(sc, tmp_path / "out", jobs=2, progress=False)
    assert (result.total, result.failed) == (2, 1)
    by_route = {r.labels["route"]: r.key for r in sc.runs}
    bad = json.loads((result.folder / "runs" / by_route["no-such-edge"] / "summary.json").read_text())
    assert bad["status"] == "failed" and "RouteError" in bad["error"] and "no-such-edge" in bad["error"]
    good = result.folder / "runs" / by_route[",".join(route)]
    assert {"summary.json", "steps.csv", "uav_fcd.xml", "tracks.png"} <= {p.name for p in good.iterdir()}
    assert json.loads((good / "summary.json").read_text())["metrics"]["slots"] >= 10
    rows = read_aggregate_csv(result.folder / "aggregate.csv")
    assert sorted(r["failed"] for r in rows) == [0.0, 1.0]
    store = RunStore(result.folder)
    assert store.state(by_route["no-such-edge"]) == "failed"  # rerun on the next start (see the rerun test)
    with (result.folder / "runs.csv").open() as stream:
        runs = {r["key"]: r for r in csv.DictReader(stream)}
    ok = runs[by_route[",".join(route)]]
    assert float(ok["min_height_above_target_m"]) == pytest.approx(40.0)  # the 3-D view of a sumo run
    assert float(ok["mean_disguise_3d"]) > 0.0 and runs[by_route["no-such-edge"]]["mean_disguise_3d"] == ""


INTERRUPT = """
[scenario]
name = "interrupt"
[run]
slots = 25
lambda = 5
planner = "heading"
[grid]
seed = {start = 1, count = 12}
"""


def _default_sigint() -> None:
    """In the child: Ctrl-C's default action, even when this suite runs where SIGINT is ignored (a background job)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start_batch(scenario: Path, out: Path, log: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with open(log, "w") as stream:  # a file, not a pipe: workers inherit stderr
        return subprocess.Popen([sys.executable, "-m", "covert_sumo.cli", "batch", str(scenario), "--out", str(out),
                                 "--jobs", "2"], stdout=stream, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True, preexec_fn=_default_sigint)


def _wait_for_runs(folder: Path, n: int, proc: subprocess.Popen, timeout: float = 120.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        runs = folder / "runs"
        done = len([p for p in runs.iterdir() if not p.name.startswith(".")]) if runs.exists() else 0
        if done >= n:
            return done
        assert proc.poll() is None, "the batch ended before it could be interrupted"
        time.sleep(0.02)
    raise AssertionError("the batch did not get going")


def _group_gone(pgid: int, timeout: float = 15.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


def _interrupt(scenario: Path, out: Path, log: Path, after: int, how: str) -> None:
    """Start ``covert-sumo batch`` and stop it with ``how`` once ``after`` run folders exist."""
    proc = _start_batch(scenario, out, log)
    try:
        _wait_for_runs(out / "interrupt", after, proc)
        if how == "SIGINT":  # Ctrl-C in a terminal: the whole foreground process group
            os.killpg(proc.pid, signal.SIGINT)
        else:
            os.kill(proc.pid, signal.SIGKILL)  # the batch process only: its workers are orphaned
        proc.wait(timeout=30)
        if how == "SIGINT":
            assert proc.returncode == 130 and "interrupted" in log.read_text()
        else:
            assert proc.returncode == -signal.SIGKILL
        assert _group_gone(proc.pid, 10.0), f"worker processes outlived the batch ({how})"
    finally:
        if not _group_gone(proc.pid, 0.1):
            os.killpg(proc.pid, signal.SIGKILL)  # clean up processes of this test only


def test_batch_interrupted_by_sigint_then_sigkill_restarts_to_exactly_one_result_per_run(tmp_path):
    scenario = write(tmp_path, INTERRUPT)
    sc = load_scenario(scenario)
    out = tmp_path / "out"
    folder = out / "interrupt"
    store = RunStore(folder)

    def done() -> int:
        return sum(store.state(r.key) == "done" for r in sc.runs)

    _interrupt(scenario, out, tmp_path / "1.log", 3, "SIGINT")
    after_sigint = done()
    assert 3 <= after_sigint < len(sc), "interrupt came too late to test a restart"
    _interrupt(scenario, out, tmp_path / "2.log", after_sigint + 2, "SIGKILL")
    after_sigkill = done()
    assert after_sigint + 2 <= after_sigkill < len(sc), "kill came too late to test a restart"
    assert "already done" in (tmp_path / "2.log").read_text()
    restarted = run_batch(sc, out, jobs=2, progress=False)
    assert (restarted.skipped, restarted.ran, restarted.failed) == (after_sigkill, len(sc) - after_sigkill, 0)
    names = sorted(p.name for p in (folder / "runs").iterdir())
    assert names == sorted(r.key for r in sc.runs)  # exactly one folder per run, no staging left
    for name in names:
        assert json.loads((folder / "runs" / name / "summary.json").read_text())["key"] == name
    rows = read_aggregate_csv(folder / "aggregate.csv")
    assert len(rows) == 1 and rows[0]["done"] == len(sc) and rows[0]["failed"] == 0
    log = [json.loads(line) for line in (folder / "sessions.jsonl").read_text().splitlines()]
    assert [s["interrupted"] for s in log] == [True, False]  # the SIGKILLed session could not log itself
    assert log[-1]["ran"] == len(sc) - after_sigkill


def test_dask_local_cluster_gives_the_same_aggregate_as_local_processes(tiny_batch, tmp_path):
    pytest.importorskip("distributed")
    sc, local = tiny_batch
    dask = run_batch(sc, tmp_path, jobs=2, scheduler="local", progress=False)
    assert (dask.total, dask.ran, dask.failed) == (24, 24, 0)
    a = read_aggregate_csv(local.folder / "aggregate.csv")
    b = read_aggregate_csv(dask.folder / "aggregate.csv")
    skip = {f"{m}_{s}" for m in NONDETERMINISTIC for s in ("mean", "ci95")}
    assert len(a) == len(b) == 8
    for ra, rb in zip(a, b, strict=True):
        for col in ra:
            if col not in skip:
                assert ra[col] == rb[col] or (ra[col] != ra[col] and rb[col] != rb[col]), col


# -- figures and report -------------------------------------------------------------------------------------------
def test_plot_batch_and_run_folders(tiny_batch, tmp_path):
    from covert_sumo.studies.plots import plot_command

    _, result = tiny_batch
    paths = plot_command(result.folder, out_dir=tmp_path / "figs")
    assert [p.name for p in paths] == ["trajectories.png", "timeseries.png", "bars.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
    only = plot_command(result.folder, kinds=["bars"], where=["road=road3", "slots=30"], out_dir=tmp_path / "one")
    assert [p.name for p in only] == ["bars.png"]
    run = _run_folders(result.folder)[0]
    assert [p.name for p in plot_command(run, out_dir=tmp_path / "run")] == ["trajectories.png", "timeseries.png"]
    with pytest.raises(ConfigError):
        plot_command(run, kinds=["bars"])
    with pytest.raises(InputFileError):
        plot_command(tmp_path)
    with pytest.raises(ConfigError):
        plot_command(result.folder, where=["road"])


def test_report_compares_with_the_paper_from_the_batch_outputs(tiny_batch, tmp_path):
    from covert_sumo.studies.report import write_report

    _, result = tiny_batch
    shutil.copytree(result.folder, tmp_path / "batch" / "paper-fig8")
    path = write_report(tmp_path)
    text = path.read_text()
    assert path == tmp_path / "REPORT.md"
    for claim in ("Faster target → larger ν and disguise", "Curvier road → larger ν and disguise",
                  "Proposed vs random: lower objective", "κ ≈ 6.5–8.5"):
        line = next(line for line in text.splitlines() if line.startswith("| ") and claim in line)
        assert line.split(" | ")[-1].strip(" |") not in ("", "not measured")
    assert "Larger λ → larger ν" in text and "not measured" in text  # the fig6 batch was not run here
    assert "24 of 24 runs finished" in text
    for link in [line[line.index("](") + 2:-1] for line in text.splitlines() if line.startswith("![")]:
        assert (tmp_path / link).exists()
    with pytest.raises(InputFileError):
        write_report(tmp_path / "empty")
    # a section measured in the report that this one would give as not measured (its batch's run folders are
    # not here, e.g. a shipped batch): refused, the file kept
    fig6 = next(line for line in text.splitlines() if line.startswith("## Table II"))
    kept = text.replace(fig6 + "\n", fig6 + "\n\n`paper-fig6`: 1 of 1 runs finished (from elsewhere)\n", 1)
    path.write_text(kept.replace("Not measured: run `covert-sumo batch scenarios/paper-fig6.toml`.", "", 1))
    before = path.read_text()
    with pytest.raises(InputFileError, match=r"REPORT\.md: 1 section\(s\) measured there .*Table II.*--out"):
        write_report(tmp_path)
    assert path.read_text() == before
    assert "Not measured: run `covert-sumo batch scenarios/paper-fig6.toml`" in write_report(
        tmp_path, tmp_path / "elsewhere.md").read_text()
    # --update keeps that section as it is, and its claim's verdict, and makes the measured ones again
    claim = next(line for line in before.splitlines() if line.startswith("| Larger λ"))
    path.write_text(before.replace(claim, claim.replace("| not measured |", "| holds |")))
    updated = write_report(tmp_path, update=True).read_text()
    assert fig6 + "\n\n`paper-fig6`: 1 of 1 runs finished (from elsewhere)\n\n## " in updated  # blank lines trimmed
    assert claim.replace("| not measured |", "| holds |") in updated.splitlines()
    assert "`covert-sumo report --update` made again \"Fig. 8: proposed vs random" in updated
    assert updated.split("## Fig. 8", 1)[1] == text.split("## Fig. 8", 1)[1]  # the rest made again, the same
    # Fig. 8 sets the `planners` batch beside its own; made without it, it says so, and one made with it is kept
    note = "*Made without `planners` (no run folders here): what this section sets beside it is left out.*"
    assert note in text.split("## Fig. 8", 1)[1].split("\n## ", 1)[0]
    path.write_text(updated.replace(note + "\n", "", 1))  # as if made with the planners batch
    with pytest.raises(InputFileError, match=r"2 section\(s\) .*Table II.*; Fig\. 8"):
        write_report(tmp_path)
    assert note not in write_report(tmp_path, update=True).read_text()


def test_report_update_needs_a_readable_report_of_its_own_and_says_when_terrain_is_not_measured(
        tiny_batch, tmp_path, capsys):
    from covert_sumo.studies.report import write_report

    _, result = tiny_batch
    shutil.copytree(result.folder, tmp_path / "batch" / "paper-fig8")
    (tmp_path / "REPORT.md").write_bytes(b"\xff\xfe not text")
    with pytest.raises(InputFileError, match=r"REPORT\.md: the existing report cannot be read .*UTF-8"):
        write_report(tmp_path, update=True)
    (tmp_path / "REPORT.md").write_text("my notes\n")  # not this command's report: nothing kept, a fresh header
    text = write_report(tmp_path, update=True).read_text()
    assert "is not a report of this command" in capsys.readouterr().err
    assert text.split("\n")[2].startswith("Generated by `covert-sumo report` at ") and "my notes" not in text
    assert "## Figs. 13–14: terrain" in text and "Not measured: run `covert-sumo terrain`." in text


CRASH = """
[scenario]
name = "crash"
[run]
slots = 12
lambda = 5
planner = "heading"
[grid]
road = ["road1", "road2", "road3", "straight"]
seed = [1, 2]
""" + SMALL_PLANNER


def test_a_run_that_kills_its_worker_is_recorded_failed_and_the_batch_goes_on(tmp_path):
    from crash_worker import abort_on_road2, always_abort

    sc = load_scenario(write(tmp_path, CRASH))
    result = run_batch(sc, tmp_path / "out", jobs=2, progress=False, worker=abort_on_road2)
    store = RunStore(result.folder)
    states = {r.labels["road"] + str(r.labels["seed"]): store.state(r.key) for r in sc.runs}
    assert states == {k: ("failed" if k.startswith("road2") else "done") for k in states}
    assert result.failed == 2 and result.ran == len(sc.runs)
    failed = next(r for r in sc.runs if r.labels["road"] == "road2")
    summary = json.loads((store.folder(failed.key) / "summary.json").read_text())
    assert "worker process died running this run" in summary["error"]
    with pytest.raises(RuntimeError, match="keep dying before finishing any run"):
        run_batch(load_scenario(write(tmp_path, CRASH.replace('"crash"', '"never"'))), tmp_path / "out", jobs=2,
                  progress=False, worker=always_abort)


def test_resuming_a_batch_made_by_other_code_warns(tmp_path):
    from covert_sumo.batch.runner import stale_code_warning

    folder = tmp_path / "b"
    folder.mkdir()
    old = {"ran": 5, "code": {"git_commit": "a" * 40, "git_modified": []}}
    same = {"ran": 3, "code": {"git_commit": "b" * 40, "git_modified": []}}
    (folder / "sessions.jsonl").write_text(json.dumps(same) + "\n")
    now = {"git_commit": "b" * 40, "git_modified": []}
    assert stale_code_warning("x", folder, now, kept=3) == ""  # one code version only
    (folder / "sessions.jsonl").write_text(json.dumps(old) + "\n" + json.dumps(same) + "\n")
    text = stale_code_warning("x", folder, now, kept=8)
    assert text.startswith("batch x: warning: 8 finished run(s) are kept") and "commit aaaaaaa; now bbbbbbb" in text
    assert stale_code_warning("x", folder, now, kept=0) == ""  # nothing kept: nothing stale
    assert "+modified" in stale_code_warning("x", folder, {**now, "git_modified": ["covert_sumo/dp.py"]}, kept=8)
    assert stale_code_warning("x", folder, {"covert_sumo": "0.1.0"}, kept=8) == ""  # not a git checkout: unknown


def test_resuming_a_batch_made_with_other_packages_warns(tmp_path):
    from covert_sumo.batch.runner import package_changes, stale_code_warning

    folder = tmp_path / "b"
    folder.mkdir()
    versions = {"covert_sumo": "0.1.0", "numpy": "2.4.6", "numba": "0.68.1", "cpu": "AMD EPYC"}
    now = {"git_commit": "b" * 40, "git_modified": [], "versions": versions}
    older = {**versions, "covert_sumo": "0.0.9", "numpy": "2.3.1"}
    unrecorded = {"ran": 2, "code": {"git_commit": "b" * 40, "git_modified": []}}
    (folder / "sessions.jsonl").write_text(json.dumps(unrecorded) + "\n")
    assert stale_code_warning("x", folder, now, kept=2) == ""  # same commit, packages not recorded then: unknown
    same = {"ran": 3, "code": {**now, "versions": older}}
    (folder / "sessions.jsonl").write_text(json.dumps(same) + "\n")
    text = stale_code_warning("x", folder, now, kept=3)
    assert "with other packages: numpy 2.3.1 (now 2.4.6)" in text and "other code" not in text
    assert package_changes([older, {}], versions) == ["numpy 2.3.1 (now 2.4.6)"]  # covert_sumo's own: the commit's
    assert package_changes([{**versions, "cpu": "Intel Xeon"}], versions) == ["cpu Intel Xeon (now AMD EPYC)"]
    assert package_changes([versions], versions) == []
    paths = {**versions, "numpy_paths": "X86_V3"}  # recorded since numpy's paths are pinned
    assert package_changes([versions], paths) == ["numpy_paths not recorded (now X86_V3)"]  # they may have differed
    assert package_changes([{**paths, "numpy_paths": ""}], paths) == ["numpy_paths '' (now X86_V3)"]  # baseline only
    avx512 = {**paths, "numpy_paths": "X86_V3 X86_V4"}
    assert package_changes([avx512], paths) == ["numpy_paths X86_V3 X86_V4 (now X86_V3)"]


def test_a_batch_status_line_names_the_packages_its_sessions_ran_with():
    from covert_sumo.studies.report.analysis import packages_line

    versions = {"covert_sumo": "0.1.0", "python": "3.11.7", "numpy": "2.4.6", "machine": "x86_64", "cpu": "AMD EPYC"}
    ran = {"ran": 4, "code": {"versions": versions}}
    assert packages_line([ran, {"ran": 0, "code": {"versions": {**versions, "numpy": "1.0"}}}]) == \
        "python 3.11.7, numpy 2.4.6; x86_64 AMD EPYC"  # a session that ran nothing does not count
    assert packages_line([{"ran": 4, "code": {"git_commit": "a" * 40}}]) == "package versions not recorded"
    assert packages_line([{"ran": 1, "code": {"versions": {**versions, "numpy": "2.3.1"}}}, ran]) == \
        "packages differ between sessions: numpy 2.3.1 (now 2.4.6)"
    assert packages_line([{"ran": 2, "code": {"git_commit": "a" * 40}}, ran]) == \
        "package versions not recorded by 1 of 2 sessions, the others': python 3.11.7, numpy 2.4.6; x86_64 AMD EPYC"


def test_planning_slots_before_a_swing():
    from covert_sumo.studies.report import planning_before_swing

    cause = np.array(["", "", "planning", "planning", "", "planning", "", "", "planning", ""], dtype=object)
    speed = np.array([1.0, 1.0, 5.0, 30.0, 1.0, 1.0, 1.0, 1.0, 1.0, 25.0])
    # the stretch at rows 2-3 meets a zone faster than 20 m/s within 2 slots of its start (row 3); the
    # one at row 5 does not (rows 5-6); the one at row 8 does (row 9)
    assert planning_before_swing({"out_cause": cause, "zone_speed": speed}, 20.0) == 3
    assert planning_before_swing({"out_cause": cause, "zone_speed": speed}, 20.0, ahead=1) == 0


def test_report_pools_the_co_sim_seeds_batch(tmp_path):
    from covert_sumo.sim import synthetic
    from covert_sumo.studies.report import write_report

    net, route = synthetic.t_intersection(tmp_path / "net")
    text = f"""
[scenario]
name = "co-sim-seeds"
kind = "sumo"
group_by = ["route", "predictor", "prediction_signal_timing"]
[run]
net = "{net}"
route = "{",".join(route)}"
max_slots = 30
[grid]
seed = [1, 2]
predictor = ["route-aware", "oracle"]
""" + SMALL_PLANNER
    result = run_batch(load_scenario(write(tmp_path, text)), tmp_path / "results" / "batch", jobs=2, progress=False)
    assert result.failed == 0
    report = write_report(tmp_path / "results").read_text()
    section = report[report.index("## Co-simulation over seeds"):]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "route-aware (driver)" in line]
    assert len(rows) == 2 and rows[1].startswith("| **all** | route-aware (driver) | 2 |")
    assert any(line.startswith("| **all** | oracle | 2 |") for line in section.splitlines())
    assert "route-aware + signal timing" not in section  # not in this batch
