"""ctc.symbolic: the derived M, C, G, Y against the paper, against Pinocchio, and as generated code."""

from __future__ import annotations

import ctypes
import dataclasses
import importlib.util
import re
import shutil
import subprocess
import time

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from strategies import random_mixed_chain_urdf
from urdf_text import mimic_pair_arm

from ctc.checks.properties import sample_states
from ctc.checks.report import relative_error
from ctc.cli import main
from ctc.exceptions import CtcError, DerivationTimeout, InvalidConfig
from ctc.robot import Robot, load_robot
from ctc.symbolic.check import angles, pinocchio_reference, scale_floors, symbolic_rows
from ctc.symbolic.derive import Derivation, derive, within
from ctc.symbolic.paper import PAPER_SYMBOLS, paper_equations
from ctc.symbolic.trigpoly import TrigPoly
from ctc.two_link import closed_form

#: Agreement of the generated Python with Pinocchio (relative), as the issue asks.
PIN_TOL = 1e-12
#: Hypothesis draws axes with components of 1e-13 beside 1 (near-degenerate directions): their round-off
#: reached 1.15e-12 and 2.2e-12 (relative, on C) in two runs, so random chains are held to 1e-11.
RANDOM_CHAIN_TOL = 1e-11
#: Agreement of the compiled C with the generated Python (relative).
C_TOL = 1e-13
QUANTITIES = ("M", "C", "G", "tau", "Y")


@pytest.fixture(scope="module")
def paper() -> Derivation:
    return derive(load_robot("two_link"))


def _chain(tmp_path_factory, text: str, **kwargs) -> Robot:
    path = tmp_path_factory.mktemp("chain") / "chain.urdf"
    path.write_text(text)
    return load_robot(path, **kwargs)


def generic_chain_urdf(kinds: str, seed: int = 0) -> str:
    """A seeded serial chain with generic geometry: one joint per letter, r(evolute) p(rismatic) f(ixed) c(ontinuous).

    Axes, origins (±0.5 m, rpy ±π), masses [0.5, 5] kg, centres of mass (±0.3 m) and inertias
    (principal moments from random second moments, randomly rotated) are drawn with NumPy.
    """
    rng = np.random.default_rng(seed)
    names = {"r": "revolute", "p": "prismatic", "f": "fixed", "c": "continuous"}
    vec = lambda x: " ".join(repr(float(e)) for e in x)  # noqa: E731
    parts = ['<?xml version="1.0"?>', '<robot name="generic_chain">', '<link name="base"/>']
    for i, letter in enumerate(kinds, start=1):
        mass = rng.uniform(0.5, 5.0)
        rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        b = rng.uniform(1e-3, 0.05, 3)
        inertia = rot @ np.diag(mass * np.array([b[1] + b[2], b[0] + b[2], b[0] + b[1]])) @ rot.T
        (ixx, ixy, ixz), (_, iyy, iyz), (_, _, izz) = ((inertia + inertia.T) / 2).tolist()
        axis = rng.normal(size=3)
        kind = names[letter]
        parts += [
            f'<link name="l{i}"><inertial><origin xyz="{vec(rng.uniform(-0.3, 0.3, 3))}" rpy="0 0 0"/>',
            f'<mass value="{mass!r}"/><inertia ixx="{ixx!r}" ixy="{ixy!r}" ixz="{ixz!r}" iyy="{iyy!r}" '
            f'iyz="{iyz!r}" izz="{izz!r}"/></inertial></link>',
            f'<joint name="j{i}" type="{kind}"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>',
            f'<child link="l{i}"/>',
            f'<origin xyz="{vec(rng.uniform(-0.5, 0.5, 3))}" rpy="{vec(rng.uniform(-np.pi, np.pi, 3))}"/>',
            f'<axis xyz="{vec(axis / np.linalg.norm(axis))}"/>' if kind != "fixed" else "",
            '<limit lower="-2" upper="2" effort="100" velocity="5"/>' if kind in ("revolute", "prismatic") else "",
            '<limit effort="100" velocity="5"/>' if kind == "continuous" else "",
            "</joint>",
        ]
    parts.append("</robot>")
    return "\n".join(parts) + "\n"


