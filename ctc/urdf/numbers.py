"""Numbers and vectors of a URDF read as urdfdom (Pinocchio's URDF parser) reads them, and rotations.

urdfdom reads a number with C++'s ``istream >> double`` and refuses it unless the whole
text is used up: leading blanks are skipped, a trailing blank, a non-breaking space, a
hex or ``inf`` is not a number to it. For an ``<inertial>`` the refusal is silent (the
link loses its whole inertial); elsewhere the file is refused with many lines of output.
It splits vectors at ASCII spaces only, so a tab or line break between two numbers is
refused too. The functions here accept exactly what urdfdom reads, finite, and name
what else they meet.
"""

from __future__ import annotations

import math
import re
import unicodedata
from collections.abc import Sequence

import numpy as np
from lxml import etree

from ctc.exceptions import RobotFileError

_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
_VECTOR3 = re.compile(f" *({_NUMBER.pattern}) +({_NUMBER.pattern}) +({_NUMBER.pattern}) *")
#: What C++'s ``istream >> double`` skips before a number.
_CXX_SPACE = " \t\n\v\f\r"
_SEPARATORS = re.compile(r"[\t\n\r\v\f]")
#: Attributes that urdfdom reads as space-separated vectors.
_VECTOR_ATTRS = ("xyz", "rpy", "size", "scale", "rgba")
#: Shared read-only zero vector and identity, for the (many) items without an origin.
ZERO3, EYE3 = np.zeros(3), np.eye(3)
ZERO3.flags.writeable = EYE3.flags.writeable = False


def number(source: str, text: str | None, what: str, **item: str) -> float:
    """A finite number as urdfdom reads it, else a :class:`~ctc.exceptions.RobotFileError` naming ``what``.

    Args:
        source: how messages name the document.
        text: the attribute's text (None: missing).
        what: the item, e.g. "link 'l2' mass".
        item: ``link=`` or ``joint=`` for the error's fields.
    """
    if text is None:
        raise RobotFileError(f"{what}: missing", path=source, **item)
    if _NUMBER.fullmatch(text):  # the usual case, quickly
        value = float(text)
        if math.isfinite(value):
            return value
    body = text.lstrip(_CXX_SPACE)
    if _NUMBER.fullmatch(body) and math.isfinite(float(body)):
        return float(body)
    odd = next((ch for ch in text if not ch.isascii()), None)
    if odd is not None:
        name = unicodedata.name(odd, "character").lower()
        raise RobotFileError(
            f"{what}: {text!r} holds a {name} (U+{ord(odd):04X}): Pinocchio's URDF parser (urdfdom) cannot read "
            "the number; use plain ASCII digits",
            path=source,
            **item,
        )
    stripped = body.rstrip(_CXX_SPACE)
    if stripped != body and _NUMBER.fullmatch(stripped):
        then = "drop the link's whole <inertial> without an error" if "link" in item else "refuse the file"
        raise RobotFileError(
            f"{what}: {text!r} has a blank after the number: Pinocchio's URDF parser (urdfdom) cannot read it "
            f"and would {then}; write {stripped!r}",
            path=source,
            **item,
        )
    raise RobotFileError(f"{what}: expected a finite number, got {text!r}", path=source, **item)


def vector(source: str, el: etree._Element | None, attr: str, default: str, what: str, **item: str) -> np.ndarray:
    """A 3-vector attribute, split at spaces as urdfdom splits it, shape (3,); read-only.

    Tabs and line breaks are refused by :func:`check_vector_separators` first.
    """
    text = default if el is None else el.get(attr, default)
    if text == "0 0 0":
        return ZERO3
    match = _VECTOR3.fullmatch(text)
    if match:  # the usual case, quickly
        values = (float(match[1]), float(match[4]), float(match[7]))
        if all(map(math.isfinite, values)):
            return np.array(values)
    parts = [p for p in text.split(" ") if p]
    if len(parts) != 3:
        raise RobotFileError(f"{what} {attr}: expected 3 numbers, got {text!r}", path=source, **item)
    return np.array([number(source, p, f"{what} {attr}", **item) for p in parts])


def check_vector_separators(source: str, restored: Sequence[tuple[etree._Element, str]]) -> None:
    """Refuse a tab or line break in any vector attribute urdfdom reads (visuals and collisions too).

    Only attribute values given back raw by :func:`ctc.urdf.document.read_document` can
    hold one (XML normalization turns the others into blanks). The message names the
    link or joint holding it, the element, the attribute and its line.
    """
    for el, attr in restored:
        text = el.get(attr)
        if attr in _VECTOR_ATTRS and text is not None and _SEPARATORS.search(text):
            owner = next((a for a in el.iterancestors() if a.tag in ("link", "joint")), None)
            item = {} if owner is None else {str(owner.tag): owner.get("name", "")}
            where = "" if owner is None else f"{owner.tag!s} {owner.get('name')!r} "
            sep = "a tab" if "\t" in text else "a line break"
            raise RobotFileError(
                f"{where}<{el.tag!s}> {attr} (line {el.sourceline}): {text!r} separates numbers with {sep}: "
                "Pinocchio's URDF parser (urdfdom) splits at spaces only and would refuse the file; use single spaces",
                path=source,
                **item,
            )


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll), shape (3, 3)."""
    if rpy is ZERO3:
        return EYE3
    roll, pitch, yaw = (float(x) for x in rpy)
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation(axis: Sequence[float] | np.ndarray, angle: float) -> np.ndarray:
    """Rotation about a unit axis (Rodrigues), shape (3, 3)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)
