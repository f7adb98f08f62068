"""ctc.runs: values given over a config, the resolved config a run keeps, writing and loading run folders."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from strategies import chain_urdf

from ctc.controller.spec import ControllerSpec
from ctc.exceptions import CtcError, InvalidConfig
from ctc.robot import RobotSpec
from ctc.runs.folder import MANIFEST
from ctc.runs.run import build_run
from ctc.runs.saved import CONFIG_FILE, RECORD_FILES, SUMMARY_FILE, load_run, simulate_to_folder, write_run
from ctc.runs.summary import summary_line, summary_table
from ctc.spec.run_spec import RunSpec, SimulationSpec

SHORT = {"simulation": {"duration": 0.01}}


@pytest.fixture
def chain3(tmp_path: Path) -> Path:
    """A three-joint chain's URDF file (tests/strategies.py)."""
    path = tmp_path / "robots" / "chain3.urdf"
    path.parent.mkdir()
    path.write_text(chain_urdf(3, name="chain3"))
    return path


# ------------------------------------------------------------ which gains win


def test_kp_over_a_wn_zeta_config_gives_the_kp_gains():
    """A spec with wn/zeta given kp, kd over it: the run uses K_p = 30, K_d = 11, not eq. (6)'s 31.36, 11.2."""
    spec = RunSpec.from_dict({"controller": {"wn": 5.6, "zeta": 1.0}, **SHORT})
    spec = spec.with_values({"controller.kp": 30.0, "controller.kd": 11.0})
    c = spec.controller
    assert (c.kp, c.kd, c.wn, c.zeta) == (30.0, 11.0, None, None)
    run = build_run(spec)
    np.testing.assert_array_equal(run.controller.gains.kp, 30.0 * np.eye(2))
    np.testing.assert_array_equal(run.controller.gains.kd, 11.0 * np.eye(2))


def test_wn_zeta_over_a_kp_kd_config_give_the_gains_of_eq_6():
    """A spec with kp/kd given wn, zeta over it: K_p = wn² = 31.36, K_d = 2 zeta wn = 11.2 (1e-12)."""
    spec = RunSpec.from_dict({"controller": {"kp": 20.0, "kd": 9.0}, **SHORT})
    spec = spec.with_values({"controller.wn": 5.6, "controller.zeta": 1.0})
    assert (spec.controller.kp, spec.controller.kd) == (None, None)
    gains = build_run(spec).controller.gains
    np.testing.assert_allclose(np.diag(gains.kp), [31.36, 31.36], rtol=1e-12)
    np.testing.assert_allclose(np.diag(gains.kd), [11.2, 11.2], rtol=1e-12)


def test_one_value_given_replaces_only_that_setting():
    """A kd given over a kp/kd spec keeps the file's kp; None means "not given" and changes nothing."""
    spec = RunSpec(controller=ControllerSpec(kp=20.0, kd=9.0), simulation=SimulationSpec(duration=0.2))
    spec = spec.with_values({"controller.kd": 8.0, "controller.kp": None, "simulation.duration": None})
    assert (spec.controller.kp, spec.controller.kd, spec.simulation.duration) == (20.0, 8.0, 0.2)


@pytest.mark.parametrize(
    "make",
    [
        lambda: RunSpec().with_values({"controller.kp": 30.0, "controller.wn": 5.0, "controller.zeta": 1.0}),
        lambda: RunSpec(controller=ControllerSpec(kd=3.0, zeta=1.0)),
        lambda: RunSpec.from_dict({"controller": {"kp": 40.0, "wn": 6.0}}),
    ],
    ids=["override", "constructor", "file"],
)
def test_both_kinds_of_gains_in_one_source_are_refused(make):
    """kp/kd with wn/zeta in one source (one set of values, a ControllerSpec, a file): InvalidConfig naming them."""
    message = r"config 'controller': give either kp/kd or one pair of specs \(wn with zeta, .*\), not both \(got "
    with pytest.raises(InvalidConfig, match=message) as info:
        make()
    named = str(info.value).split("(got ")[1]
    assert ("kp" in named or "kd" in named) and ("wn" in named or "zeta" in named)


