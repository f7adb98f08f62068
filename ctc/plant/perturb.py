r"""Seeded perturbations of every link's inertial parameters that stay physically consistent.

A body's ten inertial parameters (mass m, first moment h = m c, inertia I about the joint frame's
origin) are physically consistent — some mass density produces them — exactly when its
pseudo-inertia matrix is positive semi-definite (Wensing, Kim, Slotine 2018):

.. math::

    J = \begin{pmatrix} \Sigma & h \\ h^T & m \end{pmatrix}, \qquad
    \Sigma = \tfrac12 \operatorname{tr}(I)\,\mathbb 1 - I, \qquad J \succeq 0 .

The perturbation works on a square root of J: J = L Lᵀ (L = V Λ^{1/2} from J's eigenvectors, so
semi-definite J work too), every entry scaled, L'_{ab} = L_{ab} (1 + p u_{ab}) with u uniform in
[−1, 1] (seeded, 16 draws per body in joint order) and p = percent/100, and J' = L' L'ᵀ ⪰ 0: every
perturbed body is physically consistent by construction. The mass changes by at most a factor
(1 ± p)², the other parameters by comparable relative amounts; a massless body stays massless.
``percent = 0`` returns the model unchanged (a copy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.plant.friction import FloatArray


def pseudo_inertia(params: FloatArray) -> FloatArray:
    """J (4×4) from Pinocchio's dynamic parameters [m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = params
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    j = np.zeros((4, 4))
    j[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    j[:3, 3] = j[3, :3] = (hx, hy, hz)
    j[3, 3] = m
    return j


def dynamic_parameters(j: FloatArray) -> FloatArray:
    """The inverse of :func:`pseudo_inertia`: I = tr(Σ) 1 − Σ, h = J[:3, 3], m = J[3, 3]."""
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array(
        [j[3, 3], *j[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2], inertia[2, 2]]
    )


def square_root(j: FloatArray) -> FloatArray:
    """L with L Lᵀ = J for a symmetric positive semi-definite J (negative round-off eigenvalues clipped)."""
    lam, vec = np.linalg.eigh(j)
    return vec * np.sqrt(np.clip(lam, 0.0, None))


@dataclass(frozen=True)
class Perturbation:
    """The ``[plant] perturb`` table: ``{ percent = 10.0, seed = 7 }``.

    Attributes:
        percent: the size p of the perturbation [%], 0 ≤ p < 100.
        seed: its random seed (None: the run's seed).

    Raises:
        InvalidConfig: a percent outside [0, 100) or a seed that is not an integer ≥ 0 (key ``percent``, ``seed``).
    """

    percent: float = field(metadata={"what": "a number in [0, 100) [%]"})
    seed: int | None = field(default=None, metadata={"what": "an integer >= 0"})

    def __post_init__(self) -> None:
        """Check the percent and the seed."""
        pc, seed = self.percent, self.seed
        if isinstance(pc, bool) or not isinstance(pc, int | float) or not (0 <= pc < 100):
            raise InvalidConfig("percent", f"expected a number in [0, 100) [%], got {pc!r}")
        object.__setattr__(self, "percent", float(pc))
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise InvalidConfig("seed", f"expected an integer >= 0, got {seed!r}")


def perturbed(model: pin.Model, percent: float, seed: int) -> pin.Model:
    """A copy of ``model`` with every body's inertial parameters perturbed (see the module docstring).

    Args:
        model: the robot's model (left unchanged).
        percent: the size p of the perturbation [%], 0 ≤ p < 100.
        seed: the random seed.

    Raises:
        InvalidConfig: a percent outside [0, 100) or a seed that is not an integer ≥ 0, or a body whose
            perturbed inertia is not finite (numbers near the float range: ``plant.perturb``).
    """
    if isinstance(percent, bool) or not isinstance(percent, int | float) or not (0 <= percent < 100):
        raise InvalidConfig("plant.perturb.percent", f"expected a number in [0, 100) [%], got {percent!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidConfig("plant.perturb.seed", f"expected an integer >= 0, got {seed!r}")
    out = model.copy()
    if percent == 0:
        return out
    rng = np.random.default_rng(seed)
    p = percent / 100.0
    for i in range(1, out.njoints):
        u = rng.uniform(-1.0, 1.0, (4, 4))
        params = np.asarray(out.inertias[i].toDynamicParameters(), dtype=float)
        if params[0] <= 0 or not math.isfinite(params[0]):
            continue  # a massless body: nothing to perturb
        out.inertias[i] = pin.Inertia.FromDynamicParameters(_perturbed_parameters(params, p, u, out.names[i]))
    return out


def _perturbed_parameters(params: FloatArray, p: float, u: FloatArray, joint: str) -> FloatArray:
    """One body's perturbed parameters (module docstring); refused when they are not finite."""
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            root = square_root(pseudo_inertia(params)) * (1.0 + p * u)
            out = dynamic_parameters(root @ root.T)
        except np.linalg.LinAlgError:  # J itself overflowed
            out = np.full(10, math.nan)
    if not np.all(np.isfinite(out)):
        raise InvalidConfig(
            "plant.perturb", f"the perturbed inertia of joint {joint!r} is not finite (its parameters reach "
            f"{float(np.max(np.abs(params))):.3g}, too near the largest float)"
        )  # fmt: skip
    return out
