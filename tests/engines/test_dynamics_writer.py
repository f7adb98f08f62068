"""Generated dynamics (ctc.engines.dynamics_writer): Pinocchio's RNEA and ABA, and the kernel's records, to 1e-12."""

from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import records
from hypothesis import HealthCheck, given, settings
from strategies import random_mixed_chain_urdf
from urdf_text import joint, link, robot

from ctc.cli import main
from ctc.controller import make_controller
from ctc.engines import dynamics_writer as generated
from ctc.exceptions import KernelUnavailable
from ctc.gains import Gains
from ctc.names import JOINT_SPACE_KINDS
from ctc.plant.disturbance import Disturbance
from ctc.plant.payload import parse_payload_flag
from ctc.plant.perturb import Perturbation
from ctc.plant.plant import build_plant
from ctc.plant.sensor import Sensor
from ctc.robot import Robot, load_robot, two_link_urdf_path
from ctc.runs.run import build_run
from ctc.simulation import simulate
from ctc.spec.run_spec import RunSpec
from ctc.sweeps import sweep

FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
ROBOTS = {
    "two_link": lambda: load_robot("two_link"),
    "panda7": lambda: load_robot("panda", lock=FINGERS),
    "double_pendulum_continuous": lambda: load_robot("double_pendulum_continuous"),
}
MIXED = robot(  # a tree: revolute about x, an unaligned axis, continuous about z, a prismatic one, a fixed tool
    link("base", inertial=False),
    link("a"),
    link("b", com="0.05 0 -0.1"),
    link("c"),
    link("d"),
    link("e", com="0.02 0.03 -0.1"),
    link("tool", mass=0.2),
    joint("ja", "base", "a", axis="1 0 0"),
    joint("jb", "a", "b", axis="0.6 0 0.8"),
    joint("jc", "a", "c", kind="prismatic", axis="0 0.6 0.8", xyz="0.1 0.2 -0.3"),
    joint("jd", "c", "d", kind="continuous", axis="0 0 1", xyz="0.1 0 -0.2"),
    joint("je", "d", "e", kind="continuous", axis="0.48 0.6 0.64", xyz="0 0.1 -0.2"),
    joint("jt", "e", "tool", kind="fixed", xyz="0 0 -0.1"),
)
FUNCTION = ctypes.CFUNCTYPE(None, *(ctypes.POINTER(ctypes.c_double),) * 4)


def robot_from_text(urdf: str) -> Robot:
    """The robot of a URDF text (written to a temporary file, loaded with ctc's checks)."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "robot.urdf"
        path.write_text(urdf)
        return load_robot(path)


def _mixed() -> Robot:
    return robot_from_text(MIXED)


def _ptr(x: np.ndarray):
    return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def _random_state(model: pin.Model, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A configuration on the model's manifold (continuous joints on the unit circle) and a velocity."""
    q = pin.integrate(model, pin.neutral(model), rng.uniform(-3, 3, model.nv))
    return q, rng.uniform(-3, 3, model.nv)


def assert_functions_equal_pinocchio(model: pin.Model, rng: np.random.Generator, states: int) -> None:
    """ctc_rnea = pin.rnea and ctc_forward = pin.aba at random states, ≤ 1e-12 relative to each result's scale."""
    dynamics = generated.compiled(model)
    rnea, forward = FUNCTION(dynamics.rnea), FUNCTION(dynamics.forward)
    data = model.createData()
    for _ in range(states):
        q, v = _random_state(model, rng)
        a, u = rng.uniform(-5, 5, model.nv), rng.uniform(-20, 20, model.nv)
        tau, acc = np.zeros(model.nv), np.zeros(model.nv)
        rnea(_ptr(q), _ptr(v), _ptr(a), _ptr(tau))
        want_tau = pin.rnea(model, data, q, v, a)
        assert np.max(np.abs(tau - want_tau)) <= 1e-12 * max(1.0, np.max(np.abs(want_tau)))
        forward(_ptr(q), _ptr(v), _ptr(u), _ptr(acc))
        want_acc = pin.aba(model, data, q, v, u)
        assert np.max(np.abs(acc - want_acc)) <= 1e-12 * max(1.0, np.max(np.abs(want_acc)))


@pytest.mark.parametrize("name", [*ROBOTS, "mixed"])
def test_rnea_and_forward_dynamics_equal_pinocchios(name, rng):
    """At 200 random states, with armature and rotor inertia set: τ = pin.rnea and q̈ = pin.aba to 1e-12.

    Pinocchio's RNEA and ABA include ``model.armature`` and ignore ``model.rotorInertia``; so do ours.
    """
    model = (_mixed() if name == "mixed" else ROBOTS[name]()).model.copy()
    model.armature[:] = np.linspace(0.01, 0.05, model.nv)
    model.rotorInertia[:] = 0.3
    model.rotorGearRatio[:] = 5.0
    assert_functions_equal_pinocchio(model, rng, 200)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(urdf=random_mixed_chain_urdf(min_joints=2, max_joints=5))
