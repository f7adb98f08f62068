"""The floating-point operations of one call of each generated function, counted on the C it is written as.

:func:`operation_count` counts, in each function's body (:func:`ctc.engines.dynamics_writer.writer.function_bodies`),
the binary operations ``+ - * /`` and the calls of ``sqrt`` (one floating-point operation each; a
negation is no operation: the compiler folds it into a subtraction or a constant), and apart the
calls of ``sin``/``cos`` on a joint angle (one ``sincos`` call per pair). Only the lines whose value is
read are counted: a temporary nothing reads (the RNEA's force on the base, of no joint's torque) is
left out, as the compiler leaves it out. The expressions' one written form (see
:mod:`ctc.engines.dynamics_writer.algebra`) makes the count exact: every binary operation is
``a op b`` with one blank either side, a negative constant or a negation has none.
"""

from __future__ import annotations

import re

import pinocchio as pin

from ctc.engines.dynamics_writer.algebra import live
from ctc.engines.dynamics_writer.writer import FUNCTIONS, function_bodies

__all__ = ["count_lines", "operation_count"]

_BINARY = re.compile(r" [-+*/] ")


def count_lines(lines: list[str]) -> tuple[int, int]:
    """(floating-point operations, sin/cos pairs) written in ``lines``, dead or alive."""
    text = "\n".join(lines)
    flops = len(_BINARY.findall(text)) + text.count("sqrt(")
    return flops, text.count("sin(")


def operation_count(model: pin.Model) -> dict[str, int]:
    """The floating-point operations of one ``ctc_rnea`` and one ``ctc_forward`` call of this model's C.

    Returns:
        ``{"ctc_rnea": flops, "ctc_forward": flops, "ctc_rnea_sincos": calls, "ctc_forward_sincos": calls}``:
        the additions, subtractions, multiplications, divisions and square roots of one call, and apart
        its ``sincos`` calls (one per revolute joint; a continuous joint's (cos θ, sin θ) is an input).

    Raises:
        KernelUnavailable: the model cannot be written as C (see :func:`ctc.engines.dynamics_writer.c_source`).
    """
    out: dict[str, int] = {}
    bodies = function_bodies(model)
    for name in FUNCTIONS:  # ctc_forward_lanes, where written, is ctc_forward's operations in each lane
        flops, trig = count_lines(live(bodies[name]))
        out[name], out[f"{name}_sincos"] = flops, trig
    return out
