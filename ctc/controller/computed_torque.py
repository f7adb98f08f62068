"""Computed-torque control (the paper's eqs. 2 and 4): inverse dynamics inner loop, PD outer loop."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.controller.base import Controller
from ctc.mimic import coriolis_matrix

__all__ = ["ComputedTorque"]


class ComputedTorque(Controller, builtin=True):
    r"""Computed-torque control: inverse dynamics inner loop, PD + feed-forward outer loop.

    .. math::

        y = \ddot q_{des} + K_d \dot e + K_p e \qquad \text{(eq. 4)}

        \tau = M(q)\, y + C(q, \dot q)\,\dot q + G(q) \qquad \text{(eq. 2)}

    computed in one RNEA pass, ``rnea(q, q̇, y)``, plus the model's friction at the measured velocity
    (``friction_compensation="model"``, the default: F̂ is zero for a URDF without ``<dynamics>``),
    at the desired one, or none (the paper's eq. 2 literally). With the exact model, exact friction
    and no disturbance the error obeys ë + K_d ė + K_p e = 0 (eq. 5).
    """

    kind = "ctc"
    model_terms: tuple[str, ...] = ("M", "C", "G")

    def outer_loop(self, e: np.ndarray, e_dot: np.ndarray, a_des: np.ndarray) -> np.ndarray:
        """The commanded acceleration y of eq. (4) [rad/s²], shape (nv,)."""
        return a_des + self._kd @ e_dot + self._kp @ e  # (nv,)

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        e, e_dot = self.errors(q, v, q_des, v_des)
        return self._with_compensation(
            pin.rnea(self._model, self._data, q, v, self.outer_loop(e, e_dot, a_des)), v, v_des
        )

    def torque_explicit(
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        """The same τ from CRBA M, the Coriolis matrix C and the gravity G, term by term (eq. 2)."""
        e, e_dot = self.errors(q, v, q_des, v_des)
        y = self.outer_loop(e, e_dot, a_des)
        m = pin.crba(self._model, self._data, q)  # (nv, nv)
        c = coriolis_matrix(self._model, self._data, q, v)  # (nv, nv); right on mimic models
        g = pin.computeGeneralizedGravity(self._model, self._data, q)  # (nv,)
        return self._with_compensation(m @ y + c @ v + g, v, v_des)
