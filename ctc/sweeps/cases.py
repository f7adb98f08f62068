"""The cases of a sweep: each the base configuration with its axis values, an id and a seed.

- **Index**: the case's place in the design (grid: C order, the first axis slowest; random/lhs:
  the draw's row).
- **Seed**: ``seeds = "per_case"``: ``numpy.random.SeedSequence(seed, spawn_key=(index,))`` (what
  ``SeedSequence(seed).spawn(n)[index]`` is), its first 64-bit word shifted to 63 bits; ``"same"``: the
  spec's seed. It is the case's ``simulation.seed`` (the plant's noise and perturbation, the sensor's
  noise, where their own tables give none).
- **Id**: the first 16 hex digits of the SHA-256 of the case's canonical overrides (its axis values
  and ``simulation.seed``, as JSON with sorted keys): stable across runs, machines and executors, and
  what a finished case is known by when a sweep resumes; as a number (:func:`id_number`), 64 bits.

A :class:`CaseSet` makes its cases when asked for, a block at a time (:meth:`CaseSet.cases_at`): a sweep
of 10⁷ cases starts running its first chunk at once, and holds its design's points (random, lhs),
not 10⁷ case objects.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctc.memo import canonical_json
from ctc.spec.paths import parse_path
from ctc.spec.run_spec import RunSpec
from ctc.sweeps.axes import Axis, design_matrix
from ctc.sweeps.spec import SweepSpec

__all__ = ["MODEL_PATHS", "SEED_KEY", "Case", "CaseSet", "case_id", "case_seed", "id_number", "is_model_axis"]

#: The key of a case's seed among its overrides.
SEED_KEY = "simulation.seed"
#: The paths whose values change the plant's or the controller's model (cases sharing them share a batch).
MODEL_PATHS = ("robot.", "plant.payload", "plant.perturb", "controller.model")
#: Cases made at a time when every case is walked through (ids for a prefix, the groups of integer axes).
_BLOCK = 4096


def case_seed(seed: int, index: int) -> int:
    """The seed of case ``index`` of a spec seeded ``seed`` (63 bits: a TOML integer)."""
    word = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(1, np.uint64)[0]
    return int(word) >> 1


def case_id(overrides: dict[str, Any]) -> str:
    """The id of a case: 16 hex digits of the SHA-256 of its canonical overrides."""
    return hashlib.sha256(canonical_json(overrides).encode()).hexdigest()[:16]


def id_number(cid: str) -> int:
    """A case id as the 64-bit number its 16 hex digits write."""
    return int(cid, 16)


def is_model_axis(axis: Axis) -> bool:
    """Whether the axis changes the plant's or the controller's model (:data:`MODEL_PATHS`)."""
    return any(parse_path(axis.key, RunSpec).dotted.startswith(p) for p in MODEL_PATHS)


@dataclass(frozen=True)
class Case:
    """One case of a sweep.

    Attributes:
        index: its place in the design.
        id: its stable id (see the module docstring).
        seed: its ``simulation.seed``.
        values: its axis values by axis key.
    """

    index: int
    id: str
    seed: int
    values: dict[str, Any]

    @property
    def overrides(self) -> dict[str, Any]:
        """What the case sets over the base: its axis values and its seed."""
        return {**self.values, SEED_KEY: self.seed}

    def spec(self, base: RunSpec) -> RunSpec:
        """The case's run spec: the base with its overrides (:meth:`RunSpec.with_values`)."""
        return base.with_values(self.overrides)


def _drawn(axis: Axis) -> bool:
    """Whether a random design's column of this axis holds its values (uniform, log-uniform) rather than points."""
    return axis.kind in ("uniform", "loguniform")


def _values(axis: Axis, column: np.ndarray) -> list[Any]:
    """The axis values of a part of a random design's column, as Python values."""
    return column.tolist() if _drawn(axis) else axis.at(column)


