r"""PD gains of the outer loop and the time-domain specs they meet (eqs. 4-7).

With the inner loop (2) cancelling the dynamics, the outer loop (4) leaves the
linear error dynamics (5), one decoupled second-order system per joint when the
gains are diagonal:

.. math::

    \ddot e + K_d \dot e + K_p e = 0, \qquad K_p = \omega_n^2, \quad K_d = 2 \zeta \omega_n
    \qquad \text{(eqs. 5-7)}

Spec definitions (all exact on (5), none of them textbook approximations): the
response is the unit step response y(t) of :math:`\omega_n^2 / (s^2 + 2\zeta\omega_n s + \omega_n^2)`,
equivalently :math:`y = 1 - e(t)/e(0)` for an initial error e(0) with ė(0) = 0.

- overshoot [%]: (max y − 1)·100, i.e. :math:`100\,\exp(-\pi\zeta/\sqrt{1-\zeta^2})` for ζ < 1 and
  0 for ζ ≥ 1. An overshoot spec of exactly 0 means ζ = 1 (critical damping, the fastest without overshoot).
- rise time [s]: from the first time y = 0.1 to the first time y = 0.9 (10-90 %).
- settling time [s]: sup{t : |y(t) − 1| > 0.02} (2 % band). It is the last time |y − 1| = 0.02, except at
  the isolated ζ < 1 where a peak of |y − 1| is exactly 2 %: there the touching peak does not count.
- bandwidth [rad/s]: the frequency where :math:`|H(j\omega)| = 1/\sqrt 2` (−3 dB, half power):
  :math:`\omega_{bw} = \omega_n \sqrt{1 - 2\zeta^2 + \sqrt{4\zeta^4 - 4\zeta^2 + 2}}` (≈ 0.644 ω_n at ζ = 1).

Frequencies are in rad/s everywhere (MATLAB's ``jointSpaceMotionModel`` gives its
``NaturalFrequency`` in Hz). Since y depends on ω_n t and ζ only, every time spec
is met exactly by scaling ω_n for a fixed ζ. The normalized settling time ω_n t_s
jumps (it is discontinuous in ζ for ζ < 1, wherever one more oscillation peak
leaves the 2 % band, e.g. at ζ ≈ 0.78); this does not matter for the
(overshoot, settling time) spec, where ζ comes from the overshoot and ω_n is then
scaled to meet t_s exactly.

Valid range: 1e-9 ≤ ζ ≤ 1e9 (:data:`~ctc.step_response.ZETA_MIN`, ``ZETA_MAX``: beyond it no spec has a
correct digit in doubles, see :mod:`ctc.step_response`) and 1e-100 ≤ ω_n ≤ 1e100 rad/s
(:data:`WN_MIN`, :data:`WN_MAX`: kp = ω_n², kd = 2ζω_n and every time and bandwidth then stay
finite normal doubles). A spec that would need ζ or ω_n outside it raises :class:`~ctc.exceptions.InvalidGain`
naming the valid range of that spec.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ctc.exceptions import InvalidGain
from ctc.step_response import (
    ZETA_MAX,
    ZETA_MIN,
    normalized_bandwidth,
    normalized_rise_time,
    normalized_settling_time,
    overshoot_from_zeta,
    zeta_from_overshoot,
)

FloatArray = NDArray[np.float64]

#: The natural frequencies ω_n [rad/s] for which gains and specs are computed (see the module docstring).
WN_MIN, WN_MAX = 1e-100, 1e100


# ---------------------------------------------------------------------------------------------------------------
# Input validation of specs


def _spec_array(name: str, value: ArrayLike) -> FloatArray:
    """A spec as a float vector (a scalar becomes shape (1,)); refuses non-numbers, NaN/inf and ndim > 1."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidGain(name, value, "expected a number or a vector of numbers, one per joint") from None
    if arr.ndim > 1:
        raise InvalidGain(name, value, f"expected a number or a vector (one value per joint), got shape {arr.shape}")
    arr = np.atleast_1d(arr)
    if arr.size == 0:
        raise InvalidGain(name, value, "expected at least one value, got none")
    for i, x in enumerate(arr):
        if not math.isfinite(x):
            raise InvalidGain(name, float(x), f"joint {i}: expected a finite number")
    return arr


