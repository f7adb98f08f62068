"""The run spec: one typed description shared by Python objects, TOML files, run folders, the CLI and sweeps.

A run built from objects is described by ``RunSpec.from_objects``, saved, loaded, run into a folder,
replayed by ``ctc simulate --config`` and swept with that file as ``base``, each time the same run.
"""

from __future__ import annotations

import dataclasses
import inspect
import os
import resource
import subprocess
import sys

import numpy as np
import pytest

import ctc
from ctc.budget import TOML_FILE_LIMIT
from ctc.cli import main
from ctc.exceptions import InvalidConfig
from ctc.plant.perturb import Perturbation
from ctc.sweeps import load_spec
from ctc.trajectories import Quintic

ARRAYS = ("t", "q", "v", "tau", "e", "q_des")


def same_record(a: ctc.SimulationResult, b: ctc.SimulationResult) -> None:
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


@pytest.fixture(scope="module")
def objects(two_link):
    """A run built in Python: a plant with a payload, friction, perturbation, two disturbances; noise; delay."""
    plant = ctc.build_plant(
        two_link,
        payload=[ctc.Payload("link2", 0.4, (0.0, 0.0, -0.2))],
        viscous=[0.2, 0.1],
        coulomb=0.05,
        perturb=Perturbation(5.0, 3),
        disturbance=[ctc.Disturbance("constant", value=(0.2, 0.0)), ctc.Disturbance("sine", amplitude=0.1,
                                                                                     frequency_hz=2.0)],
    )  # fmt: skip
    controller = ctc.make_controller("ctc", two_link, ctc.gains_from_wn_zeta(8.0, 1.0))
    trajectory = Quintic(q_start=[0.0, 0.0], q_end=[0.6, -0.4], duration=0.8)
    sensor = ctc.Sensor(position_noise=(1e-4, 2e-4), velocity="difference")
    settings = {"duration": 0.4, "control_period": 0.002, "delay_periods": 1}
    return plant, controller, trajectory, sensor, settings


def test_a_run_built_in_python_is_the_run_its_spec_gives(objects, two_link):
    """simulate(objects) and run(RunSpec.from_objects(objects)) are the same run, bit for bit."""
    plant, controller, trajectory, sensor, s = objects
    direct = ctc.simulate(plant, controller, trajectory, sensor=sensor, **s)
    spec = ctc.RunSpec.from_objects(two_link, controller, trajectory, plant=plant, sensor=sensor, **s)
    assert spec.plant.payload == (ctc.Payload("link2", 0.4, (0.0, 0.0, -0.2)),)
    assert spec.controller.delay_periods == 1 and spec.simulation.control_period == 0.002
    same_record(ctc.run(spec), direct)


def test_save_load_run_into_a_folder_and_replay_by_the_cli(objects, two_link, tmp_path):
    """spec.save → RunSpec.load is the same spec; ctc.run(out=DIR) and `ctc simulate --config` give one record."""
    plant, controller, trajectory, sensor, s = objects
    spec = ctc.RunSpec.from_objects(two_link, controller, trajectory, plant=plant, sensor=sensor, **s)
    path = spec.save(tmp_path / "run.toml")
    assert ctc.RunSpec.load(path) == spec
    result = ctc.run(spec, out=tmp_path / "folder", figures=False)
    saved = ctc.load_run(tmp_path / "folder")
    assert saved.spec == ctc.RunSpec.load(tmp_path / "folder" / "config.toml")
    argv = ["simulate", "--config", str(path), "--out", str(tmp_path / "cli"), "--no-figures", "--quiet"]
    assert main([*argv, "--record", "npz"]) == 0
    again = ctc.load_run(tmp_path / "cli").result
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(again, name), getattr(result, name), err_msg=name)


def test_a_sweep_whose_base_is_a_saved_spec_runs_its_cases_on_it(objects, two_link, tmp_path):
    """A sweep spec with `base` = a file saved from objects: its case at the base's values is the same run."""
    plant, controller, trajectory, sensor, s = objects
    spec = ctc.RunSpec.from_objects(two_link, controller, trajectory, plant=plant, sensor=sensor, **s)
    spec.save(tmp_path / "base.toml")
    (tmp_path / "sweep.toml").write_text(
        'base = "base.toml"\n[sweep]\nkind = "grid"\nseeds = "same"\n"plant.payload.mass" = [0.4, 0.8]\n'
    )
    table = ctc.sweep(tmp_path / "sweep.toml", workers=1).table
    assert table.column("plant.payload.mass").to_pylist() == [0.4, 0.8]
    errors = table.column("max_abs_error").to_pylist()
    expected = ctc.run(spec).max_abs_error().tolist()
    by_mass = dict(zip(table.column("plant.payload.mass").to_pylist(), errors, strict=True))
    assert by_mass[0.4] == expected and by_mass[0.8] != expected


