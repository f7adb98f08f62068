r"""A :class:`~ctc.symbolic.model.DerivedModel` for reading: Markdown (with LaTeX math) and LaTeX.

Both show the symbols with their URDF values, M, C, G entry by entry (the upper triangle of
the symmetric M), the base parameters as combinations of the standard ones, and the
non-zero entries of the regressor's base columns. Numbers print with :data:`DIGITS`
significant digits, and terms below :data:`SHOWN_RTOL` of their entry's largest are left out (the
Python and C outputs keep everything, at full precision); q̇, q̈ print as
:math:`\dot q_i, \ddot q_i`, the first moments :math:`m_i c_i` as :math:`h_{xi}, h_{yi}, h_{zi}`.
"""

from __future__ import annotations

import re

import sympy as sp

from ctc.symbolic import deadline
from ctc.symbolic.expressions import grouping
from ctc.symbolic.model import DerivedModel
from ctc.symbolic.trigpoly import Mode, TrigPoly

#: Significant digits of the numbers shown.
DIGITS = 6
#: Terms smaller than this times the largest coefficient of their entry are not shown.
SHOWN_RTOL = 1e-12

_UNITS = {"m": "kg", "mx": "kg m", "my": "kg m", "mz": "kg m", "l": "m", "lc": "m", "I": "kg m²", "g": "m/s²"}
_MEANING = {
    "m": "mass of body {i}",
    "mx": "first moment m c_x of body {i}",
    "my": "first moment m c_y of body {i}",
    "mz": "first moment m c_z of body {i}",
    "Ixx": "inertia of body {i} about its joint frame, xx",
    "Ixy": "inertia of body {i} about its joint frame, xy",
    "Iyy": "inertia of body {i} about its joint frame, yy",
    "Ixz": "inertia of body {i} about its joint frame, xz",
    "Iyz": "inertia of body {i} about its joint frame, yz",
    "Izz": "inertia of body {i} about its joint frame, zz",
    "l": "length of link {i}",
    "lc": "centre of mass of link {i}, from joint {i}",
    "I": "inertia of link {i} about its centre of mass, about the joint axis",
    "g": "gravity",
}


def latex_names(d: DerivedModel) -> dict[sp.Symbol, str]:
    """The LaTeX name of every symbol of the derivation."""
    names: dict[sp.Symbol, str] = {}
    for k, (q, v, a) in enumerate(zip(d.q, d.v, d.a, strict=True), start=1):
        names[q], names[v], names[a] = f"q_{{{k}}}", f"\\dot{{q}}_{{{k}}}", f"\\ddot{{q}}_{{{k}}}"
    for s in (*d.standard, *d.parameters):
        stem, i = _split(s)
        if stem in ("mx", "my", "mz"):
            names[s] = f"h_{{{stem[1]}{i}}}"
        elif stem.startswith("I") and len(stem) == 3:
            names[s] = f"I_{{{stem[1:]}{i}}}"
        elif stem == "lc":
            names[s] = f"l_{{c{i}}}"
        elif i:
            names[s] = f"{stem}_{{{i}}}"
    return names


def _split(s: sp.Symbol) -> tuple[str, str]:
    match = re.fullmatch(r"([A-Za-z]+?)(\d*)", s.name)
    return (match.group(1), match.group(2)) if match else (s.name, "")


def shown(expr: sp.Expr) -> sp.Expr:
    """The expression with non-integer numbers rounded to :data:`DIGITS` significant digits."""
    numbers = {x: sp.Float(x, DIGITS) for x in expr.atoms(sp.Rational, sp.Float) if not x.is_Integer}
    return expr.xreplace(numbers)


def _tex(expr: sp.Expr, names: dict[sp.Symbol, str]) -> str:
    return sp.latex(shown(expr), symbol_names=names)


def _entry(d: DerivedModel, f: TrigPoly, names: dict[sp.Symbol, str]) -> str:
    """One entry of the model in LaTeX, in the grouping of :func:`~ctc.symbolic.expressions.grouping`.

    Written straight from the trigonometric polynomial (sympy's printer takes minutes on a
    5-joint chain). Terms below :data:`SHOWN_RTOL` of the entry's largest coefficient are
    left out (the rounding of the URDF's rotations, far below the digits shown).
    """
    if not f:
        return "0"
    largest = max(abs(float(c)) for _, poly in f for c in poly.values())
    f = f.map(
        lambda poly: poly.ring.from_dict({m: c for m, c in poly.items() if abs(float(c)) >= SHOWN_RTOL * largest})
    )
    symbols = [names.get(x, sp.latex(x)) for x in f.ring.symbols]
    angles = [names.get(q, sp.latex(q)) for q in d.q]
    groups = grouping(f, d.inertial)
    terms: list[tuple[bool, str]] = []
    for key in sorted(groups):
        deadline.check()  # rendering a swollen model takes as long as deriving it: within the same limit
        inner = _modes_tex(groups[key], symbols, angles)
        if key < 0:
            terms += [(negative, text) for negative, text, _ in inner]
        elif len(inner) == 1 and not inner[0][2]:
            negative, text, _ = inner[0]
            terms.append((negative, _product(symbols[key], "" if text == "1" else text)))
        else:
            body = _sum([(negative, text) for negative, text, _ in inner])
            terms.append((False, f"{symbols[key]} \\left({body}\\right)"))
    return _sum(terms)