def _errors(robot: Robot, d: Derivation, samples: int = 30, seed: int = 3) -> dict[str, float]:
    """Relative error of the generated module against Pinocchio, per quantity."""
    s = sample_states(robot, samples, seed)
    ref = pinocchio_reference(robot, s.q, s.v, s.a)
    floor = scale_floors(robot, ref, s.v)
    mod = d.module()
    q = angles(robot, s.q)
    got = {"M": mod.M(q), "C": mod.C(q, s.v), "G": mod.G(q), "tau": mod.tau(q, s.v, s.a), "Y": mod.Y(q, s.v, s.a)}
    return {k: relative_error(got[k], ref[k], floor[k]) for k in QUANTITIES}


# ---------------------------------------------------------------- the paper's arm


def test_two_link_is_written_in_table_1_symbols(paper):
    """load_robot("two_link") derives in Table 1's symbols l1, lc1, lc2, m1, m2, I1, I2 and g, nothing else."""
    assert paper.symbol_set == "paper"
    assert paper.parameters == PAPER_SYMBOLS
    assert [s.name for s in paper.parameters] == ["l1", "lc1", "lc2", "m1", "m2", "I1", "I2", "g"]
    allowed = {*PAPER_SYMBOLS, *paper.q, *paper.v}
    for matrix in (paper.M, paper.C, paper.G):
        assert matrix.free_symbols <= allowed


def test_two_link_equals_the_papers_equations_identically(paper):
    """Every entry of the derived M, C, G minus the paper's Sec. 4 (sin q2 in C12, errata 2) simplifies to 0."""
    m, c, g = paper_equations(paper.q, paper.v)
    for got, ref in [(paper.M, m), (paper.C, c), (paper.G, g)]:
        assert got.shape == ref.shape
        assert all(sp.simplify(x - y) == 0 for x, y in zip(got, ref, strict=True))


def test_the_listings_sin_2_is_not_the_derived_c12(paper):
    """The identity test can fail: the listing's C12 with sin(2) (the constant 2 rad) differs from the derived one."""
    m2, l1, lc2 = (paper.symbols[name] for name in ("m2", "l1", "lc2"))
    listing = -m2 * l1 * lc2 * (paper.v[0] + paper.v[1]) * sp.sin(2)
    assert sp.simplify(paper.C[0, 1] - listing) != 0


def test_two_link_keeps_the_papers_shape(paper):
    """M11 is grouped by mass and G1 by sin q1, sin(q1 + q2), no longer than the printed equations (sympy ops)."""
    m, _, g = paper_equations(paper.q, paper.v)
    m2 = paper.symbols["m2"]
    assert sp.count_ops(paper.M[0, 0]) <= sp.count_ops(m[0, 0])
    assert any(arg.has(paper.q[1]) and arg.as_coeff_mul()[1][0] == m2 for arg in paper.M[0, 0].args)
    assert sp.count_ops(paper.G[0]) <= sp.count_ops(g[0])
    assert paper.G[0].has(sp.sin(paper.q[0] + paper.q[1]))


def test_numeric_two_link_is_the_closed_form_of_table_1():
    """--numeric: M, C, G hold numbers only and equal ctc.two_link.closed_form with Table 1 to 1e-13."""
    d = derive(load_robot("two_link"), numeric=True)
    assert d.parameters == ()
    assert d.M.free_symbols <= set(d.q) and d.G.free_symbols <= set(d.q)
    assert d.C.free_symbols <= {*d.q, *d.v}
    rng = np.random.default_rng(5)
    q, v = rng.uniform(-np.pi, np.pi, (50, 2)), rng.uniform(-6, 6, (50, 2))
    mod = d.module()
    assert relative_error(mod.M(q), closed_form.mass_matrix(q)) <= 1e-13
    assert relative_error(mod.C(q, v), closed_form.coriolis_matrix(q, v)) <= 1e-13
    assert relative_error(mod.G(q), closed_form.gravity_vector(q)) <= 1e-13


def test_two_link_has_six_base_parameters(paper):
    """The planar arm has 6 base parameters; Table 1's m2 l1 and m2 l1² are absorbed by body 1's."""
    l1, m2 = paper.symbols["l1"], paper.symbols["m2"]
    assert paper.base.count == 6
    assert sp.expand(paper.base.expressions[2] - (paper.symbols["Iyy1"] + l1**2 * m2)) == 0
    assert sp.expand(paper.base.expressions[1] - (paper.symbols["mz1"] - l1 * m2)) == 0


