"""Cases in lockstep: a batch on generated code runs 4 cases per call of the plant's forward dynamics (SIMD lanes).

Each lane's result is the scalar function's bit for bit, so a batch's records equal the cases run one by one,
whatever mix of plant terms, sensors, control modes and lengths the batch holds, and however its cases finish.
The driver is checked with a stand-in lanes function (the scalar one, lane by lane, through ctypes) that can be
made wrong, so the tests see that the lanes are used; then with the generated lanes of the two-link arm.
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from ctc.engines import kernel
from ctc.engines.contract import RECORD_FIELDS, LoopOutput
from ctc.memo import Memo
from ctc.spec.run_spec import RunSpec
from ctc.sweeps.prepare import prepare

LANES = 4
_DOUBLES = ctypes.POINTER(ctypes.c_double)
_DYN = ctypes.CFUNCTYPE(None, _DOUBLES, _DOUBLES, _DOUBLES, _DOUBLES)

#: Cases on one plant and one controller model: plant terms, sensor, control mode, length and gains differ.
CASES = [
    {"controller": {"kp": 40.0, "kd": 12.6}},
    {"controller": {"kp": 160.0, "kd": 25.0}, "simulation": {"duration": 0.13}},
    {"plant": {"coulomb": [0.3, 0.2], "viscous": [0.1, 0.1]}},  # sub-steps near velocity reversals
    {"plant": {"coulomb": [0.3, 0.2]}, "simulation": {"friction_step": "implicit"}},
    {"plant": {"actuator_time_constant": 0.004, "torque_limit": [3.0, 2.0]}},
    {"simulation": {"control_period": 0.002}, "sensor": {"position_noise": 1e-4, "velocity": "difference"}},
    {"plant": {"disturbance": {"kind": "noise", "std": 0.3, "bandwidth_hz": 20.0}}},
    {"controller": {"kp": 1e7, "kd": 10.0}},  # diverges early: its lane is refilled
    {"simulation": {"duration": 0.05}},
]


def _spec(case: dict) -> RunSpec:
    sections = {"simulation": {"duration": 0.3, "engine": "generated", "initial_error": 0.05}}
    for key, value in case.items():
        sections[key] = {**sections.get(key, {}), **value}
    if "friction_step" in sections["simulation"]:
        sections.setdefault("plant", {})["friction_step"] = sections["simulation"].pop("friction_step")
    return RunSpec.from_dict(sections)


@pytest.fixture(scope="module")
def inputs():
    """The inputs of CASES, built on one memo (one plant model object, one controller model object)."""
    memo = Memo()
    return [prepare(_spec(case), memo).inp for case in CASES]


def stand_in(scalar: int, nq: int, nv: int, error: float = 0.0):
    """A lanes function evaluating the scalar one lane by lane (plus ``error`` on every acc: a wrong one)."""
    one = _DYN(scalar)

    def lanes(q, v, u, acc) -> None:
        arrays = [np.ctypeslib.as_array(x, shape=(n * LANES,)) for x, n in ((q, nq), (v, nv), (u, nv), (acc, nv))]
        for lane in range(LANES):
            ql, vl, ul = (np.ascontiguousarray(x[lane::LANES]) for x in arrays[:3])
            out = np.empty(nv)
            one(*(x.ctypes.data_as(_DOUBLES) for x in (ql, vl, ul, out)))
            arrays[3][lane::LANES] = out + error

    return _DYN(lanes)


@pytest.fixture
def with_lanes(monkeypatch):
    """A function installing a stand-in lanes function (its argument: the error it adds) for the generated plant."""
    made: dict[int, object] = {}  # one callback per scalar function (the batch's cases share it), kept alive

    def install(error: float = 0.0):
        original = kernel.generated_addresses

        def generated(inp, law):
            out = original(inp, law)
            scalar = out["plant_forward"]
            if scalar not in made:
                made[scalar] = stand_in(scalar, inp.plant.nq, inp.plant.nv, error)
            return {**out, "plant_forward_lanes": ctypes.cast(made[scalar], ctypes.c_void_p).value}

        monkeypatch.setattr(kernel, "generated_addresses", generated)

    return install


def same(a: LoopOutput, b: LoopOutput) -> bool:
    """Status, rows and every record array equal to the bit."""
    if (a.status, a.rows) != (b.status, b.rows):
        return False
    return all(np.array_equal(getattr(a, k), getattr(b, k), equal_nan=True) for k in RECORD_FIELDS)


def test_the_cases_share_one_plant_and_one_controller_model(inputs):
    """The batch's premise: one plant model object, one controller model object, generated code."""
    assert len({id(inp.plant) for inp in inputs}) == 1 and all(inp.generated for inp in inputs)
    assert len({id(inp.controller.kernel_law().model) for inp in inputs}) == 1


