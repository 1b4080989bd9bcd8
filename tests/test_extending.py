"""The plug-in seams, used as README "Extending" shows: a toy planner and a toy predictor with parameters.

Both live in ``tests/toy_plugins.py``, registered by the fixture (and, in the batch's spawned
workers, by importing the module the scenario names), and run through every way a mission is
configured: the Python API, ``covert-sumo run`` with generated flags and with a TOML file, and a
scenario grid over the toy planner's parameter. The fixture unregisters them afterwards.
"""

from __future__ import annotations

import importlib
import json
import math
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import pytest

from covert_sumo.batch import load_scenario, run_batch
from covert_sumo.cli import main
from covert_sumo.experiments import synthetic_mission
from covert_sumo.model import synthetic
from covert_sumo.planners import PLANNERS
from covert_sumo.prediction import PREDICTORS


@pytest.fixture(autouse=True)
def toy() -> Iterator[ModuleType]:
    """The toy plug-ins, registered for one test."""
    module = importlib.import_module("toy_plugins")
    module.register()
    yield module
    module.unregister()
    assert "toy-centre" not in PLANNERS and "toy-stand" not in PREDICTORS


@pytest.fixture
def net(tmp_path: Path) -> tuple[Path, list[str]]:
    from covert_sumo.sim import synthetic as roads

    return roads.straight_road(tmp_path / "net", 300.0)


def test_python_api_flies_the_toy_planner_and_predictor(toy: ModuleType) -> None:
    toy.CALLS.clear()
    mission = synthetic("road1", 20, {"planner": "toy-centre", "planner.slots": 2, "predictor": "toy-stand",
                                      "prediction.radius_m": 0.5})
    assert mission.planner.params == toy.CentreParams(slots=2) and mission.prediction.params == toy.StandParams(0.5)
    result = synthetic_mission(mission)
    assert len(result.decisions) == 20
    assert toy.CALLS and set(toy.CALLS) == {2}  # the tracker asks for the planner's zones_per_replan


def test_covert_sumo_run_generates_the_plug_ins_flags(net, tmp_path, capsys) -> None:
    path, route = net
    out = tmp_path / "run"
    code = main(["run", "--net", str(path), "--route", ",".join(route), "--slots-to-finish", "20", "--max-slots", "8",
                 "--planner", "toy-centre", "--planner-slots", "2", "--predictor", "toy-stand",
                 "--prediction-radius-m", "2.5", "--no-export", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["config"]["planner"] == {"name": "toy-centre", "slots": 2}
    assert summary["config"]["prediction"] == {"name": "toy-stand", "radius_m": 2.5}
    assert summary["metrics"]["planner"] == "toy-centre" and summary["metrics"]["slots"] == 8
    code = main(["run", "--net", str(path), "--planner", "toy-centre", "--planner-slots", "0", "--out",
                 str(tmp_path / "bad")])
    err = capsys.readouterr().err.splitlines()
    assert code == 2 and len(err) == 1 and "slots = 0: accepted is an integer >= 1" in err[0], err
    assert not (tmp_path / "bad").exists()


def test_toml_file_names_the_plug_in_and_its_keys(net, tmp_path, capsys) -> None:
    path, route = net
    config = tmp_path / "toy.toml"
    config.write_text(f'[sim]\nnet = "{path}"\nroute = {json.dumps(route)}\nslots_to_finish = 20\nmax_slots = 6\n'
                      '[planner]\nname = "toy-centre"\nslots = 4\n[prediction]\nname = "toy-stand"\nradius_m = 1.5\n')
    out = tmp_path / "run"
    assert main(["run", "--config", str(config), "--no-export", "--out", str(out)]) == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["config"]["planner"]["slots"] == 4 and summary["config"]["prediction"]["radius_m"] == 1.5
    config.write_text('[planner]\nname = "toy-centre"\ngrid_radial = 4\n')  # a key of another planner
    assert main(["run", "--config", str(config), "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'grid_radial'; accepted keys: slots" in err and not (tmp_path / "bad").exists()


def test_a_scenario_grid_over_the_plug_ins_parameter(tmp_path) -> None:
    scenario = tmp_path / "toy.toml"
    scenario.write_text('[scenario]\nname = "toy"\nkind = "synthetic"\nplugins = ["toy_plugins"]\n'
                        '[run]\nplanner = "toy-centre"\npredictor = "toy-stand"\nslots = 15\n'
                        "[grid]\nplanner.slots = [1, 3]\nprediction.radius_m = [0.0, 2.0]\n")
    sc = load_scenario(scenario)
    assert len(sc) == 4 and {r.labels["planner.slots"] for r in sc.runs} == {1, 3}
    result = run_batch(sc, tmp_path / "batch", jobs=2, progress=False)  # spawned workers import the plug-in
    assert result.failed == 0 and result.total == 4
    for run in sc.runs:
        summary = json.loads((tmp_path / "batch" / "toy" / "runs" / run.key / "summary.json").read_text())
        assert summary["status"] == "ok" and summary["config"]["planner"]["slots"] == run.labels["planner.slots"]
        assert math.isfinite(summary["metrics"]["mean_speed"])


def test_unknown_plug_in_module_is_one_line(capsys) -> None:
    assert main(["--plugin", "no_such_module_here", "sweep", "--slots", "5"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "plugin 'no_such_module_here': cannot import it" in err[0]
