"""The stability region of one joint's sampled loop in the (K_p, K_d) plane, and the K_p limit at fixed K_d.

:func:`kp_factor_limit` is the same limit for all joints coupled by gravity: the factor on every K_p.

The loop's other settings (T, d, T_a, the velocity estimate) stay those of the :class:`~ctc.analysis.loop.JointLoop`;
a point is stable when the spectral radius of A_cl at its gains is below 1 (:attr:`JointLoop.stable`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ctc.analysis.loop import STABILITY_TOL, CoupledLoop, FloatArray, JointLoop

__all__ = ["StabilityRegion", "kp_factor_limit", "kp_limit", "stability_region"]


@dataclass(frozen=True, eq=False)
class StabilityRegion:
    """ρ over a grid of gains.

    Attributes:
        kp: K_p values [1/s²], shape (P,).
        kd: K_d values [1/s], shape (D,).
        spectral_radius: ρ at (kd[i], kp[j]), shape (D, P).
    """

    kp: FloatArray
    kd: FloatArray
    spectral_radius: FloatArray

    @property
    def stable(self) -> np.ndarray:
        """True where ρ < 1, shape (D, P)."""
        return self.spectral_radius < 1.0 - STABILITY_TOL


def stability_region(
    loop: JointLoop, kp_max: float | None = None, kd_max: float | None = None, n: int = 81
) -> StabilityRegion:
    """ρ on an n × n grid of 0 < K_p ≤ kp_max, 0 ≤ K_d ≤ kd_max (default: past the loop's own limits).

    The default extents are 1.5 × the K_p limit at the loop's K_d (:func:`kp_limit`) and 1.5 × the K_d
    limit at a tenth of its K_p, or twice the loop's gains when that is larger.
    """
    if kp_max is None:
        kp_max = max(2.0 * loop.kp, 1.5 * _finite(kp_limit(loop), 4.0 * loop.kp))
    if kd_max is None:
        kd_max = max(2.0 * loop.kd, 1.5 * _finite(_kd_limit(loop.with_gains(0.1 * loop.kp, loop.kd)), 4 * loop.kd))
    kp = np.linspace(kp_max / n, kp_max, n)
    kd = np.linspace(0.0, kd_max, n)
    rho = np.array([[loop.with_gains(float(p), float(d)).spectral_radius() for p in kp] for d in kd])
    return StabilityRegion(kp, kd, rho)


def _finite(x: float, fallback: float) -> float:
    return x if math.isfinite(x) else fallback


def _boundary(stable_at: float, unstable_at: float, stable: Callable[[float], bool]) -> float:
    lo, hi = stable_at, unstable_at
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if stable(mid):
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return 0.5 * (lo + hi)


def _limit(stable: Callable[[float], bool], start: float) -> float:
    """The boundary above ``start`` of a predicate that holds below it: doubled until false, then bisected.

    From a false ``start``: halved until true first (nan when never, inf when no limit up to 1e12 × start).
    """
    x = start
    if not stable(x):
        for _ in range(200):
            x *= 0.5
            if stable(x):
                return _boundary(x, 2 * x, stable)
        return math.nan
    hi = x
    while stable(hi):
        hi *= 2.0
        if hi > 1e12 * start:
            return math.inf
    return _boundary(hi / 2.0, hi, stable)


def kp_limit(loop: JointLoop) -> float:
    """The K_p [1/s²] above the loop's at which its K_d stops being stable (the boundary, to 1e-12 relative).

    From the loop's K_p: doubled until unstable, then bisected; from an unstable K_p, halved until
    stable first (nan when no K_p is stable at this K_d, inf when no limit is found up to 1e12 × K_p).
    """
    return _limit(lambda kp: loop.with_gains(kp, loop.kd).stable, loop.kp)


def kp_factor_limit(loop: CoupledLoop) -> float:
    """The factor f on every joint's K_p (K_d held) where the coupled loop stops being stable (as :func:`kp_limit`)."""
    return _limit(lambda f: loop.with_gains(f * loop.kp, loop.kd).stable, 1.0)


def _kd_limit(loop: JointLoop) -> float:
    """The K_d [1/s] above the loop's at which its K_p stops being stable (inf: none found)."""

    def stable(kd: float) -> bool:
        return loop.with_gains(loop.kp, kd).stable

    if not stable(loop.kd):
        return math.nan
    lo, hi = loop.kd, max(2.0 * loop.kd, 1e-6 / loop.period)
    while stable(hi):
        lo, hi = hi, 2.0 * hi
        if hi > 1e12 / loop.period:
            return math.inf
    return _boundary(lo, hi, stable)
