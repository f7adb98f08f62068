"""The joint-space PD baselines: PD scaled by a constant inertia, and PD plus gravity compensation."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.controller.base import Controller
from ctc.gains import DiagonalGains, Gains
from ctc.names import FrictionCompensation
from ctc.plant.friction import Friction
from ctc.robot import Robot

__all__ = ["PD", "PDGravity"]


class PD(Controller, builtin=True):
    r"""Joint-space PD baseline, scaled by a constant inertia so the gains keep their units.

    .. math::

        \tau = M_0\,(K_p e + K_d \dot e), \qquad M_0 = M(q_{ref})

    M_0 [kg m²] is the inertia matrix at the robot's reference configuration, computed
    once: with it K_p [1/s²] and K_d [1/s] mean the same as in eq. (4) for a robot
    near q_ref with no gravity — and nothing else is compensated.
    """

    kind = "pd"
    default_compensation: FrictionCompensation = "none"
    model_terms: tuple[str, ...] = ("M0",)

    def __init__(
        self,
        robot: Robot,
        gains: Gains | DiagonalGains,
        *,
        friction_compensation: FrictionCompensation | None = None,
        friction: Friction | None = None,
        copy_model: bool = True,
    ) -> None:
        super().__init__(
            robot, gains, friction_compensation=friction_compensation, friction=friction, copy_model=copy_model
        )
        self.m0 = pin.crba(self._model, self._data, self.robot.q_ref).copy()  # (nv, nv)
        self._m0kp = self.m0 @ self._kp
        self._m0kd = self.m0 @ self._kd

    def _kernel_m0(self) -> np.ndarray:
        return self.m0

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        e, e_dot = self.errors(q, v, q_des, v_des)
        return self._with_compensation(self._m0kp @ e + self._m0kd @ e_dot, v, v_des)


class PDGravity(PD, builtin=True):
    r"""PD baseline plus gravity compensation: :math:`\tau = M_0 (K_p e + K_d \dot e) + G(q)`."""

    kind = "pd_gravity"
    model_terms: tuple[str, ...] = ("M0", "G")

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        e, e_dot = self.errors(q, v, q_des, v_des)
        tau = self._m0kp @ e + self._m0kd @ e_dot + pin.computeGeneralizedGravity(self._model, self._data, q)
        return self._with_compensation(tau, v, v_des)
