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
one θ. Friction coefficients f_v, f_c are kept ≥ 0 as squares, f = ξ²; offsets are free.

The fit (``scipy.optimize.least_squares``, Levenberg–Marquardt with the analytic Jacobian
∂J/∂θ = E Uᵀ + U Eᵀ) starts from the nominal parameters moved the least, in each body's own units
(m̄, m̄ℓ̄, m̄ℓ̄²), to give the least-squares base values (clipped into the consistent set), and minimises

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
from ctc.plant.perturb import dynamic_parameters as parameters_of
from ctc.plant.perturb import pseudo_inertia
from ctc.regressor import FloatArray, Regressor

#: Default weight λ of the pull towards the nominal parameters.
DEFAULT_REGULARIZATION = 1e-4
#: Floor of the noise level, relative to the torques' RMS.
NOISE_FLOOR = 1e-6
#: A nominal body whose pseudo-inertia is not positive definite is moved in by this fraction of its scale.
NOMINAL_MARGIN = 1e-6
#: Evaluation budget of the optimiser (a fit that ends on it reports success = False; its misfit says how close).
MAX_EVALUATIONS = 5000


def is_consistent(params: FloatArray, rtol: float = 1e-9) -> bool:
    """True when a body's ten parameters are physically consistent: J ⪰ 0 (to rtol of its scale)."""
    eig = np.linalg.eigvalsh(pseudo_inertia(np.asarray(params, dtype=float)))
    return bool(eig[0] >= -rtol * max(float(np.max(np.abs(eig))), 1e-300))


#: The linear map φ = J_TO_PARAMETERS @ vec(J) of :func:`parameters_of` (J row-major), shape (10, 16).
J_TO_PARAMETERS = np.column_stack([parameters_of(e.reshape(4, 4)) for e in np.eye(16)])
_DIAGONAL = ((0, 0), (1, 1), (2, 2))  # d1, d2, d3
_OFF_DIAGONAL = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))  # s12, s23, s13, t1, t2, t3


def cholesky_factors(theta: FloatArray) -> FloatArray:
    """U (nb, 4, 4) of θ (nb, 10), one factor per body (module docstring)."""
    nb = len(theta)
    u = np.zeros((nb, 4, 4))
    for i, (r, c) in enumerate(_DIAGONAL):
        u[:, r, c] = np.exp(theta[:, 1 + i])
    for i, (r, c) in enumerate(_OFF_DIAGONAL):
        u[:, r, c] = theta[:, 4 + i]
    u[:, 3, 3] = 1.0
    return np.exp(theta[:, 0])[:, None, None] * u


def cholesky_factor(theta: FloatArray) -> FloatArray:
    """U (4, 4) of one body's θ (10,)."""
    return cholesky_factors(np.asarray(theta, dtype=float)[None, :])[0]


def bodies_of(theta: FloatArray) -> FloatArray:
    """The ten parameters (nb, 10) of θ (nb, 10): φ = P vec(U Uᵀ)."""
    u = cholesky_factors(theta)
    return (u @ u.transpose(0, 2, 1)).reshape(len(theta), 16) @ J_TO_PARAMETERS.T


def body_jacobians(theta: FloatArray) -> FloatArray:
    """∂φ/∂θ (nb, 10, 10) per body: ∂J/∂θ_k = E_k Uᵀ + U E_kᵀ with E_k = ∂U/∂θ_k, and φ linear in J."""
    nb = len(theta)
    u = cholesky_factors(theta)
    scale = np.exp(theta[:, 0])
    e = np.zeros((nb, 10, 4, 4))
    e[:, 0] = u  # α scales all of U
    for i, (r, c) in enumerate(_DIAGONAL):
        e[:, 1 + i, r, c] = u[:, r, c]
    for i, (r, c) in enumerate(_OFF_DIAGONAL):
        e[:, 4 + i, r, c] = scale
    d_j = e @ u[:, None].transpose(0, 1, 3, 2) + u[:, None] @ e.transpose(0, 1, 3, 2)  # (nb, 10, 4, 4)
    return (d_j.reshape(nb, 10, 16) @ J_TO_PARAMETERS.T).transpose(0, 2, 1)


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
    """The nearest J with eigenvalues ≥ 10⁻⁶ of its scale (clipped): a start inside the consistent set."""
    eig, vec = np.linalg.eigh(j)
    floor = NOMINAL_MARGIN * max(float(np.max(np.abs(eig))), 1e-6)
    return j if eig[0] > floor else (vec * np.maximum(eig, floor)) @ vec.T


