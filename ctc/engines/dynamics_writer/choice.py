r"""Engine "auto"'s rule: build a model's generated dynamics only where this run repays the build.

A model whose library is already built (in this process or in the cache) costs nothing: "auto" takes
it. Otherwise it is built only when, modelled,

.. math::

    t_{build}(L) \le n_{steps}\,\big(t_{kernel}(n_v) - t_{generated}(F)\big)
    \quad\text{and}\quad L \le L_{auto}

with L the lines of its C, F the floating-point operations of one step (four ``ctc_forward`` calls of
RK4 and one ``ctc_rnea``, :func:`ctc.engines.dynamics_writer.operations.operation_count`) and, fitted
on this machine (2026-12-22, gcc -O2, CPU time of one core; two-link arm, Panda and chains of 2, 7,
12, 20, 30 joints, sampled computed torque, median of 7 interleaved runs of 2 000 steps):

- the build: :math:`t_{build} = 0.042 + 2.58\cdot10^{-4} L + 1.66\cdot10^{-7} L^2` s (gcc on one
  straight-line function grows faster than its length: 89 lines 0.065 s, 1 946 lines 1.2 s,
  5 384 lines 6.2 s);
- the kernel's step (Pinocchio's ABA or CRBA, RNEA): :math:`t_{kernel} = 1.76\,n_v - 1.23` µs;
- the generated step: :math:`t_{generated} = 0.49 + 4.09\cdot10^{-4} F` µs (about 2.4 Gflop/s, and
  the loop's own 0.5 µs).

So the two-link arm (155 lines with its lanes function, 0.10 s to build, 1.7 µs saved a step) repays its
build after about 60 000 steps (60 s at 1 ms), the Panda (1 974 lines, 1.75 s, 6.8 µs) after ~255 000, a
30-joint chain (5 384 lines, no lanes, 6.2 s, 34 µs) after ~184 000: shorter runs run the kernel, without a
note (that is what "auto" means); :func:`ctc.engines.dynamics_writer.compiled` with ``auto=True`` never writes more than
:data:`~ctc.engines.dynamics_writer.library.AUTO_MAX_LINES` lines (about 33 joints, 7.6 s modelled) and
never lets the compiler run longer than :data:`~ctc.engines.dynamics_writer.library.AUTO_COMPILE_TIMEOUT_S`.

Asking costs little: a run too short for any model of its nv (:func:`surely_unpaid`: the least C there
is, the most a step can save) is answered without writing the C (0.3 ms for the two-link arm's 10-s
run); otherwise the C is written and counted once per set of model numbers and process (3 ms for the
two-link arm, 20 ms for the Panda, 0.1 s for a 30-joint chain), in memory, never compiled to answer.
A model's own figures decide; a user who runs many short runs of one model builds it once with engine
"generated", after which "auto" takes the library from the cache.
"""

from __future__ import annotations

from typing import NamedTuple

import pinocchio as pin

from ctc.engines.dynamics_writer.algebra import live
from ctc.engines.dynamics_writer.lanes import LANES_FUNCTION
from ctc.engines.dynamics_writer.operations import count_lines
from ctc.engines.dynamics_writer.writer import FILE_LINES, FUNCTIONS, function_bodies

__all__ = [
    "BUILD_S",
    "FORWARD_CALLS",
    "GENERATED_US",
    "KERNEL_US",
    "LANES_LINE_WEIGHT",
    "LEAST_LINES",
    "BuildChoice",
    "build_choice",
    "build_seconds",
    "choose",
    "step_saving_us",
    "surely_unpaid",
]

#: The build's seconds from the C's lines L: (a, b, c) of a + b L + c L² [s, s/line, s/line²].
BUILD_S = (0.042, 2.58e-4, 1.66e-7)
#: The kernel's step from nv: (a, b) of a + b nv [µs, µs].
KERNEL_US = (-1.23, 1.76)
#: The generated step from its floating-point operations F: (a, b) of a + b F [µs, µs].
GENERATED_US = (0.49, 4.09e-4)
#: The fewest lines of C a model of nv joints has: (a, b) of a + b nv (measured least: 9.3 a joint).
LEAST_LINES = (8, 8)
#: What a line of the lanes function (``ctc_forward_lanes``, compiled twice: AVX2 and baseline) weighs in the
#: build's time against a scalar line, fitted on the files with lanes (the Panda's 1 142 + 832 lines 1.75 s,
#: a 15-joint chain's 2 524 + 1 891 lines 6.8 s, the two-link arm's 89 + 66 lines 0.10 s: all within 2 %).
LANES_LINE_WEIGHT = 1.66
#: ``ctc_forward`` calls per step (the four stages of RK4); ``ctc_rnea`` is called once (sampled control).
FORWARD_CALLS = 4


