r"""A physically consistent fit of the full standard parameters, in the log-Cholesky parametrisation.

A body's ten parameters are physically consistent (a mass distribution with density ≥ 0 exists:
m ≥ 0, inertia about the centre of mass positive semi-definite and satisfying the triangle
inequalities) exactly when its pseudo-inertia matrix is positive semi-definite (Wensing, Kim &
Slotine 2017):

.. math::

    J = \begin{bmatrix} \Sigma & h \\ h^\top & m \end{bmatrix} \succeq 0, \qquad
    \Sigma = \tfrac12 \operatorname{tr}(I)\,\mathbb 1 - I,\quad h = m c,

with I the inertia about the frame's origin. The log-Cholesky parametrisation (Rucker & Wensing
2022) writes :math:`J = U U^\top` with

.. math::

    U = e^{\alpha} \begin{bmatrix} e^{d_1} & s_{12} & s_{13} & t_1 \\ 0 & e^{d_2} & s_{23} & t_2 \\
    0 & 0 & e^{d_3} & t_3 \\ 0 & 0 & 0 & 1 \end{bmatrix},
    \qquad \theta = (\alpha, d_1, d_2, d_3, s_{12}, s_{23}, s_{13}, t_1, t_2, t_3) \in \mathbb R^{10},

so every θ is a consistent body (J ≻ 0, m = e^{2α} > 0) and every strictly consistent body has
one θ. Friction coefficients f_v, f_c are kept ≥ 0 by bounds; offsets are free.

The fit (``scipy.optimize.least_squares``, trust-region reflective) minimises

.. math::

    \lVert L^\top (K\Phi(\theta) - \hat\Phi_b) \rVert^2 + \lambda \lVert \theta - \theta_0 \rVert^2,
    \qquad L L^\top = \operatorname{cov}(\hat\Phi_b)^{-1},

the misfit of the base parameters in units of their standard errors (equal, up to a constant, to
the torque residual of the least-squares problem), plus a small pull λ (default 10⁻⁴) towards the
nominal parameters θ₀ (the URDF's), which fixes the directions the data cannot see. The noise
level in the weights is floored at 10⁻⁶ of the torques' RMS so noise-free data stay well posed.

A body may also carry a fixed, known part (the links of joints locked at load time): J_total =
U Uᵀ + J_fixed, and only the free part is fitted (it is what a URDF writes on the joint's link).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ctc.identification.base_parameters import BaseParameters
from ctc.identification.least_squares import LeastSquaresFit
from ctc.identification.regressor import FloatArray, Regressor

#: Default weight λ of the pull towards the nominal parameters.
DEFAULT_REGULARIZATION = 1e-4
#: Floor of the noise level, relative to the torques' RMS.
NOISE_FLOOR = 1e-6
#: A nominal body whose pseudo-inertia is not positive definite is moved in by this fraction of its scale.
NOMINAL_MARGIN = 1e-6


def pseudo_inertia(params: FloatArray) -> FloatArray:
    """J (4, 4) of a body's ten parameters [m, h, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (about the frame origin)."""
    m, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = params
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    j = np.empty((4, 4))
    j[:3, :3] = 0.5 * np.trace(inertia) * np.eye(3) - inertia
    j[:3, 3] = j[3, :3] = (hx, hy, hz)
    j[3, 3] = m
    return j


def parameters_of(j: FloatArray) -> FloatArray:
    """The ten parameters of a pseudo-inertia J (4, 4): inverse of :func:`pseudo_inertia`."""
    sigma = j[:3, :3]
    inertia = np.trace(sigma) * np.eye(3) - sigma
    return np.array(
        [j[3, 3], *j[:3, 3], inertia[0, 0], inertia[0, 1], inertia[1, 1], inertia[0, 2], inertia[1, 2], inertia[2, 2]]
    )


def is_consistent(params: FloatArray, rtol: float = 1e-9) -> bool:
    """True when a body's ten parameters are physically consistent: J ⪰ 0 (to rtol of its scale)."""
    eig = np.linalg.eigvalsh(pseudo_inertia(np.asarray(params, dtype=float)))
    return bool(eig[0] >= -rtol * max(float(np.max(np.abs(eig))), 1e-300))