def test_paper_symbols_are_refused_for_another_robot(tmp_path_factory):
    """symbols="paper" on a robot that is not the paper's arm raises InvalidConfig (a ValueError)."""
    robot = _chain(tmp_path_factory, generic_chain_urdf("rr"))
    with pytest.raises(InvalidConfig, match="paper"):
        derive(robot, symbols="paper")
    with pytest.raises(ValueError, match="symbols"):
        derive(robot, symbols="table1")  # type: ignore[arg-type]


# ---------------------------------------------------------------- against Pinocchio


@pytest.mark.parametrize("numeric", [False, True])
def test_the_paper_arm_matches_pinocchio(paper, numeric):
    """The generated module of the two-link arm (symbols or numbers) equals Pinocchio to 1e-12 relative."""
    d = paper if not numeric else derive(load_robot("two_link"), numeric=True)
    errors = _errors(load_robot("two_link"), d)
    assert max(errors.values()) <= PIN_TOL, errors


_NEAR_Z_PRISMATIC = """<?xml version="1.0"?>
<robot name="near_z">
  <link name="base"/>
  <link name="link1">
    <inertial><mass value="1.0"/><inertia ixx="0.06" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.06"/></inertial>
  </link>
  <joint name="joint1" type="prismatic">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0" rpy="0 1.0 0"/>
    <axis xyz="{axis}"/><limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>
  </joint>
</robot>
"""


@pytest.mark.parametrize("axis", ["1e-12 0 1", "2e-13 3e-13 1", "-1e-12 0 -1", "1e-11 0 1"])
def test_an_axis_next_to_a_unit_axis_is_taken_as_pinocchio_takes_it(tmp_path_factory, axis):
    """Pinocchio builds a joint about exactly +z from an axis within 1e-12 of it: the derivation follows, to 1e-13."""
    robot = _chain(tmp_path_factory, _NEAR_Z_PRISMATIC.format(axis=axis))
    errors = _errors(robot, derive(robot, timeout=None))
    assert max(errors.values()) <= 1e-13, errors


@pytest.mark.slow
@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(text=random_mixed_chain_urdf(min_joints=1, max_joints=4, joint_types=("revolute", "prismatic")))
def test_random_chains_match_pinocchio(text, tmp_path_factory):
    """Random chains of 1–4 revolute and prismatic joints: generated M, C, G, τ, Y equal Pinocchio's to 1e-11."""
    robot = _chain(tmp_path_factory, text)
    errors = _errors(robot, derive(robot, timeout=None))
    assert max(errors.values()) <= RANDOM_CHAIN_TOL, errors


@pytest.mark.slow
@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(text=random_mixed_chain_urdf(min_joints=1, max_joints=3))
def test_fixed_and_continuous_joints_match_pinocchio(text, tmp_path_factory):
    """Chains with fixed joints (folded into their parent body) and continuous ones (an angle) equal Pinocchio."""
    robot = _chain(tmp_path_factory, text)
    d = derive(robot, numeric=True, timeout=None)
    errors = _errors(robot, d)
    assert max(errors.values()) <= PIN_TOL, errors


@pytest.mark.parametrize("kinds", ["r", "p", "rpfc", "rprp"])
def test_seeded_generic_chains_match_pinocchio(kinds, tmp_path_factory):
    """Seeded generic chains (r, p, rpfc, rprp: revolute prismatic fixed continuous) equal Pinocchio, both modes."""
    robot = _chain(tmp_path_factory, generic_chain_urdf(kinds, seed=len(kinds)))
    for numeric in (False, True):
        errors = _errors(robot, derive(robot, numeric=numeric))
        assert max(errors.values()) <= PIN_TOL, errors


def test_locked_joints_fold_at_their_reference_value(tmp_path_factory):
    """A joint locked at a non-zero reference angle folds into its parent body at that angle (as Pinocchio's)."""
    text = generic_chain_urdf("rrr", seed=7).replace('lower="-2" upper="2"', 'lower="0.4" upper="1.2"')
    robot = _chain(tmp_path_factory, text, lock=["j2"])
    assert robot.unlocked is not None and abs(robot.unlocked[1][1] - 0.8) < 1e-12  # the middle of [0.4, 1.2]
    errors = _errors(robot, derive(robot))
    assert max(errors.values()) <= PIN_TOL, errors


