"""Generated forward dynamics (the ABA, ctc.engines.dynamics_writer.aba): pin.aba to 1e-12, C linear in nv, flops."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from strategies import chain_urdf
from trees import random_tree

from ctc.engines import dynamics_writer as generated
from ctc.engines.dynamics_writer import choice, library, writer
from ctc.robot import load_robot

FUNCTION = ctypes.CFUNCTYPE(None, *(ctypes.POINTER(ctypes.c_double),) * 4)
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def _ptr(x: np.ndarray):
    return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _chain(n: int) -> pin.Model:
    return pin.buildModelFromXML(chain_urdf(n))


def assert_forward_equals_aba(model: pin.Model, rng: np.random.Generator, states: int) -> None:
    """ctc_forward = pin.aba at random states (q on the manifold), ≤ 1e-12 relative to the result's scale."""
    forward = FUNCTION(generated.compiled(model).forward)
    data = model.createData()
    for _ in range(states):
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-3, 3, model.nv))
        v, u = rng.uniform(-3, 3, model.nv), rng.uniform(-20, 20, model.nv)
        acc = np.zeros(model.nv)
        forward(_ptr(q), _ptr(v), _ptr(u), _ptr(acc))
        want = pin.aba(model, data, q, v, u)
        assert np.max(np.abs(acc - want)) <= 1e-12 * max(1.0, np.max(np.abs(want)))


@pytest.mark.parametrize("name", ["two_link", "panda7", "chain30"])
def test_forward_dynamics_equal_pinocchios_aba(name, rng):
    """The two-link arm, the Panda (fingers locked), a 30-joint chain, with armature: q̈ = pin.aba to 1e-12."""
    model = {
        "two_link": lambda: load_robot("two_link").model,
        "panda7": lambda: load_robot("panda", lock=FINGERS).model,
        "chain30": lambda: _chain(30),
    }[name]().copy()
    model.armature[:] = np.linspace(0.01, 0.05, model.nv)
    assert_forward_equals_aba(model, rng, 100)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31), joints=st.integers(2, 8))
def test_random_trees_equal_pinocchios_aba(seed, joints, rng):
    """Random branching trees of revolute (aligned, unaligned), continuous and prismatic joints: pin.aba (1e-12)."""
    model = random_tree(seed, joints)
    assert_forward_equals_aba(model, rng, 10)


def test_random_trees_branch():
    """The random trees of the test above do branch: a joint with two children among the first seeds."""
    children = [np.bincount(random_tree(seed, 6).parents[1:]).max() for seed in range(10)]
    assert max(children) >= 2


def test_the_forward_dynamics_c_grows_linearly_with_a_chain():
    """Lines of C of chains of 10, 20, 30, 40 joints: equal steps (±1 %), under 200 lines a joint (was nv²).

    The scalar file's lines (ctc_rnea and ctc_forward): ctc_forward_lanes is written below a bound only.
    """
    lanes = [len(writer.function_bodies(_chain(n)).get("ctc_forward_lanes", [])) for n in (10, 20, 30, 40)]
    lines = [writer.c_source(_chain(n)).count("\n") - k for n, k in zip((10, 20, 30, 40), lanes, strict=True)]
    steps = np.diff(lines)
    assert np.max(np.abs(steps - steps[0])) <= 0.01 * steps[0]
    assert steps[0] <= 200 * 10


def test_one_sin_and_cos_per_revolute_joint_in_each_function_and_one_sincos_call():
    """Each function takes sin and cos of each revolute angle at most once (a continuous joint's are inputs); sincos.

    The Panda: 7 revolute joints, 6 angles read (its first axis is along gravity: no term depends on q1);
    double_pendulum_continuous: none. The compiled two-link library imports
    ``sincos`` and neither ``sin`` nor ``cos``.
    """
    for model, trig in (
        (load_robot("panda", lock=FINGERS).model, 7),
        (load_robot("double_pendulum_continuous").model, 0),
    ):
        for body in writer.function_bodies(model).values():
            text = "\n".join(body)
            assert text.count("sin(") == text.count("cos(") <= trig
            assert all(text.count(f"sin(q[{model.joints[i].idx_q}])") <= 1 for i in range(1, trig + 1))
        counts = generated.operation_count(model)  # live: the Panda's joint 1 turns about gravity, read by nothing
        assert counts["ctc_rnea_sincos"] == counts["ctc_forward_sincos"] == max(0, trig - 1)
    nm = shutil.which("nm")
    assert nm is not None
    path = generated.compiled(load_robot("two_link").model).path
    imported = subprocess.run([nm, "-D", "--undefined-only", str(path)], capture_output=True, text=True, check=True)
    names = {line.split()[-1].split("@")[0] for line in imported.stdout.splitlines() if line.strip()}
    assert "sincos" in names and not {"sin", "cos"} & names