def cholesky_factor(theta: FloatArray) -> FloatArray:
    """U (4, 4) of θ (10,) (module docstring)."""
    alpha, d1, d2, d3, s12, s23, s13, t1, t2, t3 = theta
    u = np.array(
        [
            [np.exp(d1), s12, s13, t1],
            [0.0, np.exp(d2), s23, t2],
            [0.0, 0.0, np.exp(d3), t3],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )
    return np.exp(alpha) * u


def theta_of(j: FloatArray) -> FloatArray:
    """θ (10,) of a positive definite J (4, 4): U = P L P with P L Lᵀ P = P J P (Cholesky of the reversed J)."""
    p = np.eye(4)[::-1]
    u = p @ np.linalg.cholesky(p @ j @ p) @ p  # upper triangular, U Uᵀ = J
    scale = u[3, 3]
    v = u / scale
    return np.array(
        [np.log(scale), np.log(v[0, 0]), np.log(v[1, 1]), np.log(v[2, 2]), v[0, 1], v[1, 2], v[0, 2], *v[:3, 3]]
    )


def _positive_definite(j: FloatArray) -> FloatArray:
    """J moved just inside the positive definite cone (a nominal massless or degenerate body)."""
    eig = np.linalg.eigvalsh(j)
    scale = max(float(np.max(np.abs(eig))), 1e-6)
    floor = NOMINAL_MARGIN * scale
    return j if eig[0] > floor else j + (floor - eig[0]) * np.eye(4)


@dataclass(frozen=True, eq=False)
class ConsistentFit:
    """The physically consistent standard parameters.

    Attributes:
        standard: Φ, shape (p,): ten per body (total, fixed parts included), then friction.
        free: the fitted part of each body's ten parameters (without the fixed parts), shape (n_bodies, 10).
        base: K Φ, the base parameters they give, shape (r,).
        misfit: the base-parameter misfit in standard errors, √((KΦ − Φ̂_b)ᵀ cov⁻¹ (KΦ − Φ̂_b)).
        success: whether the optimiser reported convergence.
        message: the optimiser's message.
    """

    standard: FloatArray
    free: FloatArray
    base: FloatArray
    misfit: float
    success: bool
    message: str

    def inertias(self) -> list[pin.Inertia]:
        """Each body's total spatial inertia (in its joint frame), as ``pin.Inertia``."""
        return [pin.Inertia.FromDynamicParameters(self.standard[10 * b : 10 * b + 10]) for b in range(len(self.free))]


def _information(fit: LeastSquaresFit, y_rms: float) -> FloatArray:
    """L of cov⁻¹ = L Lᵀ, with the noise variance floored at (10⁻⁶ y_rms)² (noise-free data)."""
    s2 = max(fit.variance_factor, (NOISE_FLOOR * max(y_rms, 1e-300)) ** 2)
    unit = fit.covariance / fit.variance_factor if fit.variance_factor > 0 else fit.covariance
    info = np.linalg.inv(unit) / s2  # (r, r)
    info = 0.5 * (info + info.T)
    return np.asarray(np.linalg.cholesky(info), dtype=float)


def fit_consistent(
    regressor: Regressor,
    base: BaseParameters,
    fit: LeastSquaresFit,
    y_rms: float,
    *,
    nominal: FloatArray | None = None,
    fixed: FloatArray | Sequence[FloatArray] | None = None,
    regularization: float = DEFAULT_REGULARIZATION,
) -> ConsistentFit:
    """The physically consistent Φ closest to the least-squares base parameters (module docstring).

    Args:
        regressor: the regressor (its friction columns say which friction parameters there are).
        base: the base parameters.
        fit: the least-squares fit of the base parameters.
        y_rms: RMS of the (weighted) torques, for the noise floor.
        nominal: the prior Φ₀ (p,); default the robot's as loaded.
        fixed: a known fixed part (10,) per body (locked links), default none.
        regularization: λ.
    """
    from scipy.optimize import least_squares

    nb = regressor.n_inertial // 10
    nominal = regressor.nominal() if nominal is None else np.asarray(nominal, dtype=float)
    fixed_params = np.zeros((nb, 10)) if fixed is None else np.array(fixed, dtype=float).reshape(nb, 10)
    nominal_free = nominal[: 10 * nb].reshape(nb, 10) - fixed_params
    theta0 = np.concatenate([theta_of(_positive_definite(pseudo_inertia(p))) for p in nominal_free])
    friction0 = nominal[10 * nb :]
    lower, upper = _friction_bounds(regressor)
    x0 = np.concatenate([theta0, np.clip(np.maximum(friction0, lower + 1e-12), lower, upper)])
    lo = np.concatenate([np.full(10 * nb, -np.inf), lower])
    hi = np.concatenate([np.full(10 * nb, np.inf), upper])
    chol = _information(fit, y_rms)
    k, target = base.combination, fit.values
    weight = np.sqrt(regularization)
    prior = np.concatenate([theta0, friction0])

    def standard_of(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        free = np.array([parameters_of(_j(x[10 * b : 10 * b + 10])) for b in range(nb)])  # (nb, 10)
        return np.concatenate([(free + fixed_params).ravel(), x[10 * nb :]]), free

    def residual(x: FloatArray) -> FloatArray:
        phi, _ = standard_of(x)
        return np.concatenate([chol.T @ (k @ phi - target), weight * (x - prior)])

    sol = least_squares(residual, x0, bounds=(lo, hi), method="trf", x_scale="jac", ftol=1e-14, xtol=1e-14, gtol=1e-14)
    phi, free = standard_of(sol.x)
    misfit = float(np.linalg.norm(chol.T @ (k @ phi - target)))
    return ConsistentFit(
        standard=phi, free=free, base=k @ phi, misfit=misfit, success=bool(sol.success), message=str(sol.message)
    )


def _j(theta: FloatArray) -> FloatArray:
    u = cholesky_factor(theta)
    return u @ u.T


def _friction_bounds(regressor: Regressor) -> tuple[FloatArray, FloatArray]:
    """Bounds of the friction coefficients: f_v, f_c ≥ 0, f_0 free."""
    nv = regressor.nv
    lower = [np.zeros(nv) if kind != "offset" else np.full(nv, -np.inf) for kind in regressor.friction.kinds]
    n = regressor.friction.count(nv)
    return (np.concatenate(lower) if lower else np.zeros(0)), np.full(n, np.inf)
