r"""The closed-loop error system of computed-torque control and its Lyapunov function.

With the exact model, computed torque turns the arm into the linear error system

.. math::

    \ddot e + K_d \dot e + K_p e = 0 \qquad \text{(eq. 5)}

whose solution from (e(0), ė(0)) is computed here exactly (matrix exponential of
the 2n×2n state matrix, so full gain matrices and ζ = 1 work alike). Stability
(eqs. 8–13): for 0 < ε < λ_min(K_d),

.. math::

    V = \tfrac12 \dot e^T \dot e + \tfrac12 e^T (K_p + \varepsilon K_d) e + \varepsilon e^T \dot e
    \qquad \text{(eq. 11)}

    \dot V = -\dot e^T (K_d - \varepsilon I)\dot e - \varepsilon e^T K_p e \qquad \text{(eq. 13)}
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike


def state_matrix(kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """A of x' = A x with x = (e, ė): [[0, I], [−K_p, −K_d]], shape (2n, 2n)."""
    n = kp.shape[0]
    return np.block([[np.zeros((n, n)), np.eye(n)], [-kp, -kd]])


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (accurate to round-off).

    The series of the scaled matrix B (‖B‖₁ ≤ 1/4) stops after the first K terms whose remainder bound
    ‖B‖^(K+1) / (K+1)! · e^‖B‖ is below 1e-18 (at most 13 terms; 7 for the 1-ms step of typical gains).
    """
    norm = float(np.linalg.norm(a, 1))
    s = max(0, int(np.ceil(np.log2(norm / 0.25))) if norm > 0.25 else 0)
    b = a / 2.0**s
    scaled = norm / 2.0**s
    terms, bound = 0, 1.0
    while bound * math.exp(scaled) > 1e-18 and terms < 19:
        terms += 1
        bound *= scaled / (terms + 1)  # ‖B‖^(K+1) / (K+1)! for K = terms
    term = np.eye(a.shape[0])
    out = term.copy()
    for k in range(1, terms + 1):
        term = term @ b / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def ideal_error_response(
    kp: ArrayLike, kd: ArrayLike, e0: ArrayLike, e_dot0: ArrayLike, t: ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Exact solution of eq. (5) at times t.

    Args:
        kp: K_p [1/s²], shape (n, n).
        kd: K_d [1/s], shape (n, n).
        e0: e(0) [rad], shape (n,).
        e_dot0: ė(0) [rad/s], shape (n,).
        t: times [s] from the start, shape (N,); on a uniform grid, x(t_0) is propagated by the one-step transition
            Φ = e^{A Δt} in blocks that double (rows [m, 2m) = Φ^m applied to rows [0, m)): log₂ N products, not N.

    Returns:
        (e, ė), shapes (N, n), (N, n).
    """
    kp, kd = np.atleast_2d(np.asarray(kp, float)), np.atleast_2d(np.asarray(kd, float))
    t = np.asarray(t, float)
    a = state_matrix(kp, kd)
    x0 = np.concatenate([np.asarray(e0, float), np.asarray(e_dot0, float)])  # (2n,)
    out = np.empty((len(t), len(x0)))
    steps = np.diff(t)
    if len(t) > 1 and np.allclose(steps, steps[0], rtol=1e-9, atol=0):
        power = expm(a * steps[0])  # Φ^m with m the rows filled, (2n, 2n)
        out[0] = expm(a * t[0]) @ x0 if t[0] != 0.0 else x0
        filled = 1
        while filled < len(t):
            m = min(filled, len(t) - filled)
            out[filled : filled + m] = out[:m] @ power.T
            power = power @ power
            filled += m
    else:
        for k, tk in enumerate(t):
            out[k] = expm(a * tk) @ x0
    n = kp.shape[0]
    return out[:, :n], out[:, n:]


