r"""The disturbance τ_d(t) of eq. (1), bounded as in (2.6): ‖τ_d‖ ≤ d_B.

τ_d enters eq. (1) on the left-hand side, M q̈ + C q̇ + F + G + τ_d = τ: a positive τ_d opposes a
positive torque. A disturbance is a sum of terms, each one of

- ``constant``: τ_d = value;
- ``step``: τ_d = value for t ≥ time, 0 before;
- ``sine``: τ_d = amplitude · sin(2π f t + phase);
- ``noise``: white noise through a first-order low-pass of cut-off f_c [Hz], seeded, started in its
  stationary state: x_{j+1} = a x_j + σ √(1 − a²) w_j, a = exp(−2π f_c h), w_j ~ N(0, 1), so every
  sample has standard deviation σ (``std``) and correlation exp(−2π f_c |Δt|).

Every term is evaluated up front on the simulator's half-step grid t_j = j·dt/2 (RK4's stage
times), so the Python loop and the compiled kernel see the same numbers, random ones included.
Values are per joint [N m | N]: one number for every joint, or a list of nv.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, cast, get_args

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig
from ctc.names import PerJoint
from ctc.plant.friction import FloatArray, joint_vector

DisturbanceKind = Literal["constant", "step", "sine", "noise"]
DISTURBANCE_KINDS: tuple[DisturbanceKind, ...] = get_args(DisturbanceKind)

#: The keys of each kind (required first, then optional), for messages and configs.
_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "constant": (("value",), ()),
    "step": (("time", "value"), ()),
    "sine": (("amplitude", "frequency_hz"), ("phase",)),
    "noise": (("std", "bandwidth_hz"), ("seed",)),
}


@dataclass(frozen=True)
class Disturbance:
    """One term of τ_d(t) (see the module docstring): ``Disturbance("sine", amplitude=0.2, frequency_hz=1.5)``.

    Per-joint values are one number for every joint or one per joint [N m | N]; each kind takes its own keys
    (``constant``: value; ``step``: time, value; ``sine``: amplitude, frequency_hz, phase; ``noise``: std,
    bandwidth_hz, seed).

    Attributes:
        kind: "constant", "step", "sine" or "noise".
        value: constant and step: τ_d [N m | N].
        time: step: when it starts [s].
        amplitude: sine: [N m | N].
        frequency_hz: sine: f [Hz] > 0, one for every joint or one per joint.
        phase: sine: [rad] (default 0), one for every joint or one per joint.
        std: noise: σ [N m | N] ≥ 0.
        bandwidth_hz: noise: the low-pass cut-off f_c [Hz] > 0.
        seed: noise: the random seed (None: the run's seed plus the term's index in the list).

    Raises:
        InvalidConfig: an unknown kind, a key of another kind, a missing key, a value of the wrong type
            (the key named).
    """

    kind: DisturbanceKind
    value: PerJoint | None = None
    time: float | None = None
    amplitude: PerJoint | None = None
    frequency_hz: PerJoint | None = None
    phase: PerJoint | None = None
    std: PerJoint | None = None
    bandwidth_hz: float | None = None
    seed: int | None = field(default=None, metadata={"what": "an integer >= 0"})

    def __post_init__(self) -> None:
        """The kind's keys only, the required ones given, numbers finite, per-joint values as tuples."""
        if self.kind not in DISTURBANCE_KINDS:
            raise InvalidConfig("kind", f"expected one of the disturbance kinds, got {self.kind!r}", DISTURBANCE_KINDS)
        required, optional = _KEYS[self.kind]
        for key in _ALL_KEYS:
            given = getattr(self, key) is not None
            if given and key not in (*required, *optional):
                raise InvalidConfig(key, f"unknown key for a {self.kind} disturbance", ("kind", *required, *optional))
            if not given and key in required:
                raise InvalidConfig(key, f"missing, required for a {self.kind} disturbance")
        for key in ("value", "amplitude", "std", "frequency_hz", "phase"):
            if getattr(self, key) is not None:
                object.__setattr__(self, key, _per_joint(getattr(self, key), key))
        if self.frequency_hz is not None and min(np.atleast_1d(self.frequency_hz)) <= 0:
            raise InvalidConfig("frequency_hz", f"expected frequencies > 0, got {self.frequency_hz!r}")
        for key in ("time", "bandwidth_hz"):
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, _number(value, key, positive=key.endswith("_hz")))
        seed = self.seed
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise InvalidConfig("seed", f"expected an integer >= 0, got {seed!r}")

    def check(self, nv: int, where: str) -> None:
        """Refuse per-joint values of another length than nv, or a negative std (``where``: its key).

        Raises:
            InvalidConfig: the value's key under ``where``.
        """
        for key in ("value", "amplitude", "std", "frequency_hz", "phase"):
            given = getattr(self, key)
            if given is not None:
                joint_vector(given, nv, f"{where}.{key}", nonnegative=key == "std")

    def sample(self, t: FloatArray, nv: int, seed: int = 0) -> FloatArray:
        """τ_d of this term at times ``t`` [s] (shape (J,), uniform for noise), shape (J, nv).

        ``seed``: the noise's seed when the term has none.
        """
        if self.kind == "constant":
            value = _vector(self.value, nv)
            return np.broadcast_to(value, (len(t), value.size)).copy()
        if self.kind == "step":
            return np.where((t >= cast(float, self.time))[:, None], _vector(self.value, nv)[None, :], 0.0)
        if self.kind == "sine":
            phase = np.zeros(nv) if self.phase is None else _vector(self.phase, nv)
            f = _vector(self.frequency_hz, nv)
            return _vector(self.amplitude, nv)[None, :] * np.sin(2 * math.pi * f[None, :] * t[:, None] + phase[None, :])
        noise_seed = seed if self.seed is None else self.seed
        return _filtered_noise(t, _vector(self.std, nv), cast(float, self.bandwidth_hz), noise_seed)

    def to_dict(self) -> dict[str, Any]:
        """The term as a spec table (the keys it was given)."""
        table: dict[str, Any] = {"kind": self.kind}
        for key in _ALL_KEYS:
            value = getattr(self, key)
            if value is not None:
                table[key] = list(value) if isinstance(value, tuple) else value
        return table


