r"""Payloads: rigid bodies added to links of the plant, never written over them.

A payload of mass m [kg], centre of mass c in the link's frame [m] and inertia I_c about its centre
of mass (in the link's frame) [kg m²] is added to the spatial inertia of the joint that carries the
link: :math:`\mathcal I_j \leftarrow \mathcal I_j + {}^jX_{link} \cdot \mathcal I(m, c, I_c)`. The model
is copied first, so the robot as loaded (the controller's nominal model) keeps its own inertias:
removing the payload is using the original model again, identical to the last bit.

Spec: ``payload = { link = "link2", mass = 0.5, com = [0, 0, 0.2], inertia = [ixx, iyy, izz, ixy,
ixz, iyz] }`` (``com`` defaults to the link's origin; without ``inertia``, a point mass), or a list of
such tables; in Python ``ctc.Payload("link2", 0.5, (0, 0, 0.2))``; on the command line
``--payload MASS@LINK[:x,y,z]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.plant.friction import FloatArray


def _vector(value: object, size: int, key: str) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=float) if isinstance(value, list | tuple | np.ndarray) else None
    if arr is None or arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise InvalidConfig(key, f"expected a list of {size} finite numbers, got {value!r}")
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Payload:
    """A rigid body added to a link: ``Payload("link2", 0.5, com=(0, 0, 0.2))``.

    Attributes:
        link: the link (a body frame of the model) that carries it.
        mass: [kg] ≥ 0.
        com: its centre of mass in the link's frame [m], (x, y, z).
        inertia: about its centre of mass, in the link's frame, (ixx, iyy, izz, ixy, ixz, iyz) [kg m²],
            positive semi-definite; None: a point mass.

    Raises:
        InvalidConfig: an empty link name, a mass that is negative or not finite, a centre of mass or an
            inertia of the wrong length or not finite, an inertia that is not positive semi-definite, a mass
            and centre of mass whose inertia about the link's origin overflows (the key named: ``mass``,
            ``com``, ``inertia``).
    """

    link: str
    mass: float = field(metadata={"what": "a mass >= 0 [kg]"})
    com: tuple[float, float, float] | tuple[float, ...] = field(
        default=(0.0, 0.0, 0.0), metadata={"what": "3 numbers [m]"}
    )
    inertia: tuple[float, ...] | None = field(default=None, metadata={"what": "6 numbers [kg m^2]"})

    def __post_init__(self) -> None:
        """Check the values; store the vectors as tuples of floats."""
        if not isinstance(self.link, str) or not self.link:
            raise InvalidConfig("link", f"expected a link name, got {self.link!r}")
        m = self.mass
        if isinstance(m, bool) or not isinstance(m, int | float) or not math.isfinite(m) or m < 0:
            raise InvalidConfig("mass", f"expected a mass >= 0 [kg], got {m!r}")
        object.__setattr__(self, "mass", float(m))
        object.__setattr__(self, "com", _vector(self.com, 3, "com"))
        c = np.array(self.com)
        with np.errstate(over="ignore", invalid="ignore"):  # what the origin's inertia adds: m c, m (|c|² 1 − c cᵀ)
            about_origin = m * c, m * (float(c @ c) * np.eye(3) - np.outer(c, c))
        if not all(np.all(np.isfinite(x)) for x in about_origin):
            raise InvalidConfig(
                "mass", f"mass {m:g} kg at com {list(self.com)} m has an inertia about the link's origin that is not "
                "finite (m |c|^2 overflows)"
            )  # fmt: skip
        if self.inertia is not None:
            object.__setattr__(self, "inertia", _vector(self.inertia, 6, "inertia"))
            moments = np.linalg.eigvalsh(self.inertia_matrix())
            if moments[0] < -1e-12 * max(1.0, float(np.max(np.abs(moments)))):
                raise InvalidConfig(
                    "inertia", f"expected a positive semi-definite inertia, got principal moments {moments.tolist()}"
                )

    def inertia_matrix(self) -> FloatArray:
        """I_c as a symmetric 3×3 matrix [kg m²] (zeros for a point mass)."""
        if self.inertia is None:
            return np.zeros((3, 3))
        ixx, iyy, izz, ixy, ixz, iyz = self.inertia
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])

    def to_dict(self) -> dict[str, Any]:
        """The payload as a spec table."""
        table: dict[str, Any] = {"link": self.link, "mass": self.mass, "com": list(self.com)}
        if self.inertia is not None:
            table["inertia"] = list(self.inertia)
        return table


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
    try:
        return Payload(link, mass, tuple(com))
    except InvalidConfig as err:
        raise InvalidConfig(f"--payload {err.key}", str(err).split(": ", 1)[1]) from None


def link_names(model: pin.Model) -> list[str]:
    """The links (body frames) of a model, in frame order."""
    return [f.name for f in model.frames if f.type == pin.FrameType.BODY]


def with_payloads(model: pin.Model, payloads: Sequence[Payload]) -> pin.Model:
    """A copy of ``model`` with the payloads added to the inertias of the joints that carry their links.

    Raises:
        InvalidConfig: a link that the model does not have (the links are listed), a link fixed to the
            world (a payload there never moves: it cannot change the dynamics), or a joint whose inertia
            with the payloads is not finite (``plant.payload``).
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
        body = pin.Inertia(p.mass, np.array(p.com), p.inertia_matrix())  # about the link's origin, in its frame
        out.inertias[frame.parentJoint] = out.inertias[frame.parentJoint] + frame.placement.act(body)
        if not np.all(np.isfinite(out.inertias[frame.parentJoint].toDynamicParameters())):
            raise InvalidConfig(
                "plant.payload", f"the inertia of joint {out.names[frame.parentJoint]!r} with the payloads on "
                f"{p.link!r} is not finite (masses {p.mass:g} kg and up overflow)"
            )  # fmt: skip
    return out
