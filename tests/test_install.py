"""A non-editable install, outside the checkout, runs the default mission on the shipped maps.

The wheel is built from a copy of the checkout (``pip wheel --no-deps --no-build-isolation``:
offline, with the test environment's setuptools) and installed into a fresh virtual environment
that gets the already-installed dependencies through a ``.pth`` line, so nothing is downloaded.
``covert-sumo run`` then runs in a temporary folder with ``HOME`` and ``XDG_CACHE_HOME`` pointing
into it: the shipped Helsinki extract must come from the wheel's package data and the network
cache must go to the user cache folder, never into the checkout or ``site-packages``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# Not copied into the build folder: environments, outputs and earlier builds (top level), caches (anywhere).
TOP_LEVEL_IGNORE = {".git", ".venv", "build", "dist", "results", ".hypothesis"}
ANYWHERE_IGNORE = shutil.ignore_patterns("*.egg-info", "__pycache__", ".*_cache", ".cache")


def _copy_ignore(folder: str, names: list[str]) -> set[str]:
    ignored = set(ANYWHERE_IGNORE(folder, names))
    return ignored | (TOP_LEVEL_IGNORE & set(names)) if Path(folder) == ROOT else ignored
SHIPPED_NETWORKS = ("Helsinki.osm.gz", "West-Oakland.osm.gz", "README.md")
OFFLINE = {"HTTP_PROXY": "http://127.0.0.1:9", "HTTPS_PROXY": "http://127.0.0.1:9", "NO_PROXY": ""}


def _run(args: list[str | Path], cwd: Path | None = None,
         env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    result = subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300, cwd=cwd, env=env,
                            check=False)
    assert result.returncode == 0, f"{args}: exit {result.returncode}\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel of the checkout, built from a copy (the checkout gets no build/ or egg-info)."""
    base = tmp_path_factory.mktemp("wheel")
    source = base / "source"
    shutil.copytree(ROOT, source, ignore=_copy_ignore)
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet",
          "--wheel-dir", base / "dist", source])
    (built,) = (base / "dist").glob("covert_sumo-*.whl")
    return built


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh virtual environment with the wheel installed and the test environment's dependencies."""
    env_dir = tmp_path_factory.mktemp("venv") / "env"
    _run([sys.executable, "-m", "venv", "--without-pip", env_dir])
    python = env_dir / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--quiet", wheel])
    # Only now (so that pip sees no other covert_sumo): the dependencies, as one more sys.path entry.
    purelib = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (purelib / "_covert_sumo_test_deps.pth").write_text("\n".join(sorted(deps)) + "\n", encoding="utf-8")
    return env_dir


def _clean_env(home: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV"}
           and not k.startswith("COVERT_SUMO")}
    env.update(OFFLINE, HOME=str(home), XDG_CACHE_HOME="", MPLBACKEND="Agg")
    return env


def test_wheel_carries_the_shipped_networks_and_py_typed(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in SHIPPED_NETWORKS:
        assert f"covert_sumo/networks/{name}" in names
    assert "covert_sumo/py.typed" in names
    assert not any("/.cache/" in name for name in names)
    # every module of the checkout is in the wheel (the package list is found, not written down)
    modules = {p.relative_to(ROOT).as_posix() for p in (ROOT / "covert_sumo").rglob("*.py")}
    assert modules <= names, sorted(modules - names)


def test_installed_package_runs_the_default_mission(venv: Path, tmp_path: Path) -> None:
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = _clean_env(tmp_path / "home")
    python = venv / "bin" / "python"
    where = _run([python, "-c", "import json, covert_sumo, covert_sumo.settings as s; "
                  "print(json.dumps([covert_sumo.__file__, str(s.NETWORKS_DIR), s.IN_CHECKOUT, str(s.cache_dir())]))"],
                 cwd=work, env=env)
    package_file, networks_dir, in_checkout, cache = json.loads(where.stdout)
    assert not Path(package_file).resolve().is_relative_to(ROOT), package_file
    assert Path(package_file).resolve().is_relative_to(venv.resolve()), package_file
    assert Path(networks_dir).resolve().is_relative_to(venv.resolve()) and not in_checkout
    assert Path(cache) == tmp_path / "home" / ".cache" / "covert_sumo"

    out = tmp_path / "run"
    result = _run([venv / "bin" / "covert-sumo", "run", "--max-slots", "5", "--out", out], cwd=work, env=env)
    assert (out / "steps.csv").is_file() and (out / "summary.json").is_file(), result.stdout
    assert "Helsinki" in result.stdout
    # the network was built into the user cache folder, nothing into the installed package
    assert list((tmp_path / "home" / ".cache" / "covert_sumo").glob("Helsinki-*.net.xml"))
    assert not (Path(networks_dir) / ".cache").exists()


# --- where the package looks, in this checkout (covert_sumo.settings) -------------------------------------------

def test_checkout_finds_its_top_level_networks() -> None:
    from covert_sumo import settings
    from covert_sumo.sim import network

    assert settings.IN_CHECKOUT and settings.NETWORKS_DIR == ROOT / "networks" == network.NETWORKS_DIR
    assert all((settings.NETWORKS_DIR / name).is_file() for name in SHIPPED_NETWORKS)


def test_cache_dir_precedence(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from covert_sumo import settings
    from covert_sumo.sim import network

    for name in (settings.CACHE_ENV_VAR, "XDG_CACHE_HOME"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert settings.cache_dir() == network.default_cache_dir() == ROOT / "networks" / ".cache"
    monkeypatch.setattr(settings.os, "access", lambda path, mode: False)  # a read-only checkout
    assert settings.cache_dir() == tmp_path / "home" / ".cache" / "covert_sumo"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert settings.cache_dir() == tmp_path / "xdg" / "covert_sumo"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")  # the XDG spec: relative paths are invalid
    assert settings.cache_dir() == tmp_path / "home" / ".cache" / "covert_sumo"
    monkeypatch.setenv(settings.CACHE_ENV_VAR, str(tmp_path / "env"))
    assert settings.cache_dir() == network.default_cache_dir() == tmp_path / "env"
    monkeypatch.setattr(settings, "cache_folder", tmp_path / "set")
    assert settings.cache_dir() == tmp_path / "set"


def test_constraints_pin_every_dependency_within_its_range():
    """constraints.txt (what make installs) pins each dependency and test extra exactly, inside pyproject's range."""
    import tomllib

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    pins = {}
    for line in (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            name, _, pinned = line.partition("==")
            assert pinned and "," not in pinned, f"constraints.txt: {line!r} is not one exact version"
            pins[canonicalize_name(name)] = pinned.strip()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    wanted = [Requirement(r) for r in (*project["dependencies"], *project["optional-dependencies"]["test"])]
    for req in wanted:
        name = canonicalize_name(req.name)
        if name == "setuptools":  # left to pip (the build back-end of every install)
            continue
        assert name in pins, f"constraints.txt pins no version of {req.name}"
        assert req.specifier.contains(pins[name], prereleases=True), \
            f"constraints.txt: {req.name}=={pins[name]} is outside pyproject.toml's {req.specifier}"
