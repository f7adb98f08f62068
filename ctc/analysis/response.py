r"""The step-response specs of the sampled loop, as ``ctc simulate`` starts it from an initial error.

The response is :math:`y(t) = 1 - e(t)/e(0)` from e(0) ≠ 0, ė(0) = 0 (the definition of
:mod:`ctc.gains`, there the unit step response of ω_n²/(s² + 2ζω_n s + ω_n²)), here of the sampled
loop started as the simulator starts it (:meth:`~ctc.analysis.loop.JointLoop.initial_state`), evaluated
exactly between the instants on ``substeps`` points per period:

- overshoot [%]: (max y − 1)·100 (0 when y never exceeds 1);
- rise time [s]: from the first time y = 0.1 to the first time y = 0.9 (linear interpolation between samples);
- settling time [s]: the last time |y − 1| = 0.02 (interpolated), inf when it never settles within the horizon.

:func:`coupled_specs` gives each joint's specs of the joints coupled by gravity
(:class:`~ctc.analysis.loop.CoupledLoop`), all started from the same error, as ``--initial-error`` starts them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ctc.analysis.loop import CoupledLoop, FloatArray, JointLoop

__all__ = ["SETTLING_BAND", "SampledSpecs", "band_time", "coupled_specs", "horizon", "sampled_specs", "specs_of"]

#: The settling band |y − 1| ≤ 2 %.
SETTLING_BAND = 0.02
#: The longest horizon of a response [periods].
MAX_PERIODS = 200_000


@dataclass(frozen=True)
class SampledSpecs:
    """Step-response specs of one joint's sampled loop (see the module docstring).

    Attributes:
        overshoot_percent: overshoot [%] (inf when unstable).
        rise_time_s: 10-90 % rise time [s] (inf when not reached).
        settling_time_s: 2 % settling time [s] (inf when it does not settle).
    """

    overshoot_percent: float
    rise_time_s: float
    settling_time_s: float


def _first_crossing(t: FloatArray, y: FloatArray, level: float) -> float:
    above = np.flatnonzero(y >= level)
    if len(above) == 0:
        return math.inf
    i = int(above[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - y[i - 1]) * (t[i] - t[i - 1]) / (y[i] - y[i - 1]))


def band_time(t: FloatArray, y: FloatArray, band: float = SETTLING_BAND) -> float:
    """The last time |y − 1| > ``band`` ends (linear interpolation between samples) [s]; inf if at the last sample."""
    dev = np.abs(y - 1.0)
    out = np.flatnonzero(dev > band)
    if len(out) == 0:
        return float(t[0])
    i = int(out[-1])
    if i == len(t) - 1:
        return math.inf
    return float(t[i] + (dev[i] - band) * (t[i + 1] - t[i]) / (dev[i] - dev[i + 1]))


def horizon(rho: float, size: int) -> int:
    """Periods after which a mode of radius ρ has shrunk below 1e-4 of its start (≥ 50, ≤ MAX_PERIODS)."""
    if not rho < 1.0:
        return 50
    if rho <= 1e-3:
        return 50 + 2 * size
    return int(min(MAX_PERIODS, max(50, math.ceil(math.log(1e-4) / math.log(rho)) + 4 * size)))


def specs_of(t: FloatArray, e: FloatArray) -> SampledSpecs:
    """The specs of an error response e(t) from e(0) ≠ 0 (shapes (N,))."""
    y = 1.0 - e / e[0]
    return SampledSpecs(
        overshoot_percent=max(0.0, float(np.max(y)) - 1.0) * 100.0,
        rise_time_s=_first_crossing(t, y, 0.9) - _first_crossing(t, y, 0.1),
        settling_time_s=band_time(t, y),
    )


def sampled_specs(loop: JointLoop, substeps: int = 20) -> SampledSpecs:
    """Overshoot, rise and settling of the loop's response from an initial error (the module docstring)."""
    if not loop.stable:
        return SampledSpecs(math.inf, math.inf, math.inf)
    t, e = loop.error_response(horizon(loop.spectral_radius(), loop.size), substeps)
    return specs_of(t, e)


def coupled_specs(loop: CoupledLoop, substeps: int = 20) -> list[SampledSpecs]:
    """Each joint's specs in the coupled loop from the same initial error on every joint (``--initial-error``)."""
    n = len(loop.kp)
    if not loop.stable:
        return [SampledSpecs(math.inf, math.inf, math.inf)] * n
    size = loop.sampling.states(n)
    t, e = loop.error_response(horizon(loop.spectral_radius(), size), np.ones(n), substeps=substeps)
    return [specs_of(t, e[:, j]) for j in range(n)]
