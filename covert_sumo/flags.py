"""Command-line flags generated from the mission model's declarations (:mod:`covert_sumo.params`).

Every declared value gets a flag: its ``flag=`` if it has one (``--lambda``, ``--planner``,
``--route``, ...), else ``--`` and its dotted path with dashes (``planner.grid_radial`` ->
``--planner-grid-radial``, ``uav.v_max`` -> ``--uav-v-max``); booleans get ``--x`` and
``--no-x``. The parameters of every registered planner and predictor are included, so a
plug-in's parameters are flags as soon as it is registered. Parsed flags come back as
``{path: value}`` for the ones given (:func:`given`): the precedence is sumolib's, the config
file first and the flags over it (:func:`covert_sumo.model.with_values`).
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from .model import Choice, Mission
from .params import FieldInfo, Section, fields_of

_PREFIX = "path:"  # argparse dest of a generated flag: _PREFIX + dotted path


@dataclass(frozen=True)
class Flag:
    """One generated flag: its dotted path, option string and declaration."""

    path: str
    option: str
    info: FieldInfo
    default: Any
    owners: tuple[str, ...] = ()  # the plug-ins that have this parameter (empty for the model's own values)
    choices: tuple[str, ...] | None = None  # accepted values, where not declared with the field


def _walk(cls: type[Section], prefix: str, skip: tuple[str, ...]) -> Iterator[Flag]:
    defaults = cls()
    for info in fields_of(cls):
        path = f"{prefix}{info.key}"
        if path in skip:
            continue
        section_type = info.section_type
        if section_type is not None and issubclass(section_type, Choice):
            names = section_type.registry.names()
            yield _flag(path + ".name", fields_of(section_type)[0], section_type.name, choices=names)
            params: dict[str, tuple[FieldInfo, Any, list[str]]] = {}  # key -> (first declaration, default, owners)
            for name in names:
                entry_params = section_type.registry.get(name).params
                for sub in fields_of(entry_params):
                    params.setdefault(sub.key, (sub, getattr(entry_params(), sub.name), []))[2].append(name)
            for key, (sub, default, owners) in params.items():
                yield _flag(f"{path}.{key}", sub, default, owners=tuple(owners))
        elif section_type is not None:
            yield from _walk(section_type, path + ".", skip)
        else:
            yield _flag(path, info, getattr(defaults, info.name))


def _flag(path: str, info: FieldInfo, default: Any, owners: tuple[str, ...] = (),
          choices: tuple[str, ...] | None = None) -> Flag:
    option = info.meta.flag or "--" + path.replace(".", "-").replace("_", "-")
    return Flag(path, option, info, default, owners, choices)


def model_flags(skip: tuple[str, ...] = ("road",)) -> list[Flag]:
    """The flags of the mission model (without the sections in ``skip``)."""
    return list(_walk(Mission, "", skip))


def _parse_strings(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def add_model_flags(parser: argparse.ArgumentParser, skip: tuple[str, ...] = ("road",),
                    title: str = "mission model (TOML keys and scenario paths in brackets)") -> None:
    """Add a flag per declared value to ``parser`` (unset flags are absent from the namespace)."""
    group = parser.add_argument_group(title)
    for flag in model_flags(skip):
        meta, kind = flag.info.meta, flag.info.kind
        default = "" if flag.default in (None, "") else f"; default {flag.default!r}"
        unit = f" [{meta.unit}]" if meta.unit else ""
        owners = f"; {', '.join(flag.owners)}" if flag.owners else ""
        text = f"{meta.help}{unit} ({flag.path}{owners}{default})".replace("%", "%%")
        kwargs: dict[str, Any] = {"dest": _PREFIX + flag.path, "default": argparse.SUPPRESS, "help": text}
        if kind == "bool":
            kwargs["action"] = argparse.BooleanOptionalAction
        else:
            kwargs["type"] = {"float": float, "int": int, "strings": _parse_strings}.get(kind, str)
            kwargs["metavar"] = flag.path.rsplit(".", 1)[-1].upper()
            allowed = flag.choices if flag.choices is not None else meta.allowed()
            if allowed is not None:
                kwargs["choices"] = allowed
                kwargs.pop("metavar")
        group.add_argument(flag.option, **kwargs)


def given(args: argparse.Namespace) -> dict[str, Any]:
    """``{dotted path: value}`` of the generated flags given on the command line."""
    return {dest[len(_PREFIX):]: value for dest, value in vars(args).items() if dest.startswith(_PREFIX)}
