"""Declared parameters: dataclass fields that carry their unit, help, range and TOML key.

Every configurable value of a mission is a field of a frozen dataclass deriving from
:class:`Section`, declared with :func:`param`::

    @dataclass(frozen=True)
    class Disguise(Section):
        eta: float = param(50.0, unit="m/rad", ge=0.0, help="weight of |d alpha| against |d d|")

From that one declaration come: the check of every value when the object is built (type,
finiteness, range, choices: :meth:`Section.__post_init__`, with cross-field rules in
:meth:`Section.check`), the TOML key (the field name unless ``key=`` says otherwise), the
loading from a mapping with unknown keys rejected (:func:`build`), the JSON-ready form
(:func:`to_dict`) and the command-line flags (:mod:`covert_sumo.flags`). Values of
type ``float`` are stored as floats (an integer 5 in TOML becomes 5.0), lists of strings as
tuples, so equal configurations compare and hash equal.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from .errors import ConfigError

S = TypeVar("S", bound="Section")
Choices = tuple[str, ...] | Callable[[], tuple[str, ...]]


def is_number(value: object) -> bool:
    """True for a finite int or float that is not a bool."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def is_int(value: object) -> bool:
    """True for an int that is not a bool."""
    return isinstance(value, int) and not isinstance(value, bool)


@dataclass(frozen=True)
class Param:
    """What a field declares beside its type and default (see :func:`param`)."""

    unit: str = ""
    help: str = ""
    ge: float | None = None
    gt: float | None = None
    le: float | None = None
    lt: float | None = None
    choices: Choices | None = None
    key: str | None = None  # TOML key and dotted-path element (default: the field name)
    flag: str | None = None  # command-line flag (default: generated from the path); "" for none

    def allowed(self) -> tuple[str, ...] | None:
        """The accepted strings, or None for any."""
        if self.choices is None:
            return None
        return self.choices() if callable(self.choices) else self.choices

    def accepted(self, kind: str) -> str:
        """'accepted is ...' text for this parameter's type ``kind``."""
        allowed = self.allowed()
        if allowed is not None:
            return f"accepted are {', '.join(allowed)}"
        bounds = [f"{op} {_number_text(v)}" for op, v in ((">=", self.ge), (">", self.gt), ("<=", self.le),
                                                          ("<", self.lt)) if v is not None]
        what = {"float": "a finite number", "int": "an integer", "bool": "true or false", "str": "a string",
                "strings": "a list of strings"}.get(kind, kind)
        unit = f" [{self.unit}]" if self.unit else ""
        return f"accepted is {what}{' ' + ' and '.join(bounds) if bounds else ''}{unit}"


def _number_text(value: float) -> str:
    """A bound as written: integers in full (2147483648), others to 6 digits."""
    return str(int(value)) if float(value).is_integer() else f"{value:.6g}"


def param(default: Any = dataclasses.MISSING, *, unit: str = "", help: str = "", ge: float | None = None,
          gt: float | None = None, le: float | None = None, lt: float | None = None, choices: Choices | None = None,
          key: str | None = None, flag: str | None = None, default_factory: Any = dataclasses.MISSING) -> Any:
    """A dataclass field with its unit, help text, range, choices, TOML key and flag."""
    meta = {"param": Param(unit, help, ge, gt, le, lt, choices, key, flag)}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def section(cls: type[Section], *, help: str = "", key: str | None = None) -> Any:
    """A nested section field whose default is ``cls()``."""
    return param(default_factory=cls, help=help, key=key)


@dataclass(frozen=True)
class FieldInfo:
    """A field of a section: name, TOML key, resolved type and declaration."""

    name: str
    key: str
    hint: Any
    meta: Param

    @property
    def kind(self) -> str:
        """One of float, int, bool, str, strings, section, sections, route, object."""
        return _kind(self.hint)

    @property
    def optional(self) -> bool:
        """True when None is an accepted value."""
        return type(None) in typing.get_args(self.hint)

    @property
    def section_type(self) -> type[Section] | None:
        """The Section class of a nested section field (None for a plain value)."""
        for t in (self.hint, *typing.get_args(self.hint)):
            if isinstance(t, type) and issubclass(t, Section):
                return t
        return None


def _kind(hint: Any) -> str:
    args = [a for a in typing.get_args(hint) if a is not type(None)]
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        if len(args) == 1:
            return _kind(args[0])
        if set(args) == {str, tuple[str, ...]}:
            return "route"  # a string or a list of strings
        return "object"
    if isinstance(hint, type) and issubclass(hint, Section):
        return "section"
    if hint == tuple[str, ...]:
        return "strings"
    if typing.get_origin(hint) is tuple and len(args) == 2 and args[1] is Ellipsis and isinstance(args[0], type) \
            and issubclass(args[0], Section):
        return "sections"  # a list of tables (TOML [[key]])
    return {float: "float", int: "int", bool: "bool", str: "str"}.get(hint, "object")


def fields_of(cls: type) -> tuple[FieldInfo, ...]:
    """The declared fields of section class ``cls`` (type hints resolved; cached per class)."""
    # A class object is hashable, but mypy does not see a dataclass type as ``Hashable`` (its
    # ``__hash__`` is the instances'), so the cached function is called through this typed one.
    return _fields_of(cls)


@functools.cache
def _fields_of(cls: type) -> tuple[FieldInfo, ...]:
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        if f.name.startswith("_"):
            continue
        meta = f.metadata.get("param", Param())
        out.append(FieldInfo(f.name, meta.key or f.name, hints[f.name], meta))
    return tuple(out)