def test_an_unknown_setting_is_refused_with_the_valid_ones():
    """with_values({"spped": ...}) raises InvalidConfig naming the key and listing the settings."""
    with pytest.raises(InvalidConfig, match=r"'spped': unknown section or setting.*duration") as info:
        RunSpec().with_values({"spped": 2.0})
    assert info.value.key == "spped" and "duration" in info.value.valid


# ------------------------------------------------------------ the resolved config


def test_resolved_config_holds_absolute_paths(chain3, tmp_path, monkeypatch):
    """A URDF and package folders given relative to the working folder are kept as absolute paths."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "meshes").mkdir()
    robot = RobotSpec(source="robots/chain3.urdf", package_dirs=("meshes",))
    run = build_run(RunSpec(robot=robot, controller=ControllerSpec(kp=30.0, kd=11.0)))
    resolved = run.resolved_spec()
    assert resolved.robot.source == str(chain3.resolve()) and run.robot.source == resolved.robot.source
    assert resolved.robot.package_dirs == (str((tmp_path / "meshes").resolve()),)


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_robot_names_stay_names(name):
    """The paper's arm and an example-robot-data name are kept as names, not turned into paths."""
    lock = ["panda_finger_joint1", "panda_finger_joint2"] if name == "panda" else []
    assert build_run(RunSpec(robot=RobotSpec(source=name, lock=tuple(lock)))).resolved_spec().robot.source == name


# ------------------------------------------------------------ writing and loading a run folder


def test_write_then_load_from_another_folder(chain3, tmp_path, monkeypatch):
    """write_run then load_run elsewhere: the same config, robot and record; the HTML file inside joins the run."""
    monkeypatch.chdir(chain3.parent)
    values = {"robot.source": "chain3.urdf", "controller.kp": 30.0, "controller.kd": 11.0, "duration": 0.05}
    run = build_run(RunSpec().with_values({**values, "simulation.initial_error": 0.01}))
    result = run.simulate()
    written = write_run("run", run, result, figures=False, html="run/animation.html", rate=0.5)
    folder = chain3.parent / "run"
    assert written.folder == folder and not written.ctrl_c_held
    assert written.files == [folder / n for n in (RECORD_FILES["parquet"], CONFIG_FILE, SUMMARY_FILE, "animation.html")]
    manifest = json.loads((folder / MANIFEST).read_text())
    assert manifest["status"] == "completed" and "animation.html" in manifest["files"]
    assert written.summary == json.loads((folder / SUMMARY_FILE).read_text())
    assert written.summary["nv"] == 3 and written.summary["robot_source"] == str(chain3.resolve())

    monkeypatch.chdir(tmp_path)
    saved = load_run(folder)
    assert saved.spec == RunSpec.load(folder / CONFIG_FILE) and saved.spec.robot.source == str(chain3.resolve())
    assert saved.robot.name == "chain3" and saved.result.status == "completed"
    np.testing.assert_array_equal(saved.result.q, result.q)


def test_simulate_to_folder_refuses_a_foreign_folder_before_the_run(tmp_path):
    """A folder of foreign files is refused before simulating (the progress callback never runs)."""
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "notes.txt").write_text("mine")
    calls = []
    with pytest.raises(CtcError, match=r"notes\.txt"):
        run = build_run(RunSpec(simulation=SimulationSpec(duration=0.01)))
        simulate_to_folder(run, tmp_path / "out", progress=lambda k, n: calls.append(k))
    assert calls == []


def test_load_run_refuses_a_record_of_another_robot(chain3, tmp_path):
    """A record whose widths differ from the config's robot: CtcError naming the folder, nq and the robot."""
    run = build_run(RunSpec(simulation=SimulationSpec(duration=0.01)))
    write_run(tmp_path / "run", run, run.simulate(), figures=False)
    (tmp_path / "run" / CONFIG_FILE).write_text(f'[robot]\nsource = "{chain3}"\n')
    with pytest.raises(CtcError, match=r"run: the record has 2 positions, robot 'chain3' has nq = 3"):
        load_run(tmp_path / "run")


