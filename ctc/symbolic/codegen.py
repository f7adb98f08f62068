r"""A :class:`~ctc.symbolic.model.DerivedModel` as code: a Python module on NumPy, a C header and source.

The code is written from the exact trigonometric polynomials (:attr:`Derivation.model`), not
from sympy expressions: each function computes every cos(k·q), sin(k·q) it needs once (its
table of Fourier modes) and every product of velocities, accelerations and parameters once
(its table of monomials), then each entry as Σ mode · Σ coefficient · monomial. That is the
common-subexpression structure of these expressions, found without ``sympy.cse`` (which
took minutes on a 4-joint chain). Numbers are the nearest doubles (``repr``), and the Python
and the C text of an entry are the same expression evaluated in the same order, so they agree
to the last bits of the sines and cosines.

Python (:func:`to_python`), every function batched over leading axes (NumPy broadcasting)::

    M(q) -> (..., n, n)          C(q, v) -> (..., n, n)      G(q) -> (..., n)
    Y(q, v, a) -> (..., n, 10 n) tau(q, v, a) -> (..., n)    Y_base(q, v, a) -> (..., n, nb)
    kinetic(q, v) -> (...)       potential(q) -> (...)       base_parameters(phi) -> (..., nb)

q, v, a: shape (..., n) [rad or m, /s, /s²]; a symbolic derivation takes its parameters as a
last argument ``p`` of shape (..., len(PARAMETERS)), default ``P``, the URDF's values.

C (:func:`to_c`), row-major outputs; a symbolic derivation has each function twice, with its
parameters (``_p``, ``p`` of length ``<PREFIX>_NPARAM``) and with the URDF's (``<prefix>_P``)::

    void <prefix>_M(const double *q, double *out);                             /* n*n */
    void <prefix>_C(const double *q, const double *v, double *out);            /* n*n */
    void <prefix>_G(const double *q, double *out);                             /* n */
    void <prefix>_Y(const double *q, const double *v, const double *a, double *out);  /* n*10n */
    void <prefix>_tau(const double *q, const double *v, const double *a, double *out); /* n */
    void <prefix>_kinetic(const double *q, const double *v, double *out);      /* 1 */
    void <prefix>_potential(const double *q, double *out);                     /* 1 */
    void <prefix>_M_p(const double *q, const double *p, double *out);          /* ... and so on */
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from ctc.symbolic import deadline
from ctc.symbolic.model import DerivedModel
from ctc.symbolic.trigpoly import TrigPoly

#: What the generated Python module defines (its docstring).
PYTHON_API = """Functions, batched over leading axes (NumPy broadcasting); q, v, a: shape (..., DOF):

    M(q) -> (..., n, n)          C(q, v) -> (..., n, n)      G(q) -> (..., n)
    Y(q, v, a) -> (..., n, 10 n) tau(q, v, a) -> (..., n)    Y_base(q, v, a) -> (..., n, nb)
    kinetic(q, v) -> (...)       potential(q) -> (...)       base_parameters(phi) -> (..., nb)