def test_random_mixed_chains_equal_pinocchio(urdf, rng):
    """Random chains of revolute, prismatic, continuous and fixed joints: RNEA and ABA as Pinocchio's (1e-12)."""
    model = pin.buildModelFromXML(urdf)
    assert_functions_equal_pinocchio(model, rng, 20)


def _controller(target: Robot, kind: str, compensation: str | None = None):
    return make_controller(
        kind, target.copy(), Gains.from_values(40.0, 12.6, target.nv), friction_compensation=compensation
    )


def assert_same_record(a, b, tol: float = 1e-12) -> None:
    """Two records of more than one row agree field by field within ``tol`` (:func:`records.assert_same_record`)."""
    assert len(a.t) > 1
    records.assert_same_record(a, b, tol)


@pytest.mark.parametrize("period", [None, 1e-3], ids=["continuous", "sampled"])
@pytest.mark.parametrize("kind", JOINT_SPACE_KINDS)  # task_space: tests/controller/test_task_space.py
@pytest.mark.parametrize("name", [*ROBOTS, "mixed"])
def test_generated_engine_gives_the_kernels_record(name, kind, period):
    """engine="generated": the record of the kernel on Pinocchio (≤ 1e-12 relative), every controller kind."""
    target = _mixed() if name == "mixed" else ROBOTS[name]()
    ctrl = _controller(target, kind)
    kwargs = {"duration": 0.3, "control_period": period, "initial_error": 0.05, "allow_limits": True}
    ours = simulate(target, ctrl, engine="generated", **kwargs)
    base = simulate(target, ctrl, engine="kernel", **kwargs)
    assert ours.info.engine == "generated" and base.info.engine == "kernel"
    assert len(ours.t) == 301
    assert_same_record(ours, base)


@pytest.mark.parametrize("period", [None, 1e-3], ids=["continuous", "sampled"])
def test_generated_engine_with_armature(period):
    """Rotor armature on the plant's and the controller's model (the Panda): the kernel's record (1e-12)."""
    panda = ROBOTS["panda7"]()
    model = panda.model.copy()
    model.armature[:] = np.linspace(0.05, 0.2, model.nv)
    target = dataclasses.replace(panda, model=model)
    assert generated.model_key(model) != generated.model_key(panda.model)
    ctrl = _controller(target, "ctc")
    kwargs = {"duration": 0.3, "control_period": period, "initial_error": 0.05}
    assert_same_record(simulate(target, ctrl, engine="generated", **kwargs), simulate(target, ctrl, **kwargs))


@settings(max_examples=6, deadline=None)
@given(urdf=random_mixed_chain_urdf(min_joints=2, max_joints=4))
def test_generated_engine_on_random_mixed_chains(urdf):
    """A random chain with prismatic and continuous joints: the generated engine's record is the kernel's."""
    target = robot_from_text(urdf)
    ctrl = _controller(target, "ctc")
    kwargs = {"duration": 0.1, "initial_error": 0.02, "allow_limits": True}
    assert_same_record(simulate(target, ctrl, engine="generated", **kwargs), simulate(target, ctrl, **kwargs))


@pytest.fixture(scope="module")
def two_link_with_friction(tmp_path_factory) -> Robot:
    """The paper's arm with <dynamics damping="0.8" friction="0.4"/> on both joints."""
    text = two_link_urdf_path().read_text().replace("</joint>", '  <dynamics damping="0.8" friction="0.4"/>\n</joint>')
    path = tmp_path_factory.mktemp("friction") / "two_link_friction.urdf"
    path.write_text(text)
    return load_robot(path, gravity=9.8)


def full_plant(target: Robot, payload_link: str):
    """Every plant term: viscous and Coulomb friction, payload, perturbation, disturbances, torque limit, lag."""
    nv = target.nv
    dist = [Disturbance("constant", value=0.2), Disturbance("noise", std=0.05, bandwidth_hz=20.0, seed=3)]
    limit = np.where(np.isfinite(target.effort_limits()), 0.8 * target.effort_limits(), 5.0)
    return build_plant(target, viscous=[0.3] * nv, coulomb=[0.2] * nv, coulomb_smoothing=2e-3,
                       payload=[parse_payload_flag(f"0.3@{payload_link}")], perturb=Perturbation(5.0, 7),
                       disturbance=dist, torque_limit=limit, actuator_time_constant=3e-3)  # fmt: skip


