r"""The regressor of eq. (1.a), τ = Y(q, q̇, q̈) Φ, from Pinocchio, with optional friction columns.

Standard parameters. Each moving body (the links a joint carries, merged through fixed joints)
has ten inertial parameters, in Pinocchio's order (``Inertia.toDynamicParameters``), about the
*joint frame* j (whose origin and axes are those of the joint's child link):

.. math::

    \phi_j = [m,\ m c_x,\ m c_y,\ m c_z,\ I_{xx},\ I_{xy},\ I_{yy},\ I_{xz},\ I_{yz},\ I_{zz}]

with m [kg], m c [kg m] the first moments and I [kg m²] the inertia about the frame's origin
(not the centre of mass; note I_xy before I_yy). They are named after the joint's child link:
``m_link2``, ``mx_link2`` (= m·c_x), ``my_link2``, ``mz_link2``, ``Ixx_link2``, ``Ixy_link2``,
``Iyy_link2``, ``Ixz_link2``, ``Iyz_link2``, ``Izz_link2``.

Friction columns (optional, named after the joint), per joint i, in this order after the
inertial ones:

.. math::

    F_i(\dot q_i) = f_{v,i}\,\dot q_i + f_{c,i}\,\tanh(\dot q_i/\varepsilon) + f_{0,i}

``fv_joint1`` [N m s/rad], ``fc_joint1`` [N m] (Coulomb, ``sign`` when ε = 0) and ``f0_joint1``
[N m] (a constant offset, e.g. a sensor bias). The plant's friction (:mod:`ctc.plant.friction`)
is the first two with ε = 1 mm/s by default.

Rows of a stacked regressor are sample-major: row ``k·nv + i`` is joint i at sample k, so a
stacked prediction reshapes to (N, nv).

The Slotine–Li (mixed) regressor of adaptive control,
:math:`Y(q, \dot q, \dot q_r, \ddot q_r)\,\Phi = M(q)\ddot q_r + C(q, \dot q)\dot q_r + G(q)`,
comes from three standard-regressor calls by polarisation. Pinocchio's C is the
Christoffel form, so :math:`B(v, w) = C(q, v)\,w` is bilinear and symmetric and

.. math::

    C(q, \dot q)\,\dot q_r = \tfrac14\left[h(\dot q + \dot q_r) - h(\dot q - \dot q_r)\right],
    \qquad h(v) = C(q, v)\,v,

where :math:`Y(q, v, 0)\,\Phi = h(v) + G(q)`: the gravity cancels in the difference.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ctc.exceptions import InvalidConfig
from ctc.robot import Robot

FloatArray = NDArray[np.float64]

#: The ten inertial parameters of a body, in Pinocchio's order, by name prefix.
INERTIAL_PREFIXES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
#: The friction column kinds, in column order, and their name prefixes.
FRICTION_KINDS = ("viscous", "coulomb", "offset")
FRICTION_PREFIXES = {"viscous": "fv", "coulomb": "fc", "offset": "f0"}
#: Default smoothing ε of the Coulomb column [rad/s]: the plant's default (ctc.plant.friction).
DEFAULT_COULOMB_SMOOTHING = 1e-3


@dataclass(frozen=True)
class FrictionColumns:
    """Which friction columns the regressor carries, and the smoothing of the Coulomb one.

    Attributes:
        kinds: a subset of ``("viscous", "coulomb", "offset")``, stored in that order.
        smoothing: ε [rad/s] of tanh(q̇/ε) in the Coulomb column; 0 means sign(q̇).
    """

    kinds: tuple[str, ...] = ()
    smoothing: float = DEFAULT_COULOMB_SMOOTHING

    def __post_init__(self) -> None:
        """Check the kinds (known, no repeats) and the smoothing (finite, ≥ 0); order the kinds."""
        kinds = (self.kinds,) if isinstance(self.kinds, str) else tuple(self.kinds)
        for k in kinds:
            if k not in FRICTION_KINDS:
                raise InvalidConfig("friction", f"unknown friction column {k!r}", valid=FRICTION_KINDS)
        if len(set(kinds)) != len(kinds):
            raise InvalidConfig("friction", f"a friction column is repeated in {list(kinds)}", valid=FRICTION_KINDS)
        object.__setattr__(self, "kinds", tuple(k for k in FRICTION_KINDS if k in kinds))
        eps = self.smoothing
        if isinstance(eps, bool) or not isinstance(eps, int | float) or not np.isfinite(eps) or eps < 0:
            raise InvalidConfig("coulomb_smoothing", f"expected a number >= 0 [rad/s] (0: sign), got {eps!r}")
        object.__setattr__(self, "smoothing", float(eps))

    @classmethod
    def parse(cls, text: str, smoothing: float = DEFAULT_COULOMB_SMOOTHING) -> FrictionColumns:
        """From the CLI form ``"viscous,coulomb,offset"`` (any subset; empty or ``"none"`` for none)."""
        parts = [p.strip() for p in text.split(",") if p.strip()]
        return cls(tuple(p for p in parts if p != "none"), smoothing)

    def names(self, dof_names: Sequence[str]) -> list[str]:
        """Column names: ``fv_<joint>`` for every joint, then ``fc_<joint>``, then ``f0_<joint>``."""
        return [f"{FRICTION_PREFIXES[k]}_{j}" for k in self.kinds for j in dof_names]

    def count(self, nv: int) -> int:
        """Number of friction columns for nv joints."""
        return len(self.kinds) * nv

    def coulomb_shape(self, v: FloatArray) -> FloatArray:
        """tanh(q̇/ε), or sign(q̇) when ε = 0, elementwise (dimensionless)."""
        return np.sign(v) if self.smoothing == 0 else np.tanh(v / self.smoothing)

    def columns(self, v: FloatArray) -> FloatArray:
        """The friction block of the regressor at velocities v [rad/s], shape (N, nv) → (N, nv, k·nv).

        Block ``kind`` is diagonal: entry (i, i) is q̇_i, tanh(q̇_i/ε) or 1.
        """
        n, nv = v.shape
        out = np.zeros((n, nv, self.count(nv)))
        diag = np.arange(nv)
        for b, kind in enumerate(self.kinds):
            value = {"viscous": v, "coulomb": self.coulomb_shape(v), "offset": np.ones_like(v)}[kind]  # (N, nv)
            out[:, diag, b * nv + diag] = value
        return out

    def force(self, values: FloatArray, v: FloatArray) -> FloatArray:
        """F(q̇) [N m] for the coefficient vector ``values`` (k·nv,) at velocities v, shape (N, nv) → (N, nv)."""
        nv = v.shape[1]
        out = np.zeros_like(v)
        for b, kind in enumerate(self.kinds):
            coef = values[b * nv : (b + 1) * nv]
            shape = {"viscous": v, "coulomb": self.coulomb_shape(v), "offset": np.ones_like(v)}[kind]
            out += coef * shape
        return out


def body_link_names(model: pin.Model) -> list[str]:
    """The child link of each moving joint (the first body frame the joint carries), length njoints − 1."""
    names: list[str] = []
    for jid in range(1, model.njoints):
        bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == jid]
        names.append(bodies[0] if bodies else model.names[jid])
    return names


def inertial_names(model: pin.Model) -> list[str]:
    """The 10·(njoints − 1) standard inertial parameter names, e.g. ``mx_link2`` (see the module docstring)."""
    return [f"{p}_{link}" for link in body_link_names(model) for p in INERTIAL_PREFIXES]


def inertial_parameters(model: pin.Model) -> FloatArray:
    """The model's standard inertial parameters Φ, shape (10·(njoints − 1),), in Pinocchio's order."""
    return np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)])


def joint_torque_regressor(model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
    """Pinocchio's Y(q, v, a), always 2-D: shape (nv, 10·(njoints − 1)) (Pinocchio returns 1-D for nv = 1)."""
    y = pin.computeJointTorqueRegressor(model, data, q, v, a)
    return np.array(y, dtype=float).reshape(model.nv, 10 * (model.njoints - 1))


