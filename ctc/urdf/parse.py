"""A URDF document read into a small tree of our own, with lxml, independent of Pinocchio.

:func:`parse_urdf` refuses with a :class:`~ctc.exceptions.RobotFileError` naming the
file and the item what cannot be read item by item: XML syntax, the root element,
names, joint types and ends, numbers, vectors, joint axes and limits, and each
link's ``<inertial>`` (mass ≥ 0, a physically valid inertia). The checks on the
whole tree (:mod:`ctc.urdf.validation`) and on M(q) (:mod:`ctc.urdf.mass_matrix`)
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
MOVABLE = ("revolute", "continuous", "prismatic")
_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


@dataclass(frozen=True)
class Inertial:
    """A link's ``<inertial>``: mass [kg], centre of mass and inertia about it."""

    mass: float
    com: np.ndarray  # (3,) in the link frame [m]
    rot: np.ndarray  # (3, 3) inertial frame in the link frame
    inertia: np.ndarray  # (3, 3) about the COM, in the inertial frame [kg m²]


@dataclass(frozen=True)
class Joint:
    """A ``<joint>``: its type, the links it joins, its origin and axis."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray  # (3,) [m]
    rot: np.ndarray  # (3, 3)
    axis: np.ndarray  # (3,) unit vector in the joint frame


@dataclass
class Urdf:
    """The document as ctc read it: links (with their inertial, if any), mesh files, joints, locked joints, root."""

    source: str
    links: dict[str, Inertial | None]
    meshes: list[tuple[str, str]]  # (link, filename)
    joints: list[Joint]
    lock: frozenset[str]
    root: str = ""


def file_error(
    urdf_or_source: Urdf | str, message: str, *, link: str | None = None, joint: str | None = None
) -> RobotFileError:
    """The error to raise for ``message`` about a document (or a source name), with the link or joint named."""
    source = urdf_or_source if isinstance(urdf_or_source, str) else urdf_or_source.source
    return RobotFileError(message, path=source, link=link, joint=joint)


def parse_urdf(text: str | bytes, source: str, lock: frozenset[str] = frozenset()) -> Urdf:
    """Read a URDF document and check each item (names, numbers, inertials, joints, limits).

    Args:
        text: the document.
        source: how messages name it (a file path).
        lock: joints that will be locked (treated as fixed by the M(q) checks).

    Raises:
        RobotFileError: the first item that is invalid, named.
    """
    data = text.encode("utf-8") if isinstance(text, str) else text
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as err:
        line, col = err.position
        msg = re.sub(r", line \d+, column \d+$", "", err.msg)  # libxml2 ends it with the place: say it once
        raise file_error(source, f"not XML: {msg} (line {line}, column {col})") from err
    except ValueError as err:  # e.g. bytes in no known encoding
        raise file_error(source, f"not XML: {err}") from err
    default_ns = root.nsmap.get(None)
    if default_ns:  # urdfdom ignores a default namespace; prefixed elements (xacro:...) stay foreign
        for el in root.iter(f"{{{default_ns}}}*"):
            el.tag = etree.QName(el).localname
    if root.tag != "robot":
        raise file_error(source, f"expected a <robot> root element, got <{root.tag!s}>")
    if not root.get("name"):
        raise file_error(source, "the <robot> element needs a name attribute")
    urdf = Urdf(source, {}, [], [], lock)
    for el in root.iterchildren("link"):
        name = _name(urdf, el, "link")
        if name in urdf.links:
            raise file_error(urdf, f"link {name!r} is defined twice", link=name)
        inertial = el.find("inertial")
        urdf.links[name] = None if inertial is None else _inertial(urdf, inertial, name)
        for mesh in el.iterfind("visual/geometry/mesh"):
            filename = mesh.get("filename")
            if not filename:
                raise file_error(urdf, f"link {name!r}: <mesh> without a filename attribute", link=name)
            urdf.meshes.append((name, filename))
    names: set[str] = set()
    for el in root.iterchildren("joint"):
        joint = _joint(urdf, el)
        if joint.name in names:
            raise file_error(urdf, f"joint {joint.name!r} is defined twice", joint=joint.name)
        names.add(joint.name)
        urdf.joints.append(joint)
    return urdf


def _name(urdf: Urdf, el: etree._Element, what: str) -> str:
    name = el.get("name")
    if not name:
        raise file_error(urdf, f"a <{what}> without a name attribute (line {el.sourceline})")
    return name


def _number(urdf: Urdf, text: str | None, what: str, **item: str) -> float:
    if text is None:
        raise file_error(urdf, f"{what}: missing", **item)
    if not _NUMBER.fullmatch(text.strip()) or not math.isfinite(float(text)):
        raise file_error(urdf, f"{what}: expected a finite number, got {text!r}", **item)
    return float(text)


def _vector(urdf: Urdf, el: etree._Element | None, attr: str, default: str, what: str, **item: str) -> np.ndarray:
    text = default if el is None else el.get(attr, default)
    parts = text.split()
    if len(parts) != 3:
        raise file_error(urdf, f"{what} {attr}: expected 3 numbers, got {text!r}", **item)
    return np.array([_number(urdf, p, f"{what} {attr}", **item) for p in parts])


def _rpy(rpy: np.ndarray) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll), shape (3, 3)."""
    return rotation([0.0, 0.0, 1.0], rpy[2]) @ rotation([0.0, 1.0, 0.0], rpy[1]) @ rotation([1.0, 0.0, 0.0], rpy[0])


