"""Issue 5, bad input: every user error is one line on stderr, exit 2, no traceback, no output left behind.

The CLI is called in-process (``covert_sumo.cli.main``) from a scratch working folder, so the
default output folder ``results/`` is ``tmp_path/results``; each test also checks that the
``--out`` path was not created and that the repository's ``results/`` gained nothing. One test
runs the real console script, one checks that a bug exits 1 with its traceback.
"""

from __future__ import annotations

import bz2
import gzip
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from covert_sumo.cli import main
from covert_sumo.sim.network import NETWORKS_DIR, run_netconvert

ROOT = Path(__file__).resolve().parents[1]
REPO_RESULTS = ROOT / "results"
CONSOLE_SCRIPT = Path(sys.executable).with_name("covert-sumo")
WEST_OAKLAND = NETWORKS_DIR / "West-Oakland.osm.gz"

# A tiny network built from plain XML: A2B (drivable) -> B2C (disallow="passenger"); D2E elsewhere, not connected.
NODES = """<nodes>
    <node id="A" x="0" y="0"/><node id="B" x="200" y="0"/><node id="C" x="400" y="0"/>
    <node id="D" x="0" y="300"/><node id="E" x="200" y="300"/>
</nodes>
"""
EDGES = """<edges>
    <edge id="A2B" from="A" to="B" numLanes="1" speed="13.89"/>
    <edge id="B2C" from="B" to="C" numLanes="1" speed="13.89" disallow="passenger"/>
    <edge id="D2E" from="D" to="E" numLanes="1" speed="13.89"/>
</edges>
"""
FOOTWAY_OSM = """<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="test">
    <node id="1" lat="60.1700" lon="24.9400"/>
    <node id="2" lat="60.1710" lon="24.9400"/>
    <way id="10"><nd ref="1"/><nd ref="2"/><tag k="highway" v="footway"/></way>
</osm>
"""
DISCONNECTED_OSM = """<?xml version="1.0" encoding="UTF-8"?>
<osm version="0.6" generator="test">
    <node id="1" lat="60.1700" lon="24.9400"/>
    <node id="2" lat="60.1720" lon="24.9400"/>
    <node id="3" lat="60.1700" lon="24.9600"/>
    <node id="4" lat="60.1720" lon="24.9600"/>
    <way id="10"><nd ref="1"/><nd ref="2"/><tag k="highway" v="residential"/></way>
    <way id="11"><nd ref="3"/><nd ref="4"/><tag k="highway" v="residential"/></way>
</osm>
"""


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Bad (and a few good) input files, made once."""
    d = tmp_path_factory.mktemp("inputs")
    (d / "tiny.nod.xml").write_text(NODES)
    (d / "tiny.edg.xml").write_text(EDGES)
    run_netconvert(["--node-files", "tiny.nod.xml", "--edge-files", "tiny.edg.xml", "--output-file", "tiny.net.xml",
                    "--no-turnarounds", "--no-warnings"], d / "tiny.edg.xml", cwd=d)
    osm = gzip.decompress(WEST_OAKLAND.read_bytes())
    gz, bz = gzip.compress(osm), bz2.compress(osm)
    files = {
        "tiny_net": d / "tiny.net.xml",
        "folder.osm": d / "folder.osm",
        "broken-link.osm": d / "broken-link.osm",
        "missing.osm": d / "missing.osm",
        "html.osm": d / "html.osm",
        "text.osm": d / "text.osm",
        "empty.osm": d / "empty.osm",
        "half.osm": d / "half.osm",
        "half.osm.gz": d / "half.osm.gz",
        "garbage.osm.gz": d / "garbage.osm.gz",
        "half.osm.bz2": d / "half.osm.bz2",
        "garbage.osm.bz2": d / "garbage.osm.bz2",
        "footway.osm": d / "footway.osm",
        "disconnected.osm": d / "disconnected.osm",
        "osm-root.net.xml": d / "osm-root.net.xml",
        "half.net.xml": d / "half.net.xml",
        "half.net.xml.gz": d / "half.net.xml.gz",
        "folder.net.xml": d / "folder.net.xml",
        "folder.toml": d / "folder.toml",
        "broken-link.toml": d / "broken-link.toml",
        "a-file": d / "a-file",
    }
    files["folder.osm"].mkdir()
    files["folder.net.xml"].mkdir()
    files["folder.toml"].mkdir()
    os.symlink(d / "nowhere" / "gone.osm", files["broken-link.osm"])
    os.symlink(d / "nowhere" / "gone.toml", files["broken-link.toml"])
    files["html.osm"].write_text("<html><body>not a map</body></html>\n")
    files["text.osm"].write_text("roads: many\n")
    files["empty.osm"].write_bytes(b"")
    files["half.osm"].write_bytes(osm[: len(osm) // 2])
    files["half.osm.gz"].write_bytes(gz[: len(gz) // 2])
    files["garbage.osm.gz"].write_bytes(b"\x1f\x8b" + b"not deflate data" * 64)
    files["half.osm.bz2"].write_bytes(bz[: len(bz) // 2])
    files["garbage.osm.bz2"].write_bytes(b"BZh9" + b"not bzip2 data" * 64)
    files["footway.osm"].write_text(FOOTWAY_OSM)
    files["disconnected.osm"].write_text(DISCONNECTED_OSM)
    files["osm-root.net.xml"].write_text(FOOTWAY_OSM)
    net = files["tiny_net"].read_bytes()
    files["half.net.xml"].write_bytes(net[: len(net) // 2])
    files["half.net.xml.gz"].write_bytes(gzip.compress(net)[: len(gzip.compress(net)) // 2])
    files["a-file"].write_text("a regular file, not a folder\n")
    return files


def _listing(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()} if folder.is_dir() else set()


def _cache_temp_files() -> set[str]:
    cache = NETWORKS_DIR / ".cache"
    return {p.name for p in cache.iterdir() if p.name.startswith(".")} if cache.is_dir() else set()


CACHE_SETTLE_S = 120.0  # [s] a temporary file new in networks/.cache may take to go: another xdist worker's build


def _left_cache_temp_files(before: set[str]) -> set[str]:
    """The temporary files in networks/.cache not in ``before`` that stay (a build in flight removes its own)."""
    deadline = time.monotonic() + CACHE_SETTLE_S
    while (left := _cache_temp_files() - before) and time.monotonic() < deadline:
        time.sleep(0.5)
    return left


@pytest.fixture
def cli(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]):
    """``cli(*argv)`` -> (exit code, stdout, stderr lines), run in-process from ``tmp_path/work``."""
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    repo_results = _listing(REPO_RESULTS)
    cache_temps = _cache_temp_files()

    def call(*argv: str | Path) -> tuple[int, str, list[str]]:
        capsys.readouterr()
        code = main([str(a) for a in argv])
        captured = capsys.readouterr()
        return code, captured.out, captured.err.splitlines()

    yield call
    assert not (work / "results").exists(), "a user error left a results/ folder behind"
    assert _listing(REPO_RESULTS) == repo_results, "a user error added something to the repository's results/"
    assert not _left_cache_temp_files(cache_temps), "a failed network build left a temporary file in networks/.cache"


def user_error(result: tuple[int, str, list[str]], *needles: str) -> str:
    """Assert exit 2 and exactly one stderr line without a traceback that contains every needle; return it."""
    code, _, err = result
    assert code == 2, f"exit code {code}, stderr {err}"
    assert len(err) == 1, f"expected one stderr line, got {err}"
    line = err[0]
    assert line.startswith("covert-sumo: error: ") and "Traceback" not in line
    for needle in needles:
        assert needle in line, f"{needle!r} not in {line!r}"
    return line


# -- files ------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("flag, name, needles", [
    ("--osm", "folder.osm", ["not found (or not a regular file)", "expected an existing file"]),
    ("--osm", "broken-link.osm", ["not found (or not a regular file)", "expected an existing file"]),
    ("--osm", "missing.osm", ["not found", "expected an existing file"]),
    ("--osm", "html.osm", ["root element is <html>", "expected OSM XML"]),
    ("--osm", "text.osm", ["not XML", "expected OSM XML"]),
    ("--osm", "empty.osm", ["not XML", "expected OSM XML"]),
    ("--osm", "half.osm", ["netconvert failed", "expected a complete, well-formed OSM XML extract"]),
    ("--osm", "half.osm.gz", ["corrupt gzip file", "expected gzip-compressed OSM XML"]),
    ("--osm", "garbage.osm.gz", ["corrupt gzip file", "expected gzip-compressed OSM XML"]),
    ("--osm", "half.osm.bz2", ["corrupt bz2 file", "expected bzip2-compressed OSM XML"]),
    ("--osm", "garbage.osm.bz2", ["corrupt bz2 file", "expected bzip2-compressed OSM XML"]),
    ("--osm", "tiny_net", ["unsupported map file type", ".osm, .osm.gz, .osm.bz2, .osm.pbf"]),
    ("--osm", "footway.osm", ["no drivable roads", "expected an OSM extract containing roads open to passenger cars"]),
    ("--osm", "disconnected.osm", ["are all disconnected", "expected an OSM extract with connected roads"]),
    ("--net", "folder.net.xml", ["SUMO network not found (or not a regular file)", "expected an existing file"]),
    ("--net", "broken-link.osm", ["SUMO network not found", "expected an existing file"]),
    ("--net", "osm-root.net.xml", ["root element is <osm>, not <net>", "expected a SUMO network"]),
    ("--net", "half.net.xml", ["unreadable SUMO network", "expected a .net.xml written by netconvert"]),
    ("--net", "half.net.xml.gz", ["corrupt gzip file", "expected a SUMO network"]),
    ("--config", "folder.toml", ["cannot read config file"]),
    ("--config", "broken-link.toml", ["config file not found", "expected an existing TOML file"]),
])
def test_bad_input_file(cli, inputs, tmp_path, flag, name, needles) -> None:
    out = tmp_path / "out"
    args = ["run", flag, inputs[name], "--out", out]
    if flag == "--net":
        args += ["--route", "A2B"]
    line = user_error(cli(*args), *needles)
    assert str(inputs[name]) in line  # names the file
    assert not out.exists()


@pytest.mark.parametrize("name", ["folder.toml", "broken-link.toml", "missing.osm", "html.osm"])
def test_bad_scenario_file(cli, inputs, tmp_path, name) -> None:
    out = tmp_path / "out"
    line = user_error(cli("batch", inputs[name], "--out", out, "--quiet"), str(inputs[name]))
    assert "scenario file" in line or "not valid TOML" in line
    assert not out.exists()


# -- routes -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("route, needles", [
    ("A2B,NOPE", ["route edge 'NOPE' is not in the network", "expected the ID of a non-internal edge"]),
    (":B_0", ["route edge ':B_0' is not in the network"]),
    ("A2B,D2E", ["route edges 'A2B' -> 'D2E' are not connected", "expected a passenger-drivable path"]),
    ("A2B,B2C", ["route edge 'B2C' does not allow passenger cars",
                 "expected an edge with a lane open to vClass passenger"]),
    ("B2C", ["route edge 'B2C' does not allow passenger cars"]),
    ("auto", ["route 'auto'", "no route of 600-1500 m", "expected a larger, connected network"]),
])
def test_bad_route(cli, inputs, tmp_path, route, needles) -> None:
    out = tmp_path / "out"
    line = user_error(cli("run", "--net", inputs["tiny_net"], "--route", route, "--out", out), *needles)
    assert str(inputs["tiny_net"]) in line  # names the network file
    assert not out.exists()


def test_bad_route_in_config_file(cli, inputs, tmp_path) -> None:
    config = tmp_path / "run.toml"
    config.write_text(f'net = "{inputs["tiny_net"]}"\nroute = ["A2B", "B2C"]\nout = "{tmp_path / "out"}"\n')
    user_error(cli("run", "--config", config), "'B2C' does not allow passenger cars")
    assert not (tmp_path / "out").exists()


# -- parameters -------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("toml, needles", [
    ("[zone]\nr1_m = 80.0\nr2_m = 50.0\n", ["[zone]", "r2_m = 50.0, r1_m = 80.0", "accepted is r2_m > r1_m"]),
    ("[zone]\nr1_m = 50.0\nr2_m = 50.0\n", ["[zone]", "accepted is r2_m > r1_m"]),
    ("[zone]\nr1_m = -1.0\n", ["[zone]", "r1_m = -1.0", "accepted is a finite number >= 0 [m]"]),
    ("[zone]\nmu_rad = 0.0\n", ["[zone]", "mu_rad = 0.0", "accepted is a finite number > 0 and < 6.28319 [rad]"]),
    ("[zone]\nmu_rad = 6.5\n", ["[zone]", "mu_rad = 6.5", "accepted is a finite number > 0 and < 6.28319 [rad]"]),
    ("[zone]\nmu_rad = 'wide'\n", ["[zone]", "mu_rad = 'wide'", "accepted is a finite number"]),
    ("[zone]\nr2_m = nan\n", ["[zone]", "r2_m = nan", "accepted is a finite number"]),
    ("[limits]\nv_max = 0.0\n", ["[limits]", "v_max = 0.0", "accepted is a finite number >= 1 and <= 150"]),
    ("[limits]\nv_max = -5.0\n", ["[limits]", "v_max = -5.0", "accepted is a finite number >= 1 and <= 150"]),
    ("[limits]\nv_max = true\n", ["[limits]", "v_max = True", "accepted is a finite number >= 1 and <= 150"]),
    ("[limits]\nw_max = 0.0\n", ["[limits]", "w_max = 0.0", "accepted is a finite number >= 0.01"]),
    ("[limits]\nw_max = -1.0\n", ["[limits]", "w_max = -1.0", "accepted is a finite number >= 0.01"]),
    ("[limits]\nw_max = 4.0\n", ["[limits]", "w_max * slot_s", "accepted is < pi"]),
    ("[limits]\nslot_s = 0.0\n", ["[limits]", "slot_s = 0.0", "accepted is a finite number >= 0.001"]),
    ("[limits]\nslot_s = -1.0\n", ["[limits]", "slot_s = -1.0", "accepted is a finite number >= 0.001"]),
    ("[limits]\naltitude_m = -40.0\n", ["[limits]", "altitude_m = -40.0", "accepted is a finite number >= 0"]),
    ("[planner_config]\nhorizon_slots = 0\n", ["[planner_config]", "horizon_slots = 0", "accepted is an integer >= 1"]),
    ("[planner_config]\nhorizon_slots = 2.5\n", ["[planner_config]", "horizon_slots = 2.5", "integer >= 1"]),
    ("[planner_config]\nlookahead_slots = -1\n", ["[planner_config]", "lookahead_slots = -1", "integer >= 0"]),
    ("lambda = -1.0\n", ["lambda = -1.0", "accepted is a finite number >= 0"]),
    ("lambda = 'high'\n", ["lambda = 'high'", "accepted is a finite number >= 0"]),
    ("eta = -1.0\n", ["eta = -1.0", "accepted is a finite number >= 0"]),
    ("seed = 'one'\n", ["seed = 'one'", "accepted is an integer >= 0 and < 2147483648"]),
    ("max_slots = 0\n", ["max_slots = 0", "accepted is an integer >= 1"]),
    ("slots_to_finish = 0\n", ["slots_to_finish = 0", "accepted is an integer >= 1"]),
    ("planner = 'magic'\n", ["planner = 'magic'", "accepted are"]),
    ("prediction_base_m = -1.0\n", ["prediction_base_m = -1.0", "accepted is a finite number >= 0"]),
    ("colour = 'red'\n", ["unknown key 'colour'", "accepted keys:"]),
    ("[zone]\nradius = 3\n", ["[zone]", "unknown key 'radius'", "accepted keys: mu_rad, r1_m, r2_m"]),
    ("[limits]\nvmax = 3\n", ["[limits]", "unknown key 'vmax'", "v_max"]),
    ("zone = 3\n", ["key 'zone' must be a table [zone]"]),
    ("lambda = = 1\n", ["not valid TOML"]),
])
def test_bad_parameter_in_config_file(cli, inputs, tmp_path, toml, needles) -> None:
    config = tmp_path / "run.toml"
    config.write_text(f'net = "{inputs["tiny_net"]}"\nroute = "A2B"\n' + toml)
    out = tmp_path / "out"
    line = user_error(cli("run", "--config", config, "--out", out), *needles)
    assert str(config) in line  # names the file
    assert not out.exists()


@pytest.mark.parametrize("flags, needles", [
    (["--lambda", "-1"], ["lambda = -1.0", "accepted is a finite number >= 0"]),
    (["--lambda", "nan"], ["lambda = nan", "accepted is a finite number >= 0"]),
    (["--lambda", "lots"], ["argument --lambda: invalid float value: 'lots'", "see covert-sumo run --help"]),
    (["--seed", "-1"], ["seed = -1", "accepted is an integer >= 0 and < 2147483648"]),
    (["--seed", "x"], ["argument --seed: invalid int value: 'x'"]),
    (["--max-slots", "0"], ["max_slots = 0", "accepted is an integer >= 1"]),
    (["--slots-to-finish", "0"], ["slots_to_finish = 0"]),
    (["--planner", "magic"], ["argument --planner: invalid choice: 'magic'"]),
    (["--no-such-flag"], ["unrecognized arguments: --no-such-flag"]),
])
def test_bad_parameter_on_command_line(cli, inputs, tmp_path, flags, needles) -> None:
    out = tmp_path / "out"
    user_error(cli("run", "--net", inputs["tiny_net"], "--route", "A2B", "--out", out, *flags), *needles)
    assert not out.exists()


@pytest.mark.parametrize("toml", [
    "prediction_base_m = 20.0\nprediction_growth_m_per_slot = 0.0\n",  # R1 + e1 > R2 - e1
    "prediction_heading_uncertainty_rad = 0.5\n",  # no angular width left (mu/2 = 0.39 rad)
    "prediction_base_m = 10.0\nprediction_growth_m_per_slot = 6.0\n",
])
def test_uncertainty_that_empties_every_zone(cli, inputs, tmp_path, toml) -> None:
    config = tmp_path / "run.toml"
    config.write_text(f'net = "{inputs["tiny_net"]}"\nroute = "A2B"\n' + toml)
    out = tmp_path / "out"
    user_error(cli("run", "--config", config, "--out", out), "every zone is empty", "accepted is", str(config))
    assert not out.exists()


def test_target_faster_than_the_uav_is_refused_up_front(cli, inputs, tmp_path) -> None:
    out = tmp_path / "out"  # A2B is 200 m: 5 slots is ~40 m/s, Vmax is 20 m/s
    user_error(cli("run", "--net", inputs["tiny_net"], "--route", "A2B", "--slots-to-finish", "5", "--out", out),
               "slots_to_finish = 5", "v_max", "accepted is slots_to_finish >=")
    assert not out.exists()


# -- scenario files ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("text, needles", [
    ("[scenariox]\n[grid]\nseed = [1]\n", ["unknown key 'scenariox'", "accepted top-level keys/tables"]),
    ("[scenario]\nnmae = 'x'\n[grid]\nseed = [1]\n", ["[scenario] unknown key 'nmae'", "accepted keys: name"]),
    ("[run]\nspeed = 3\n[grid]\nseed = [1]\n", ["[run] unknown key 'speed'", "accepted keys for synthetic runs"]),
    ("[grid]\nseed = [1]\ncolour = ['red']\n", ["[grid] unknown key 'colour'", "accepted keys for synthetic runs"]),
    ("[limits]\nvmax = 3\n[grid]\nseed = [1]\n", ["[limits]", "unknown key 'vmax'", "accepted keys"]),
    ("[planner_config]\nbeam = 0\n[grid]\nseed = [1]\n", ["[planner_config]", "beam = 0", "integer >= 1"]),
    ("[grid]\nslots = ['many']\n", ["[grid] slots", "slots = 'many'", "accepted is an integer >= 1"]),
    ("[grid]\nslots = [true]\n", ["[grid] slots", "slots = True", "accepted is an integer >= 1"]),
    ("[grid]\nseed = [1.5]\n", ["[grid] seed", "seed = 1.5", "accepted is an integer"]),
    ("[run]\nlambda = 'big'\n[grid]\nseed = [1]\n", ["[run] lambda", "lambda = 'big'", "finite number >= 0"]),
    ("[limits]\nv_max = 'fast'\n[grid]\nseed = [1]\n", ["[limits]", "v_max = 'fast'", "finite number >= 1"]),
    ("[scenario]\nkind = 3\n[grid]\nseed = [1]\n", ["[scenario] kind = 3", "accepted are synthetic, sumo"]),
    ("[scenario]\ngroup_by = 'road'\n[grid]\nseed = [1]\n", ["group_by = 'road'", "accepted is a list"]),
    ("grid = 5\n", ["grid must be a [grid] table"]),
    ("[grid]\n", ["[grid] is empty", "accepted is at least one key"]),
    ("[run]\nslots = 5\n", ["no [grid]", "accepted is a [grid] table"]),
    ("grid = []\n", ["grid must be a [grid] table or a non-empty array"]),
    ("[grid]\nseed = []\n", ["seed = []", "empty list", "accepted is a non-empty list"]),
    ("[grid]\nseed = {start = 1, count = 0}\n", ["empty range", "accepted is count >= 1"]),
    ("[grid]\nseed = [1, 1]\n", ["value 1 appears twice", "accepted are distinct values"]),
    ("[grid\nseed = [1]\n", ["not valid TOML"]),
])
def test_bad_scenario(cli, tmp_path, text, needles) -> None:
    scenario = tmp_path / "bad.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    line = user_error(cli("batch", scenario, "--out", out, "--quiet"), *needles)
    assert str(scenario) in line
    assert not out.exists()


def test_bad_jobs(cli, tmp_path) -> None:
    scenario = tmp_path / "ok.toml"
    scenario.write_text("[run]\nslots = 5\n[grid]\nseed = [1]\n")
    user_error(cli("batch", scenario, "--out", tmp_path / "out", "--jobs", "0"), "--jobs 0",
               "accepted is an integer >= 1")
    assert not (tmp_path / "out").exists()


# -- output folders ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("where", ["under", "is"])
def test_run_output_folder_that_cannot_be_written(cli, inputs, where) -> None:
    out = inputs["a-file"] / "run" if where == "under" else inputs["a-file"]
    line = user_error(cli("run", "--net", inputs["tiny_net"], "--route", "A2B", "--out", out),
                      "--out", str(out), "accepted is a folder path")
    assert ("is a file, not a folder" in line) if where == "under" else ("exists and is not a folder" in line)
    assert inputs["a-file"].read_text() == "a regular file, not a folder\n"


def test_run_output_folder_from_config_file(cli, inputs, tmp_path) -> None:
    config = tmp_path / "run.toml"
    config.write_text(f'net = "{inputs["tiny_net"]}"\nroute = "A2B"\nout = "{inputs["a-file"] / "run"}"\n')
    user_error(cli("run", "--config", config), str(config), "out", "is a file, not a folder")


def test_default_output_folder_that_cannot_be_written(cli, inputs, tmp_path) -> None:
    (Path.cwd() / "results").write_text("a file where the results folder should be\n")
    try:
        user_error(cli("run", "--net", inputs["tiny_net"], "--route", "A2B"), "output folder", "results",
                   "is a file, not a folder")
    finally:
        (Path.cwd() / "results").unlink()


@pytest.mark.parametrize("command", ["batch", "plot", "export", "report"])
def test_other_output_folders_that_cannot_be_written(cli, inputs, tmp_path, command) -> None:
    scenario = tmp_path / "ok.toml"
    scenario.write_text("[run]\nslots = 5\n[grid]\nseed = [1]\n")
    out = inputs["a-file"] / "sub"
    argv = {"batch": ["batch", scenario, "--out", out, "--quiet"], "plot": ["plot", tmp_path, "--out", out],
            "export": ["export", tmp_path, "--out", out], "report": ["report", "--out", out / "REPORT.md"]}[command]
    user_error(cli(*argv), "--out", str(inputs["a-file"]), "is a file, not a folder")


# -- the real console script, and a bug -------------------------------------------------------------------------
def test_console_script_bad_input_is_one_line_exit_2(inputs, tmp_path) -> None:
    assert CONSOLE_SCRIPT.is_file(), f"{CONSOLE_SCRIPT} not installed (pip install -e .)"
    out = tmp_path / "out"
    proc = subprocess.run([str(CONSOLE_SCRIPT), "run", "--osm", str(inputs["half.osm.gz"]), "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("covert-sumo: error: ") and "Traceback" not in proc.stderr
    assert str(inputs["half.osm.gz"]) in lines[0] and "corrupt gzip file" in lines[0]
    assert proc.stdout == "" and not out.exists() and not (tmp_path / "results").exists()


def test_a_bug_exits_1_with_its_traceback(cli, monkeypatch) -> None:
    import covert_sumo.bench

    def broken(**_: object) -> int:
        raise RuntimeError("simulated bug in the bench")

    monkeypatch.setattr(covert_sumo.bench, "run_bench", broken)
    code, _, err = cli("bench")
    text = "\n".join(err)
    assert code == 1
    assert "Traceback (most recent call last)" in text and "RuntimeError: simulated bug in the bench" in text
    assert "internal error" in err[-1]


def test_a_bug_during_a_run_exits_1_and_writes_nothing(cli, inputs, tmp_path, monkeypatch) -> None:
    from covert_sumo import run_cli

    def broken(config, connection=None, on_slot=None):
        raise RuntimeError("simulated bug in the co-simulation")

    monkeypatch.setattr(run_cli, "run_mission", broken)
    code, _, err = cli("run", "--net", inputs["tiny_net"], "--route", "A2B", "--out", tmp_path / "out")
    assert code == 1 and "Traceback" in "\n".join(err) and "simulated bug" in "\n".join(err)
    assert not (tmp_path / "out").exists()


def test_help_still_exits_0(cli) -> None:
    code, out, err = cli("run", "--help")
    assert code == 0 and "--slots-to-finish" in out and err == []
