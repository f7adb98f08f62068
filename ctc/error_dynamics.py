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

import numpy as np
from numpy.typing import ArrayLike


def state_matrix(kp: np.ndarray, kd: np.ndarray) -> np.ndarray:
    """A of x' = A x with x = (e, ė): [[0, I], [−K_p, −K_d]], shape (2n, 2n)."""
    n = kp.shape[0]
    return np.block([[np.zeros((n, n)), np.eye(n)], [-kp, -kd]])


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (accurate to round-off)."""
    norm = np.linalg.norm(a, 1)
    s = max(0, int(np.ceil(np.log2(norm / 0.25))) if norm > 0.25 else 0)
    b = a / 2.0**s
    term = np.eye(a.shape[0])
    out = term.copy()
    for k in range(1, 20):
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
        t: times [s] from the start, shape (N,); a uniform grid is propagated step by step.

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
        phi = expm(a * steps[0])  # (2n, 2n)
        out[0] = expm(a * t[0]) @ x0
        for k in range(1, len(t)):
            out[k] = phi @ out[k - 1]
    else:
        for k, tk in enumerate(t):
            out[k] = expm(a * tk) @ x0
    n = kp.shape[0]
    return out[:, :n], out[:, n:]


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