def test_a_users_controller_class_is_refused_by_name(two_link):
    """A subclass the spec cannot describe is named in the refusal."""

    class MyLaw(ctc.ComputedTorque):
        """A user's law: its torque could be anything."""

    with pytest.raises(InvalidConfig, match="MyLaw"):
        ctc.RunSpec.from_objects(two_link, MyLaw(two_link, ctc.Gains.from_values(40.0, 12.6, 2)))


def test_keys_defaults_and_validation_come_from_the_fields():
    """RunSpec.keys() lists every field by dotted path; a wrong value is refused naming its key."""
    keys = ctc.RunSpec.keys()
    for section in ("robot", "controller", "plant", "sensor", "simulation"):
        cls = type(getattr(ctc.RunSpec(), section))
        assert {f"{section}.{f.name}" for f in dataclasses.fields(cls)} <= set(keys)
    assert "plant.payload.mass" in keys and "trajectory.q_end" in keys
    assert ctc.RunSpec().simulation.duration == 10.0 and ctc.RunSpec().controller.kind == "ctc"
    with pytest.raises(InvalidConfig) as err:
        ctc.RunSpec.from_dict({"plant": {"payload": {"link": "link2", "mass": "heavy"}}})
    assert err.value.key == "plant.payload.mass"
    with pytest.raises(InvalidConfig) as err:
        ctc.RunSpec().with_values({"sensor.velocity": "guess"})
    assert err.value.key == "sensor.velocity" and "difference" in err.value.valid


def test_with_values_sets_a_setting_by_its_dotted_path():
    """The same paths as sweep axes and CLI flags: a value below a table, a number over a list per joint."""
    spec = ctc.RunSpec.from_dict({"plant": {"payload": {"link": "link2", "mass": 0.5}, "viscous": [0.1, 0.2]}})
    changed = spec.with_values({"plant.payload.mass": 1.0, "plant.viscous": 0.3, "controller.kp": 80.0})
    assert changed.plant.payload[0].mass == 1.0 and changed.plant.payload[0].link == "link2"
    assert changed.plant.viscous == (0.3, 0.3) and changed.controller.kp == 80.0
    assert changed.get("plant.payload.mass") == 1.0 and spec.plant.payload[0].mass == 0.5  # a copy


def about_origin(inertia) -> np.ndarray:
    """A body's rotational inertia about its frame's origin (Steiner from its centre of mass)."""
    c = inertia.lever
    return inertia.inertia + inertia.mass * (c @ c * np.eye(3) - np.outer(c, c))


def test_a_payload_without_inertia_is_a_point_mass(two_link):
    """ctc.Payload(link, mass, com) without inertia: the link gains m and m·(|c|²I − ccᵀ) about its origin."""
    p = ctc.Payload("link2", 0.5, (0.0, 0.0, 0.2))
    assert p.inertia is None and np.array_equal(p.inertia_matrix(), np.zeros((3, 3)))
    plant = ctc.build_plant(two_link, payload=[p])
    i = plant.model.getJointId("joint2")
    before, after = two_link.model.inertias[i], plant.model.inertias[i]
    assert after.mass == pytest.approx(before.mass + 0.5, abs=1e-15)
    c = np.array([0.0, 0.0, 0.2])
    added = about_origin(after) - about_origin(before)
    np.testing.assert_allclose(added, 0.5 * (c @ c * np.eye(3) - np.outer(c, c)), atol=1e-14)


def test_diagonal_gains_broadcast_to_the_robots_joints(two_link):
    """make_controller("ctc", robot, gains_from_wn_zeta(6.3246, 1.0)): K_p = ω² I, K_d = 2ζω I on nv joints."""
    ctrl = ctc.make_controller("ctc", two_link, ctc.gains_from_wn_zeta(6.3246, 1.0))
    np.testing.assert_allclose(ctrl.gains.kp, 6.3246**2 * np.eye(2), rtol=1e-15)
    np.testing.assert_allclose(ctrl.gains.kd, 2 * 6.3246 * np.eye(2), rtol=1e-15)
    assert ctrl.robot.model is not two_link.model  # its own copy of the model


def test_the_public_surface():
    """The run-pipeline names are ctc.*, and ctc.sweep is a function whose signature names its parameters."""
    for name in ("Plant", "PlantSpec", "build_plant", "Payload", "Disturbance", "Sensor", "load_run", "RunSpec",
                 "run", "sweep", "simulate"):  # fmt: skip
        assert hasattr(ctc, name), name
    assert inspect.isfunction(ctc.sweep)
    assert list(inspect.signature(ctc.sweep).parameters)[:3] == ["spec", "out", "executor"]
    assert inspect.isfunction(ctc.run) and "out" in inspect.signature(ctc.run).parameters


