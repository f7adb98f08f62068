"""ctc_forward_lanes (ctc.engines.dynamics_writer.lanes): 4 cases a call, each lane bit for bit ctc_forward's."""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import shlex
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from trees import random_tree

from ctc.engines import dynamics_writer as generated
from ctc.engines.dynamics_writer import LANES, library, trust, writer
from ctc.engines.dynamics_writer.lanes import LANES_FUNCTION, lanes_function
from ctc.exceptions import KernelUnavailable
from ctc.robot import load_robot

FUNCTION = ctypes.CFUNCTYPE(None, *(ctypes.POINTER(ctypes.c_double),) * 4)
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


#: The random trees of the tests: (seed, joints).
TREES = [(seed, 2 + seed % 7) for seed in range(12)]


def _ptr(x: np.ndarray):
    return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _unaligned(n: int) -> np.ndarray:
    """An array of ``n`` doubles at an address that is a multiple of 8 but not of 16 (nor 32)."""
    buffer = np.zeros(n + 1)
    out = buffer[1:] if buffer.ctypes.data % 16 == 0 else buffer[:-1]
    assert out.ctypes.data % 16 == 8
    return out


def lane_states(model: pin.Model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, v, u) of LANES different cases, shapes (LANES, nq), (LANES, nv), (LANES, nv).

    Lane 0 random; lane 1 all zeros (q neutral); lane 2 angles just inside ±π, huge velocities and torques;
    lane 3 angles (and slides) of 1e6, velocities of −1e3.
    """
    nv, near_pi = model.nv, np.nextafter(np.pi, 0.0)
    steps = [
        rng.uniform(-3, 3, nv),
        np.zeros(nv),
        near_pi * rng.choice([-1.0, 1.0], nv),
        np.full(nv, 1e6),
    ]
    q = np.array([pin.integrate(model, pin.neutral(model), dq) for dq in steps])
    v = np.array([rng.uniform(-3, 3, nv), np.zeros(nv), rng.uniform(-1e6, 1e6, nv), np.full(nv, -1e3)])
    u = np.array([rng.uniform(-20, 20, nv), np.zeros(nv), rng.uniform(-1e8, 1e8, nv), rng.uniform(-1, 1, nv)])
    return q, v, u


def scalar_and_lanes(forward: int, lanes: int, q: np.ndarray, v: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, ...]:
    """ctc_forward on each lane's case, and ctc_forward_lanes on all of them (unaligned arrays): both (LANES, nv)."""
    one, four = FUNCTION(forward), FUNCTION(lanes)
    nv = v.shape[1]
    want = np.zeros((LANES, nv))
    for lane in range(LANES):
        out = np.zeros(nv)
        one(
            _ptr(np.ascontiguousarray(q[lane])),
            _ptr(np.ascontiguousarray(v[lane])),
            _ptr(np.ascontiguousarray(u[lane])),
            _ptr(out),
        )
        want[lane] = out
    arrays = []
    for x in (q, v, u):
        flat = _unaligned(x.size)
        flat[:] = x.T.ravel()  # entry i of lane l at [i * LANES + l]
        arrays.append(flat)
    acc = _unaligned(nv * LANES)
    acc[:] = np.nan
    four(*(_ptr(x) for x in arrays), _ptr(acc))
    return want, acc.reshape(nv, LANES).T.copy()


def assert_lanes_are_bitwise_scalar(model: pin.Model, rng: np.random.Generator) -> None:
    """On the lanes of :func:`lane_states`: each lane's q̈ has the bits of ctc_forward's, and is pin.aba's."""
    dynamics = generated.compiled(model)
    assert dynamics.forward_lanes != 0
    q, v, u = lane_states(model, rng)
    want, got = scalar_and_lanes(dynamics.forward, dynamics.forward_lanes, q, v, u)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64)), (got, want)
    data = model.createData()
    aba = pin.aba(model, data, q[0], v[0], u[0])
    assert np.max(np.abs(want[0] - aba)) <= 1e-12 * max(1.0, np.max(np.abs(aba)))


def test_the_two_link_arms_lanes_are_ctc_forward_bit_for_bit(rng):
    """The paper's arm: four cases (random, zeros, near ±π with huge v and u, angles of 1e6): the bits agree."""
    for _ in range(20):
        assert_lanes_are_bitwise_scalar(load_robot("two_link").model, rng)


def test_the_pandas_lanes_are_ctc_forward_bit_for_bit(rng):
    """The Panda (fingers locked; its scalar file 1 152 lines), with armature: ctc_forward_lanes, bit for bit."""
    model = load_robot("panda", lock=FINGERS).model
    assert writer.c_source(model).count("\n") - len(writer.function_bodies(model)[LANES_FUNCTION]) == 1152
    model = model.copy()
    model.armature[:] = np.linspace(0.01, 0.05, model.nv)
    for _ in range(20):
        assert_lanes_are_bitwise_scalar(model, rng)


