r"""Joint friction of eq. (1), the form of property (2.4): viscous plus smoothed dry (Coulomb) friction.

.. math::

    F(\dot q) = F_v\,\dot q + F_c \tanh(\dot q / \varepsilon)

per joint, with F_v [N m s/rad | N s/m] and F_c [N m | N] diagonal and ε [rad/s | m/s] the
smoothing of the dry friction's sign. Its slope at rest, F_v + F_c/ε, is what makes dry friction
stiff (see :func:`stiffness`). It is bounded as in (2.4): ‖F(q̇)‖ ≤ f_B ‖q̇‖ + k_B with
f_B = max F_v and k_B = ‖F_c‖ (|tanh| ≤ 1).

The URDF's ``<dynamics damping friction>`` (Pinocchio's ``model.damping`` and ``model.friction``)
are F_v and F_c: Pinocchio's algorithms ignore them, ctc applies them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ctc.exceptions import InvalidConfig
from ctc.names import FrictionStep

FloatArray = NDArray[np.float64]

#: Default smoothing ε of the dry friction's sign [rad/s | m/s].
DEFAULT_SMOOTHING = 1e-3
#: How the engines integrate the plant's friction unless told (``[plant] friction_step``; see
#: :mod:`ctc.plant.friction_step`). "substep": it is the more accurate at the default ε and dt = 1 ms (the
#: paper run, F_v = 0.1, F_c = 0.5, against a 10 µs reference: max |q error| 5.0e-10 rad sampled, 6.0e-9
#: continuous, against 9.0e-6 and 1.6e-5 for "implicit", which costs 2.5-3.3x the plain run there, not 8.6-14x).
DEFAULT_FRICTION_STEP: FrictionStep = "substep"


def joint_vector(value: ArrayLike, nv: int, key: str, *, nonnegative: bool = True) -> FloatArray:
    """One number for every joint, or one per joint, as a (nv,) array of finite numbers.

    Raises:
        InvalidConfig: a value of the wrong length, not finite, or negative (when ``nonnegative``); the key named.
    """
    shown = value.tolist() if isinstance(value, np.ndarray) else value
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidConfig(key, f"expected a number or a list of {nv} numbers, got {shown!r}") from None
    if arr.ndim == 0:
        arr = np.full(nv, float(arr))
    if arr.shape != (nv,):
        raise InvalidConfig(key, f"expected a number or a list of {nv} numbers (one per joint), got {shown!r}")
    if not np.all(np.isfinite(arr)):
        raise InvalidConfig(key, f"expected finite numbers, got {arr.tolist()}")
    if nonnegative and np.any(arr < 0):
        raise InvalidConfig(key, f"expected numbers >= 0, got {arr.tolist()}")
    return arr


@dataclass(frozen=True, eq=False)
class Friction:
    """F(q̇) = F_v q̇ + F_c tanh(q̇/ε), per joint.

    Attributes:
        viscous: F_v [N m s/rad | N s/m], shape (nv,), ≥ 0.
        coulomb: F_c [N m | N], shape (nv,), ≥ 0.
        smoothing: ε [rad/s | m/s] > 0.
    """

    viscous: FloatArray
    coulomb: FloatArray
    smoothing: float = DEFAULT_SMOOTHING

    def __post_init__(self) -> None:
        """Check shapes, signs and the smoothing (the keys of the ``[plant]`` table are named)."""
        nv = int(np.size(self.viscous))
        object.__setattr__(self, "viscous", joint_vector(self.viscous, nv, "plant.viscous"))
        object.__setattr__(self, "coulomb", joint_vector(self.coulomb, nv, "plant.coulomb"))
        eps = self.smoothing
        if isinstance(eps, bool) or not isinstance(eps, int | float) or not np.isfinite(eps) or eps <= 0:
            raise InvalidConfig("plant.coulomb_smoothing", f"expected a number > 0 [rad/s], got {eps!r}")
        object.__setattr__(self, "smoothing", float(eps))

    @classmethod
    def none(cls, nv: int) -> Friction:
        """No friction on any of the nv joints."""
        return cls(np.zeros(nv), np.zeros(nv))

    @property
    def nv(self) -> int:
        """Number of joints."""
        return int(self.viscous.shape[0])

    @property
    def is_zero(self) -> bool:
        """True when F(q̇) = 0 for every q̇."""
        return not (np.any(self.viscous) or np.any(self.coulomb))

    def force(self, v: ArrayLike) -> FloatArray:
        """F(q̇) [N m | N] at velocities ``v`` [rad/s | m/s], shape (nv,) or (N, nv) (the same shape)."""
        v = np.asarray(v, dtype=float)
        return self.viscous * v + self.coulomb * np.tanh(v / self.smoothing)

    def bounds(self) -> tuple[float, float]:
        """(f_B, k_B) of (2.4): ‖F(q̇)‖ ≤ f_B ‖q̇‖ + k_B, with f_B = max F_v, k_B = ‖F_c‖."""
        return float(np.max(self.viscous, initial=0.0)), float(np.linalg.norm(self.coulomb))

    def slope_at_rest(self) -> FloatArray:
        """∂F_i/∂q̇_i at q̇ = 0, F_v + F_c/ε [N m s/rad | N s/m], shape (nv,): the stiffest the friction gets."""
        return self.viscous + self.coulomb / self.smoothing

    def describe(self) -> dict[str, list[float] | float]:
        """Plain facts for summaries and configs."""
        return {"viscous": self.viscous.tolist(), "coulomb": self.coulomb.tolist(), "coulomb_smoothing": self.smoothing}


def friction_of_model(model: pin.Model, smoothing: float = DEFAULT_SMOOTHING) -> Friction:
    """The URDF's ``<dynamics damping friction>`` of a Pinocchio model as F_v, F_c."""
    return Friction(np.array(model.damping, dtype=float), np.array(model.friction, dtype=float), smoothing)


def stiffness(friction: Friction, mu1: float) -> float:
    """An upper bound [1/s] of the friction's eigenvalues in q̈ = M⁻¹(… − F(q̇)) at rest: max(F_v + F_c/ε) / μ1.

    The eigenvalues of M⁻¹ D with D = diag(∂F/∂q̇) ≥ 0 lie in [0, max D / μ1], μ1 the smallest
    eigenvalue of M (property 2.1).

    Args:
        friction: the friction.
        mu1: a lower bound of M's eigenvalues over the motion [kg m²].
    """
    return float(np.max(friction.slope_at_rest(), initial=0.0)) / mu1
