"""numpy's instruction-set paths: its AVX-512 ones turned off (a run flies as on a processor without), and recorded.

At import numpy picks, per math function, the fastest implementation the processor has (its CPU
dispatch). With AVX-512 ``sin``, ``cos``, ``arcsin``, ``arctan2``, ``exp``, ... run other code than
without, whose results differ in the last bit, and the flown plans are a chaotic function of such
bits (:mod:`covert_sumo.versions`): on a processor with AVX-512 most runs flew otherwise than on one
without, and with numpy's AVX-512 paths off every run measured flew the same (README, the set-up,
has the figures and what was not measured).

So importing :mod:`covert_sumo` turns numpy's AVX-512 paths off (``NPY_DISABLE_CPU_FEATURES``,
:func:`pin`) unless the environment chooses numpy's paths itself (that variable, even empty for
numpy's own choice, or ``NPY_ENABLE_CPU_FEATURES``; numpy refuses both at once). numpy reads it once,
at its import: where numpy was imported before covert_sumo (a notebook), that process keeps its paths
and the processes it starts (a batch's workers, a local Dask cluster's) are pinned; a Dask cluster
started elsewhere needs the variable in its workers' environment. Each run records the paths numpy
used (``versions.numpy_paths`` in ``summary.json``, a batch's sessions and the bench;
:func:`numpy_paths`). Not pinned: the BLAS/LAPACK kernels (OpenBLAS picks its own per processor;
the wind model's ``scipy.linalg`` calls use them), and other architectures run other code.
"""

from __future__ import annotations

import importlib
import os
import platform
import sys
from collections.abc import Mapping, MutableMapping
from importlib.metadata import PackageNotFoundError, version

VARIABLE = "NPY_DISABLE_CPU_FEATURES"
CHOOSERS = (VARIABLE, "NPY_ENABLE_CPU_FEATURES")  # either set: the environment chooses numpy's paths
# numpy's dispatch targets with AVX-512: from numpy 2.4 named by x86-64 level, before by feature (names numpy does
# not dispatch only draw an ImportWarning, an error under -W error, so each list holds only its numpy's)
AVX512_TARGETS = {(2, 4): "X86_V4 AVX512_ICL AVX512_SPR",
                  (1, 26): "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL"}
UNKNOWN = "unknown"  # numpy_paths() where numpy does not tell


def _numpy_version() -> tuple[int, int]:
    """The installed numpy's (major, minor), read without importing it ((2, 4) if the metadata does not tell)."""
    try:
        major, minor = version("numpy").split(".")[:2]
        return int(major), int(minor)
    except (PackageNotFoundError, ValueError):
        return 2, 4


def avx512_targets(numpy_version: tuple[int, int]) -> str:
    """The names of numpy's AVX-512 dispatch targets in ``numpy_version`` (major, minor), space-separated."""
    return AVX512_TARGETS[(2, 4) if numpy_version >= (2, 4) else (1, 26)]


def pin(environ: MutableMapping[str, str] = os.environ, machine: str | None = None,
        modules: Mapping[str, object] | None = None) -> bool:
    """Turn numpy's AVX-512 paths off for this process and the processes it starts; True if this process's are.

    Sets ``NPY_DISABLE_CPU_FEATURES`` in ``environ``, except where it or ``NPY_ENABLE_CPU_FEATURES`` is set
    already or off x86-64 (``machine``, default :func:`platform.machine`: numpy has no AVX-512 paths there).
    False also where numpy is imported already (``modules``, default :data:`sys.modules`): this process then
    keeps its paths, and the processes it starts are pinned all the same.
    """
    if any(name in environ for name in CHOOSERS) or (machine or platform.machine()) not in ("x86_64", "AMD64"):
        return False
    environ[VARIABLE] = avx512_targets(_numpy_version())
    return "numpy" not in (sys.modules if modules is None else modules)


def numpy_paths() -> str:
    """The dispatch targets numpy runs beyond its baseline, space-separated ('X86_V3'; '': none; ``UNKNOWN``).

    numpy's own report (``numpy.show_runtime``'s "found" targets, less those disabled).
    """
    try:
        umath = importlib.import_module("numpy._core._multiarray_umath")  # numpy 1.26 has this path too
    except ImportError:
        return UNKNOWN
    dispatch = getattr(umath, "__cpu_dispatch__", None)
    features = getattr(umath, "__cpu_features__", None)
    if not (isinstance(dispatch, list) and isinstance(features, dict)):
        return UNKNOWN
    return " ".join(name for name in dispatch if features.get(name))
