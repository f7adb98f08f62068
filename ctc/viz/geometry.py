"""What the viewer needs from a robot: its visual geometry, its end-effector path and a camera.

No meshcat here: these are Pinocchio computations on a :class:`ctc.robot.Robot`.

Visual geometry is built against the robot's own (possibly reduced) model with
``pin.buildGeomFromUrdf``. A mesh that cannot be found or read is dropped, with a warning
naming its link and file; the rest of the robot is kept. Meshes are handed to meshcat as the
triangles Pinocchio loaded (compact binary, colorable for the ghost), so the ``meshScale``
that those triangles already include is reset to 1. glTF meshes (``.gltf``, ``.glb``) are
+Y up (glTF 2.0 spec, "Coordinate System and Units") where URDF frames are +Z up: they are
turned by +90° about x (:data:`GLTF_TO_URDF`), as Drake does, so that Drake's iiwa14 and Jaco
stand up.

Warnings go to a ``warn(message)`` callable when one is given (the CLI prints them in its
format), else to Python's :func:`warnings.warn` as ``UserWarning``. A missing mesh that the
robot's load-time check already named (in ``robot.warnings``) is reported with that same
message, so a caller that prints each distinct message once prints it once.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from ctc.robot import Robot

#: Vertical field of view of meshcat's default camera [deg], and the picture's aspect (width / height).
CAMERA_FOV_DEG = 75.0
CAMERA_ASPECT = 4.0 / 3.0

#: Where the viewer's warnings go: a callable taking one line of text.
Warn = Callable[[str], None]

#: Mesh file suffixes in glTF's +Y-up convention.
GLTF_SUFFIXES = (".gltf", ".glb")
#: Placement of a glTF mesh's frame in the URDF's mesh frame: +90° about x, so glTF +Y is URDF +Z
#: and glTF +Z is URDF −Y ((x, y, z)_glTF -> (x, −z, y)_URDF).
GLTF_TO_URDF = pin.SE3(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]), np.zeros(3))


def python_warning(message: str) -> None:
    """The default ``warn``: a ``UserWarning`` through Python's :mod:`warnings`."""
    warnings.warn(message, UserWarning, stacklevel=3)


def _loader_reason(err: Exception) -> str:
    """The line of coal's (assimp's) error that says what is wrong with the file."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    for i, line in enumerate(lines):
        if line.startswith("message:") and i + 1 < len(lines) and not lines[i + 1].startswith("Hint"):
            return lines[i + 1]
    return lines[-1] if lines else type(err).__name__


def _mesh_problem(filename: str, found: Path | None, scale: str | None) -> str | None:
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


def _urdf_without_bad_meshes(robot: Robot, urdf: Path, dirs: list[Path], warn: Warn) -> str:
    """The URDF text with mesh paths made absolute and the visuals whose mesh is missing or unreadable removed."""
    from lxml import etree

    from ctc.urdf.meshes import resolve_mesh

    tree = etree.parse(str(urdf))
    for link in tree.getroot().iter("link"):
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found = resolve_mesh(filename, dirs)
            problem = _mesh_problem(filename, found, mesh.get("scale"))
            if problem is not None:
                fact = f"link {link.get('name')!r}: mesh {filename!r} {problem}"
                known = next((w for w in robot.warnings if fact in w), None)  # the load-time check's words
                warn(known or f"{urdf}: {fact}; the viewer shows that link without it")
                link.remove(visual)
            else:
                mesh.set("filename", str(found))
    return etree.tostring(tree, encoding="unicode")


def _binary_meshes(geom: pin.GeometryModel) -> pin.GeometryModel:
    """Copy with mesh files replaced by Pinocchio's loaded triangles (already scaled), glTF turned Z up."""
    import coal

    out = pin.GeometryModel()
    for obj in geom.geometryObjects:
        obj = obj.copy()
        if obj.meshPath and isinstance(obj.geometry, coal.BVHModelBase):
            if Path(obj.meshPath).suffix.lower() in GLTF_SUFFIXES:
                obj.placement = obj.placement * GLTF_TO_URDF
            obj.meshPath = ""
            obj.meshScale = np.ones(3)
        out.addGeometryObject(obj)
    return out


