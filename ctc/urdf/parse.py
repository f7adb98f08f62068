"""A URDF document read into a small tree of our own, with lxml, independent of Pinocchio.

:func:`parse_urdf` refuses with a :class:`~ctc.exceptions.RobotFileError` naming the
file and the item what cannot be read item by item: the document itself
(:mod:`ctc.urdf.document`), the root element, names, joint types and ends, numbers
(as urdfdom reads them), vectors, joint axes, limits and mimics, and each link's
``<inertial>``. Whether an inertial is one a rigid body can have is recorded, not
refused, here (:attr:`Urdf.problems`): a link welded to the root never moves, and
:mod:`ctc.urdf.validation` only warns about it. The checks on the whole tree
(:mod:`ctc.urdf.tree`) and on M(q) (:mod:`ctc.urdf.mass_matrix`) work on its result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from lxml import etree

from ctc.exceptions import RobotFileError
from ctc.urdf.document import read_document
from ctc.urdf.inertia import BALANCE_RTOL, balanced_moments, inertia_problem
from ctc.urdf.numbers import check_vector_separators, number, rpy_matrix, vector

_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
MOVABLE = ("revolute", "continuous", "prismatic")
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: Joint limits beyond this magnitude [rad or m] are refused: no motion can be planned with them.
POSITION_LIMIT_MAX = 1e6
#: Positive speed limits below this [rad/s or m/s] are refused (0 means "none given").
VELOCITY_LIMIT_MIN = 1e-6


@dataclass(frozen=True)
class Inertial:
    """A link's ``<inertial>``: mass [kg], centre of mass and inertia about it."""

    mass: float
    com: np.ndarray  # (3,) in the link frame [m]
    rot: np.ndarray  # (3, 3) inertial frame in the link frame
    inertia: np.ndarray  # (3, 3) about the COM, in the inertial frame [kg m²]


@dataclass(frozen=True)
class Limit:
    """A ``<limit>`` as urdfdom fills it: lower and upper default to 0 [rad or m]; effort [N m or N], velocity."""

    lower: float
    upper: float
    effort: float
    velocity: float


@dataclass(frozen=True)
class Mimic:
    """A ``<mimic>``: q = multiplier · q_joint + offset."""

    joint: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class Joint:
    """A ``<joint>``: its type, the links it joins, its origin, axis, limit and mimic."""

    name: str
    kind: str
    parent: str
    child: str
    xyz: np.ndarray  # (3,) [m]
    rot: np.ndarray  # (3, 3)
    axis: np.ndarray  # (3,) unit vector in the joint frame
    limit: Limit | None = None
    mimic: Mimic | None = None
    damping: float = 0.0  # <dynamics damping> [N m s/rad or N s/m]
    friction: float = 0.0  # <dynamics friction> [N m or N]


@dataclass
class Urdf:
    """The document as ctc read it.

    Attributes:
        source: how messages name it.
        links: link name -> its inertial (None without one), in file order.
        meshes: (link, filename) of the visual meshes.
        joints: the joints, in file order.
        lock: joints that will be locked (treated as fixed by the M(q) checks).
        root: the root link (set by :func:`ctc.urdf.tree.check_tree`).
        children: link -> the joints whose parent it is, in file order.
        problems: link -> why its inertial is no rigid body's (see the module docstring).
        notes: what reading changed, one line each (inertias balanced).
        element: the ``<robot>`` element (with balanced inertias written in), for Pinocchio.
    """

    source: str
    links: dict[str, Inertial | None]
    meshes: list[tuple[str, str]]
    joints: list[Joint]
    lock: frozenset[str]
    root: str = ""
    children: dict[str, list[Joint]] = field(default_factory=dict)
    problems: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    element: etree._Element | None = field(default=None, repr=False)


def file_error(
    urdf_or_source: Urdf | str, message: str, *, link: str | None = None, joint: str | None = None
) -> RobotFileError:
    """The error to raise for ``message`` about a document (or a source name), with the link or joint named."""
    source = urdf_or_source if isinstance(urdf_or_source, str) else urdf_or_source.source
    return RobotFileError(message, path=source, link=link, joint=joint)


