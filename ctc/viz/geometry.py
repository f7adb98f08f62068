"""What the viewer draws of a robot: its URDF's visual or collision geometry, or its kinematic skeleton.

No meshcat here: these are Pinocchio computations on a :class:`ctc.robot.Robot`.

:func:`shown_geometry` makes the choice of ``--geometry`` (:data:`ctc.names.GEOMETRY_KINDS`):
``visual`` (the default) falls back to ``collision`` when no ``<visual>`` loads (none in the URDF,
or all their meshes missing or unreadable), and ``collision`` to the ``skeleton``
(:mod:`ctc.viz.skeleton`) when no ``<collision>`` loads either; a robot without a URDF shows its
skeleton. A fallback is said in one warning line naming the geometry shown. A geometry that loads
in part is shown as it loads (the links whose meshes are missing show nothing).

The URDF's geometry is built against the robot's own (possibly reduced) model with
``pin.buildGeomFromUrdf``. A mesh that cannot be found or read is dropped, with a warning; the
rest of the robot is kept. All the meshes not found make one warning line (how many, the first,
the folders searched, what to give ``--package-dir``: :func:`ctc.urdf.meshes.missing_meshes_warning`);
a mesh that cannot be read, one line each. Meshes are handed to meshcat as the triangles Pinocchio
loaded (compact binary, colorable for the ghost), so the ``meshScale`` that those triangles already
include is reset to 1. glTF meshes (``.gltf``, ``.glb``) are +Y up (glTF 2.0 spec, "Coordinate
System and Units") where URDF frames are +Z up: they are turned by +90° about x
(:data:`GLTF_TO_URDF`), as Drake does, so that Drake's iiwa14 and Jaco stand up. Collision
geometry, which has no colour in URDF, is drawn in :data:`COLLISION_RGBA`.

Warnings go to a ``warn(message)`` callable when one is given (the CLI prints them in its
format), else to Python's :func:`warnings.warn` as ``UserWarning``. Missing visual meshes that the
robot's load-time check already named (in ``robot.warnings``) are reported with that same
message, so a caller that prints each distinct message once prints it once.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal, NamedTuple

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.names import GEOMETRY_KINDS, GeometryKind

if TYPE_CHECKING:
    from ctc.robot import Robot

#: Where the viewer's warnings go: a callable taking one line of text.
Warn = Callable[[str], None]
#: The URDF elements that hold geometry.
UrdfKind = Literal["visual", "collision"]

#: Mesh file suffixes in glTF's +Y-up convention.
GLTF_SUFFIXES = (".gltf", ".glb")
#: Placement of a glTF mesh's frame in the URDF's mesh frame: +90° about x, so glTF +Y is URDF +Z
#: and glTF +Z is URDF −Y ((x, y, z)_glTF -> (x, −z, y)_URDF).
GLTF_TO_URDF = pin.SE3(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]), np.zeros(3))
#: The colour (RGBA in [0, 1]) of collision geometry.
COLLISION_RGBA = (0.45, 0.55, 0.72, 1.0)

#: The URDF geometries tried, in order, for each ``--geometry`` (the skeleton comes after them).
_TRIED: dict[GeometryKind, tuple[UrdfKind, ...]] = {
    "visual": ("visual", "collision"),
    "collision": ("collision",),
    "skeleton": (),
}
_SHOWN = {"collision": "the <collision> geometry", "skeleton": "the kinematic skeleton"}


def python_warning(message: str) -> None:
    """The default ``warn``: a ``UserWarning`` through Python's :mod:`warnings`."""
    warnings.warn(message, UserWarning, stacklevel=3)


def check_geometry(geometry: object) -> GeometryKind:
    """``geometry`` as one of :data:`~ctc.names.GEOMETRY_KINDS`.

    Raises:
        InvalidConfig: anything else (key ``geometry``, the valid values listed).
    """
    for kind in GEOMETRY_KINDS:
        if geometry == kind:
            return kind
    raise InvalidConfig("geometry", f"expected what the animation draws, got {geometry!r}", GEOMETRY_KINDS)