def free_response_peak(kp: np.ndarray, kd: np.ndarray, e0: np.ndarray, e_dot0: np.ndarray, t: np.ndarray) -> np.ndarray:
    r"""Per joint, max over the times t of |e_h,i(t)|, the free response of eq. (5) for diagonal gains with ζ_i ≥ 1.

    Each joint's ë + K_d ė + K_p e = 0 has the real poles λ₁ = −2K_p / (K_d + r), λ₂ = −(K_d + r)/2,
    r = √(K_d² − 4K_p) (where round-off makes K_d² − 4K_p negative: r = 0, λ₁ = λ₂ = −K_d/2), and the solution

    .. math::

        e(t) = e^{\lambda_1 t} \bigl(e_0 + t\,\varphi((\lambda_2 - \lambda_1) t)\,(\dot e_0 - \lambda_1 e_0)\bigr),
        \qquad \varphi(x) = (e^x - 1)/x,\ \varphi(0) = 1,

    which stays accurate as the poles meet (ζ = 1: e^{λt}(e₀ + t(ė₀ − λe₀))). It equals
    :func:`ideal_error_response`'s e for such gains to round-off, in one vectorised pass over the rows.

    Args:
        kp: the diagonal of K_p [1/s²], shape (n,), > 0.
        kd: the diagonal of K_d [1/s], shape (n,), with K_d ≥ 2√K_p (to round-off).
        e0: e(0) [rad], shape (n,).
        e_dot0: ė(0) [rad/s], shape (n,).
        t: times [s] from the start, shape (N,), ≥ 0.

    Returns:
        shape (n,) [rad].
    """
    r = np.sqrt(np.maximum(kd * kd - 4.0 * kp, 0.0))
    fast = -(kd + r) / 2.0
    slow = np.where(r > 0.0, -2.0 * kp / (kd + r), fast)  # (n,): λ₁ without the cancellation of −K_d + r
    tt = np.asarray(t, float)[None, :]  # (1, N): joint-major, so that the reductions run along contiguous rows
    x = (fast - slow)[:, None] * tt  # (n, N), ≤ 0
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(x == 0.0, 1.0, np.expm1(x) / np.where(x == 0.0, 1.0, x))
    e = np.exp(slow[:, None] * tt) * (e0[:, None] + tt * phi * (e_dot0 - slow * e0)[:, None])
    return np.max(np.abs(e), axis=1)


def lyapunov(e: np.ndarray, e_dot: np.ndarray, kp: np.ndarray, kd: np.ndarray, eps: float) -> np.ndarray:
    """V(e, ė) of eq. (11) for each row of e, ė (shapes (N, n)); returns shape (N,)."""
    p = kp + eps * kd  # (n, n)
    return (
        0.5 * np.einsum("ki,ki->k", e_dot, e_dot)
        + 0.5 * np.einsum("ki,ij,kj->k", e, p, e)
        + eps * np.einsum("ki,ki->k", e, e_dot)
    )


def lyapunov_rate(e: np.ndarray, e_dot: np.ndarray, kp: np.ndarray, kd: np.ndarray, eps: float) -> np.ndarray:
    """V̇ of eq. (13) along eq. (5) for each row of e, ė (shapes (N, n)); returns shape (N,), ≤ 0."""
    n = kp.shape[0]
    return -np.einsum("ki,ij,kj->k", e_dot, kd - eps * np.eye(n), e_dot) - eps * np.einsum("ki,ij,kj->k", e, kp, e)


def valid_epsilon(kp: np.ndarray, kd: np.ndarray) -> float:
    """An ε satisfying eqs. (8)–(10): half of λ_min(K_d), reduced until K_p + εK_d − ε²I > 0."""
    eps = 0.5 * float(np.min(np.linalg.eigvalsh(kd)))
    n = kp.shape[0]
    while np.min(np.linalg.eigvalsh(kp + eps * kd - eps**2 * np.eye(n))) <= 0:
        eps /= 2
    return eps


def unmodelled_acceleration(
    e: np.ndarray, e_dot: np.ndarray, a_des: np.ndarray, a: np.ndarray, kp: np.ndarray, kd: np.ndarray
) -> np.ndarray:
    r"""W = ë + K_d ė + K_p e = (a_des + K_d ė + K_p e) − q̈ along a record, shape (N, nv).

    The identity ë = q̈_des − q̈ makes w the residual of eq. (5): zero for computed torque with the
    exact model, M̂⁻¹(F + τ_d) for a plant with friction F and disturbance τ_d that the controller
    does not compensate, and whatever else the controller's model gets wrong.

    Args:
        e: position errors [rad], shape (N, nv).
        e_dot: velocity errors [rad/s], shape (N, nv).
        a_des: desired acceleration [rad/s²], shape (N, nv).
        a: the plant's acceleration q̈ [rad/s²], shape (N, nv).
        kp: K_p [1/s²], shape (nv, nv).
        kd: K_d [1/s], shape (nv, nv).
    """
    return a_des + e_dot @ kd.T + e @ kp.T - a


