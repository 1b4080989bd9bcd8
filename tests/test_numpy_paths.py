"""Importing covert_sumo turns numpy's AVX-512 paths off (unless told otherwise), and results record numpy's paths."""

import json
import os
import platform
import subprocess
import sys

import pytest

from covert_sumo.numpy_paths import AVX512_TARGETS, CHOOSERS, VARIABLE, avx512_targets, pin
from covert_sumo.versions import describe

AVX512 = {name for names in AVX512_TARGETS.values() for name in names.split()}
REPORT = ("import json, os; {first}from covert_sumo.numpy_paths import numpy_paths; "
          f"print(json.dumps([os.environ.get({VARIABLE!r}), numpy_paths()]))")


def _child(first: str = "", **env: str) -> tuple[str | None, list[str]]:
    """(the variable, numpy's paths) in a fresh Python that runs ``first`` and then imports covert_sumo."""
    environ = {k: v for k, v in os.environ.items() if k not in CHOOSERS} | env
    out = subprocess.run([sys.executable, "-c", REPORT.format(first=first)], env=environ, capture_output=True,
                         text=True, check=False, timeout=120)
    assert out.returncode == 0, out.stderr
    variable, paths = json.loads(out.stdout)
    return variable, paths.split()


def _numpy_alone() -> list[str]:
    """numpy's own paths here: a fresh Python imports numpy before covert_sumo can pin them."""
    return _child("import numpy; ")[1]


@pytest.fixture(scope="module")
def native() -> list[str]:
    """numpy's own paths on this machine; the test is skipped where they hold no AVX-512 target to turn off."""
    paths = _numpy_alone()
    if platform.machine() not in ("x86_64", "AMD64") or not AVX512 & set(paths):
        pytest.skip(f"numpy runs no AVX-512 paths here ({' '.join(paths) or 'baseline'})")
    return paths


def test_importing_covert_sumo_first_turns_numpys_avx512_paths_off_and_only_those(native) -> None:
    variable, paths = _child()
    assert variable is not None and set(variable.split()) <= AVX512
    assert paths == [p for p in native if p not in AVX512]


def test_the_environment_or_numpy_imported_first_keeps_numpys_own_choice(native) -> None:
    assert _child(**{VARIABLE: ""}) == ("", native)  # set empty: numpy's own choice
    enabled = _child(NPY_ENABLE_CPU_FEATURES=native[0])  # numpy's other variable: left alone, numpy still starts
    assert enabled[0] is None and enabled[1] == native[:1]
    variable, paths = _child("import numpy; ")
    assert paths == native  # too late to pin this process: recorded as it is
    assert variable is not None and set(variable.split()) <= AVX512  # the processes it starts are pinned


def test_pin_sets_the_variable_only_where_nothing_chose_numpys_paths() -> None:
    environ: dict[str, str] = {}
    assert pin(environ, "x86_64", {}) is True and environ == {VARIABLE: avx512_targets((2, 4))}
    environ = {}
    assert pin(environ, "x86_64", {"numpy": object()}) is False  # numpy imported: its children are pinned
    assert environ == {VARIABLE: avx512_targets((2, 4))}
    for chosen in ({VARIABLE: ""}, {"NPY_ENABLE_CPU_FEATURES": "X86_V3"}):
        environ = dict(chosen)
        assert pin(environ, "x86_64", {}) is False and environ == chosen
    environ = {}
    assert pin(environ, "arm64", {}) is False and environ == {}  # no AVX-512 paths to turn off


def test_each_numpy_gets_the_names_it_dispatches() -> None:
    assert avx512_targets((2, 4)) == avx512_targets((3, 0)) == "X86_V4 AVX512_ICL AVX512_SPR"
    for older in ((1, 26), (2, 0), (2, 3)):
        names = avx512_targets(older).split()
        assert "AVX512F" in names and "AVX512_SKX" in names and "X86_V4" not in names and "AVX512_SPR" not in names


def test_a_results_packages_line_names_numpys_paths() -> None:
    versions = {"covert_sumo": "0.1.0", "numpy": "2.4.6", "machine": "x86_64", "cpu": "AMD EPYC"}
    assert describe({**versions, "numpy_paths": "X86_V3"}) == "numpy 2.4.6; x86_64 AMD EPYC (numpy paths X86_V3)"
    assert describe({**versions, "numpy_paths": ""}) == "numpy 2.4.6; x86_64 AMD EPYC (numpy paths baseline)"
    assert describe(versions) == "numpy 2.4.6; x86_64 AMD EPYC"  # recorded before numpy_paths was