def test_operation_count_of_the_two_link_arm_is_the_hand_count():
    """One ctc_rnea call of the paper's arm is 53 flops, one ctc_forward call 62, each with 2 sincos calls.

    The arm: two joints about y, link frames along −z (joint 2 at p = (0, 0, −0.26)), centres of mass on
    z, inertias diagonal, gravity (0, 0, −9.8), no armature: every linear vector has x and z entries, every
    angular one y alone, and the algorithm's zeros drop out. Counted (+ − × ÷ each one; a negation none;
    a constant product folded at generation time none; a product written twice counted twice):

    RNEA (53). Gravity in frame 1: R1ᵀ(0, 0, 9.8), 2 ×: 2. Body 1: f_x = m1 (a_x − c_z α_y) 3 and
    n_y = I_yy α_y + c_z f_x 3 (its velocity terms are along z or parallel to the axis: no torque): 6.
    v2: ω_y = q̇1 + q̇2 1; R2ᵀ(−p × ω1): (−0.26 q̇1) times c and times s, 2 × 2: 5. a2: R2ᵀ(a1 − p × α1)
    x and z: each (−0.26 q̈1) 1, + 1, × c, × s, + 1: 2 × 5 = 10; v × S q̇2: x and z, 2 × (1 × + 1 +): 4;
    α_y = q̈1 + q̈2 1: 15. f2: I a (x 3, z 1, n_y 3), I v (x 3, z 1), ω × h (x 2, z 2), n_y += v × h
    (2 ×, 1 −, 1 +): 19. Back to joint 1: (R2 f)_x 3, n_y + (p × R2 f)_y 2, τ1 = n1 + that 1: 6.
    2 + 6 + 5 + 15 + 19 + 6 = 53.

    ABA (62).
    Pass 1: ω2 1; v2 as above 4; c2 = v2 × S q̇2, x and z, 1 × each: 2; h = I2 v2 (x 3, z 1);
    p^A2 = v2 ×* h (x 1, z 1, n_y 2 × 1 −: 3); body 1's p^A has no y torque: 0. 1 + 4 + 2 + 4 + 5 = 16.
    Pass 2, joint 2 (a tip: I^A, U, D⁻¹ and I^a are constants): u2 − p^A_y 1;
    p^a = p^A + I^a c2 + U D⁻¹ u (x 2 × 2 +: 4; z 1 × 1 +: 2; n_y: U_y D⁻¹ = 1, I^a's y row 0: 1 +): 7;
    the parent's D1 from X* I^a X: R2 I^a R2ᵀ by the double angle (cos 2θ = c² − s² 3, sin 2θ = 2 c s 2,
    A_xx = mean − half · cos 2θ 2, A_xz = half · sin 2θ 1: 8), the translation by p (A P 2 ×, P A P 1 ×,
    B − A P 1 +, D1 = constant + P A P 1 +: 5): 13; p^a to the parent: (R2 f)_x 3, n_y + (p × R2 f)_y 2: 5;
    joint 1: D1⁻¹ 1 ÷, u1 − n_y 1: 2. 1 + 7 + 13 + 5 + 2 = 28.
    Pass 3: a'1 = R1ᵀ(0, 0, 9.8): 2; q̈1 = (u1' − U1ᵀ a'1) D1⁻¹: U1 · a' 2 × 1 +, 1 −, 1 ×: 5;
    a'2_x = c (a'1_x − 0.26 q̈1) − s a'1_z + c2_x: 3 × 3 +: 6; q̈2 = (u2' − U2ᵀ a'2) D2⁻¹: 2 × 1 +, 1 −, 1 ×:
    5. 2 + 5 + 6 + 5 = 18.
    16 + 28 + 18 = 62.
    """
    counts = generated.operation_count(load_robot("two_link").model)
    assert counts == {"ctc_rnea": 53, "ctc_rnea_sincos": 2, "ctc_forward": 62, "ctc_forward_sincos": 2}


def test_operation_count_counts_what_the_c_says():
    """The counter on planted lines: binary operations and sqrt, no negation, no dead temporary."""
    lines = [
        "  const double t0 = (-v[0]);",  # no operation
        "  const double t1 = ((t0 * (-1.5e-05)) + v[1]);",  # 2, read below
        "  const double t2 = (t1 / 2.0);",  # 1, read by nothing: dead
        "  acc[0] = sqrt((t1 - t0) * t1);",  # 3
    ]
    from ctc.engines.dynamics_writer.algebra import live
    from ctc.engines.dynamics_writer.operations import count_lines

    assert count_lines(live(lines)) == (5, 0)
    assert count_lines(lines) == (6, 0)


