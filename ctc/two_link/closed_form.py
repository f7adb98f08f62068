r"""The paper's closed-form dynamics of the two-link arm (Sec. 4).

Angles are measured from the downward vertical (q = 0 hangs straight down).
Every function accepts one state, arrays of shape ``(2,)``, or a batch, arrays
of shape ``(..., 2)``, and returns matching batches: ``(..., 2, 2)`` for
matrices and ``(..., 2)`` for vectors.

.. math::

    M(q)\,\ddot q + C(q, \dot q)\,\dot q + G(q) = \tau
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctc.two_link.params import PAPER_GRAVITY, TABLE1, TwoLinkParams

Array = NDArray[np.float64]


def _split(x: ArrayLike, name: str) -> tuple[Array, Array]:
    arr = np.asarray(x, dtype=float)
    if arr.shape[-1:] != (2,):
        raise ValueError(f"{name}: expected shape (..., 2), got {arr.shape}")
    return arr[..., 0], arr[..., 1]


def mass_matrix(q: ArrayLike, p: TwoLinkParams = TABLE1) -> Array:
    """Inertia matrix M(q) of the paper's Sec. 4.

    Args:
        q: joint positions [rad], shape (..., 2).
        p: the arm's parameters (default Table 1).

    Returns:
        M [kg m²], shape (..., 2, 2), symmetric positive definite.
    """
    _, q2 = _split(q, "q")
    c2 = np.cos(q2)
    m11 = p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2 + 2 * p.l1 * p.lc2 * c2) + p.I1 + p.I2
    m12 = p.m2 * (p.lc2**2 + p.l1 * p.lc2 * c2) + p.I2
    m22 = np.full_like(c2, p.m2 * p.lc2**2 + p.I2)
    return np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)


def coriolis_matrix(q: ArrayLike, v: ArrayLike, p: TwoLinkParams = TABLE1) -> Array:
    """Coriolis/centripetal matrix C(q, q̇) of the paper's Sec. 4 (errata 2: sin q2).

    Args:
        q: joint positions [rad], shape (..., 2).
        v: joint velocities [rad/s], shape (..., 2).
        p: the arm's parameters (default Table 1).

    Returns:
        C [kg m²/s], shape (..., 2, 2); C(q, q̇) q̇ is the Coriolis vector [N m].
    """
    _, q2 = _split(q, "q")
    v1, v2 = _split(v, "v")
    h = p.m2 * p.l1 * p.lc2 * np.sin(q2)
    c11 = -h * v2
    c12 = -h * (v1 + v2)
    c21 = h * v1
    c22 = np.zeros_like(c11)
    return np.stack([np.stack([c11, c12], -1), np.stack([c21, c22], -1)], -2)


def gravity_vector(q: ArrayLike, p: TwoLinkParams = TABLE1, g: float = PAPER_GRAVITY) -> Array:
    """Gravity torques G(q) of the paper's Sec. 4.

    Args:
        q: joint positions [rad], shape (..., 2); q = 0 hangs straight down.
        p: the arm's parameters (default Table 1).
        g: gravity magnitude [m/s²] (the paper's listing uses 9.8).

    Returns:
        G [N m], shape (..., 2).
    """
    q1, q2 = _split(q, "q")
    s12 = np.sin(q1 + q2)
    g1 = (p.m1 * p.lc1 + p.m2 * p.l1) * g * np.sin(q1) + p.m2 * p.lc2 * g * s12
    g2 = p.m2 * p.lc2 * g * s12
    return np.stack([g1, g2], -1)


def inverse_dynamics(
    q: ArrayLike,
    v: ArrayLike,
    a: ArrayLike,
    p: TwoLinkParams = TABLE1,
    g: float = PAPER_GRAVITY,
) -> Array:
    """Joint torques τ = M(q) q̈ + C(q, q̇) q̇ + G(q) of eq. (1) without friction.

    Args:
        q: joint positions [rad], shape (..., 2).
        v: joint velocities [rad/s], shape (..., 2).
        a: joint accelerations [rad/s²], shape (..., 2).
        p: the arm's parameters (default Table 1).
        g: gravity magnitude [m/s²].

    Returns:
        τ [N m], shape (..., 2).
    """
    v_arr = np.asarray(v, dtype=float)
    a_arr = np.asarray(a, dtype=float)
    m = mass_matrix(q, p)  # (..., 2, 2)
    c = coriolis_matrix(q, v_arr, p)  # (..., 2, 2)
    return np.einsum("...ij,...j->...i", m, a_arr) + np.einsum("...ij,...j->...i", c, v_arr) + gravity_vector(q, p, g)
