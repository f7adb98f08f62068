r"""Payloads: rigid bodies added to links of the plant, never written over them.

A payload of mass m [kg], centre of mass c in the link's frame [m] and inertia I_c about its centre
of mass (in the link's frame) [kg m²] is added to the spatial inertia of the joint that carries the
link: :math:`\mathcal I_j \leftarrow \mathcal I_j + {}^jX_{link} \cdot \mathcal I(m, c, I_c)`. The model
is copied first, so the robot as loaded (the controller's nominal model) keeps its own inertias:
removing the payload is using the original model again, identical to the last bit.

Config: ``payload = { link = "link2", mass = 0.5, com = [0, 0, 0.2], inertia = [ixx, iyy, izz, ixy,
ixz, iyz] }`` (``com`` and ``inertia`` default to zeros: a point mass at the link's origin), or a list
of such tables; on the command line ``--payload MASS@LINK[:x,y,z]``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.plant.friction import FloatArray

_KEYS = ("link", "mass", "com", "inertia")


@dataclass(frozen=True, eq=False)
class Payload:
    """A rigid body added to a link.

    Attributes:
        link: the link (a body frame of the model) that carries it.
        mass: [kg] ≥ 0.
        com: its centre of mass in the link's frame [m], shape (3,).
        inertia: about its centre of mass, in the link's frame, (ixx, iyy, izz, ixy, ixz, iyz) [kg m²].
    """

    link: str
    mass: float
    com: FloatArray
    inertia: FloatArray

    def inertia_matrix(self) -> FloatArray:
        """I_c as a symmetric 3×3 matrix [kg m²]."""
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    def to_dict(self) -> dict[str, Any]:
        """The payload as a config table."""
        return {"link": self.link, "mass": self.mass, "com": self.com.tolist(), "inertia": self.inertia.tolist()}


def _vector(value: Any, size: int, key: str) -> FloatArray:
    ok = isinstance(value, list | tuple) and len(value) == size
    ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) for x in value)
    if not ok:
        raise InvalidConfig(key, f"expected a list of {size} finite numbers, got {value!r}")
    return np.array(value, dtype=float)


def payload_from_dict(table: Mapping[str, Any], where: str = "plant.payload") -> Payload:
    """A payload from its config table, checked (the link's existence is checked by :func:`with_payloads`).

    Raises:
        InvalidConfig: an unknown or missing key, a negative mass, an inertia that is not positive
            semi-definite.
    """
    if not isinstance(table, Mapping):
        raise InvalidConfig(where, f"expected a table {{link = ..., mass = ...}}, got {table!r}")
    for key in table:
        if key not in _KEYS:
            raise InvalidConfig(f"{where}.{key}", "unknown key", _KEYS)
    for key in ("link", "mass"):
        if key not in table:
            raise InvalidConfig(f"{where}.{key}", "missing, required for a payload")
    link, mass = table["link"], table["mass"]
    if not isinstance(link, str) or not link:
        raise InvalidConfig(f"{where}.link", f"expected a link name, got {link!r}")
    if isinstance(mass, bool) or not isinstance(mass, int | float) or not math.isfinite(mass) or mass < 0:
        raise InvalidConfig(f"{where}.mass", f"expected a mass >= 0 [kg], got {mass!r}")
    payload = Payload(
        link=link,
        mass=float(mass),
        com=_vector(table.get("com", [0.0, 0.0, 0.0]), 3, f"{where}.com"),
        inertia=_vector(table.get("inertia", [0.0] * 6), 6, f"{where}.inertia"),
    )
    moments = np.linalg.eigvalsh(payload.inertia_matrix())
    if moments[0] < -1e-12 * max(1.0, float(np.max(np.abs(moments)))):
        raise InvalidConfig(
            f"{where}.inertia", f"expected a positive semi-definite inertia, got principal moments {moments.tolist()}"
        )
    return payload


def payloads_from_config(value: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> tuple[Payload, ...]:
    """The payloads of ``[plant] payload``: one table or a list of tables."""
    if isinstance(value, Mapping):
        return (payload_from_dict(value),)
    if not isinstance(value, list | tuple):
        raise InvalidConfig("plant.payload", f"expected a table or a list of tables, got {value!r}")
    return tuple(payload_from_dict(t, f"plant.payload[{i}]") for i, t in enumerate(value))


def parse_payload_flag(text: str) -> Payload:
    """``MASS@LINK[:x,y,z]`` (``--payload 0.5@link2:0,0,0.2``) as a point-mass payload.

    Raises:
        InvalidConfig: text of another form, named.
    """
    mass_text, at, rest = text.partition("@")
    link, colon, com_text = rest.partition(":")
    try:
        mass = float(mass_text)
        com = [float(x) for x in com_text.split(",")] if colon else [0.0, 0.0, 0.0]
    except ValueError:
        mass, com = math.nan, []
    if not at or not link or not math.isfinite(mass) or len(com) != 3:
        raise InvalidConfig(
            "--payload", f"expected MASS@LINK or MASS@LINK:x,y,z (e.g. 0.5@link2:0,0,0.2), got {text!r}"
        )
    return payload_from_dict({"link": link, "mass": mass, "com": com}, "--payload")


def link_names(model: pin.Model) -> list[str]:
    """The links (body frames) of a model, in frame order."""
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY]


def with_payloads(model: pin.Model, payloads: Sequence[Payload]) -> pin.Model:
    """A copy of ``model`` with the payloads added to the inertias of the joints that carry their links.

    Raises:
        InvalidConfig: a link that the model does not have (the links are listed), or a link fixed to
            the world (a payload there never moves: it cannot change the dynamics).
    """
    out = model.copy()
    for p in payloads:
        if not out.existBodyName(p.link):
            raise InvalidConfig("plant.payload.link", f"no link {p.link!r} in the robot", link_names(out))
        frame = out.frames[out.getBodyId(p.link)]
        if frame.parentJoint == 0:
            raise InvalidConfig(
                "plant.payload.link", f"link {p.link!r} is fixed to the world: a payload on it never moves"
            )
        body = pin.Inertia(p.mass, p.com, p.inertia_matrix())  # about the link's origin, in its frame
        out.inertias[frame.parentJoint] = out.inertias[frame.parentJoint] + frame.placement.act(body)
    return out