def error_bound(
    e: np.ndarray, e_dot: np.ndarray, a_des: np.ndarray, a: np.ndarray, kp: np.ndarray, kd: np.ndarray, t: np.ndarray
) -> np.ndarray | None:
    r"""Per joint, a bound of max |e_i| from the unmodelled acceleration w (None where it does not apply).

    For diagonal gains with ζ_i = K_d,i / (2 √K_p,i) ≥ 1 the impulse response of
    1/(s² + K_d,i s + K_p,i) is non-negative with integral 1/K_p,i, so the error of
    ë_i + K_d,i ė_i + K_p,i e_i = w_i obeys

    .. math::

        |e_i(t)| \le \max_s |e_{h,i}(s)| + \sup_s |w_i(s)| / K_{p,i}

    with e_h the free response from (e(0), ė(0)) (eq. 5). The supremum is taken over the record's rows.

    Args:
        e: position errors [rad], shape (N, nv).
        e_dot: velocity errors [rad/s], shape (N, nv).
        a_des: desired acceleration [rad/s²], shape (N, nv).
        a: the plant's acceleration q̈ [rad/s²], shape (N, nv).
        kp: K_p [1/s²], shape (nv, nv).
        kd: K_d [1/s], shape (nv, nv).
        t: the rows' times [s], shape (N,).

    Returns:
        the bound [rad], shape (nv,), or None for gains that are not diagonal or with some ζ_i < 1.
    """
    if e.shape[0] == 0 or np.count_nonzero(kp - np.diag(np.diag(kp))) or np.count_nonzero(kd - np.diag(np.diag(kd))):
        return None
    kp_d, kd_d = np.diag(kp), np.diag(kd)
    if np.any(kp_d <= 0) or np.any(kd_d < 2.0 * np.sqrt(kp_d) * (1.0 - 1e-12)):
        return None
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # extreme gains: no bound, not a warning
        w = unmodelled_acceleration(e, e_dot, a_des, a, kp, kd)
        free = np.zeros(kp_d.shape)
        if np.any(e[0]) or np.any(e_dot[0]):
            free = free_response_peak(kp_d, kd_d, e[0], e_dot[0], t - t[0])
        bound = free + np.max(np.abs(np.ascontiguousarray(w.T)), axis=1) / kp_d  # (nv, N): a fast reduction
    return bound if np.all(np.isfinite(bound)) else None


def rk4_amplification(z: complex) -> float:
    """|R(z)| of classical RK4, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24: a mode e^{λt} is stable when ≤ 1 (z = λ dt)."""
    if not (abs(z) <= 1e6):  # |R| ~ |z|⁴/24 beyond all doubt (and z⁴ would overflow): unstable; NaN too
        return np.inf
    return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def stability_warnings(
    kp: np.ndarray, kd: np.ndarray, dt: float, hold: int = 0, names: Sequence[str] | None = None
) -> list[str]:
    """Why the error system of eq. (5) would be unstable in the simulation, one line per joint (none: stable).

    Continuous control: the modes λ of ë + K_d ė + K_p e = 0 (per joint, diagonal gains) must lie in RK4's
    stability region, |R(λ dt)| ≤ 1. Sampled control with period T = hold·dt: the error of the double
    integrator under the held command u = −(K_p e_k + K_d ė_k) evolves by x_{k+1} = (A − B K) x_k,
    A = [[1, T], [0, 1]], B = [T²/2, T]: its spectral radius must be ≤ 1.

    Args:
        kp: K_p [1/s²], shape (nv, nv) (its diagonal is used).
        kd: K_d [1/s], shape (nv, nv).
        dt: the integration step [s].
        hold: steps per control period (0: continuous control).
        names: the joints' names for the messages (default their indices).
    """
    out = []
    for i, (p, d) in enumerate(zip(np.diag(kp), np.diag(kd), strict=True)):
        joint = repr(names[i]) if names is not None else str(i)
        if hold:
            t = hold * dt
            with np.errstate(over="ignore", invalid="ignore"):
                m = np.array([[1 - p * t * t / 2, t - d * t * t / 2], [-p * t, 1 - d * t]])
            rho = float(np.max(np.abs(np.linalg.eigvals(m)))) if np.all(np.isfinite(m)) else np.inf
            if rho > 1 + 1e-12:
                out.append(
                    f"joint {joint}: K_p = {p:.4g}, K_d = {d:.4g} with a control period of {t:g} s make the sampled "
                    f"loop unstable (spectral radius {rho:.4g} > 1): lower the gains or the period"
                )
        else:
            lam = np.roots([1.0, d, p])  # ë + K_d ė + K_p e = 0
            worst = max(rk4_amplification(complex(x) * dt) for x in lam)
            if worst > 1 + 1e-12:
                wn = float(np.sqrt(max(p, 0.0)))
                out.append(
                    f"joint {joint}: K_p = {p:.4g}, K_d = {d:.4g} (ω_n = {wn:.4g} rad/s, ω_n·dt = {wn * dt:.3g}) are "
                    f"too fast for RK4 at dt = {dt:g} s (|R(λ dt)| = {worst:.4g} > 1): the run would not resolve them; "
                    "lower the gains or dt"
                )
    return out
