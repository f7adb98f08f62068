r"""``ctc derive``: a robot's M(q), C(q, q̇), G(q) and regressor Y in closed form, from its URDF.

:func:`derive` is the entry point; it returns a :class:`Derivation` (the sympy matrices, the
symbols, the base parameters) whose methods write it for reading (Markdown, LaTeX) or as code
(a Python module on NumPy, a C header and source)::

    from ctc.robot import load_robot
    from ctc.symbolic.derive import derive

    d = derive(load_robot("two_link"))  # Table 1's symbols: M, C, G equal the paper's Sec. 4
    d.M[0, 0]  # I1 + I2 + lc1**2*m1 + m2*(l1**2 + 2*l1*lc2*cos(q2) + lc2**2)

The pipeline, one module each: :mod:`~ctc.symbolic.kinematics` (the URDF's tree, exact;
body velocities), :mod:`~ctc.symbolic.dynamics` (T, U, M = ∂²T/∂q̇², Christoffel C,
G = ∂U/∂q, Y = ∂τ/∂Φ), :mod:`~ctc.symbolic.base_parameters` (grouping, rank),
:mod:`~ctc.symbolic.model` (the result, and sympy in the paper's shape through
:mod:`~ctc.symbolic.expressions`), :mod:`~ctc.symbolic.render` and :mod:`~ctc.symbolic.codegen`
(formats). All arithmetic is exact, in the canonical form of
:mod:`~ctc.symbolic.trigpoly`: no ``simplify``.

Limits, measured on a shared 2-core machine under load (sympy 1.14 without gmpy2; seconds; a
quiet machine takes about half): ``derive`` with symbolic parameters (``--numeric`` costs the
same, it substitutes at the end), then each output.

=========================================  ===  ======  ======  =====  ========
robot                                      DOF  derive  Python  C      Markdown
=========================================  ===  ======  ======  =====  ========
the paper's arm, Table 1's symbols         2    0.06    0.01    0.01   0.02
generic chain (random axes and rpy)        3    0.2     0.2     0.1    0.2
generic chain                              4    2–4     1–2     1      2–3
generic chain, revolute/prismatic          4    0.3     0.2     0.05   0.3
generic chain                              5    36–48   8–13    8–12   13
generic chain, 4 revolute + 1 prismatic    5    12      5       4      9
UR5 (``load_robot("ur5")``)                6    1.5–3   1       1      5
generic chain                              6    330     55      47     104
Panda, fingers locked                      7    96      25–35   25–33  99
=========================================  ===  ======  ======  =====  ========

So: chains of up to 4 joints take seconds whatever their geometry; industrial 6-DOF arms
(axes parallel or perpendicular, exact rotations) a few seconds; a generic 6-joint chain and
the 7-DOF Panda need ``timeout`` of 600 s. A generic chain multiplies the number of Fourier
modes by about 5 per joint. ``timeout`` (default 60 s) stops a derivation that swells with
:class:`~ctc.exceptions.DerivationTimeout`, which names the DOF count and the stage reached.
The outputs are written from the exact form in time linear in its size (no ``sympy.cse``, no
sympy printing); only :attr:`Derivation.M` & co., the sympy matrices, cost more on large
models (they are built on first use).
"""

from __future__ import annotations

import contextlib
import os
import re
import time
import types
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np
import sympy as sp
from sympy.polys.domains import QQ

from ctc.atomic import write_atomic
from ctc.exceptions import CtcError, InvalidConfig
from ctc.robot import Robot
from ctc.symbolic import deadline
from ctc.symbolic.base_parameters import base_parameters
from ctc.symbolic.codegen import to_c, to_python
from ctc.symbolic.dynamics import Symbols, derive_tree, index, map_dynamics
from ctc.symbolic.expressions import compose, substitute
from ctc.symbolic.kinematics import SNAP, KinematicTree, exact, kinematic_tree
from ctc.symbolic.model import DerivedModel
from ctc.symbolic.paper import PAPER_INERTIAL, PAPER_SYMBOLS, paper_standard_parameters, paper_tree, paper_values
from ctc.symbolic.render import to_latex, to_markdown

#: The sets of symbols a derivation can be written in.
SYMBOL_SETS = ("standard", "paper")
#: Default time limit of :func:`derive` [s].
DEFAULT_TIMEOUT = 60.0
#: The output formats of ``ctc derive`` and the suffix of their files.
FORMATS = {"markdown": ".md", "latex": ".tex", "python": ".py", "c": ".c"}

SymbolSet = Literal["standard", "paper"]


