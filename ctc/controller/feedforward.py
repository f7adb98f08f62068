"""Computed feed-forward: the inverse dynamics of the desired motion plus a PD correction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.controller.pd import PD
from ctc.names import FrictionCompensation

__all__ = ["FeedForward"]


class FeedForward(PD, builtin=True):
    r"""Computed feed-forward: the inverse dynamics of the desired motion plus a PD correction.

    .. math::

        \tau = M(q_{des})\,\ddot q_{des} + C(q_{des}, \dot q_{des})\,\dot q_{des} + G(q_{des})
              + M_0 (K_p e + K_d \dot e)

    (one RNEA pass on the desired state, which can be computed ahead of time; M_0 = M(q_ref) as for
    :class:`PD`), plus the friction compensation (default "model").
    """

    kind = "feedforward"
    default_compensation: FrictionCompensation = "model"
    model_terms: tuple[str, ...] = ("M(q_des)", "C(q_des)", "G(q_des)", "M0")

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        e, e_dot = self.errors(q, v, q_des, v_des)
        tau = pin.rnea(self._model, self._data, q_des, v_des, a_des) + self.m0 @ (self._kp @ e + self._kd @ e_dot)
        return self._with_compensation(tau, v, v_des)
