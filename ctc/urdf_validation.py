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

The file is read by :mod:`ctc.urdf_parse` (which makes the item checks) and M(q)
checked by :mod:`ctc.urdf_mass_matrix`; this module checks the tree and is the entry
point. Their constants and the M(q) helpers are importable from here as well.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ctc.exceptions import RobotFileError
from ctc.meshes import resolve_mesh as resolve_mesh
from ctc.urdf_mass_matrix import MASS_MATRIX_RTOL as MASS_MATRIX_RTOL
from ctc.urdf_mass_matrix import _check_mass_matrix
from ctc.urdf_mass_matrix import _configurations as _configurations
from ctc.urdf_mass_matrix import _mass_matrix as _mass_matrix
from ctc.urdf_parse import _MOVABLE, _err, _links_below, _movable, _parse, _Urdf
from ctc.urdf_parse import INERTIA_ATOL as INERTIA_ATOL
from ctc.urdf_parse import INERTIA_RTOL as INERTIA_RTOL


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


# ---------------------------------------------------------------- the tree


def _parent_joints(urdf: _Urdf) -> dict[str, str]:
    """Child link -> its parent joint; refuses a joint end that is no link, and a link with two parents."""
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
    return parent_of


def _check_tree(urdf: _Urdf) -> None:
    """Refuse links that are not one tree, or no movable joint left; sets ``urdf.root``."""
    parent_of = _parent_joints(urdf)
    roots = [name for name in urdf.links if name not in parent_of]
    if not urdf.links:
        raise _err(urdf, "the robot has no <link> element")
    if not roots:
        raise _err(urdf, "no root link: every link has a parent joint (the joints form a cycle)")
    if len(roots) > 1:
        raise _err(urdf, f"expected one tree, got {len(roots)} root links: {', '.join(roots[:5])}", link=roots[1])
    urdf.root = roots[0]
    reached = set(_links_below(urdf, urdf.root))
    lost = [name for name in urdf.links if name not in reached]
    if lost:
        raise _err(urdf, f"links not connected to root {urdf.root!r} (a cycle): {', '.join(lost[:5])}", link=lost[0])
    if not any(j.kind in _MOVABLE for j in urdf.joints):
        raise _err(urdf, "the robot has no movable joint (all joints are fixed)")
    if not _movable(urdf):
        raise _err(urdf, f"no movable joint is left after locking {', '.join(sorted(urdf.lock))}")
