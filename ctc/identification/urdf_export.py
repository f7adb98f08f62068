"""Writing identified inertias and friction back into a copy of the robot's URDF.

Pinocchio merges the links a joint carries through fixed joints into one body, expressed in the
joint frame, which is the frame of the joint's child link. So each identified body is written as
the ``<inertial>`` of that child link (mass, centre of mass as ``<origin xyz>``, inertia about the
centre of mass with ``rpy = 0``), and the ``<inertial>`` of the links fixed to it is removed (their
mass is in the body now). Links of joints that were locked at load time keep their URDF inertial:
they are the body's fixed part (:func:`locked_parts`), not fitted. ``<dynamics damping friction>``
of each joint gets the identified viscous and Coulomb coefficients when they were identified.

Relative mesh paths are made absolute (against the original URDF's folder), and ``package://``
paths that resolve in the robot's package folders too, so the copy loads from anywhere.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from ctc.exceptions import RobotFileError
from ctc.regressor import FloatArray
from ctc.robot import Robot


def locked_parts(robot: Robot) -> FloatArray | None:
    """The fixed part of each body (10 parameters, in its joint frame) from joints locked at load, or None.

    A locked joint's body (its links, at the reference configuration) belongs to the nearest
    joint above it that is not locked; shape (njoints − 1, 10) of the robot's (reduced) model.
    """
    if robot.unlocked is None:
        return None
    full, q_full = robot.unlocked
    data = full.createData()
    pin.forwardKinematics(full, data, q_full)
    reduced = robot.model
    body_of = {reduced.names[j]: j - 1 for j in range(1, reduced.njoints)}
    locked = set(robot.locked_joints)
    out = np.zeros((reduced.njoints - 1, 10))
    for k in range(1, full.njoints):
        if full.names[k] not in locked:
            continue
        parent = full.parents[k]
        while parent != 0 and full.names[parent] in locked:
            parent = full.parents[parent]
        if parent == 0:
            continue  # fixed to the world: it never moves
        placement = data.oMi[parent].actInv(data.oMi[k])  # joint k's frame in its carrier's
        out[body_of[full.names[parent]]] += placement.act(full.inertias[k]).toDynamicParameters()
    return out


def _fmt(x: float) -> str:
    return repr(float(x))  # shortest round-trip decimal, no blanks (urdfdom drops "2.0 ")


def _inertial_element(params: FloatArray) -> etree._Element:
    """An ``<inertial>`` of ten parameters about the link frame (mass, com, inertia about the com)."""
    inertia = pin.Inertia.FromDynamicParameters(np.asarray(params, dtype=float))
    com = np.asarray(inertia.lever)
    ic = np.asarray(inertia.inertia)  # about the com, link axes
    el = etree.Element("inertial")
    etree.SubElement(el, "origin", xyz=" ".join(_fmt(c) for c in com), rpy="0 0 0")
    etree.SubElement(el, "mass", value=_fmt(inertia.mass))
    etree.SubElement(
        el,
        "inertia",
        ixx=_fmt(ic[0, 0]),
        ixy=_fmt(ic[0, 1]),
        ixz=_fmt(ic[0, 2]),
        iyy=_fmt(ic[1, 1]),
        iyz=_fmt(ic[1, 2]),
        izz=_fmt(ic[2, 2]),
    )
    return el


def _set_inertial(link: etree._Element, params: FloatArray) -> None:
    old = link.find("inertial")
    new = _inertial_element(params)
    if old is None:
        link.insert(0, new)
    else:
        link.replace(old, new)


def _package_file(rest: str, dirs: tuple[str, ...]) -> Path | None:
    """The file of ``package://rest`` in one of the package folders (with or without the package name)."""
    for base in dirs:
        for candidate in (Path(base) / rest, Path(base) / rest.partition("/")[2]):
            if candidate.is_file():
                return candidate.resolve()
    return None


def _absolute_meshes(root: etree._Element, robot: Robot, folder: Path) -> None:
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            found = _package_file(name[len("package://") :], robot.package_dirs)
            if found is not None:
                mesh.set("filename", str(found))
        elif name and not name.startswith(("/", "file://")):
            mesh.set("filename", str((folder / name).resolve()))


def write_urdf(
    robot: Robot,
    free: FloatArray,
    path: str | os.PathLike,
    *,
    viscous: FloatArray | None = None,
    coulomb: FloatArray | None = None,
) -> Path:
    """Write a copy of the robot's URDF with the given bodies and friction (module docstring).

    Args:
        robot: the robot (its URDF file is the template).
        free: each body's fitted parameters (without locked parts), shape (njoints − 1, 10).
        path: the file to write.
        viscous: f_v per joint [N m s/rad] (``<dynamics damping>``), or None to keep the URDF's.
        coulomb: f_c per joint [N m] (``<dynamics friction>``), or None to keep the URDF's.

    Raises:
        RobotFileError: the robot has no URDF file, or a joint of the model is not in it.
    """
    if robot.urdf_path is None:
        raise RobotFileError(f"robot {robot.name!r} has no URDF file to write the identified parameters into")
    src = Path(robot.urdf_path)
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_blank_text=True)
    tree = etree.parse(str(src), parser)
    root = tree.getroot()
    joints = {el.get("name"): el for el in root.iterchildren("joint")}
    links = {el.get("name"): el for el in root.iterchildren("link")}
    children: dict[str, list[etree._Element]] = {}
    for el in joints.values():
        parent = el.find("parent")
        if parent is not None:
            children.setdefault(parent.get("link", ""), []).append(el)
    model = robot.model
    for b in range(model.njoints - 1):
        name = model.names[b + 1]
        joint = joints.get(name)
        child_el = None if joint is None else joint.find("child")
        child = None if child_el is None else child_el.get("link")
        if joint is None or child is None:
            raise RobotFileError(f"joint {name!r} of the model is not in the URDF", path=str(src), joint=name)
        _set_inertial(links[child], free[b])
        stack = [child]
        while stack:  # links fixed to the child: their mass is in the body now
            for sub in children.get(stack.pop(), []):
                sub_child = sub.find("child")
                if sub.get("type") == "fixed" and sub_child is not None:
                    link = links[str(sub_child.get("link", ""))]
                    inertial = link.find("inertial")
                    if inertial is not None:
                        link.remove(inertial)
                    stack.append(str(link.get("name", "")))
        idx = model.joints[b + 1].idx_v
        if viscous is not None or coulomb is not None:
            found = joint.find("dynamics")
            dyn = etree.SubElement(joint, "dynamics") if found is None else found
            if viscous is not None:
                dyn.set("damping", _fmt(viscous[idx]))
            if coulomb is not None:
                dyn.set("friction", _fmt(coulomb[idx]))
    _absolute_meshes(root, robot, src.parent)
    note = etree.Comment(f" inertias and friction identified by ctc identify; template {src} ")
    root.insert(0, note)
    out = Path(path)
    out.write_bytes(etree.tostring(tree, xml_declaration=True, encoding="utf-8", pretty_print=True))
    return out
