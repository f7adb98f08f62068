r"""Dynamics of models with mimic joints where Pinocchio 4.1 refuses them or gets them wrong.

A mimic joint follows another joint, its leader: :math:`q_f = m\,q_l + o` (multiplier m, offset o),
so :math:`\dot q_f = m\,\dot q_l`. With :math:`J` the constant (nv_ext, nv) map from the model's
velocities to one velocity per joint (:func:`mimic_jacobian`), the reduced dynamics are those of
the full tree seen through J: :math:`M_r = J^\top M_f J`, :math:`C_r = J^\top C_f J` (J̇ = 0),
:math:`G_r = J^\top G_f`, friction :math:`J^\top F_f(J\dot q)`.

Pinocchio 4.1's ``rnea``, ``crba``, ``nonLinearEffects``, ``computeGeneralizedGravity`` and
``centerOfMass`` are right on such models; ``computePotentialEnergy``, ``computeKineticEnergy``,
``aba`` and the regressor refuse them, and ``computeCoriolisMatrix`` returns a wrong C. Here:

- C by polarisation of RNEA. :math:`h(v) = \mathrm{RNEA}(q, v, 0) - G(q) = C(q, v)\,v` is a quadratic
  form whose symmetric bilinear form is the Christoffel C: :math:`C(q, v)\,w = \tfrac14[h(v + w) - h(v - w)]`,
  exactly (the same C as :math:`J^\top C_f J`, so :math:`\dot M - 2C` is skew). One column per pair of
  RNEA calls, w = s·e_j.
- T = ½ q̇ᵀ M q̇ (CRBA) and U = −m_total g · c (the centre of mass).
- Friction folded onto the leader (:func:`fold_mimic_friction`): viscous :math:`J^\top D J`, i.e. the
  follower's damping times m² added to the leader's; Coulomb :math:`|m|` times the follower's added
  (exact for the sign of q̇, ε → 0, and for |m| = 1 with any smoothing ε).

Every function falls through to Pinocchio's own algorithm on a model without mimic joints.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.joints import has_mimic_joints

__all__ = [
    "coriolis_matrix",
    "fold_mimic_friction",
    "kinetic_energy",
    "mimic_jacobian",
    "potential_energy",
]


def mimic_jacobian(model: pin.Model) -> np.ndarray:
    """J, with one velocity per joint (mimic joints included) = J q̇, shape (nv_ext, nv).

    Row ``idx_vExtended`` of a joint holds 1 in its own column, or the multiplier m in its leader's.
    """
    jac = np.zeros((model.nvExtended, model.nv))
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        scale = j.extract().scaling if "Mimic" in j.shortname() else 1.0
        for k in range(j.nvExtended):
            jac[j.idx_vExtended + k, j.idx_v + k] = scale
    return jac


def coriolis_matrix(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C(q, q̇) [kg m²/s] in Christoffel form, shape (nv, nv): Pinocchio's, or by polarisation of RNEA (mimic).

    Args:
        model: the model.
        data: its data (overwritten).
        q: configuration, shape (nq,).
        v: velocity q̇ [rad/s | m/s], shape (nv,).
    """
    if not has_mimic_joints(model):
        return np.array(pin.computeCoriolisMatrix(model, data, q, v))
    v = np.asarray(v, dtype=float)
    zero = np.zeros(model.nv)
    gravity = np.array(pin.rnea(model, data, q, zero, zero))
    scale = max(float(np.max(np.abs(v), initial=0.0)), 1.0)  # a step of the size of q̇: round-off ~ 1e-16 · |h|

    def h(w: np.ndarray) -> np.ndarray:
        return np.array(pin.rnea(model, data, q, w, zero)) - gravity

    c = np.empty((model.nv, model.nv))
    for k in range(model.nv):
        step = np.zeros(model.nv)
        step[k] = scale
        c[:, k] = (h(v + step) - h(v - step)) / (4.0 * scale)
    return c


def kinetic_energy(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> float:
    """T = ½ q̇ᵀ M(q) q̇ [J]: Pinocchio's, or from CRBA (mimic)."""
    if not has_mimic_joints(model):
        return float(pin.computeKineticEnergy(model, data, q, v))
    v = np.asarray(v, dtype=float)
    return 0.5 * float(v @ pin.crba(model, data, q) @ v)


def potential_energy(model: pin.Model, data: pin.Data, q: np.ndarray) -> float:
    """U = −Σ m_i g · c_i = −m_total g · c [J]: Pinocchio's, or from the centre of mass (mimic)."""
    if not has_mimic_joints(model):
        return float(pin.computePotentialEnergy(model, data, q))
    com = np.array(pin.centerOfMass(model, data, q))
    return -float(pin.computeTotalMass(model)) * float(np.dot(model.gravity.linear, com))


def fold_mimic_friction(model: pin.Model, follower_friction: dict[str, tuple[float, float]]) -> None:
    """Add each mimic joint's URDF ``<dynamics damping friction>`` to its leader's, in ``model`` (in place).

    Viscous: the reduced friction is Jᵀ D J, the follower's damping times m² on the leader's;
    Coulomb: |m| times the follower's (module docstring).

    Args:
        model: a model with mimic joints; ``model.damping`` and ``model.friction`` hold the leaders' own.
        follower_friction: mimic joint name -> its URDF (damping, friction) [N m s/rad | N s/m, N m | N].
    """
    damping, friction = np.array(model.damping), np.array(model.friction)
    for follower, leader in zip(model.mimicking_joints, model.mimicked_joints, strict=True):
        name = model.names[follower]
        if name not in follower_friction:
            continue
        d, f = follower_friction[name]
        m = float(model.joints[follower].extract().scaling)
        j = model.joints[leader]
        damping[j.idx_v : j.idx_v + j.nv] += m * m * d
        friction[j.idx_v : j.idx_v + j.nv] += abs(m) * f
    model.damping, model.friction = damping, friction
