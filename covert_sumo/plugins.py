"""Plug-in modules: code outside the package that registers planners and predictors.

A plug-in is a module that, when imported, calls ``PLANNERS.register(...)`` or
``PREDICTORS.register(...)`` (:mod:`covert_sumo.registry`). It is loaded

- by ``covert-sumo --plugin MODULE ...`` (repeatable) before the command line is parsed, so its
  parameters become flags;
- from a scenario's ``[scenario] plugins = ["MODULE", ...]``, in the batch's own process and in
  every worker (local processes are spawned, Dask workers are elsewhere: each imports them);
- from the installed distributions' entry points of group :data:`ENTRY_POINT_GROUP`
  (``[project.entry-points."covert_sumo.plugins"] mine = "my_package.planners"``), always.
"""

from __future__ import annotations

import importlib
from collections.abc import Iterable
from importlib.metadata import entry_points

from .errors import ConfigError

ENTRY_POINT_GROUP = "covert_sumo.plugins"
_loaded: set[str] = set()


def load_plugins(modules: Iterable[str] = ()) -> None:
    """Import the installed plug-ins (entry points) and ``modules``; ConfigError naming one that fails."""
    names = [ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)] + list(modules)
    for name in names:
        if name in _loaded:
            continue
        if not (isinstance(name, str) and name.strip()):
            raise ConfigError(f"plugin {name!r}: accepted is an importable module name, e.g. my_package.planners")
        try:
            importlib.import_module(name.split(":", 1)[0])
        except Exception as exc:  # noqa: BLE001 - any failure of a user's module is a user error here
            raise ConfigError(f"plugin {name!r}: cannot import it ({type(exc).__name__}: {exc}); accepted is an "
                              "importable module that registers planners or predictors") from None
        _loaded.add(name)