@pytest.mark.parametrize(("seed", "joints"), TREES)
def test_random_trees_lanes_are_ctc_forward_bit_for_bit(seed, joints, rng):
    """Random branching trees (unaligned, continuous, prismatic joints; armature): the bits agree."""
    model = random_tree(seed, joints)
    for _ in range(5):
        assert_lanes_are_bitwise_scalar(model, rng)


def test_the_random_trees_hold_every_joint_kind_and_branch():
    """The trees above hold unaligned revolute, continuous and unaligned prismatic joints, and branch."""
    models = [random_tree(seed, joints) for seed, joints in TREES]
    kinds = {m.joints[i].shortname() for m in models for i in range(1, m.njoints)}
    assert {"JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"} <= kinds
    assert kinds & {"JointModelRUBZ", "JointModelRUBX"}
    assert max(np.bincount(m.parents[1:]).max() for m in models) >= 2


def _compile(source: str, out: Path, *flags: str) -> ctypes.CDLL:
    c_file = out.with_suffix(".c")
    c_file.write_text(source)
    cc = shlex.split(os.environ.get("CC") or "cc")
    subprocess.run([*cc, *library.CFLAGS, *flags, "-o", str(out), str(c_file), "-lm"], check=True, capture_output=True)
    return ctypes.CDLL(str(out))


def _address(lib: ctypes.CDLL, name: str) -> int:
    return int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value or 0)


def test_the_baseline_build_of_the_lanes_is_bit_for_bit_too(tmp_path, rng):
    """The Panda's file compiled without AVX2 (-DCTC_LANES_TARGETS=: SSE2 alone): each lane still ctc_forward's."""
    model = load_robot("panda", lock=FINGERS).model
    lib = _compile(writer.c_source(model), tmp_path / "baseline.so", "-DCTC_LANES_TARGETS=")
    q, v, u = lane_states(model, rng)
    want, got = scalar_and_lanes(_address(lib, "ctc_forward"), _address(lib, LANES_FUNCTION), q, v, u)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_a_lone_cosine_a_lone_sine_and_a_constant_output_are_lanes_too(tmp_path):
    """Planted lines of every form the lanes take: each lane bit for bit the scalar function's.

    A cosine without its sine, a sine without its cosine, a sine before its cosine (one sincos call for the
    two), a cosine taken twice, a constant output.
    """
    forward = [
        "  const double t0 = cos(q[0]);",
        "  const double t1 = sin(q[1]);",
        "  const double t2 = ((t0 * (-1.5e-05)) + (-(v[0] * u[1])));",
        "  const double t3 = sin(q[2]);",
        "  const double t4 = cos(q[2]);",
        "  const double t5 = ((t3 * 1e+16) + t4);",
        "  const double t6 = cos(q[2]);",
        "  acc[0] = (t2 / t1);",
        "  acc[1] = (-0.25);",
        "  acc[2] = (t5 - (t6 * t3));",
    ]
    part = lanes_function(forward)
    assert sum("ctc_sincos4(&q_2, &t4, &t3);" in line for line in part) == 1
    bodies = {"ctc_rnea": [], "ctc_forward": forward, LANES_FUNCTION: part}
    lib = _compile(writer.c_file(bodies), tmp_path / "planted.so")
    q = np.array([[0.3, -2.0, 1.0], [0.0, 3.0, -0.0], [np.pi, -np.pi, np.nextafter(np.pi, 0)], [1e6, -1e6, 1e300]])
    v = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-1e6, 2.0, 0.0], [3.0, 4.0, 5.0]])
    u = np.array([[0.0, 5.0, 1.0]] * LANES)
    want, got = scalar_and_lanes(_address(lib, "ctc_forward"), _address(lib, LANES_FUNCTION), q, v, u)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
    assert np.all(got[:, 1] == -0.25)


@pytest.mark.parametrize(
    "line",
    ["  const double t3 = sqrt(t1);", "  const double t3 = (t1 * a[0]);", "  tau[0] = t1;", "  acc[0] = t1 % 2;"],
)
def test_a_line_outside_the_grammar_is_refused(line):
    """A call, an array, an output or an operator the lanes do not know: ValueError naming the line."""
    with pytest.raises(ValueError, match="lanes"):
        lanes_function(["  const double t1 = cos(q[0]);", line])


def test_files_over_the_lanes_bound_have_no_lanes_and_its_lines_count_in_the_file():
    """A 30-joint chain (5 384 lines) has no ctc_forward_lanes, the Panda does; c_source's lines are the bodies'.

    The build's rule counts the file's lines (lanes included) from function_bodies and FILE_LINES.
    """
    from ctc.bench.chain import chain_model

    for model, lanes in ((chain_model(30), False), (load_robot("panda", lock=FINGERS).model, True)):
        bodies = writer.function_bodies(model)
        source = writer.c_source(model)
        assert (LANES_FUNCTION in bodies) == lanes == (f"void {LANES_FUNCTION}(" in source)
        assert source.count("\n") == sum(len(b) for b in bodies.values()) + writer.FILE_LINES - 1
        assert generated.build_choice(model, 1).lines == source.count("\n")
        scalar = source.count("\n") - len(bodies.get(LANES_FUNCTION, []))
        assert (scalar <= writer.LANES_MAX_LINES) == lanes