def parse_urdf(
    text: str | bytes,
    source: str,
    lock: frozenset[str] = frozenset(),
    *,
    mimic: bool = True,
    balance_inertia: bool = False,
) -> Urdf:
    """Read a URDF document and check each item (names, numbers, inertials, joints, limits, mimics).

    Args:
        text: the document.
        source: how messages name it (a file path).
        lock: joints that will be locked (treated as fixed by the M(q) checks).
        mimic: read ``<mimic>`` elements (as ``load_robot(mimic=True)`` builds them); else ignore them.
        balance_inertia: nudge principal moments that miss the triangle inequality by at
            most :data:`~ctc.urdf.inertia.BALANCE_RTOL` (see :mod:`ctc.urdf.inertia`), with a note.

    Raises:
        RobotFileError: the first item that is invalid, named.
    """
    data = text.encode("utf-8") if isinstance(text, str) else text
    root, restored = read_document(data, source)
    default_ns = root.nsmap.get(None)
    if default_ns:  # urdfdom ignores a default namespace; prefixed elements (xacro:...) stay foreign
        for el in root.iter(f"{{{default_ns}}}*"):
            el.tag = etree.QName(el).localname
    if root.tag != "robot":
        raise file_error(source, f"expected a <robot> root element, got <{root.tag!s}>")
    if not root.get("name"):
        raise file_error(source, "the <robot> element needs a name attribute")
    urdf = Urdf(source, {}, [], [], lock, element=root)
    check_vector_separators(source, restored)
    for el in root.iterchildren("link"):
        _link(urdf, el, balance_inertia)
    names: set[str] = set()
    for el in root.iterchildren("joint"):
        joint = _joint(urdf, el, mimic)
        if joint.name in names:
            raise file_error(urdf, f"joint {joint.name!r} is defined twice", joint=joint.name)
        names.add(joint.name)
        urdf.joints.append(joint)
        urdf.children.setdefault(joint.parent, []).append(joint)
    return urdf


def _link(urdf: Urdf, el: etree._Element, balance_inertia: bool) -> None:
    name = _name(urdf, el, "link")
    if name in urdf.links:
        raise file_error(urdf, f"link {name!r} is defined twice", link=name)
    inertial = el.find("inertial")
    urdf.links[name] = None if inertial is None else _inertial(urdf, inertial, name, balance_inertia)
    for mesh in el.iterfind("visual/geometry/mesh"):
        filename = mesh.get("filename")
        if not filename:
            raise file_error(urdf, f"link {name!r}: <mesh> without a filename attribute", link=name)
        urdf.meshes.append((name, filename))


def _name(urdf: Urdf, el: etree._Element, what: str) -> str:
    name = el.get("name")
    if not name:
        raise file_error(urdf, f"a <{what}> without a name attribute (line {el.sourceline})")
    return name


def _origin(urdf: Urdf, el: etree._Element, what: str, **item: str) -> tuple[np.ndarray, np.ndarray]:
    origin = el.find("origin")
    xyz = vector(urdf.source, origin, "xyz", "0 0 0", f"{what} <origin>", **item)
    rpy = vector(urdf.source, origin, "rpy", "0 0 0", f"{what} <origin>", **item)
    return xyz, rpy_matrix(rpy)


def _inertial(urdf: Urdf, el: etree._Element, link: str, balance_inertia: bool) -> Inertial:
    what = f"link {link!r}"
    mass_el, inertia_el = el.find("mass"), el.find("inertia")
    if mass_el is None or mass_el.get("value") is None:
        raise file_error(urdf, f"{what}: <inertial> needs <mass value=...>", link=link)
    if inertia_el is None:
        raise file_error(urdf, f"{what}: <inertial> needs <inertia {' '.join(_INERTIA_KEYS)}>", link=link)
    mass = number(urdf.source, mass_el.get("value"), f"{what} mass", link=link)
    missing = [k for k in _INERTIA_KEYS if inertia_el.get(k) is None]
    if missing:
        raise file_error(urdf, f"{what}: <inertia> misses {', '.join(missing)}", link=link)
    ixx, ixy, ixz, iyy, iyz, izz = (
        number(urdf.source, inertia_el.get(k), f"{what} {k}", link=link) for k in _INERTIA_KEYS
    )
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])  # (3, 3) about the COM
    com, rot = _origin(urdf, el, f"{what} <inertial>", link=link)
    problem = inertia_problem(mass, inertia)
    if problem is not None and balance_inertia and mass > 0 and "triangle" in problem:
        balanced = balanced_moments(inertia)
        if balanced is not None:
            inertia = _write_balanced(urdf, inertia_el, link, inertia, *balanced)
            problem = inertia_problem(mass, inertia)
    if problem is not None:
        urdf.problems[link] = problem
    return Inertial(mass, com, rot, inertia)


def _write_balanced(
    urdf: Urdf, el: etree._Element, link: str, old: np.ndarray, new: np.ndarray, miss: float
) -> np.ndarray:
    """Write a balanced inertia into the ``<inertia>`` element (Pinocchio reads that text) and note it."""
    for key, (i, j) in zip(_INERTIA_KEYS, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)), strict=True):
        el.set(key, repr(float(new[i, j])))
    before, after = np.linalg.eigvalsh(old), np.linalg.eigvalsh(new)
    urdf.notes.append(
        f"{urdf.source}: link {link!r}: principal moments {before} kg m² missed the triangle inequality by "
        f"{miss:.2%} (≤ {BALANCE_RTOL:.0%}): balanced to {after} kg m² (--balance-inertia)"
    )
    return new


