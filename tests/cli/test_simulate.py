"""`ctc simulate`: the paper run by default, every flag, the outputs, and bad input."""

from __future__ import annotations

import json
import signal
import subprocess
import sys

import numpy as np
import pytest
from processes import AT_STEP_10000, start_paused
from strategies import chain_urdf
from urdf_text import SLIDER_ARM

from ctc.cli import main
from ctc.record.result import SimulationResult
from ctc.spec.run_spec import RunSpec

FIGURES = ("positions.png", "velocities.png", "errors.png", "torques.png")


def _summary(out) -> dict:
    return json.loads((out / "summary.json").read_text())


def test_default_is_the_paper_run(tmp_path, capsys):
    """No arguments but --out: two-link, K_p 40, K_d 12.6, 10 s at 1 ms, continuous; all files written."""
    out = tmp_path / "paper"
    assert main(["simulate", "--out", str(out)]) == 0
    s = _summary(out)
    assert s["robot"] == "two_link" and s["duration_s"] == 10.0 and s["dt_s"] == 0.001
    assert s["control_mode"] == "continuous" and s["control_period_s"] is None
    assert s["kp"] == [40.0, 40.0] and s["kd"] == [12.6, 12.6]
    assert s["steps"] == 10_000 and s["wall_time_s"] > 0
    assert max(s["max_abs_error_rad"]) <= 1e-9 and len(s["rms_error_rad"]) == 2
    assert 5 < s["max_abs_torque_nm"][0] < 12
    for name in (*FIGURES, "record.parquet", "config.toml"):
        assert (out / name).stat().st_size > 0, name
    printed = capsys.readouterr().out
    assert "max |e| [rad]" in printed and "joint2" in printed


def test_flags_reach_the_run(tmp_path):
    """--duration, --dt, --control-period, --kp/--kd per joint and --initial-error are all applied."""
    out = tmp_path / "r"
    argv = [
        "simulate",
        "--out",
        str(out),
        "--duration",
        "1",
        "--dt",
        "0.0005",
        "--control-period",
        "0.002",
        "--kp",
        "30,50",
        "--kd",
        "11,14",
        "--initial-error",
        "0.05",
        "--quiet",
        "--no-figures",
    ]
    assert main(argv) == 0
    s = _summary(out)
    assert s["steps"] == 2000 and s["dt_s"] == 0.0005
    assert s["control_mode"] == "sampled" and s["control_period_s"] == pytest.approx(0.002)
    assert s["kp"] == [30.0, 50.0] and s["kd"] == [11.0, 14.0]
    rec = SimulationResult.load(out)
    assert np.allclose(rec.e[0], -0.05)
    assert not (out / "positions.png").exists()


def test_wn_zeta_give_the_gains_of_eq_6(tmp_path):
    """--wn 5.6 --zeta 1 runs with K_p = 31.36, K_d = 11.2 (errata item 1)."""
    out = tmp_path / "r"
    assert main(["simulate", "--out", str(out), "--duration", "0.1", "--wn", "5.6", "--zeta", "1", "--quiet"]) == 0
    s = _summary(out)
    assert s["kp"] == pytest.approx([31.36, 31.36]) and s["kd"] == pytest.approx([11.2, 11.2])


def test_resolved_config_reproduces_the_run(tmp_path):
    """config.toml written next to the results repeats the run exactly with --config."""
    first, second = tmp_path / "a", tmp_path / "b"
    assert (
        main(
            [
                "simulate",
                "--out",
                str(first),
                "--duration",
                "0.5",
                "--kp",
                "35",
                "--initial-error",
                "0.02",
                "--control-period",
                "0.005",
                "--quiet",
                "--no-figures",
            ]
        )
        == 0
    )
    spec = RunSpec.load(first / "config.toml")
    assert spec.controller.kp == (35.0, 35.0) and spec.simulation.control_period == 0.005
    assert spec.trajectory is not None and spec.to_dict()["trajectory"]["kind"]
    assert (
        main(["simulate", "--config", str(first / "config.toml"), "--out", str(second), "--quiet", "--no-figures"]) == 0
    )
    a = SimulationResult.load(first)
    b = SimulationResult.load(second)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)


