"""A :class:`~ctc.symbolic.derive.Derivation` as code: a Python module on NumPy, a C header and source.

Each function's entries share their common subexpressions (``sympy.cse``); numbers are
written as the nearest double (``repr``), so the Python and the C code evaluate the same
expression tree with the same constants.

Python (:func:`to_python`), every function batched over leading axes (NumPy broadcasting)::

    M(q) -> (..., n, n)          C(q, v) -> (..., n, n)      G(q) -> (..., n)
    Y(q, v, a) -> (..., n, 10 n) tau(q, v, a) -> (..., n)    Y_base(q, v, a) -> (..., n, nb)
    kinetic(q, v) -> (...)       potential(q) -> (...)       base_parameters(phi) -> (..., nb)

q, v, a: shape (..., n) [rad or m, /s, /s²]; a symbolic derivation takes the parameters as a
last argument ``p`` of shape (..., len(PARAMETERS)), default ``P``, the URDF's values.

C (:func:`to_c`), row-major outputs, ``p`` only for a symbolic derivation::

    void <prefix>_M(const double *q, const double *p, double *out);           /* n*n */
    void <prefix>_C(const double *q, const double *v, const double *p, double *out);
    void <prefix>_G(const double *q, const double *p, double *out);           /* n */
    void <prefix>_Y(const double *q, const double *v, const double *a, const double *p, double *out);
    void <prefix>_tau(const double *q, const double *v, const double *a, const double *p, double *out);
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.numpy import NumPyPrinter

if TYPE_CHECKING:
    from ctc.symbolic.derive import Derivation


#: What the generated Python module defines (its docstring).
PYTHON_API = """Functions, batched over leading axes (NumPy broadcasting); q, v, a: shape (..., DOF):

    M(q) -> (..., n, n)          C(q, v) -> (..., n, n)      G(q) -> (..., n)
    Y(q, v, a) -> (..., n, 10 n) tau(q, v, a) -> (..., n)    Y_base(q, v, a) -> (..., n, nb)
    kinetic(q, v) -> (...)       potential(q) -> (...)       base_parameters(phi) -> (..., nb)