def visual_model(robot: Robot, warn: Warn | None = None) -> pin.GeometryModel:
    """The robot's visual geometry for meshcat, attached to ``robot.model``'s joints.

    Never raises for missing or unreadable meshes or a missing URDF: it reports each problem
    once to ``warn`` and returns what could be loaded (possibly nothing).

    Args:
        robot: the robot.
        warn: where the warnings go, one line each (None: Python's ``warnings.warn``).
    """
    from ctc.exceptions import RobotFileError

    warn = python_warning if warn is None else warn
    if robot.urdf_path is None:
        warn(f"robot {robot.name!r} has no URDF file: the viewer shows no robot geometry")
        return pin.GeometryModel()
    try:
        geom = robot.geometry_model("visual")
    except RobotFileError:  # a mesh Pinocchio cannot find or read: drop it, keep the rest
        urdf, dirs = Path(robot.urdf_path), [Path(d) for d in robot.package_dirs]
        try:
            text = _urdf_without_bad_meshes(robot, urdf, dirs, warn)
            geom = pin.buildGeomFromUrdfString(
                robot.model, text, pin.GeometryType.VISUAL, package_dirs=list(robot.package_dirs)
            )
        except (ValueError, RuntimeError, OSError) as err:
            warn(f"{urdf}: cannot load the visual geometry ({_loader_reason(err)}); the viewer shows none")
            return pin.GeometryModel()
    return _binary_meshes(geom)


def tool_positions(robot: Robot, q: np.ndarray) -> np.ndarray:
    """World positions of the end effector along a motion [m], shape (K, 3).

    Args:
        robot: the robot.
        q: joint positions, shape (K, nq).

    The end effector is ``robot.tool_frame``, or the last joint when the robot names none.
    """
    model, data = robot.model, robot.data()
    fid = model.getFrameId(robot.tool_frame) if robot.tool_frame else None
    out = np.empty((len(q), 3))
    for k, qk in enumerate(q):
        pin.forwardKinematics(model, data, qk)
        if fid is not None:
            out[k] = pin.updateFramePlacement(model, data, fid).translation
        else:
            out[k] = data.oMi[model.njoints - 1].translation
    return out


def _key_points(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Joint origins and end effector over a motion [m], shape (M, 3)."""
    model, data = robot.model, robot.data()
    points = [tool_positions(robot, q)]
    for qk in q:
        pin.forwardKinematics(model, data, qk)
        points.append(np.array([data.oMi[j].translation for j in range(model.njoints)]))
    return np.vstack(points)


@dataclass(frozen=True)
class Camera:
    """A camera looking at ``target`` from ``position`` (world frame [m], z up), each shape (3,).

    ``extent`` [m] is the largest distance of a framed point from ``target``.
    """

    target: np.ndarray
    position: np.ndarray
    extent: float = 1.0


def _view_direction(points: np.ndarray) -> np.ndarray:
    """Unit vector from the target towards the camera: across the plane of least motion, slightly from above."""
    centered = points - points.mean(axis=0)
    _, vecs = np.linalg.eigh(centered.T @ centered)  # (3, 3), ascending variance
    normal = vecs[:, 0]
    horizontal = np.array([normal[0], normal[1], 0.0])
    if np.linalg.norm(horizontal) < 0.5:  # motion mostly horizontal: look from an oblique corner
        return np.array([1.0, -1.0, 1.2]) / np.linalg.norm([1.0, -1.0, 1.2])
    horizontal /= np.linalg.norm(horizontal)
    if horizontal @ np.array([1.0, -1.0, 0.0]) < 0:  # prefer the camera on the -y / +x side
        horizontal = -horizontal
    d = horizontal + np.array([0.0, 0.0, 0.35])
    return d / np.linalg.norm(d)


def camera_for(robot: Robot, q: np.ndarray, q_des: np.ndarray | None = None, margin: float = 1.2) -> Camera:
    """A camera that frames every joint and end-effector position of the motion(s).

    Args:
        robot: the robot.
        q: joint positions, shape (K, nq).
        q_des: desired joint positions, shape (K, nq), or None.
        margin: factor >= 1 on the tight framing.

    The picture (vertical field of view :data:`CAMERA_FOV_DEG`, aspect :data:`CAMERA_ASPECT`)
    holds all those points with ``margin`` to spare, plus room for the link thickness.
    """
    points = _key_points(robot, q if q_des is None else np.vstack([q, q_des]))
    center = 0.5 * (points.min(axis=0) + points.max(axis=0))
    d = _view_direction(points)
    right = np.cross(-d, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -d)
    rel = points - center
    half_w = np.abs(rel @ right).max() + 0.05
    half_h = np.abs(rel @ up).max() + 0.05
    depth = np.abs(rel @ d).max()
    tan_v = np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    dist = margin * max(half_h / tan_v, half_w / (tan_v * CAMERA_ASPECT)) + depth
    extent = float(np.linalg.norm(rel, axis=1).max())
    return Camera(target=center, position=center + dist * d, extent=extent)