def _loader_reason(err: Exception) -> str:
    """The line of coal's (assimp's) error that says what is wrong with the file."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    for i, line in enumerate(lines):
        if line.startswith("message:") and i + 1 < len(lines) and not lines[i + 1].startswith("Hint"):
            return lines[i + 1]
    return lines[-1] if lines else type(err).__name__


def _mesh_problem(found: Path | None, scale: str | None) -> str | None:
    """Why the viewer cannot show this mesh ("not found", "cannot be read (...)"), or None when it loads."""
    import coal

    if found is None:
        return "not found"
    try:
        factors = np.array([float(x) for x in scale.split()]) if scale else np.ones(3)
        coal.MeshLoader().load(str(found), factors if factors.shape == (3,) else np.ones(3))
    except (ValueError, RuntimeError, OSError) as err:
        return f"cannot be read ({_loader_reason(err)})"
    return None


def _missing_line(robot: Robot, urdf: Path, missing: list[tuple[str, str]], dirs: list[Path], kind: UrdfKind) -> str:
    """The one line for the meshes not found: the load-time check's, when it said it, else the viewer's."""
    from ctc.urdf.meshes import missing_meshes_warning

    link, filename = missing[0]
    if kind == "visual":
        fact = f"link {link!r}: mesh {filename!r}"
        known = next((w for w in robot.warnings if fact in w and " not found (searched " in w), None)
        if known is not None:
            return known
    links = "those links" if len({name for name, _ in missing}) > 1 else "that link"
    consequence = f"the viewer shows {links} without {'them' if len(missing) > 1 else 'it'}"
    return f"{urdf}: {missing_meshes_warning(missing, dirs, kind, consequence)}"


def _urdf_without_bad_meshes(robot: Robot, urdf: Path, dirs: list[Path], kind: UrdfKind, warn: Warn) -> tuple[str, int]:
    """The URDF text with mesh paths made absolute, and the ``kind`` elements whose mesh is missing or unreadable out.

    Returns:
        the text, and how many elements were removed.
    """
    from lxml import etree

    from ctc.urdf.meshes import resolve_mesh

    tree = etree.parse(str(urdf))
    missing: list[tuple[str, str]] = []
    removed = 0
    what = "mesh" if kind == "visual" else "collision mesh"
    for link in tree.getroot().iter("link"):
        for element in link.findall(kind):
            mesh = element.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found = resolve_mesh(filename, dirs)
            problem = _mesh_problem(found, mesh.get("scale"))
            if problem is None:
                mesh.set("filename", str(found))
                continue
            if found is None:
                missing.append((str(link.get("name")), filename))
            else:
                fact = f"link {link.get('name')!r}: {what} {filename!r} {problem}"
                warn(f"{urdf}: {fact}; the viewer shows that link without it")
            link.remove(element)
            removed += 1
    if missing:
        warn(_missing_line(robot, urdf, missing, dirs, kind))
    return etree.tostring(tree, encoding="unicode"), removed


def _binary_meshes(geom: pin.GeometryModel, rgba: tuple[float, ...] | None = None) -> pin.GeometryModel:
    """Copy with mesh files replaced by Pinocchio's loaded triangles (already scaled), glTF turned Z up, in ``rgba``."""
    import coal

    out = pin.GeometryModel()
    for obj in geom.geometryObjects:
        obj = obj.copy()
        if obj.meshPath and isinstance(obj.geometry, coal.BVHModelBase):
            if Path(obj.meshPath).suffix.lower() in GLTF_SUFFIXES:
                obj.placement = obj.placement * GLTF_TO_URDF
            obj.meshPath = ""
            obj.meshScale = np.ones(3)
        if rgba is not None:
            obj.meshColor = np.array(rgba)
        out.addGeometryObject(obj)
    return out


class UrdfGeometry(NamedTuple):
    """The URDF's geometry of one kind as the viewer shows it.

    Attributes:
        model: the geometry that loads, on ``robot.model``'s joints.
        dropped: how many ``<visual>`` (``<collision>``) elements were left out (mesh missing or unreadable);
            -1 when the geometry could not be loaded at all (or there is no URDF).
    """

    model: pin.GeometryModel
    dropped: int