@dataclass(frozen=True)
class Derivation(DerivedModel):
    """A robot's dynamics in closed form (:class:`~ctc.symbolic.model.DerivedModel`), with its outputs.

    :meth:`to_markdown`, :meth:`to_latex` for reading, :meth:`to_python`, :meth:`to_c` as code,
    :meth:`module` the Python code executed.
    """

    def to_markdown(self) -> str:
        """The equations for reading, as Markdown with LaTeX math (``$$ … $$``)."""
        return to_markdown(self)

    def to_latex(self) -> str:
        """The equations as a LaTeX document body (``align*`` blocks)."""
        return to_latex(self)

    def to_python(self) -> str:
        """An importable Python module: ``M(q)``, ``C(q, v)``, ``G(q)``, ``Y(q, v, a)`` on NumPy, batched.

        See :mod:`ctc.symbolic.codegen` for the signatures.
        """
        return to_python(self)

    def to_c(self, prefix: str | None = None) -> tuple[str, str]:
        """A C99 header and source with the same functions (``gcc -Wall -Werror`` clean).

        See :mod:`ctc.symbolic.codegen` for the signatures.
        """
        return to_c(self, prefix)

    @cached_property
    def _module(self) -> types.ModuleType:
        mod = types.ModuleType(f"ctc_derived_{self.robot}")
        exec(compile(self.to_python(), mod.__name__, "exec"), mod.__dict__)  # our own generated code
        return mod

    def module(self) -> types.ModuleType:
        """The module of :meth:`to_python`, executed (once) and returned."""
        return self._module

    def text(self, fmt: str) -> str:
        """One output as one text (for printing): the C is its header then its source, one translation unit.

        Args:
            fmt: one of :data:`FORMATS` ("markdown", "latex", "python", "c").

        Raises:
            InvalidConfig: an unknown format (the valid ones named).
        """
        check_format(fmt)
        if fmt == "c":
            header, source = self.to_c()
            return header + "\n" + source
        return {"markdown": self.to_markdown, "latex": self.to_latex, "python": self.to_python}[fmt]()

    def write(self, fmt: str, out: str | os.PathLike, *, inputs: Sequence[str | os.PathLike] = ()) -> list[Path]:
        """Write one output to ``out``; "c" writes ``out`` (the source, ``.c``) and the header beside it (``.h``).

        For "c" the functions' prefix is the file's stem (``arm.c`` defines ``arm_M`` …). Each file is
        written atomically (a failure leaves the old file, or none), after every target is checked.

        Args:
            fmt: one of :data:`FORMATS`.
            out: the file to write.
            inputs: files that must not be overwritten (the URDF derived from, the run spec read).

        Returns:
            the files written.

        Raises:
            InvalidConfig: an unknown format, a C file name that is not a C identifier, or a target that
                is one of ``inputs``, a folder or not a regular file.
            CtcError: a target cannot be written (the reason named).
        """
        check_format(fmt)
        path = Path(out)
        if fmt != "c":
            files = {path: self.text(fmt)}
        else:
            if not re.fullmatch(r"[A-Za-z_]\w*", path.stem):
                raise InvalidConfig(
                    "out",
                    f"the C file's stem becomes the functions' prefix: expected a C identifier, got {path.stem!r}",
                )
            header, source = self.to_c(prefix=path.stem)
            files = {path.with_suffix(".c"): source, path.with_suffix(".h"): header}
        kept = {Path(p).expanduser().resolve() for p in inputs}
        for target in files:
            _check_target(target, kept)
        for target, text in files.items():
            try:
                write_atomic(target, text)
            except OSError as err:
                raise CtcError(f"--out {target}: cannot write it: {err.strerror or err}") from None
        return list(files)


def _check_target(target: Path, inputs: set[Path]) -> None:
    """Refuse writing over an input, a folder or something that is not a regular file (a device, a FIFO)."""
    if target.expanduser().resolve() in inputs:
        raise InvalidConfig("out", f"{target} is an input of the derivation: write the output to another file")
    if target.is_dir():
        raise InvalidConfig("out", f"{target} is a folder: expected a file name")
    if target.exists() and not target.is_file():
        raise InvalidConfig("out", f"{target} is not a regular file")


@contextlib.contextmanager
def within(seconds_left: float | None, dof: int, what: str, limit: float | None = None) -> Iterator[None]:
    """The rest of a derivation's time limit, for what follows it (rendering, writing).

    Args:
        seconds_left: what remains of the limit [s] (≤ 0: already passed, the first check raises); None: no limit.
        dof: degrees of freedom (for the message).
        what: the stage, for the message ("the markdown output").
        limit: the whole limit [s], for the message.
    """
    left = None if seconds_left is None else max(seconds_left, 1e-9)
    with deadline.deadline(left, dof, limit), deadline.stage(what):
        yield


def check_format(fmt: str) -> None:
    """Refuse a format that is not one of :data:`FORMATS` (InvalidConfig naming the valid ones)."""
    if fmt not in FORMATS:
        raise InvalidConfig("format", f"expected one of {', '.join(FORMATS)}, got {fmt!r}", valid=tuple(FORMATS))


