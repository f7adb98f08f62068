"""Is a link's inertia one a rigid body can have, and the nudge that makes an almost-valid one valid.

A rigid body's inertia about its centre of mass has principal moments a ≤ b ≤ c with
a ≥ 0 (positive semi-definite) and a + b ≥ c (the triangle inequality: c = ∫(x² + y²)
dm ≤ ∫(x² + z²) dm + ∫(y² + z²) dm = a + b). CAD exporters round the moments and can
miss the inequality by a fraction of a percent; :func:`balanced_moments` moves them to
the nearest valid ones when asked (``balance_inertia=True``, ``--balance-inertia``).
"""

from __future__ import annotations

import math

import numpy as np

#: Relative tolerance of the inertia checks (PSD and triangle inequality).
INERTIA_RTOL = 1e-9
#: Absolute floor of that tolerance [kg m²]: rounding noise such as 1e-20 in a zero matrix (1 g at 1 µm is 1e-15).
INERTIA_ATOL = 1e-15
#: ``balance_inertia`` nudges principal moments that miss a + b ≥ c by at most this fraction of c.
BALANCE_RTOL = 0.01


def inertia_problem(mass: float, inertia: np.ndarray) -> str | None:
    """Why ``mass`` [kg] and ``inertia`` (3, 3) [kg m²] about the COM are no rigid body, or None if they are one.

    Checks: mass ≥ 0, finite moments, zero inertia when the mass is 0, positive
    semi-definite, triangle inequality (tolerances :data:`INERTIA_RTOL`, :data:`INERTIA_ATOL`).
    """
    if mass < 0:
        return f"mass must be ≥ 0 kg, got {mass!r}"
    with np.errstate(all="ignore"):
        diagonal = not (inertia[0, 1] or inertia[0, 2] or inertia[1, 2])
        moments = np.sort(np.diag(inertia)) if diagonal else np.linalg.eigvalsh(inertia)  # ascending
    if not all(map(math.isfinite, moments)):
        return f"inertia too large to handle: {inertia.tolist()}"
    scale = max(abs(float(moments[0])), abs(float(moments[2])))
    tol = INERTIA_RTOL * scale + INERTIA_ATOL
    if mass == 0 and scale > INERTIA_ATOL:
        return f"mass is 0 kg but the inertia is not zero (principal moments {moments})"
    if moments[0] < -tol:
        return f"inertia is not positive semi-definite (principal moments {moments} kg m²)"
    a, b, c = moments  # ascending, so a + b ≥ c is the only triangle inequality that can fail
    if a + b < c - tol:
        miss = (c - a - b) / c
        option = (
            f"off by {miss:.2%}: --balance-inertia (balance_inertia=True) nudges moments off by at most "
            f"{BALANCE_RTOL:.0%}"
            if miss <= BALANCE_RTOL
            else f"off by {miss:.2%}, more than the {BALANCE_RTOL:.0%} that --balance-inertia would nudge"
        )
        return (
            f"principal moments {moments} kg m² break the triangle inequality "
            f"({a:.6g} + {b:.6g} < {c:.6g}); no rigid body has this inertia ({option})"
        )
    return None


def balanced_moments(inertia: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The nearest inertia whose principal moments meet a + b ≥ c, if they miss it by at most :data:`BALANCE_RTOL`.

    The smallest change (Euclidean, in the principal moments) that restores a + b ≥ c is
    the projection onto the plane a + b = c: δ = (c − a − b) / 3 added to a and b and taken
    from c; the principal axes are kept. Order and positivity are kept too (2δ < c − b).

    Args:
        inertia: (3, 3) about the COM [kg m²], positive semi-definite.

    Returns:
        the balanced (3, 3) inertia and the miss (c − a − b) / c, or None when the moments
        meet the inequality (within :data:`INERTIA_RTOL`) or miss it by more than
        :data:`BALANCE_RTOL`.
    """
    moments, axes = np.linalg.eigh(inertia)
    a, b, c = moments
    tol = INERTIA_RTOL * float(np.max(np.abs(moments))) + INERTIA_ATOL
    if a + b >= c - tol or a < -tol:
        return None
    miss = (c - a - b) / c
    if miss > BALANCE_RTOL:
        return None
    delta = (c - a - b) / 3
    new = np.array([a + delta, b + delta, c - delta])
    balanced = axes @ np.diag(new) @ axes.T  # (3, 3)
    return (balanced + balanced.T) / 2, float(miss)
