"""Where the viewer looks: the end effector's path along a motion, and a camera that frames the motion.

No meshcat here: these are Pinocchio computations on a :class:`ctc.robot.Robot`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from ctc.robot import Robot

#: Vertical field of view of meshcat's default camera [deg], and the picture's aspect (width / height).
CAMERA_FOV_DEG = 75.0
CAMERA_ASPECT = 4.0 / 3.0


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
