r"""A :class:`~ctc.symbolic.model.DerivedModel` for reading: Markdown (with LaTeX math) and LaTeX.

Both show the symbols with their URDF values, M, C, G entry by entry (the upper triangle of
the symmetric M), the base parameters as combinations of the standard ones, and the
non-zero entries of the regressor's base columns. Numbers print with :data:`DIGITS`
significant digits (the Python and C outputs keep full precision); q̇, q̈ print as
:math:`\dot q_i, \ddot q_i`, the first moments :math:`m_i c_i` as :math:`h_{xi}, h_{yi}, h_{zi}`.
"""

from __future__ import annotations

import re

import sympy as sp

from ctc.symbolic.expressions import shaped
from ctc.symbolic.model import DerivedModel
from ctc.symbolic.trigpoly import TrigPoly

#: Significant digits of the numbers shown.
DIGITS = 6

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
    """One entry of the model in LaTeX, numbers with :data:`DIGITS` digits (built directly, not rounded after)."""
    return sp.latex(shaped(f, d.q, d.inertial, digits=DIGITS), symbol_names=names)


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
