r"""The C writer: a model's RNEA and forward dynamics as straight-line C with its numbers as constants.

For a fixed-base tree of revolute, continuous (nq = 2: q = (cos θ, sin θ)) and prismatic joints, no
mimic joint, :func:`c_source` writes two functions, unrolled joint by joint, with the model's
placements, axes, inertias, armature and gravity as literal constants and every product with a
constant 0 or 1 left out (:mod:`ctc.engines.dynamics_writer.algebra`):

- ``ctc_rnea(q, v, a, tau)``: the recursive Newton–Euler algorithm of :func:`pinocchio.rnea`
  (:mod:`ctc.engines.dynamics_writer.rnea`);
- ``ctc_forward(q, v, u, acc)``: :math:`\ddot q = M(q)^{-1} (u - h(q, \dot q))` by the articulated-body
  algorithm of :func:`pinocchio.aba` (:mod:`ctc.engines.dynamics_writer.aba`).

Each is written as a twin on the cos and sin of the revolute joints' angles given, ``ctc_rnea_trig(q, trig, v, a,
tau)`` and ``ctc_forward_trig(q, trig, v, u, acc)`` (cos q[k] at ``trig[2k]``, sin q[k] at ``trig[2k + 1]``), and
the plain function computes them and calls its twin (:func:`_functions`): the kernel computes them once for a
configuration where the law's RNEA and the plant's forward dynamics both run (two ``sincos`` calls of four an
RK4 stage for the two-link arm under continuous control), bit for bit the same.

A file of at most :data:`LANES_MAX_LINES` lines (its two functions) holds a fifth,

- ``ctc_forward_lanes(q, v, u, acc)``: ``ctc_forward`` on :data:`~ctc.engines.dynamics_writer.lanes.LANES`
  cases a call, lane-interleaved, each lane bit for bit ``ctc_forward``'s
  (:mod:`ctc.engines.dynamics_writer.lanes`: the same lines on vectors; 0.32× the CPU time per case on the
  Panda, 0.81× on the two-link arm).

It costs compile time (gcc 12 -O2 here, CPU time, the file without → with it): the two-link arm
0.06 → 0.10 s, the Panda (1 142 lines → 1 974) 0.56 → 1.75 s; chains of alternating axes: 10 joints
(1 564 → 2 725 lines) 0.80 → 3.1 s, 15 joints (2 524 → 4 415) 1.9 → 6.8 s, 20 joints (3 474 → 6 085, over
the bound) would take 2.8 → 11.2 s, 30 joints have 5 384 lines. The bound keeps the lanes' build under
~10 s (a fifth of it is their AVX2 copy, :mod:`ctc.engines.dynamics_writer.lanes`). The bound of lines a
caller gives (``max_lines``) is the whole file's: a model whose file fits it without ``ctc_forward_lanes``
but not with it is written without it, as before.

Conventions are Pinocchio's (:mod:`ctc.engines.dynamics_writer.joints`). ``model.armature`` is in each
function, as in Pinocchio's RNEA and ABA; ``model.rotorInertia`` is in none (Pinocchio ignores it there).

Every constant written is a finite number: a model with a number that is not (a placement, inertia,
armature or gravity; named by joint), or whose constants overflow when folded, is refused, never
written as ``inf`` or ``nan``. The C grows as nv (each function is linear in the joints): the two
functions' file has 99 lines for the two-link arm, 1 152 for the Panda (7 joints), 5 394 for a 30-joint
chain of alternating axes, 10 of them the plain functions around their trig twins (the old writer's M by n
RNEA passes grew as nv²: 104, 1 305, 14 598; the compile times here were measured before the twins);
``max_lines`` stops the writer at a bound instead of writing past it. ``ctc_forward`` has no dead
temporary (the unread ones are left out).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pinocchio as pin

from ctc.engines.dynamics_writer.aba import aba
from ctc.engines.dynamics_writer.algebra import Code, TooLong, Vec, lit, live
from ctc.engines.dynamics_writer.joints import KINDS, JointKind, joint_kind, joints
from ctc.engines.dynamics_writer.lanes import LANES_FUNCTION, lanes_function
from ctc.engines.dynamics_writer.rnea import rnea
from ctc.exceptions import KernelUnavailable

__all__ = [
    "FUNCTIONS",
    "LANES_MAX_LINES",
    "TRIG_FUNCTIONS",
    "JointKind",
    "c_file",
    "c_source",
    "check_writable",
    "function_bodies",
    "joint_kind",
    "non_finite",
    "trig_coordinates",
    "unsupported_joint",
]

#: The functions of every file, in order.
FUNCTIONS = ("ctc_rnea", "ctc_forward")
#: Each of :data:`FUNCTIONS` taking the cos and sin of the revolute joints' angles as an input (see :func:`c_file`).
TRIG_FUNCTIONS = ("ctc_rnea_trig", "ctc_forward_trig")
#: The file's lines around the two functions' bodies (its list of lines; ``c_source(m).count("\n")`` is one fewer).
FILE_LINES = 19
#: The most lines of the scalar file (its two functions) that also gets ``ctc_forward_lanes``.
LANES_MAX_LINES = 3_000


def unsupported_joint(model: pin.Model) -> tuple[str, str] | None:
    """The first joint the generator cannot write and why, as (joint name, reason); None when it writes them all."""
    for i in range(1, model.njoints):
        if joint_kind(model, i) is None:
            short = model.joints[i].shortname().removeprefix("JointModel")
            what = "mimic" if "Mimic" in short else short
            return model.names[i], (
                f"joint {model.names[i]!r} is a {what} joint (revolute, continuous and prismatic joints only)"
            )
    return None


def non_finite(model: pin.Model) -> tuple[str, str] | None:
    """The first joint with a number that is not finite, and which (joint name, what); None when all are finite.

    Checked: each joint's placement in its parent, its body's inertia (mass, centre of mass, rotational
    inertia), its armature; gravity (named "gravity").
    """
    if not np.all(np.isfinite(model.gravity.linear)):
        return "gravity", f"gravity {np.asarray(model.gravity.linear).tolist()}"
    for i in range(1, model.njoints):
        inertia, iv, nv_i = model.inertias[i], model.joints[i].idx_v, model.joints[i].nv
        parts = {
            "placement": model.jointPlacements[i].homogeneous,
            "inertia": inertia.toDynamicParameters(),
            "armature": np.asarray(model.armature)[iv : iv + nv_i],
        }
        for what, x in parts.items():
            if not np.all(np.isfinite(x)):
                return model.names[i], f"{what} {np.asarray(x).ravel().tolist()}"
    return None


def check_writable(model: pin.Model) -> None:
    """Raise unless the generator writes this model: its joints and the finiteness of its numbers.

    Raises:
        KernelUnavailable: a joint the generator does not write (see :func:`unsupported_joint`) or a
            number that is not finite (:func:`non_finite`); the joint named.
    """
    bad = unsupported_joint(model)
    if bad is not None:
        raise KernelUnavailable(f"generated dynamics: {bad[1]}", joint=bad[0])
    wrong = non_finite(model)
    if wrong is not None:
        where = "the model's" if wrong[0] == "gravity" else f"joint {wrong[0]!r}'s"
        raise KernelUnavailable(
            f"generated dynamics: {where} {wrong[1]} is not finite: not written as C",
            joint=None if wrong[0] == "gravity" else wrong[0],
        )


def c_source(model: pin.Model, *, max_lines: int | None = None, bound: str = "") -> str:
    """The C file: ``ctc_rnea(q, v, a, tau)``, ``ctc_forward(q, v, u, acc)`` (and ``ctc_forward_lanes``) for this model.

    ``q`` has nq entries, ``v``, ``a``, ``tau``, ``u`` and ``acc`` nv; the functions are pure (no state, no
    allocation), so the kernel's threads may call them at once.

    Args:
        model: the model to write.
        max_lines: the most lines of C to write (None: no bound); the writer stops once past it.
        bound: what the bound is, for the message (e.g. "the bound of generated code (15000)").

    Raises:
        KernelUnavailable: the model has a joint the generator does not write (see :func:`unsupported_joint`),
            a number that is not finite (:func:`non_finite`; the joint named) or constants that overflow, or
            its C is longer than ``max_lines``.
    """
    return c_file(function_bodies(model, max_lines=max_lines, bound=bound))


def c_file(bodies: dict[str, list[str]]) -> str:
    """The C file of these functions' bodies (:func:`function_bodies`'s); it defines the functions named by its keys."""
    return "\n".join(_functions(bodies))


def function_bodies(model: pin.Model, *, max_lines: int | None = None, bound: str = "") -> dict[str, list[str]]:
    r"""Each function's body, its lines by name (:data:`FUNCTIONS`), as :func:`c_source` writes them.

    With ``ctc_forward_lanes`` when the file has it (see the module docstring): its lines are all the file
    holds for it (its vector types, helpers, the function and a blank line), so the file's lines are always
    these lists' and :data:`FILE_LINES`' (``c_source(m).count("\n")`` is one fewer).

    Args:
        model: the model to write.
        max_lines: the most lines of the whole file (None: no bound), as :func:`c_source`.
        bound: what the bound is, for the message.

    Raises:
        KernelUnavailable: as :func:`c_source`.
    """
    check_writable(model)
    limit = math.inf if max_lines is None else max_lines
    try:
        bodies = _bodies(model, limit)
    except TooLong:
        bodies = None
    size = math.inf if bodies is None else sum(len(b) for b in bodies.values()) + FILE_LINES  # the file's list of lines
    if bodies is None or size > limit:
        tail = f", {bound}" if bound else ""
        raise KernelUnavailable(
            f"generated dynamics: the model's C (nv = {model.nv}) is longer than {max_lines} lines{tail}"
        )
    if size - 1 <= LANES_MAX_LINES:
        part = lanes_function(bodies["ctc_forward"])
        if size + len(part) <= limit:  # a model that fits without its lanes is written without them
            bodies[LANES_FUNCTION] = part
    return bodies


def _bodies(model: pin.Model, limit: float) -> dict[str, list[str]]:
    """Each function's body (raises TooLong once the two pass ``limit`` lines)."""
    nv = model.nv
    gravity: Vec = [float(g) for g in model.gravity.linear]
    code = Code(limit)
    tau = rnea(joints(model, code), code, [f"v[{k}]" for k in range(nv)], [f"a[{k}]" for k in range(nv)], gravity)
    body = [*code.lines, *(f"  tau[{k}] = {lit(t)};" for k, t in enumerate(tau))]
    fwd = Code(limit - len(body))
    acc = aba(joints(model, fwd, snap=True), fwd, [f"u[{k}]" for k in range(nv)], gravity)
    forward = live([*fwd.lines, *(f"  acc[{k}] = {lit(x)};" for k, x in enumerate(acc))])  # no dead temporaries
    return {"ctc_rnea": body, "ctc_forward": forward}