def _check_value(info: FieldInfo, value: Any) -> Any:
    """``value`` of field ``info`` in its stored form; ConfigError naming the key if not accepted."""
    kind, meta = info.kind, info.meta
    if value is None and info.optional:
        return None

    def refuse(accepted: str | None = None) -> ConfigError:
        return ConfigError(f"{info.key} = {value!r}: {accepted or meta.accepted(kind)}")

    if kind == "float":
        if not is_number(value):
            raise refuse()
        value = float(value)
    elif kind == "int":
        if not is_int(value):
            raise refuse()
    elif kind == "bool":
        if not isinstance(value, bool):
            raise refuse()
    elif kind == "str":
        if not isinstance(value, str):
            raise refuse()
    elif kind == "strings":
        if not (isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value)):
            raise refuse()
        value = tuple(value)
    elif kind == "route":
        if isinstance(value, (list, tuple)) and value and all(isinstance(v, str) for v in value):
            value = tuple(value)
        elif not (isinstance(value, str) and value.strip()):
            raise refuse("accepted is 'auto', a known route name, 'E1,E2,...' or a list of edge IDs")
    elif kind == "sections":
        section_type = info.section_type
        if not (isinstance(value, (list, tuple)) and all(isinstance(v, section_type) for v in value)):  # type: ignore[arg-type]
            raise refuse(f"accepted is a list of tables [[{info.key}]]")
        value = tuple(value)
    elif kind == "section":
        section_type = info.section_type
        if not isinstance(value, section_type):  # type: ignore[arg-type]
            raise refuse(f"accepted is a {section_type.__name__ if section_type else 'section'}")
    if kind in ("float", "int"):
        for _op, bound, ok in ((">=", meta.ge, operator.ge), (">", meta.gt, operator.gt),
                               ("<=", meta.le, operator.le), ("<", meta.lt, operator.lt)):
            if bound is not None and not ok(value, bound):
                raise refuse()
    allowed = meta.allowed()
    if allowed is not None and value not in allowed:
        raise refuse()
    return value


class Section:
    """Base of the configuration dataclasses: declared checks run when an object is built."""

    def __post_init__(self) -> None:
        for info in fields_of(type(self)):
            stored = _check_value(info, getattr(self, info.name))
            if stored is not getattr(self, info.name):
                object.__setattr__(self, info.name, stored)
        self.check()

    def check(self) -> None:
        """Rules across fields (a subclass raises ConfigError naming the keys); none by default."""

    @classmethod
    def from_mapping(cls: type[S], data: Mapping[str, Any], where: str) -> S:
        """``cls`` from a TOML-style mapping (see :func:`build`)."""
        return build(cls, data, where)

    def to_mapping(self) -> dict[str, Any]:
        """JSON-ready form keyed by TOML keys (see :func:`to_dict`)."""
        return {info.key: to_dict(getattr(self, info.name)) for info in fields_of(type(self))}


def to_dict(value: Any) -> Any:
    """JSON-ready form of a section (nested dicts keyed by TOML keys, tuples as lists)."""
    if isinstance(value, Section):
        return value.to_mapping()
    if isinstance(value, tuple):
        return [to_dict(v) for v in value]
    return value


def _where(where: str, key: str) -> str:
    """``FILE [table]`` for a table of a file, ``FILE [table.sub]`` one level down."""
    return f"{where[:-1]}.{key}]" if where.endswith("]") else f"{where} [{key}]"


def _entry_where(where: str, key: str, n: int) -> str:
    """``FILE [[table.key]] #n`` for entry ``n`` (from 1) of a list of tables."""
    head, _, table = _where(where, key).rpartition(" [")
    return f"{head} [[{table}] #{n}"


def build(cls: type[S], data: Mapping[str, Any], where: str) -> S:
    """Section ``cls`` from ``data`` (TOML keys; nested sections as tables); errors name ``where`` and the key."""
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: {data!r} must be a table; accepted keys: "
                          f"{', '.join(i.key for i in fields_of(cls))}")
    infos = {info.key: info for info in fields_of(cls)}
    unknown = sorted(set(data) - set(infos))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r}; accepted keys: {', '.join(sorted(infos))}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        info = infos[key]
        section_type = info.section_type
        if info.kind == "sections" and not isinstance(value, (list, tuple)):
            table = _where(where, key).rpartition(" [")[2]  # "team.uav]" for key uav of [team]
            raise ConfigError(f"{where}: key {key!r} = {value!r}: accepted is a list of tables [[{table}]")
        if info.kind == "sections" and section_type is not None:
            value = tuple(v if isinstance(v, section_type) else
                          section_type.from_mapping(v, _entry_where(where, key, n)) for n, v in enumerate(value, 1))
        elif section_type is not None and isinstance(value, Mapping):
            value = section_type.from_mapping(value, _where(where, key))
        elif section_type is not None and value is not None and not isinstance(value, section_type):
            raise ConfigError(f"{where}: key {key!r} must be a table [{key}] with keys "
                              f"{', '.join(i.key for i in fields_of(section_type)) or 'name, ...'}")
        kwargs[info.name] = value
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        text = str(exc)
        raise ConfigError(text if text.startswith(where) else f"{where}: {text}") from None


def merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` laid on top, table by table (``over`` wins)."""
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merge(out[key], value)
        else:
            out[key] = value
    return out


def nest(path: str, value: Any) -> dict[str, Any]:
    """``{"a": {"b": value}}`` for path ``"a.b"``."""
    head, _, rest = path.partition(".")
    return {head: nest(rest, value) if rest else value}


def flatten(data: Mapping[str, Any], prefix: str = "", leaf: Callable[[Any], bool] | None = None) -> dict[str, Any]:
    """Dotted paths -> values of nested tables (a value for which ``leaf`` is true is not descended into)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping) and not (leaf and leaf(value)):
            out.update(flatten(value, path + ".", leaf))
        else:
            out[path] = value
    return out
