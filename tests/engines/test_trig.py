"""The cos and sin of q computed once per configuration, for the law's RNEA and the plant's forward dynamics.

Each generated function has a ``*_trig`` twin that reads the cos and sin of the revolute joints' angles from an
array (cos q[k] at ``trig[2k]``, sin q[k] at ``trig[2k + 1]``). Given libm's values, the twin's result is the
plain function's bit for bit; the kernel computes them once for a configuration both functions are called at
(an RK4 stage's: the law at the measured state, the plant at the true one), so a record is the same with the
sharing and without it, whatever the law, the control mode, the sensor or the joints.
"""

from __future__ import annotations

import ctypes
import ctypes.util

import numpy as np
import pinocchio as pin
import pytest
from trees import random_tree

from ctc.engines import kernel
from ctc.engines.contract import RECORD_FIELDS, LoopOutput
from ctc.engines.dynamics_writer import compiled, trig_coordinates
from ctc.memo import Memo
from ctc.robot import load_robot
from ctc.spec.run_spec import RunSpec
from ctc.sweeps.prepare import prepare

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
PLAIN = ctypes.CFUNCTYPE(None, *(_DOUBLE_P,) * 4)
TRIG = ctypes.CFUNCTYPE(None, *(_DOUBLE_P,) * 5)
LIBM = ctypes.CDLL(ctypes.util.find_library("m"))
LIBM.sincos.argtypes = [ctypes.c_double, _DOUBLE_P, _DOUBLE_P]
LIBM.sincos.restype = None

#: Random trees (revolute about x, y, z and unaligned axes, continuous and prismatic joints): (seed, joints).
TREES = [(seed, 2 + seed % 7) for seed in range(12)]


def _ptr(x: np.ndarray):
    return x.ctypes.data_as(_DOUBLE_P)


def libm_trig(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """The trig array of q by libm's sincos (zeros where no revolute joint's angle is), shape (2 nq,)."""
    out = np.zeros(2 * model.nq)
    for k in trig_coordinates(model):
        s, c = ctypes.c_double(), ctypes.c_double()
        LIBM.sincos(float(q[k]), ctypes.byref(s), ctypes.byref(c))
        out[2 * k], out[2 * k + 1] = c.value, s.value
    return out


def states(model: pin.Model, rng: np.random.Generator):
    """(q, x, y): random, zero (q neutral), angles just inside ±π, angles of 1e6 (argument reduction's hard part)."""
    nv = model.nv
    near_pi = np.nextafter(np.pi, 0.0) * rng.choice([-1.0, 1.0], nv)
    for dq, scale in ((rng.uniform(-3, 3, nv), 3.0), (np.zeros(nv), 0.0), (near_pi, 1e6), (np.full(nv, 1e6), 1e3)):
        yield pin.integrate(model, pin.neutral(model), dq), scale * rng.normal(size=nv), 20 * rng.normal(size=nv)


def _models() -> list[tuple[str, pin.Model]]:
    panda = load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"])
    return [("two_link", load_robot("two_link").model), ("panda", panda.model)] + [
        (f"tree {seed}", random_tree(seed, n)) for seed, n in TREES
    ]


@pytest.mark.parametrize(("name", "model"), _models(), ids=lambda x: x if isinstance(x, str) else "")
def test_each_trig_function_given_libms_values_is_the_plain_function_bit_for_bit(name, model):
    """ctc_rnea_trig and ctc_forward_trig on libm's sincos of q: ctc_rnea's and ctc_forward's results, to the bit."""
    lib = compiled(model)
    pairs = ((PLAIN(lib.rnea), TRIG(lib.rnea_trig)), (PLAIN(lib.forward), TRIG(lib.forward_trig)))
    rng = np.random.default_rng(7)
    checked = 0
    for q, x, y in states(model, rng):
        trig = libm_trig(model, q)
        for plain, twin in pairs:
            out, twin_out = np.empty(model.nv), np.empty(model.nv)
            plain(_ptr(q), _ptr(x), _ptr(y), _ptr(out))
            twin(_ptr(q), _ptr(trig), _ptr(x), _ptr(y), _ptr(twin_out))
            assert twin_out.tobytes() == out.tobytes()
            checked += 1
        wrong = trig.copy()
        wrong[::2] *= -1.0  # a wrong cos: the twin reads the array (unless no joint is revolute)
        if trig_coordinates(model) and np.any(trig[::2]):
            twin, out = pairs[1][1], np.empty(model.nv)
            twin(_ptr(q), _ptr(wrong), _ptr(x), _ptr(y), _ptr(out))
            assert out.tobytes() != twin_out.tobytes()
    assert checked == 8


#: Runs on the two-link arm (RunSpec sections over a 0.3-s generated run), one per law, mode and sensor.
CASES = {
    "ctc continuous": {},
    "ctc sampled": {"simulation": {"control_period": 0.002}},
    "ctc noisy sensor": {"sensor": {"position_noise": 1e-4, "encoder_counts": 4096}},
    "ctc sampled, difference": {"simulation": {"control_period": 0.002}, "sensor": {"velocity": "difference"}},
    "feedforward": {"controller": {"kind": "feedforward"}},
    "pd_gravity": {"controller": {"kind": "pd_gravity"}},
    "ctc friction, lag": {"plant": {"coulomb": [0.3, 0.2], "actuator_time_constant": 0.004}},
    "ctc implicit friction": {"plant": {"coulomb": [0.3, 0.2], "friction_step": "implicit"}},
    "ctc payload": {"plant": {"payload": {"link": "link2", "mass": 0.5}}},
}


def _spec(sections: dict, robot: dict | None = None) -> RunSpec:
    out: dict = {"simulation": {"duration": 0.3, "engine": "generated", "initial_error": 0.05}}
    for key, value in sections.items():
        out[key] = {**out.get(key, {}), **value}
    if robot is not None:
        out.update(robot)
    return RunSpec.from_dict(out)


def same(a: LoopOutput, b: LoopOutput) -> bool:
    """Status, rows and every record array equal to the bit."""
    if (a.status, a.rows) != (b.status, b.rows):
        return False
    return all(np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True) for k in RECORD_FIELDS)


