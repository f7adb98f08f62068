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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig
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


@dataclass(frozen=True, eq=False)
class Disturbance:
    """One term of τ_d(t) (see the module docstring); per-joint values have shape (nv,).

    Attributes:
        kind: "constant", "step", "sine" or "noise".
        value: constant and step: τ_d [N m | N].
        time: step: when it starts [s].
        amplitude: sine: [N m | N].
        frequency_hz: sine: f [Hz].
        phase: sine: [rad].
        std: noise: σ [N m | N].
        bandwidth_hz: noise: the low-pass cut-off f_c [Hz].
        seed: noise: the random seed.
    """

    kind: DisturbanceKind
    value: FloatArray | None = None
    time: float = 0.0
    amplitude: FloatArray | None = None
    frequency_hz: float = 0.0
    phase: float = 0.0
    std: FloatArray | None = None
    bandwidth_hz: float = 0.0
    seed: int = 0

    def sample(self, t: FloatArray) -> FloatArray:
        """τ_d of this term at times ``t`` [s] (shape (J,), uniformly spaced for noise), shape (J, nv)."""
        if self.kind == "constant":
            return np.broadcast_to(_req(self.value), (len(t), _req(self.value).size)).copy()
        if self.kind == "step":
            return np.where((t >= self.time)[:, None], _req(self.value)[None, :], 0.0)
        if self.kind == "sine":
            return _req(self.amplitude)[None, :] * np.sin(2 * math.pi * self.frequency_hz * t[:, None] + self.phase)
        return _filtered_noise(t, _req(self.std), self.bandwidth_hz, self.seed)

    def to_dict(self) -> dict[str, Any]:
        """The term as a config table (the keys of its kind only)."""
        required, optional = _KEYS[self.kind]
        table: dict[str, Any] = {"kind": self.kind}
        for key in (*required, *optional):
            value = getattr(self, key)
            table[key] = value.tolist() if isinstance(value, np.ndarray) else value
        return table


def _req(x: FloatArray | None) -> FloatArray:
    assert x is not None  # set by disturbance_from_dict for the kinds that use it
    return x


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


def _number(table: Mapping[str, Any], key: str, where: str, *, positive: bool = False) -> float:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidConfig(f"{where}.{key}", f"expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise InvalidConfig(f"{where}.{key}", f"expected a number > 0, got {value!r}")
    return float(value)


def disturbance_from_dict(
    table: Mapping[str, Any], nv: int, where: str = "plant.disturbance", seed: int = 0
) -> Disturbance:
    """One term from its config table, checked (``seed``: the noise's default seed).

    Raises:
        InvalidConfig: an unknown kind or key, a missing key, a value of the wrong type or length.
    """
    if not isinstance(table, Mapping):
        raise InvalidConfig(where, f"expected a table {{kind = ..., ...}}, got {table!r}")
    kind = table.get("kind")
    if kind not in DISTURBANCE_KINDS:
        raise InvalidConfig(f"{where}.kind", f"expected one of the disturbance kinds, got {kind!r}", DISTURBANCE_KINDS)
    required, optional = _KEYS[kind]
    for key in table:
        if key != "kind" and key not in (*required, *optional):
            raise InvalidConfig(
                f"{where}.{key}", f"unknown key for a {kind} disturbance", ("kind", *required, *optional)
            )
    for key in required:
        if key not in table:
            raise InvalidConfig(f"{where}.{key}", f"missing, required for a {kind} disturbance")
    if kind in ("constant", "step"):
        time = _number(table, "time", where) if kind == "step" else 0.0
        return Disturbance(kind, value=joint_vector(table["value"], nv, f"{where}.value", nonnegative=False), time=time)
    if kind == "sine":
        return Disturbance(
            kind,
            amplitude=joint_vector(table["amplitude"], nv, f"{where}.amplitude", nonnegative=False),
            frequency_hz=_number(table, "frequency_hz", where, positive=True),
            phase=_number(table, "phase", where) if "phase" in table else 0.0,
        )
    noise_seed = table.get("seed", seed)
    if isinstance(noise_seed, bool) or not isinstance(noise_seed, int) or noise_seed < 0:
        raise InvalidConfig(f"{where}.seed", f"expected an integer >= 0, got {noise_seed!r}")
    return Disturbance(
        kind,
        std=joint_vector(table["std"], nv, f"{where}.std"),
        bandwidth_hz=_number(table, "bandwidth_hz", where, positive=True),
        seed=noise_seed,
    )


def disturbances_from_config(
    value: Mapping[str, Any] | Sequence[Mapping[str, Any]], nv: int, seed: int = 0
) -> tuple[Disturbance, ...]:
    """The terms of ``[plant] disturbance``: one table or a list of tables (summed).

    A noise term without its own seed gets ``seed + its index`` in the list.
    """
    tables = [value] if isinstance(value, Mapping) else list(value) if isinstance(value, list | tuple) else None
    if tables is None:
        raise InvalidConfig("plant.disturbance", f"expected a table or a list of tables, got {value!r}")
    many = len(tables) > 1
    return tuple(
        disturbance_from_dict(t, nv, f"plant.disturbance[{i}]" if many else "plant.disturbance", seed + i)
        for i, t in enumerate(tables)
    )


def disturbance_grid(terms: Sequence[Disturbance], t: ArrayLike, nv: int) -> FloatArray:
    """τ_d(t) [N m | N], the sum of the terms, at the times ``t`` (shape (J,)): shape (J, nv)."""
    t = np.asarray(t, dtype=float)
    total = np.zeros((len(t), nv))
    for term in terms:
        total += term.sample(t)
    return total