def mixed_regressor(
    model: pin.Model, data: pin.Data, q: FloatArray, v: FloatArray, v_r: FloatArray, a_r: FloatArray
) -> FloatArray:
    """The Slotine–Li regressor of the inertial parameters, shape (nv, 10·(njoints − 1)), by polarisation.

    Y(q, q̇, q̇_r, q̈_r) Φ = M(q) q̈_r + C(q, q̇) q̇_r + G(q) (module docstring): three calls of
    Pinocchio's regressor, for a controller that holds a ``pin.Model`` (no friction columns).
    """
    zero = np.zeros(model.nv)
    y_acc = joint_torque_regressor(model, data, q, zero, a_r)  # M q̈_r + G
    y_plus = joint_torque_regressor(model, data, q, v + v_r, zero)  # h(v + v_r) + G
    y_minus = joint_torque_regressor(model, data, q, v - v_r, zero)  # h(v − v_r) + G
    return y_acc + 0.25 * (y_plus - y_minus)


def _as_rows(name: str, x: ArrayLike, width: int) -> FloatArray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != width:
        raise InvalidConfig(name, f"expected shape ({width},) or (N, {width}), got {np.shape(x)}")
    return arr


class Regressor:
    r"""The regressor of a robot: τ = Y(q, q̇, q̈) Φ + τ_armature, with Φ = [inertial; friction].

    ``rnea`` includes the model's ``armature`` (rotor inertia, diagonal) but the regressor does
    not: :meth:`known_torque` is that term (zero for most URDFs), treated as known.

    Args:
        robot: the robot (its model's kinematics and gravity; the inertias are the nominal Φ).
        friction: friction columns to append (default none).

    Attributes:
        robot: the robot.
        friction: the friction columns.
        names: the p parameter names, inertial then friction.
        n_inertial: 10·(njoints − 1).
    """

    def __init__(self, robot: Robot, friction: FrictionColumns | None = None) -> None:
        self.robot = robot
        self.friction = friction or FrictionColumns()
        self._model = robot.model
        self._data = robot.model.createData()
        self.n_inertial = 10 * (robot.model.njoints - 1)
        self.names = inertial_names(robot.model) + self.friction.names(robot.dof_names)
        self._armature = np.array(robot.model.armature, dtype=float)  # (nv,)

    @property
    def nv(self) -> int:
        """Number of joints (rows per sample)."""
        return self._model.nv

    @property
    def size(self) -> int:
        """Number of standard parameters p (columns)."""
        return len(self.names)

    def nominal(self) -> FloatArray:
        """Φ of the robot as loaded, shape (p,): its inertias, the URDF's damping (f_v) and friction (f_c), f_0 = 0."""
        nv = self.nv
        table = {
            "viscous": np.array(self._model.damping, dtype=float),
            "coulomb": np.array(self._model.friction, dtype=float),
            "offset": np.zeros(nv),
        }
        return np.concatenate([inertial_parameters(self._model), *(table[k] for k in self.friction.kinds)])

    def standard(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Y(q, v, a) at one state, shape (nv, p).

        Args:
            q: configuration [rad], shape (nq,).
            v: velocity [rad/s], shape (nv,).
            a: acceleration [rad/s²], shape (nv,).
        """
        return self.stacked(q, v, a)

    def stacked(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """Y stacked over N samples, shape (N·nv, p), row k·nv + i = joint i at sample k.

        Args:
            q: configurations [rad], shape (N, nq) (or (nq,)).
            v: velocities [rad/s], shape (N, nv).
            a: accelerations [rad/s²], shape (N, nv).
        """
        qs = _as_rows("q", q, self._model.nq)
        vs, as_ = _as_rows("v", v, self.nv), _as_rows("a", a, self.nv)
        if not len(qs) == len(vs) == len(as_):
            raise InvalidConfig("q, v, a", f"expected the same number of rows, got {len(qs)}, {len(vs)}, {len(as_)}")
        out = np.empty((len(qs), self.nv, self.size))
        for k in range(len(qs)):
            out[k, :, : self.n_inertial] = joint_torque_regressor(self._model, self._data, qs[k], vs[k], as_[k])
        if self.friction.kinds:
            out[:, :, self.n_inertial :] = self.friction.columns(vs)
        return out.reshape(len(qs) * self.nv, self.size)

    def mixed(self, q: ArrayLike, v: ArrayLike, v_r: ArrayLike, a_r: ArrayLike) -> FloatArray:
        r"""The Slotine–Li regressor Y(q, q̇, q̇_r, q̈_r), shape (nv, p), by polarisation (module docstring).

        .. math::

            Y\,\Phi = M(q)\,\ddot q_r + C(q, \dot q)\,\dot q_r + G(q) + F(\dot q)

        The friction columns, if any, are evaluated at the measured velocity q̇.

        Args:
            q: configuration [rad], shape (nq,).
            v: measured velocity q̇ [rad/s], shape (nv,).
            v_r: reference velocity q̇_r [rad/s], shape (nv,).
            a_r: reference acceleration q̈_r [rad/s²], shape (nv,).
        """
        q_, v_, vr, ar = (np.asarray(x, dtype=float) for x in (q, v, v_r, a_r))
        out = np.empty((self.nv, self.size))
        out[:, : self.n_inertial] = mixed_regressor(self._model, self._data, q_, v_, vr, ar)
        if self.friction.kinds:
            out[:, self.n_inertial :] = self.friction.columns(v_[None, :])[0]
        return out

    def known_torque(self, a: ArrayLike) -> FloatArray:
        """The armature term diag(armature)·q̈ [N m], shape like ``a`` ((nv,) or (N, nv)): in rnea, not in Y."""
        return self._armature * np.asarray(a, dtype=float)

    def torque(self, parameters: ArrayLike, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> FloatArray:
        """τ = Y Φ + armature·a [N m], shape (N, nv), for the standard parameters Φ (p,)."""
        y = self.stacked(q, v, a)
        a_rows = _as_rows("a", a, self.nv)
        return (y @ np.asarray(parameters, dtype=float)).reshape(len(a_rows), self.nv) + self.known_torque(a_rows)


def random_states(robot: Robot, n: int, rng: np.random.Generator) -> tuple[FloatArray, FloatArray, FloatArray]:
    """N random states (q, v, a), shapes (n, nq), (n, nv), (n, nv): positions inside the limits.

    A joint angle is uniform within its position limits, or within [−π, π] when it has none
    (continuous joints, or limits that are not a range); v and a are standard normal [rad/s, rad/s²].
    """
    from ctc.trajectories import velocity_coordinate_limits

    lower, upper = velocity_coordinate_limits(robot)
    ranged = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
    lower = np.maximum(np.where(ranged, lower, -np.pi), -np.pi)
    upper = np.minimum(np.where(ranged, upper, np.pi), np.pi)
    x = rng.uniform(lower, upper, size=(n, robot.nv))
    neutral = pin.neutral(robot.model)
    q = np.array([pin.integrate(robot.model, neutral, row) for row in x]).reshape(n, robot.nq)
    return q, rng.standard_normal((n, robot.nv)), rng.standard_normal((n, robot.nv))