def _positive(name: str, value: ArrayLike, unit: str) -> FloatArray:
    arr = _spec_array(name, value)
    for i, x in enumerate(arr):
        if x <= 0.0:
            raise InvalidGain(name, float(x), f"joint {i}: expected a value > 0 [{unit}]")
    return arr


def _zeta(value: ArrayLike) -> FloatArray:
    arr = _spec_array("zeta", value)
    for i, x in enumerate(arr):
        if x <= 0.0:
            raise InvalidGain(
                "zeta", float(x), f"joint {i}: expected a damping ratio > 0 (0 never settles, < 0 diverges)"
            )
        if not ZETA_MIN <= x <= ZETA_MAX:
            raise InvalidGain(
                "zeta",
                float(x),
                f"joint {i}: expected {ZETA_MIN:g} <= zeta <= {ZETA_MAX:g} (where the specs are exact)",
            )
    return arr


#: The reason shown with a range of a spec that scales with ω_n.
_WN_WHY = f"{WN_MIN:g} <= wn <= {WN_MAX:g} rad/s, where gains and specs are finite doubles"


def _in_range(name: str, arr: FloatArray, lo: ArrayLike, hi: ArrayLike, unit: str, why: str = _WN_WHY) -> FloatArray:
    """``arr`` if lo ≤ arr ≤ hi entrywise (shape (n,), bounds broadcast); else InvalidGain naming the joint's range."""
    for i, (x, a, b) in enumerate(zip(arr, *np.broadcast_arrays(lo, hi, arr)[:2], strict=True)):
        if not a <= x <= b:
            raise InvalidGain(name, float(x), f"joint {i}: expected {a:.6g} <= {name} <= {b:.6g} [{unit}] ({why})")
    return arr


def _broadcast(**named: FloatArray) -> list[FloatArray]:
    """The vectors broadcast to one common length; a length mismatch names both specs."""
    arrays = list(named.values())
    try:
        return [np.array(a, dtype=float) for a in np.broadcast_arrays(*arrays)]
    except ValueError:
        (n1, a1), (n2, a2) = named.items()
        raise InvalidGain(
            n2, a2.tolist(), f"expected 1 or {a1.size} values (one per joint, as for {n1}), got {a2.size}"
        ) from None


# ---------------------------------------------------------------------------------------------------------------
# Specs -> gains and back


class DiagonalGains(NamedTuple):
    """Per-joint gains of eq. (7): K_p = diag(kp), K_d = diag(kd).

    Attributes:
        kp: proportional gains ω_n² [1/s²], shape (n,).
        kd: derivative gains 2ζω_n [1/s], shape (n,).
    """

    kp: FloatArray
    kd: FloatArray

    def to_gains(self, nv: int | None = None) -> Gains:
        """As a :class:`Gains` for ``nv`` joints (default n); a single value is repeated for every joint."""
        nv = self.kp.size if nv is None else nv
        kp, kd = (float(x[0]) if x.size == 1 else x for x in (self.kp, self.kd))
        return Gains.from_values(kp, kd, nv)

    def specs(self) -> ResponseSpecs:
        """The time-domain specs these gains meet (see :func:`response_specs`)."""
        return response_specs(self.kp, self.kd)