class CaseSet(Sequence[Case]):
    """The cases of a spec, made when asked for (a 10⁷-case sweep holds its design's points, not 10⁷ objects).

    Args:
        spec: the checked spec.

    Raises:
        InvalidConfig: a random or Latin-hypercube draw that is not a finite number (bounds at the end
            of the float range), naming the axis and the first such case.
    """

    def __init__(self, spec: SweepSpec) -> None:
        self.spec = spec
        # (n, d) a random or lhs design: the points u, where an axis draws numbers its values (drawn for
        # the whole column at once, as ids were always made: NumPy's exp may round a lone element otherwise)
        self._u: np.ndarray | None = None
        if spec.design != "grid":
            self._u = design_matrix(spec.design, spec.n, len(spec.axes), spec.seed)
            for k, axis in enumerate(spec.axes):
                if _drawn(axis):
                    self._u[:, k] = axis.draws(self._u[:, k])
                    axis.check_draws(self._u[:, k])
        self._shape = tuple(len(a.values) for a in spec.axes)
        self._ids: list[str] | None = None

    def __len__(self) -> int:
        """The number of cases."""
        return self.spec.n

    def values_of(self, index: int) -> dict[str, Any]:
        """The axis values of case ``index``."""
        if self._u is not None:
            return {a.key: _values(a, self._u[index : index + 1, k])[0] for k, a in enumerate(self.spec.axes)}
        values: dict[str, Any] = {}
        for axis, size in zip(reversed(self.spec.axes), reversed(self._shape), strict=True):  # C order
            index, k = divmod(index, size)
            values[axis.key] = axis.values[k]
        return {a.key: values[a.key] for a in self.spec.axes}

    def seed_of(self, index: int) -> int:
        """The seed of case ``index``."""
        return self.spec.seed if self.spec.seeds == "same" else case_seed(self.spec.seed, index)

    def _case(self, index: int, values: dict[str, Any]) -> Case:
        seed = self.seed_of(index)
        return Case(index, case_id({**values, SEED_KEY: seed}), seed, values)

    def __getitem__(self, index: int) -> Case:  # type: ignore[override]
        """Case ``index`` (negative indices count from the end)."""
        if not -len(self) <= index < len(self):
            raise IndexError(f"case {index} of {len(self)}")
        index %= len(self)
        return self._case(index, self.values_of(index))

    def cases_at(self, indices: Sequence[int]) -> list[Case]:
        """The cases of these indices (in [0, n)), in their order; a random design's values drawn for all at once."""
        if self._u is None:
            return [self._case(i, self.values_of(i)) for i in indices]
        rows = np.asarray(indices, dtype=np.int64)
        columns = [_values(a, self._u[rows, k]) for k, a in enumerate(self.spec.axes)]
        keys = self.spec.keys
        return [self._case(int(i), dict(zip(keys, vals, strict=True))) for i, *vals in zip(rows, *columns, strict=True)]

    def __iter__(self) -> Iterator[Case]:
        """The cases in index order, made a block at a time."""
        for start in range(0, len(self), _BLOCK):
            yield from self.cases_at(range(start, min(start + _BLOCK, len(self))))

    @property
    def ids(self) -> list[str]:
        """Every case's id, by index (computed once: a walk through every case)."""
        if self._ids is None:
            self._ids = [c.id for c in self]
        return self._ids

    def find(self, ref: str | int) -> Case:
        """The case of an id, a unique prefix of one (4 digits at least), or an index.

        Raises:
            KeyError: no case, or more than one, matches (an index outside the cases included).
        """
        if isinstance(ref, int) or (isinstance(ref, str) and ref.isdigit() and len(ref) < 4):
            index = int(ref)
            if not -len(self) <= index < len(self):
                raise KeyError(f"no case has the index {index}: the sweep has {len(self)} cases, 0 to {len(self) - 1}")
            return self[index]
        matches = [i for i, cid in enumerate(self.ids) if cid.startswith(ref)] if len(ref) >= 4 else []
        if len(matches) != 1:
            what = "no case has" if not matches else f"{len(matches)} cases have"
            raise KeyError(f"{what} the id {ref!r} (give the 16-digit id, a unique prefix of 4+, or the index)")
        return self[matches[0]]

    def batch_order(self) -> Iterable[int]:
        """The indices ordered so that cases on the same models are neighbours (index order within them).

        The groups are the distinct values of the model axes (:func:`is_model_axis`), in the order they
        first appear; every case is its own group when the plant is perturbed with each case's seed. A
        grid's order is made as it is read (the model axes' product outside, the others' inside); a
        random design's is one sort of its points.
        """
        model = [k for k, a in enumerate(self.spec.axes) if is_model_axis(a)]
        if not model or self._perturbation_by_seed():
            return range(len(self))
        if self._u is None:
            return self._grid_order(model)
        return self._random_order(model)  # (n,) int64: no list of n ints

    def _grid_order(self, model: list[int]) -> Iterator[int]:
        import itertools

        strides = [math.prod(self._shape[k + 1 :]) for k in range(len(self._shape))]
        others = [k for k in range(len(self._shape)) if k not in model]
        for outer in itertools.product(*(range(self._shape[k]) for k in model)):
            at = sum(strides[k] * j for k, j in zip(model, outer, strict=True))
            for inner in itertools.product(*(range(self._shape[k]) for k in others)):
                yield at + sum(strides[k] * j for k, j in zip(others, inner, strict=True))

    def _random_order(self, model: list[int]) -> np.ndarray:
        assert self._u is not None
        codes = np.column_stack([self._codes(self.spec.axes[k], self._u[:, k]) for k in model])  # (n, m)
        _, first, inverse = np.unique(codes, axis=0, return_index=True, return_inverse=True)
        rank = np.empty(len(first), dtype=np.int64)
        rank[np.argsort(first, kind="stable")] = np.arange(len(first))  # groups in the order they appear
        return np.argsort(rank[inverse.reshape(-1)], kind="stable")

    @staticmethod
    def _codes(axis: Axis, u: np.ndarray) -> np.ndarray:
        """Per case, a number that is equal for cases of equal values of this axis (n,) int64 (u: its column)."""
        if axis.kind in ("values", "choice"):
            text = [canonical_json(v) for v in axis.values]
            same = np.array([text.index(t) for t in text], dtype=np.int64)  # repeated values: one group
            k = len(axis.values)
            return same[np.minimum((u * k).astype(np.int64), k - 1)]
        if _drawn(axis):
            return u.view(np.int64)  # the values' bits: equal floats, equal codes
        out = np.empty(len(u), dtype=np.int64)  # integers
        for start in range(0, len(u), _BLOCK):
            out[start : start + _BLOCK] = axis.at(u[start : start + _BLOCK])
        return out

    def _perturbation_by_seed(self) -> bool:
        """Whether the plant is perturbed with each case's own seed (so that every case has its own model)."""
        paths = [parse_path(k, RunSpec).dotted for k in self.spec.keys]
        base = self.spec.base.plant.perturb
        perturbed = base is not None or any(p.startswith("plant.perturb") for p in paths)
        seeded = (base is not None and base.seed is not None) or "plant.perturb.seed" in paths
        return perturbed and not seeded and self.spec.seeds == "per_case"
