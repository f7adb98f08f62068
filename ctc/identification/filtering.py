r"""The low-pass of identification from positions and torques: cut-off, derivatives, parallel filtering, decimation.

When a log has positions and torques only, velocities and accelerations are estimated from the
positions x (trajectory coordinates, shape (N, nv)) by one zero-phase low-pass F (Butterworth of
order 4, run forward and backward: ``scipy.signal.sosfiltfilt``, odd padding over four cut-off
periods) and central differences:

.. math::

    \hat x = F x, \qquad \hat{\dot x} = D \hat x, \qquad \hat{\ddot x} = D \hat{\dot x}.

**Parallel filtering.** The same F is then applied to every column of the stacked regressor
Y(x̂, ẋ̂, ẍ̂) (friction columns included) and to the torques, and the fit is made on

.. math::

    F\tau = (F Y)\,\Phi \qquad (\text{F linear: } F(Y\Phi) = (FY)\Phi \text{ exactly, edges included}),

so the measured and the predicted torques see the same attenuation (a Coulomb column
tanh(q̇/ε) is as broadband as the torque step it explains: filtering τ alone biased the base
parameters of the paper's arm by 4 % median, 40 % worst on noise-free 1 kHz logs with Coulomb
friction; filtering both leaves 3·10⁻⁷ median, 2·10⁻⁵ worst).

**Default cut-off.** f_c = 10 × the motion's bandwidth (the frequency below which 99.9 % of the
positions' power lies, mean removed, Hann window), at most 0.4 f_s; the choice is stated
("chosen from the data's bandwidth") next to a cut-off that was "given".

**Decimation.** Filtered residuals are correlated over about f_s / (2 f_c) samples, so the OLS
covariance s²(WᵀW)⁻¹ of all rows understates the errors about √ of that. The fit keeps every
n_d-th filtered row,

.. math::

    n_d = \left\lceil \frac{f_s}{2 B} \right\rceil, \qquad
    B = c\,f_c, \quad c = \int_0^\infty |H(f)|^4\,\frac{df}{f_c}
      = \Bigl(1 - \frac{1}{2m}\Bigr)\frac{\pi}{2m \sin(\pi/2m)} = 0.898 \ (m = 4),

B the noise-equivalent bandwidth of the zero-phase filter (|H|² = 1/(1 + (f/f_c)^{2m}) per pass):
sampled at 2B, torque noise white before the filter is white after it (its long-run variance per
row equals its variance, to the factor f_s / (2 B n_d) ≤ 1 of the rounding up). The estimate loses
next to nothing by it (its variance depends on the noise density in the regressor's band, far
below f_s / n_d, which decimation keeps) and the intervals become honest, conservative by at most
√(n_d / (n_d − 1)) (95 % intervals held the truth 96 % of the time over 100 noise seeds, against
48 % for s²(WᵀW)⁻¹ of every filtered row).

**Torque timing.** A sampled controller logs τ_k that it applies over [t_k, t_{k+1}) (zero-order
hold, "held"); a torque sensor or a continuous-control record gives τ(t_k) ("sampled"). Around
t_k a held torque is τ_{k−1} over the half-step before and τ_k over the half-step after, so the
torque that matches the states filtered at t_k is their mean,

.. math::

    \tau^{\text{aligned}}_k = \tfrac12\,(\tau_{k-1} + \tau_k)
    \qquad (\text{a delay of exactly } \Delta t / 2),

applied when the accelerations are estimated. A recorded acceleration a_k is the one τ_k gives at
t_k (ctc's records: a_k = ABA(q_k, v_k, τ_k)), so no shift is made then. The default is
"sampled": no shift unless asked, because a wrong shift costs as much as a missing one (the paper's
arm in closed loop at 500 Hz: the right timing leaves 2·10⁻⁵ in the worst base parameter, the
wrong one 5·10⁻² either way).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from ctc.exceptions import InvalidConfig, InvalidData
from ctc.regressor import FloatArray

#: When a torque sample acts: at its instant t_k ("sampled"), or over [t_k, t_{k+1}) ("held").
TorqueTiming = Literal["sampled", "held"]
TORQUE_TIMINGS: tuple[TorqueTiming, ...] = get_args(TorqueTiming)
#: The default: τ_k taken at t_k, as q_k is (no shift made unless asked; ctc's default records are sampled).
DEFAULT_TORQUE_TIMING: TorqueTiming = "sampled"
#: Order of the Butterworth filter (per pass; forward and backward doubles it).
FILTER_ORDER = 4
#: Default cut-off = this × the motion's bandwidth.
CUTOFF_FACTOR = 10.0
#: The cut-off is at most this fraction of the sampling rate (Nyquist = 0.5).
MAX_CUTOFF_FRACTION = 0.4
#: Cut-off periods of odd padding before filtering, and dropped at each end after it (edge transients).
EDGE_PERIODS = 4.0


def check_torque_timing(value: Any) -> TorqueTiming:
    """``value`` checked as a torque timing.

    Raises:
        InvalidConfig: not one of :data:`TORQUE_TIMINGS` (the valid ones listed).
    """
    for timing in TORQUE_TIMINGS:
        if value == timing:
            return timing
    raise InvalidConfig("torque_timing", f"unknown torque timing {value!r}", valid=TORQUE_TIMINGS)


def noise_bandwidth_factor(order: int = FILTER_ORDER) -> float:
    """The noise-bandwidth factor c = ∫₀^∞ |H|⁴ d(f/f_c) of the zero-phase Butterworth of ``order`` (0.898 for 4)."""
    n = 2 * order
    return (1.0 - 1.0 / n) * math.pi / (n * math.sin(math.pi / n))


def motion_bandwidth(x: FloatArray, fs: float, fraction: float = 0.999) -> float:
    """The frequency [Hz] below which ``fraction`` of the power of each column of x lies (mean removed, Hann window)."""
    n = len(x)
    window = np.hanning(n)[:, None]
    power = np.abs(np.fft.rfft((x - x.mean(axis=0)) * window, axis=0)) ** 2  # (n//2 + 1, nv)
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    total = power.sum(axis=0)
    band = 0.0
    for j in range(x.shape[1]):
        if total[j] <= 0:
            continue
        k = int(np.searchsorted(np.cumsum(power[:, j]) / total[j], fraction))
        band = max(band, float(freqs[min(k, len(freqs) - 1)]))
    return band


@dataclass(frozen=True)
class LowPass:
    """The zero-phase low-pass F of one log: its derivatives, and the parallel filter of W and τ.

    Attributes:
        fs: sampling rate [Hz].
        cutoff_hz: f_c [Hz], in (0, fs/2).
        bandwidth_hz: the motion's bandwidth [Hz] f_c was chosen from, or None when f_c was given.
        order: Butterworth order per pass.
    """

    fs: float
    cutoff_hz: float
    bandwidth_hz: float | None = None
    order: int = FILTER_ORDER

    @classmethod
    def of(cls, t: FloatArray, x: FloatArray, cutoff_hz: float | None = None) -> LowPass:
        """The filter for samples at times t [s], shape (N,), of positions x, shape (N, nv).

        Args:
            t: uniform sample times [s], shape (N,).
            x: positions (trajectory coordinates) [rad], shape (N, nv), for the default cut-off.
            cutoff_hz: f_c [Hz]; default :data:`CUTOFF_FACTOR` × the motion's bandwidth, at most
                :data:`MAX_CUTOFF_FRACTION` · f_s.

        Raises:
            InvalidData: a cut-off that is not a frequency in (0, f_s/2).
        """
        fs = 1.0 / float(np.median(np.diff(t)))
        if cutoff_hz is not None:
            cutoff = float(cutoff_hz)
            if not (math.isfinite(cutoff) and 0 < cutoff < fs / 2):
                raise InvalidData(f"cut-off {cutoff_hz!r} Hz: expected a frequency in (0, {fs / 2:g}) Hz (Nyquist)")
            return cls(fs, cutoff)
        band = motion_bandwidth(x, fs)
        cap = MAX_CUTOFF_FRACTION * fs
        return cls(fs, cap if band <= 0 else min(CUTOFF_FACTOR * band, cap), bandwidth_hz=band)

    @property
    def chosen(self) -> bool:
        """True when f_c was chosen from the data's bandwidth, False when it was given."""
        return self.bandwidth_hz is not None

    @property
    def edge_samples(self) -> int:
        """Samples dropped at each end after filtering: :data:`EDGE_PERIODS` cut-off periods."""
        return math.ceil(EDGE_PERIODS * self.fs / self.cutoff_hz)

    @property
    def decimation(self) -> int:
        """n_d = ⌈f_s / (2 c f_c)⌉: every n_d-th filtered row is fitted (module docstring)."""
        return max(1, math.ceil(self.fs / (2.0 * noise_bandwidth_factor(self.order) * self.cutoff_hz) - 1e-9))

    def apply(self, x: FloatArray) -> FloatArray:
        """F x: each column of x (shape (N, ...)) low-passed along axis 0, zero-phase; shape kept."""
        from scipy.signal import butter, sosfiltfilt

        sos = butter(self.order, self.cutoff_hz, btype="low", fs=self.fs, output="sos")
        pad = min(round(EDGE_PERIODS * self.fs / self.cutoff_hz), len(x) - 1)  # odd extension
        return np.asarray(sosfiltfilt(sos, x, axis=0, padlen=pad), dtype=float)

    def derivatives(
        self, t: FloatArray, x: FloatArray, v: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Filtered positions, velocities and accelerations, each (N, nv), from x (and v when measured).

        Args:
            t: sample times [s], shape (N,).
            x: positions [rad], shape (N, nv).
            v: measured velocities [rad/s], shape (N, nv), or None (then D F x).
        """
        x_f = self.apply(x)
        v_f = np.gradient(x_f, t, axis=0) if v is None else self.apply(v)
        return x_f, v_f, np.gradient(v_f, t, axis=0)

    def parallel(self, w: FloatArray, y: FloatArray, nv: int) -> tuple[FloatArray, FloatArray]:
        """F on every column of the stacked W and on y, then every n_d-th sample (module docstring).

        Args:
            w: stacked regressor, shape (N·nv, r), rows k·nv + i.
            y: stacked torques [N m], shape (N·nv,).
            nv: rows per sample.

        Returns:
            F W and F y at samples 0, n_d, 2 n_d, ...: shapes (N_d·nv, r) and (N_d·nv,).
        """
        n = len(y) // nv
        w_f = self.apply(w.reshape(n, nv, -1))[:: self.decimation]  # (N_d, nv, r)
        y_f = self.apply(y.reshape(n, nv))[:: self.decimation]  # (N_d, nv)
        return w_f.reshape(-1, w.shape[1]), y_f.ravel()

    def describe(self) -> str:
        """``"cut-off 6 Hz, chosen from the data's bandwidth (10 × 0.6 Hz)"`` or ``"cut-off 3.5 Hz, given"``."""
        if self.bandwidth_hz is None:
            return f"cut-off {self.cutoff_hz:.4g} Hz, given"
        why = (
            f"{CUTOFF_FACTOR:g} × {self.bandwidth_hz:.3g} Hz"
            if self.bandwidth_hz > 0 and CUTOFF_FACTOR * self.bandwidth_hz <= MAX_CUTOFF_FRACTION * self.fs
            else f"capped at {MAX_CUTOFF_FRACTION:g} × the {self.fs:.4g} Hz sampling rate"
        )
        return f"cut-off {self.cutoff_hz:.4g} Hz, chosen from the data's bandwidth ({why})"

    def to_dict(self) -> dict[str, Any]:
        """Plain facts, for identified.json."""
        return {
            "cutoff_hz": self.cutoff_hz,
            "cutoff": "chosen from the data's bandwidth" if self.chosen else "given",
            "bandwidth_hz": self.bandwidth_hz,
            "sampling_rate_hz": self.fs,
            "order": self.order,
            "decimation": self.decimation,
        }


def align_torque(tau: FloatArray, timing: TorqueTiming) -> FloatArray:
    """Torques (N, nv) [N m] as they act at the sample times: held ones averaged over the two half-steps.

    ``"held"``: row k becomes (τ_{k−1} + τ_k)/2 (row 0 is kept: it falls in the trimmed edge);
    ``"sampled"``: unchanged.
    """
    if timing == "sampled":
        return tau
    out = np.array(tau, dtype=float)
    out[1:] = 0.5 * (tau[:-1] + tau[1:])
    return out
