r"""Gains that meet overshoot and settling specs on the sampled, delayed loop (not only on eq. (5)).

The continuous design (:func:`ctc.gains.gains_from_overshoot_settling`) meets the specs exactly on
ë + K_d ė + K_p e = 0; sampled with period T, delayed d periods, lagged and estimated, the same gains
overshoot more and settle later (or diverge). Here, per joint, with K_p = ω_n², K_d = 2ζω_n:

1. at a given ω_n, ζ is the smallest damping whose sampled response (:mod:`ctc.analysis.response`)
   overshoots at most the spec (bisection, from the continuous ζ upwards);
2. along that curve, ω_n is the slowest whose sampled 2 % settling time is at most the spec
   (bisection on ω_n, from the continuous ω_n).

With a whole gravity stiffness K_g (n, n) the joints are coupled (:class:`~ctc.analysis.loop.CoupledLoop`):
each joint's specs are then those of its response in the coupled loop, every joint started from the same
error (as ``--initial-error`` does), and the joints are designed in turn, the others' gains held, until
no gain moves by more than 1e-6 (Gauss–Seidel sweeps).

The result meets both specs on the exact discrete model (overshoot to 1e-6 %, settling to 1e-6
relative), or :class:`~ctc.exceptions.InvalidGain` says that no gains do for this period: the
fastest settling reachable with that overshoot, and where it is reached.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NoReturn

import numpy as np
from numpy.typing import ArrayLike

from ctc.analysis.loop import CoupledLoop, FloatArray, JointLoop
from ctc.analysis.response import SampledSpecs, coupled_specs, sampled_specs
from ctc.exceptions import InvalidGain
from ctc.gains import DiagonalGains, gains_from_overshoot_settling

__all__ = ["SampledDesign", "design_sampled_gains"]

#: Slack of the overshoot spec [%] (a response that overshoots by 1e-6 % does not overshoot).
OVERSHOOT_SLACK = 1e-6
_STEP = 1.15  # the factor of the bracketing searches
_ITERATIONS = 40
_SWEEPS = 12  # the most Gauss–Seidel sweeps over coupled joints

#: The specs of the loop at (ω_n, ζ) [rad/s, 1], inf when it is unstable.
Evaluate = Callable[[float, float], SampledSpecs]


@dataclass(frozen=True, eq=False)
class SampledDesign:
    """Per-joint gains for the sampled loop and the specs they reach there. Arrays have shape (n,).

    Attributes:
        gains: K_p [1/s²], K_d [1/s] for the sampled loop.
        continuous: the continuous design's gains for the same specs (eq. 5).
        overshoot_percent: the sampled loop's overshoot [%] with ``gains``.
        settling_time_s: its 2 % settling time [s].
        rise_time_s: its 10-90 % rise time [s].
    """

    gains: DiagonalGains
    continuous: DiagonalGains
    overshoot_percent: FloatArray
    settling_time_s: FloatArray
    rise_time_s: FloatArray


def _zeta_for(evaluate: Evaluate, wn: float, overshoot: float, zeta0: float) -> float | None:
    """The smallest ζ (to 1e-6 relative) whose sampled overshoot at ω_n is ≤ the spec, None when none is stable."""

    def meets(z: float) -> bool:
        return evaluate(wn, z).overshoot_percent <= overshoot + OVERSHOOT_SLACK

    z = zeta0
    if meets(z):
        lo, hi = z, z
        for _ in range(_ITERATIONS):
            lo /= _STEP
            if not meets(lo):
                break
        else:
            return lo
    else:
        lo = hi = z
        for _ in range(_ITERATIONS):
            hi *= _STEP
            if meets(hi):
                break
            if math.isinf(evaluate(wn, hi).settling_time_s) and math.isinf(evaluate(wn, hi).overshoot_percent):
                return None  # unstable: more damping only destabilises the sampled loop
        else:
            return None
        lo = hi / _STEP
    while hi - lo > 1e-6 * hi:
        mid = 0.5 * (lo + hi)
        if meets(mid):
            hi = mid
        else:
            lo = mid
    return hi


def _design_one(
    evaluate: Evaluate, overshoot: float, settling: float, wn0: float, zeta0: float, refuse: Callable[..., NoReturn]
) -> tuple[float, float]:
    """(ω_n, ζ) meeting both specs on the sampled loop (see the module docstring)."""
    best = (math.inf, wn0)

    def settles(wn: float) -> tuple[float, float | None]:
        nonlocal best
        z = _zeta_for(evaluate, wn, overshoot, zeta0)
        ts = math.inf if z is None else evaluate(wn, z).settling_time_s
        best = min(best, (ts, wn))
        return ts, z

    wn = wn0
    ts, z = settles(wn)
    for _ in range(4 * _ITERATIONS):  # too fast for the period: slower until some damping is stable
        if z is not None:
            break
        wn /= _STEP
        ts, z = settles(wn)
    else:
        refuse(best)
    if ts <= settling:
        hi, lo = wn, wn
        z_hi: float | None = z
        for _ in range(4 * _ITERATIONS):
            lo = hi / _STEP
            ts_lo, z_lo = settles(lo)
            if ts_lo > settling:
                break
            hi, z_hi = lo, z_lo
    else:
        lo, previous = wn, ts
        for _ in range(4 * _ITERATIONS):
            hi = lo * _STEP
            ts_hi, z_hi = settles(hi)
            if ts_hi <= settling:
                break
            if ts_hi > previous or z_hi is None:  # past the fastest the period allows
                refuse(best)
            lo, previous = hi, ts_hi
        else:
            refuse(best)
    assert z_hi is not None
    while hi - lo > 1e-6 * hi:
        mid = 0.5 * (lo + hi)
        ts_mid, z_mid = settles(mid)
        if ts_mid <= settling and z_mid is not None:
            hi, z_hi = mid, z_mid
        else:
            lo = mid
    return hi, z_hi


def _refuser(template: JointLoop, overshoot: float, settling: float, joint: int) -> Callable[..., NoReturn]:
    def refuse(best: tuple[float, float]) -> NoReturn:
        ts, wn = best
        where = f"{ts:.4g} s (at wn = {wn:.4g} rad/s)" if math.isfinite(ts) else "none: no stable gains found"
        raise InvalidGain(
            "settling_time_s",
            settling,
            f"joint {joint}: no gains meet overshoot <= {overshoot:g} % and 2 % settling <= {settling:g} s on the "
            f"sampled loop (T = {template.period:g} s, {template.delay_periods} periods of delay, actuator lag "
            f"{template.actuator_time_constant:g} s, velocity {template.velocity}): the fastest settling with "
            f"that overshoot is {where}; allow a longer settling time or use a shorter period",
        )

    return refuse


def design_sampled_gains(
    overshoot_percent: ArrayLike, settling_time_s: ArrayLike, template: JointLoop, stiffness: ArrayLike | None = None
) -> SampledDesign:
    """K_p, K_d per joint whose sampled loop (``template``'s T, d, T_a, estimate) meets both specs.

    Args:
        overshoot_percent: overshoot [%], 0 ≤ OS < 100, scalar or shape (n,).
        settling_time_s: 2 % settling time [s] > 0, scalar or shape (n,).
        template: the loop's settings (its gains are replaced).
        stiffness: the gravity stiffness at q*: K_g [1/s²] of shape (n, n) (the joints coupled), or each
            joint's κ (scalar or shape (n,): decoupled); None: the template's κ.

    Raises:
        InvalidGain: a spec out of range (as :func:`ctc.gains.gains_from_overshoot_settling`), or specs that
            no gains meet at this period (the joint and the fastest reachable settling named).
    """
    k = np.asarray(template.stiffness if stiffness is None else stiffness, dtype=float)
    n_k = k.shape[0] if k.ndim == 2 else k.size
    continuous = gains_from_overshoot_settling(overshoot_percent, settling_time_s)
    if n_k > 1 and continuous.kp.size == 1:
        continuous = DiagonalGains(np.repeat(continuous.kp, n_k), np.repeat(continuous.kd, n_k))
    n = continuous.kp.size
    os_arr, ts_arr = (np.broadcast_to(np.asarray(x, float), (n,)) for x in (overshoot_percent, settling_time_s))
    if k.ndim == 2 and k.shape != (n, n):
        raise InvalidGain("stiffness", k, f"expected a ({n}, {n}) matrix, one row per joint")
    if k.ndim < 2 and k.size not in (1, n):
        raise InvalidGain("stiffness", k, f"expected 1 or {n} values, one per joint")
    wn0 = np.sqrt(continuous.kp)
    zeta0 = continuous.kd / (2.0 * wn0)
    if k.ndim == 2 and n > 1:
        return _design_coupled(template, k, os_arr, ts_arr, continuous, wn0, zeta0)
    kappa = np.broadcast_to(k.reshape(-1), (n,))
    kp, kd, got = [], [], []
    for i in range(n):
        joint = dataclasses.replace(template, stiffness=float(kappa[i]))

        def evaluate(wn: float, z: float, joint: JointLoop = joint) -> SampledSpecs:
            return sampled_specs(joint.with_gains(wn * wn, 2.0 * z * wn))

        refuse = _refuser(template, float(os_arr[i]), float(ts_arr[i]), i)
        wn, zeta = _design_one(evaluate, float(os_arr[i]), float(ts_arr[i]), float(wn0[i]), float(zeta0[i]), refuse)
        kp.append(wn * wn)
        kd.append(2.0 * zeta * wn)
        got.append(evaluate(wn, zeta))
    return _result(np.array(kp), np.array(kd), continuous, got)


def _design_coupled(
    template: JointLoop,
    stiffness: FloatArray,
    os_arr: np.ndarray,
    ts_arr: np.ndarray,
    continuous: DiagonalGains,
    wn0: np.ndarray,
    zeta0: np.ndarray,
) -> SampledDesign:
    """The joints designed in turn on the coupled loop, the others held, until the gains stop moving."""
    s = template.sampling
    wn, zeta = wn0.astype(float).copy(), zeta0.astype(float).copy()
    n = len(wn)
    for _ in range(_SWEEPS):
        before = np.concatenate([wn, zeta])
        for i in range(n):

            def evaluate(w: float, z: float, i: int = i) -> SampledSpecs:
                w_all, z_all = wn.copy(), zeta.copy()
                w_all[i], z_all[i] = w, z
                return coupled_specs(CoupledLoop(w_all**2, 2.0 * z_all * w_all, stiffness, s))[i]

            refuse = _refuser(template, float(os_arr[i]), float(ts_arr[i]), i)
            wn[i], zeta[i] = _design_one(evaluate, float(os_arr[i]), float(ts_arr[i]), wn[i], zeta[i], refuse)
        if np.max(np.abs(np.concatenate([wn, zeta]) - before) / before) <= 1e-6:
            break
    kp, kd = wn**2, 2.0 * zeta * wn
    return _result(kp, kd, continuous, coupled_specs(CoupledLoop(kp, kd, stiffness, s)))


def _result(kp: np.ndarray, kd: np.ndarray, continuous: DiagonalGains, got: list[SampledSpecs]) -> SampledDesign:
    return SampledDesign(
        DiagonalGains(kp, kd),
        continuous,
        np.array([g.overshoot_percent for g in got]),
        np.array([g.settling_time_s for g in got]),
        np.array([g.rise_time_s for g in got]),
    )