def test_a_batch_in_lanes_equals_its_cases_one_by_one(inputs, with_lanes):
    """Nine cases (friction sub-steps, implicit steps, lag, limits, noise, a diverging one) on 1 and 2 threads."""
    alone = [kernel.run_loop(inp) for inp in inputs]
    assert {out.status for out in alone} == {"completed", "diverged"}
    with_lanes()
    for threads in (1, 2):
        batch = kernel.run_batch(inputs, threads=threads)
        assert [same(a, b) for a, b in zip(batch, alone, strict=True)] == [True] * len(inputs)


def test_the_lanes_are_used_and_not_without_them(inputs, with_lanes):
    """A wrong lanes function changes every case's record; lanes=False and a single case never call it."""
    alone = [kernel.run_loop(inp) for inp in inputs]
    with_lanes(error=1e-9)
    batch = kernel.run_batch(inputs, threads=1)
    assert not any(same(a, b) for a, b in zip(batch, alone, strict=True) if a.rows > 1)
    one_by_one = kernel.run_batch(inputs, threads=1, lanes=False)
    assert all(same(a, b) for a, b in zip(one_by_one, alone, strict=True))
    assert same(kernel.run_batch(inputs[:1], threads=1)[0], alone[0])  # a batch of one: the scalar path


def test_fewer_cases_than_lanes_run_in_lanes(inputs, with_lanes):
    """Two cases: two lanes busy, two idle (their slots filled, their results unread)."""
    with_lanes()
    batch = kernel.run_batch(inputs[:2], threads=1)
    assert all(same(a, kernel.run_loop(inp)) for a, inp in zip(batch, inputs[:2], strict=True))


def test_the_generated_lanes_of_a_six_joint_arm_give_the_cases_one_by_one():
    """The UR5's library has ctc_forward_lanes and a batch uses it: the records of the cases alone, and lanes=False.

    The two-link arm's batch runs one by one (fewer than LANES_MIN_NV joints: lanes would cost more than they save).
    """
    from ctc.engines.dynamics_writer import compiled

    memo = Memo()
    base = {"robot": {"source": "ur5"}, "simulation": {"duration": 0.1, "engine": "generated", "initial_error": 0.05},
            "trajectory": {"kind": "sinusoid", "amplitude": 0.2, "frequency_hz": 0.5,
                           "offset": [0.0, -1.5, 1.5, 0.0, 0.0, 0.0]}}  # fmt: skip
    gains = [{"kp": kp, "kd": kd} for kp in (40.0, 90.0, 250.0) for kd in (12.0, 30.0)]
    ur5 = [prepare(RunSpec.from_dict({**base, "controller": g}), memo).inp for g in gains]
    assert ur5[0].plant.nv >= kernel.LANES_MIN_NV and compiled(ur5[0].plant).forward_lanes != 0
    assert kernel.generated_addresses(ur5[0], ur5[0].controller.kernel_law())["plant_forward_lanes"] != 0
    alone = [kernel.run_loop(inp) for inp in ur5]
    for lanes in (True, False):
        batch = kernel.run_batch(ur5, threads=2, lanes=lanes)
        assert [same(a, b) for a, b in zip(batch, alone, strict=True)] == [True] * len(ur5)
    arm = prepare(_spec({}), Memo()).inp
    assert kernel.generated_addresses(arm, arm.controller.kernel_law())["plant_forward_lanes"] == 0