def _modes_tex(
    modes: dict[Mode, dict[tuple[int, ...], object]], symbols: list[str], angles: list[str]
) -> list[tuple[bool, str, bool]]:
    """(negative, text, is a sum) of each mode's coefficient × cos/sin, common monomial and sign taken out."""
    out = []
    for mode in sorted(modes):
        terms = {m: float(c) for m, c in modes[mode].items()}  # type: ignore[arg-type]
        trig = _trig_tex(mode, angles)
        monoms = list(terms)
        common = tuple(min(m[i] for m in monoms) for i in range(len(monoms[0])))
        rest = [(c, tuple(e - k for e, k in zip(m, common, strict=True))) for m, c in terms.items()]
        common_tex = _monomial_tex(common, symbols)
        if len(rest) == 1:
            c, m = rest[0]
            factor = _factor_tex(abs(c), bool(common_tex or trig or any(m)))
            out.append((c < 0, _product(factor, common_tex, _monomial_tex(m, symbols), trig), False))
            continue
        size = abs(rest[0][0])
        shared = size if size != 1.0 and all(abs(c) == size for c, _ in rest) else 1.0  # 0.012 (v1 + v2)
        if not (common_tex or trig or shared != 1.0):  # a plain sum: no factor to take the sign with
            out.append((False, _sum([_term_tex(c, m, symbols) for c, m in rest]), True))
            continue
        negative = all(c < 0 for c, _ in rest)
        inner = _sum([_term_tex((-c if negative else c) / shared, m, symbols) for c, m in rest])
        text = _product(_factor_tex(shared, True), common_tex, f"\\left({inner}\\right)", trig)
        out.append((negative, text, False))
    return out


def _factor_tex(x: float, more: bool) -> str:
    """A positive number as a factor: omitted if it is 1 and other factors follow."""
    return "" if x == 1.0 and more else _number_tex(x)


def _term_tex(c: float, monom: tuple[int, ...], symbols: list[str]) -> tuple[bool, str]:
    mono = _monomial_tex(monom, symbols)
    return c < 0, _product(_factor_tex(abs(c), bool(mono)), mono)


def _number_tex(x: float) -> str:
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    text = f"{x:.{DIGITS}g}"
    if "e" in text:
        mantissa, exponent = text.split("e")
        return f"{mantissa} \\cdot 10^{{{int(exponent)}}}"
    return text


def _monomial_tex(monom: tuple[int, ...], symbols: list[str]) -> str:
    return " ".join(symbols[i] + (f"^{{{e}}}" if e > 1 else "") for i, e in enumerate(monom) if e)


def _trig_tex(mode: Mode, angles: list[str]) -> str:
    k, sine = mode
    if not any(k):
        return ""
    parts = [(kj < 0, ("" if abs(kj) == 1 else f"{abs(kj)} ") + name) for kj, name in zip(k, angles, strict=True) if kj]
    return f"\\{'sin' if sine else 'cos'}{{\\left({_sum(parts)} \\right)}}"


def _product(*factors: str) -> str:
    return " ".join(x for x in factors if x)


def _sum(terms: list[tuple[bool, str]]) -> str:
    """The terms (negative, text) joined with + and −; a text that starts with "- " (a plain sum) keeps its sign."""
    text = ("- " if terms[0][0] else "") + terms[0][1]
    for negative, t in terms[1:]:
        if not negative and t.startswith("- "):
            negative, t = True, t[2:]
        text += (" - " if negative else " + ") + t
    return text


def _symbol_rows(d: DerivedModel) -> list[tuple[str, str, str, str]]:
    """(LaTeX name, meaning, value, unit) of each parameter."""
    names = latex_names(d)
    symbols = d.parameters if not d.numeric else ()
    values = dict(zip(d.parameters, d.values, strict=True))
    rows = []
    for s in symbols:
        stem, i = _split(s)
        meaning = _MEANING.get(stem, s.name).format(i=i)
        unit = _UNITS.get(stem, "kg m²" if stem.startswith("I") else "")
        rows.append((names.get(s, s.name), meaning, f"{values[s]:.{DIGITS}g}", unit))
    return rows


def _entries(d: DerivedModel) -> list[tuple[str, list[tuple[str, TrigPoly]]]]:
    """(section title, [(LaTeX left side, entry)]) for M, C, G and the base regressor."""
    n, model = d.n, d.model
    m = [(f"M_{{{j + 1}{k + 1}}}", model.M[j][k]) for j in range(n) for k in range(j, n)]
    c = [(f"C_{{{j + 1}{k + 1}}}", model.C[j][k]) for j in range(n) for k in range(n)]
    g = [(f"G_{{{j + 1}}}", model.G[j]) for j in range(n)]
    y = [
        (f"Y_{{{j + 1},{r + 1}}}", model.Y[j][col])
        for r, col in enumerate(d.base.independent)
        for j in range(n)
        if model.Y[j][col]
    ]
    return [
        ("M(q), the inertia matrix (symmetric: upper triangle) [kg m²]", m),
        ("C(q, q̇), Christoffel symbols of M: Ṁ − 2C is skew-symmetric (property 2.3)", c),
        ("G(q) = ∂U/∂q, the gravity torques [N m]", g),
        ("Y_B(q, q̇, q̈), the regressor's base columns: τ = Y_B β", y),
    ]