def test_summary_table_and_line(tmp_path):
    """The printed summary: a header and one row per joint with max |e|, rms e, max |tau|; one status line."""
    run = build_run(RunSpec(simulation=SimulationSpec(duration=0.01, control_period=0.002)))
    info = write_run(tmp_path / "r", run, run.simulate(), figures=False).summary
    header, *rows = summary_table(info, ["joint1", "joint2"]).splitlines()
    assert header.split() == ["joint", "max", "|e|", "[rad]", "rms", "e", "[rad]", "max", "|tau|", "[N", "m]"]
    assert [r.split()[0] for r in rows] == ["joint1", "joint2"]
    assert float(rows[1].split()[3]) == pytest.approx(info["max_abs_torque_nm"][1], abs=1e-3)
    line = summary_line(info)
    assert line.startswith("two_link: 10 steps of 0.001 s, sampled (0.002 s) control, ")
    assert line.endswith(f"engine {info['engine']}, status completed")


# ------------------------------------------------------------ the memory budget (hardening issue, item 9)


def test_a_run_over_the_memory_budget_is_refused_before_it_starts(monkeypatch):
    """A run over the budget is refused before a step or its desired grid: RunTooLarge with steps, bytes and budget."""
    import ctc.budget
    from ctc.exceptions import RunTooLarge

    monkeypatch.setattr(ctc.budget, "memory_budget", lambda: 2**20)
    calls = []
    with pytest.raises(RunTooLarge) as info:
        build_run(RunSpec(simulation=SimulationSpec(duration=10.0))).simulate(progress=lambda k, n: calls.append(k))
    err = info.value
    assert calls == []
    assert err.steps == pytest.approx(10_000) and err.budget == 2**20
    assert err.bytes_needed == ctc.budget.run_bytes(10_000, 2, 2) > 2**20
    assert "10000 steps" in str(err) and "1 MiB" in str(err) and "--duration" in str(err) and "--dt" in str(err)
    build_run(RunSpec(simulation=SimulationSpec(duration=1.0))).assemble()  # 1000 steps fit


def test_the_estimate_covers_the_arrays_of_a_run(chain3):
    """run_bytes is at least what the record and the desired grid of a real run hold, and not 3 times more."""
    from ctc.assembly import desired_grid, steps_for
    from ctc.budget import run_bytes

    run = build_run(RunSpec(robot=RobotSpec(source=str(chain3)), simulation=SimulationSpec(duration=0.2)))
    result = run.simulate()
    n = steps_for(0.2, 1e-3)
    grid = desired_grid(run.robot, run.trajectory, 1e-3, n)
    held = sum(getattr(result, f).nbytes for f in ("t", "q", "v", "q_des", "v_des", "a_des", "tau", "e", "e_dot"))
    held += grid.q.nbytes + grid.v.nbytes + grid.a.nbytes + grid.t.nbytes
    assert held <= run_bytes(n, run.robot.nq, run.robot.nv) <= 3 * held


# ------------------------------------------------------------ strict JSON (hardening issue, item 12)


def test_summary_json_writes_non_finite_figures_as_null_and_names_them(tmp_path):
    """An infinite error in the record: summary.json is strict JSON, the figure null and listed in non_finite."""

    def refuse(constant: str):
        raise ValueError(f"not JSON: {constant}")

    run = build_run(RunSpec(simulation=SimulationSpec(duration=0.01)))
    result = dataclasses.replace(run.simulate(), stats=None)  # the figures from the (tampered) rows
    result.e[3, 0] = np.inf
    write_run(tmp_path / "r", run, result, figures=False)
    info = json.loads((tmp_path / "r" / SUMMARY_FILE).read_text(), parse_constant=refuse)
    assert info["max_abs_error_rad"][0] is None and info["rms_error_rad"][0] is None
    assert info["max_abs_error_rad"][1] == pytest.approx(float(np.max(np.abs(result.e[:, 1]))))
    assert info["max_abs_error"][0] is None and info["units"]["error"] == ["rad", "rad"]
    assert sorted(info["non_finite"]) == sorted(
        f"{key}[0] = inf" for key in ("max_abs_error", "rms_error", "max_abs_error_rad", "rms_error_rad")
    )