def test_a_model_that_fits_only_without_its_lanes_is_written_without_them():
    """The least bound the arm's scalar file is written under (as before the lanes): written, without lanes.

    Its lanes are written from a bound of the scalar file's lines and theirs (100 + 66 listed lines) on.
    """
    model = load_robot("two_link").model
    full = writer.function_bodies(model)
    scalar = {name: body for name, body in full.items() if name != LANES_FUNCTION}

    def written(bound: int) -> dict[str, list[str]] | None:
        try:
            return writer.function_bodies(model, max_lines=bound)
        except KernelUnavailable:
            return None

    least = next(bound for bound in range(1, 400) if written(bound) is not None)
    assert written(least) == scalar and writer.c_source(model, max_lines=least).count("\n") == 99
    both = sum(len(body) for body in full.values()) + writer.FILE_LINES
    assert least < both and written(both) == full and written(both - 1) == scalar


def _arm(gravity: float) -> pin.Model:
    return load_robot("two_link", gravity=gravity).model


def test_a_model_over_the_lanes_bound_still_builds_and_loads_from_the_cache(tmp_path, monkeypatch, rng):
    """Lanes bound below the arm's 99 lines: built without lanes (forward_lanes 0), ABA right; loaded so again."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(writer, "LANES_MAX_LINES", 50)
    model = _arm(6.31)
    built = generated.compiled(model)
    assert built.compiled_now and built.forward_lanes == 0 and built.forward != 0
    facts = json.loads(built.path.with_suffix(".json").read_text())
    assert facts["functions"] == ["ctc_rnea", "ctc_forward", "ctc_rnea_trig", "ctc_forward_trig"]
    monkeypatch.setattr(library, "_LOADED", {})
    again = generated.compiled(model)
    assert not again.compiled_now and again.forward_lanes == 0
    q, v, u = lane_states(model, rng)
    acc = np.zeros(2)
    FUNCTION(again.forward)(_ptr(q[0]), _ptr(v[0]), _ptr(u[0]), _ptr(acc))
    assert np.allclose(acc, pin.aba(model, model.createData(), q[0], v[0], u[0]), rtol=1e-12, atol=1e-12)


def _replace_library(path: Path, model: pin.Model, functions: list[str] | None) -> None:
    """Put in ``path`` the model's C without ctc_forward_lanes, with a record listing ``functions`` (None: no list)."""
    bodies = {name: body for name, body in writer.function_bodies(model).items() if name != LANES_FUNCTION}
    _compile(writer.c_file(bodies), path.with_name("scalar.so"))
    path.with_name("scalar.so").replace(path)
    path.chmod(0o600)
    data = path.read_bytes()
    record = {"key": generated.model_key(model), "size": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    if functions is not None:
        record["functions"] = functions
    path.with_suffix(".json").write_text(json.dumps(record))
    path.with_suffix(".json").chmod(0o600)


@pytest.mark.parametrize(("listed", "gravity"), [("all", 6.32), ("none", 6.33), ("other", 6.34)])
def test_a_cached_library_without_the_lanes_its_record_promises_is_rebuilt(tmp_path, monkeypatch, rng, listed, gravity):
    """A library lacking ctc_forward_lanes whose record lists it, lists no functions or others: rebuilt, with lanes."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    model = _arm(gravity)
    path = generated.compiled(model).path
    functions = {"all": [*trust.SYMBOLS, trust.LANES_SYMBOL], "none": None, "other": [*trust.SYMBOLS, "ctc_x"]}
    _replace_library(path, model, functions[listed])
    monkeypatch.setattr(library, "_LOADED", {})
    rebuilt = generated.compiled(model)
    assert rebuilt.compiled_now and rebuilt.forward_lanes != 0
    q, v, u = lane_states(model, rng)
    want, got = scalar_and_lanes(rebuilt.forward, rebuilt.forward_lanes, q, v, u)
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_a_cached_library_whose_record_lists_no_lanes_is_loaded_without_them(tmp_path, monkeypatch):
    """The record says what the C had: a library of the two scalar functions, recorded so, loads (forward_lanes 0)."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    model = _arm(6.35)
    path = generated.compiled(model).path
    _replace_library(path, model, list(trust.SYMBOLS))
    monkeypatch.setattr(library, "_LOADED", {})
    loaded = generated.compiled(model)
    assert not loaded.compiled_now and loaded.forward_lanes == 0 and loaded.forward != 0
