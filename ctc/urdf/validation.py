"""Checks of a URDF file before Pinocchio parses it.

Pinocchio's URDF parser (urdfdom) accepts much that makes no physical sense: an
``<inertial>`` it cannot read is dropped with a line on stderr (the link becomes
massless), a negative mass or a zero joint axis loads fine. This module reads the
file itself with lxml, independent of Pinocchio, and refuses with a
:class:`~ctc.exceptions.RobotFileError` that names the file and the item:

- a missing or unreadable file; text that is not XML (line and column given); XML
  whose root element is not ``<robot>``, or two root elements;
- what urdfdom would read otherwise than lxml (:mod:`ctc.urdf.document`,
  :mod:`ctc.urdf.numbers`): a ``<!DOCTYPE>`` (entities), an encoding other than
  UTF-8, a blank after a number or a non-ASCII character in one, a tab or line break
  between the numbers of a vector; a xacro file (with the command that expands it);
- a link or joint without a name, a duplicated name, a joint without ``type`` or
  of an unknown type, a ``<parent>``/``<child>`` without ``link``, a joint whose
  parent or child link does not exist;
- a tree that is not one tree: a link with two parent joints, no root or several
  roots, links not reachable from the root (a cycle); a tree deeper than
  :data:`~ctc.urdf.tree.MAX_TREE_DEPTH` joints (Pinocchio's parser would crash);
- a ``<mimic>`` of a joint that does not exist, of itself, of a fixed or mimic joint,
  of another configuration size, or of a joint Pinocchio builds after it;
- a floating or planar joint (ctc controls fixed-base manipulators), no movable
  joint at all, a revolute or prismatic joint without ``<limit effort velocity>``, a
  ``<limit>`` without both, a negative effort or velocity, a positive velocity below
  :data:`~ctc.urdf.parse.VELOCITY_LIMIT_MIN`, a position limit beyond
  ±:data:`~ctc.urdf.parse.POSITION_LIMIT_MAX`;
- numbers that are not finite decimals (``origin``, ``axis``, ``limit``, ``mass``,
  ``inertia``), vectors without 3 components, a zero joint axis;
- an ``<inertial>`` without ``<mass value>`` or ``<inertia ixx ixy ixz iyy iyz
  izz>``; a negative mass; zero mass with non-zero inertia; an inertia matrix
  (about the centre of mass, in the ``<inertial><origin>`` frame) that is not
  positive semi-definite or whose principal moments break the triangle
  inequality (relative tolerance :data:`~ctc.urdf.inertia.INERTIA_RTOL`). With
  ``balance_inertia=True`` moments that miss the inequality by at most
  :data:`~ctc.urdf.inertia.BALANCE_RTOL` are nudged instead (a warning each). The
  root link and the links welded to it by fixed joints never move: an invalid
  inertial there (e.g. pybullet's mass 0 with an inertia for a static base) is a
  warning, and ignored;
- a singular joint-space inertia matrix M(q): a movable joint whose subtree holds
  no mass and no inertia is named directly; otherwise M(q) is built from the
  file (our own kinematics, eq. (1)'s M as Σ Jᵀ diag(m I, I_c) J over links) at
  q = 0 and at three seeded random configurations, and refused if it is
  singular at all of them. A revolute joint whose subtree has mass but no
  inertia about the joint's axis (point masses on the axis) is caught this way
  and named, and so is one that moves too little (e.g. a 1e-12 kg placeholder)
  next to the rest; so are coaxial joints that move the same body. A non-zero
  analytic function of q vanishes only on a set of measure zero, so a matrix
  singular at the random samples is singular everywhere with probability 1;
  singular at q = 0 only gives a warning instead.

Mesh files are not an error: visual ``<mesh filename>`` paths that cannot be resolved
give one warning (:func:`ctc.urdf.meshes.missing_meshes_warning`) naming how many, the
first one's link and file, the folders searched and what to give ``--package-dir``.
Paths are resolved by :func:`ctc.urdf.meshes.resolve_mesh` (as Pinocchio does) in the
URDF's folder and ``package_dirs``. Collision meshes are not checked here (the
viewer, which may show them, names those it cannot load).

The file is read by :mod:`ctc.urdf.parse` (which makes the item checks) and M(q)
checked by :mod:`ctc.urdf.mass_matrix`, the tree by :mod:`ctc.urdf.tree`; this module is
the entry point. Every step is linear in the links (M(q) adds O(nv³) per configuration).
After Pinocchio has built the model, :mod:`ctc.urdf.build` compares it with what was checked.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ctc.exceptions import RobotFileError
from ctc.urdf.bodies import root_welded
from ctc.urdf.mass_matrix import check_mass_matrix
from ctc.urdf.meshes import missing_meshes_warning, resolve_mesh
from ctc.urdf.parse import Urdf, file_error, parse_urdf
from ctc.urdf.tree import check_tree


@dataclass(frozen=True)
class UrdfCheck:
    """What :func:`check_urdf_text` read and found: the document (for Pinocchio and the comparison) and the warnings."""

    urdf: Urdf
    warnings: list[str]


def read_urdf_file(path: Path | str) -> bytes:
    """The bytes of a URDF file; refuses a folder, a missing or unreadable file, naming it."""
    path = Path(path)
    if path.is_dir():
        raise RobotFileError("is a folder, expected a URDF file", path=str(path))
    if not path.is_file():
        raise RobotFileError("no such file", path=str(path))
    try:
        return path.read_bytes()
    except OSError as err:
        raise RobotFileError(f"cannot read it: {err.strerror}", path=str(path)) from err


def validate_urdf_file(
    path: Path | str,
    *,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    lock: Sequence[str] = (),
    mimic: bool = True,
    balance_inertia: bool = False,
) -> list[str]:
    """Refuse a URDF file that Pinocchio would misread or that ctc cannot control.

    Args:
        path: the URDF file.
        package_dirs: folders searched for ``package://`` and relative mesh paths.
        lock: joints that will be locked at q = 0 (``load_robot(lock=...)``): the M(q)
            checks treat them as fixed. Names that are no joint are ignored here.
        mimic: ``<mimic>`` joints follow the joint they mimic (as ``load_robot`` builds
            them); False: they are independent joints.
        balance_inertia: nudge principal moments that miss the triangle inequality by at
            most :data:`~ctc.urdf.inertia.BALANCE_RTOL` (a warning each) instead of refusing them.

    Returns:
        warnings, one line each (unresolved meshes; M(q) singular at q = 0 only; inertials
        of links welded to the root that are ignored; balanced inertias).

    Raises:
        RobotFileError: the file is missing, unreadable or invalid (see the module
            docstring); the message and the ``link``/``joint`` fields name the item.
    """
    path = Path(path)
    return check_urdf_text(
        read_urdf_file(path),
        source=str(path),
        base_dir=path.parent,
        package_dirs=package_dirs,
        lock=lock,
        mimic=mimic,
        balance_inertia=balance_inertia,
    ).warnings


def validate_urdf_text(
    text: str | bytes,
    source: str = "<string>",
    *,
    base_dir: Path | str | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    lock: Sequence[str] = (),
    mimic: bool = True,
    balance_inertia: bool = False,
) -> list[str]:
    """Like :func:`validate_urdf_file` for URDF text in memory.

    Args:
        text: the URDF document.
        source: how messages name it.
        base_dir: folder for relative mesh paths (none: only ``package_dirs``).
        package_dirs: folders searched for ``package://`` and relative mesh paths.
        lock: joints treated as fixed by the M(q) checks.
        mimic: ``<mimic>`` joints follow the joint they mimic.
        balance_inertia: nudge almost-valid principal moments instead of refusing them.

    Returns:
        the warnings.

    Raises:
        RobotFileError: the text is not a valid URDF of a fixed-base manipulator.
    """
    return check_urdf_text(
        text,
        source,
        base_dir=base_dir,
        package_dirs=package_dirs,
        lock=lock,
        mimic=mimic,
        balance_inertia=balance_inertia,
    ).warnings


def check_urdf_text(
    text: str | bytes,
    source: str = "<string>",
    *,
    base_dir: Path | str | None = None,
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    lock: Sequence[str] = (),
    mimic: bool = True,
    balance_inertia: bool = False,
) -> UrdfCheck:
    """:func:`validate_urdf_text` that also returns the document read (what ``load_robot`` builds from).

    Raises:
        RobotFileError: as :func:`validate_urdf_text`.
    """
    urdf = parse_urdf(text, source, frozenset(lock), mimic=mimic, balance_inertia=balance_inertia)
    check_tree(urdf)
    warnings = [*urdf.notes, *_settle_inertials(urdf)]
    warnings += check_mass_matrix(urdf)
    dirs = ([Path(base_dir)] if base_dir is not None else []) + [Path(d) for d in package_dirs]
    missing = [(link, filename) for link, filename in urdf.meshes if resolve_mesh(filename, dirs) is None]
    if missing:
        warnings.append(f"{source}: {missing_meshes_warning(missing, dirs)}")
    return UrdfCheck(urdf, warnings)


def _settle_inertials(urdf: Urdf) -> list[str]:
    """Refuse the first invalid inertial of a moving link; ignore (with a warning) those welded to the root."""
    if not urdf.problems:
        return []
    still = set(root_welded(urdf))
    warnings = []
    for link, problem in urdf.problems.items():
        if link not in still:
            raise file_error(urdf, f"link {link!r}: {problem}", link=link)
        urdf.links[link] = None
        warnings.append(
            f"{urdf.source}: link {link!r}: {problem}; ignored, since the link is "
            f"{'the root' if link == urdf.root else 'welded to the root'} and never moves"
        )
    return warnings