def _joint(urdf: Urdf, el: etree._Element, mimic: bool) -> Joint:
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
    axis = vector(urdf.source, el.find("axis"), "xyz", "1 0 0", f"{what} <axis>", joint=name)
    norm = math.hypot(*axis)
    if kind in MOVABLE and not norm > 0:
        raise file_error(urdf, f"{what}: <axis xyz> must not be zero, got {axis.tolist()}", joint=name)
    limit = _limit(urdf, el.find("limit"), kind, name)
    mimic_of = _mimic(urdf, el.find("mimic"), name) if mimic and kind in MOVABLE else None
    damping, friction = _dynamics(urdf, el.find("dynamics"), name)
    unit_axis = axis / (norm or 1.0)
    return Joint(name, kind, ends["parent"], ends["child"], xyz, rot, unit_axis, limit, mimic_of, damping, friction)


def _dynamics(urdf: Urdf, el: etree._Element | None, joint: str) -> tuple[float, float]:
    """``<dynamics damping friction>``, each ≥ 0 (default 0)."""
    if el is None:
        return 0.0, 0.0
    values = []
    for key in ("damping", "friction"):
        value = number(urdf.source, el.get(key, "0"), f"joint {joint!r} <dynamics> {key}", joint=joint)
        if value < 0:
            raise file_error(urdf, f"joint {joint!r} <dynamics> {key} must be ≥ 0, got {value!r}", joint=joint)
        values.append(value)
    return values[0], values[1]


def _limit(urdf: Urdf, el: etree._Element | None, kind: str, joint: str) -> Limit | None:
    """A ``<limit>``: revolute and prismatic joints need one; any has effort and velocity (urdfdom needs both).

    Limits must be finite, effort and velocity ≥ 0, positions within ±:data:`POSITION_LIMIT_MAX`,
    and a positive velocity at least :data:`VELOCITY_LIMIT_MIN`.
    """
    if el is None:
        if kind in ("revolute", "prismatic"):
            raise file_error(
                urdf, f"joint {joint!r}: a {kind} joint needs <limit effort=... velocity=...>", joint=joint
            )
        return None
    what = f"joint {joint!r} <limit>"
    values = {}
    for key in ("effort", "velocity", "lower", "upper"):
        text = el.get(key)
        if text is not None or key in ("effort", "velocity"):
            values[key] = number(urdf.source, text, f"{what} {key}", joint=joint)
    for key in ("effort", "velocity"):
        if values[key] < 0:
            raise file_error(urdf, f"{what} {key} must be ≥ 0 (0: none given), got {values[key]!r}", joint=joint)
    if 0 < values["velocity"] < VELOCITY_LIMIT_MIN:
        raise file_error(
            urdf,
            f"{what} velocity {values['velocity']!r} is below {VELOCITY_LIMIT_MIN:g}: no motion could be planned "
            "within it (give the joint's real speed limit, or 0 for none)",
            joint=joint,
        )
    for key in ("lower", "upper"):
        if abs(values.get(key, 0.0)) > POSITION_LIMIT_MAX:
            raise file_error(
                urdf,
                f"{what} {key} {values[key]!r} is beyond ±{POSITION_LIMIT_MAX:g}: no motion could be planned "
                "with it (leave lower and upper out, or make the joint continuous, for no position limit)",
                joint=joint,
            )
    return Limit(values.get("lower", 0.0), values.get("upper", 0.0), values["effort"], values["velocity"])


def _mimic(urdf: Urdf, el: etree._Element | None, joint: str) -> Mimic | None:
    if el is None:
        return None
    target = el.get("joint")
    if not target:
        raise file_error(urdf, f"joint {joint!r}: <mimic> needs a joint attribute", joint=joint)
    what = f"joint {joint!r} <mimic>"
    multiplier = number(urdf.source, el.get("multiplier", "1"), f"{what} multiplier", joint=joint)
    offset = number(urdf.source, el.get("offset", "0"), f"{what} offset", joint=joint)
    return Mimic(target, multiplier, offset)


# ---------------------------------------------------------------- queries on the tree


def movable_joints(urdf: Urdf) -> list[Joint]:
    """The joints that M(q) has a row for: movable, not locked and no mimic, in file order."""
    return [j for j in urdf.joints if j.kind in MOVABLE and j.name not in urdf.lock and j.mimic is None]


def child_joints(urdf: Urdf, link: str) -> list[Joint]:
    """The joints whose parent is ``link``, in file order."""
    return urdf.children.get(link, [])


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
