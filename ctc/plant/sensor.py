r"""What the controller measures: joint positions with noise and encoder quantisation, and a velocity.

A sensor model turns the true state (q, q̇) at a control instant into the measured (q_m, q̇_m):

- position: q_m = Q(q ⊕ n), n ~ N(0, diag(σ²)) per joint [rad | m] (``pin.integrate``, so
  continuous joints get their noise on the angle), drawn up front on the simulator's half-step
  grid (seeded), so both engines see the same numbers;
- quantisation Q: an encoder of ``encoder_counts`` per revolution rounds a revolute or continuous
  joint's angle to the nearest multiple of 2π / counts; ``encoder_resolution`` [m] does the same
  for prismatic joints;
- velocity: ``"exact"`` (the true q̇), or ``"difference"``: the backward difference of the measured
  positions over one control period T, u_k = (q_m,k ⊖ q_m,k−1) / T, through a first-order low-pass
  y_k = y_{k−1} + α (u_k − y_{k−1}), α = 1 − exp(−2π f_c T) (α = 1 without ``velocity_filter_hz``).
  The first sample starts the filter at the true q̇(0) and the difference at q_m,0 (as if the
  estimator had been running on the initial state). Sampled control only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.names import VELOCITY_ESTIMATES, PerJoint, VelocityEstimate
from ctc.plant.friction import FloatArray, joint_vector


@dataclass(frozen=True)
class Sensor:
    """A sensor model (see the module docstring): the ``[sensor]`` section of a run spec.

    Attributes:
        position_noise: σ [rad | m]: one number for every joint or one per joint, ≥ 0.
        encoder_counts: counts per revolution of revolute and continuous joints (None: no quantisation).
        encoder_resolution: the resolution of prismatic joints [m] (None: no quantisation).
        velocity: "exact" or "difference".
        velocity_filter_hz: the low-pass cut-off f_c [Hz] of the velocity estimate (None: no filter).
        seed: the seed of the position noise (None: the run's seed).

    Raises:
        InvalidConfig: a negative noise, counts that are not an integer > 0, a resolution or cut-off that is
            not a number > 0, an unknown velocity estimate, a seed that is not an integer ≥ 0 (the key named).
    """

    position_noise: PerJoint = field(default=0.0, metadata={"what": "a number or a list per joint [rad]"})
    encoder_counts: int | None = field(default=None, metadata={"what": "an integer > 0"})
    encoder_resolution: float | None = field(default=None, metadata={"what": "a number > 0 [m]"})
    velocity: VelocityEstimate = "exact"
    velocity_filter_hz: float | None = field(default=None, metadata={"what": "a number > 0 [Hz]"})
    seed: int | None = field(default=None, metadata={"what": "an integer >= 0"})

    def __post_init__(self) -> None:
        """Check the values (those whose length depends on the robot when it is known: :meth:`noise_std`)."""
        noise = self.position_noise
        if isinstance(noise, bool) or not isinstance(noise, int | float | tuple | list | np.ndarray):
            raise InvalidConfig("position_noise", f"expected a number or a list per joint [rad], got {noise!r}")
        arr = np.asarray(noise, dtype=float)
        if arr.ndim > 1 or not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise InvalidConfig("position_noise", f"expected numbers >= 0 (one per joint), got {arr.tolist()}")
        object.__setattr__(self, "position_noise", float(arr) if arr.ndim == 0 else tuple(float(x) for x in arr))
        if self.encoder_counts is not None:
            _positive("encoder_counts", self.encoder_counts, integer=True)
        for key in ("encoder_resolution", "velocity_filter_hz"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, _positive(key, getattr(self, key)))
        if self.velocity not in VELOCITY_ESTIMATES:
            raise InvalidConfig(
                "velocity", f"expected one of the velocity estimates, got {self.velocity!r}", VELOCITY_ESTIMATES
            )
        seed = self.seed
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise InvalidConfig("seed", f"expected an integer >= 0, got {seed!r}")

    @property
    def is_exact(self) -> bool:
        """True when the controller measures the exact state."""
        return (
            not np.any(self.position_noise)
            and self.encoder_counts is None
            and self.encoder_resolution is None
            and self.velocity == "exact"
        )

    def with_seed(self, seed: int) -> Sensor:
        """This sensor, its noise seeded with ``seed`` when it has no seed of its own."""
        return self if self.seed is not None else dataclasses.replace(self, seed=seed)

    def noise_std(self, nv: int) -> FloatArray:
        """σ per joint [rad | m], shape (nv,).

        Raises:
            InvalidConfig: a list of another length than nv (key ``sensor.position_noise``).
        """
        return joint_vector(self.position_noise, nv, "sensor.position_noise")

    def resolutions(self, model: pin.Model) -> FloatArray:
        """The quantisation step of each degree of freedom [rad | m], shape (nv,); 0 where none."""
        out = np.zeros(model.nv)
        for jid in range(1, model.njoints):
            joint = model.joints[jid]
            prismatic = joint.shortname().startswith("JointModelP")  # PX, PY, PZ, PrismaticUnaligned
            if prismatic and self.encoder_resolution is not None:
                out[joint.idx_v : joint.idx_v + joint.nv] = self.encoder_resolution
            elif not prismatic and self.encoder_counts is not None:
                out[joint.idx_v : joint.idx_v + joint.nv] = 2 * math.pi / self.encoder_counts
        return out

    def noise_grid(self, rows: int, nv: int) -> FloatArray:
        """The position noise n_j, j = 0..rows−1 [rad | m], shape (rows, nv), seeded (seed None: 0)."""
        std = self.noise_std(nv)
        return np.random.default_rng(self.seed or 0).standard_normal((rows, nv)) * std

    def filter_gain(self, period: float) -> float:
        """α of the velocity low-pass at the control period T [s] (1 without a filter)."""
        if self.velocity_filter_hz is None:
            return 1.0
        return 1.0 - math.exp(-2 * math.pi * self.velocity_filter_hz * period)

    def to_dict(self) -> dict[str, Any]:
        """The sensor as a spec table (keys that are None left out)."""
        table = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {k: list(v) if isinstance(v, tuple) else v for k, v in table.items() if v is not None}


def _positive(key: str, value: Any, *, integer: bool = False) -> float:
    ok = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok or not math.isfinite(value) or value <= 0:
        raise InvalidConfig(key, f"expected {'an integer' if integer else 'a number'} > 0, got {value!r}")
    return float(value)


def quantize(model: pin.Model, q: FloatArray, resolution: FloatArray) -> FloatArray:
    """The configuration rounded to the encoder steps (``resolution`` per degree of freedom, 0: none), (nq,).

    Rounding is to the nearest step, halves to even (``np.rint``, C's ``nearbyint``). A continuous
    joint's (cos θ, sin θ) becomes (cos θ_m, sin θ_m) with θ_m the rounded angle.
    """
    out = np.array(q, dtype=float)
    for jid in range(1, model.njoints):
        joint = model.joints[jid]
        res = resolution[joint.idx_v] if joint.nv == 1 else 0.0
        if res <= 0:
            continue
        if joint.nq == 2 and joint.nv == 1:  # continuous: (cos, sin)
            angle = float(np.rint(math.atan2(out[joint.idx_q + 1], out[joint.idx_q]) / res)) * res
            out[joint.idx_q], out[joint.idx_q + 1] = math.cos(angle), math.sin(angle)
        else:
            out[joint.idx_q] = np.rint(out[joint.idx_q] / res) * res
    return out
