"""A finite Fourier series per joint: periodic excitation motions for identification (Swevers et al. 1997)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import (
    Trajectory,
    TrajectorySample,
    as_times,
    finite_scalar,
    float_array,
    joint_vector,
    read_only,
)


@dataclass(frozen=True, eq=False)
class Fourier(Trajectory):
    r"""A periodic motion: H harmonics of the base frequency ω_f = 2π/T on every joint.

    .. math::
        q_{des,i}(t) = o_i + \sum_{l=1}^{H} \left[ A_{l,i} \sin(l \omega_f t) + B_{l,i} \cos(l \omega_f t) \right]

    with analytical velocity and acceleration. Its bandwidth is H/T [Hz]. It starts at rest
    (q̇(0) = q̈(0) = 0) when Σ_l l A_l = 0 and Σ_l l² B_l = 0, as :func:`ctc.identification.excitation`
    makes it.

    Args:
        period: T [s] > 0.
        sine: A [rad], shape (H, n): row l − 1 is harmonic l.
        cosine: B [rad], shape (H, n).
        offset: o [rad], scalar or shape (n,).
    """

    kind = "fourier"

    period: float
    sine: np.ndarray
    cosine: np.ndarray
    offset: np.ndarray = 0.0  # type: ignore[assignment]

    def __post_init__(self) -> None:
        """Validate the period and the coefficient shapes; store read-only arrays."""
        period = finite_scalar("period", self.period)
        if period <= 0:
            raise InvalidTrajectory(f"period: expected a positive number of seconds, got {period!r}")
        sine, cosine = float_array("sine", self.sine), float_array("cosine", self.cosine)
        if sine.ndim != 2 or sine.shape[0] < 1 or sine.shape[1] < 1:
            raise InvalidTrajectory(f"sine: expected shape (harmonics, n) with both ≥ 1, got {sine.shape}")
        if cosine.shape != sine.shape:
            raise InvalidTrajectory(f"cosine: expected shape {sine.shape} (as sine), got {cosine.shape}")
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "sine", read_only(sine))
        object.__setattr__(self, "cosine", read_only(cosine))
        object.__setattr__(self, "offset", joint_vector("offset", self.offset, sine.shape[1]))

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.sine.shape[1])

    @property
    def harmonics(self) -> int:
        """Number of harmonics H."""
        return int(self.sine.shape[0])

    @property
    def bandwidth_hz(self) -> float:
        """The highest frequency H/T [Hz]."""
        return self.harmonics / self.period

    @property
    def duration(self) -> None:
        """None: the series repeats forever (one period is T)."""
        return None

    @property
    def t_end(self) -> None:
        """None: the series repeats forever."""
        return None

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n)."""
        ts = as_times(t)
        w = 2 * math.pi / self.period * np.arange(1, self.harmonics + 1)  # (H,) [rad/s]
        angle = ts[:, None] * w  # (N, H)
        s, c = np.sin(angle), np.cos(angle)
        q = self.offset + s @ self.sine + c @ self.cosine  # (N, n)
        v = (c * w) @ self.sine - (s * w) @ self.cosine
        a = -(s * w**2) @ self.sine - (c * w**2) @ self.cosine
        return TrajectorySample(t=ts, q=q, v=v, a=a)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "fourier", "period", "sine", "cosine", "offset"}`` (sine, cosine: H rows of n floats)."""
        return {
            "kind": self.kind,
            "period": self.period,
            "sine": self.sine.tolist(),
            "cosine": self.cosine.tolist(),
            "offset": self.offset.tolist(),
        }
