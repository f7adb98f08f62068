"""Axis keys: dotted paths into a run configuration, and how a value given at one is applied.

A key names a setting as the config file writes it, ``section.key`` (``controller.kp``,
``simulation.control_period``, ``plant.viscous``), or a bare :class:`~ctc.runs.config.RunConfig`
field name (``duration``), or goes deeper into a table (``plant.payload.mass``,
``plant.perturb.percent``, ``trajectory.duration``). The sections flatten onto the fields of
:class:`~ctc.runs.config.RunConfig` as in a run: ``controller.kp`` is the field ``kp``, and the
``[plant]``, ``[sensor]`` and ``[trajectory]`` tables are the dict fields of the same names.

Rules, applied by :func:`apply_overrides`:

- **Gains as in runs.** ``controller.kp``/``kd`` given drop the base's ``wn``/``zeta`` and the
  reverse (:meth:`RunConfig.override <ctc.runs.config.RunConfig.override>`): ``"controller.wn"``
  sweeps the natural frequency with the base's ``zeta``.
- **A scalar over a list applies to every joint.** A number given where the base holds a flat
  list of numbers (``coulomb = [0.6, 0.4]`` swept as ``"plant.coulomb" = [0.0, 0.5]``) becomes that
  number on every joint (``[0.5, 0.5]``).
- **Deeper keys into a table** change that entry of the base's table, which must then exist or
  be made by other keys of the same case: ``plant.payload.mass`` changes the base's payload, or
  builds ``{link, mass}`` with ``plant.payload.link`` given too.
- **A list of tables** (``payload = [{...}, {...}]``): an index picks one,
  ``plant.payload[1].mass``; a key without an index applies to every table of the list
  (``plant.payload.mass = 0.5``: each payload weighs 0.5 kg).
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from ctc.exceptions import InvalidConfig
from ctc.runs.config import RunConfig, config_from_dict
from ctc.runs.plant_config import check_plant_table, check_sensor_table

__all__ = ["ConfigPath", "apply_overrides", "config_sections", "parse_path", "reason_of"]

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


@functools.cache
def config_sections() -> dict[str, tuple[str, ...] | None]:
    """The config file's sections and their keys (None: a table section, free keys checked by its own code).

    Read from :func:`~ctc.runs.config.config_from_dict`'s own refusals, so that the schema is
    written once, in :mod:`ctc.runs.config`.
    """
    names = {f.name for f in fields(RunConfig)}
    try:
        config_from_dict({"": {}})
    except InvalidConfig as err:
        sections = err.valid
    out: dict[str, tuple[str, ...] | None] = {}
    for section in sections:
        if section in names:  # a table held whole by the field of its name: plant, sensor, trajectory
            out[section] = None
            continue
        try:
            config_from_dict({section: {"": 0}})
        except InvalidConfig as err:
            out[section] = tuple(key.split(".", 1)[1] for key in err.valid)
    return out


@dataclass(frozen=True)
class ConfigPath:
    """A parsed axis key.

    Attributes:
        key: the key as written (the column name of its axis).
        section: the config section (``controller``, ``plant`` ...).
        field: the :class:`~ctc.runs.config.RunConfig` field it sets (``kp``, ``plant`` ...).
        rest: the entries below the field: table keys (str) and list indices (int).
    """

    key: str
    section: str
    field: str
    rest: tuple[str | int, ...] = ()

    @property
    def dotted(self) -> str:
        """The canonical ``section.key...`` form (bare field names become ``section.field``)."""
        parts = [self.section] + ([] if self.field == self.section else [self.field])
        text = ".".join(parts)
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


@functools.lru_cache(maxsize=1024)
def parse_path(key: str) -> ConfigPath:
    """The setting an axis or override key names (parsed once per key).

    Raises:
        InvalidConfig: an unknown section or key (the valid ones named), a key below a setting
            that holds no table, or a malformed key.
    """
    if not isinstance(key, str) or not key:
        raise InvalidConfig(str(key), "expected a dotted config key such as controller.kp")
    sections = config_sections()
    parts = _split(key)
    head = parts[0]
    by_field = {k: s for s, keys in sections.items() for k in keys or ()}
    if head not in sections and head in by_field and (len(parts) == 1 or isinstance(parts[1], int)):
        parts = [by_field[head], *parts]  # a bare field name: duration -> simulation.duration
        head = parts[0]
    if head not in sections:
        valid = sorted({*sections, *by_field})
        raise InvalidConfig(key, "unknown section or setting", valid)
    keys = sections[head]
    if keys is None:  # a table section: plant, sensor, trajectory
        table_keys = {"plant": _plant_keys(), "sensor": _sensor_keys()}.get(head)
        if len(parts) < 2 or not isinstance(parts[1], str):
            raise InvalidConfig(key, f"expected a key of [{head}] after it, e.g. {head}.<key>")
        if table_keys is not None and parts[1] not in table_keys:
            raise InvalidConfig(key, "unknown key", [f"{head}.{k}" for k in table_keys])
        return ConfigPath(key, head, head, tuple(parts[1:]))
    if len(parts) < 2 or not isinstance(parts[1], str) or parts[1] not in keys:
        raise InvalidConfig(key, "unknown key", [f"{head}.{k}" for k in keys])
    rest = tuple(parts[2:])
    if any(isinstance(item, str) for item in rest):
        raise InvalidConfig(key, f"{head}.{parts[1]} holds no table: nothing below it can be set")
    return ConfigPath(key, head, parts[1], rest)


@functools.cache
def _plant_keys() -> tuple[str, ...]:
    try:
        check_plant_table({"": 0})
    except InvalidConfig as err:
        return tuple(k.split(".", 1)[1] for k in err.valid)
    raise AssertionError("check_plant_table took an empty key")  # pragma: no cover


@functools.cache
def _sensor_keys() -> tuple[str, ...]:
    try:
        check_sensor_table({"": 0})
    except InvalidConfig as err:
        return tuple(k.split(".", 1)[1] for k in err.valid)
    raise AssertionError("check_sensor_table took an empty key")  # pragma: no cover


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _broadcast(old: Any, new: Any) -> Any:
    """A number over a flat list of numbers applies to every entry; anything else replaces the old value."""
    if _is_number(new) and isinstance(old, list) and old and all(map(_is_number, old)):
        return [new] * len(old)
    return new


def _set_in(container: Any, rest: tuple[str | int, ...], value: Any, path: ConfigPath) -> Any:
    """``container`` with ``value`` at ``rest`` (copied on the way, never changed; a list meets a name: every item)."""
    if not rest:
        return _broadcast(container, value)
    head, tail = rest[0], rest[1:]
    if isinstance(head, int):
        if not isinstance(container, list) or head >= len(container):
            size = len(container) if isinstance(container, list) else "no list"
            raise InvalidConfig(path.key, f"index [{head}] is out of range of the base's value ({size} items)")
        out = list(container)
        out[head] = _set_in(out[head], tail, value, path)
        return out
    if isinstance(container, list):  # a name below a list of tables: each table
        if not all(isinstance(item, Mapping) for item in container):
            raise InvalidConfig(path.key, f"the base's value is a list that holds more than tables: {container!r}")
        return [_set_in(item, rest, value, path) for item in container]
    if container is None:
        container = {}
    if not isinstance(container, Mapping):
        raise InvalidConfig(path.key, f"the base's value there is {container!r}, not a table")
    out_table = dict(container)
    out_table[head] = _set_in(out_table.get(head), tail, value, path)
    return out_table


def apply_overrides(base: RunConfig, overrides: Mapping[str, Any], *, check: bool = True) -> RunConfig:
    """The base configuration with the values given at their keys (see the module docstring).

    Args:
        base: the configuration every case starts from.
        overrides: values by axis key (``{"controller.kp": 20.0, "plant.payload.mass": 0.5}``).
        check: check each value's type by the config file's schema (False for values checked before:
            a sweep checks every axis value once, then builds its cases without).

    Raises:
        InvalidConfig: an unknown key, or a value of the wrong type for its key (named by the key given).
    """
    flat: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    for key, value in overrides.items():
        path = parse_path(key)
        if path.field in ("plant", "sensor", "trajectory"):
            current = tables[path.field] if path.field in tables else getattr(base, path.field)
            tables[path.field] = _set_in(current, path.rest, value, path)
        else:
            current = flat[path.field] if path.field in flat else getattr(base, path.field)
            flat[path.field] = _set_in(current, path.rest, value, path)
            if check:
                _check_value(path, flat[path.field])
    for name, table in tables.items() if check else ():
        try:
            config_from_dict({name: table})
        except InvalidConfig as err:
            raise InvalidConfig(_named(err, overrides), reason_of(err), err.valid) from None
    try:
        return base.override(**flat, **tables)
    except InvalidConfig as err:
        raise InvalidConfig(_named(err, overrides), reason_of(err), err.valid) from None


def _check_value(path: ConfigPath, value: Any) -> None:
    """The type of a flat setting's value, by the config file's own schema (named by the axis key)."""
    try:
        config_from_dict({path.section: {path.field: value}})
    except InvalidConfig as err:
        raise InvalidConfig(path.key, reason_of(err), err.valid) from None


def reason_of(err: InvalidConfig) -> str:
    """The reason of an InvalidConfig, without its key and the list of valid values."""
    text = str(err)
    prefix = f"config {err.key!r}: "
    text = text[len(prefix) :] if text.startswith(prefix) else text
    if err.valid:
        text = text.rsplit(" (valid: ", 1)[0]
    return text


def _named(err: InvalidConfig, overrides: Mapping[str, Any]) -> str:
    """The axis key a config error is about (the key given whose path starts the error's key), else its key."""
    for key in overrides:
        dotted = parse_path(key).dotted
        if err.key == dotted or err.key.startswith(dotted) or dotted.startswith(err.key):
            return key
    return err.key
