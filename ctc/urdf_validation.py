"""Checks of a URDF file before Pinocchio parses it.

Pinocchio's URDF parser (urdfdom) accepts much that makes no physical sense: an
``<inertial>`` it cannot read is dropped with a line on stderr (the link becomes
massless), a negative mass or a zero joint axis loads fine. This module reads the
file itself with lxml, independent of Pinocchio, and refuses with a
:class:`~ctc.exceptions.RobotFileError` that names the file and the item:

- a missing or unreadable file; text that is not XML (line and column given); XML
  whose root element is not ``<robot>``;
- a link or joint without a name, a duplicated name, a joint without ``type`` or
  of an unknown type, a ``<parent>``/``<child>`` without ``link``, a joint whose
  parent or child link does not exist;
- a tree that is not one tree: a link with two parent joints, no root or several
  roots, links not reachable from the root (a cycle);
- a floating or planar joint (ctc controls fixed-base manipulators), no movable
  joint at all, a revolute or prismatic joint without ``<limit effort velocity>``;
- numbers that are not finite decimals (``origin``, ``axis``, ``limit``, ``mass``,
  ``inertia``), vectors without 3 components, a zero joint axis;
- an ``<inertial>`` without ``<mass value>`` or ``<inertia ixx ixy ixz iyy iyz
  izz>``; a negative mass; zero mass with non-zero inertia; an inertia matrix
  (about the centre of mass, in the ``<inertial><origin>`` frame) that is not
  positive semi-definite or whose principal moments break the triangle
  inequality (relative tolerance :data:`INERTIA_RTOL`);
- a singular joint-space inertia matrix M(q): a movable joint whose subtree holds
  no mass and no inertia is named directly; otherwise M(q) is built from the
  file (our own kinematics, eq. (1)'s M as Σ Jᵀ diag(m I, I_c) J over links) at
  q = 0 and at three seeded random configurations, and refused if it is
  singular at all of them. A revolute joint whose subtree has mass but no
  inertia about the joint's axis (point masses on the axis) is caught this way
  and named; so are coaxial joints that move the same body. A non-zero
  analytic function of q vanishes only on a set of measure zero, so a matrix
  singular at the random samples is singular everywhere with probability 1;
  singular at q = 0 only gives a warning instead.

Mesh files are not an error: a visual ``<mesh filename>`` that cannot be resolved
gives a warning naming the link and the file (its visuals will be skipped).
Paths are resolved by :func:`ctc.meshes.resolve_mesh` (as Pinocchio does) in the
URDF's folder and ``package_dirs``. Collision meshes are not checked (ctc does
not use them).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree

from ctc.exceptions import RobotFileError
from ctc.meshes import resolve_mesh

#: Relative tolerance of the inertia checks (PSD and triangle inequality).
INERTIA_RTOL = 1e-9
#: Absolute floor of that tolerance [kg m²]: rounding noise such as 1e-20 in a zero matrix (1 g at 1 µm is 1e-15).
INERTIA_ATOL = 1e-15
#: M(q) counts as singular when λ_min(M) ≤ MASS_MATRIX_RTOL · λ_max(M).
MASS_MATRIX_RTOL = 1e-12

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


def validate_urdf_file(
    path: Path | str, *, package_dirs: Sequence[str | os.PathLike] = (), lock: Sequence[str] = ()
) -> list[str]:
    """Refuse a URDF file that Pinocchio would misread or that ctc cannot control.

    Args:
        path: the URDF file.
        package_dirs: folders searched for ``package://`` and relative mesh paths.
        lock: joints that will be locked at q = 0 (``load_robot(lock=...)``): the M(q)
            checks treat them as fixed. Names that are no joint are ignored here.

    Returns:
        warnings, one line each (unresolved meshes; M(q) singular at q = 0 only).

    Raises:
        RobotFileError: the file is missing, unreadable or invalid (see the module
            docstring); the message and the ``link``/``joint`` fields name the item.
    """
    path = Path(path)
    if path.is_dir():
        raise RobotFileError("is a folder, expected a URDF file", path=str(path))
    if not path.is_file():
        raise RobotFileError("no such file", path=str(path))
    try:
        data = path.read_bytes()
    except OSError as err:
        raise RobotFileError(f"cannot read it: {err.strerror}", path=str(path)) from err
    return validate_urdf_text(data, source=str(path), base_dir=path.parent, package_dirs=package_dirs, lock=lock)


def validate_urdf_text(
    text: str | bytes,
    source: str = "<string>",
    *,
    base_dir: Path | str | None = None,
    package_dirs: Sequence[str | os.PathLike] = (),
    lock: Sequence[str] = (),
) -> list[str]:
    """Like :func:`validate_urdf_file` for URDF text in memory.

    Args:
        text: the URDF document.
        source: how messages name it.
        base_dir: folder for relative mesh paths (none: only ``package_dirs``).
        package_dirs: folders searched for ``package://`` and relative mesh paths.
        lock: joints treated as fixed by the M(q) checks.

    Returns:
        the warnings.

    Raises:
        RobotFileError: the text is not a valid URDF of a fixed-base manipulator.
    """
    urdf = _parse(text, source, frozenset(lock))
    _check_tree(urdf)
    warnings = _check_mass_matrix(urdf)
    dirs = ([Path(base_dir)] if base_dir is not None else []) + [Path(d) for d in package_dirs]
    for link, filename in urdf.meshes:
        if resolve_mesh(filename, dirs) is None:
            warnings.append(f"{source}: link {link!r}: mesh {filename!r} not found; its visuals will be skipped")
    return warnings


# ---------------------------------------------------------------- parsing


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


# ---------------------------------------------------------------- the tree


def _check_tree(urdf: _Urdf) -> None:
    parent_of: dict[str, str] = {}
    for j in urdf.joints:
        for end in (j.parent, j.child):
            if end not in urdf.links:
                raise _err(
                    urdf, f"joint {j.name!r} refers to link {end!r}, which does not exist", joint=j.name, link=end
                )
        if j.child in parent_of:
            raise _err(
                urdf,
                f"link {j.child!r} has two parent joints: {parent_of[j.child]!r} and {j.name!r}",
                link=j.child,
                joint=j.name,
            )
        parent_of[j.child] = j.name
    roots = [name for name in urdf.links if name not in parent_of]
    if not urdf.links:
        raise _err(urdf, "the robot has no <link> element")
    if not roots:
        raise _err(urdf, "no root link: every link has a parent joint (the joints form a cycle)")
    if len(roots) > 1:
        raise _err(urdf, f"expected one tree, got {len(roots)} root links: {', '.join(roots[:5])}", link=roots[1])
    urdf.root = roots[0]
    reached = {urdf.root}
    stack = [urdf.root]
    while stack:
        link = stack.pop()
        for j in urdf.joints:
            if j.parent == link and j.child not in reached:
                reached.add(j.child)
                stack.append(j.child)
    lost = [name for name in urdf.links if name not in reached]
    if lost:
        raise _err(urdf, f"links not connected to root {urdf.root!r} (a cycle): {', '.join(lost[:5])}", link=lost[0])
    if not any(j.kind in _MOVABLE for j in urdf.joints):
        raise _err(urdf, "the robot has no movable joint (all joints are fixed)")
    if not _movable(urdf):
        raise _err(urdf, f"no movable joint is left after locking {', '.join(sorted(urdf.lock))}")


# ---------------------------------------------------------------- M(q)


def _movable(urdf: _Urdf) -> list[_Joint]:
    """The joints that M(q) has a row for: movable and not locked, in file order."""
    return [j for j in urdf.joints if j.kind in _MOVABLE and j.name not in urdf.lock]


def _subtree_links(urdf: _Urdf, joint: _Joint) -> list[str]:
    links, stack = [], [joint.child]
    while stack:
        link = stack.pop()
        links.append(link)
        stack.extend(j.child for j in urdf.joints if j.parent == link)
    return links


def _mass_matrix(urdf: _Urdf, q: dict[str, float]) -> np.ndarray:
    """Joint-space inertia matrix M(q), shape (nv, nv), joints in file order of :func:`_movable`.

    M = Σ_links m Jᵥᵀ Jᵥ + J_ωᵀ I_c J_ω, with Jᵥ the linear Jacobian of the link's COM
    and J_ω its angular Jacobian, both in the root frame; q: joint name -> [rad or m].
    """
    index = {j.name: k for k, j in enumerate(_movable(urdf))}
    nv = len(index)
    m_q = np.zeros((nv, nv))
    # (rotation, position, columns [(dof index, kind, axis, point on axis)]) per link
    stack = [(urdf.root, np.eye(3), np.zeros(3), [])]
    while stack:
        link, rot, pos, cols = stack.pop()
        inertial = urdf.links[link]
        if inertial is not None and cols:
            com = pos + rot @ inertial.com  # (3,)
            r_c = rot @ inertial.rot
            i_c = r_c @ inertial.inertia @ r_c.T  # (3, 3) about the COM, root frame
            j_v, j_w = np.zeros((3, nv)), np.zeros((3, nv))
            for k, kind, axis, point in cols:
                if kind == "prismatic":
                    j_v[:, k] = axis
                else:
                    j_w[:, k] = axis
                    j_v[:, k] = np.cross(axis, com - point)
            m_q += inertial.mass * (j_v.T @ j_v) + j_w.T @ i_c @ j_w
        for j in urdf.joints:
            if j.parent != link:
                continue
            r_j, p_j = rot @ j.rot, pos + rot @ j.xyz
            a = r_j @ j.axis  # (3,) joint axis in the root frame
            if j.name in index and j.kind == "prismatic":
                stack.append((j.child, r_j, p_j + a * q[j.name], [*cols, (index[j.name], j.kind, a, p_j)]))
            elif j.name in index:
                stack.append((j.child, r_j @ _rot(j.axis, q[j.name]), p_j, [*cols, (index[j.name], j.kind, a, p_j)]))
            else:
                stack.append((j.child, r_j, p_j, cols))
    return m_q


def _configurations(urdf: _Urdf) -> list[dict[str, float]]:
    """The configurations tried: q = 0 and three seeded random ones.

    Angles are drawn in [-π, π] and displacements in [-0.5, 0.5] m whatever the limits:
    an analytic function of q that vanishes on a set of positive measure vanishes
    everywhere, so points outside the limits decide "singular everywhere" as well.
    """
    rng = np.random.default_rng(7)
    movable = _movable(urdf)
    samples = [{j.name: 0.0 for j in movable}]
    for _ in range(3):
        samples.append(
            {
                j.name: float(rng.uniform(-0.5, 0.5) if j.kind == "prismatic" else rng.uniform(-math.pi, math.pi))
                for j in movable
            }
        )
    return samples


def _is_singular(m_q: np.ndarray) -> tuple[bool, np.ndarray]:
    values, vectors = np.linalg.eigh(m_q)
    return bool(values[0] <= MASS_MATRIX_RTOL * max(values[-1], 0.0)), vectors[:, 0]


def _spectra(urdf: _Urdf) -> list[tuple[bool, np.ndarray]]:
    out = []
    with np.errstate(all="ignore"):
        for q in _configurations(urdf):
            m_q = _mass_matrix(urdf, q)
            if not np.all(np.isfinite(m_q)):
                raise _err(urdf, "masses, inertias or lengths too large: M(q) overflows")
            out.append(_is_singular(m_q))
    return out


def _check_mass_matrix(urdf: _Urdf) -> list[str]:
    """Refuse a singular M(q) (see the module docstring); warn when singular at q = 0 only."""
    for j in _movable(urdf):
        carried = [urdf.links[name] for name in _subtree_links(urdf, j)]
        if not any(c is not None and (c.mass > 0 or np.any(c.inertia)) for c in carried):
            raise _err(
                urdf,
                f"joint {j.name!r} moves no mass: no link after it has mass or inertia, so M(q) is singular "
                "(give those links an <inertial>, or lock the joint)",
                joint=j.name,
            )
    spectra = _spectra(urdf)
    if not all(singular for singular, _ in spectra):
        if spectra[0][0]:
            return [f"{urdf.source}: M(q) is singular at q = 0 (but not everywhere): avoid starting there"]
        return []
    null = np.abs(spectra[-1][1])
    movable = _movable(urdf)
    involved = [movable[k].name for k in np.flatnonzero(null > 0.1 * null.max())]
    if len(involved) == 1 and movable[int(np.argmax(null))].kind != "prismatic":
        message = (
            f"joint {involved[0]!r}: the links it moves have mass but no inertia about its axis "
            "(e.g. point masses on the axis), so M(q) is singular at every configuration tried"
        )
    else:
        message = (
            f"M(q) is singular at every configuration tried: joints {', '.join(involved)} "
            "move no inertia independently (e.g. coaxial joints)"
        )
    raise _err(urdf, message, joint=involved[0])