def test_result_info_is_typed_and_its_warnings_one_list(two_link):
    """result.info is a RunInfo (attributes, not keys); result.warnings gathers what a user should hear."""
    from ctc.record.info import RunInfo

    weak = ctc.build_plant(two_link, torque_limit=[1.0, 1.0])
    result = ctc.simulate(weak, ctc.ComputedTorque(two_link, ctc.Gains.from_values(40.0, 12.6, 2)), duration=0.2,
                          engine="python")  # fmt: skip
    assert isinstance(result.info, RunInfo) and result.info.engine == "python"
    assert result.info.saturated_share is not None and max(result.info.saturated_share) > 0
    assert result.warnings == list(result.info.warnings)
    assert result.info.as_dict()["engine"] == "python"


# ------------------------------------------------------------ the TOML files read (hardening round three, item 8)


def ctc_capped(*argv: str, cwd) -> subprocess.CompletedProcess:
    """``ctc ARGV`` in a child capped at 3 GiB of address space and 120 s: a reader that never stops fails fast."""

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))

    try:
        return subprocess.run(
            [sys.executable, "-m", "ctc.cli", *argv], capture_output=True, text=True, timeout=120, preexec_fn=cap,
            cwd=cwd,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        pytest.fail(f"ctc {' '.join(argv)} did not end within 120 s")


def refused_in_one_line(proc: subprocess.CompletedProcess, path: str) -> str:
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert proc.stderr.count("\n") == 1 and repr(path) in proc.stderr, proc.stderr
    return proc.stderr


@pytest.mark.parametrize("kind", ["/dev/zero", "fifo"])
def test_a_config_that_is_a_device_or_a_fifo_is_refused_in_one_line(tmp_path, kind):
    """`ctc simulate --config /dev/zero` (read until MemoryError before) or a FIFO (waited for a writer): exit 2."""
    path = kind
    if kind == "fifo":
        path = str(tmp_path / "run.toml")
        os.mkfifo(path)
    proc = ctc_capped("simulate", "--config", path, "--out", str(tmp_path / "out"), "--quiet", cwd=tmp_path)
    assert "not a regular file (a config file is a TOML text file)" in refused_in_one_line(proc, path)
    assert not (tmp_path / "out").exists()


def test_a_sweep_whose_base_is_dev_zero_is_refused_in_one_line(tmp_path):
    """A sweep spec with `base = "/dev/zero"`: `ctc sweep` exits 2 with one line naming it, nothing written."""
    spec = tmp_path / "spec.toml"
    spec.write_text('base = "/dev/zero"\n[sweep]\n"controller.kp" = [10, 20]\n')
    proc = ctc_capped("sweep", str(spec), "--out", str(tmp_path / "sweep"), "--quiet", cwd=tmp_path)
    assert "not a regular file (a base config file is a TOML text file)" in refused_in_one_line(proc, "/dev/zero")
    assert not (tmp_path / "sweep").exists()


def test_a_toml_file_of_the_bound_is_read_and_one_byte_more_is_refused_unread(tmp_path):
    """8 MiB (TOML_FILE_LIMIT) of comment loads as an empty spec; 8 MiB + 1 byte is refused naming both sizes."""
    path = tmp_path / "run.toml"
    path.write_bytes(b"#" + b" " * (TOML_FILE_LIMIT - 2) + b"\n")
    assert ctc.RunSpec.load(path) == ctc.RunSpec()
    with open(path, "r+b") as f:
        f.truncate(TOML_FILE_LIMIT + 1)
    with pytest.raises(InvalidConfig) as info:
        ctc.RunSpec.load(path)
    assert info.value.key == str(path)
    assert f"{TOML_FILE_LIMIT + 1} bytes, more than the {TOML_FILE_LIMIT} bytes (8 MiB) a config file may hold" in str(
        info.value
    )


def test_a_folder_as_config_or_base_is_not_a_regular_file(tmp_path):
    """A folder given as the config, the sweep spec or its base: InvalidConfig naming it, "not a regular file"."""
    folder = tmp_path / "run.toml"
    folder.mkdir()
    spec = tmp_path / "spec.toml"
    spec.write_text('base = "run.toml"\n[sweep]\n"controller.kp" = [10, 20]\n')
    for load, path in ((ctc.RunSpec.load, folder), (load_spec, spec), (load_spec, folder)):
        with pytest.raises(InvalidConfig, match="not a regular file") as info:
            load(path)
        assert info.value.key == str(folder)