def rotation(axis: Sequence[float] | np.ndarray, angle: float) -> np.ndarray:
    """Rotation about a unit axis (Rodrigues), shape (3, 3)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def _origin(urdf: Urdf, el: etree._Element, what: str, **item: str) -> tuple[np.ndarray, np.ndarray]:
    origin = el.find("origin")
    xyz = _vector(urdf, origin, "xyz", "0 0 0", f"{what} <origin>", **item)
    rpy = _vector(urdf, origin, "rpy", "0 0 0", f"{what} <origin>", **item)
    return xyz, _rpy(rpy)


def _inertial(urdf: Urdf, el: etree._Element, link: str) -> Inertial:
    what = f"link {link!r}"
    mass_el, inertia_el = el.find("mass"), el.find("inertia")
    if mass_el is None or mass_el.get("value") is None:
        raise file_error(urdf, f"{what}: <inertial> needs <mass value=...>", link=link)
    if inertia_el is None:
        raise file_error(urdf, f"{what}: <inertial> needs <inertia {' '.join(_INERTIA_KEYS)}>", link=link)
    mass = _number(urdf, mass_el.get("value"), f"{what} mass", link=link)
    missing = [k for k in _INERTIA_KEYS if inertia_el.get(k) is None]
    if missing:
        raise file_error(urdf, f"{what}: <inertia> misses {', '.join(missing)}", link=link)
    ixx, ixy, ixz, iyy, iyz, izz = (_number(urdf, inertia_el.get(k), f"{what} {k}", link=link) for k in _INERTIA_KEYS)
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])  # (3, 3) about the COM
    _check_inertia(urdf, link, mass, inertia)
    com, rot = _origin(urdf, el, f"{what} <inertial>", link=link)
    return Inertial(mass, com, rot, inertia)


def _check_inertia(urdf: Urdf, link: str, mass: float, inertia: np.ndarray) -> None:
    what = f"link {link!r}"
    if mass < 0:
        raise file_error(urdf, f"{what}: mass must be ≥ 0 kg, got {mass!r}", link=link)
    with np.errstate(all="ignore"):
        moments = np.linalg.eigvalsh(inertia)  # ascending
    if not np.all(np.isfinite(moments)):
        raise file_error(urdf, f"{what}: inertia too large to handle: {inertia.tolist()}", link=link)
    scale = float(np.max(np.abs(moments)))
    tol = INERTIA_RTOL * scale + INERTIA_ATOL
    if mass == 0 and scale > INERTIA_ATOL:
        raise file_error(
            urdf, f"{what}: mass is 0 kg but the inertia is not zero (principal moments {moments})", link=link
        )
    if moments[0] < -tol:
        raise file_error(
            urdf, f"{what}: inertia is not positive semi-definite (principal moments {moments} kg m²)", link=link
        )
    a, b, c = moments  # ascending, so a + b ≥ c is the only triangle inequality that can fail
    if a + b < c - tol:
        raise file_error(
            urdf,
            f"{what}: principal moments {moments} kg m² break the triangle inequality "
            f"({a:.6g} + {b:.6g} < {c:.6g}); no rigid body has this inertia",
            link=link,
        )


def _joint(urdf: Urdf, el: etree._Element) -> Joint:
    name = _name(urdf, el, "joint")
    what = f"joint {name!r}"
    kind = el.get("type")
    if kind is None:
        raise file_error(
            urdf, f"{what}: missing type attribute (expected one of {', '.join(_JOINT_TYPES)})", joint=name
        )
    if kind not in _JOINT_TYPES:
        raise file_error(urdf, f"{what}: unknown type {kind!r} (expected one of {', '.join(_JOINT_TYPES)})", joint=name)
    if kind in ("floating", "planar"):
        raise file_error(urdf, f"{what} is {kind}: ctc controls fixed-base manipulators only", joint=name)
    ends: dict[str, str] = {}
    for end in ("parent", "child"):
        end_el = el.find(end)
        link = None if end_el is None else end_el.get("link")
        if not link:
            raise file_error(urdf, f"{what}: needs <{end} link=...>", joint=name)
        ends[end] = link
    xyz, rot = _origin(urdf, el, what, joint=name)
    axis = _vector(urdf, el.find("axis"), "xyz", "1 0 0", f"{what} <axis>", joint=name)
    norm = float(np.linalg.norm(axis))
    if kind in MOVABLE and not norm > 0:
        raise file_error(urdf, f"{what}: <axis xyz> must not be zero, got {axis.tolist()}", joint=name)
    _check_limits(urdf, el.find("limit"), kind, name)
    return Joint(name, kind, ends["parent"], ends["child"], xyz, rot, axis / (norm or 1.0))


def _check_limits(urdf: Urdf, el: etree._Element | None, kind: str, joint: str) -> None:
    """Revolute and prismatic joints need ``<limit effort velocity>``; every given limit must be a finite number."""
    needed = ("effort", "velocity") if kind in ("revolute", "prismatic") else ()
    if el is None:
        if needed:
            raise file_error(
                urdf, f"joint {joint!r}: a {kind} joint needs <limit effort=... velocity=...>", joint=joint
            )
        return
    for key in ("effort", "velocity", "lower", "upper"):
        text = el.get(key)
        if text is not None or key in needed:
            _number(urdf, text, f"joint {joint!r} <limit> {key}", joint=joint)


# ---------------------------------------------------------------- queries on the tree


def movable_joints(urdf: Urdf) -> list[Joint]:
    """The joints that M(q) has a row for: movable and not locked, in file order."""
    return [j for j in urdf.joints if j.kind in MOVABLE and j.name not in urdf.lock]


def child_joints(urdf: Urdf, link: str) -> list[Joint]:
    """The joints whose parent is ``link``, in file order."""
    return [j for j in urdf.joints if j.parent == link]


def links_below(urdf: Urdf, link: str) -> list[str]:
    """``link`` and every link reachable from it through joints, depth first."""
    links, seen, stack = [], {link}, [link]
    while stack:
        name = stack.pop()
        links.append(name)
        for j in child_joints(urdf, name):
            if j.child not in seen:
                seen.add(j.child)
                stack.append(j.child)
    return links
