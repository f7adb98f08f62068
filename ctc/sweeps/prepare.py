"""A case ready to run: its engine input, built by the one assembly of a run on a memo the cases share.

A case's spec becomes its objects by :func:`ctc.runs.run.build_run` and its engine input by
:func:`ctc.assembly.assemble`, exactly as one run's, with a :class:`~ctc.memo.Memo` that keeps what cases
share (the robot, the plant's and the controller's models, the trajectory, the desired grid, the plant's
terms): cases that differ only in gains, friction, noise or limits then run on one plant model and one
controller model, in one kernel batch. Every shared object is a pure function of its key, so a case's
input — and its record — is the same whichever cases it was built with (tests compare it with a run's).
"""

from __future__ import annotations

from typing import NamedTuple

from ctc.engines.contract import LoopInput
from ctc.gains import Gains
from ctc.memo import Memo
from ctc.names import EngineName
from ctc.runs.run import build_run
from ctc.spec.run_spec import RunSpec

__all__ = ["PreparedCase", "prepare"]


class PreparedCase(NamedTuple):
    """A case ready to run.

    Attributes:
        inp: the closed-loop input (its plant and controller models shared with the cases of its batch).
        engine: "kernel", "generated" or "python" (the engine ``ctc.simulate`` would choose for it, except
            that "auto" takes generated code only by the sweep's rule: :mod:`ctc.sweeps.engine`).
        gains: the controller's K_p, K_d (the error bound's), or None for a controller without them.
        torque_limit: True when the plant clamps the applied torque (the saturated share is defined).
        batch: what cases share to run in one batch: the ids of the plant's and the controller's models, the engine.
    """

    inp: LoopInput
    engine: EngineName
    gains: Gains | None
    torque_limit: bool
    batch: tuple[int, int, str]


def prepare(spec: RunSpec, memo: Memo, auto: tuple[bool, int | None] = (False, None)) -> PreparedCase:
    """The input of one case, as :func:`~ctc.runs.run.build_run` and ``Run.simulate`` would make it.

    ``auto``: how engine "auto" chooses, (may take generated code, the steps it weighs a build against)
    (:class:`ctc.sweeps.engine.AutoRule`; default: never generated code).

    Raises:
        CtcError: what building or simulating the case's run would raise before it runs (an invalid
            value, a control period that is not a multiple of the step, a missing link ...).
    """
    run = build_run(spec, memo)
    asm = run.assemble(memo=memo, auto_generated=auto[0], auto_steps=auto[1])
    gains = getattr(run.controller, "gains", None)
    batch = (id(asm.inp.plant), id(run.controller.robot.model), asm.engine)
    return PreparedCase(
        asm.inp, asm.engine, gains if isinstance(gains, Gains) else None, run.plant.torque_limit is not None, batch
    )