With PARAMETERS, every function but base_parameters takes them as a last argument p of
shape (..., len(PARAMETERS)), default P (the URDF's values)."""


class _PythonPrinter(NumPyPrinter):
    """NumPy code with doubles written exactly."""

    def _print_Float(self, expr: sp.Float) -> str:  # noqa: N802 (sympy's printer protocol)
        return repr(float(expr))


class _CPrinter(C99CodePrinter):
    """C99 code with doubles written exactly and small integer powers as products."""

    def _print_Float(self, expr: sp.Float) -> str:  # noqa: N802 (sympy's printer protocol)
        return repr(float(expr))

    def _print_Pow(self, expr: sp.Pow) -> str:  # noqa: N802 (sympy's printer protocol)
        base, exp = expr.as_base_exp()
        if exp.is_Integer and 2 <= int(exp) <= 4:
            factor = self.parenthesize(base, 60)
            return "(" + "*".join([factor] * int(exp)) + ")"
        return str(super()._print_Pow(expr))


@dataclass(frozen=True)
class Function:
    """One generated function.

    Attributes:
        name: its name ("M", "C" ...).
        args: the state arguments ("q", "v", "a"), in order.
        shape: the output's shape per state (() for a scalar).
        entries: (flat index, expression) of every entry, zeros included.
        doc: one line for its docstring or comment.
    """

    name: str
    args: tuple[str, ...]
    shape: tuple[int, ...]
    entries: tuple[tuple[int, sp.Expr], ...]
    doc: str


def functions(d: Derivation) -> list[Function]:
    """The functions both outputs define, with their entries as double-precision expressions."""
    n, p = d.n, len(d.standard)

    def flat(matrix: sp.ImmutableMatrix) -> tuple[tuple[int, sp.Expr], ...]:
        return tuple((i, _doubles(x)) for i, x in enumerate(matrix))

    tau = d.tau
    return [
        Function("M", ("q",), (n, n), flat(d.M), "M(q), the inertia matrix [kg m²]"),
        Function("C", ("q", "v"), (n, n), flat(d.C), "C(q, v), the Coriolis matrix (Christoffel symbols of M)"),
        Function("G", ("q",), (n,), flat(d.G), "G(q), the gravity torques [N m]"),
        Function("Y", ("q", "v", "a"), (n, p), flat(d.Y), "Y(q, v, a), the regressor: tau = Y phi"),
        Function("tau", ("q", "v", "a"), (n,), flat(tau), "tau = M(q) a + C(q, v) v + G(q) [N m]"),
        Function("kinetic", ("q", "v"), (), ((0, _doubles(d.kinetic)),), "kinetic energy T(q, v) [J]"),
        Function("potential", ("q",), (), ((0, _doubles(d.potential)),), "potential energy U(q) [J]"),
    ]


def _doubles(expr: sp.Expr) -> sp.Expr:
    """Non-integer rationals as the nearest double (so Python and C read the same constants)."""
    return expr.xreplace({r: sp.Float(r, 17) for r in expr.atoms(sp.Rational) if not r.is_Integer})


def _state_symbols(d: Derivation) -> dict[str, tuple[sp.Symbol, ...]]:
    return {"q": d.q, "v": d.v, "a": d.a}


def _cse(f: Function) -> tuple[list[tuple[sp.Symbol, sp.Expr]], list[sp.Expr]]:
    exprs = [e for _, e in f.entries]
    return sp.cse(exprs, symbols=sp.numbered_symbols("x"), order="none")


def _used(replacements: list[tuple[sp.Symbol, sp.Expr]], reduced: list[sp.Expr]) -> set[sp.Symbol]:
    used: set[sp.Symbol] = set()
    for _, e in replacements:
        used |= e.free_symbols
    for e in reduced:
        used |= e.free_symbols
    return used


def _header_doc(d: Derivation) -> list[str]:
    kind = "the URDF's numbers" if d.numeric else f"{d.symbols} symbols"
    return [
        f"Dynamics of {d.robot} ({d.n} DOF: {', '.join(d.dof_names)}), {kind}; derived by ctc derive. Do not edit.",
        "tau = M(q) a + C(q, v) v + G(q) = Y(q, v, a) phi; C from the Christoffel symbols of M.",
    ]


# ---------------------------------------------------------------- Python


def to_python(d: Derivation) -> str:
    """An importable module (see the module docstring for the functions and shapes)."""
    printer = _PythonPrinter({"fully_qualified_modules": True})
    symbolic = bool(d.parameters)
    lines = ['"""' + "\n".join(_header_doc(d)), "", PYTHON_API, '"""', ""]
    lines += ["import numpy", "", f"DOF = {d.n}", f"JOINTS = {tuple(d.dof_names)!r}"]
    lines += [f"PARAMETERS = {tuple(s.name for s in d.parameters)!r}"]
    lines += [f"P = numpy.array({[float(x) for x in d.values]!r}, dtype=float)  # the URDF's values"]
    lines += [f"STANDARD = {tuple(s.name for s in d.standard)!r}  # Y's columns, Pinocchio's order"]
    lines += [f"PHI = numpy.array({[float(x) for x in d.standard_values]!r}, dtype=float)  # their URDF values"]
    lines += [f"BASE = {tuple(str(x) for x in d.base.expressions)!r}  # the base parameters in STANDARD"]
    lines += [f"BASE_COLUMNS = {tuple(d.base.independent)!r}"]
    k = d.base_matrix().tolist()
    lines += [
        f"K = numpy.array({k!r}, dtype=float).reshape({d.base.count}, {len(d.standard)})",
        "# beta = K phi, the base parameters (K at the URDF's values)",
        "",
    ]
    lines += _python_helpers(d.n, symbolic)
    for f in functions(d):
        lines += _python_function(d, f, printer, symbolic)
    lines += _python_extras(symbolic)
    return "\n".join(lines) + "\n"


def _python_helpers(n: int, symbolic: bool) -> list[str]:
    return [
        "",
        "def _state(x, name):",
        "    arr = numpy.asarray(x, dtype=float)",
        f"    if arr.ndim == 0 or arr.shape[-1] != {n}:",
        f'        raise ValueError(f"{{name}}: expected shape (..., {n}), got {{arr.shape}}")',
        "    return arr",
        "",
    ] + (
        [
            "",
            "def _parameters(p):",
            "    arr = P if p is None else numpy.asarray(p, dtype=float)",
            "    if arr.ndim == 0 or arr.shape[-1] != len(PARAMETERS):",
            '        raise ValueError(f"p: expected shape (..., {len(PARAMETERS)}), got {arr.shape}")',
            "    return arr",
            "",
        ]
        if symbolic
        else []
    )


def _python_function(d: Derivation, f: Function, printer: _PythonPrinter, symbolic: bool) -> list[str]:
    replacements, reduced = _cse(f)
    used = _used(replacements, reduced)
    args = ", ".join(f.args) + (", p=None" if symbolic else "")
    shape = ", ".join(str(s) for s in f.shape) + ("," if len(f.shape) == 1 else "")
    out = [
        "",
        f"def {f.name}({args}):",
        f'    """{f.doc}; shape (...{", " if f.shape else ""}{shape.rstrip(",")})."""',
    ]
    for name in f.args:
        out.append(f'    {name} = _state({name}, "{name}")')
    batch = [f"{name}.shape[:-1]" for name in f.args]
    if symbolic:
        out.append("    p = _parameters(p)")
        batch.append("p.shape[:-1]")
    for name in f.args:
        for i, s in enumerate(_state_symbols(d)[name]):
            if s in used:
                out.append(f"    {s.name} = {name}[..., {i}]")
    for i, s in enumerate(d.parameters):
        if s in used:
            out.append(f"    {s.name} = p[..., {i}]")
    for sym, e in replacements:
        out.append(f"    {sym} = {printer.doprint(e)}")
    out.append(f"    out = numpy.zeros(numpy.broadcast_shapes({', '.join(batch)}) + ({shape}))")
    for (i, _), e in zip(f.entries, reduced, strict=True):
        if e == 0:
            continue
        index = ", ".join(str(x) for x in _unravel(i, f.shape))
        out.append(f"    out[...{', ' + index if index else ''}] = {printer.doprint(e)}")
    out.append("    return out")
    out.append("")
    return out


def _python_extras(symbolic: bool) -> list[str]:
    p_arg, p_pass = (", p=None", ", p") if symbolic else ("", "")
    return [
        "",
        f"def Y_base(q, v, a{p_arg}):",
        '    """The base columns of Y: tau = Y_base(q, v, a) beta, beta = base_parameters(phi)."""',
        f"    return Y(q, v, a{p_pass})[..., list(BASE_COLUMNS)]",
        "",
        "",
        "def base_parameters(phi=PHI):",
        '    """beta = K phi, the base parameters of standard parameters phi of shape (..., len(STANDARD))."""',
        "    return numpy.asarray(phi, dtype=float) @ K.T",
    ]


def _unravel(i: int, shape: tuple[int, ...]) -> tuple[int, ...]:
    index = []
    for size in reversed(shape):
        index.append(i % size)
        i //= size
    return tuple(reversed(index))


# ---------------------------------------------------------------- C


def c_prefix(d: Derivation) -> str:
    """A C identifier from the robot's name: ``ctc_<name>``."""
    return "ctc_" + re.sub(r"\W", "_", d.robot).lower()


def to_c(d: Derivation, prefix: str | None = None) -> tuple[str, str]:
    """The C header and source (see the module docstring), C99, ``gcc -Wall -Werror`` clean.

    Args:
        d: the derivation.
        prefix: the functions' prefix; default :func:`c_prefix`.

    Returns:
        (header text, source text); the source includes ``"<prefix>.h"``.
    """
    prefix = prefix or c_prefix(d)
    if not re.fullmatch(r"[A-Za-z_]\w*", prefix):
        raise ValueError(f"prefix: expected a C identifier, got {prefix!r}")
    symbolic = bool(d.parameters)
    upper = prefix.upper()
    fs = functions(d)
    head = ["/* " + "\n   ".join(_header_doc(d)) + " */", f"#ifndef {upper}_H", f"#define {upper}_H", ""]
    head += [
        f"#define {upper}_DOF {d.n}",
        f"#define {upper}_NSTANDARD {len(d.standard)}",
        f"#define {upper}_NBASE {d.base.count}",
    ]
    if symbolic:
        head += [
            f"#define {upper}_NPARAM {len(d.parameters)}",
            "",
            f"/* parameters: {' '.join(s.name for s in d.parameters)} */",
        ]
        head.append(f"extern const double {prefix}_P[{len(d.parameters)}]; /* the URDF's values */")
    head.append(
        f"extern const int {prefix}_base_columns[{max(d.base.count, 1)}]; /* Y's columns of the base parameters */"
    )
    head.append("")
    source = ["/* " + "\n   ".join(_header_doc(d)) + " */", "#include <math.h>", f'#include "{prefix}.h"', ""]
    if symbolic:
        source.append(
            f"const double {prefix}_P[{len(d.parameters)}] = {{{', '.join(repr(float(x)) for x in d.values)}}};"
        )
    columns = ", ".join(str(c) for c in d.base.independent) or "-1"
    source += [f"const int {prefix}_base_columns[{max(d.base.count, 1)}] = {{{columns}}};", ""]
    printer = _CPrinter()
    for f in fs:
        signature = _c_signature(prefix, f, symbolic)
        size = 1
        for s in f.shape:
            size *= s
        head.append(f"/* {f.doc}; out: {size} doubles, row-major */")
        head.append(signature + ";")
        source += _c_function(d, f, signature, printer)
    head += ["", f"#endif /* {upper}_H */"]
    return "\n".join(head) + "\n", "\n".join(source) + "\n"


def _c_signature(prefix: str, f: Function, symbolic: bool) -> str:
    args = [f"const double *{name}" for name in f.args] + (["const double *p"] if symbolic else []) + ["double *out"]
    return f"void {prefix}_{f.name}({', '.join(args)})"


def _c_function(d: Derivation, f: Function, signature: str, printer: _CPrinter) -> list[str]:
    replacements, reduced = _cse(f)
    used = _used(replacements, reduced)
    out = [signature + " {"]
    for name in f.args:
        for i, s in enumerate(_state_symbols(d)[name]):
            if s in used:
                out.append(f"    const double {s.name} = {name}[{i}];")
    for i, s in enumerate(d.parameters):
        if s in used:
            out.append(f"    const double {s.name} = p[{i}];")
    for sym, e in replacements:
        out.append(f"    const double {sym} = {printer.doprint(e)};")
    for (i, _), e in zip(f.entries, reduced, strict=True):
        out.append(f"    out[{i}] = {printer.doprint(e)};")
    out += ["}", ""]
    return out
