"""The schema of a spec is its fields: TOML values to typed values and back, by the fields' annotations.

A spec section is a frozen dataclass. Its fields, their annotations and their metadata are the whole
schema: the keys a table may hold, the type of each value, its default, what a message says it expects
(``metadata["what"]``, with the unit) — :func:`parse` reads a TOML value into the annotation's type,
naming the dotted key of the first value it refuses, and :func:`dump` writes a typed value back as
TOML data. The annotations understood:

- ``bool``, ``int``, ``float`` (an integer is taken as a float; NaN, infinities and integers beyond the
  float range are refused), ``str``, ``Literal[...]`` (the valid values named), ``None``;
- ``tuple[X, ...]`` (a TOML list, each item an X);
- unions of these (``float | tuple[float, ...] | None``: one number or a list of them);
- a dataclass (a nested table: :class:`~ctc.plant.payload.Payload`), unknown and missing keys named;
- a field whose metadata has ``"parse": f`` is read by ``f(value, key)`` (a trajectory, whose keys depend on
  its kind), and a value with ``to_toml()`` is written by it.

A dataclass field whose metadata has ``"list_of_tables": True`` (a ``tuple`` of dataclasses) also takes one
table for a list of one, as ``payload = { link = "link2", mass = 0.5 }`` has always been written.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, Union, get_args, get_origin

from ctc.exceptions import InvalidConfig

__all__ = ["dump", "dump_table", "field_types", "keys_of", "parse", "parse_field", "parse_table", "reason_of", "what"]

_NUMBERS = (int, float)


def field_types(cls: Any) -> dict[str, Any]:
    """The resolved annotations of a dataclass's init fields, by name (cached per class)."""
    return _field_types(cls)


@functools.cache
def _field_types(cls: Any) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init}


@functools.cache
def _fields(cls: Any) -> dict[str, dataclasses.Field]:
    """The init fields of a dataclass by name (cached per class: a sweep parses a section per case)."""
    return {f.name: f for f in dataclasses.fields(cls) if f.init}


def keys_of(cls: type) -> tuple[str, ...]:
    """The keys of a section's table: the names of its init fields, in order."""
    return tuple(field_types(cls))


def _is_number(value: object) -> bool:
    return isinstance(value, _NUMBERS) and not isinstance(value, bool)


def _type_name(value: object) -> str:
    return type(value).__name__


@functools.lru_cache(maxsize=512)
def what(tp: Any) -> str:
    """What a value of annotation ``tp`` is, in words ("a number", "a list of numbers", ...)."""
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        parts = [what(a) for a in get_args(tp) if a is not type(None)]
        return " or ".join(dict.fromkeys(parts))
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin is tuple:
        item = what(get_args(tp)[0])
        return "a list of " + item.removeprefix("a ").removeprefix("an ") + ("s" if not item.endswith("s") else "")
    names = {bool: "true or false", int: "a whole number", float: "a number", str: "a string"}
    if tp in names:
        return names[tp]
    return "a table"


def _finite(value: Any, key: str) -> float:
    """A TOML number as a finite float (bools are refused before)."""
    try:
        number = float(value)
    except OverflowError:
        digits = len(str(abs(int(value))))
        raise InvalidConfig(
            key, f"expected a number within the float range, got an integer of {digits} digits"
        ) from None
    if not math.isfinite(number):
        raise InvalidConfig(key, f"expected a finite number, got {value!r}")
    return number


def _refuse(key: str, expected: str, value: Any) -> InvalidConfig:
    return InvalidConfig(key, f"expected {expected}, got {_type_name(value)} {value!r}")


def parse(tp: Any, value: Any, key: str, expected: str | None = None) -> Any:
    """``value`` (TOML data, or a typed value given in Python) as annotation ``tp``.

    Args:
        tp: the annotation.
        value: the value.
        key: its dotted key, named in errors.
        expected: what the message says is expected (default: :func:`what` of ``tp``).

    Raises:
        InvalidConfig: a value of another type, a value outside a ``Literal``'s choices, a number that is
            not finite, an unknown or missing key of a table (the dotted key named).
    """
    expected = expected or what(tp)
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        value = value.tolist()  # an array or a NumPy scalar given in Python: as the TOML data it stands for
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        return _parse_union(get_args(tp), value, key, expected)
    if origin is Literal:
        choices = get_args(tp)
        for choice in choices:
            if type(value) is type(choice) and value == choice:
                return choice
        raise InvalidConfig(key, f"unknown value {value!r}", [str(c) for c in choices])
    if origin is tuple:
        return _parse_tuple(tp, value, key, expected)
    if tp is Any:
        return value
    if tp is type(None):
        if value is None:
            return None
        raise _refuse(key, expected, value)
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise _refuse(key, expected, value)
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise _refuse(key, expected, value)
    if tp is float:
        if _is_number(value):
            return _finite(value, key)
        raise _refuse(key, expected, value)
    if tp is str:
        if isinstance(value, str):
            return value
        raise _refuse(key, expected, value)
    if isinstance(value, tp):
        return value  # a typed value given in Python (a Payload, a Trajectory)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return parse_table(tp, value, key)
    raise TypeError(f"ctc.spec.schema: no parser for the annotation {tp!r} of {key!r}")  # a programming error


