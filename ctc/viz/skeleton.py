"""The kinematic skeleton: what the viewer draws of a robot that has no geometry to show.

A ``pin.GeometryModel`` of primitives on ``robot.model``'s joints, sized from the robot's reach
ρ = max distance of a joint origin (or the tool frame) from the base at ``robot.q_ref`` [m]:

- a **bone** per joint j: a cylinder of radius r = :data:`BONE_RADIUS_FRACTION` · ρ from the
  origin of its parent joint (the base for the first) to its own, on the parent joint (length
  ‖``model.jointPlacements[j].translation``‖; a joint at its parent's origin has none);
- a **tip** from a joint to the tool frame placed on it, and from each other joint without a child
  to its body's centre of mass (``model.inertias[j].lever``), when these lie off the joint's origin;
- a **joint axis** per one-DoF joint: a cylinder of radius 0.6 r along the joint's axis (the
  angular part of its motion subspace for a revolute joint, the linear part for a prismatic one),
  from −3 r to +5 r, with a ball of radius 1.2 r at its + end (the sense of positive motion);
- a **frame triad** per joint frame and at the tool frame (unless it is a joint frame): x, y, z
  cylinders (red, green, blue) of length 4 r and radius 0.25 r.

Cylinders are Pinocchio's (coal's): along their local z, centred on their placement.
Object names are ``skeleton/<part>/<joint or frame>[/<axis>]``; meshcat nests them so that each
part can be hidden from its control panel.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from ctc.robot import Robot

#: Bone radius over the robot's reach ρ (a 1 m arm gets bones 2 cm thick).
BONE_RADIUS_FRACTION = 0.02
#: The reach used for a robot whose joints all sit at the base [m].
FALLBACK_REACH = 0.5
#: Colours (RGBA in [0, 1]) of the bones and tips, the joint axes, and the triads' x, y, z.
BONE_RGBA = (0.3, 0.33, 0.4, 1.0)
AXIS_RGBA = (0.95, 0.6, 0.05, 1.0)
TRIAD_RGBA = ((0.85, 0.15, 0.15, 1.0), (0.15, 0.7, 0.2, 1.0), (0.15, 0.3, 0.9, 1.0))
#: The parts a ghost (the desired motion) shows: the bones and tips, no axes or triads.
GHOST_PARTS = ("bone", "tip")

_LENGTH_EPS = 1e-9  # [m]: shorter segments are not drawn


def reach(robot: Robot) -> float:
    """ρ: the largest distance of a joint origin or the tool frame from the base at ``robot.q_ref`` [m].

    :data:`FALLBACK_REACH` when all of them sit at the base.
    """
    model, data = robot.model, robot.data()
    pin.framesForwardKinematics(model, data, robot.q_ref)
    points = [data.oMi[j].translation for j in range(model.njoints)]
    if robot.tool_frame in _frame_names(model):
        points.append(data.oMf[model.getFrameId(robot.tool_frame)].translation)
    rho = float(max(np.linalg.norm(p) for p in points))
    return rho if rho > _LENGTH_EPS else FALLBACK_REACH


def _frame_names(model: pin.Model) -> set[str]:
    return {f.name for f in model.frames}


def _segment(a: np.ndarray, b: np.ndarray) -> pin.SE3:
    """The placement of a cylinder from point a to point b (its z along b − a, its centre between them)."""
    direction = (b - a) / np.linalg.norm(b - a)
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), direction).matrix()
    return pin.SE3(rotation, 0.5 * (a + b))


class _Builder:
    """Adds the skeleton's primitives to one GeometryModel, each on a joint and its joint frame."""

    def __init__(self, model: pin.Model, data: pin.Data, radius: float) -> None:
        self.model, self.data, self.r = model, data, radius
        self.geom = pin.GeometryModel()
        self.frame_of = {f.parentJoint: i for i, f in enumerate(model.frames) if f.type == pin.FrameType.JOINT}
        self.frame_of.setdefault(0, 0)

    def add(self, name: str, joint: int, placement: pin.SE3, shape: object, rgba: tuple[float, ...]) -> None:
        obj = pin.GeometryObject(name, joint, self.frame_of.get(joint, 0), placement, shape)
        obj.meshColor = np.array(rgba)
        self.geom.addGeometryObject(obj)

    def cylinder(self, name: str, joint: int, a: np.ndarray, b: np.ndarray, radius: float, rgba: tuple) -> None:
        """A cylinder from a to b in ``joint``'s frame (nothing when they coincide)."""
        import coal

        length = float(np.linalg.norm(b - a))
        if length > _LENGTH_EPS:
            self.add(name, joint, _segment(a, b), coal.Cylinder(radius, length), rgba)

    def triad(self, name: str, joint: int, placement: pin.SE3) -> None:
        """x, y, z of a frame at ``placement`` in ``joint``'s frame."""
        for k, axis in enumerate("xyz"):
            end = placement.act(4 * self.r * np.eye(3)[k])
            start, rgba = placement.translation, TRIAD_RGBA[k]
            self.cylinder(f"skeleton/frame/{name}/{axis}", joint, start, end, 0.25 * self.r, rgba)

    def axis(self, name: str, joint: int) -> None:
        """The joint's axis through its origin, with a ball at its + end (one-DoF joints only)."""
        import coal

        subspace = np.asarray(self.data.joints[joint].S)  # (6,) for one DoF, else (6, nv): linear, angular
        if subspace.ndim == 2:
            if subspace.shape[1] != 1:
                return
            subspace = subspace[:, 0]
        linear, angular = subspace[:3], subspace[3:]
        u = angular if np.linalg.norm(angular) > np.linalg.norm(linear) else linear
        if np.linalg.norm(u) < _LENGTH_EPS:
            return
        u = u / np.linalg.norm(u)
        self.cylinder(f"skeleton/axis/{name}", joint, -3 * self.r * u, 5 * self.r * u, 0.6 * self.r, AXIS_RGBA)
        ball = pin.SE3(np.eye(3), 5 * self.r * u)
        self.add(f"skeleton/axis/{name}/positive", joint, ball, coal.Sphere(1.2 * self.r), AXIS_RGBA)