def _run_both(monkeypatch, inp) -> tuple[LoopOutput, LoopOutput]:
    shared = kernel.run_loop(inp)
    monkeypatch.setattr(kernel, "SHARE_TRIG", False)
    alone = kernel.run_loop(inp)
    monkeypatch.setattr(kernel, "SHARE_TRIG", True)
    return shared, alone


@pytest.mark.parametrize("case", list(CASES))
def test_a_record_is_the_same_with_the_trig_shared_and_without(monkeypatch, case):
    """Every law, control mode, sensor and plant term of CASES: the record bit for bit, with and without sharing."""
    inp = prepare(_spec(CASES[case]), Memo()).inp
    addresses = kernel.generated_addresses(inp, inp.controller.kernel_law())
    assert addresses["plant_forward_trig"] != 0 and addresses["trig_coordinates"] == [0, 1]
    assert (addresses["law_rnea_trig"] != 0) == (inp.controller.kernel_law().kind in kernel.TRIG_LAW_KINDS)
    shared, alone = _run_both(monkeypatch, inp)
    assert shared.rows > 1 and same(shared, alone)


def test_the_trig_functions_run_when_shared(monkeypatch):
    """Withholding the coordinates (the cache then fills no cos, sin) changes the record: the twins are what run."""
    inp = prepare(_spec({}), Memo()).inp
    original = kernel.generated_addresses
    shared = kernel.run_loop(inp)
    monkeypatch.setattr(kernel, "generated_addresses", lambda i, law: {**original(i, law), "trig_coordinates": []})
    assert not same(kernel.run_loop(inp), shared)


UR5 = {"robot": {"source": "ur5"}, "trajectory": {"kind": "sinusoid", "amplitude": 0.2, "frequency_hz": 0.5,
                                                  "offset": [0.0, -1.5, 1.5, 0.0, 0.0, 0.0]}}  # fmt: skip


@pytest.mark.parametrize("source", ["double_pendulum_continuous", "panda"])
def test_the_same_on_continuous_and_prismatic_joints(monkeypatch, source):
    """Continuous joints and a prismatic one: records bit for bit.

    A continuous joint's cos and sin are entries of q (nothing to compute); the Panda keeps its first finger, a
    prismatic joint (nothing to compute for it; the second, its mimic, locked), and its 7 revolute angles are shared.
    """
    robot = {"source": source, **({"lock": ["panda_finger_joint2"]} if source == "panda" else {})}
    inp = prepare(_spec({}, {"robot": robot}), Memo()).inp
    revolute = trig_coordinates(inp.plant)
    assert (revolute == ()) == (source == "double_pendulum_continuous") and inp.plant.nq == (8 if revolute else 4)
    assert kernel.generated_addresses(inp, inp.controller.kernel_law())["trig_coordinates"] == list(revolute)
    shared, alone = _run_both(monkeypatch, inp)
    assert shared.rows > 1 and same(shared, alone)


def test_a_batch_in_lanes_is_the_same_with_the_trig_shared_and_without(monkeypatch):
    """The UR5's batch in lanes (the plant's forward in lanes, the law's RNEA on the shared trig): bit for bit."""
    memo = Memo()
    gains = [{"kp": kp, "kd": kd} for kp in (40.0, 250.0) for kd in (12.0, 30.0)] + [{"kp": 90.0, "kd": 19.0}]
    inputs = [prepare(_spec({"controller": g}, UR5), memo).inp for g in gains]
    assert kernel.generated_addresses(inputs[0], inputs[0].controller.kernel_law())["plant_forward_lanes"] != 0
    shared = kernel.run_batch(inputs, threads=2)
    monkeypatch.setattr(kernel, "SHARE_TRIG", False)
    alone = kernel.run_batch(inputs, threads=2)
    assert [same(a, b) for a, b in zip(shared, alone, strict=True)] == [True] * len(inputs)
