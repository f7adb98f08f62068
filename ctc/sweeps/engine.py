"""Engine "auto" in a sweep: generated dynamics when every case runs on one model and the sweep repays the build.

A run's "auto" builds a model's generated dynamics only where that run repays the build
(:mod:`ctc.engines.dynamics_writer.choice`: the two-link arm after ~60 000 steps), so each case of a sweep
alone would never build it. A sweep whose cases share one plant model and one controller model (its axes
change no dynamics: gains, noise, limits, delays, the trajectory) weighs the one build against the steps of
all its cases, and its cases' "auto" takes the generated code when that repays it, by the model's figures
(:func:`ctc.engines.kernel.build_repaid` with ``if_built=False``: unlike a run's "auto", not by whether
this machine has the library built, so a sweep resumed on another machine, a worker of a cluster and a
replay of a case choose as the sweep did). A sweep whose axes change a model (a payload, a link's mass)
would build a library per case: its "auto" stays the kernel. Each row of the table names the engine that
ran it (column ``engine``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from ctc.sweeps.prepare import PreparedCase

__all__ = ["KERNEL_ONLY", "AutoRule", "auto_rule"]


class AutoRule(NamedTuple):
    """How the cases' engine "auto" chooses.

    Attributes:
        generated: "auto" may take generated dynamics (the cases share one plant and one controller model, and
            all their steps repay its build).
        steps: the steps "auto" weighs the build against: the first case's times the number of cases (None:
            each case's own).
    """

    generated: bool
    steps: int | None


#: The rule of a sweep whose cases do not share one model: "auto" is the kernel (or the Python loop).
KERNEL_ONLY = AutoRule(False, None)


def auto_rule(cases: int, checked: Sequence[PreparedCase]) -> AutoRule:
    """The rule for a sweep of ``cases`` cases from the cases built to check it (every axis value's, at least one).

    The cases share one model when every checked case runs on the very plant and controller model objects of
    the first (the sweep's memo gives one object per set of model numbers); generated code when they do and
    the first case's steps times ``cases`` repay the build, by the models' figures.
    """
    if not checked or len({case.batch[:2] for case in checked}) != 1:
        return KERNEL_ONLY
    from ctc.engines.kernel import build_repaid

    first = checked[0].inp
    steps = first.n_steps * cases
    if not build_repaid(first.controller, first.plant, steps, if_built=False):
        return KERNEL_ONLY
    return AutoRule(True, steps)