#: A revolute joint's cos or sin of its angle in a body: ``cos(q[k])``, ``sin(q[k])``.
_TRIG_CALL = re.compile(r"\b(cos|sin)\(q\[(\d+)\]\)")


def trig_coordinates(model: pin.Model) -> tuple[int, ...]:
    """The entries k of q whose cos and sin the ``*_trig`` functions read (the revolute joints' angles), in order."""
    return tuple(
        model.joints[i].idx_q
        for i in range(1, model.njoints)
        if KINDS.get(model.joints[i].shortname().removeprefix("JointModel")) == "R"
    )


def _trig_body(body: list[str]) -> tuple[list[str], str]:
    """The body reading ``trig[2k]`` = cos q[k], ``trig[2k + 1]`` = sin q[k], and the plain function's trig array."""
    used: set[int] = set()

    def read(match: re.Match[str]) -> str:
        k = int(match[2])
        used.add(k)
        return f"trig[{2 * k + (match[1] == 'sin')}]"

    lines = [_TRIG_CALL.sub(read, line) for line in body]
    size = 2 * (max(used) + 1) if used else 1
    entries = [f"{'cos' if j % 2 == 0 else 'sin'}(q[{j // 2}])" if j // 2 in used else "0.0" for j in range(size)]
    return lines, f"  const double trig[{size}] = {{{', '.join(entries)}}};"


def _functions(bodies: dict[str, list[str]]) -> list[str]:
    """The file's lines: each function on the trig of q (``ctc_rnea_trig``, ``ctc_forward_trig``), then itself.

    ``ctc_rnea(q, v, a, tau)`` computes the cos and sin of each revolute joint's angle (gcc makes each pair one
    ``sincos`` call) and calls ``ctc_rnea_trig(q, trig, v, a, tau)``, the same body with those values read
    from ``trig`` (cos q[k] at ``trig[2k]``, sin q[k] at ``trig[2k + 1]``); so ``ctc_forward``. Given the libm
    values, each ``*_trig`` function is bit for bit the plain one: the kernel computes the trig once for a
    configuration the law's RNEA and the plant's forward dynamics share.
    """
    out = [
        "/* Generated by ctc.engines.dynamics_writer: RNEA and forward dynamics (ABA) of one model (do not edit). */",
        "#include <math.h>",
        "",
    ]
    for name, (x, y, z) in zip(FUNCTIONS, (("v", "a", "tau"), ("v", "u", "acc")), strict=True):
        lines, trig = _trig_body(bodies[name])
        out += [
            f"void {name}_trig(const double* q, const double* trig, const double* {x}, const double* {y}, "
            f"double* {z}) {{",
            *lines,
            "}",
            "",
            f"void {name}(const double* q, const double* {x}, const double* {y}, double* {z}) {{",
            trig,
            f"  {name}_trig(q, trig, {x}, {y}, {z});",
            "}",
            "",
        ]
    return [*out, *bodies.get(LANES_FUNCTION, [])]
