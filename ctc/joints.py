"""Facts of a Pinocchio model's joints that every layer asks: the names of its entries, its mimic joints.

Imports nothing of ctc: the robot, the engines and the controllers all stand on it.
"""

from __future__ import annotations

from typing import Literal

import pinocchio as pin

__all__ = ["entry_names", "has_mimic_joints"]


def has_mimic_joints(model: pin.Model) -> bool:
    """True when some joint of the model mimics another (Pinocchio's ``JointModelMimic``)."""
    return any("Mimic" in model.joints[j].shortname() for j in range(1, model.njoints))


def entry_names(model: pin.Model, space: Literal["q", "v"]) -> list[str]:
    """One name per configuration ("q", length nq) or velocity ("v", length nv) entry of a model.

    A joint with several entries (a continuous joint's cos, sin) names them ``name[0]``, ``name[1]``.
    """
    size = model.nq if space == "q" else model.nv
    names = [""] * size
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        start, width = (j.idx_q, j.nq) if space == "q" else (j.idx_v, j.nv)
        for k in range(width):
            names[start + k] = model.names[jid] + (f"[{k}]" if width > 1 else "")
    return names
