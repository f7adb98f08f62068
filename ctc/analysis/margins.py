r"""The loop gain of one joint's sampled loop, its margins and bandwidth, with python-control.

Broken at the commanded acceleration (negative feedback, :mod:`ctc.analysis.loop`):

.. math::

    L(z) = z^{-d}\,\bigl((K_p - \kappa)\,G_y(z) + K_d\,G_{\dot y}(z)\bigr) \quad\text{(exact velocity)},\qquad
    L(z) = z^{-d}\,\bigl(K_p - \kappa + K_d\,E(z)\bigr)\,G_y(z),\quad
    E(z) = \frac{\alpha}{T}\,\frac{z - 1}{z - (1 - \alpha)} \quad\text{("difference")}

with G the zero-order-hold discretisation (``control.sample_system``) of 1/(s² + κ) (or with the lag
1/((s² + κ)(T_a s + 1))) to position and velocity, κ the joint's gravity stiffness (:mod:`ctc.analysis.loop`).
The closed loop's poles are the roots of 1 + L(z) = 0 (those of A_cl but the estimator's realisation's extra
pole at 0). Margins (``control.stability_margins``):

- gain margin [dB]: 20 log10 of the factor on L that reaches −1 at the phase crossover python-control
  picks (the smallest); the stable range of factors k (k L stable) is :attr:`Margins.gain_range`;
- phase margin [deg] at the gain crossover, and the delay margin [s]:
  min over gain crossovers ω_c of ((180° + ∠L(e^{jω_c T})) mod 360°)/ω_c — an extra delay of m whole
  periods keeps the loop stable while m T is below it;
- bandwidth [rad/s]: the −3 dB frequency of the set-point response
  :math:`K_p z^{-d} G_y / (1 + L)` (the sampled analogue of ω_n²/(s² + 2ζω_n s + ω_n²) of :mod:`ctc.gains`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctc.analysis.loop import JointLoop

__all__ = [
    "Margins",
    "bandwidth",
    "closed_loop_tf",
    "estimator_tf",
    "frequencies",
    "loop_gain",
    "margins",
    "plant_ss",
    "response",
    "setpoint_tf",
]


def _control() -> Any:
    """python-control, imported when used.

    Raises:
        CtcError: it is not installed (``pip install 'ctc[analysis]'``).
    """
    try:
        import control
    except ImportError:
        from ctc.exceptions import CtcError

        raise CtcError("the loop analysis needs python-control: pip install 'ctc[analysis]'") from None
    return control


def plant_ss(loop: JointLoop) -> Any:
    """G: the ZOH-discretised plant from the held acceleration to (position, velocity) (StateSpace, dt = T)."""
    ct = _control()
    a, b = loop.continuous_plant()
    m = a.shape[0]
    c = np.zeros((2, m))
    c[0, 0], c[1, 1] = 1.0, 1.0
    return ct.sample_system(ct.ss(a, b.reshape(m, 1), c, np.zeros((2, 1))), loop.period, method="zoh")


def _delay(loop: JointLoop) -> Any:
    ct = _control()
    return ct.tf2ss(ct.tf([1.0], [1.0] + [0.0] * loop.delay_periods, loop.period))


def estimator_tf(loop: JointLoop) -> Any:
    """E(z): the velocity estimate from the position ("difference"), or None for the exact velocity."""
    if not loop.estimated:
        return None
    a, t = loop.filter_gain, loop.period
    return _control().tf([a / t, -a / t], [1.0, -(1.0 - a)], t)


def loop_gain(loop: JointLoop) -> Any:
    """L(z) of the module docstring (a python-control StateSpace, dt = T: the double pole at 1 kept exact)."""
    ct = _control()
    g = plant_ss(loop)
    est = estimator_tf(loop)
    kp = loop.kp - loop.stiffness  # c = −(K_p − κ) x − K_d v̂: the law cancels G where it measured q
    if est is None:
        law = ct.ss([], [], [], [[kp, loop.kd]], loop.period) * g
    else:
        law = (kp + loop.kd * ct.tf2ss(est)) * g[0, 0]
    return _delay(loop) * law


def closed_loop_tf(loop: JointLoop) -> Any:
    """1/(1 + L): the sensitivity (StateSpace); its poles are the closed loop's."""
    return _control().feedback(1, loop_gain(loop))


def setpoint_tf(loop: JointLoop) -> Any:
    """The set-point response K_p z^{-d} G_y / (1 + L) (StateSpace, dt = T)."""
    return loop.kp * _delay(loop) * plant_ss(loop)[0, 0] * closed_loop_tf(loop)


def frequencies(loop: JointLoop, count: int = 3000) -> np.ndarray:
    """A log grid [rad/s] from 1e-4·ω_ref to just below Nyquist π/T, ω_ref = min(√K_p, 1/T)."""
    ref = min(math.sqrt(loop.kp), 1.0 / loop.period)
    return np.geomspace(1e-4 * ref, math.pi / loop.period * (1 - 1e-9), count)


