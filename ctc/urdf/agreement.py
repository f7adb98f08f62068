"""Did Pinocchio build the robot the URDF check read? Its model compared with the checked document.

The check (lxml) and Pinocchio (urdfdom) parse the file separately, and every way in
which they can disagree that we know of is refused before (:mod:`ctc.urdf.document`,
:mod:`ctc.urdf.numbers`). :func:`check_agreement` catches the ones we do not know of,
after ``pin.buildModelFromUrdf``: for every joint of the model, its name and kind, its
limits, its placement, and the body it moves (mass, first moment and rotational
inertia of the links welded into it, :func:`ctc.urdf.bodies.fold`) must be what the
check read, within rounding (:data:`AGREEMENT_RTOL` of the magnitudes involved). A
difference is a :class:`~ctc.exceptions.RobotFileError` naming the link or joint and
both values.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.exceptions import RobotFileError
from ctc.urdf.bodies import Body, fold
from ctc.urdf.parse import Joint, Urdf, file_error

#: Relative tolerance of the comparison (both parsers read the same decimal text; only sums and rotations round).
AGREEMENT_RTOL = 1e-9
_KINDS = {
    "revolute": ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"),
    "continuous": ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"),
    "prismatic": ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"),
}
_DIFFERENT = "the two parsers read different documents; please report the file to ctc"


def check_agreement(urdf: Urdf, model: pin.Model) -> None:
    """Refuse a model whose joints, limits, placements or inertias differ from the checked document.

    Args:
        urdf: the document as checked (:func:`ctc.urdf.validation.check_urdf_text`), balanced
            inertias included.
        model: what Pinocchio built from it (before any joint is locked).

    Raises:
        RobotFileError: the first difference, naming the link or joint.
    """
    bodies = fold(urdf)[1:]
    names = list(model.names)[1:]
    expected = [b.joint.name for b in bodies if b.joint is not None]
    if sorted(names) != sorted(expected):
        extra, missing = sorted(set(names) - set(expected)), sorted(set(expected) - set(names))
        raise file_error(
            urdf,
            f"Pinocchio built joints {', '.join(names[:8])} ({len(names)}), the file has {len(expected)} movable "
            f"joints (only Pinocchio: {', '.join(extra[:5]) or '-'}; only the file: {', '.join(missing[:5]) or '-'}): "
            + _DIFFERENT,
            joint=(missing or extra or [None])[0],
        )
    for body in bodies:
        assert body.joint is not None  # only the root body has none
        jid = model.getJointId(body.joint.name)
        _check_joint(urdf, model, jid, body.joint)
        _check_placement(urdf, model.jointPlacements[jid], body, body.joint.name)
        _check_body(urdf, model, jid, body, body.joint.name)


def _check_joint(urdf: Urdf, model: pin.Model, jid: int, joint: Joint) -> None:
    kind = model.joints[jid].shortname()
    wanted = ("JointModelMimic",) if joint.mimic is not None else _KINDS[joint.kind]
    if kind not in wanted:
        raise file_error(
            urdf,
            f"Pinocchio built joint {joint.name!r} as {kind}, the file says {joint.kind}: " + _DIFFERENT,
            joint=joint.name,
        )
    if joint.mimic is not None:
        return
    j, limit = model.joints[jid], joint.limit
    effort, velocity = (np.inf, np.inf) if limit is None else (limit.effort, limit.velocity)  # none: inf
    pairs = {
        "effort limit": (model.effortLimit[j.idx_v], effort),
        "velocity limit": (model.velocityLimit[j.idx_v], velocity),
        "damping": (model.damping[j.idx_v], joint.damping),
        "friction": (model.friction[j.idx_v], joint.friction),
    }
    if joint.kind != "continuous" and limit is not None:
        pairs["lower limit"] = (model.lowerPositionLimit[j.idx_q], limit.lower)
        pairs["upper limit"] = (model.upperPositionLimit[j.idx_q], limit.upper)
    for key, (value, want) in pairs.items():
        if not (value == want or abs(value - want) <= AGREEMENT_RTOL * abs(want)):
            raise file_error(
                urdf,
                f"Pinocchio read joint {joint.name!r} with {key} {value:g}, the file says {want:g}: " + _DIFFERENT,
                joint=joint.name,
            )


def _check_placement(urdf: Urdf, placement: pin.SE3, body: Body, joint: str) -> None:
    scale = 1.0 + float(np.abs(body.xyz).max())
    bad = np.abs(placement.translation - body.xyz).max() > AGREEMENT_RTOL * scale
    if bad or np.abs(placement.rotation - body.rot).max() > AGREEMENT_RTOL:
        raise file_error(
            urdf,
            f"Pinocchio placed joint {joint!r} at {np.round(placement.translation, 9).tolist()} m, "
            f"the file at {np.round(body.xyz, 9).tolist()} m (or rotated otherwise): " + _DIFFERENT,
            joint=joint,
        )


def _check_body(urdf: Urdf, model: pin.Model, jid: int, body: Body, joint: str) -> None:
    """Compare the body's mass, first moment and rotational inertia about the joint frame."""
    inertia = model.inertias[jid]
    m, c = float(inertia.mass), np.array(inertia.lever)
    first, rot = m * c, np.array(inertia.inertia) + m * (c @ c * np.eye(3) - np.outer(c, c))
    tol = AGREEMENT_RTOL * body.scale + 1e-300
    same_mass = abs(m - body.mass) <= tol[0]
    if same_mass and np.abs(first - body.first).max() <= tol[1] and np.abs(rot - body.inertia).max() <= tol[2]:
        return
    link = _culprit(urdf, model, body)
    if not same_mass:
        told = f"with mass {m:.6g} kg, the file says {body.mass:.6g} kg"
        if len(body.links) > 1:
            told += f" (links {', '.join(body.links[:5])} together, moved by joint {joint!r})"
    else:
        told = "with another centre of mass or inertia than the file says"
    raise RobotFileError(f"Pinocchio read link {link!r} {told}: " + _DIFFERENT, path=urdf.source, link=link)


def _culprit(urdf: Urdf, model: pin.Model, body: Body) -> str:
    """The link whose inertial Pinocchio misread: a welded one whose fixed-joint frame differs, else the first."""
    by_child = {j.child: j for j in urdf.joints}
    for link in body.links[1:]:
        joint = by_child[link]
        if not model.existFrame(joint.name, pin.FrameType.FIXED_JOINT):
            continue
        frame = model.frames[model.getFrameId(joint.name, pin.FrameType.FIXED_JOINT)]
        inertial = urdf.links[link]
        want = 0.0 if inertial is None else inertial.mass
        if abs(frame.inertia.mass - want) > AGREEMENT_RTOL * max(abs(want), 1e-300):
            return link
    return body.links[0]
