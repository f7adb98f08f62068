"""Checking a sweep before it runs: every axis value built into a case, the trajectories, engine "auto"'s rule.

:func:`check_cases` builds each axis value into a case's input (nothing runs), so a refused key or value is
named before the first case starts; the cases it builds also tell whether the sweep's cases share one model
(:mod:`ctc.sweeps.engine`).
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Iterable
from typing import Any

from ctc.exceptions import CtcError, InvalidConfig
from ctc.spec.paths import parse_path
from ctc.spec.run_spec import RunSpec
from ctc.sweeps.cases import SEED_KEY, Case, CaseSet
from ctc.sweeps.chunk import context_for, stable_predicted
from ctc.sweeps.engine import AutoRule, auto_rule
from ctc.sweeps.prepare import PreparedCase, prepare
from ctc.sweeps.spec import SweepSpec

__all__ = ["TRAJECTORY_CHECKS", "check_cases", "spec_digest"]

#: The most distinct trajectories checked before a sweep runs (about 0.2 ms each); beyond, each case's
#: trajectory is checked when the case is built (a refused one fails that case alone, with its message).
TRAJECTORY_CHECKS = 4096


def spec_digest(spec: SweepSpec) -> str:
    """16 hex digits of the SHA-256 of the canonical spec (a worker keeps its memo per digest)."""
    import hashlib

    from ctc.memo import canonical_json

    return hashlib.sha256(canonical_json(spec.canonical()).encode()).hexdigest()[:16]


def _named(where: str, err: Exception) -> InvalidConfig:
    """A refused value as one error naming it (an error of ctc's with its reason, any other with its type)."""
    reason = str(err) if isinstance(err, CtcError) else f"{type(err).__name__}: {err}"
    return InvalidConfig(where, reason)


def check_cases(spec: SweepSpec, cases: CaseSet) -> AutoRule:
    """Build every axis value into a case's input (the other axes at their first case's values), running nothing.

    Grid and choice axes are tried at every value, distributions at both bounds; the trajectory of every
    case is built too (its distinct trajectories, up to :data:`TRAJECTORY_CHECKS`). On engine "generated",
    a UserWarning names the axes whose values change the plant's or the controller's model (each such case
    compiles its own library).

    Returns:
        how the cases' engine "auto" chooses (:func:`ctc.sweeps.engine.auto_rule` on the cases built here).

    Raises:
        InvalidConfig: the first refused value, named as ``[sweep] "key" = value`` with the reason; a
            value refused whatever the others are is named as the first case's.
    """
    digest = spec_digest(spec)
    base, memo = context_for(digest, spec.canonical()["base"])
    first = cases[0]
    failures: list[tuple[str, Any, Exception]] = []
    passed: set[str] = set()
    models: dict[str, set[tuple[str, ...]]] = {}  # engine "generated": the models each axis's values give
    unstable: list[str] = []  # axis values whose sampled loop ctc.analysis predicts unstable
    checked: list[PreparedCase] = []
    for axis in spec.axes:
        for value in axis.extremes():
            try:
                case = prepare(base.with_values({**first.values, axis.key: value, SEED_KEY: first.seed}), memo)
                checked.append(case)
                passed.add(axis.key)
                if stable_predicted(case) is False:
                    unstable.append(f"{axis.key} = {value!r}")
                if case.engine == "generated":
                    models.setdefault(axis.key, set()).add(_generated_keys(case))
            except Exception as err:  # any error building a case is a refused value, named
                failures.append((axis.key, value, err))
    if failures:
        key, value, cause = next((f for f in failures if f[0] in passed), failures[0])
        raise _named(f'[sweep] "{key}" = {value!r}', cause) from cause
    _check_trajectories(spec, cases, base, first)
    if unstable:
        warnings.warn(
            f"the sampled loop is predicted unstable at {', '.join(unstable[:3])}"
            + (f" and {len(unstable) - 3} more axis values" if len(unstable) > 3 else "")
            + " (the others at the first case's values); see the column stable_predicted and `ctc analyze`",
            stacklevel=2,
        )
    _warn_compiling(spec, sorted(key for key, found in models.items() if len(found) > 1))
    if not spec.axes:
        checked.append(prepare(first.spec(base), memo))
    return auto_rule(len(cases), checked)


def _generated_keys(case: PreparedCase) -> tuple[str, ...]:
    """The model keys engine "generated" compiles for a case: the plant's and the controller model's."""
    from ctc.engines.dynamics_writer import model_key

    robot = getattr(case.inp.controller, "robot", None)
    return (model_key(case.inp.plant), model_key(robot.model) if robot is not None else "")


def _warn_compiling(spec: SweepSpec, axes: list[str]) -> None:
    """Warn when engine "generated" would compile the dynamics of (nearly) every case: axes that change a model."""
    if axes:
        keys = ", ".join(repr(a) for a in axes)
        warnings.warn(
            f"engine 'generated': the sweep's {keys} change the robot's dynamics, so its cases compile their own "
            f"libraries (up to {spec.n}, 0.1 s to tens of seconds of the C compiler each, kept up to the cache's "
            'size cap); engine = "kernel" runs them without compiling',
            stacklevel=3,
        )


def _check_trajectories(spec: SweepSpec, cases: CaseSet, base: RunSpec, first: Case) -> None:
    """Build the trajectory of every case: each distinct combination of the trajectory axes' values."""
    keys = [a.key for a in spec.axes if parse_path(a.key, RunSpec).section == "trajectory"]
    if not keys:
        return
    combos: Iterable[tuple[Any, ...]]
    if spec.design == "grid":
        lists = [a.values for a in spec.axes if a.key in keys]
        if math.prod(map(len, lists)) > TRAJECTORY_CHECKS:
            return
        combos = itertools.product(*lists)
    elif spec.n <= TRAJECTORY_CHECKS:
        combos = {tuple(c.values[k] for k in keys): None for c in cases}  # distinct, in case order
    else:
        return
    for combo in combos:
        values = dict(zip(keys, combo, strict=True))
        try:
            base.with_values({**first.values, **values, SEED_KEY: first.seed})
        except Exception as err:
            raise _named("[sweep] " + ", ".join(f'"{k}" = {v!r}' for k, v in values.items()), err) from err
