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
    "INT64_MAX",
    "INT64_MIN",
    "Axis",
    "Design",
    "Distribution",
    "axis_from_value",
    "design_matrix",
    "grid_size",
    "json_problem",
]

#: How a sweep combines its axes into cases (``[sweep] kind``).
Design = Literal["grid", "random", "lhs"]
DESIGNS: tuple[Design, ...] = get_args(Design)

#: The range of an int64 column (an axis of whole numbers is one; the kernel's integers are too).
INT64_MIN, INT64_MAX = -(2**63), 2**63 - 1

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
        if self.kind in ("uniform", "loguniform"):
            return self.draws(u).tolist()
        lo, hi = self.values  # integers (whole numbers within int64)
        span = int(hi) - int(lo) + 1
        return [int(lo) + min(int(x * span), span - 1) for x in u]

    def draws(self, u: np.ndarray) -> np.ndarray:
        """The values of a uniform or log-uniform axis at ``u``, shape (len(u),) (inf where they overflow)."""
        lo, hi = (float(x) for x in self.values)
        with np.errstate(over="ignore", invalid="ignore"):
            if self.kind == "uniform":
                return lo + u * (hi - lo)
            return lo * np.exp(u * math.log(hi / lo))

    def check_draws(self, values: np.ndarray) -> None:
        """Refuse drawn values that are not finite numbers (bounds near the float range's end).

        Args:
            values: the values :meth:`draws` gave, shape (n,), case by case.

        Raises:
            InvalidConfig: the first case whose value is not finite, named with the bounds.
        """
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            i = int(bad[0])
            raise InvalidConfig(
                f'[sweep] "{self.key}"',
                f"{self.kind} = {list(self.values)!r} draws {float(values[i])!r} for case {i} "
                f"({bad.size} of {len(values)} cases): give bounds whose draws stay finite",
            )


def _finite_number(value: Any) -> bool:
    if isinstance(value, int) and not isinstance(value, bool):
        return INT64_MIN <= value <= INT64_MAX
    return isinstance(value, float) and math.isfinite(value)


def json_problem(value: Any, path: str = "") -> tuple[str, str] | None:
    """Where and why a value has no JSON form a case can be known by; None when it has one.

    A case's id hashes its values as JSON and its table stores them: numbers must be finite, whole
    numbers within int64, and the rest strings, booleans, lists and tables of these (or null).

    Returns:
        ``(path, reason)``: the dotted path inside ``value`` (``""`` for itself, ``"[1].mass"``) and why.
    """
    if value is None or isinstance(value, bool | str):
        return None
    if isinstance(value, int):
        inside = INT64_MIN <= value <= INT64_MAX
        return None if inside else (path, f"a whole number of {len(str(abs(value)))} digits, outside int64")
    if isinstance(value, float):
        return None if math.isfinite(value) else (path, "not a finite number")
    if isinstance(value, list | tuple):
        found = (json_problem(v, f"{path}[{k}]") for k, v in enumerate(value))
    elif isinstance(value, Mapping):
        if not all(isinstance(k, str) for k in value):
            return path, "a table with keys that are not strings"
        found = (json_problem(v, f"{path}.{k}" if path else k) for k, v in value.items())
    else:
        return path, f"a {type(value).__name__}, not a number, string, boolean, list or table"
    return next((p for p in found if p is not None), None)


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
        _check_values(where, value)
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
        _check_values(where, params)
        return Axis(key, "choice", tuple(params))
    _check_values(where, params)
    if len(params) != 2 or not all(map(_finite_number, params)) or params[0] > params[1]:
        raise InvalidConfig(where, f"expected {kind} = [lo, hi] with finite numbers lo <= hi, got {params!r}")
    if kind == "loguniform" and params[0] <= 0:
        raise InvalidConfig(where, f"expected loguniform bounds > 0, got {params!r}")
    if kind == "integers" and not all(isinstance(p, int) for p in params):
        raise InvalidConfig(where, f"expected integers = [lo, hi] with whole numbers, got {params!r}")
    lo, hi = (float(p) for p in params)
    with np.errstate(over="ignore"):
        spread = hi - lo if kind == "uniform" else hi / lo if kind == "loguniform" else 0.0
    if not math.isfinite(spread):
        what = "hi - lo" if kind == "uniform" else "hi / lo"
        raise InvalidConfig(
            where, f"{kind} = {params!r}: {what} overflows the float range: the draws would not be finite"
        )
    return Axis(key, kind, tuple(params))


def _check_values(where: str, values: list[Any]) -> None:
    """Refuse listed values (or bounds) without a JSON form (:func:`json_problem`), naming the first."""
    for item in values:
        found = json_problem(item)
        if found is not None:
            path, reason = found
            shown = path if path.isprintable() else repr(path)  # a key with a newline stays on the one line
            raise InvalidConfig(where, f"the value {_short(item)} is {reason}" + (f" (at {shown})" if path else ""))


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:40]}...({len(text)} characters)"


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