def _base_rows(d: DerivedModel) -> list[tuple[str, str]]:
    """(β_r, its expression in the standard parameters, and in Table 1's symbols when those differ)."""
    names = latex_names(d)
    rows = []
    for r, (std, own) in enumerate(zip(d.base.expressions, d.base_expressions, strict=True)):
        text = _tex(std, names) if std == own else f"{_tex(std, names)} = {_tex(own, names)}"
        rows.append((f"\\beta_{{{r + 1}}}", text))
    return rows


def _title(d: DerivedModel) -> str:
    kind = "numbers from the URDF" if d.numeric else f"{d.symbol_set} symbols"
    return f"Dynamics of {d.robot}: {d.n} DOF ({', '.join(d.joint_kinds)}), {kind}"


def _preamble(d: DerivedModel) -> list[str]:
    joints = ", ".join(f"q_{i + 1}: {name}" for i, name in enumerate(d.dof_names))
    return [
        "τ = M(q) q̈ + C(q, q̇) q̇ + G(q) = Y(q, q̇, q̈) Φ (eq. 1, 1.a), derived by `ctc derive` from the URDF "
        "(Lagrange: M = ∂²T/∂q̇², C from the Christoffel symbols of M, G = ∂U/∂q).",
        f"Joints: {joints}.",
        f"Φ: the {len(d.standard)} standard parameters (per body m, h = m c, I about the joint frame, "
        f"Pinocchio's order); {d.base.count} base parameters β.",
        f"Numbers shown with {DIGITS} significant digits; terms below {SHOWN_RTOL:g} of their entry's largest "
        "are left out (the Python and C outputs keep all of them, at full precision).",
    ]


def to_markdown(d: DerivedModel) -> str:
    """The derivation as Markdown; math in ``$$ … $$`` blocks (GitHub, Jupyter, pandoc render them)."""
    names = latex_names(d)
    lines = [f"# {_title(d)}", "", *_preamble(d), ""]
    rows = _symbol_rows(d)
    if rows:
        lines += ["## Symbols", "", "| symbol | meaning | URDF value | unit |", "|---|---|---|---|"]
        lines += [f"| ${tex}$ | {meaning} | {value} | {unit} |" for tex, meaning, value, unit in rows]
        lines.append("")
    for title, entries in _entries(d):
        lines += [f"## {title}", ""]
        lines += [f"$$ {lhs} = {_entry(d, f, names)} $$" for lhs, f in entries]
        lines.append("")
        if title.startswith("G"):
            lines += [f"## Base parameters ({d.base.count} of {len(d.standard)})", ""]
            lines += [f"$$ {lhs} = {rhs} $$" for lhs, rhs in _base_rows(d)]
            lines.append("")
    return "\n".join(lines)


def to_latex(d: DerivedModel) -> str:
    """The derivation as a LaTeX document body (needs ``amsmath``), one ``align*`` per section."""
    names = latex_names(d)
    out = [f"% {_title(d)}", *(f"% {line}" for line in _preamble(d)), f"\\section*{{{_latex_text(_title(d))}}}"]
    rows = _symbol_rows(d)
    if rows:
        out += ["\\begin{tabular}{llll}", "symbol & meaning & URDF value & unit \\\\ \\hline"]
        out += [
            f"${tex}$ & {_latex_text(meaning)} & {value} & {_latex_text(unit)} \\\\"
            for tex, meaning, value, unit in rows
        ]
        out.append("\\end{tabular}")
    for title, entries in _entries(d):
        out += [f"\\subsection*{{{_latex_text(title)}}}", "\\begin{align*}"]
        body = [f"{lhs} &= {_entry(d, f, names)}" for lhs, f in entries]
        out += [" \\\\\n".join(body), "\\end{align*}"]
        if title.startswith("G"):
            out += [f"\\subsection*{{Base parameters ({d.base.count} of {len(d.standard)})}}", "\\begin{align*}"]
            out += [" \\\\\n".join(f"{lhs} &= {rhs}" for lhs, rhs in _base_rows(d)), "\\end{align*}"]
    return "\n".join(out) + "\n"


def _latex_text(text: str) -> str:
    """Plain text for LaTeX: underscores escaped, the few Unicode symbols of the titles as math."""
    text = text.replace("Y_B", "\x00").replace("_", "\\_").replace("\x00", "$Y_B$")
    table = {
        "q̇": "$\\dot q$",
        "q̈": "$\\ddot q$",
        "Ṁ": "$\\dot M$",
        "−": "$-$",
        "∂": "$\\partial$",
        "²": "$^2$",
        "β": "$\\beta$",
        "τ": "$\\tau$",
    }
    for key, value in table.items():
        text = text.replace(key, value)
    return text
