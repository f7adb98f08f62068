r"""The normalized step response of the error system (5) and its time-domain specs, for ω_n = 1.

y(ω_n t) is the unit step response of 1/(s² + 2ζ s + 1) at the normalized time ω_n t [rad]
(``wn_t`` in the code; equivalently 1 − e/e(0) for an initial error with ė(0) = 0); it depends
on ζ only, so each spec of a joint with natural frequency ω_n is the normalized one divided by
ω_n (times for t, times ω_n for the bandwidth). Definitions: see :mod:`ctc.gains`. Everything here is solved to the
last bit with closed forms or bisection (numpy only, no approximations such as 4/ζ).

Every loop is bounded (:data:`MAX_DOUBLINGS`, :data:`MAX_HALVINGS`), and ζ must lie in
[:data:`ZETA_MIN`, :data:`ZETA_MAX`], the range where the answers mean something in doubles:

- below ζ = 1e-9 the response rings for ln(50)/(2πζ) ≈ 6e8 periods before it settles, and the
  phase ω_d t of the last of them carries a rounding error ε ω_n t_s ≈ 4e9 ε ≈ 1e-6 rad that grows
  as 1/ζ (at ζ = 1e-30 the settling time has no correct digit);
- above ζ = 1e9 the two real poles (ζ ± √(ζ² − 1)) ω_n are 4ζ² ≈ 4e18 apart, beyond the
  precision of a double (1/ε ≈ 4.5e15): the fast one no longer shows in any spec.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ctc.exceptions import InvalidGain

#: Settling band: |y − 1| ≤ 2 %.
SETTLING_BAND = 0.02
#: Rise time thresholds: 10 % to 90 % of the final value.
RISE_LOW, RISE_HIGH = 0.1, 0.9

#: The damping ratios ζ for which the specs are computed (see the module docstring).
ZETA_MIN, ZETA_MAX = 1e-9, 1e9
#: Iteration caps: doublings of a bracket from 1 (2**1100 overflows any double) and halvings of a
#: bracket (bisection of any finite double interval reaches adjacent doubles within 2100 halvings).
MAX_DOUBLINGS, MAX_HALVINGS = 1100, 2200

FloatArray = NDArray[np.float64]


def check_zeta(zeta: float) -> float:
    """ζ as a float if ZETA_MIN ≤ ζ ≤ ZETA_MAX.

    Raises:
        InvalidGain: ζ is not a number in that range; the message names the range.
    """
    z = float(zeta)
    if not ZETA_MIN <= z <= ZETA_MAX:  # also refuses NaN
        raise InvalidGain("zeta", z, f"expected {ZETA_MIN:g} <= zeta <= {ZETA_MAX:g} (the range where specs are exact)")
    return z


# ---------------------------------------------------------------------------------------------------------------
# The normalized response of (5): a function of wn_t = wn * t [rad] and zeta only.


def one_minus_y(wn_t: float, zeta: float) -> float:
    """e/e(0) = 1 − y of (5) with ė(0) = 0, at the normalized time wn_t = ω_n t, written without cancellation."""
    if zeta < 1.0:
        wd = math.sqrt((1.0 - zeta) * (1.0 + zeta))
        return math.exp(-zeta * wn_t) * (math.cos(wd * wn_t) + zeta * math.sin(wd * wn_t) / wd)
    if zeta == 1.0:
        return math.exp(-wn_t) * (1.0 + wn_t)
    beta = math.sqrt((zeta - 1.0) * (zeta + 1.0))
    slow = 1.0 / (zeta + beta)  # |slow pole| = zeta - beta, without cancellation
    x = -2.0 * beta * wn_t  # e^{-zeta wn_t} (cosh + zeta sinh/beta)(beta wn_t), factored as e^{-slow wn_t} (...)
    return math.exp(-slow * wn_t) * (0.5 * (1.0 + math.exp(x)) - zeta * math.expm1(x) / (2.0 * beta))


def _bisect(f: Callable[[float], float], lo: float, hi: float) -> float:
    """The root of a function with f(lo) > 0 ≥ f(hi), to the last bit (bisection: robust, ~55 evaluations).

    Raises:
        ArithmeticError: no convergence within :data:`MAX_HALVINGS` halvings (an interval that is not finite).
    """
    for _ in range(MAX_HALVINGS):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            return 0.5 * (lo + hi)
        if f(mid) > 0.0:
            lo = mid
        else:
            hi = mid
    raise ArithmeticError(f"bisection on [{lo!r}, {hi!r}] did not converge in {MAX_HALVINGS} halvings")


def _bracket_up(f: Callable[[float], float], cap: float = math.inf) -> float:
    """An x ≤ cap with f(x) ≤ 0, doubling from 1 (f decreasing; the caller knows f(cap) ≤ 0 if cap is finite).

    Raises:
        ArithmeticError: f stays > 0 over :data:`MAX_DOUBLINGS` doublings (up to the largest double).
    """
    hi = 1.0
    for _ in range(MAX_DOUBLINGS):
        if hi >= cap or f(hi) <= 0.0:
            return min(hi, cap)
        hi *= 2.0
    raise ArithmeticError(f"no sign change of the step response up to wn_t = {hi!r}")


def overshoot_from_zeta(zeta: float) -> float:
    """Fractional overshoot exp(−πζ/√(1−ζ²)) of (5) (0 for ζ ≥ 1)."""
    if zeta >= 1.0:
        return 0.0
    return math.exp(-math.pi * zeta / math.sqrt((1.0 - zeta) * (1.0 + zeta)))


def zeta_from_overshoot(overshoot: float) -> float:
    """Damping ratio ζ = −ln(OS)/√(π² + ln² OS) for a fractional overshoot 0 ≤ OS < 1 (OS = 0 gives ζ = 1)."""
    if overshoot == 0.0:
        return 1.0
    log_os = math.log(overshoot)
    return -log_os / math.sqrt(math.pi**2 + log_os**2)


def normalized_rise_time(zeta: float) -> float:
    """ω_n t_r: the 10-90 % rise time of (5) for ω_n = 1 [rad/s], ZETA_MIN ≤ ζ ≤ ZETA_MAX."""
    zeta = check_zeta(zeta)
    # 1 - y falls monotonically from 1 until the first peak at wn_t = pi / wd (no peak for zeta >= 1).
    cap = math.pi / math.sqrt((1.0 - zeta) * (1.0 + zeta)) if zeta < 1.0 else math.inf
    times = []
    for level in (RISE_LOW, RISE_HIGH):

        def f(wn_t: float, level: float = level) -> float:
            return one_minus_y(wn_t, zeta) - (1.0 - level)

        times.append(_bisect(f, 0.0, _bracket_up(f, cap)))
    return times[1] - times[0]


def normalized_settling_time(zeta: float) -> float:
    """ω_n t_s: the 2 % settling time sup{ω_n t : |y(ω_n t) − 1| > 0.02} of (5), ω_n = 1 rad/s, ZETA_MIN ≤ ζ ≤ ZETA_MAX.

    For ζ ≥ 1, 1 − y decreases monotonically to 0. For ζ < 1, the extrema of 1 − y
    are at ω_n t_k = kπ/ω_d with |1 − y| = OS^k exactly; the last one outside the
    band is k = max{k : OS^k > 0.02}, and |1 − y| then falls monotonically to its
    next zero at ((k + 1)π − arccos ζ)/ω_d, crossing 0.02 once on the way.
    """
    zeta = check_zeta(zeta)
    if zeta >= 1.0:

        def f(wn_t: float) -> float:
            return one_minus_y(wn_t, zeta) - SETTLING_BAND

        return _bisect(f, 0.0, _bracket_up(f))
    wd = math.sqrt((1.0 - zeta) * (1.0 + zeta))
    log_os = -math.pi * zeta / wd
    log_band = math.log(SETTLING_BAND)
    k = max(0, math.ceil(log_band / log_os) - 1)  # k <= 1.3e9 for zeta >= ZETA_MIN: exact in a double
    for _ in range(4):  # guard the float rounding of the ceil: one step at most either way
        if k > 0 and k * log_os <= log_band:
            k -= 1
        elif (k + 1) * log_os > log_band:
            k += 1
    sign = -1.0 if k % 2 else 1.0

    def g(wn_t: float) -> float:
        return sign * one_minus_y(wn_t, zeta) - SETTLING_BAND

    return _bisect(g, k * math.pi / wd, ((k + 1) * math.pi - math.atan2(wd, zeta)) / wd)


def normalized_bandwidth(zeta: float) -> float:
    """ω_bw/ω_n of ω_n²/(s² + 2ζω_n s + ω_n²) at −3 dB (|H| = 1/√2), in closed form, ZETA_MIN ≤ ζ ≤ ZETA_MAX."""
    zeta = check_zeta(zeta)
    a = 2.0 * zeta * zeta - 1.0  # (omega/wn)^2 = -a + sqrt(a^2 + 1), the positive root of u^2 + 2au - 1 = 0
    root = math.hypot(a, 1.0)
    u = 1.0 / (a + root) if a > 0.0 else root - a
    return math.sqrt(u)
