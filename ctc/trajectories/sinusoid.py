"""Per-joint sinusoids, and the paper-reproduction default built from them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidTrajectory
from ctc.trajectories.base import Trajectory, TrajectorySample, as_times, infer_n, joint_vector


@dataclass(frozen=True, eq=False, init=False, slots=True)
class Sinusoid(Trajectory):
    r"""An endless sinusoid per joint.

    .. math::
        q_{des,i}(t) = o_i + A_i \sin(2\pi f_i t + \varphi_i)

    Args:
        amplitude: A [rad], scalar or shape (n,).
        frequency_hz: f [Hz] (not rad/s), ≥ 0, scalar or shape (n,).
        phase: φ [rad], scalar or shape (n,).
        offset: o [rad], scalar or shape (n,).
        n: number of joints; inferred from the array arguments when ``None`` (1 if all are scalars).
    """

    kind = "sinusoid"

    amplitude: np.ndarray
    frequency_hz: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    # field(): no default (a bare annotation would take the base's abstract property as one).
    n: int = field()

    def __init__(
        self,
        amplitude: ArrayLike,
        frequency_hz: ArrayLike,
        phase: ArrayLike = 0.0,
        offset: ArrayLike = 0.0,
        n: int | None = None,
    ) -> None:
        values = {"amplitude": amplitude, "frequency_hz": frequency_hz, "phase": phase, "offset": offset}
        if n is None:
            n = infer_n(**values)
        elif isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
            raise InvalidTrajectory(f"n: expected a positive number of joints, got {n!r}")
        object.__setattr__(self, "n", int(n))
        for k, x in values.items():
            object.__setattr__(self, k, joint_vector(k, x, int(n)))
        if np.any(self.frequency_hz < 0):
            raise InvalidTrajectory(
                f"frequency_hz: expected frequencies ≥ 0 [Hz] (use phase for the sign), "
                f"got {self.frequency_hz.tolist()}"
            )

    @property
    def duration(self) -> None:
        """None: a sinusoid never stops."""
        return None

    @property
    def t_end(self) -> None:
        """None: a sinusoid never stops."""
        return None

    def sample(self, t: ArrayLike) -> TrajectorySample:
        """Desired q [rad], v [rad/s], a [rad/s²] at the times t [s]; shapes (N, n)."""
        ts = as_times(t)
        w = 2 * np.pi * self.frequency_hz  # (n,) [rad/s]
        # Joint-major (n, N) so that numpy's loops run along time (an (N, 2) array's are two long), then (N, n).
        angle = w[:, None] * ts + self.phase[:, None]
        s, c = np.sin(angle), np.cos(angle)
        q, v, a = (np.empty((len(ts), self.n)) for _ in range(3))  # written through their transposes
        np.add(self.offset[:, None], self.amplitude[:, None] * s, out=q.T)
        np.multiply((self.amplitude * w)[:, None], c, out=v.T)
        np.multiply((-self.amplitude * w**2)[:, None], s, out=a.T)
        return TrajectorySample(t=ts, q=q, v=v, a=a)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "sinusoid", "amplitude", "frequency_hz", "phase", "offset"}`` (lists of n floats)."""
        return {
            "kind": self.kind,
            "amplitude": self.amplitude.tolist(),
            "frequency_hz": self.frequency_hz.tolist(),
            "phase": self.phase.tolist(),
            "offset": self.offset.tolist(),
        }


def paper_trajectory() -> Sinusoid:
    r"""The desired motion of the paper-reproduction run (two joints).

    .. math::
        q_{1,des}(t) = 0.75\,(1 - \cos 2t), \qquad q_{2,des}(t) = 1.0\,(1 - \cos 3t) \quad [rad]

    i.e. amplitude (0.75, 1.0) rad, offset (0.75, 1.0) rad, frequency (2, 3)/(2π) Hz and phase
    −π/2 (sin(x − π/2) = −cos x).

    Why this one: the paper never states the trajectory behind Figs. 2–5 (errata item 5). This
    choice starts at rest at q = 0 (the arm hanging down, so a matched initial state is the
    natural one), is smooth with analytical v and a, and keeps q1 in [0, 1.5] rad and q2 in
    [0, 2] rad, the ranges of the paper's Fig. 2. Its speeds, |v1| ≤ 1.5 rad/s and
    |v2| ≤ 3 rad/s, are of the size of Fig. 3's. The joints move at different angular
    frequencies, 2 and 3 rad/s (common period 2π s), so the elbow angle q2 sweeps its range
    while q1 moves and the couplings through M(q2) and C(q, v) are exercised, instead of one
    joint moving alone.
    """
    return Sinusoid(
        amplitude=(0.75, 1.0),
        frequency_hz=(2.0 / (2 * math.pi), 3.0 / (2 * math.pi)),
        phase=-math.pi / 2,
        offset=(0.75, 1.0),
        n=2,
    )