def response(sys: Any, w: np.ndarray, period: float) -> np.ndarray:
    """sys(e^{jωT}) on the grid w [rad/s], complex, shape (len(w),)."""
    return np.asarray(sys(np.exp(1j * w * period))).reshape(-1)


@dataclass(frozen=True)
class Margins:
    """The margins of one joint's loop (see the module docstring); inf where L never reaches the crossing.

    Attributes:
        gain_margin_db: 20 log10 gm [dB].
        phase_margin_deg: the phase margin [deg].
        delay_margin_s: the extra delay the loop tolerates [s] (None when the loop is unstable).
        phase_crossover_rad_s: where ∠L = −180° [rad/s] (nan: none).
        gain_crossover_rad_s: where |L| = 1 [rad/s] (nan: none).
        gain_range: (k_lo, k_hi): the loop stays stable for k L with k_lo < k < k_hi (containing 1 when stable).
        bandwidth_rad_s: −3 dB of the set-point response [rad/s].
    """

    gain_margin_db: float
    phase_margin_deg: float
    delay_margin_s: float | None
    phase_crossover_rad_s: float
    gain_crossover_rad_s: float
    gain_range: tuple[float, float]
    bandwidth_rad_s: float


def _db(gm: float) -> float:
    if not math.isfinite(gm) or gm <= 0:
        return math.inf if (math.isinf(gm) or math.isnan(gm)) else -math.inf
    return 20.0 * math.log10(gm)


def margins(loop: JointLoop) -> Margins:
    """Gain, phase and delay margins, the stable gain range and the bandwidth of the loop (python-control).

    ``control.stability_margins`` reads L's frequency response on :func:`frequencies` (evaluated on the
    state-space L: its polynomial method loses the double pole at z = 1 to round-off for small T).
    """
    ct = _control()
    lg = loop_gain(loop)
    w = frequencies(loop)
    h = response(lg, w, loop.period)
    data = (np.abs(h), np.unwrap(np.angle(h)) * 180.0 / math.pi, w)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, wpc, wgc, _ = ct.stability_margins(data)
        gms, pms, _, _, wgcs, _ = ct.stability_margins(data, returnall=True)
    gm_grid = float(gm)
    gm, gms = _with_nyquist(lg, loop, gm_grid, np.atleast_1d(gms))
    if gm != gm_grid:
        wpc = math.pi / loop.period
    delay = None
    if loop.stable:
        crossings = [(float(p), float(x)) for p, x in zip(np.atleast_1d(pms), np.atleast_1d(wgcs), strict=True)]
        crossings = [(p, x) for p, x in crossings if x > 0 and math.isfinite(p)]
        delay = min(((p % 360.0) * math.pi / 180.0 / x for p, x in crossings), default=math.inf)
    return Margins(
        gain_margin_db=_db(float(gm)),
        phase_margin_deg=float(pm),
        delay_margin_s=delay,
        phase_crossover_rad_s=float(wpc),
        gain_crossover_rad_s=float(wgc),
        gain_range=_gain_range(loop, gms),
        bandwidth_rad_s=bandwidth(loop),
    )


def _with_nyquist(lg: Any, loop: JointLoop, gm: float, gms: np.ndarray) -> tuple[float, np.ndarray]:
    """The margins with the crossing at Nyquist itself (z = −1, where L is real), which a grid below it misses."""
    at = complex(response(lg, np.array([math.pi / loop.period]), loop.period)[0])
    if at.real < 0 and abs(at.imag) <= 1e-9 * abs(at):
        k = 1.0 / abs(at)
        gms = np.append(gms, k)
        if not (math.isfinite(gm) and gm > 0) or abs(math.log(k)) < abs(math.log(gm)):
            gm = k
    return gm, gms


def _gain_range(loop: JointLoop, factors: np.ndarray) -> tuple[float, float]:
    """The interval of k around 1 over which k L stays stable: between the crossings' factors nearest 1."""
    ks = sorted(float(k) for k in factors if math.isfinite(k) and k > 0)
    lo = max((k for k in ks if k < 1.0), default=0.0)
    hi = min((k for k in ks if k > 1.0), default=math.inf)
    if not loop.stable:
        return (math.nan, math.nan)
    return (lo, hi)


def bandwidth(loop: JointLoop) -> float:
    """The first frequency [rad/s] below Nyquist where |T_sp| drops 3 dB below its DC gain 1 (inf: never)."""
    tsp = setpoint_tf(loop)
    w = frequencies(loop, 4000)
    mag = np.abs(response(tsp, w, loop.period))
    below = np.flatnonzero(mag < 1.0 / math.sqrt(2.0))
    if len(below) == 0:
        return math.inf
    i = int(below[0])
    if i == 0:
        return float(w[0])
    lo, hi = float(w[i - 1]), float(w[i])
    for _ in range(60):  # bisection on the exact response between the two grid points
        mid = 0.5 * (lo + hi)
        if abs(response(tsp, np.array([mid]), loop.period)[0]) < 1.0 / math.sqrt(2.0):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