# ------------------------------------------------------------------ engine "auto": the build's rule


def test_the_rule_builds_exactly_when_the_run_repays_the_build():
    """Hand-made figures: 1 000 lines, nv = 10, 1 000 + 500 flops: the build is repaid after 33 192 steps.

    build = 0.042 + 2.58e-4 · 1000 + 1.66e-7 · 1000² = 0.466 s; kernel step 1.76 · 10 − 1.23 = 16.37 µs;
    generated step 0.49 + 4.09e-4 · (4 · 1000 + 500) = 2.3305 µs; saving 14.0395 µs: 0.466 / 14.0395e-6 = 33 192.
    """
    assert choice.build_seconds(1000) == pytest.approx(0.466, abs=1e-12)
    assert choice.step_saving_us(10, 1000, 500) == pytest.approx(14.0395, abs=1e-12)
    assert choice.choose(1000, 10, 1000, 500, 33_200).build
    assert not choice.choose(1000, 10, 1000, 500, 33_100).build


def test_the_rule_never_builds_what_saves_nothing():
    """A model whose generated step is no faster (saving ≤ 0) is never built, however long the run."""
    slow = choice.choose(100, 1, 100_000, 0, 10**12)  # kernel 0.53 µs, generated 164 µs
    assert slow.saving_us < 0 and not slow.build


def test_a_run_too_short_for_any_model_is_refused_without_writing_its_c():
    """Two joints: the least C (8 + 8 · 2 = 24 lines) builds in 0.0483 s; a step saves at most 1.80 µs.

    1.76 · 2 − 1.23 − 0.49 = 1.80 µs: 10 000 steps save at most 0.018 s (surely unpaid), 30 000 steps 0.054 s
    (not sure: the C is written and counted). Never sure where the model's own figures would build.
    """
    assert choice.build_seconds(24) == pytest.approx(0.0482876, abs=1e-7)  # 0.042 + 0.006192 + 0.0000956
    assert choice.surely_unpaid(2, 10_000) and not choice.surely_unpaid(2, 30_000)
    models = [
        load_robot("two_link").model,
        load_robot("panda", lock=FINGERS).model,
        *(random_tree(s, 3) for s in range(5)),
    ]
    for model in models:
        for steps in (10, 10**3, 10**5, 10**7):
            assert not (choice.surely_unpaid(model.nv, steps) and generated.build_choice(model, steps).build)


def test_the_rule_bounds_the_compilers_time():
    """AUTO_MAX_LINES is modelled at ≤ 10 s of the compiler (7.6 s); the compiler is stopped at ~4× that."""
    worst = choice.build_seconds(library.AUTO_MAX_LINES)
    assert worst <= 10.0 and library.AUTO_COMPILE_TIMEOUT_S <= 4 * worst + 1.0
    assert library.MAX_SOURCE_LINES > library.AUTO_MAX_LINES


def test_the_rule_on_the_models_own_figures():
    """build_choice writes the C and counts it: its lines are c_source's, its saving the rule's on the counts."""
    model = load_robot("two_link").model
    ours = generated.build_choice(model, 1000)
    counts = generated.operation_count(model)
    assert ours.lines == writer.c_source(model).count("\n")
    assert ours.saving_us == choice.step_saving_us(2, counts["ctc_forward"], counts["ctc_rnea"])
    assert not ours.build  # 1 000 steps save ~2 ms, less than the build's ~60 ms


def _recording_cc(folder: Path) -> tuple[Path, Path]:
    ran = folder / "cc-ran"
    cc = folder / "recording-cc"
    cc.write_text(f'#!/bin/sh\ntouch "{ran}"\nexit 1\n')
    cc.chmod(0o755)
    return cc, ran


def test_auto_runs_the_kernel_without_a_note_on_a_run_too_short_to_repay_the_build(tmp_path, monkeypatch):
    """A fresh cache, a 0.05-s run of the arm: the kernel runs, no note, the compiler never ran.

    With a saving modelled a million times larger, "auto" builds it for the same run.
    """
    from ctc.simulation import simulate

    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    cc, ran = _recording_cc(tmp_path)
    monkeypatch.setenv("CC", str(cc))
    model = load_robot("two_link").model.copy()
    model.inertias[2].mass = 2.0459  # numbers no other test compiled
    robot = load_robot("two_link")
    import dataclasses

    robot = dataclasses.replace(robot, model=model)
    run = simulate(robot, duration=0.05)
    assert (run.info.engine, run.info.engine_note) == ("kernel", None) and not ran.exists()
    monkeypatch.delenv("CC")
    monkeypatch.setattr(choice, "KERNEL_US", (0.0, 1e6))
    assert simulate(robot, duration=0.05).info.engine == "generated"