def gains_from_wn_zeta(wn: ArrayLike, zeta: ArrayLike) -> DiagonalGains:
    """Gains of eq. (6): kp = ω_n², kd = 2ζω_n.

    Args:
        wn: natural frequency ω_n [rad/s] (not Hz), 1e-100 ≤ ω_n ≤ 1e100 (WN_MIN, WN_MAX), scalar or shape (n,).
        zeta: damping ratio ζ, 1e-9 ≤ ζ ≤ 1e9 (ZETA_MIN, ZETA_MAX), scalar or shape (n,).
    """
    wn_arr = _in_range("wn", _positive("wn", wn, "rad/s"), WN_MIN, WN_MAX, "rad/s", "where gains and specs are finite")
    wn_arr, zeta_arr = _broadcast(wn=wn_arr, zeta=_zeta(zeta))
    return DiagonalGains(wn_arr**2, 2.0 * zeta_arr * wn_arr)


def gains_from_overshoot_settling(overshoot_percent: ArrayLike, settling_time_s: ArrayLike) -> DiagonalGains:
    """Gains whose step response of (5) has exactly this overshoot and 2 % settling time.

    ζ follows from the overshoot in closed form (0 % gives ζ = 1), then ω_n = (ω_n t_s)(ζ) / t_s.

    Args:
        overshoot_percent: overshoot in percent, 0 ≤ OS < 100, scalar or shape (n,).
        settling_time_s: 2 % settling time [s] > 0, scalar or shape (n,).
    """
    os_pct = _spec_array("overshoot_percent", overshoot_percent)
    os_max = 100.0 * overshoot_from_zeta(ZETA_MIN)
    for i, x in enumerate(os_pct):
        if not 0.0 <= x < 100.0:
            raise InvalidGain("overshoot_percent", float(x), f"joint {i}: expected 0 <= overshoot < 100 [%]")
        if x > os_max:
            raise InvalidGain(
                "overshoot_percent",
                float(x),
                f"joint {i}: expected 0 <= overshoot <= {os_max:.12g} [%] (zeta >= {ZETA_MIN:g})",
            )
    os_pct, ts = _broadcast(
        overshoot_percent=os_pct, settling_time_s=_positive("settling_time_s", settling_time_s, "s")
    )
    zeta = np.array([max(ZETA_MIN, zeta_from_overshoot(x / 100.0)) for x in os_pct])  # max: rounding at os_max
    per_wn = np.array([normalized_settling_time(z) for z in zeta])  # wn t_s
    ts = _in_range("settling_time_s", ts, per_wn / WN_MAX, per_wn / WN_MIN, "s")
    return gains_from_wn_zeta(np.clip(per_wn / ts, WN_MIN, WN_MAX), zeta)  # clip: a rounding at the ends


def gains_from_rise_time(rise_time_s: ArrayLike, zeta: ArrayLike) -> DiagonalGains:
    """Gains whose step response of (5) has exactly this 10-90 % rise time for damping ζ.

    Args:
        rise_time_s: 10-90 % rise time [s] > 0, scalar or shape (n,).
        zeta: damping ratio ζ, 1e-9 ≤ ζ ≤ 1e9 (ZETA_MIN, ZETA_MAX), scalar or shape (n,).
    """
    tr, zeta = _broadcast(rise_time_s=_positive("rise_time_s", rise_time_s, "s"), zeta=_zeta(zeta))
    per_wn = np.array([normalized_rise_time(z) for z in zeta])  # wn t_r
    tr = _in_range("rise_time_s", tr, per_wn / WN_MAX, per_wn / WN_MIN, "s")
    return gains_from_wn_zeta(np.clip(per_wn / tr, WN_MIN, WN_MAX), zeta)


