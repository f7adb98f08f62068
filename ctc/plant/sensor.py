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

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.names import VELOCITY_ESTIMATES, VelocityEstimate
from ctc.plant.friction import FloatArray, joint_vector

_KEYS = ("position_noise", "encoder_counts", "encoder_resolution", "velocity", "velocity_filter_hz", "seed")


@dataclass(frozen=True, eq=False)
class Sensor:
    """A sensor model (see the module docstring).

    Attributes:
        position_noise: σ per joint [rad | m], shape (nv,).
        encoder_counts: counts per revolution of revolute and continuous joints (None: no quantisation).
        encoder_resolution: the resolution of prismatic joints [m] (None: no quantisation).
        velocity: "exact" or "difference".
        velocity_filter_hz: the low-pass cut-off f_c [Hz] of the velocity estimate (None: no filter).
        seed: the seed of the position noise.
    """

    position_noise: FloatArray
    encoder_counts: int | None = None
    encoder_resolution: float | None = None
    velocity: VelocityEstimate = "exact"
    velocity_filter_hz: float | None = None
    seed: int = 0

    @property
    def is_exact(self) -> bool:
        """True when the controller measures the exact state."""
        return (
            not np.any(self.position_noise)
            and self.encoder_counts is None
            and self.encoder_resolution is None
            and self.velocity == "exact"
        )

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

    def noise_grid(self, rows: int) -> FloatArray:
        """The position noise n_j, j = 0..rows−1 [rad | m], shape (rows, nv), seeded."""
        return np.random.default_rng(self.seed).standard_normal((rows, self.position_noise.size)) * self.position_noise

    def filter_gain(self, period: float) -> float:
        """α of the velocity low-pass at the control period T [s] (1 without a filter)."""
        if self.velocity_filter_hz is None:
            return 1.0
        return 1.0 - math.exp(-2 * math.pi * self.velocity_filter_hz * period)

    def to_dict(self) -> dict[str, Any]:
        """The sensor as a config table (keys that are None left out)."""
        table = {
            "position_noise": self.position_noise.tolist(),
            "encoder_counts": self.encoder_counts,
            "encoder_resolution": self.encoder_resolution,
            "velocity": self.velocity,
            "velocity_filter_hz": self.velocity_filter_hz,
            "seed": self.seed,
        }
        return {k: v for k, v in table.items() if v is not None}


def exact_sensor(nv: int) -> Sensor:
    """The controller measures the true state."""
    return Sensor(position_noise=np.zeros(nv))


def _positive(table: Mapping[str, Any], key: str, *, integer: bool = False) -> float:
    value = table[key]
    ok = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok or not math.isfinite(value) or value <= 0:
        raise InvalidConfig(f"sensor.{key}", f"expected {'an integer' if integer else 'a number'} > 0, got {value!r}")
    return float(value)


def sensor_from_dict(table: Mapping[str, Any], nv: int, seed: int = 0) -> Sensor:
    """The ``[sensor]`` table, checked (``seed``: the default seed of the noise).

    Raises:
        InvalidConfig: an unknown key, a value of the wrong type, length or sign.
    """
    for key in table:
        if key not in _KEYS:
            raise InvalidConfig(f"sensor.{key}", "unknown key", [f"sensor.{k}" for k in _KEYS])
    velocity = table.get("velocity", "exact")
    if velocity not in VELOCITY_ESTIMATES:
        raise InvalidConfig(
            "sensor.velocity", f"expected one of the velocity estimates, got {velocity!r}", VELOCITY_ESTIMATES
        )
    noise_seed = table.get("seed", seed)
    if isinstance(noise_seed, bool) or not isinstance(noise_seed, int) or noise_seed < 0:
        raise InvalidConfig("sensor.seed", f"expected an integer >= 0, got {noise_seed!r}")
    return Sensor(
        position_noise=joint_vector(table.get("position_noise", 0.0), nv, "sensor.position_noise"),
        encoder_counts=int(_positive(table, "encoder_counts", integer=True)) if "encoder_counts" in table else None,
        encoder_resolution=_positive(table, "encoder_resolution") if "encoder_resolution" in table else None,
        velocity=velocity,
        velocity_filter_hz=_positive(table, "velocity_filter_hz") if "velocity_filter_hz" in table else None,
        seed=noise_seed,
    )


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
