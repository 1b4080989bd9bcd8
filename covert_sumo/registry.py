"""Registries of the plug-in seams: planners, predictors (and, later, vehicle models) by name.

An entry is a name, the dataclass of that plug-in's own parameters (a
:class:`~covert_sumo.params.Section`, so the TOML keys, flags, scenario paths and checks come
with it) and a factory. Adding a planner is one module and one line::

    PLANNERS.register("mpc", MpcParams, make_mpc)

The built-in entries are registered where the plug-ins live (``covert_sumo.planners``,
``covert_sumo.prediction``, ``covert_sumo.sim.predictor``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from .errors import ConfigError
from .params import Section

F = TypeVar("F", bound=Callable[..., object])


@dataclass(frozen=True)
class Entry(Generic[F]):
    """One registered plug-in: its name, parameter class, factory and what it needs from the world."""

    name: str
    params: type[Section]
    factory: F
    needs: frozenset[str] = frozenset()  # e.g. {"road_map"}: what the mission must provide
    summary: str = ""  # one line for --help


class Registry(Generic[F]):
    """Plug-ins of one kind (``what``: "planner", "predictor"), in registration order."""

    def __init__(self, what: str) -> None:
        self.what = what
        self._entries: dict[str, Entry[F]] = {}

    def register(self, name: str, params: type[Section], factory: F, *, needs: frozenset[str] = frozenset(),
                 summary: str = "") -> None:
        """Add (or replace) the plug-in ``name``."""
        if not (isinstance(params, type) and issubclass(params, Section)):
            raise TypeError(f"{self.what} {name!r}: params must be a Section dataclass, got {params!r}")
        self._entries[name] = Entry(name, params, factory, needs, summary)

    def unregister(self, name: str) -> None:
        """Remove the plug-in ``name`` (tests register toys and take them out again)."""
        self._entries.pop(name, None)

    def names(self) -> tuple[str, ...]:
        """The registered names."""
        return tuple(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def get(self, name: str) -> Entry[F]:
        """The entry ``name``; ConfigError listing the accepted names if there is none."""
        try:
            return self._entries[name]
        except KeyError:
            raise ConfigError(f"{self.what} {name!r}: accepted are {', '.join(self._entries)}") from None