With PARAMETERS, every function but base_parameters takes them as a last argument p of
shape (..., len(PARAMETERS)), default P (the URDF's values)."""


@dataclass(frozen=True)
class Function:
    """One generated function.

    Attributes:
        name: its name ("M", "C" ...).
        args: the state arguments ("q", "v", "a"), in order.
        shape: the output's shape per state (() for a scalar).
        entries: the entries, row-major, as trigonometric polynomials.
        mirror: flat index -> the flat index it copies (M's lower triangle), written after the others.
        doc: one line for its docstring or comment.
    """

    name: str
    args: tuple[str, ...]
    shape: tuple[int, ...]
    entries: tuple[TrigPoly, ...]
    mirror: dict[int, int]
    doc: str

    @property
    def size(self) -> int:
        """Number of entries."""
        return len(self.entries)


def functions(d: DerivedModel) -> list[Function]:
    """The functions both outputs define."""
    m, n, p = d.model, d.n, len(d.standard)
    flat = lambda rows: tuple(x for row in rows for x in row)  # noqa: E731
    lower = {j * n + k: k * n + j for j in range(n) for k in range(j)}
    return [
        Function("M", ("q",), (n, n), flat(m.M), lower, "M(q), the inertia matrix [kg m^2]"),
        Function("C", ("q", "v"), (n, n), flat(m.C), {}, "C(q, v), the Coriolis matrix (Christoffel symbols of M)"),
        Function("G", ("q",), (n,), tuple(m.G), {}, "G(q), the gravity torques [N m]"),
        Function("Y", ("q", "v", "a"), (n, p), flat(m.Y), {}, "Y(q, v, a), the regressor: tau = Y phi"),
        Function("tau", ("q", "v", "a"), (n,), tuple(m.tau), {}, "tau = M(q) a + C(q, v) v + G(q) [N m]"),
        Function("kinetic", ("q", "v"), (), (m.kinetic,), {}, "kinetic energy T(q, v) [J]"),
        Function("potential", ("q",), (), (m.potential,), {}, "potential energy U(q) [J]"),
    ]


# ---------------------------------------------------------------- the expressions, as text


@dataclass
class _Body:
    """The text of one function: its tables and its entries (same text in Python and C)."""

    loads: list[tuple[str, str, int]]  # (variable, array, index): q1 = q[0]
    modes: list[tuple[str, str, str]]  # (variable, "cos"/"sin", angle)
    monomials: list[tuple[str, str]]  # (variable, product)
    entries: dict[int, str]  # flat index -> expression (non-zero entries only)


def _number(x: object) -> str:
    return repr(float(x))  # type: ignore[arg-type]


def _angle(k: Sequence[int], names: Sequence[str]) -> str:
    parts = []
    for kj, name in zip(k, names, strict=True):
        if kj:
            coef = "" if abs(kj) == 1 else f"{abs(kj)}*"
            parts.append((kj < 0, coef + name))
    text = ("-" if parts[0][0] else "") + parts[0][1]
    for negative, term in parts[1:]:
        text += (" - " if negative else " + ") + term
    return text


def _body(d: DerivedModel, f: Function) -> _Body:
    ring = f.entries[0].ring
    names = [str(s) for s in ring.symbols]
    angles = [s.name for s in d.q]
    modes: dict[tuple[tuple[int, ...], bool], str] = {}
    monomials: dict[tuple[int, ...], str] = {}
    used_gens: set[int] = set()
    used_angles: set[int] = set()

    def monomial(m: tuple[int, ...]) -> str:
        factors = [i for i, e in enumerate(m) for _ in range(e)]
        used_gens.update(factors)
        if len(factors) == 1:
            return names[factors[0]]
        if m not in monomials:
            monomials[m] = f"mon{len(monomials)}"
        return monomials[m]

    def mode(key: tuple[tuple[int, ...], bool]) -> str:
        if key not in modes:
            modes[key] = f"{'sin' if key[1] else 'cos'}{len(modes)}"
            used_angles.update(j for j, kj in enumerate(key[0]) if kj)
        return modes[key]

    def term(coeff: object, m: tuple[int, ...], trig: str) -> tuple[bool, str]:
        factors = [x for x in (monomial(m) if any(m) else "", trig) if x]
        c = float(coeff)  # type: ignore[arg-type]
        if abs(c) == 1.0 and factors:
            return c < 0, "*".join(factors)
        return c < 0, "*".join([_number(abs(c)), *factors])

    entries: dict[int, str] = {}
    for i, entry in enumerate(f.entries):
        if i in f.mirror or not entry:
            continue
        terms = []
        for key, c in sorted(entry.terms.items()):
            deadline.check()  # writing a swollen model's code takes as long as deriving it: within the same limit
            trig = mode(key) if any(key[0]) else ""
            poly = [term(coeff, m, "") for m, coeff in sorted(c.items())]
            if len(poly) == 1 or not trig:
                terms += [term(coeff, m, trig) for m, coeff in sorted(c.items())]
            else:
                terms.append((False, f"{trig}*({_join(poly)})"))
        entries[i] = _join(terms)
    loads = _loads(d, f, used_gens, used_angles, names)
    mode_rows = [(var, "sin" if key[1] else "cos", _angle(key[0], angles)) for key, var in modes.items()]
    mono_rows = [(var, "*".join(names[i] for i, e in enumerate(m) for _ in range(e))) for m, var in monomials.items()]
    return _Body(loads, mode_rows, mono_rows, entries)


def _join(terms: list[tuple[bool, str]]) -> str:
    text = ("-" if terms[0][0] else "") + terms[0][1]
    for negative, t in terms[1:]:
        text += (" - " if negative else " + ") + t
    return text


def _loads(
    d: DerivedModel, f: Function, used_gens: set[int], used_angles: set[int], names: list[str]
) -> list[tuple[str, str, int]]:
    """The state and parameter entries the body reads: (variable, array, index)."""
    used = {names[i] for i in used_gens} | {d.q[j].name for j in used_angles}
    loads = []
    for arg in f.args:
        symbols = {"q": d.q, "v": d.v, "a": d.a}[arg]
        loads += [(s.name, arg, i) for i, s in enumerate(symbols) if s.name in used]
    loads += [(s.name, "p", i) for i, s in enumerate(d.parameters) if s.name in used]
    return loads


def _header_doc(d: DerivedModel) -> list[str]:
    kind = "the URDF's numbers" if d.numeric else f"{d.symbol_set} symbols"
    return [
        f"Dynamics of {d.robot} ({d.n} DOF: {', '.join(d.dof_names)}), {kind}; derived by ctc derive. Do not edit.",
        "tau = M(q) a + C(q, v) v + G(q) = Y(q, v, a) phi; C from the Christoffel symbols of M.",
    ]


def _unravel(i: int, shape: tuple[int, ...]) -> tuple[int, ...]:
    index = []
    for size in reversed(shape):
        index.append(i % size)
        i //= size
    return tuple(reversed(index))


# ---------------------------------------------------------------- Python


def to_python(d: DerivedModel) -> str:
    """An importable module (see the module docstring for the functions and shapes)."""
    symbolic = bool(d.parameters)
    k = d.base_matrix().tolist()
    lines = ['"""' + "\n".join(_header_doc(d)), "", PYTHON_API, '"""', "", "import numpy", ""]
    lines += [
        f"DOF = {d.n}",
        f"JOINTS = {tuple(d.dof_names)!r}",
        f"PARAMETERS = {tuple(s.name for s in d.parameters)!r}",
        f"P = numpy.array({[float(x) for x in d.values]!r}, dtype=float)  # the URDF's values",
        f"STANDARD = {tuple(s.name for s in d.standard)!r}  # Y's columns, Pinocchio's order",
        f"PHI = numpy.array({[float(x) for x in d.standard_values]!r}, dtype=float)  # their URDF values",
        f"BASE = {tuple(str(x) for x in d.base.expressions)!r}  # the base parameters in STANDARD",
        f"BASE_COLUMNS = {tuple(d.base.independent)!r}",
        "# beta = K phi, the base parameters (K at the URDF's values)",
        f"K = numpy.array({k!r}, dtype=float).reshape({d.base.count}, {len(d.standard)})",
        "",
    ]
    lines += _python_helpers(d.n, symbolic)
    for f in functions(d):
        lines += _python_function(d, f, symbolic)
    lines += _python_extras(symbolic)
    return "\n".join(lines) + "\n"


def _python_helpers(n: int, symbolic: bool) -> list[str]:
    lines = [
        "",
        "def _state(x, name):",
        "    arr = numpy.asarray(x, dtype=float)",
        f"    if arr.ndim == 0 or arr.shape[-1] != {n}:",
        f'        raise ValueError(f"{{name}}: expected shape (..., {n}), got {{arr.shape}}")',
        "    return arr",
        "",
    ]
    if symbolic:
        lines += [
            "",
            "def _parameters(p):",
            "    arr = P if p is None else numpy.asarray(p, dtype=float)",
            "    if arr.ndim == 0 or arr.shape[-1] != len(PARAMETERS):",
            '        raise ValueError(f"p: expected shape (..., {len(PARAMETERS)}), got {arr.shape}")',
            "    return arr",
            "",
        ]
    return lines


def _python_function(d: DerivedModel, f: Function, symbolic: bool) -> list[str]:
    body = _body(d, f)
    args = ", ".join(f.args) + (", p=None" if symbolic else "")
    shape = ", ".join(str(s) for s in f.shape)
    out = ["", f"def {f.name}({args}):", f'    """{f.doc}; shape (...{", " + shape if shape else ""})."""']
    out += [f'    {name} = _state({name}, "{name}")' for name in f.args]
    batch = [f"{name}.shape[:-1]" for name in f.args]
    if symbolic:
        out.append("    p = _parameters(p)")
        batch.append("p.shape[:-1]")
    out += [f"    {var} = {array}[..., {i}]" for var, array, i in body.loads]
    out += [f"    {var} = numpy.{fn}({angle})" for var, fn, angle in body.modes]
    out += [f"    {var} = {product}" for var, product in body.monomials]
    trailing = "," if len(f.shape) == 1 else ""
    out.append(f"    out = numpy.zeros(numpy.broadcast_shapes({', '.join(batch)}) + ({shape}{trailing}))")
    for i, text in body.entries.items():
        index = "".join(f", {x}" for x in _unravel(i, f.shape))
        out.append(f"    out[...{index}] = {text}")
    for i, j in f.mirror.items():
        src, dst = "".join(f", {x}" for x in _unravel(j, f.shape)), "".join(f", {x}" for x in _unravel(i, f.shape))
        out.append(f"    out[...{dst}] = out[...{src}]")
    out += ["    return out", ""]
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


# ---------------------------------------------------------------- C


def c_prefix(d: DerivedModel) -> str:
    """A C identifier from the robot's name: ``ctc_<name>``."""
    return "ctc_" + re.sub(r"\W", "_", d.robot).lower()


def to_c(d: DerivedModel, prefix: str | None = None) -> tuple[str, str]:
    """The C header and source (see the module docstring), C99, ``gcc -Wall -Werror`` clean.

    The source stands alone (it includes only ``<math.h>``), so it compiles whatever the
    header's file is called; the header declares what it defines.

    Args:
        d: the derivation.
        prefix: the functions' prefix; default :func:`c_prefix`.

    Returns:
        (header text, source text).

    Raises:
        ValueError: a prefix that is not a C identifier.
    """
    prefix = prefix or c_prefix(d)
    if not re.fullmatch(r"[A-Za-z_]\w*", prefix):
        raise ValueError(f"prefix: expected a C identifier, got {prefix!r}")
    symbolic = bool(d.parameters)
    upper = prefix.upper()
    comment = "/* " + "\n   ".join(_header_doc(d)) + " */"
    nb = max(d.base.count, 1)
    head = [comment, f"#ifndef {upper}_H", f"#define {upper}_H", ""]
    head += [
        f"#define {upper}_DOF {d.n}",
        f"#define {upper}_NSTANDARD {len(d.standard)}",
        f"#define {upper}_NBASE {d.base.count}",
    ]
    source = [comment, "#include <math.h>", ""]
    if symbolic:
        head += [f"#define {upper}_NPARAM {len(d.parameters)}", ""]
        head.append(f"/* parameters p: {' '.join(s.name for s in d.parameters)} */")
        head.append(f"extern const double {prefix}_P[{len(d.parameters)}]; /* the URDF's values */")
        values = ", ".join(_number(x) for x in d.values)
        source.append(f"const double {prefix}_P[{len(d.parameters)}] = {{{values}}};")
    head.append(f"extern const int {prefix}_base_columns[{nb}]; /* the columns of Y of the base parameters */")
    columns = ", ".join(str(c) for c in d.base.independent) or "-1"
    source += [f"const int {prefix}_base_columns[{nb}] = {{{columns}}};", ""]
    head.append("")
    for f in functions(d):
        count = max(f.size, 1)
        doc = f"/* {f.doc}; out: {count} double{'s' if count > 1 else ''}, row-major */"
        if symbolic:  # <prefix>_M_p(q, p, out) with parameters, <prefix>_M(q, out) with the URDF's
            explicit, default = _c_signature(prefix, f, True), _c_signature(prefix, f, False)
            head += [doc, explicit + ";", default + "; /* p = " + prefix + "_P */"]
            source += _c_function(d, f, explicit)
            call = ", ".join([*f.args, f"{prefix}_P", "out"])
            source += [default, "{", f"    {prefix}_{f.name}_p({call});", "}", ""]
        else:
            signature = _c_signature(prefix, f, False)
            head += [doc, signature + ";"]
            source += _c_function(d, f, signature)
    head += ["", f"#endif /* {upper}_H */"]
    return "\n".join(head) + "\n", "\n".join(source) + "\n"


def _c_signature(prefix: str, f: Function, with_parameters: bool) -> str:
    args = [f"const double *{name}" for name in f.args] + (["const double *p"] if with_parameters else [])
    name = f"{prefix}_{f.name}" + ("_p" if with_parameters else "")
    return f"void {name}({', '.join([*args, 'double *out'])})"


def _c_function(d: DerivedModel, f: Function, signature: str) -> list[str]:
    body = _body(d, f)
    out = [signature, "{"]
    out += [f"    const double {var} = {array}[{i}];" for var, array, i in body.loads]
    out += [f"    const double {var} = {fn}({angle});" for var, fn, angle in body.modes]
    out += [f"    const double {var} = {product};" for var, product in body.monomials]
    for i in range(f.size):
        if i in f.mirror:
            continue
        out.append(f"    out[{i}] = {body.entries.get(i, '0.0')};")
    out += [f"    out[{i}] = out[{j}];" for i, j in f.mirror.items()]
    out += ["}", ""]
    return out