_ALL_KEYS = ("value", "time", "amplitude", "frequency_hz", "phase", "std", "bandwidth_hz", "seed")


def _per_joint(value: Any, key: str) -> PerJoint:
    if isinstance(value, bool):
        raise InvalidConfig(key, f"expected a number or a list of numbers (one per joint), got {value!r}")
    if isinstance(value, int | float):
        return _number(value, key)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.ndim != 1 or not np.all(np.isfinite(arr)):
        raise InvalidConfig(key, f"expected a number or a list of finite numbers (one per joint), got {value!r}")
    return tuple(float(x) for x in arr)


def _number(value: Any, key: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidConfig(key, f"expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise InvalidConfig(key, f"expected a number > 0, got {value!r}")
    return float(value)


def _vector(value: PerJoint | None, nv: int) -> FloatArray:
    """A per-joint value as an (nv,) array (its length checked by :meth:`Disturbance.check`)."""
    assert value is not None  # required by the kind, checked in __post_init__
    return joint_vector(value, nv, "plant.disturbance", nonnegative=False)


def _filtered_noise(t: FloatArray, std: FloatArray, bandwidth_hz: float, seed: int) -> FloatArray:
    """Stationary first-order low-pass noise of standard deviation ``std`` at the uniform times ``t``."""
    n, nv = len(t), std.size
    h = float(t[1] - t[0]) if n > 1 else 0.0
    a = math.exp(-2 * math.pi * bandwidth_hz * h)
    w = np.random.default_rng(seed).standard_normal((n, nv))
    x = np.empty((n, nv))
    x[0] = w[0]
    b = math.sqrt(max(1.0 - a * a, 0.0))
    for j in range(1, n):  # a recursion: O(n nv) and exact, no filter start-up transient
        x[j] = a * x[j - 1] + b * w[j]
    return x * std


def disturbance_grid(terms: Sequence[Disturbance], t: ArrayLike, nv: int, seed: int = 0) -> FloatArray:
    """τ_d(t) [N m | N], the sum of the terms, at the times ``t`` (shape (J,)): shape (J, nv).

    A noise term without a seed of its own gets ``seed`` plus its index in the list.
    """
    t = np.asarray(t, dtype=float)
    total = np.zeros((len(t), nv))
    for i, term in enumerate(terms):
        total += term.sample(t, nv, seed + i)
    return total
