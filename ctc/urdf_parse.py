"""A URDF document read into a small tree of our own, with lxml, independent of Pinocchio.

:func:`_parse` refuses with a :class:`~ctc.exceptions.RobotFileError` naming the
file and the item what cannot be read item by item: XML syntax, the root element,
names, joint types and ends, numbers, vectors, joint axes and limits, and each
link's ``<inertial>`` (mass ≥ 0, a physically valid inertia). The checks on the
whole tree (:mod:`ctc.urdf_validation`) and on M(q) (:mod:`ctc.urdf_mass_matrix`)
work on its result.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from lxml import etree

from ctc.exceptions import RobotFileError

#: Relative tolerance of the inertia checks (PSD and triangle inequality).
INERTIA_RTOL = 1e-9
#: Absolute floor of that tolerance [kg m²]: rounding noise such as 1e-20 in a zero matrix (1 g at 1 µm is 1e-15).
INERTIA_ATOL = 1e-15

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_MOVABLE = ("revolute", "continuous", "prismatic")
_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class _Inertial:
    mass: float
    com: np.ndarray  # (3,) in the link frame [m]
    rot: np.ndarray  # (3, 3) inertial frame in the link frame
    inertia: np.ndarray  # (3, 3) about the COM, in the inertial frame [kg m²]


@dataclass(frozen=True)
class _Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray  # (3,) [m]
    rot: np.ndarray  # (3, 3)
    axis: np.ndarray  # (3,) unit vector in the joint frame


@dataclass
class _Urdf:
    source: str
    links: dict[str, _Inertial | None]
    meshes: list[tuple[str, str]]  # (link, filename)
    joints: list[_Joint]
    lock: frozenset[str]
    root: str = ""


def _err(
    urdf_or_source: _Urdf | str, message: str, *, link: str | None = None, joint: str | None = None
) -> RobotFileError:
    source = urdf_or_source if isinstance(urdf_or_source, str) else urdf_or_source.source
    return RobotFileError(message, path=source, link=link, joint=joint)


def _parse(text: str | bytes, source: str, lock: frozenset[str] = frozenset()) -> _Urdf:
    data = text.encode("utf-8") if isinstance(text, str) else text
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as err:
        line, col = err.position
        msg = re.sub(r", line \d+, column \d+$", "", err.msg)  # libxml2 ends it with the place: say it once
        raise _err(source, f"not XML: {msg} (line {line}, column {col})") from err
    except ValueError as err:  # e.g. bytes in no known encoding
        raise _err(source, f"not XML: {err}") from err
    default_ns = root.nsmap.get(None)
    if default_ns:  # urdfdom ignores a default namespace; prefixed elements (xacro:...) stay foreign
        for el in root.iter(f"{{{default_ns}}}*"):
            el.tag = etree.QName(el).localname
    if root.tag != "robot":
        raise _err(source, f"expected a <robot> root element, got <{root.tag}>")
    if not root.get("name"):
        raise _err(source, "the <robot> element needs a name attribute")
    urdf = _Urdf(source, {}, [], [], lock)
    for el in root.iterchildren("link"):
        name = _name(urdf, el, "link")
        if name in urdf.links:
            raise _err(urdf, f"link {name!r} is defined twice", link=name)
        inertial = el.find("inertial")
        urdf.links[name] = None if inertial is None else _inertial(urdf, inertial, name)
        for mesh in el.iterfind("visual/geometry/mesh"):
            filename = mesh.get("filename")
            if not filename:
                raise _err(urdf, f"link {name!r}: <mesh> without a filename attribute", link=name)
            urdf.meshes.append((name, filename))
    names: set[str] = set()
    for el in root.iterchildren("joint"):
        joint = _joint(urdf, el)
        if joint.name in names:
            raise _err(urdf, f"joint {joint.name!r} is defined twice", joint=joint.name)
        names.add(joint.name)
        urdf.joints.append(joint)
    return urdf


def _name(urdf: _Urdf, el: etree._Element, what: str) -> str:
    name = el.get("name")
    if not name:
        raise _err(urdf, f"a <{what}> without a name attribute (line {el.sourceline})")
    return name


def _number(urdf: _Urdf, text: str | None, what: str, **item: str) -> float:
    if text is None:
        raise _err(urdf, f"{what}: missing", **item)
    if not _NUMBER.fullmatch(text.strip()) or not math.isfinite(float(text)):
        raise _err(urdf, f"{what}: expected a finite number, got {text!r}", **item)
    return float(text)


def _vector(urdf: _Urdf, el: etree._Element | None, attr: str, default: str, what: str, **item: str) -> np.ndarray:
    text = default if el is None else el.get(attr, default)
    parts = text.split()
    if len(parts) != 3:
        raise _err(urdf, f"{what} {attr}: expected 3 numbers, got {text!r}", **item)
    return np.array([_number(urdf, p, f"{what} {attr}", **item) for p in parts])


def _rpy(rpy: np.ndarray) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll), shape (3, 3)."""
    return _rot([0.0, 0.0, 1.0], rpy[2]) @ _rot([0.0, 1.0, 0.0], rpy[1]) @ _rot([1.0, 0.0, 0.0], rpy[0])