def test_a_mimic_joint_is_refused_by_name_and_derives_once_its_leader_is_locked(tmp_path_factory):
    """A mimic joint is refused by name (was a 3-DoF model of a 2-DoF robot); locking its leader derives.

    With j2 locked, j3 folds in at 0.5 · 0 + 0.3 rad and the 1-DoF model equals Pinocchio's.
    """
    text = mimic_pair_arm(0.5, 0.3)
    with pytest.raises(CtcError, match=r"joint 'j3' mimics joint 'j2'.*--lock j2") as err:
        derive(_chain(tmp_path_factory, text))
    assert "\n" not in str(err.value)
    robot = _chain(tmp_path_factory, text, lock=["j2"])
    assert robot.nv == 1 and set(robot.locked_joints) == {"j2", "j3"}
    errors = _errors(robot, derive(robot))
    assert max(errors.values()) <= PIN_TOL, errors


def test_continuous_joints_are_angles():
    """The continuous double pendulum (nq = 4, nv = 2) derives in two angles and equals Pinocchio."""
    robot = load_robot("double_pendulum_continuous")
    d = derive(robot, numeric=True)
    assert d.n == 2 and d.joint_kinds == ("continuous", "continuous")
    errors = _errors(robot, d)
    assert max(errors.values()) <= PIN_TOL, errors


@pytest.mark.slow
def test_ur5_matches_pinocchio_with_36_base_parameters():
    """The UR5 (6 DOF) derives within the default time limit, equals Pinocchio and has 36 base parameters."""
    robot = load_robot("ur5")
    d = derive(robot, numeric=True)
    assert d.base.count == 36
    errors = _errors(robot, d, samples=20)
    assert max(errors.values()) <= PIN_TOL, errors


# ---------------------------------------------------------------- base parameters


def _stacked_rank(robot: Robot, samples: int = 60) -> int:
    s = sample_states(robot, samples, seed=11)
    y = pinocchio_reference(robot, s.q, s.v, s.a)["Y"].reshape(-1, 10 * robot.nv)
    sv = np.linalg.svd(y, compute_uv=False)
    return int(np.sum(sv > 1e-10 * sv[0]))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(text=random_mixed_chain_urdf(min_joints=1, max_joints=3, joint_types=("revolute", "prismatic", "fixed")))
def test_the_base_parameter_count_is_the_rank_of_the_stacked_regressor(text, tmp_path_factory):
    """The symbolic grouping keeps as many parameters as the numeric rank of Pinocchio's Y over 60 states."""
    robot = _chain(tmp_path_factory, text)
    assert derive(robot).base.count == _stacked_rank(robot)


def test_the_base_regressor_with_the_base_parameters_gives_tau(tmp_path_factory):
    """Y_B(q, v, a) β = RNEA's τ to 1e-12, with β = K Φ from the URDF's standard parameters."""
    robot = _chain(tmp_path_factory, generic_chain_urdf("rpr", seed=2))
    d = derive(robot)
    s = sample_states(robot, 30, seed=2)
    mod = d.module()
    beta = mod.base_parameters()
    assert beta.shape == (d.base.count,)
    tau = mod.Y_base(angles(robot, s.q), s.v, s.a) @ beta
    assert relative_error(tau, pinocchio_reference(robot, s.q, s.v, s.a)["tau"]) <= PIN_TOL


# ---------------------------------------------------------------- identities


def test_property_2_3_and_the_christoffel_symmetry_hold_exactly(paper, tmp_path_factory):
    """Ṁ − 2C is skew and Γ_ijk = Γ_ikj with no entry left over, on the paper's arm and a 3-joint chain."""
    chain = derive(_chain(tmp_path_factory, generic_chain_urdf("rfpc", seed=3)))
    for d in (paper, chain):
        assert d.skew_defect() == 0
        assert d.christoffel_defect() == 0


def test_the_identity_checks_find_a_broken_c(paper):
    """The checks can fail: C11 + q̇1 breaks 2.3 in one entry; Cᵀ (also Ṁ − 2Cᵀ skew) breaks the symmetry."""
    model = paper.model
    v1 = model.ring(paper.v[0])
    broken = [[model.C[0][0] + TrigPoly.constant(model.ring, 2, v1), model.C[0][1]], model.C[1]]
    assert dataclasses.replace(paper, model=dataclasses.replace(model, C=broken)).skew_defect() == 1
    transposed = [[model.C[k][j] for k in range(2)] for j in range(2)]
    d = dataclasses.replace(paper, model=dataclasses.replace(model, C=transposed))
    assert d.skew_defect() == 0 and d.christoffel_defect() > 0


