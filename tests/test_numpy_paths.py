"""Importing covert_sumo turns numpy's AVX-512 paths off (unless told otherwise), and results record numpy's paths."""

import json
import os
import platform
import subprocess
import sys

import pytest

from covert_sumo.numpy_paths import AVX512_TARGETS, VARIABLE
from covert_sumo.versions import describe

x86_only = pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="numpy's AVX-512 paths are x86's")
AVX512 = set(AVX512_TARGETS[1].split()) | set(AVX512_TARGETS[2].split())
REPORT = ("import json, os, sys; {first}from covert_sumo.numpy_paths import numpy_paths; "
          f"print(json.dumps([os.environ.get({VARIABLE!r}), numpy_paths(), 'numpy' in sys.modules]))")


def _child(first: str = "", **env: str) -> tuple[str | None, list[str]]:
    """(the variable, numpy's paths) in a fresh Python that runs ``first`` and then imports covert_sumo."""
    environ = {k: v for k, v in os.environ.items() if k != VARIABLE} | env
    out = subprocess.run([sys.executable, "-c", REPORT.format(first=first)], env=environ, capture_output=True,
                         text=True, check=True, timeout=120)
    variable, paths, _ = json.loads(out.stdout)
    return variable, paths.split()


def _numpy_alone(**env: str) -> list[str]:
    """numpy's paths in a fresh Python that imports numpy before covert_sumo can pin them."""
    return _child("import numpy; ", **env)[1]


@x86_only
def test_importing_covert_sumo_first_turns_numpys_avx512_paths_off() -> None:
    variable, paths = _child()
    assert variable is not None and set(variable.split()) <= AVX512
    assert not AVX512 & set(paths), paths
    assert set(paths) <= set(_numpy_alone())  # what it turns off is all it changes


@x86_only
def test_the_environment_or_numpy_imported_first_keeps_numpys_own_choice() -> None:
    native = _numpy_alone()
    assert _child(**{VARIABLE: ""}) == ("", native)  # set empty: numpy's own choice
    variable, paths = _child("import numpy; ")
    assert paths == native  # too late to pin this process: recorded as it is
    assert variable is not None and set(variable.split()) <= AVX512  # the processes it starts are pinned


def test_a_results_packages_line_names_numpys_paths() -> None:
    versions = {"covert_sumo": "0.1.0", "numpy": "2.4.6", "machine": "x86_64", "cpu": "AMD EPYC"}
    assert describe({**versions, "numpy_paths": "X86_V3"}) == "numpy 2.4.6; x86_64 AMD EPYC (numpy paths X86_V3)"
    assert describe({**versions, "numpy_paths": ""}) == "numpy 2.4.6; x86_64 AMD EPYC (numpy paths baseline)"
    assert describe(versions) == "numpy 2.4.6; x86_64 AMD EPYC"  # recorded before numpy_paths was