def _rot(axis: Sequence[float] | np.ndarray, angle: float) -> np.ndarray:
    """Rotation about a unit axis (Rodrigues), shape (3, 3)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _origin(urdf: _Urdf, el: etree._Element, what: str, **item: str) -> tuple[np.ndarray, np.ndarray]:
    origin = el.find("origin")
    xyz = _vector(urdf, origin, "xyz", "0 0 0", f"{what} <origin>", **item)
    rpy = _vector(urdf, origin, "rpy", "0 0 0", f"{what} <origin>", **item)
    return xyz, _rpy(rpy)


def _inertial(urdf: _Urdf, el: etree._Element, link: str) -> _Inertial:
    what = f"link {link!r}"
    mass_el, inertia_el = el.find("mass"), el.find("inertia")
    if mass_el is None or mass_el.get("value") is None:
        raise _err(urdf, f"{what}: <inertial> needs <mass value=...>", link=link)
    if inertia_el is None:
        raise _err(urdf, f"{what}: <inertial> needs <inertia {' '.join(_INERTIA_KEYS)}>", link=link)
    mass = _number(urdf, mass_el.get("value"), f"{what} mass", link=link)
    missing = [k for k in _INERTIA_KEYS if inertia_el.get(k) is None]
    if missing:
        raise _err(urdf, f"{what}: <inertia> misses {', '.join(missing)}", link=link)
    ixx, ixy, ixz, iyy, iyz, izz = (_number(urdf, inertia_el.get(k), f"{what} {k}", link=link) for k in _INERTIA_KEYS)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])  # (3, 3) about the COM
    _check_inertia(urdf, link, mass, inertia)
    com, rot = _origin(urdf, el, f"{what} <inertial>", link=link)
    return _Inertial(mass, com, rot, inertia)


def _check_inertia(urdf: _Urdf, link: str, mass: float, inertia: np.ndarray) -> None:
    what = f"link {link!r}"
    if mass < 0:
        raise _err(urdf, f"{what}: mass must be ≥ 0 kg, got {mass!r}", link=link)
    with np.errstate(all="ignore"):
        moments = np.linalg.eigvalsh(inertia)  # ascending
    if not np.all(np.isfinite(moments)):
        raise _err(urdf, f"{what}: inertia too large to handle: {inertia.tolist()}", link=link)
    scale = float(np.max(np.abs(moments)))
    tol = INERTIA_RTOL * scale + INERTIA_ATOL
    if mass == 0 and scale > INERTIA_ATOL:
        raise _err(urdf, f"{what}: mass is 0 kg but the inertia is not zero (principal moments {moments})", link=link)
    if moments[0] < -tol:
        raise _err(
            urdf, f"{what}: inertia is not positive semi-definite (principal moments {moments} kg m²)", link=link
        )
    a, b, c = moments  # ascending, so a + b ≥ c is the only triangle inequality that can fail
    if a + b < c - tol:
        raise _err(
            urdf,
            f"{what}: principal moments {moments} kg m² break the triangle inequality "
            f"({a:.6g} + {b:.6g} < {c:.6g}); no rigid body has this inertia",
            link=link,
        )


def _joint(urdf: _Urdf, el: etree._Element) -> _Joint:
    name = _name(urdf, el, "joint")
    what = f"joint {name!r}"
    kind = el.get("type")
    if kind is None:
        raise _err(urdf, f"{what}: missing type attribute (expected one of {', '.join(_JOINT_TYPES)})", joint=name)
    if kind not in _JOINT_TYPES:
        raise _err(urdf, f"{what}: unknown type {kind!r} (expected one of {', '.join(_JOINT_TYPES)})", joint=name)
    if kind in ("floating", "planar"):
        raise _err(urdf, f"{what} is {kind}: ctc controls fixed-base manipulators only", joint=name)
    ends = {}
    for end in ("parent", "child"):
        end_el = el.find(end)
        if end_el is None or not end_el.get("link"):
            raise _err(urdf, f"{what}: needs <{end} link=...>", joint=name)
        ends[end] = end_el.get("link")
    xyz, rot = _origin(urdf, el, what, joint=name)
    axis = _vector(urdf, el.find("axis"), "xyz", "1 0 0", f"{what} <axis>", joint=name)
    norm = float(np.linalg.norm(axis))
    if kind in _MOVABLE and not norm > 0:
        raise _err(urdf, f"{what}: <axis xyz> must not be zero, got {axis.tolist()}", joint=name)
    _check_limits(urdf, el.find("limit"), kind, name)
    return _Joint(name, kind, ends["parent"], ends["child"], xyz, rot, axis / (norm or 1.0))


def _check_limits(urdf: _Urdf, el: etree._Element | None, kind: str, joint: str) -> None:
    """Revolute and prismatic joints need ``<limit effort velocity>``; every given limit must be a finite number."""
    needed = ("effort", "velocity") if kind in ("revolute", "prismatic") else ()
    if el is None:
        if needed:
            raise _err(urdf, f"joint {joint!r}: a {kind} joint needs <limit effort=... velocity=...>", joint=joint)
        return
    for key in ("effort", "velocity", "lower", "upper"):
        text = el.get(key)
        if text is not None or key in needed:
            _number(urdf, text, f"joint {joint!r} <limit> {key}", joint=joint)


# ---------------------------------------------------------------- queries on the tree


def _movable(urdf: _Urdf) -> list[_Joint]:
    """The joints that M(q) has a row for: movable and not locked, in file order."""
    return [j for j in urdf.joints if j.kind in _MOVABLE and j.name not in urdf.lock]


def _children(urdf: _Urdf, link: str) -> list[_Joint]:
    """The joints whose parent is ``link``, in file order."""
    return [j for j in urdf.joints if j.parent == link]


def _links_below(urdf: _Urdf, link: str) -> list[str]:
    """``link`` and every link reachable from it through joints, depth first."""
    links, seen, stack = [], {link}, [link]
    while stack:
        name = stack.pop()
        links.append(name)
        for j in _children(urdf, name):
            if j.child not in seen:
                seen.add(j.child)
                stack.append(j.child)
    return links
