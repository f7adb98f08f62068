"""JSON that any parser reads: non-finite numbers become ``null``, and a note says where.

Python's :func:`json.dumps` writes ``NaN`` and ``Infinity``, which are not JSON (RFC 8259)
and which strict parsers (``jq``, JavaScript's ``JSON.parse``) refuse. :func:`dumps` writes
them as ``null`` and :func:`finite_or_none` returns the key paths it replaced, so a writer can
record why a figure is missing (``summary.json``'s ``non_finite``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any


def finite_or_none(value: Any, path: str = "") -> tuple[Any, list[str]]:
    """``value`` with every non-finite float (at any depth) replaced by None, and where they were.

    Args:
        value: JSON-like data: dicts, lists, tuples, numbers, strings, None (NumPy scalars and
            arrays are taken as their Python values).
        path: the key path of ``value`` in the notes ("max_abs_torque_nm[1]").

    Returns:
        the cleaned copy, and one note per replaced value: ``"path = inf"``.
    """
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()  # a NumPy scalar or array
    if isinstance(value, float) and not math.isfinite(value):
        return None, [f"{path or 'value'} = {value!r}"]
    if isinstance(value, Mapping):
        out, notes = {}, []
        for key, item in value.items():
            out[key], found = finite_or_none(item, f"{path}.{key}" if path else str(key))
            notes += found
        return out, notes
    if isinstance(value, (list, tuple)):
        items, notes = [], []
        for i, item in enumerate(value):
            clean, found = finite_or_none(item, f"{path}[{i}]")
            items.append(clean)
            notes += found
        return items, notes
    return value, []


def dumps(value: Any, *, indent: int | None = None, default: Any = None) -> str:
    """``value`` as strict JSON text: non-finite floats written as ``null`` (see :func:`finite_or_none`).

    Args:
        value: JSON-like data.
        indent: as for :func:`json.dumps`.
        default: as for :func:`json.dumps` (called for objects JSON cannot hold).
    """
    clean, _ = finite_or_none(value)
    return json.dumps(clean, indent=indent, default=default, allow_nan=False)