def parameter_scales(nominal: FloatArray, nb: int) -> FloatArray:
    """A size for each standard parameter (p,): m̄, m̄ ℓ̄, m̄ ℓ̄² per body (ℓ̄ its radius of gyration), 1 for friction."""
    scales = np.ones_like(nominal)
    masses = nominal[0 : 10 * nb : 10]
    floor = 1e-3 * max(float(np.max(np.abs(masses), initial=0.0)), 1e-6)
    for b in range(nb):
        p = nominal[10 * b : 10 * b + 10]
        m = max(abs(float(p[0])), floor)
        length = max(np.sqrt(abs(p[4] + p[6] + p[9]) / m), 1e-2)  # √(tr I / m) [m]
        scales[10 * b : 10 * b + 10] = [m, *(3 * [m * length]), *(6 * [m * length**2])]
    return scales


def linear_start(k: FloatArray, target: FloatArray, nominal: FloatArray, scales: FloatArray) -> FloatArray:
    """Φ₀ + S (K S)⁺ (Φ̂_b − K Φ₀): the nominal moved the least (in scaled units) to give the fitted base values."""
    return nominal + scales * (np.linalg.pinv(k * scales) @ (target - k @ nominal))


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
    squared = _squared_friction(regressor)  # f_v, f_c = ξ² ≥ 0; offsets free

    def encode(phi: FloatArray) -> FloatArray:
        bodies = [
            theta_of(_positive_definite(pseudo_inertia(p))) for p in phi[: 10 * nb].reshape(nb, 10) - fixed_params
        ]
        friction = phi[10 * nb :]
        return np.concatenate([*bodies, np.where(squared, np.sqrt(np.maximum(friction, 0.0)), friction)])

    def standard_of(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        free = bodies_of(x[: 10 * nb].reshape(nb, 10))  # (nb, 10)
        xi = x[10 * nb :]
        return np.concatenate([(free + fixed_params).ravel(), np.where(squared, xi**2, xi)]), free

    prior = encode(nominal)
    x0 = encode(linear_start(base.combination, fit.values, nominal, parameter_scales(nominal, nb)))
    chol = _information(fit, y_rms)
    k, target = base.combination, fit.values
    ck = chol.T @ k  # (r, p)
    weight = np.sqrt(regularization)

    def residual(x: FloatArray) -> FloatArray:
        phi, _ = standard_of(x)
        return np.concatenate([ck @ phi - chol.T @ target, weight * (x - prior)])

    def jacobian(x: FloatArray) -> FloatArray:
        dphi = np.zeros((k.shape[1], len(x)))  # ∂Φ/∂x, block diagonal
        blocks = body_jacobians(x[: 10 * nb].reshape(nb, 10))
        for b in range(nb):
            dphi[10 * b : 10 * b + 10, 10 * b : 10 * b + 10] = blocks[b]
        xi = x[10 * nb :]
        dphi[10 * nb :, 10 * nb :] = np.diag(np.where(squared, 2 * xi, 1.0))
        return np.vstack([ck @ dphi, weight * np.eye(len(x))])

    sol = least_squares(
        residual, x0, jac=jacobian, method="lm", ftol=1e-12, xtol=1e-12, gtol=1e-12, max_nfev=MAX_EVALUATIONS
    )
    phi, free = standard_of(sol.x)
    misfit = float(np.linalg.norm(chol.T @ (k @ phi - target)))
    return ConsistentFit(
        standard=phi, free=free, base=k @ phi, misfit=misfit, success=bool(sol.success), message=str(sol.message)
    )


def _squared_friction(regressor: Regressor) -> FloatArray:
    """True for the friction coefficients kept ≥ 0 by f = ξ² (viscous, Coulomb), False for offsets, shape (k·nv,)."""
    nv = regressor.nv
    flags = [np.full(nv, kind != "offset") for kind in regressor.friction.kinds]
    return np.concatenate(flags) if flags else np.zeros(0, dtype=bool)
