"""numpy's instruction-set paths: pinned so that a run flies the same on x86-64 processors with AVX2, and recorded.

At import numpy picks, per math function, the fastest implementation the processor has (its CPU
dispatch). With AVX-512 (numpy's ``X86_V4`` target and above) ``sin``, ``cos``, ``arcsin``,
``arctan2``, ``exp``, ... run other code than without, whose results differ in the last bit, and
the flown plans are a chaotic function of such bits (:mod:`covert_sumo.versions`). Measured on a
processor with AVX-512 (LLVM's ``znver5``) against runs made on one without, the same code,
packages and seeds (README, the set-up): of ``team-split``'s 54 runs 45 flew otherwise with
numpy's own paths; with its AVX-512 paths off, 264 of 264 runs of four batches flew the same.
In 4 runs checked the numba kernels flew the same with LLVM compiling for that processor or for
one without AVX-512 (``NUMBA_CPU_NAME=znver3``): they use no fast-math, so LLVM does not reorder
their arithmetic.

So importing :mod:`covert_sumo` turns numpy's AVX-512 paths off (``NPY_DISABLE_CPU_FEATURES``,
:func:`pin`) unless the environment sets that variable already (set it empty to keep numpy's own
choice). numpy reads it once, at its import: where numpy was imported before covert_sumo (a
notebook, pytest), that process keeps its paths and the processes it starts are pinned; a Dask cluster
started elsewhere needs the variable in its workers' environment. Each run records
the paths numpy used (``versions.numpy_paths`` in ``summary.json``, a batch's sessions and the
bench; :func:`numpy_paths`). Processors without AVX2 (numpy's ``X86_V3``), other architectures and
other system maths libraries run other code still, and may fly other runs.
"""

from __future__ import annotations

import importlib
import os
import platform
import sys
from importlib.metadata import PackageNotFoundError, version

VARIABLE = "NPY_DISABLE_CPU_FEATURES"
# numpy's dispatch targets with AVX-512: numpy 2 names them by x86-64 level, numpy 1 by feature
AVX512_TARGETS = {2: "X86_V4 AVX512_ICL AVX512_SPR",
                  1: "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"}


def _numpy_major() -> int:
    """The installed numpy's major version, read without importing it (2 if the metadata does not tell)."""
    try:
        return int(version("numpy").split(".")[0])
    except (PackageNotFoundError, ValueError):
        return 2


def pin() -> bool:
    """Turn numpy's AVX-512 paths off for this process and the processes it starts; True if this process's are.

    Nothing where the environment sets ``NPY_DISABLE_CPU_FEATURES`` (even empty) or off x86-64 (numpy has no
    AVX-512 paths there). Where numpy is imported already this process keeps its paths, and the processes it
    starts (a batch's workers, a Dask cluster's) are pinned all the same.
    """
    if VARIABLE in os.environ or platform.machine() not in ("x86_64", "AMD64"):
        return False
    os.environ[VARIABLE] = AVX512_TARGETS[2 if _numpy_major() >= 2 else 1]
    return "numpy" not in sys.modules


def numpy_paths() -> str:
    """Numpy's dispatch targets in use beyond its baseline, space-separated ('X86_V3'; '': none, or unknown).

    numpy's own report (``numpy.show_runtime``'s "found" targets, less those disabled).
    """
    umath = None
    for name in ("numpy._core._multiarray_umath", "numpy.core._multiarray_umath"):  # numpy 2, numpy 1
        try:
            umath = importlib.import_module(name)
            break
        except ImportError:
            continue
    dispatch = getattr(umath, "__cpu_dispatch__", None)
    features = getattr(umath, "__cpu_features__", None)
    if not (isinstance(dispatch, list) and isinstance(features, dict)):
        return ""
    return " ".join(name for name in dispatch if features.get(name))
