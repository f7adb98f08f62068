"""The functions of eq. (1) as one bundle, :class:`Dynamics`, and Pinocchio's bundle for a model.

The property checks (:mod:`ctc.checks.properties`) and the energy-balance run
(:mod:`ctc.checks.energy_balance`) evaluate the dynamics only through a bundle, so any
function of it can be replaced (``dataclasses.replace``) by one built to break a
property.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ctc.joints import has_mimic_joints
from ctc.mimic import coriolis_matrix, kinetic_energy, potential_energy

Vec = np.ndarray


@dataclass(frozen=True)
class Dynamics:
    """The functions of eq. (1) that the property checks evaluate.

    Shapes: q (nq,), v and a (nv,), M and C (nv, nv), Y (nv, p), parameters (p,).

    Attributes:
        model: the Pinocchio model (used for ``integrate`` and gravity only).
        mass: q -> M(q) [kg m²].
        coriolis: (q, v) -> C(q, v) [kg m²/s], with C(q, v) v the Coriolis/centripetal torques.
        gravity: q -> G(q) [N m].
        inverse: (q, v, a) -> τ [N m] (inverse dynamics).
        forward: (q, v, tau) -> a [rad/s²] (forward dynamics).
        regressor: (q, v, a) -> Y(q, v, a), eq. (1.a); None where there is none (Pinocchio's
            regressor refuses mimic joints).
        parameters: Φ, the dynamic parameters that go with ``regressor``.
        kinetic: (q, v) -> kinetic energy [J].
        potential: q -> potential energy [J].
    """

    model: pin.Model
    mass: Callable[[Vec], Vec]
    coriolis: Callable[[Vec, Vec], Vec]
    gravity: Callable[[Vec], Vec]
    inverse: Callable[[Vec, Vec, Vec], Vec]
    forward: Callable[[Vec, Vec, Vec], Vec]
    regressor: Callable[[Vec, Vec, Vec], Vec] | None
    parameters: Vec
    kinetic: Callable[[Vec, Vec], float]
    potential: Callable[[Vec], float]

    def integrate(self, q: Vec, dq: Vec) -> Vec:
        """Return q ⊕ dq on the configuration space (``pin.integrate``), shape (nq,)."""
        return pin.integrate(self.model, q, dq)


def dynamic_parameters(model: pin.Model) -> Vec:
    """Φ of eq. (1.a): per body [m, m·c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (joint frame), then the armatures.

    Returns:
        shape (10·(njoints − 1) + nv,).
    """
    bodies = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    return np.concatenate([*bodies, np.asarray(model.armature, dtype=float)])


def pinocchio_dynamics(model: pin.Model) -> Dynamics:
    """Pinocchio's CRBA, Coriolis matrix, gravity, RNEA, ABA, regressor and energies for ``model``.

    The regressor is ``pin.computeJointTorqueRegressor`` extended by diag(a), whose
    parameters are the rotor inertias (``model.armature``) that RNEA adds to τ. On a model
    with mimic joints C and the energies come from :mod:`ctc.mimic`, the forward dynamics
    from CRBA (ABA refuses them) and there is no regressor.
    """
    data = model.createData()
    mimic = has_mimic_joints(model)

    def aba(q: Vec, v: Vec, tau: Vec) -> Vec:
        return np.array(pin.aba(model, data, q, v, tau))

    def regressor(q: Vec, v: Vec, a: Vec) -> Vec:
        # (nv, 10·(njoints − 1)); Pinocchio hands a single row back as a 1-D array
        y = np.reshape(pin.computeJointTorqueRegressor(model, data, q, v, a), (model.nv, -1))
        return np.hstack([y, np.diag(a)])

    return Dynamics(
        model=model,
        mass=lambda q: pin.crba(model, data, q).copy(),
        coriolis=lambda q, v: coriolis_matrix(model, data, q, v),
        gravity=lambda q: pin.computeGeneralizedGravity(model, data, q).copy(),
        inverse=lambda q, v, a: pin.rnea(model, data, q, v, a).copy(),
        forward=(lambda q, v, tau: crba_forward(model, data, q, v, tau)) if mimic else aba,
        regressor=None if mimic else regressor,
        parameters=dynamic_parameters(model),
        kinetic=lambda q, v: kinetic_energy(model, data, q, v),
        potential=lambda q: potential_energy(model, data, q),
    )


def crba_forward(model: pin.Model, data: pin.Data, q: Vec, v: Vec, tau: Vec) -> Vec:
    """q̈ = M(q)⁻¹ (τ − h(q, q̇)) from CRBA and ``nonLinearEffects`` (right on mimic models, where ABA refuses)."""
    m = pin.crba(model, data, q)
    return np.linalg.solve(m, tau - pin.nonLinearEffects(model, data, q, v))