def _tool(robot: Robot) -> pin.Frame | None:
    """The robot's tool frame, when it is not its joint's own frame (a body frame at the joint, drawn already)."""
    if robot.tool_frame not in _frame_names(robot.model):
        return None
    tool = robot.model.frames[robot.model.getFrameId(robot.tool_frame)]
    return None if tool.placement.isIdentity() else tool


def skeleton_model(robot: Robot, parts: tuple[str, ...] = ("bone", "tip", "axis", "frame")) -> pin.GeometryModel:
    """The kinematic skeleton of ``robot`` (see the module docstring), attached to ``robot.model``'s joints.

    Args:
        robot: the robot.
        parts: which parts to build, of "bone", "tip", "axis", "frame" (:data:`GHOST_PARTS` for a ghost).
    """
    model, data = robot.model, robot.data()
    pin.forwardKinematics(model, data, robot.q_ref)  # the joints' motion subspaces S
    b = _Builder(model, data, BONE_RADIUS_FRACTION * reach(robot))
    origin = np.zeros(3)
    tool = _tool(robot)
    childless = set(range(1, model.njoints)) - {int(model.parents[j]) for j in range(1, model.njoints)}
    if tool is not None and np.linalg.norm(tool.placement.translation) > _LENGTH_EPS:
        childless.discard(tool.parentJoint)  # its tip goes to the tool
    for j in range(1, model.njoints):
        name, parent = model.names[j], int(model.parents[j])
        if "bone" in parts:
            b.cylinder(f"skeleton/bone/{name}", parent, origin, model.jointPlacements[j].translation, b.r, BONE_RGBA)
        if "tip" in parts and j in childless:
            b.cylinder(f"skeleton/tip/{name}", j, origin, np.asarray(model.inertias[j].lever), b.r, BONE_RGBA)
        if "axis" in parts:
            b.axis(name, j)
        if "frame" in parts:
            b.triad(name, j, pin.SE3.Identity())
    if tool is not None and "tip" in parts:
        b.cylinder(f"skeleton/tip/{tool.name}", tool.parentJoint, origin, tool.placement.translation, b.r, BONE_RGBA)
    if tool is not None and "frame" in parts:
        b.triad(tool.name, tool.parentJoint, tool.placement)
    return b.geom