def test_symbolic_rows_pass_on_the_paper_arm():
    """Every row of ctc check --symbolic passes on the two-link arm, the paper identity and 2.3 among them."""
    rows = symbolic_rows(load_robot("two_link"), samples=50, seed=1)
    assert all(r.passed for r in rows), [r for r in rows if not r.passed]
    names = {r.name for r in rows}
    assert "M, C, G = paper Sec. 4 in Table 1 symbols" in names
    assert {r.section for r in rows} == {"symbolic", "2.3", "closed form"}
    assert all(r.value <= r.tol for r in rows if r.tol is not None)


# ---------------------------------------------------------------- formats


def _import(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_python_module_imports_from_a_file_and_is_batched(paper, tmp_path):
    """to_python() writes a module that imports and broadcasts over leading axes: q (4, 3, 2) -> M (4, 3, 2, 2)."""
    path = tmp_path / "two_link_dynamics.py"
    path.write_text(paper.to_python())
    mod = _import(path)
    rng = np.random.default_rng(0)
    q, v, a = (rng.normal(size=(4, 3, 2)) for _ in range(3))
    assert mod.M(q).shape == (4, 3, 2, 2) and mod.C(q, v).shape == (4, 3, 2, 2)
    assert mod.G(q).shape == (4, 3, 2) and mod.Y(q, v, a).shape == (4, 3, 2, 20)
    assert mod.M(q[1, 2]).shape == (2, 2)
    assert np.array_equal(mod.M(q)[1, 2], mod.M(q[1, 2]))
    assert mod.PARAMETERS == tuple(s.name for s in PAPER_SYMBOLS)
    heavier = mod.P.copy()
    heavier[4] *= 2  # m2
    assert not np.allclose(mod.M(q, heavier), mod.M(q))
    with pytest.raises(ValueError, match="expected shape"):
        mod.M(np.zeros(3))


def test_markdown_and_latex_show_the_papers_equations(paper):
    """Markdown and LaTeX write M11, C12 and G1 as the paper prints them, and the base parameters."""
    md, tex = paper.to_markdown(), paper.to_latex()
    m11 = (
        r"m_{1} l_{c1}^{2} + m_{2} \left(l_{1}^{2} + l_{c2}^{2} + 2 l_{1} l_{c2} \cos{\left(q_{2} \right)}\right)"
        r" + I_{1} + I_{2}"
    )
    c12 = r"- m_{2} l_{1} l_{c2} \left(\dot{q}_{1} + \dot{q}_{2}\right) \sin{\left(q_{2} \right)}"
    g1 = (
        r"g \left(m_{1} l_{c1} + m_{2} l_{1}\right) \sin{\left(q_{1} \right)}"
        r" + m_{2} l_{c2} g \sin{\left(q_{1} + q_{2} \right)}"
    )
    for text in (md, tex):
        flat = text.replace("&=", "=")
        assert f"M_{{11}} = {m11}" in flat and f"C_{{12}} = {c12}" in flat and f"G_{{1}} = {g1}" in flat
        assert "Base parameters (6 of 20)" in text
    assert md.startswith("# Dynamics of two_link") and "| $l_{c1}$ |" in md
    assert "\\begin{align*}" in tex and "two\\_link" in tex


def _from_latex(text: str) -> sp.Expr:
    """Our LaTeX back to sympy (for the test only): names, powers, functions, implicit products."""
    from sympy.parsing.sympy_parser import implicit_multiplication, parse_expr, standard_transformations

    rules = [
        (r"\\ddot\{q\}_\{(\d+)\}", r"a\1"),
        (r"\\dot\{q\}_\{(\d+)\}", r"v\1"),
        (r"h_\{([xyz])(\d+)\}", r"m\1\2"),
        (r"I_\{([xyz]{2})(\d+)\}", r"I\1\2"),
        (r"([A-Za-z])_\{([^}]*)\}", r"\1\2"),
        (r" \\cdot 10\^\{(-?\d+)\}", r"e\1"),
        (r"\^\{(\d+)\}", r"**\1"),
        (r"\\(sin|cos)\{\\left\((.*?) \\right\)\}", r" \1(\2) "),
        (r"\\left\(", "("),
        (r"\\right\)", ")"),
    ]
    for pattern, repl in rules:
        text = re.sub(pattern, repl, text)
    return parse_expr(text, transformations=(*standard_transformations, implicit_multiplication))


@pytest.mark.parametrize("numeric", [pytest.param(False, marks=pytest.mark.slow), True])
def test_the_latex_of_a_generic_chain_is_its_model(numeric, tmp_path_factory):
    """Every M, C, G entry written in the Markdown of a seeded 3-joint chain reads back to its value (6 digits)."""
    d = derive(_chain(tmp_path_factory, generic_chain_urdf("rpr", seed=9)), numeric=numeric)
    md = d.to_markdown()
    point = {s: 0.3 + 0.1 * i for i, s in enumerate(sorted(d.symbols.values(), key=str))}
    point |= dict(zip(d.parameters, d.values, strict=True))
    for name, matrix in [("M", d.M), ("C", d.C), ("G", d.G)]:
        for (j, k), expr in np.ndenumerate(np.array(matrix.tolist(), dtype=object)):
            index = f"{j + 1}{k + 1}" if name != "G" else f"{j + 1}"
            if name == "M" and k < j:
                continue
            found = re.search(re.escape(f"$$ {name}_{{{index}}} = ") + r"(.*) \$\$", md)
            assert found, (name, index)
            got = float(_from_latex(found.group(1)).subs({sp.Symbol(s.name): x for s, x in point.items()}))
            ref = float(expr.subs(point))
            assert abs(got - ref) <= 1e-5 * max(1.0, abs(ref)), (name, index, found.group(1))


def _compile(tmp_path, d: Derivation, name: str) -> ctypes.CDLL:
    header, source = d.to_c(prefix=name)
    (tmp_path / f"{name}.h").write_text(header)
    (tmp_path / f"{name}.c").write_text(source)
    lib = tmp_path / f"lib{name}.so"
    cmd = ["gcc", "-std=c99", "-O1", "-Wall", "-Werror", "-shared", "-fPIC", f"{name}.c", "-o", lib.name, "-lm"]
    subprocess.run(cmd, cwd=tmp_path, check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(lib))


def _call(lib: ctypes.CDLL, name: str, args: list[np.ndarray], size: int) -> np.ndarray:
    out = np.zeros(size)
    arrays = [np.ascontiguousarray(x, dtype=float) for x in args]
    getattr(lib, name)(*(x.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for x in [*arrays, out]))
    return out


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("which", ["paper", "chain"])
def test_the_c_code_compiles_cleanly_and_equals_the_python(paper, which, tmp_path, tmp_path_factory):
    """The C builds with gcc -Wall -Werror; its M, C, G, Y, τ, T, U equal the generated Python's to 1e-13 relative.

    A symbolic derivation's functions take the parameters (``_p``) or use the URDF's values.
    """
    if which == "paper":
        d = paper
    else:
        d = derive(_chain(tmp_path_factory, generic_chain_urdf("rpc", seed=4)), numeric=True)
    lib = _compile(tmp_path, d, f"ctc_{which}")
    mod = d.module()
    n, p = d.n, np.asarray(d.values)
    suffix, extra = ("_p", [p]) if d.parameters else ("", [])
    rng = np.random.default_rng(4)
    for _ in range(10):
        q, v, a = (rng.uniform(-2, 2, n) for _ in range(3))
        cases = {
            "M": ([q], mod.M(q)),
            "C": ([q, v], mod.C(q, v)),
            "G": ([q], mod.G(q)),
            "Y": ([q, v, a], mod.Y(q, v, a)),
            "tau": ([q, v, a], mod.tau(q, v, a)),
            "kinetic": ([q, v], mod.kinetic(q, v)),
            "potential": ([q], mod.potential(q)),
        }
        for name, (args, ref) in cases.items():
            got = _call(lib, f"ctc_{which}_{name}{suffix}", [*args, *extra], ref.size)
            assert relative_error(got, ref.ravel()) <= C_TOL, name
            assert np.array_equal(_call(lib, f"ctc_{which}_{name}", args, ref.size), got)  # the URDF's values


# ---------------------------------------------------------------- limits


def test_a_swelling_derivation_stops_at_the_timeout_naming_the_dof(tmp_path_factory):
    """A 6-joint generic chain with timeout=1 s raises DerivationTimeout (a TimeoutError) naming 6 DOF, within 60 s."""
    robot = _chain(tmp_path_factory, generic_chain_urdf("rrrrrr", seed=6))
    start = time.monotonic()
    with pytest.raises(DerivationTimeout, match="6-DOF") as info:
        derive(robot, timeout=1.0)
    assert time.monotonic() - start < 60.0  # a bound for an overrun, far above the 1 s asked (a loaded machine)
    assert isinstance(info.value, TimeoutError) and isinstance(info.value, CtcError)
    assert info.value.dof == 6 and info.value.timeout == 1.0


def test_a_bad_timeout_is_refused(paper):
    """A timeout must be > 0 s or None: 0 raises InvalidConfig naming it."""
    with pytest.raises(InvalidConfig, match="timeout"):
        derive(load_robot("two_link"), timeout=0)


@pytest.mark.slow
def test_snap_takes_the_ur5s_short_pi_over_2_as_exact():
    """snap=1e-9 reads the UR5's rpy 1.57079632679 as π/2: fewer terms, exact base parameters, Pinocchio to 1e-9."""
    robot = load_robot("ur5")
    faithful, snapped = derive(robot, numeric=True), derive(robot, numeric=True, snap=1e-9)
    size = lambda d: sum(len(x) for row in d.model.Y for x in row)  # noqa: E731
    assert size(snapped) < 0.9 * size(faithful)
    assert snapped.base.count == 36
    assert all(not x.atoms(sp.Float) for x in snapped.base.expressions)
    errors = _errors(robot, snapped, samples=10)
    assert max(errors.values()) <= 1e-9, errors


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_the_outputs_write_files_and_print_as_one_text(paper, tmp_path):
    """write("c", x.c) writes x.c and x.h that compile; text("c") is one translation unit; a bad format is refused."""
    written = paper.write("c", tmp_path / "arm.c")
    assert [p.name for p in written] == ["arm.c", "arm.h"]
    single = tmp_path / "single.c"
    single.write_text(paper.text("c"))
    for source in ("arm.c", "single.c"):
        cmd = ["gcc", "-std=c99", "-Wall", "-Werror", "-c", source, "-o", source + ".o"]
        subprocess.run(cmd, cwd=tmp_path, check=True, capture_output=True)
    for fmt, suffix in [("markdown", ".md"), ("latex", ".tex"), ("python", ".py")]:
        (path,) = paper.write(fmt, tmp_path / f"arm{suffix}")
        assert path.read_text() == paper.text(fmt)
    with pytest.raises(InvalidConfig, match="format"):
        paper.text("pdf")


@pytest.mark.parametrize("fmt", ["markdown", "latex", "python", "c"])
def test_rendering_stops_at_the_rest_of_the_time_limit(paper, fmt):
    """Each output checks the deadline as it is written: with no time left it stops, naming that stage and the limit."""
    with pytest.raises(DerivationTimeout, match=rf"did not finish in 5 s; stopped while computing the {fmt} output"):
        with within(0.0, 2, f"the {fmt} output", 5.0):
            paper.text(fmt)
    assert paper.text(fmt)  # outside the block: no limit


def test_derive_never_writes_over_its_input_or_outside_a_regular_file(tmp_path, capsys):
    """--out the URDF itself, a folder, a device or a missing folder: one line naming it, exit 2, the input intact."""
    urdf = tmp_path / "arm.urdf"
    urdf.write_bytes(load_robot("two_link").urdf_path.read_bytes())
    before = urdf.read_bytes()
    cases = [
        (urdf, "is an input of the derivation"),
        (tmp_path, "is a folder: expected a file name"),
        ("/dev/full", "/dev/full is not a regular file"),
        (tmp_path / "missing" / "m.md", "cannot write it: No such file or directory"),
    ]
    for out, words in cases:
        capsys.readouterr()
        assert main(["derive", "--robot", str(urdf), "--out", str(out)]) == 2, out
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert urdf.read_bytes() == before
    assert main(["derive", "--robot", str(urdf), "--out", str(tmp_path / "arm.md")]) == 0
    assert (tmp_path / "arm.md").read_text().startswith("#") and not list(tmp_path.glob(".arm.md.*"))