def urdf_geometry(robot: Robot, kind: UrdfKind = "visual", warn: Warn | None = None) -> UrdfGeometry:
    """The robot's ``<visual>`` or ``<collision>`` geometry for meshcat, attached to ``robot.model``'s joints.

    Never raises for missing or unreadable meshes or a missing URDF: it reports the problems
    to ``warn`` (all the meshes not found in one line) and returns what could be loaded (possibly nothing).

    Args:
        robot: the robot.
        kind: "visual" or "collision".
        warn: where the warnings go, one line each (None: Python's ``warnings.warn``).
    """
    from ctc.exceptions import RobotFileError

    warn = python_warning if warn is None else warn
    rgba = COLLISION_RGBA if kind == "collision" else None
    if robot.urdf_path is None:
        warn(f"robot {robot.name!r} has no URDF file: no {kind} geometry to show")
        return UrdfGeometry(pin.GeometryModel(), -1)
    try:
        return UrdfGeometry(_binary_meshes(robot.geometry_model(kind), rgba), 0)
    except RobotFileError:  # a mesh Pinocchio cannot find or read: drop it, keep the rest
        pass
    urdf, dirs = Path(robot.urdf_path), [Path(d) for d in robot.package_dirs]
    types = {"visual": pin.GeometryType.VISUAL, "collision": pin.GeometryType.COLLISION}
    try:
        text, dropped = _urdf_without_bad_meshes(robot, urdf, dirs, kind, warn)
        geom = pin.buildGeomFromUrdfString(robot.model, text, types[kind], package_dirs=list(robot.package_dirs))
    except (ValueError, RuntimeError, OSError) as err:
        warn(f"{urdf}: cannot load the {kind} geometry ({_loader_reason(err)}); the viewer shows none")
        return UrdfGeometry(pin.GeometryModel(), -1)
    return UrdfGeometry(_binary_meshes(geom, rgba), dropped)


def visual_model(robot: Robot, warn: Warn | None = None) -> pin.GeometryModel:
    """The robot's visual geometry for meshcat (:func:`urdf_geometry` of ``<visual>``)."""
    return urdf_geometry(robot, "visual", warn).model


@dataclass(frozen=True)
class ShownGeometry:
    """What the animation draws of a robot, and what its ghost draws.

    Attributes:
        kind: the geometry shown (after any fallback).
        requested: the geometry asked for.
        model: its objects, on ``robot.model``'s joints.
        ghost: the objects of the desired motion's ghost (for the skeleton: its bones and tips only).
    """

    kind: GeometryKind
    requested: GeometryKind
    model: pin.GeometryModel
    ghost: pin.GeometryModel


def _nothing_of(kind: UrdfKind, got: UrdfGeometry) -> str:
    """Why ``got`` shows nothing: "no <visual> in the URDF", "none of its 3 <visual> loads"..."""
    if got.dropped < 0:
        return f"its <{kind}> geometry cannot be loaded"
    if got.dropped == 0:
        return f"no <{kind}> in the URDF"
    return f"its only <{kind}> does not load" if got.dropped == 1 else f"none of its {got.dropped} <{kind}> loads"


def shown_geometry(robot: Robot, geometry: GeometryKind = "visual", warn: Warn | None = None) -> ShownGeometry:
    """The geometry the animation draws: ``geometry``, or its fallback (see the module docstring).

    Args:
        robot: the robot.
        geometry: "visual", "collision" or "skeleton".
        warn: receives the mesh warnings and, on a fallback, one line naming what is shown instead
            (None: Python's ``warnings.warn``).

    Raises:
        InvalidConfig: ``geometry`` is none of :data:`~ctc.names.GEOMETRY_KINDS`.
    """
    from ctc.viz.skeleton import GHOST_PARTS, skeleton_model

    requested = check_geometry(geometry)
    warn = python_warning if warn is None else warn
    reasons: list[str] = []
    if robot.urdf_path is None and requested != "skeleton":
        reasons.append(f"robot {robot.name!r} has no URDF file")
    else:
        for kind in _TRIED[requested]:
            got = urdf_geometry(robot, kind, warn)
            if got.model.ngeoms > 0:
                if reasons:
                    warn(f"{robot.urdf_path}: {' and '.join(reasons)}: the animation shows {_SHOWN[kind]} instead")
                return ShownGeometry(kind, requested, got.model, got.model.copy())
            reasons.append(_nothing_of(kind, got))
    if reasons:
        where = "" if robot.urdf_path is None else f"{robot.urdf_path}: "
        warn(f"{where}{' and '.join(reasons)}: the animation shows {_SHOWN['skeleton']} instead")
    return ShownGeometry("skeleton", requested, skeleton_model(robot), skeleton_model(robot, GHOST_PARTS))
