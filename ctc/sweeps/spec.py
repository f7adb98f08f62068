"""The sweep specification: a base run configuration, overrides for every case, and the axes.

::

    base = "runs/paper/config.toml"      # any run config, relative to this file (optional)
    duration = 2.0                        # overrides of the base for every case (optional)

    [controller]                          # the config's own tables inline, over the base (optional)
    kd = 12.6

    [sweep]
    kind = "grid"                         # or "random" / "lhs", with n = 200
    seed = 0                              # the cases' seeds derive from it (and random draws)
    seeds = "per_case"                    # or "same": every case runs with seed itself
    best = "peak_abs_error"               # the criterion of summary.json's best case
    "controller.kp" = [10, 20, 40, 80, 160]
    "plant.payload.mass" = [0.0, 0.25, 0.5, 1.0]

Every key of ``[sweep]`` besides ``kind``, ``n``, ``seed``, ``seeds`` and ``best`` is an axis
(:mod:`ctc.sweeps.axes`), named by its config key (:mod:`ctc.sweeps.paths`). The top level holds
``base``, the config's sections as tables (``[controller]``, ``[plant]`` ...: each key over the
base's, a ``[trajectory]`` with a ``kind`` replaces the base's), and overrides by key
(``duration = 2.0``, ``"plant.viscous" = 0.1``). ``simulation.seed`` is not a setting of a sweep:
each case's seed derives from ``[sweep] seed`` (:mod:`ctc.sweeps.cases`).

The spec resolves to its canonical form (:meth:`SweepSpec.canonical`): the base as a complete
config document (URDF and package paths absolute) and the sweep table; a folder started by one
spec refuses another (:func:`spec_diff` names the keys that differ).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

from ctc.exceptions import InvalidConfig
from ctc.spec.paths import parse_path
from ctc.spec.run_spec import RunSpec, read_toml
from ctc.spec.schema import field_types, reason_of
from ctc.sweeps.axes import DESIGNS, Axis, Design, axis_from_value, grid_size, json_problem

__all__ = [
    "CRITERIA",
    "SEED_MODES",
    "Criterion",
    "SeedMode",
    "SweepSpec",
    "as_spec",
    "load_spec",
    "spec_diff",
    "spec_from_dict",
]

#: How the cases get their seeds: derived from the spec's seed and the case index, or the spec's seed itself.
SeedMode = Literal["per_case", "same"]
SEED_MODES: tuple[SeedMode, ...] = get_args(SeedMode)

#: The criteria of the best case (the smallest value among completed cases): the largest |e| over joints
#: and time [rad], the largest RMS e over joints [rad], the largest |tau| over joints and time [N m].
Criterion = Literal["peak_abs_error", "peak_rms_error", "peak_abs_torque"]
CRITERIA: tuple[Criterion, ...] = get_args(Criterion)

_SWEEP_KEYS = ("kind", "n", "seed", "seeds", "best")
#: The most cases one sweep may hold.
MAX_CASES = 10_000_000


@dataclass(frozen=True)
class SweepSpec:
    """A checked sweep specification.

    Attributes:
        base: the configuration every case starts from (the overrides applied, paths absolute).
        design: "grid", "random" or "lhs".
        axes: the swept settings, in the spec's order.
        n: the number of cases.
        seed: the spec's seed (random draws, the cases' seeds).
        seeds: "per_case" (each case its own seed) or "same".
        best: the criterion of the best case.
        path: the spec file, when read from one.
    """

    base: RunSpec
    design: Design
    axes: tuple[Axis, ...]
    n: int
    seed: int = 0
    seeds: SeedMode = "per_case"
    best: Criterion = "peak_abs_error"
    path: Path | None = field(default=None, compare=False)

    @property
    def keys(self) -> list[str]:
        """The axis keys, in order (the results' axis columns)."""
        return [a.key for a in self.axes]

    def canonical(self) -> dict[str, Any]:
        """The spec as plain data: ``{"base": config document, "sweep": {...}}`` (what a folder records)."""
        return {
            "base": self.base.to_dict(),
            "sweep": {
                "kind": self.design,
                "n": self.n,
                "seed": self.seed,
                "seeds": self.seeds,
                "best": self.best,
                "axes": [[a.key, a.to_spec()] for a in self.axes],
                "axis_order": [a.key for a in self.axes],
            },
        }


def load_spec(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and check a sweep spec file (its ``base`` is relative to the file's folder).

    Raises:
        InvalidConfig: a missing or unreadable file, TOML errors, or anything :func:`spec_from_dict` refuses.
    """
    path = Path(path)
    data = read_toml(path, "sweep spec")
    return spec_from_dict(data, root=path.resolve().parent, path=path.resolve())


def spec_from_dict(data: Mapping[str, Any], root: str | os.PathLike[str] = ".", path: Path | None = None) -> SweepSpec:
    """Check a parsed spec and resolve its base.

    Args:
        data: the parsed TOML document.
        root: the folder a relative ``base`` is taken from.
        path: the spec file (recorded in the result).

    Raises:
        InvalidConfig: a missing ``[sweep]`` table, a bad design, count, seed or criterion, no axis, an
            unknown or repeated axis key, a bad axis value or override (each named by its key).
    """
    if not isinstance(data, Mapping):
        raise InvalidConfig("spec", f"expected a table, got {data!r}")
    table = data.get("sweep")
    if not isinstance(table, Mapping):
        raise InvalidConfig("sweep", "expected a [sweep] table with kind and the axes")
    base = _base(data, Path(root))
    found = json_problem(base.to_dict())  # what every case carries: its JSON form (and the kernel's integers)
    if found is not None:
        raise InvalidConfig(found[0] or "base", found[1])
    design = table.get("kind", "grid")
    if design not in DESIGNS:
        raise InvalidConfig("sweep.kind", f"unknown design {design!r}", DESIGNS)
    axes = _axes(table, design)
    others = {axis.key: axis.extremes()[0] for axis in axes}  # axes that build one table together (link, mass)
    for axis in axes:  # the types of the values, by the spec's schema (the robot-dependent checks come later)
        for value in axis.extremes():
            try:
                base.with_values({**others, axis.key: value})
            except InvalidConfig as err:
                raise InvalidConfig(f'[sweep] "{axis.key}" = {value!r}', reason_of(err), err.valid) from None
            except Exception as err:  # a section's constructor that overflows (a trapezoid's 1e308 distance)
                raise InvalidConfig(f'[sweep] "{axis.key}" = {value!r}', f"{type(err).__name__}: {err}") from None
    n = _count(table, design, axes)
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise InvalidConfig("sweep.seed", f"expected a whole number >= 0, got {seed!r}")
    seeds = next((m for m in SEED_MODES if m == table.get("seeds", "per_case")), None)
    if seeds is None:
        raise InvalidConfig("sweep.seeds", f"unknown seed mode {table['seeds']!r}", SEED_MODES)
    best = next((c for c in CRITERIA if c == table.get("best", "peak_abs_error")), None)
    if best is None:
        raise InvalidConfig("sweep.best", f"unknown criterion {table['best']!r}", CRITERIA)
    return SweepSpec(base, design, axes, n, seed, seeds, best, path)


def _base(data: Mapping[str, Any], root: Path) -> RunSpec:
    """The base spec: the ``base`` file (or the defaults), the inline tables and the overrides over it."""
    sections = field_types(RunSpec)
    given = data.get("base")
    if given is None:
        spec = RunSpec()
    elif not isinstance(given, str) or not given:
        raise InvalidConfig("base", f"expected the path of a run config, got {given!r}")
    else:
        spec = RunSpec.from_dict(read_toml(root / Path(given).expanduser(), "base config"))
    overrides: dict[str, Any] = {}
    for key, value in data.items():
        if key in ("base", "sweep"):
            continue
        if key in sections and isinstance(value, Mapping):
            if key == "trajectory" and "kind" in value:
                spec = spec.with_values({"trajectory": dict(value)})
                continue
            overrides.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            overrides[key] = value
    _refuse_seed(overrides, "")
    return _absolute(spec.with_values(overrides))


def _refuse_seed(keys: Mapping[str, Any], where: str) -> None:
    for key in keys:
        if parse_path(key, RunSpec).dotted == "simulation.seed":
            raise InvalidConfig(
                f"{where}{key}",
                "each case's seed derives from [sweep] seed (and seeds = 'same' runs every case with it): "
                "give it there",
            )


def _absolute(spec: RunSpec) -> RunSpec:
    """URDF sources, controller models and package folders that are files here, as absolute paths."""

    def absolute(text: str | None) -> str | None:
        if text is None:
            return None
        p = Path(text).expanduser()
        return os.fspath(p.resolve()) if p.suffix.lower() == ".urdf" or p.is_file() else text

    robot = spec.robot
    return spec.with_values(
        {
            "robot.source": absolute(robot.source),
            "controller.model": absolute(spec.controller.model),
            "robot.package_dirs": [os.fspath(Path(d).expanduser().resolve()) for d in robot.package_dirs] or None,
        }
    )


def _axes(table: Mapping[str, Any], design: Design) -> tuple[Axis, ...]:
    axes: list[Axis] = []
    seen: dict[str, str] = {}
    for key, value in table.items():
        if key in _SWEEP_KEYS:
            continue
        try:
            path = parse_path(key, RunSpec)
        except InvalidConfig as err:
            raise InvalidConfig(f'[sweep] "{key}"', reason_of(err), err.valid) from None
        if path.dotted in seen:
            raise InvalidConfig(f'[sweep] "{key}"', f"sweeps the same setting as {seen[path.dotted]!r}")
        seen[path.dotted] = key
        axes.append(axis_from_value(key, value, design))
    _refuse_seed({a.key: None for a in axes}, "[sweep] ")
    if not axes:
        raise InvalidConfig("sweep", 'expected at least one axis, e.g. "controller.kp" = [10, 20, 40]')
    return tuple(axes)


def _count(table: Mapping[str, Any], design: Design, axes: tuple[Axis, ...]) -> int:
    if design == "grid":
        if "n" in table:
            raise InvalidConfig("sweep.n", "a grid has as many cases as its axes combine: leave n out")
        n = grid_size(axes)
    else:
        given = table.get("n")
        if isinstance(given, bool) or not isinstance(given, int) or given < 1:
            raise InvalidConfig("sweep.n", f"expected the number of cases (a whole number >= 1), got {given!r}")
        n = given
    if n > MAX_CASES:
        raise InvalidConfig("sweep", f"{n} cases: at most {MAX_CASES} in one sweep")
    return n


def spec_diff(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    """The dotted keys whose values differ between two canonical specs (added and removed keys too), sorted."""
    flat_a, flat_b = _flatten(a), _flatten(b)
    return sorted(
        k for k in flat_a.keys() | flat_b.keys() if not _equal(flat_a.get(k, _MISSING), flat_b.get(k, _MISSING))
    )


_MISSING = object()


def _equal(x: Any, y: Any) -> bool:
    if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
        return True
    return type(x) is type(y) and x == y


def _flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for key, item in value.items():
            out.update(_flatten(item, f"{prefix}.{key}" if prefix else str(key)))
        return out
    if isinstance(value, list) and prefix.endswith("axes"):
        return {f"{prefix}.{k}": v for k, v in value}  # the axes by key (their order is compared apart)
    return {prefix: value}


def as_spec(spec: SweepSpec | str | os.PathLike[str] | Mapping[str, Any]) -> SweepSpec:
    """A spec from a spec, a spec file's path, or a parsed spec (its ``base`` relative to the working folder)."""
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, Mapping):
        return spec_from_dict(spec)
    return load_spec(spec)
