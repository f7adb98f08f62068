"""Dotted paths over a run spec's fields: the one way to address a setting.

A path names a section's field, ``section.field`` (``controller.kp``, ``simulation.control_period``,
``plant.viscous``), or a bare field name (``duration``: the first section that has it, in the order
simulation, controller, robot, plant, sensor), and may go deeper into a table or a list
(``plant.payload.mass``, ``plant.payload[1].mass``, ``plant.perturb.percent``, ``trajectory.duration``,
``controller.kp[0]``). CLI overrides, sweep axes and error messages all use these paths.

Rules, applied by :func:`set_values`:

- **Gains one kind at a time.** Setting ``controller.kp``/``kd`` drops the spec's ``wn``/``zeta`` and the
  reverse: ``"controller.wn"`` sweeps the natural frequency with the spec's ``zeta``.
- **A number over a list applies to every joint.** A number given where the spec holds a flat list of
  numbers (``coulomb = [0.6, 0.4]`` set to ``0.5``) becomes that number on every joint (``[0.5, 0.5]``).
- **Deeper paths into a table** change that entry of the spec's table, which must exist or be made by
  other paths set at once: ``plant.payload.mass`` changes the spec's payload, or makes ``{link, mass}``
  with ``plant.payload.link`` set too.
- **A list of tables** (``payload = [{...}, {...}]``): an index picks one, ``plant.payload[1].mass``; a
  path without an index applies to every table of the list (each payload weighs the value given).
- **A trajectory table with a kind** replaces the spec's trajectory; other ``trajectory.*`` paths change
  the keys of the spec's.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import types
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Union, get_args, get_origin

from ctc.controller.spec import GAIN_KEYS, gain_keys_problem, kept_gain_keys
from ctc.exceptions import InvalidConfig
from ctc.spec import schema

__all__ = ["SpecPath", "check_one_gain_kind", "parse_path", "set_in", "set_values"]

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")
#: The sections a bare field name is looked up in, in order.
BARE_ORDER = ("simulation", "controller", "robot", "plant", "sensor")
#: The gains' two kinds: setting one drops the other.


@dataclass(frozen=True)
class SpecPath:
    """A parsed dotted path.

    Attributes:
        key: the path as written (a sweep axis's column name).
        section: the spec's section (``controller``, ``plant``, ``trajectory`` ...).
        field: the section's field it sets (``kp``, ``payload`` ...), or None for the whole section.
        rest: the entries below the field: table keys (str) and list indices (int).
    """

    key: str
    section: str
    field: str | None
    rest: tuple[str | int, ...] = ()

    @property
    def dotted(self) -> str:
        """The canonical ``section.field...`` form (a bare field name gets its section)."""
        text = self.section if self.field is None else f"{self.section}.{self.field}"
        for item in self.rest:
            text += f"[{item}]" if isinstance(item, int) else f".{item}"
        return text


def _split(key: str) -> list[str | int]:
    """``plant.payload[1].mass`` -> ["plant", "payload", 1, "mass"]."""
    out: list[str | int] = []
    for part in key.split("."):
        match = _PART.match(part)
        if not match:
            raise InvalidConfig(key, "expected a dotted key of names and [index]es, e.g. plant.payload[0].mass")
        out.append(match.group(1))
        out.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return out


def table_class(tp: Any) -> type | None:
    """The dataclass a field's value is a table (or a list of tables) of, else None."""
    origin = get_origin(tp)
    if origin in (Union, types.UnionType):
        found = [c for c in map(table_class, get_args(tp)) if c is not None]
        return found[0] if found else None
    if origin is tuple:
        return table_class(get_args(tp)[0])
    return tp if dataclasses.is_dataclass(tp) and isinstance(tp, type) else None


@functools.lru_cache(maxsize=1024)
def parse_path(key: str, root: type) -> SpecPath:
    """The setting a dotted path names, checked against the fields of ``root`` (parsed once per key).

    ``root`` is the spec class whose fields are the sections (:class:`~ctc.spec.run_spec.RunSpec`).

    Raises:
        InvalidConfig: an unknown section or key (the valid ones named), a key below a setting that holds
            no table, or a malformed path.
    """
    if not isinstance(key, str) or not key:
        raise InvalidConfig(str(key), "expected a dotted key such as controller.kp")
    sections = schema.field_types(root)
    parts = _split(key)
    head = parts[0]
    if head not in sections:
        owner = next((s for s in BARE_ORDER if head in schema.keys_of(sections[s])), None)
        if owner is None or (len(parts) > 1 and isinstance(parts[1], str)):
            bare = sorted({k for s in BARE_ORDER for k in schema.keys_of(sections[s])})
            raise InvalidConfig(key, "unknown section or setting", sorted({*sections, *bare}))
        parts = [owner, *parts]
        head = owner
    if head == "trajectory":
        return _trajectory_path(key, parts)
    if len(parts) == 1:
        return SpecPath(key, head, None)
    cls = sections[head]
    name = parts[1]
    keys = schema.keys_of(cls)
    if not isinstance(name, str) or name not in keys:
        raise InvalidConfig(key, "unknown key", [f"{head}.{k}" for k in keys])
    rest = tuple(parts[2:])
    _check_rest(key, f"{head}.{name}", schema.field_types(cls)[name], rest)
    return SpecPath(key, head, name, rest)


def _check_rest(key: str, where: str, tp: Any, rest: tuple[str | int, ...]) -> None:
    """The names below a field: keys of its table class (indices pass; the value's shape is checked when set)."""
    names = [x for x in rest if isinstance(x, str)]
    if not names:
        return
    table = table_class(tp)
    if table is None:
        raise InvalidConfig(key, f"{where} holds no table: nothing below it can be set")
    keys = schema.keys_of(table)
    if names[0] not in keys:
        raise InvalidConfig(key, "unknown key", [f"{where}.{k}" for k in keys])
    if len(names) > 1:
        raise InvalidConfig(key, f"{where}.{names[0]} holds no table: nothing below it can be set")


def _trajectory_path(key: str, parts: list[str | int]) -> SpecPath:
    """``trajectory`` (the whole table) or ``trajectory.KEY...`` (a key of some trajectory kind)."""
    from ctc.trajectories.config import trajectory_keys

    if len(parts) == 1:
        return SpecPath(key, "trajectory", None)
    name = parts[1]
    valid = trajectory_keys()
    if not isinstance(name, str) or name not in valid:
        raise InvalidConfig(key, "unknown key", [f"trajectory.{k}" for k in valid])
    rest = tuple(parts[2:])
    if any(isinstance(x, str) for x in rest):
        raise InvalidConfig(key, f"trajectory.{name} holds no table: nothing below it can be set")
    return SpecPath(key, "trajectory", name, rest)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _broadcast(old: Any, new: Any) -> Any:
    """A number over a flat list of numbers applies to every entry; anything else replaces the old value."""
    if _is_number(new) and isinstance(old, list | tuple) and old and all(map(_is_number, old)):
        return [new] * len(old)
    return new


def set_in(container: Any, rest: tuple[str | int, ...], value: Any, path: SpecPath) -> Any:
    """``container`` (TOML data) with ``value`` at ``rest``, copied on the way (a list meets a name: every item)."""
    if not rest:
        return _broadcast(container, value)
    head, tail = rest[0], rest[1:]
    if isinstance(head, int):
        if not isinstance(container, list | tuple) or head >= len(container):
            size = len(container) if isinstance(container, list | tuple) else "no list"
            raise InvalidConfig(path.key, f"index [{head}] is out of range of the spec's value ({size} items)")
        out = list(container)
        out[head] = set_in(out[head], tail, value, path)
        return out
    if isinstance(container, list | tuple) and container:  # a name below a list of tables: each table
        if not all(isinstance(item, Mapping) for item in container):
            raise InvalidConfig(path.key, f"the spec's value is a list that holds more than tables: {container!r}")
        return [set_in(item, rest, value, path) for item in container]
    if container is None or (isinstance(container, list | tuple) and not container):
        container = {}  # a table built by its keys (an empty list of tables: its first)
    if not isinstance(container, Mapping):
        raise InvalidConfig(path.key, f"the spec's value there is {container!r}, not a table")
    table = dict(container)
    table[head] = set_in(table.get(head), tail, value, path)
    return table


def set_values(sections: Mapping[str, Any], values: Mapping[str, Any], root: type) -> dict[str, Any]:
    """The sections' TOML data with ``values`` set at their paths (see the module docstring).

    Args:
        root: the spec class (:func:`parse_path`).
        sections: each section's TOML data (a table; the trajectory's may be None), not changed.
        values: values by dotted path; TOML data or typed values (a :class:`~ctc.plant.payload.Payload`).

    Returns:
        the sections that changed, as TOML data (typed values kept as given: the schema takes them).

    Raises:
        InvalidConfig: an unknown path, a path into a value that holds no table there, an index out of range.
    """
    controller = {}
    for key, value in values.items():
        path = parse_path(key, root)
        if path.section == "controller" and path.field is not None:
            controller[path.field] = value
        elif path.section == "controller" and isinstance(value, Mapping):
            controller.update(value)
    check_one_gain_kind(controller)
    changed: dict[str, Any] = {}
    for key, value in values.items():
        path = parse_path(key, root)
        current = changed[path.section] if path.section in changed else sections.get(path.section)
        if path.field is None:
            if path.section == "trajectory" or not isinstance(value, Mapping):
                changed[path.section] = value
            else:  # a section's table: its keys over the spec's
                base = _one_gain_kind(current or {}, value) if path.section == "controller" else current or {}
                changed[path.section] = {**base, **value}
            continue
        table = dict(current or {})
        if path.section == "controller":
            table = _one_gain_kind(table, {path.field: value})
        table[path.field] = set_in(table.get(path.field), path.rest, value, path)
        changed[path.section] = table
    return changed


def _one_gain_kind(table: Mapping[str, Any], given: Mapping[str, Any]) -> dict[str, Any]:
    """The controller table without the gain keys that cannot stand beside those given (kp/kd or a pair of specs)."""
    kept = kept_gain_keys(set(table), set(given))
    return {k: v for k, v in table.items() if k in kept}


def check_one_gain_kind(values: Mapping[str, Any]) -> None:
    """Refuse gain keys of several kinds in one table or one set of values (kp/kd, or one pair of specs).

    Raises:
        InvalidConfig: keys of several kinds; the keys given are named.
    """
    problem = gain_keys_problem({k for k in GAIN_KEYS if values.get(k) is not None})
    if problem is not None:
        raise InvalidConfig("controller", problem)
