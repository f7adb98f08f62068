r"""Controllers: computed torque (the paper's eqs. 2 and 4) and two baselines.

Every controller maps the measured state and the desired motion to joint torques:

.. math::

    \tau = \kappa(q, \dot q, q_{des}, \dot q_{des}, \ddot q_{des})

with the tracking errors :math:`e = q_{des} \ominus q` (``pin.difference``, so
continuous joints work) and :math:`\dot e = \dot q_{des} - \dot q`.

The controller owns its model: pass a :class:`~ctc.robot.Robot` whose model may
differ from the plant's (model mismatch) — the simulator never shares one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from functools import cached_property
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.engines.contract import CONTROLLER_KINDS, ControllerKind, KernelLaw
from ctc.exceptions import InvalidConfig, InvalidGain
from ctc.gains import Gains
from ctc.robot import Robot

#: A controller step: τ [N m] from (q, v, q_des, v_des, a_des), array-likes.
StepFn = Callable[[ArrayLike, ArrayLike, ArrayLike, ArrayLike, ArrayLike], np.ndarray]

#: The gains printed in the paper (Sec. 5): K_p = diag(40, 40), K_d = diag(12.6, 12.6).
PAPER_KP = 40.0
PAPER_KD = 12.6


class Controller(ABC):
    """Base of the built-in controllers: errors by ``pin.difference``, torque by :meth:`torque`.

    Attributes:
        robot: the controller's own robot model (may differ from the plant's).
        gains: K_p [1/s²] and K_d [1/s], each (nv, nv).
        kind: a short name ("ctc", "pd", "pd_gravity" for the built-in controllers, see
            :data:`~ctc.engines.contract.CONTROLLER_KINDS`), used in summaries; "" for others.
    """

    kind: str = ""

    def __init__(self, robot: Robot, gains: Gains) -> None:
        if gains.kp.shape != (robot.nv, robot.nv):
            raise InvalidGain(
                "kp",
                gains.kp.tolist(),
                f"gains are for nv = {gains.kp.shape[0]}, robot {robot.name!r} has nv = {robot.nv}",
            )
        self.robot = robot
        self.gains = gains
        self._model = robot.model
        self._kp = gains.kp
        self._kd = gains.kd
        self._step: StepFn | None = None  # the one-call step, made at the first call

    @cached_property
    def _data(self) -> pin.Data:
        """The controller's own ``pin.Data``, made at first use (a batch of kernel runs never needs one)."""
        return self.robot.data()

    def errors(
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Tracking errors e = q_des ⊖ q [rad], ė = q̇_des − q̇ [rad/s], each shape (nv,)."""
        return pin.difference(self._model, q, q_des), v_des - v

    @abstractmethod
    def torque(
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        """Joint torques τ [N m], shape (nv,).

        Args:
            q: measured configuration, shape (nq,).
            v: measured velocity [rad/s], shape (nv,).
            q_des: desired configuration, shape (nq,).
            v_des: desired velocity [rad/s], shape (nv,).
            a_des: desired acceleration [rad/s²], shape (nv,).
        """

    def __call__(self, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike, a_des: ArrayLike) -> np.ndarray:
        """One controller step: τ [N m], shape (nv,), from array-likes (arguments as :meth:`torque`).

        ComputedTorque, PD and PDGravity themselves (not subclasses) run their law in the
        compiled kernel (:class:`ctc.engines.kernel.ControlLaw`, equal to :meth:`torque` to round-off)
        when it is built; any other controller calls its own :meth:`torque`. The simulator's
        Python loop calls ``torque`` directly.
        """
        step = self._step
        if step is None:
            step = self._step = self._make_step()
        return step(q, v, q_des, v_des, a_des)

    def kernel_law(self) -> KernelLaw | None:
        """The law the compiled kernel runs for this controller: its kind, model and gains.

        None for a subclass or any other controller: only ComputedTorque, PD and PDGravity
        themselves are compiled (a subclass may change :meth:`torque`).
        """
        if not is_builtin(self):
            return None
        return KernelLaw(cast(ControllerKind, self.kind), self._model, self._kp, self._kd, self._kernel_m0())

    def _kernel_m0(self) -> np.ndarray:
        """M_0 [kg m²] of the PD laws, shape (nv, nv) (zeros: computed torque has none)."""
        return np.zeros((self.robot.nv, self.robot.nv))

    def _make_step(self) -> StepFn:
        from ctc.engines import kernel

        law = self.kernel_law()
        if law is not None and kernel.available():
            return kernel.ControlLaw(law)
        return self._torque_of_array_likes

    def _torque_of_array_likes(
        self, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike, a_des: ArrayLike
    ) -> np.ndarray:
        f = np.asarray
        return self.torque(f(q, float), f(v, float), f(q_des, float), f(v_des, float), f(a_des, float))

    def describe(self) -> dict[str, object]:
        """Plain facts for summaries: kind and gains."""
        return {"kind": self.kind, **self.gains.as_dict()}


class ComputedTorque(Controller):
    r"""Computed-torque control: inverse dynamics inner loop, PD + feed-forward outer loop.

    .. math::

        y = \ddot q_{des} + K_d \dot e + K_p e \qquad \text{(eq. 4)}

        \tau = M(q)\, y + C(q, \dot q)\,\dot q + G(q) \qquad \text{(eq. 2)}

    computed in one RNEA pass, ``rnea(q, q̇, y)``. With the exact model the error obeys
    ë + K_d ė + K_p e = 0 (eq. 5). Friction, if the plant has any, is not compensated
    (as in the paper's eq. 2).
    """

    kind = "ctc"

    def outer_loop(self, e: np.ndarray, e_dot: np.ndarray, a_des: np.ndarray) -> np.ndarray:
        """The commanded acceleration y of eq. (4) [rad/s²], shape (nv,)."""
        return a_des + self._kd @ e_dot + self._kp @ e  # (nv,)

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        e, e_dot = self.errors(q, v, q_des, v_des)
        return pin.rnea(self._model, self._data, q, v, self.outer_loop(e, e_dot, a_des))

    def torque_explicit(
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        """The same τ from CRBA M, the Coriolis matrix C and the gravity G, term by term (eq. 2)."""
        e, e_dot = self.errors(q, v, q_des, v_des)
        y = self.outer_loop(e, e_dot, a_des)
        m = pin.crba(self._model, self._data, q)  # (nv, nv)
        c = pin.computeCoriolisMatrix(self._model, self._data, q, v)  # (nv, nv)
        g = pin.computeGeneralizedGravity(self._model, self._data, q)  # (nv,)
        return m @ y + c @ v + g


class PD(Controller):
    r"""Joint-space PD baseline, scaled by a constant inertia so the gains keep their units.

    .. math::

        \tau = M_0\,(K_p e + K_d \dot e), \qquad M_0 = M(q_{ref})

    M_0 [kg m²] is the inertia matrix at the robot's reference configuration, computed
    once: with it K_p [1/s²] and K_d [1/s] mean the same as in eq. (4) for a robot
    near q_ref with no gravity — and nothing else is compensated.
    """

    kind = "pd"

    def __init__(self, robot: Robot, gains: Gains) -> None:
        super().__init__(robot, gains)
        self.m0 = pin.crba(self._model, self._data, robot.q_ref).copy()  # (nv, nv)
        self._m0kp = self.m0 @ self._kp
        self._m0kd = self.m0 @ self._kd

    def _kernel_m0(self) -> np.ndarray:
        return self.m0

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        e, e_dot = self.errors(q, v, q_des, v_des)
        return self._m0kp @ e + self._m0kd @ e_dot


class PDGravity(PD):
    r"""PD baseline plus gravity compensation: :math:`\tau = M_0 (K_p e + K_d \dot e) + G(q)`."""

    kind = "pd_gravity"

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        return super().torque(q, v, q_des, v_des, a_des) + pin.computeGeneralizedGravity(self._model, self._data, q)


def _registry(*classes: type[Controller]) -> dict[str, type[Controller]]:
    """The classes by kind, in the order of CONTROLLER_KINDS: one class for each kind, or an error at import."""
    by_kind = {c.kind: c for c in classes}
    if sorted(by_kind) != sorted(CONTROLLER_KINDS) or len(classes) != len(CONTROLLER_KINDS):
        raise ImportError(f"ctc.controller: expected one class per kind of {CONTROLLER_KINDS}, got {sorted(by_kind)}")
    return {kind: by_kind[kind] for kind in CONTROLLER_KINDS}


#: The built-in controllers by kind (the kinds of :data:`~ctc.engines.contract.CONTROLLER_KINDS`, in order).
CONTROLLERS: dict[str, type[Controller]] = _registry(ComputedTorque, PD, PDGravity)


def is_builtin(controller: object) -> bool:
    """True for ComputedTorque, PD and PDGravity themselves (not subclasses): their law is also compiled."""
    return any(type(controller) is cls for cls in CONTROLLERS.values())


def make_controller(kind: str, robot: Robot, gains: Gains) -> Controller:
    """Build a built-in controller by its kind ("ctc", "pd", "pd_gravity")."""
    if kind not in CONTROLLERS:
        raise InvalidConfig("controller.kind", f"unknown controller {kind!r}", valid=sorted(CONTROLLERS))
    return CONTROLLERS[kind](robot, gains)
