"""What the command-line tests share: run ``covert-sumo`` in-process, check a one-line refusal, a small planner."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from covert_sumo.cli import main

SMALL_PLANNER = """
[planner_config]
grid_radial = 4
grid_angular = 5
heading_bins = 4
primitive_parents = 4
primitive_speeds = 3
primitive_arcs = 3
beam = 60
lookahead_slots = 2
lookahead_grid_radial = 3
lookahead_grid_angular = 3
"""  # a TOML table: a DP small enough for fast test missions


def cli(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, list[str], list[str]]:
    """Run ``covert-sumo argv`` in-process: (exit code, stdout lines, stderr lines)."""
    capsys.readouterr()
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out.splitlines(), captured.err.splitlines()


def one_error(result: tuple[int, list[str], list[str]], *needles: str) -> str:
    """The single stderr line of a refused command (exit 2), checked to name every needle."""
    code, _, err = result
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("covert-sumo: error: "), err
    for needle in needles:
        assert needle in err[0], (needle, err[0])
    return err[0]


def sumo_tool(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Run one of SUMO's Python tools (``args[0]``, a path under ``SUMO_HOME/tools``) and check it exits 0."""
    from covert_sumo.sim.network import SUMO_HOME

    env = dict(os.environ, SUMO_HOME=str(SUMO_HOME), MPLBACKEND="Agg")
    result = subprocess.run([sys.executable, *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=120,
                            check=False)
    assert result.returncode == 0, result.stderr[-2000:]
    return result


def refused_run_in_process(capfd: pytest.CaptureFixture[str], tmp_path: Path, *flags: str) -> str:
    """The single stderr line of ``covert-sumo run FLAGS`` (``main`` in-process), checked to exit 2 and write nothing.

    Exit 2, exactly one non-empty stderr line, nothing written. ``capfd`` takes
    stderr at the file-descriptor level too (what SUMO's C++ code would print), and a warning that
    a fresh interpreter would print on stderr (its default filters) is counted as a stderr line.
    The console script's own exit path is checked in a subprocess by test_errors.py.
    """
    out = tmp_path / "run"
    capfd.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning):
            warnings.simplefilter("ignore", category)  # hidden by a fresh interpreter's default filters
        warnings.filterwarnings("always", category=DeprecationWarning, module=r"covert_sumo\.cli$")  # its __main__
        code = main(["run", *flags, "--out", str(out)])
    stderr = capfd.readouterr().err + "".join(
        warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line) for w in caught)
    assert code == 2, stderr
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert not out.exists()
    return lines[0]


def refused_mission(values: dict[str, object]) -> str:
    """The one-line ConfigError text of a synthetic mission with the dotted paths of ``values`` set."""
    from covert_sumo.errors import ConfigError
    from covert_sumo.model import synthetic

    with pytest.raises(ConfigError) as info:
        synthetic("road1", 90, values)
    text = str(info.value)
    assert "\n" not in text
    return text


def t_junction_batch(tmp_path: Path, name: str, group_by: list[str], grid: str, max_slots: int) -> Path:
    """Run a small SUMO batch ``name`` (``grid``: the [grid] table's lines, or [[grid]] tables) on a T junction.

    Returns the results folder (``covert_sumo.studies.report.analysis.load_batch(folder, name)`` reads it).
    """
    from covert_sumo.batch import load_scenario, run_batch
    from covert_sumo.sim import synthetic

    net, route = synthetic.t_intersection(tmp_path / "net")
    scenario = tmp_path / f"{name}.toml"
    scenario.write_text(f"""
[scenario]
name = "{name}"
kind = "sumo"
group_by = {group_by!r}
[run]
net = "{net}"
route = "{",".join(route)}"
max_slots = {max_slots}
{"" if grid.startswith("[[grid]]") else "[grid]"}
{grid}
""".replace("'", '"') + SMALL_PLANNER, encoding="utf-8")
    result = run_batch(load_scenario(scenario), tmp_path / "results" / "batch", jobs=2, progress=False)
    assert result.failed == 0
    return tmp_path / "results"