def test_config_file_values_and_flag_override(tmp_path):
    """A TOML file sets the run; a flag given on the command line wins over it."""
    cfg = tmp_path / "run.toml"
    cfg.write_text("[controller]\nkp = 20.0\nkd = 9.0\n[simulation]\nduration = 0.2\n")
    out = tmp_path / "r"
    assert main(["simulate", "--config", str(cfg), "--kd", "8", "--out", str(out), "--quiet", "--no-figures"]) == 0
    s = _summary(out)
    assert s["kp"] == [20.0, 20.0] and s["kd"] == [8.0, 8.0] and s["steps"] == 200


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--dt", "0"], "dt"),
        (["--duration", "-2"], "duration"),
        (["--control-period", "0.0015"], "multiple"),
        (["--kp", "40,40,40"], "kp"),
        (["--kp", "-1"], "kp"),
        (["--robot", "no_such_robot"], "no_such_robot"),
        (["--wn", "5"], "zeta"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, needle):
    """Bad values: exit 2, one line on stderr naming the problem, no traceback."""
    assert main(["simulate", "--out", str(tmp_path / "r"), "--quiet", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err and err.count("\n") == 1


def test_bad_config_key_names_the_key(tmp_path, capsys):
    """An unknown key in the TOML file is refused with its path and the valid keys."""
    cfg = tmp_path / "run.toml"
    cfg.write_text("[simulation]\nduraton = 1.0\n")
    assert main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "simulation.duraton" in err and "simulation.duration" in err


def test_console_script_runs_without_traceback(tmp_path):
    """`python -m ctc.cli` as a process: exit 2 and a single error line for a bad step."""
    proc = subprocess.run(
        [sys.executable, "-m", "ctc.cli", "simulate", "--dt", "-1", "--out", str(tmp_path / "r")],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "dt" in proc.stderr


def test_ctrl_c_keeps_what_was_done(tmp_path):
    """SIGINT during a long run: exit 130, a message saying where it stopped, valid partial files.

    The run holds at step 10 000 until the signal (tests/processes.py), so it cannot end first on a loaded machine.
    """
    out = tmp_path / "long"
    argv = ["simulate", "--duration", "1000", "--progress", "--no-figures", "--out", str(out)]
    proc = start_paused(AT_STEP_10000, argv)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 130, err.decode()[-3000:]
    assert b"interrupted at t =" in err and b"Traceback" not in err
    s = _summary(out)
    assert s["status"] == "interrupted" and 10_000 <= s["steps"] < 1_000_000
    rec = SimulationResult.load(out)
    assert len(rec.t) == s["steps"] + 1 and np.all(np.isfinite(rec.q))


@pytest.mark.parametrize("engine", ["python", "kernel", "generated"])
def test_engine_flag_is_recorded(tmp_path, engine):
    """--engine chooses the loop and summary.json says which one ran."""
    out = tmp_path / engine
    assert (
        main(["simulate", "--engine", engine, "--duration", "0.2", "--out", str(out), "--quiet", "--no-figures"]) == 0
    )
    assert _summary(out)["engine"] == engine


# ------------------------------------------------------------ flags over a config file


def test_kp_flags_replace_the_files_wn_zeta(tmp_path):
    """A config with wn/zeta and --kp 30 --kd 11 on the command line: the run uses K_p = 30, K_d = 11."""
    cfg = tmp_path / "run.toml"
    cfg.write_text("[controller]\nwn = 5.6\nzeta = 1.0\n[simulation]\nduration = 0.1\n")
    out = tmp_path / "r"
    argv = ["simulate", "--config", str(cfg), "--kp", "30", "--kd", "11", "--out", str(out), "--quiet", "--no-figures"]
    assert main(argv) == 0
    s = _summary(out)
    assert s["kp"] == [30.0, 30.0] and s["kd"] == [11.0, 11.0]


def test_both_gain_kinds_as_flags_are_refused(tmp_path, capsys):
    """--kp with --wn/--zeta: exit 2, one line naming the keys given."""
    argv = ["simulate", "--kp", "30", "--wn", "5", "--zeta", "1", "--out", str(tmp_path / "r"), "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not both (got kp, wn, zeta)" in err and not (tmp_path / "r").exists()


def test_choices_come_from_the_registries():
    """--controller offers the controller registry's kinds and --engine the engine table's names."""
    from ctc.cli import build_parser
    from ctc.controller import CONTROLLERS
    from ctc.names import ENGINES

    simulate = build_parser()._subparsers._group_actions[0].choices["simulate"]
    choices = {a.dest: a.choices for a in simulate._actions if a.choices}
    assert list(choices["controller"]) == sorted(CONTROLLERS) and tuple(choices["engine"]) == ENGINES


def test_saved_panda_run_repeats_from_its_config(tmp_path):
    """`--config RUN/config.toml --out OTHER` repeats a 7-DoF Panda run (the file's robot, not two_link)."""
    first, second = tmp_path / "panda", tmp_path / "again"
    argv = ["simulate", "--robot", "panda", "--lock", "panda_finger_joint1,panda_finger_joint2", "--duration", "0.05"]
    assert main([*argv, "--out", str(first), "--quiet", "--no-figures"]) == 0
    argv = ["simulate", "--config", str(first / "config.toml"), "--out", str(second), "--quiet", "--no-figures"]
    assert main(argv) == 0
    s = _summary(second)
    assert s["robot"] == "panda" and s["nv"] == 7 and s["robot_source"] == "panda"
    a = SimulationResult.load(first)
    b = SimulationResult.load(second)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)


@pytest.fixture
def chain3(tmp_path):
    """A three-joint chain's URDF file (tests/strategies.py)."""
    path = tmp_path / "chain3.urdf"
    path.write_text(chain_urdf(3, name="chain3"))
    return path


def test_hand_written_config_simulates_its_own_urdf(tmp_path, chain3):
    """A config naming another URDF with scalar gains simulates that robot: robot 'chain3', nv = 3, K_p per joint."""
    cfg = tmp_path / "run.toml"
    cfg.write_text(f'[robot]\nsource = "{chain3}"\n[controller]\nkp = 30.0\nkd = 11.0\n[simulation]\nduration = 0.05\n')
    out = tmp_path / "r"
    assert main(["simulate", "--config", str(cfg), "--out", str(out), "--quiet", "--no-figures"]) == 0
    s = _summary(out)
    assert s["robot"] == "chain3" and s["nq"] == s["nv"] == 3 and s["kp"] == [30.0] * 3
    assert SimulationResult.load(out).q.shape == (51, 3)


def test_robot_flag_given_overrides_the_files_robot(tmp_path, chain3):
    """--robot two_link over a config naming another URDF: the flag wins (it was given)."""
    cfg = tmp_path / "run.toml"
    cfg.write_text(f'[robot]\nsource = "{chain3}"\n[simulation]\nduration = 0.01\n')
    out = tmp_path / "r"
    assert main(["simulate", "--config", str(cfg), "--robot", "two_link", "--out", str(out), "--quiet"]) == 0
    assert _summary(out)["robot"] == "two_link" and _summary(out)["nv"] == 2


# ------------------------------------------------------------ run folders usable from any folder


def test_run_folder_stores_absolute_paths_and_works_from_elsewhere(tmp_path, monkeypatch):
    """Relative --robot and --package-dir are stored absolute; `ctc view` and `--config` then work from elsewhere."""
    start, elsewhere = tmp_path / "start", tmp_path / "elsewhere"
    (start / "robots").mkdir(parents=True)
    (start / "meshes").mkdir()
    elsewhere.mkdir()
    (start / "robots" / "arm.urdf").write_text(chain_urdf(1, name="arm"))
    monkeypatch.chdir(start)
    argv = ["simulate", "--robot", "robots/arm.urdf", "--package-dir", "meshes", "--duration", "0.05"]
    assert main([*argv, "--out", "run", "--quiet", "--no-figures"]) == 0
    urdf, meshes = str((start / "robots" / "arm.urdf").resolve()), str((start / "meshes").resolve())
    spec = RunSpec.load(start / "run" / "config.toml")
    assert spec.robot.source == urdf and spec.robot.package_dirs == (meshes,)
    s = _summary(start / "run")
    assert s["robot_source"] == urdf and s["package_dirs"] == [meshes]

    monkeypatch.chdir(elsewhere)
    run = str(start / "run")
    assert main(["view", run, "--html", "x.html"]) == 0
    assert (elsewhere / "x.html").stat().st_size > 10_000
    assert main(["simulate", "--config", f"{run}/config.toml", "--out", "again", "--quiet", "--no-figures"]) == 0
    assert _summary(elsewhere / "again")["robot"] == "arm"


def test_two_link_stays_a_name(tmp_path):
    """The paper's arm is stored as "two_link" in config.toml and summary.json, not as a path."""
    out = tmp_path / "r"
    assert main(["simulate", "--duration", "0.01", "--out", str(out), "--quiet", "--no-figures"]) == 0
    assert RunSpec.load(out / "config.toml").robot.source == "two_link" and _summary(out)["robot_source"] == "two_link"


def test_a_robot_with_a_prismatic_joint_gets_its_summary_in_each_joints_units(tmp_path, capsys):
    """A prismatic and a revolute joint: exit 0 (it was a KeyError), the table says m and N, rad and N m per joint."""
    urdf = tmp_path / "slider_arm.urdf"
    urdf.write_text(SLIDER_ARM)
    out = tmp_path / "run"
    assert main(["simulate", "--robot", str(urdf), "--duration", "0.2", "--out", str(out), "--no-figures"]) == 0
    printed = capsys.readouterr().out
    rows = {line.split()[0]: line for line in printed.splitlines() if line.split()[:1] in (["slide"], ["hinge"])}
    assert rows["slide"].count(" m ") + rows["slide"].endswith(" N") == 3  # two errors in m, the force in N
    assert rows["hinge"].count(" rad") == 2 and rows["hinge"].endswith(" N m")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["units"] == {"error": ["m", "rad"], "torque": ["N", "N m"]}
