"""Random fixed-base trees as Pinocchio models, shared by the tests of generated dynamics.

``from trees import random_tree`` works from any test module (pytest puts ``tests/`` on ``sys.path``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

#: Joint models of a random tree: revolute about x, y, z or an unaligned axis, continuous, prismatic (continuous
#: joints about an unaligned axis: the URDF trees of tests/engines/test_dynamics_writer.py).
_JOINTS = (
    lambda axis: pin.JointModelRX(),
    lambda axis: pin.JointModelRY(),
    lambda axis: pin.JointModelRZ(),
    lambda axis: pin.JointModelRevoluteUnaligned(axis),
    lambda axis: pin.JointModelRUBZ(),
    lambda axis: pin.JointModelRUBX(),
    lambda axis: pin.JointModelPY(),
    lambda axis: pin.JointModelPrismaticUnaligned(axis),
)


def random_tree(seed: int, joints: int) -> pin.Model:
    """A fixed-base tree: each joint's parent drawn among the joints before it, random kinds, placements, bodies."""
    rng = np.random.default_rng(seed)
    model = pin.Model()
    for i in range(1, joints + 1):
        parent = int(rng.integers(0, i))  # branching: any earlier joint (0: the base)
        axis = rng.normal(size=3)
        joint = _JOINTS[int(rng.integers(len(_JOINTS)))](axis / np.linalg.norm(axis))
        rotation = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        placement = pin.SE3(rotation, rng.uniform(-0.5, 0.5, 3))
        j = model.addJoint(parent, joint, placement, f"j{i}")
        body = pin.Inertia.FromEllipsoid(float(rng.uniform(0.1, 5.0)), *rng.uniform(0.05, 0.3, 3))
        model.appendBodyToJoint(j, pin.Inertia(body.mass, rng.uniform(-0.2, 0.2, 3), body.inertia), pin.SE3.Identity())
    model.armature[:] = rng.uniform(0.0, 0.1, model.nv)
    return model