def _parse_tuple(tp: Any, value: Any, key: str, expected: str) -> tuple:
    args = get_args(tp)
    if isinstance(value, list | tuple):
        item = args[0]
        return tuple(parse(item, x, f"{key}[{i}]") for i, x in enumerate(value))
    raise _refuse(key, expected, value)


def _kind(tp: Any) -> str:
    """The shape of TOML value an annotation takes: "none", "bool", "number", "str", "list" or "table"."""
    origin = get_origin(tp)
    if tp is type(None):
        return "none"
    if tp is bool:
        return "bool"
    if tp in _NUMBERS:
        return "number"
    if tp is str or origin is Literal:
        return "str"
    if origin is tuple:
        return "list"
    return "table"


def _shape(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "bool"
    if _is_number(value):
        return "number"
    if isinstance(value, str):
        return "str"
    if isinstance(value, list | tuple):
        return "list"
    return "table"


def _parse_union(members: tuple[Any, ...], value: Any, key: str, expected: str) -> Any:
    """A union: the member for the value's shape (a list: the vector, or the matrix when its first item is a list)."""
    shape = _shape(value)
    candidates = [m for m in members if _kind(m) == shape]
    if shape == "table":
        typed = [m for m in candidates if isinstance(m, type) and isinstance(value, m)]
        candidates = typed or candidates
    if not candidates:
        raise _refuse(key, expected, value)
    if shape == "list" and len(candidates) > 1:
        nested = bool(value) and isinstance(value[0], list | tuple)
        candidates.sort(key=lambda m: _kind(get_args(m)[0]) != ("list" if nested else "number"))
    if shape == "number":  # an int member keeps an integer an int; a float member takes any number
        ints = [m for m in candidates if m is int]
        if ints and isinstance(value, int):
            return value
        candidates = [m for m in candidates if m is float] or candidates
    return parse(candidates[0], value, key, expected if len(candidates) > 1 else None)


def parse_table(cls: type, table: Any, key: str) -> Any:
    """A dataclass from its TOML table: every key checked against the fields, then the constructor's checks.

    Raises:
        InvalidConfig: not a table, an unknown key (the valid keys named), a missing required key, a value of
            the wrong type, or what the class's constructor refuses (named with ``key`` before its own).
    """
    if isinstance(table, cls):
        return table
    if not isinstance(table, Mapping):
        raise InvalidConfig(key, f"expected a table, got {_type_name(table)} {table!r}")
    types_ = field_types(cls)

    def under(name: str) -> str:
        return f"{key}.{name}" if key else name

    for name in table:
        if name not in types_:
            raise InvalidConfig(under(name), "unknown key" if key else "unknown section", [under(k) for k in types_])
    values: dict[str, Any] = {}
    for f in _fields(cls).values():
        sub = under(f.name)
        if f.name in table:
            values[f.name] = parse_field(cls, f.name, table[f.name], sub)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise InvalidConfig(sub, "missing, required here", [under(k) for k in types_])
    try:
        return cls(**values)
    except InvalidConfig as err:
        raise InvalidConfig(_under(key, err.key), reason_of(err), err.valid) from None


def parse_field(cls: type, name: str, value: Any, key: str) -> Any:
    """``value`` as field ``name`` of dataclass ``cls``: by the field's ``"parse"`` metadata, else its annotation.

    A ``"list_of_tables"`` field given one table holds that one, its errors named by ``key`` itself (no ``[0]``).
    """
    f = _fields(cls)[name]
    if "parse" in f.metadata:
        return None if value is None else f.metadata["parse"](value, key)
    tp = field_types(cls)[name]
    if f.metadata.get("list_of_tables") and isinstance(value, Mapping):
        return (parse(get_args(tp)[0], value, key),)
    return parse(tp, value, key, f.metadata.get("what"))


def _under(key: str, inner: str) -> str:
    """The constructor's key under the table's (a key already dotted from the top is kept)."""
    if not key:
        return inner
    return inner if inner == key or inner.startswith(f"{key}.") or inner.startswith(f"{key}[") else f"{key}.{inner}"


def reason_of(err: InvalidConfig) -> str:
    """The reason of an InvalidConfig, without its key and its list of valid values."""
    text = str(err).removeprefix(f"config {err.key!r}: ")
    return text.rsplit(" (valid: ", 1)[0] if err.valid else text


def dump(value: Any) -> Any:
    """A typed value as TOML data: tuples as lists, dataclasses as tables (None fields left out)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, tuple | list):
        return [dump(x) for x in value]
    if hasattr(value, "to_toml"):
        return value.to_toml()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dump_table(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"ctc.spec.schema: cannot write {type(value).__name__} as TOML")


def dump_table(obj: Any) -> dict[str, Any]:
    """A dataclass as a TOML table: every init field that is not None (TOML has no null)."""
    return {
        f.name: dump(getattr(obj, f.name))
        for f in dataclasses.fields(obj)
        if f.init and getattr(obj, f.name) is not None
    }
