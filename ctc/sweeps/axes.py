r"""The axes of a sweep: the values one setting takes, and the designs that combine them into cases.

An axis is a config key (:mod:`ctc.sweeps.paths`) and what it ranges over::

    "controller.kp" = [10, 20, 40, 80, 160]          # grid: these values (a list)
    "plant.coulomb" = { uniform = [0.0, 1.0] }        # random / lhs: a distribution
    "controller.wn" = { loguniform = [2.0, 20.0] }    #   log-uniform on [lo, hi], lo > 0
    "controller.delay_periods" = { integers = [0, 3] } #  whole numbers lo..hi, both included
    "controller.kind" = { choice = ["ctc", "pd"] }    #   one of the values, equally likely

Designs (``[sweep] kind``):

- ``grid``: every combination of the axes' lists, the first axis varying slowest (C order); a
  grid axis is a list of distinct values.
- ``random``: ``n`` cases, each axis drawn independently: :math:`u_{ik} \sim U(0, 1)` from
  ``numpy.random.default_rng(seed).random((n, d))``.
- ``lhs`` (Latin hypercube): ``n`` cases whose :math:`u_{ik}` fall in every stratum
  :math:`[j/n, (j+1)/n)` exactly once per axis: :math:`u_{ik} = (\pi_k(i) + \xi_{ik})/n`, with
  :math:`\pi_k` a random permutation and :math:`\xi_{ik} \sim U(0, 1)`, drawn axis by axis.

:math:`u` becomes a value by the inverse CDF: :math:`lo + u (hi - lo)` (uniform),
:math:`lo\,(hi/lo)^u` (log-uniform), :math:`\lfloor u k \rfloor`-th value (choice of k, integers).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from ctc.exceptions import InvalidConfig

__all__ = [
    "DESIGNS",
    "DISTRIBUTIONS",
    "Axis",
    "Design",
    "Distribution",
    "axis_from_value",
    "design_matrix",
    "grid_size",
]

#: How a sweep combines its axes into cases (``[sweep] kind``).
Design = Literal["grid", "random", "lhs"]
DESIGNS: tuple[Design, ...] = get_args(Design)

#: What a random or Latin-hypercube axis draws from.
Distribution = Literal["values", "uniform", "loguniform", "integers", "choice"]
DISTRIBUTIONS: tuple[Distribution, ...] = get_args(Distribution)


@dataclass(frozen=True)
class Axis:
    """One swept setting.

    Attributes:
        key: the config key, as written in the spec (the results column of this axis).
        kind: "values" (a grid's list) or the distribution drawn from (random and lhs).
        values: the list (values, choice) or the bounds [lo, hi] (uniform, loguniform, integers).
    """

    key: str
    kind: Distribution
    values: tuple[Any, ...]

    def to_spec(self) -> Any:
        """The axis as written in a spec: the list, or ``{kind = [...]}``."""
        return list(self.values) if self.kind == "values" else {self.kind: list(self.values)}

    def extremes(self) -> list[Any]:
        """The values a check before the sweep builds a case with: all listed ones, or both bounds."""
        if self.kind in ("values", "choice"):
            return list(self.values)
        lo, hi = self.values
        return [lo, hi] if lo != hi else [lo]

    def at(self, u: np.ndarray) -> list[Any]:
        """The values at the points ``u`` in [0, 1) of the unit interval (the inverse CDF), as Python values."""
        if self.kind in ("values", "choice"):
            k = len(self.values)
            return [self.values[min(int(x * k), k - 1)] for x in u]
        lo, hi = (float(x) for x in self.values)
        if self.kind == "uniform":
            return [float(v) for v in lo + u * (hi - lo)]
        if self.kind == "loguniform":
            return [float(v) for v in lo * np.exp(u * math.log(hi / lo))]
        span = int(hi) - int(lo) + 1  # integers
        return [int(lo) + min(int(x * span), span - 1) for x in u]


def _finite_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def axis_from_value(key: str, value: Any, design: Design) -> Axis:
    """An axis from its spec value, checked for its design.

    Raises:
        InvalidConfig: an empty list, repeated grid values, a distribution for a grid or a list's
            shape for random/lhs, unknown distributions, bounds that are not finite or not ordered.
    """
    where = f'[sweep] "{key}"'
    if isinstance(value, list):
        if not value:
            raise InvalidConfig(where, "expected at least one value, got an empty list")
        if design != "grid":
            return axis_from_value(key, {"choice": value}, design)
        seen: list[Any] = []
        for item in value:
            if any(_same(item, other) for other in seen):
                raise InvalidConfig(where, f"the value {item!r} is listed twice (a grid axis lists distinct values)")
            seen.append(item)
        return Axis(key, "values", tuple(value))
    if not isinstance(value, Mapping) or len(value) != 1:
        raise InvalidConfig(
            where, f"expected a list of values or one distribution {{uniform = [lo, hi]}}, got {value!r}", DISTRIBUTIONS
        )
    ((kind, params),) = value.items()
    if design == "grid":
        raise InvalidConfig(where, f"a grid axis is a list of values, got a distribution {{{kind} = ...}}")
    if kind not in DISTRIBUTIONS[1:]:
        raise InvalidConfig(where, f"unknown distribution {kind!r}", DISTRIBUTIONS[1:])
    if not isinstance(params, list) or not params:
        raise InvalidConfig(where, f"expected {kind} = [...] with a list, got {params!r}")
    if kind == "choice":
        return Axis(key, "choice", tuple(params))
    if len(params) != 2 or not all(map(_finite_number, params)) or params[0] > params[1]:
        raise InvalidConfig(where, f"expected {kind} = [lo, hi] with finite numbers lo <= hi, got {params!r}")
    if kind == "loguniform" and params[0] <= 0:
        raise InvalidConfig(where, f"expected loguniform bounds > 0, got {params!r}")
    if kind == "integers" and not all(isinstance(p, int) for p in params):
        raise InvalidConfig(where, f"expected integers = [lo, hi] with whole numbers, got {params!r}")
    return Axis(key, kind, tuple(params))


def _same(a: Any, b: Any) -> bool:
    """Equal values of the same type (1 and 1.0 are the same grid value; True and 1 are not)."""
    return (type(a) is type(b) and a == b) or (_finite_number(a) and _finite_number(b) and a == b)


def design_matrix(design: Design, n: int, dims: int, seed: int) -> np.ndarray:
    """The points u in [0, 1)^dims of a random or Latin-hypercube design, shape (n, dims).

    Args:
        design: "random" or "lhs".
        n: number of cases.
        dims: number of axes.
        seed: the spec's seed.
    """
    rng = np.random.default_rng(seed)
    if design == "random":
        return rng.random((n, dims))
    u = np.empty((n, dims))
    for k in range(dims):
        u[:, k] = (rng.permutation(n) + rng.random(n)) / n
    return u


def grid_size(axes: Sequence[Axis]) -> int:
    """The number of cases of a grid: the product of the axes' lengths."""
    return math.prod(len(a.values) for a in axes)