@pytest.mark.parametrize("compensation", ["model", "desired", "none"])
@pytest.mark.parametrize("kind", JOINT_SPACE_KINDS)  # task_space: tests/controller/test_task_space.py
@pytest.mark.parametrize("period", [None, 2e-3], ids=["continuous", "sampled"])
def test_generated_engine_with_every_plant_term(two_link_with_friction, kind, compensation, period):
    """Friction, payload, limits, lag (and sensor noise, encoder, filter, a delay when sampled): = the kernel."""
    target = two_link_with_friction
    plant = full_plant(target, "link2")
    assert generated.model_key(plant.robot.model) != generated.model_key(target.model)  # the payload's plant
    sensor, delay = None, 0
    if period is not None:
        sensor = Sensor(position_noise=1e-4, encoder_counts=4096, velocity="difference", velocity_filter_hz=100.0,
                        seed=1)  # fmt: skip
        delay = 2
    ctrl = _controller(target, kind, compensation)
    runs = [
        simulate(plant, ctrl, duration=0.4, control_period=period, engine=e, sensor=sensor, delay_periods=delay)
        for e in ("generated", "kernel")
    ]
    assert_same_record(*runs)
    assert runs[0].info.saturated_share == runs[1].info.saturated_share


@pytest.mark.parametrize("period", [None, 1e-3], ids=["continuous", "sampled"])
def test_generated_engine_with_the_full_plant_on_the_panda(period):
    """The Panda with every plant term and sensor noise: the generated engine's record is the kernel's."""
    target = ROBOTS["panda7"]()
    plant = full_plant(target, "panda_link7")
    sensor = Sensor(position_noise=1e-4, encoder_counts=4096, seed=2)
    ctrl = _controller(target, "ctc", "model")
    runs = [
        simulate(plant, ctrl, duration=0.3, control_period=period, engine=e, sensor=sensor)
        for e in ("generated", "kernel")
    ]
    assert_same_record(*runs)


def test_the_cache_is_keyed_by_the_models_numbers():
    """The same numbers give the same library (compiled once); another mass or armature gives another key."""
    model = load_robot("two_link").model
    first, again = generated.compiled(model), generated.compiled(model.copy())
    assert first is again and first.path.is_file() and generated.model_key(model) in first.path.name
    heavier, geared = model.copy(), model.copy()
    heavier.inertias[1].mass *= 1.5
    geared.armature[:] = 0.1
    assert len({generated.model_key(m) for m in (model, heavier, geared)}) == 3
    assert first.path.parent == generated.cache_folder()


_LOAD = textwrap.dedent(
    """
    import json, sys
    from ctc.engines import dynamics_writer as generated
    from ctc.robot import load_robot
    d = generated.compiled(load_robot(sys.argv[1]).model)
    print(json.dumps({"path": str(d.path), "compiled_now": d.compiled_now}))
    """
)


def _load_in_process(name: str, env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", _LOAD, name], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def _script(path: Path, body: str) -> Path:
    path.write_text("#!/bin/sh\n" + body)
    path.chmod(0o755)
    return path


def test_a_library_in_the_cache_is_loaded_without_the_compiler(tmp_path):
    """First use compiles; later processes load the cached library and never call $CC (a failing one here)."""
    env = {**os.environ, "CTC_CACHE": str(tmp_path / "cache")}
    first = _load_in_process("two_link", env)
    out, err = first.communicate(timeout=120)
    assert first.returncode == 0, err
    assert '"compiled_now": true' in out
    failing = _script(tmp_path / "failing-cc", "echo 'this compiler always fails' >&2\nexit 1\n")
    second = _load_in_process("two_link", {**env, "CC": str(failing)})
    out, err = second.communicate(timeout=120)
    assert second.returncode == 0, err
    assert '"compiled_now": false' in out
    third = _load_in_process("double_pendulum_continuous", {**env, "CC": str(failing)})  # not cached: $CC runs
    out, err = third.communicate(timeout=120)
    assert third.returncode != 0 and "this compiler always fails" in err and "KernelUnavailable" in err


def test_two_processes_compiling_the_same_model_at_once_both_succeed(tmp_path):
    """Two processes compile the same model at the same moment (a $CC that waits for both): both load it.

    Each compiles in its own temporary folder and moves its library and its record into place atomically; no
    temporary folder is left behind.
    """
    arrived = tmp_path / "arrived"
    arrived.mkdir()
    cc = os.environ.get("CC") or "cc"
    wrapper = _script(  # a barrier without sleeping: each compiler waits until both have started (at most 10^6 polls)
        tmp_path / "barrier-cc",
        f'touch "{arrived}/$$"\nn=0\nwhile [ "$(ls "{arrived}" | wc -l)" -lt 2 ] && [ $n -lt 1000000 ]; do '
        f'n=$((n+1)); done\nexec {cc} "$@"\n',
    )
    env = {**os.environ, "CTC_CACHE": str(tmp_path / "cache"), "CC": str(wrapper)}
    runs = [_load_in_process("two_link", env) for _ in range(2)]
    outputs = [p.communicate(timeout=120) for p in runs]
    assert [p.returncode for p in runs] == [0, 0], [e for _, e in outputs]
    assert all('"compiled_now": true' in out for out, _ in outputs)
    assert len(list(arrived.iterdir())) == 2
    key = generated.model_key(load_robot("two_link").model)
    assert sorted(p.name for p in (tmp_path / "cache" / "generated").iterdir()) == [
        f"ctc_dynamics_{key}.json",
        f"ctc_dynamics_{key}.so",
    ]  # the library and its integrity record


def _spherical_model() -> pin.Model:
    model = pin.Model()
    body = pin.Inertia.FromBox(1.0, 0.1, 0.2, 0.3)
    j = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "shoulder")
    model.appendBodyToJoint(j, body, pin.SE3.Identity())
    j = model.addJoint(j, pin.JointModelSpherical(), pin.SE3(np.eye(3), np.array([0, 0, -0.3])), "wrist")
    model.appendBodyToJoint(j, body, pin.SE3.Identity())
    return model


