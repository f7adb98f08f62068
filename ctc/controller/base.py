r"""The base of the controllers: errors by ``pin.difference``, friction compensation, the compiled law.

Every controller maps the measured state and the desired motion to joint torques:

.. math::

    \tau = \kappa(q, \dot q, q_{des}, \dot q_{des}, \ddot q_{des})

with the tracking errors :math:`e = q_{des} \ominus q` (``pin.difference``, so
continuous joints work) and :math:`\dot e = \dot q_{des} - \dot q`.

The controller owns its model: it copies the :class:`~ctc.robot.Robot`'s model it is given (whose model
may differ from the plant's: model mismatch), so the plant never shares it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from functools import cached_property
from typing import cast

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.engines.contract import KernelLaw
from ctc.exceptions import InvalidConfig, InvalidGain
from ctc.gains import DiagonalGains, Gains
from ctc.names import FRICTION_COMPENSATIONS, ControllerKind, FrictionCompensation
from ctc.plant.friction import DEFAULT_SMOOTHING, Friction, friction_of_model
from ctc.robot import Robot

__all__ = ["PAPER_KD", "PAPER_KP", "Controller", "StepFn", "is_builtin"]

#: A controller step: τ [N m] from (q, v, q_des, v_des, a_des), array-likes.
StepFn = Callable[[ArrayLike, ArrayLike, ArrayLike, ArrayLike, ArrayLike], np.ndarray]

#: The gains printed in the paper (Sec. 5): K_p = diag(40, 40), K_d = diag(12.6, 12.6).
PAPER_KP, PAPER_KD = 40.0, 12.6


def is_builtin(controller: object) -> bool:
    """True for a built-in controller class itself (declared ``builtin=True``), not a subclass: its law is compiled."""
    cls = type(controller)
    return isinstance(controller, Controller) and cls.__dict__.get("builtin_class") is cls


class Controller(ABC):
    r"""Base of the built-in controllers: errors by ``pin.difference``, torque by :meth:`torque`.

    Every built-in law adds its model's friction :math:`\hat F` as ``friction_compensation`` says:
    :math:`\hat F(\dot q)` at the measured velocity ("model"), :math:`\hat F(\dot q_{des})` ("desired"),
    or nothing ("none", the paper's eq. (2) literally). :math:`\hat F` is the controller model's URDF
    ``<dynamics damping friction>`` (F_v, F_c; dry friction smoothed as F_c tanh(q̇/ε)), or ``friction``.

    Args:
        robot: the controller's own robot model (may differ from the plant's).
        gains: K_p [1/s²] and K_d [1/s], each (nv, nv).
        friction_compensation: "model", "desired" or "none"; default "model" for computed torque
            and its feed-forward variant, "none" for the PD baselines.
        friction: the model's friction F̂ (default: the URDF's, with ε = 1e-3 rad/s).
        copy_model: work on a copy of the robot's model (the default, so that the plant never shares it by
            accident); False shares the model given (controllers that one kernel batch runs on one model).

    Attributes:
        kind: a short name ("ctc", "feedforward", "pd", "pd_gravity", "adaptive" for the built-in
            controllers, see :data:`~ctc.engines.contract.CONTROLLER_KINDS`), used in summaries; "" for others.
    """

    kind: str = ""
    #: The compensation when none is given.
    default_compensation: FrictionCompensation = "model"
    #: The built-in class itself (a class declared with ``builtin=True``); subclasses inherit it, so
    #: :func:`is_builtin` tells a built-in from a user's variant, whose law may differ.
    builtin_class: type[Controller] | None = None

    def __init_subclass__(cls, builtin: bool = False, **kwargs: object) -> None:
        """Mark the built-in controllers (``class ComputedTorque(Controller, builtin=True)``)."""
        super().__init_subclass__(**kwargs)
        if builtin:
            cls.builtin_class = cls

    def __init__(
        self,
        robot: Robot,
        gains: Gains | DiagonalGains,
        *,
        friction_compensation: FrictionCompensation | None = None,
        friction: Friction | None = None,
        copy_model: bool = True,
    ) -> None:
        if isinstance(gains, DiagonalGains):  # eq. (6)'s per-joint gains: one value is every joint's
            gains = gains.to_gains(robot.nv) if gains.kp.size in (1, robot.nv) else gains.to_gains()
        robot = robot.copy() if copy_model else robot
        if gains.kp.shape != (robot.nv, robot.nv):
            raise InvalidGain(
                "kp",
                gains.kp.tolist(),
                f"gains are for nv = {gains.kp.shape[0]}, robot {robot.name!r} has nv = {robot.nv}",
            )
        compensation = self.default_compensation if friction_compensation is None else friction_compensation
        if compensation not in FRICTION_COMPENSATIONS:
            raise InvalidConfig(
                "controller.friction_compensation", f"unknown compensation {compensation!r}", FRICTION_COMPENSATIONS
            )
        self.robot = robot
        self.gains = gains
        self.friction_compensation: FrictionCompensation = compensation
        self.friction = friction_of_model(robot.model, DEFAULT_SMOOTHING) if friction is None else friction
        if self.friction.nv != robot.nv:
            raise InvalidConfig("controller.friction", f"expected {robot.nv} joints, got {self.friction.nv}")
        self._model = robot.model
        self._kp = gains.kp
        self._kd = gains.kd
        self._compensates = compensation != "none" and not self.friction.is_zero
        self._step: StepFn | None = None  # the one-call step, made at the first call

    def compensation(self, v: np.ndarray, v_des: np.ndarray) -> np.ndarray | None:
        """The friction this law adds [N m], shape (nv,): F̂(v), F̂(v_des), or None (nothing to add)."""
        if not self._compensates:
            return None
        return self.friction.force(v if self.friction_compensation == "model" else v_des)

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

        The built-in controllers themselves (not subclasses) run their law in the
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

        None for a subclass or any other controller: only the built-in classes themselves are
        compiled (:func:`is_builtin`; a subclass may change :meth:`torque`).
        """
        if not is_builtin(self):
            return None
        return KernelLaw(
            cast(ControllerKind, self.kind), self._model, self._kp, self._kd, self._kernel_m0(),
            self.friction_compensation if self._compensates else "none", self.friction,
        )  # fmt: skip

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

    #: The terms of eq. (1) the law cancels with its model (friction is added by :meth:`terms`).
    model_terms: tuple[str, ...] = ()

    def terms(self) -> list[str]:
        """What this controller's law compensates: terms of eq. (1) of its model, and its friction if any."""
        return [*self.model_terms, *(["friction"] if self._compensates else [])]

    def describe(self) -> dict[str, object]:
        """Plain facts for summaries: kind, gains, friction compensation and the terms compensated."""
        return {
            "kind": self.kind,
            **self.gains.as_dict(),
            "friction_compensation": self.friction_compensation,
            "terms": self.terms(),
        }

    def _with_compensation(self, tau: np.ndarray, v: np.ndarray, v_des: np.ndarray) -> np.ndarray:
        comp = self.compensation(v, v_des)
        return tau if comp is None else tau + comp