def gains_from_bandwidth(bandwidth_rad_s: ArrayLike, zeta: ArrayLike) -> DiagonalGains:
    """Gains whose closed loop ω_n²/(s² + 2ζω_n s + ω_n²) has exactly this −3 dB bandwidth.

    Args:
        bandwidth_rad_s: −3 dB (|H| = 1/√2) bandwidth [rad/s] (not Hz) > 0, scalar or shape (n,).
        zeta: damping ratio ζ, 1e-9 ≤ ζ ≤ 1e9 (ZETA_MIN, ZETA_MAX), scalar or shape (n,).
    """
    bw, zeta = _broadcast(bandwidth_rad_s=_positive("bandwidth_rad_s", bandwidth_rad_s, "rad/s"), zeta=_zeta(zeta))
    per_wn = np.array([normalized_bandwidth(z) for z in zeta])  # bw / wn
    bw = _in_range("bandwidth_rad_s", bw, per_wn * WN_MIN, per_wn * WN_MAX, "rad/s")
    return gains_from_wn_zeta(np.clip(bw / per_wn, WN_MIN, WN_MAX), zeta)


@dataclass(frozen=True, eq=False)
class ResponseSpecs:
    """Time-domain specs of (5) per joint, as defined in the module docstring. Every field has shape (n,).

    Attributes:
        kp: proportional gains [1/s²].
        kd: derivative gains [1/s].
        wn: natural frequency √kp [rad/s].
        zeta: damping ratio kd/(2√kp).
        overshoot_percent: overshoot [%] (0 for ζ ≥ 1).
        rise_time_s: 10-90 % rise time [s].
        settling_time_s: 2 % settling time [s].
        bandwidth_rad_s: −3 dB bandwidth [rad/s].
    """

    kp: FloatArray
    kd: FloatArray
    wn: FloatArray
    zeta: FloatArray
    overshoot_percent: FloatArray
    rise_time_s: FloatArray
    settling_time_s: FloatArray
    bandwidth_rad_s: FloatArray

    def as_dict(self) -> dict[str, list[float]]:
        """Every field as a list of floats, one per joint (JSON ready)."""
        return {name: [float(x) for x in getattr(self, name)] for name in self.__dataclass_fields__}

    def for_joints(self, n: int) -> ResponseSpecs:
        """The same specs for ``n`` joints: one joint's repeated n times, or these when there are n.

        Raises:
            InvalidGain: there are neither 1 nor n joints' specs.
        """
        if self.kp.size == n:
            return self
        if self.kp.size != 1:
            raise InvalidGain("gains", self.kp, f"{self.kp.size} joints' values for {n} joints: give 1 or {n}")
        return ResponseSpecs(**{name: np.repeat(getattr(self, name), n) for name in self.__dataclass_fields__})

    def table(self, joints: Sequence[str] | None = None) -> str:
        """A readable table, one row per joint, named ``joints`` (default 1, 2, ...)."""
        names = list(joints) if joints is not None else [str(i + 1) for i in range(self.kp.size)]
        head = ["joint", "kp [1/s²]", "kd [1/s]", "wn [rad/s]", "zeta", "overshoot [%]"]
        head += ["rise 10-90% [s]", "settling 2% [s]", "bandwidth -3dB [rad/s]"]
        cols = [self.kp, self.kd, self.wn, self.zeta, self.overshoot_percent]
        cols += [self.rise_time_s, self.settling_time_s, self.bandwidth_rad_s]
        rows = [[names[i]] + [f"{c[i]:.6g}" for c in cols] for i in range(self.kp.size)]
        widths = [max(len(h), *(len(r[j]) for r in rows)) for j, h in enumerate(head)]
        lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
        lines += ["  ".join(x.rjust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
        return "\n".join(lines)


def response_specs(kp: ArrayLike, kd: ArrayLike) -> ResponseSpecs:
    """The specs of (5) met by per-joint gains: ω_n = √kp, ζ = kd/(2√kp), then overshoot, rise, settling, bandwidth.

    Args:
        kp: proportional gains [1/s²], WN_MIN² ≤ kp ≤ WN_MAX², scalar or shape (n,).
        kd: derivative gains [1/s] with ZETA_MIN ≤ ζ ≤ ZETA_MAX (under-, critically or over-damped),
            i.e. 2 ZETA_MIN √kp ≤ kd ≤ 2 ZETA_MAX √kp, scalar or shape (n,).
    """
    kp, kd = _broadcast(kp=_positive("kp", kp, "1/s²"), kd=_positive("kd", kd, "1/s"))
    _in_range("kp", kp, WN_MIN**2, WN_MAX**2, "1/s²")
    wn = np.sqrt(kp)
    _in_range("kd", kd, 2.0 * ZETA_MIN * wn, 2.0 * ZETA_MAX * wn, "1/s", f"{ZETA_MIN:g} <= zeta <= {ZETA_MAX:g}")
    zeta = np.clip(kd / (2.0 * wn), ZETA_MIN, ZETA_MAX)  # the clip only undoes a rounding at the range's ends
    return ResponseSpecs(
        kp=kp,
        kd=kd,
        wn=wn,
        zeta=zeta,
        overshoot_percent=np.array([100.0 * overshoot_from_zeta(z) for z in zeta]),
        rise_time_s=np.array([normalized_rise_time(z) for z in zeta]) / wn,
        settling_time_s=np.array([normalized_settling_time(z) for z in zeta]) / wn,
        bandwidth_rad_s=np.array([normalized_bandwidth(z) for z in zeta]) * wn,
    )


# ---------------------------------------------------------------------------------------------------------------
# The gain matrices used by the controller


def _gain_matrix(name: str, value: ArrayLike, nv: int) -> FloatArray:
    """A scalar, a (nv,) diagonal or a (nv, nv) matrix as a (nv, nv) float matrix (no other check)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidGain(name, value, "expected a number, a vector (nv,) or a matrix (nv, nv)") from None
    if arr.ndim == 0:
        return np.diag(np.full(nv, float(arr)))  # not arr * eye: inf * 0 would warn and give NaN
    if arr.shape == (nv,):
        return np.diag(arr)
    if arr.shape != (nv, nv):
        raise InvalidGain(
            name, value, f"expected a number, shape ({nv},) or ({nv}, {nv}) for nv = {nv}, got {arr.shape}"
        )
    return arr


def _checked_matrix(name: str, value: ArrayLike, nv: int, unit: str) -> FloatArray:
    """A read-only copy of a (nv, nv) gain matrix; refuses NaN/inf, a diagonal entry ≤ 0, asymmetry, eigenvalue ≤ 0."""
    try:
        k = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidGain(name, value, f"expected a ({nv}, {nv}) matrix of numbers") from None
    if k.shape != (nv, nv):
        raise InvalidGain(name, value, f"expected shape ({nv}, {nv}), got {k.shape}")
    if not np.all(np.isfinite(k)):
        for (i, j), x in np.ndenumerate(k):
            if not math.isfinite(x):
                raise InvalidGain(name, float(x), f"entry ({i}, {j}): expected a finite number")
    diagonal = np.diagonal(k)
    if not np.all(diagonal > 0.0):
        for i, x in enumerate(diagonal):
            if x <= 0.0:
                raise InvalidGain(name, float(x), f"joint {i}: diagonal entry must be > 0 [{unit}]")
    if np.count_nonzero(k) == np.count_nonzero(diagonal) and 1e-140 <= diagonal.min() and diagonal.max() <= 1e140:
        k.setflags(write=False)  # diagonal: symmetric, its eigenvalues its entries (> 0; within LAPACK's unscaled
        return k  # range, where eigvalsh returns them exactly: beyond it, its scaling decides as it always did)
    asym = float(np.max(np.abs(k - k.T)))
    if asym > 1e-12 * float(np.max(np.abs(k))):
        raise InvalidGain(name, k.tolist(), f"expected a symmetric matrix, got max |K - K^T| = {asym:.3g}")
    eig_min = float(np.linalg.eigvalsh(k)[0])
    if eig_min <= 0.0:
        raise InvalidGain(
            name, k.tolist(), f"expected a positive definite matrix, got smallest eigenvalue {eig_min:.6g}"
        )
    k.setflags(write=False)
    return k


@dataclass(frozen=True, eq=False)
class Gains:
    """The outer-loop gains K_p, K_d of eq. (4): symmetric positive definite (nv, nv) matrices.

    Symmetric positive definite K_p and K_d make the origin of (5) globally asymptotically
    stable (Sec. 3, eqs. 8-13); diagonal ones decouple (5) into one system per joint (eq. 7).

    Attributes:
        kp: proportional gain matrix [1/s²], shape (nv, nv), read-only.
        kd: derivative gain matrix [1/s], shape (nv, nv), read-only.
    """

    kp: FloatArray
    kd: FloatArray

    def __post_init__(self) -> None:
        shape = np.shape(self.kp)
        nv = shape[0] if len(shape) == 2 and shape[0] == shape[1] else 0
        if nv == 0:
            raise InvalidGain("kp", self.kp, f"expected a square matrix (nv, nv), got shape {shape}")
        object.__setattr__(self, "kp", _checked_matrix("kp", self.kp, nv, "1/s²"))
        object.__setattr__(self, "kd", _checked_matrix("kd", self.kd, nv, "1/s"))

    @classmethod
    def from_values(cls, kp: ArrayLike, kd: ArrayLike, nv: int) -> Gains:
        """Gains from a scalar (same for every joint), a vector (nv,) (diagonal) or a matrix (nv, nv) each.

        Args:
            kp: proportional gain [1/s²].
            kd: derivative gain [1/s].
            nv: number of joint velocities of the robot.

        Raises:
            InvalidGain: wrong shape for nv, NaN/inf, a diagonal entry ≤ 0, an asymmetric
                or a not positive definite matrix; ``name`` is "kp" or "kd".
        """
        if not isinstance(nv, int | np.integer) or nv < 1:
            raise InvalidGain("nv", nv, "expected a positive whole number of joints")
        return cls(_gain_matrix("kp", kp, int(nv)), _gain_matrix("kd", kd, int(nv)))

    @property
    def nv(self) -> int:
        """Number of joints (size of the matrices)."""
        return self.kp.shape[0]

    @property
    def is_diagonal(self) -> bool:
        """True when both K_p and K_d are diagonal (decoupled joints, eq. 7)."""
        return all(np.count_nonzero(k - np.diag(np.diag(k))) == 0 for k in (self.kp, self.kd))

    def _require_diagonal(self, what: str) -> None:
        for name in ("kp", "kd"):
            k = getattr(self, name)
            if np.count_nonzero(k - np.diag(np.diag(k))):
                raise InvalidGain(name, k.tolist(), f"{what} is defined per joint for diagonal gains only")

    @property
    def wn(self) -> FloatArray:
        """Natural frequency per joint √kp_ii [rad/s], shape (nv,) (diagonal gains only)."""
        self._require_diagonal("wn")
        return np.sqrt(np.diag(self.kp))

    @property
    def zeta(self) -> FloatArray:
        """Damping ratio per joint kd_ii/(2√kp_ii), shape (nv,) (diagonal gains only)."""
        self._require_diagonal("zeta")
        return np.diag(self.kd) / (2.0 * np.sqrt(np.diag(self.kp)))

    def response_specs(self) -> ResponseSpecs:
        """The time-domain specs of (5) per joint (diagonal gains only), see :func:`response_specs`."""
        self._require_diagonal("response_specs")
        return response_specs(np.diag(self.kp), np.diag(self.kd))

    def as_dict(self) -> dict[str, list[float] | list[list[float]]]:
        """{"kp": ..., "kd": ...} as lists: vectors when diagonal, nested lists (rows) otherwise."""
        if self.is_diagonal:
            return {"kp": np.diag(self.kp).tolist(), "kd": np.diag(self.kd).tolist()}
        return {"kp": self.kp.tolist(), "kd": self.kd.tolist()}
