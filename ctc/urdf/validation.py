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
Paths are resolved by :func:`ctc.urdf.meshes.resolve_mesh` (as Pinocchio does) in the
URDF's folder and ``package_dirs``. Collision meshes are not checked (ctc does
not use them).

The file is read by :mod:`ctc.urdf.parse` (which makes the item checks) and M(q)
checked by :mod:`ctc.urdf.mass_matrix`, the tree by :mod:`ctc.urdf.tree`; this module is the entry point.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ctc.exceptions import RobotFileError
from ctc.urdf.mass_matrix import check_mass_matrix
from ctc.urdf.meshes import resolve_mesh
from ctc.urdf.parse import parse_urdf
from ctc.urdf.tree import check_tree


def validate_urdf_file(
    path: Path | str, *, package_dirs: Sequence[str | os.PathLike[str]] = (), lock: Sequence[str] = ()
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
    package_dirs: Sequence[str | os.PathLike[str]] = (),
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
    urdf = parse_urdf(text, source, frozenset(lock))
    check_tree(urdf)
    warnings = check_mass_matrix(urdf)
    dirs = ([Path(base_dir)] if base_dir is not None else []) + [Path(d) for d in package_dirs]
    for link, filename in urdf.meshes:
        if resolve_mesh(filename, dirs) is None:
            warnings.append(f"{source}: link {link!r}: mesh {filename!r} not found; its visuals will be skipped")
    return warnings
