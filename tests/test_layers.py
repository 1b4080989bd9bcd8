"""Importing the numerical core at run time loads nothing from SUMO, osmnx or matplotlib.

``lint-imports`` (``make lint``) checks the import statements; this checks what an import really
loads, in a fresh interpreter: a package ``__init__`` that pulls in a plug-in, or a library that
imports another behind our back, shows up here and not there. The module list and the forbidden
packages are the core contract's own, read from ``pyproject.toml``.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CORE_CONTRACT = "the numerical core imports nothing from SUMO, osmnx or matplotlib"
UPPER_LAYERS = ("covert_sumo.sim", "covert_sumo.batch", "covert_sumo.studies", "covert_sumo.export",
                "covert_sumo.cli", "covert_sumo.plots", "covert_sumo.report")


def _core_contract() -> dict[str, list[str]]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    (contract,) = [c for c in config["tool"]["importlinter"]["contracts"] if c["name"] == CORE_CONTRACT]
    return contract


def test_core_loads_no_simulator_map_or_plotting_package() -> None:
    contract = _core_contract()
    code = ("import importlib, json, sys\n"
            f"for name in {contract['source_modules']!r}:\n"
            "    importlib.import_module(name)\n"
            "print(json.dumps(sorted(sys.modules)))\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False, timeout=120)
    assert result.returncode == 0, result.stderr
    loaded = json.loads(result.stdout)
    forbidden = tuple(contract["forbidden_modules"]) + UPPER_LAYERS
    leaked = [name for name in loaded if name in forbidden or name.startswith(tuple(f"{f}." for f in forbidden))]
    assert leaked == [], f"importing the core loaded {leaked}"