def derive(
    robot: Robot,
    *,
    numeric: bool = False,
    symbols: SymbolSet | None = None,
    timeout: float | None = DEFAULT_TIMEOUT,
    snap: float = SNAP,
) -> Derivation:
    """Derive the robot's M, C, G and Y from its URDF, symbolically.

    Args:
        robot: the robot (its URDF file is read; locked joints are folded at their
            reference value, gravity is the model's).
        numeric: substitute the URDF's numbers for the parameters (the output the paper
            prints: numbers where the URDF has them).
        symbols: "standard" (per body m_i, first moments mx_i my_i mz_i, the six inertia
            entries about the joint frame, and g) or "paper" (Table 1's symbols, the
            paper's arm only); default "paper" for ``load_robot("two_link")``, else
            "standard". Ignored when ``numeric``.
        timeout: time limit [s]; None for none.
        snap: rotation entries and axis components of the joint frames within ``snap`` of 0
            or ±1 are taken as exactly that. The default (1e-15) only absorbs the rounding
            of π/2; 1e-9 also takes the UR5's 1.57079632679 as π/2, which shortens its
            expressions by half but moves it ~1e-11 (relative) away from its file and from
            Pinocchio.

    Returns:
        the :class:`Derivation`.

    Raises:
        RobotFileError: the robot has no URDF file, or it does not match the model.
        InvalidConfig: an unknown ``symbols``, "paper" for another robot, a timeout ≤ 0 or a
            snap outside [0, 0.01].
        DerivationTimeout: the derivation took longer than ``timeout``; it names the DOF count.
    """
    kind = symbols if symbols is not None else ("paper" if robot.is_paper_arm else "standard")
    if kind not in SYMBOL_SETS:
        raise InvalidConfig("symbols", f"expected one of {', '.join(SYMBOL_SETS)}, got {kind!r}", valid=SYMBOL_SETS)
    if timeout is not None and not (isinstance(timeout, (int, float)) and timeout > 0):
        raise InvalidConfig("timeout", f"expected a time limit > 0 s or None, got {timeout!r}")
    if not (isinstance(snap, (int, float)) and 0 <= snap <= 0.01):
        raise InvalidConfig("snap", f"expected a tolerance in [0, 0.01], got {snap!r}")
    tree = kinematic_tree(robot, snap)
    paper = kind == "paper" and not numeric
    if paper:
        tree = paper_tree(tree)
    start = time.monotonic()
    with deadline.deadline(timeout, tree.n):
        d = derive_tree_expressions(tree, numeric=numeric, paper=paper)
    return replace(d, seconds=time.monotonic() - start)


def gravity_direction(tree: KinematicTree) -> tuple[tuple[sp.Expr, sp.Expr, sp.Expr], float]:
    """ĝ exact (snapped like rotations) and |g| [m/s²]; ĝ = (0, 0, −1) when g = 0."""
    g = float(np.linalg.norm(tree.gravity))
    unit = tree.gravity / g if g > 0 else np.array([0.0, 0.0, -1.0])
    return tuple(sp.Integer(round(x)) if abs(x - round(x)) <= 1e-15 else exact(x) for x in unit), g


def derive_tree_expressions(tree: KinematicTree, *, numeric: bool, paper: bool) -> Derivation:
    """The :class:`Derivation` of a tree (:func:`derive` without the checks and the time limit)."""
    s = Symbols.for_tree(tree, extra=PAPER_SYMBOLS[:-1] if paper else ())
    g_dir, g = gravity_direction(tree)
    dyn = derive_tree(tree, s, g_dir)
    ring = dyn.ring
    phi_values = tree.inertias.ravel()
    g_index = index(ring, s.g)
    with deadline.stage("the base parameters"):
        state = [index(ring, x) for x in (*s.v, *s.a)]
        state += [index(ring, q) for q, j in zip(s.q, tree.joints, strict=True) if j.kind == "prismatic"]
        constants = None if paper else {g_index: QQ.from_sympy(exact(g))}
        base = base_parameters(dyn.Y, s.phi, state, constants, exact=tree.is_exact)
    parameters: tuple[sp.Symbol, ...]
    values: tuple[float, ...]
    with deadline.stage("the substitution of the parameters"):
        if numeric:
            numbers = {index(ring, p): QQ.from_sympy(exact(x)) for p, x in zip(s.phi, phi_values, strict=True)}
            numbers[g_index] = QQ.from_sympy(exact(g))
            model = map_dynamics(dyn, lambda f: substitute(f, numbers))
            inertial: list[int] = []
            parameters, values = (), ()
        elif paper:
            polys = {index(ring, p): ring.from_expr(e) for p, e in paper_standard_parameters(s.phi).items()}
            model = map_dynamics(dyn, lambda f: compose(f, polys))
            inertial = [index(ring, x) for x in PAPER_INERTIAL]
            parameters, values = PAPER_SYMBOLS, paper_values()
        else:
            model = dyn
            inertial = [index(ring, p) for p in s.phi]
            parameters, values = (*s.phi, s.g), (*map(float, phi_values), g)
    return Derivation(
        robot=tree.name,
        dof_names=tuple(j.name for j in tree.joints),
        joint_kinds=tuple(j.urdf_kind for j in tree.joints),
        numeric=numeric,
        symbol_set="paper" if paper else "standard",
        q=s.q,
        v=s.v,
        a=s.a,
        parameters=tuple(parameters),
        values=tuple(float(x) for x in values),
        standard=s.phi,
        standard_values=tuple(map(float, phi_values)),
        gravity=g,
        base=base,
        model=model,
        inertial=tuple(inertial),
    )
