"""The cases of a sweep: each the base configuration with its axis values, an id and a seed.

- **Index**: the case's place in the design (grid: C order, the first axis slowest; random/lhs:
  the draw's row).
- **Seed**: ``seeds = "per_case"``: ``numpy.random.SeedSequence(seed, spawn_key=(index,))`` (what
  ``SeedSequence(seed).spawn(n)[index]`` is), its first 64-bit word shifted to 63 bits; ``"same"``: the
  spec's seed. It is the case's ``simulation.seed`` (the plant's noise and perturbation, the sensor's
  noise, where their own tables give none).
- **Id**: the first 16 hex digits of the SHA-256 of the case's canonical overrides (its axis values
  and ``simulation.seed``, as JSON with sorted keys): stable across runs, machines and executors, and
  what a finished case is known by when a sweep resumes.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ctc.memo import canonical_json
from ctc.spec.paths import parse_path
from ctc.spec.run_spec import RunSpec
from ctc.sweeps.axes import design_matrix
from ctc.sweeps.spec import SweepSpec

__all__ = ["SEED_KEY", "Case", "CaseSet", "case_id", "case_seed"]

#: The key of a case's seed among its overrides.
SEED_KEY = "simulation.seed"
#: The paths whose values change the plant's or the controller's model (cases sharing them share a batch).
_MODEL_PATHS = ("robot.", "plant.payload", "plant.perturb", "controller.model")


def case_seed(seed: int, index: int) -> int:
    """The seed of case ``index`` of a spec seeded ``seed`` (63 bits: a TOML integer)."""
    word = np.random.SeedSequence(seed, spawn_key=(index,)).generate_state(1, np.uint64)[0]
    return int(word) >> 1


def case_id(overrides: dict[str, Any]) -> str:
    """The id of a case: 16 hex digits of the SHA-256 of its canonical overrides."""
    return hashlib.sha256(canonical_json(overrides).encode()).hexdigest()[:16]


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


class CaseSet(Sequence[Case]):
    """The cases of a spec, made when asked for (a 100 000-case sweep holds its values, not 100 000 objects).

    Args:
        spec: the checked spec.
    """

    def __init__(self, spec: SweepSpec) -> None:
        self.spec = spec
        self._columns: list[list[Any]] | None = None
        if spec.design != "grid":
            u = design_matrix(spec.design, spec.n, len(spec.axes), spec.seed)
            self._columns = [axis.at(u[:, k]) for k, axis in enumerate(spec.axes)]
        self._shape = tuple(len(a.values) for a in spec.axes)
        self._ids: list[str] | None = None
        self._seeds: np.ndarray | None = None  # (n,) int64, once the ids are made

    def __len__(self) -> int:
        """The number of cases."""
        return self.spec.n

    def values_of(self, index: int) -> dict[str, Any]:
        """The axis values of case ``index``."""
        if self._columns is not None:
            return {a.key: col[index] for a, col in zip(self.spec.axes, self._columns, strict=True)}
        values: dict[str, Any] = {}
        for axis, size in zip(reversed(self.spec.axes), reversed(self._shape), strict=True):  # C order
            index, k = divmod(index, size)
            values[axis.key] = axis.values[k]
        return {a.key: values[a.key] for a in self.spec.axes}

    def seed_of(self, index: int) -> int:
        """The seed of case ``index``."""
        if self.spec.seeds == "same":
            return self.spec.seed
        if self._seeds is not None:
            return int(self._seeds[index])
        return case_seed(self.spec.seed, index)

    def __getitem__(self, index: int) -> Case:  # type: ignore[override]
        """Case ``index`` (negative indices count from the end)."""
        if not -len(self) <= index < len(self):
            raise IndexError(f"case {index} of {len(self)}")
        index %= len(self)
        values, seed = self.values_of(index), self.seed_of(index)
        cid = self._ids[index] if self._ids is not None else case_id({**values, SEED_KEY: seed})
        return Case(index, cid, seed, values)

    def __iter__(self) -> Iterator[Case]:
        """The cases in index order."""
        return (self[i] for i in range(len(self)))

    @property
    def ids(self) -> list[str]:
        """Every case's id, by index (computed once)."""
        if self._ids is None:
            if self.spec.seeds == "per_case":
                self._seeds = np.array([case_seed(self.spec.seed, i) for i in range(len(self))], dtype=np.int64)
            self._ids = [c.id for c in self]
        return self._ids

    def find(self, ref: str | int) -> Case:
        """The case of an id, a unique prefix of one (4 digits at least), or an index.

        Raises:
            KeyError: no case, or more than one, matches.
        """
        if isinstance(ref, int) or (isinstance(ref, str) and ref.isdigit() and len(ref) < 4):
            return self[int(ref)]
        matches = [i for i, cid in enumerate(self.ids) if cid.startswith(ref)] if len(ref) >= 4 else []
        if len(matches) != 1:
            what = "no case has" if not matches else f"{len(matches)} cases have"
            raise KeyError(f"{what} the id {ref!r} (give the 16-digit id, a unique prefix of 4+, or the index)")
        return self[matches[0]]

    def batch_order(self) -> list[int]:
        """The indices ordered so that cases on the same models are neighbours (index order within them)."""
        keys = [k for k in self.spec.keys if any(parse_path(k, RunSpec).dotted.startswith(p) for p in _MODEL_PATHS)]
        per_case_perturbation = self._perturbation_by_seed()
        if not keys and not per_case_perturbation:
            return list(range(len(self)))
        groups: dict[str, int] = {}
        group_of = np.empty(len(self), dtype=np.int64)
        for i in range(len(self)):
            values = self.values_of(i)
            model = [values[k] for k in keys] + ([self.seed_of(i)] if per_case_perturbation else [])
            group_of[i] = groups.setdefault(canonical_json(model), len(groups))
        return np.argsort(group_of, kind="stable").tolist()

    def _perturbation_by_seed(self) -> bool:
        """Whether the plant is perturbed with each case's own seed (so that every case has its own model)."""
        paths = [parse_path(k, RunSpec).dotted for k in self.spec.keys]
        base = self.spec.base.plant.perturb
        perturbed = base is not None or any(p.startswith("plant.perturb") for p in paths)
        seeded = (base is not None and base.seed is not None) or "plant.perturb.seed" in paths
        return perturbed and not seeded and self.spec.seeds == "per_case"
