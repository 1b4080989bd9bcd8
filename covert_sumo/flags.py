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
    kind: str = ""  # how the command line's text is parsed (params.FieldInfo.kind, or "literal")


def _walk(cls: type[Section], prefix: str, skip: tuple[str, ...]) -> Iterator[Flag]:
    defaults = cls()
    for info in fields_of(cls):
        path = f"{prefix}{info.key}"
        if path in skip or info.kind == "sections":  # a list of tables has no flag: a file or scenario gives it
            continue
        section_type = info.section_type
        if section_type is not None and issubclass(section_type, Choice):
            names = section_type.registry.names()
            yield _flag(path + ".name", fields_of(section_type)[0], section_type.name, choices=names)
            params: dict[str, list[tuple[str, FieldInfo, Any]]] = {}  # key -> (owner, declaration, default) each
            for name in names:
                entry_params = section_type.registry.get(name).params
                for sub in fields_of(entry_params):
                    params.setdefault(sub.key, []).append((name, sub, getattr(entry_params(), sub.name)))
            for key, declared in params.items():
                yield _shared_flag(f"{path}.{key}", declared)
        elif section_type is not None:
            yield from _walk(section_type, path + ".", skip)
        else:
            yield _flag(path, info, getattr(defaults, info.name))


def _flag(path: str, info: FieldInfo, default: Any, owners: tuple[str, ...] = (),
          choices: tuple[str, ...] | None = None, kind: str | None = None) -> Flag:
    option = info.meta.flag or "--" + path.replace(".", "-").replace("_", "-")
    return Flag(path, option, info, default, owners, choices, kind or info.kind)


def _shared_flag(path: str, declared: list[tuple[str, FieldInfo, Any]]) -> Flag:
    """One flag for a parameter key several plug-ins declare, maybe differently.

    The flag accepts what any of them accepts (the union of their choices, and a value parsed as
    the most general of their types); the chosen plug-in's own declaration checks it when the
    mission is built.
    """
    owners = tuple(name for name, _, _ in declared)
    first, default = declared[0][1], declared[0][2]
    kinds = {info.kind for _, info, _ in declared}
    allowed = [info.meta.allowed() for _, info, _ in declared]
    choices = None
    if len(declared) > 1 and all(a is not None for a in allowed):
        choices = tuple(dict.fromkeys(c for a in allowed if a is not None for c in a))
    default = default if all(d == default for _, _, d in declared) else None
    kind = kinds.pop() if len(kinds) == 1 else "literal"
    return _flag(path, first, default, owners, choices, kind)


def model_flags(skip: tuple[str, ...] = ("road",)) -> list[Flag]:
    """The flags of the mission model (without the sections in ``skip``)."""
    return list(_walk(Mission, "", skip))


def table_lists(cls: type[Section] = Mission, prefix: str = "", skip: tuple[str, ...] = ("road",)) -> list[str]:
    """The dotted paths of the model's lists of tables (``team.uav``): no flag, a file or scenario gives them."""
    out = []
    for info in fields_of(cls):
        path, section_type = f"{prefix}{info.key}", info.section_type
        if path in skip:
            continue
        if info.kind == "sections":
            out.append(path)
        elif section_type is not None and not issubclass(section_type, Choice):
            out.extend(table_lists(section_type, path + ".", skip))
    return out


def _parse_strings(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(",") if v.strip())


def _parse_literal(text: str) -> int | float | str:
    """An integer, else a number, else the text (for a parameter plug-ins declare with different types)."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


_PARSERS: dict[str, Any] = {"float": float, "int": int, "strings": _parse_strings, "literal": _parse_literal}


def add_model_flags(parser: argparse.ArgumentParser, skip: tuple[str, ...] = ("road",),
                    title: str = "mission model (TOML keys and scenario paths in brackets)") -> None:
    """Add a flag per declared value to ``parser`` (unset flags are absent from the namespace)."""
    group = parser.add_argument_group(title)
    for flag in model_flags(skip):
        meta, kind = flag.info.meta, flag.kind
        default = "" if flag.default in (None, "") else f"; default {flag.default!r}"
        unit = f" [{meta.unit}]" if meta.unit else ""
        owners = f"; {', '.join(flag.owners)}" if flag.owners else ""
        text = f"{meta.help}{unit} ({flag.path}{owners}{default})".replace("%", "%%")
        kwargs: dict[str, Any] = {"dest": _PREFIX + flag.path, "default": argparse.SUPPRESS, "help": text}
        if kind == "bool":
            kwargs["action"] = argparse.BooleanOptionalAction
        else:
            kwargs["type"] = _PARSERS.get(kind, str)
            kwargs["metavar"] = flag.path.rsplit(".", 1)[-1].upper()
            allowed = flag.choices if flag.choices is not None else meta.allowed()
            if allowed is not None:
                kwargs["choices"] = allowed
                kwargs.pop("metavar")
        group.add_argument(flag.option, **kwargs)


def given(args: argparse.Namespace) -> dict[str, Any]:
    """``{dotted path: value}`` of the generated flags given on the command line."""
    return {dest[len(_PREFIX):]: value for dest, value in vars(args).items() if dest.startswith(_PREFIX)}