@pytest.mark.parametrize(
    ("make", "joint_name", "what"),
    [
        (_spherical_model, "wrist", "Spherical"),
        (lambda: load_robot("panda").model, "panda_finger_joint2", "mimic"),
        (lambda: pin.buildModelFromXML(MIXED.replace('type="prismatic"', 'type="planar"')), "jc", "Planar"),
        (lambda: pin.buildModelFromXML(MIXED.replace('type="prismatic"', 'type="floating"')), "jc", "FreeFlyer"),
    ],
    ids=["spherical", "mimic", "planar", "floating"],
)
def test_models_the_generator_cannot_write_are_refused_by_joint(make, joint_name, what):
    """A spherical, mimic, planar or free joint: KernelUnavailable naming the joint, nothing compiled."""
    model = make()
    assert generated.unsupported_joint(model) == (
        joint_name,
        f"joint {joint_name!r} is a {what} joint (revolute, continuous and prismatic joints only)",
    )
    with pytest.raises(KernelUnavailable, match=f"joint '{joint_name}' is a {what} joint") as err:
        generated.compiled(model)
    assert err.value.joint == joint_name and isinstance(err.value, ImportError)


def test_engine_generated_refuses_a_robot_with_mimic_joints_by_name():
    """simulate(engine="generated") on the Panda with its mimic finger: refused before running, the joint named."""
    with pytest.raises(KernelUnavailable, match="engine 'generated' cannot run: joint 'panda_finger_joint2'"):
        simulate(load_robot("panda"), duration=0.01, engine="generated")


def test_a_run_config_and_the_cli_choose_engine_generated(tmp_path):
    """``engine = "generated"`` in a run config and ``ctc simulate --engine generated``: that engine runs."""
    run = build_run(RunSpec.from_dict({"simulation": {"duration": 0.05, "engine": "generated"}}))
    assert run.simulate().info.engine == "generated"
    out = tmp_path / "run"
    argv = ["simulate", "--engine", "generated", "--duration", "0.05", "--out", str(out), "--quiet", "--no-figures"]
    assert main(argv) == 0
    assert json.loads((out / "summary.json").read_text())["engine"] == "generated"


def test_a_sweep_on_engine_generated_gives_the_kernels_rows(tmp_path, monkeypatch):
    """A sweep over payload masses on engine "generated": the kernel's rows (1e-12); the 0.8 kg plant compiled."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path))
    spec = {"duration": 0.2, "plant": {"payload": {"link": "link2", "mass": 0.0}},
            "sweep": {"controller.kp": [10, 160], "plant.payload.mass": [0.0, 0.8]}}  # fmt: skip
    with pytest.warns(UserWarning, match="'plant.payload.mass' change the robot's dynamics"):  # a library per mass
        ours = sweep({**spec, "engine": "generated"}, workers=1).table.to_pylist()
    base = sweep({**spec, "engine": "kernel"}, workers=1).table.to_pylist()
    assert len(ours) == len(base) == 4
    for a, b in zip(ours, base, strict=True):
        assert a["status"] == b["status"] == "completed"
        assert a["peak_abs_error"] == pytest.approx(b["peak_abs_error"], rel=1e-12, abs=1e-15)
    heavy = build_plant(load_robot("two_link"), payload=[parse_payload_flag("0.8@link2")]).robot.model
    assert (generated.cache_folder() / f"ctc_dynamics_{generated.model_key(heavy)}.so").is_file()  # its own library