class BuildChoice(NamedTuple):
    """Whether a run of ``steps`` steps repays building a model's generated dynamics, and the figures behind it.

    Attributes:
        build: whether to build it (the build costs at most what the run saves).
        lines: lines of its C.
        forward_flops: floating-point operations of one ``ctc_forward`` call.
        rnea_flops: floating-point operations of one ``ctc_rnea`` call.
        build_s: the build's modelled time [s].
        saving_us: the time a step saves, modelled [µs] (≤ 0: none).
        steps: the run's steps.
        lanes_lines: lines of the lanes function among ``lines`` (they weigh :data:`LANES_LINE_WEIGHT` in the build).
    """

    build: bool
    lines: int
    forward_flops: int
    rnea_flops: int
    build_s: float
    saving_us: float
    steps: int
    lanes_lines: int = 0


def build_seconds(lines: int) -> float:
    """The modelled build time of C of ``lines`` lines [s] (:data:`BUILD_S`)."""
    a, b, c = BUILD_S
    return a + b * lines + c * lines * lines


def step_saving_us(nv: int, forward_flops: int, rnea_flops: int) -> float:
    """The modelled time a step saves on generated code [µs]: kernel step − generated step (may be ≤ 0)."""
    kernel = KERNEL_US[0] + KERNEL_US[1] * nv
    generated = GENERATED_US[0] + GENERATED_US[1] * (FORWARD_CALLS * forward_flops + rnea_flops)
    return kernel - generated


def choose(lines: int, nv: int, forward_flops: int, rnea_flops: int, steps: int, lanes_lines: int = 0) -> BuildChoice:
    """The rule of the module docstring on given figures: build iff build_s ≤ steps × saving (saving > 0).

    ``lanes_lines`` of the ``lines`` are the lanes function's: each weighs :data:`LANES_LINE_WEIGHT` lines.
    """
    weighted = lines + round((LANES_LINE_WEIGHT - 1.0) * lanes_lines)
    build_s, saving = build_seconds(weighted), step_saving_us(nv, forward_flops, rnea_flops)
    build = saving > 0.0 and build_s <= steps * saving * 1e-6
    return BuildChoice(build, lines, forward_flops, rnea_flops, build_s, saving, steps, lanes_lines)


def surely_unpaid(nv: int, steps: int) -> bool:
    """Whether no model of ``nv`` joints can repay its build in ``steps`` steps, whatever its C (not written).

    The least a model's C can be is :data:`LEAST_LINES` (8 lines a joint and the file's: a point mass on a
    joint axis), the most a step can save the kernel's step less the generated loop's own
    (:data:`GENERATED_US`'s constant, no operation at all).
    """
    least = build_seconds(LEAST_LINES[0] + LEAST_LINES[1] * nv)
    return least > steps * (KERNEL_US[0] + KERNEL_US[1] * nv - GENERATED_US[0]) * 1e-6


def build_choice(model: pin.Model, steps: int, *, max_lines: int | None = None, bound: str = "") -> BuildChoice:
    """:func:`choose` on this model's C (written here, not compiled) for a run of ``steps`` steps.

    Raises:
        KernelUnavailable: the model cannot be written as C, or within ``max_lines`` lines (``bound`` says which).
    """
    bodies = function_bodies(model, max_lines=max_lines, bound=bound)
    flops = {name: count_lines(live(bodies[name]))[0] for name in FUNCTIONS}
    lines = sum(len(body) for body in bodies.values()) + FILE_LINES - 1  # as c_source(model).count("\n")
    lanes = len(bodies.get(LANES_FUNCTION, ()))
    return choose(lines, model.nv, flops["ctc_forward"], flops["ctc_rnea"], steps, lanes)
