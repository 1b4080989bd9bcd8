"""The software and processor a result was computed with (``summary.json``, a batch's sessions, the bench).

The flown plans are a chaotic function of the floating-point results: the DP's ties and its beam
cut-off turn a last-bit difference into another plan, and the run diverges from there. The same
code and seeds in another environment give other runs: the ``team-best`` batch measured with two
sets of packages (README, the set-up) differed in 85 of its 120 runs, and its 50 runs with gap
filling on the five routes lost 57 against 50 of 8,542 slots. So a result records every package
that computes it, the processor (whose instruction set selects numpy's and LLVM's code paths) and
numpy's paths in use (``numpy_paths``; importing covert_sumo turns its AVX-512 ones off,
:mod:`covert_sumo.numpy_paths`); ``constraints.txt`` pins the packages ``make`` installs.
"""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import covert_sumo
from covert_sumo.numpy_paths import numpy_paths

# key -> the distribution whose arithmetic or data reach a run's numbers ("sumo": the eclipse-sumo wheel)
NUMERIC_PACKAGES = {"numpy": "numpy", "scipy": "scipy", "numba": "numba", "llvmlite": "llvmlite", "pyproj": "pyproj",
                    "sumo": "eclipse-sumo", "libsumo": "libsumo", "sumo-data": "sumo-data"}


def cpu_model() -> str:
    """The processor's model name (Linux's /proc/cpuinfo; else :func:`platform.processor`; '' if neither tells)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor()


def software_versions() -> dict[str, str]:
    """covert_sumo's, Python's and each :data:`NUMERIC_PACKAGES` version, the machine, CPU model and numpy's paths."""
    out = {"covert_sumo": covert_sumo.__version__, "python": platform.python_version()}
    for key, distribution in NUMERIC_PACKAGES.items():
        try:
            out[key] = version(distribution)
        except PackageNotFoundError:
            continue
    out["machine"] = platform.machine()
    out["cpu"] = cpu_model()
    out["numpy_paths"] = numpy_paths()
    return out


def describe(versions: dict[str, str]) -> str:
    """One line of :func:`software_versions`' packages and processor: 'python 3.11.7, numpy 2.4.6, ...; x86_64 CPU'.

    The processor is followed by numpy's paths where they were recorded: '(numpy paths X86_V3)'.
    """
    packages = ", ".join(f"{k} {v}" for k, v in versions.items()
                         if k not in ("covert_sumo", "machine", "cpu", "numpy_paths"))
    paths = f" (numpy paths {versions['numpy_paths'] or 'baseline'})" if "numpy_paths" in versions else ""
    return f"{packages}; {versions.get('machine', '?')} {versions.get('cpu') or 'CPU not told'}{paths}"
