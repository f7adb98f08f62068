"""``ctc export``: the law of a config or of the flags as a C library, ``--check RUN``, bad input in one line."""

from __future__ import annotations

import pytest

from ctc.cli import main
from ctc.export import EXPORT_FILES, compile_export
from ctc.regressor import random_states
from ctc.robot import load_robot
from ctc.runs.run import build_run
from ctc.spec.run_spec import RunSpec


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_export_of_a_config_writes_the_four_files(tmp_path, capsys):
    """`ctc export --config RUN.toml --out DIR` writes ctc_law.h, ctc_law.c, CMakeLists.txt and README.md."""
    config = tmp_path / "run.toml"
    config.write_text('[controller]\nkind = "pd_gravity"\nkp = 30.0\nkd = 11.0\n[simulation]\ncontrol_period = 0.002\n')
    code, out, err = cli(capsys, "export", "--config", str(config), "--out", str(tmp_path / "law"))
    assert code == 0 and err == ""
    assert sorted(p.name for p in (tmp_path / "law").iterdir()) == sorted(EXPORT_FILES)
    assert "law 'pd_gravity' of two_link: nq = 2, nv = 2, period 0.002 s" in out
    assert "#define CTC_LAW_PERIOD 0.002 " in (tmp_path / "law" / "ctc_law.h").read_text()
    assert str(config) in (tmp_path / "law" / "README.md").read_text()


def test_the_flags_over_the_config_make_the_law(tmp_path, capsys):
    """The usual simulate flags give the law: --controller, --kp/--kd, --delay-periods; the law is the run's."""
    argv = ["export", "--controller", "ctc", "--kp", "25", "--kd", "10", "--control-period", "0.001",
            "--delay-periods", "2", "--out", str(tmp_path / "law")]  # fmt: skip
    code, _, _ = cli(capsys, *argv)
    assert code == 0
    assert "#define CTC_LAW_DELAY_PERIODS 2 " in (tmp_path / "law" / "ctc_law.h").read_text()
    spec = RunSpec().with_values({"controller.kp": 25.0, "controller.kd": 10.0})
    controller = build_run(spec).controller
    compiled = compile_export(tmp_path / "law")
    robot = load_robot("two_link")
    import numpy as np

    q, v, a = random_states(robot, 20, np.random.default_rng(1))
    for k in range(20):
        expected = controller.torque(q[k], v[k], q[-k], v[-k], a[k])
        assert np.max(np.abs(compiled.torque(q[k], v[k], q[-k], v[-k], a[k]) - expected)) <= 1e-12 * np.max(
            np.abs(expected)
        )


def test_check_replays_a_run_and_prints_the_worst_difference(tmp_path, capsys):
    """`ctc export --check RUN` prints the worst difference of the replay; exit 0 when equal to 1e-12."""
    run = tmp_path / "run"
    argv = ["simulate", "--controller", "adaptive", "--duration", "0.3", "--control-period", "0.002",
            "--position-noise", "1e-4", "--delay-periods", "1", "--no-figures", "--quiet",
            "--out", str(run)]  # fmt: skip
    assert main(argv) == 0
    capsys.readouterr()
    code, out, err = cli(capsys, "export", "--check", str(run))
    assert code == 0, err
    line = out.strip()
    assert line.startswith("replayed 151 control periods through ctc_law_step (q_meas, v_meas in, tau_cmd compared)")
    worst = float(line.split("worst difference ")[1].split()[0])
    assert worst <= 1e-10 and line.endswith("equal to 1e-12")


def test_check_of_a_run_whose_record_was_changed_fails(tmp_path, capsys):
    """--check can fail: a record whose commands were changed is reported DIFFERENT, exit 1."""
    import numpy as np

    from ctc.record.result import SimulationResult

    run = tmp_path / "run"
    argv = ["simulate", "--duration", "0.1", "--control-period", "0.002", "--delay-periods", "1", "--no-figures",
            "--quiet", "--out", str(run), "--record", "npz"]  # fmt: skip
    assert main(argv) == 0
    result = SimulationResult.load(run / "record.npz")
    result.tau_cmd = result.tau_cmd.copy()
    result.tau_cmd[10, 1] += 1e-6
    result.save(run / "record.npz")
    capsys.readouterr()
    code, out, _ = cli(capsys, "export", "--check", str(run))
    assert code == 1 and "DIFFERENT" in out and "at period 6, joint joint2" in out  # row 10: period 5, out at 6
    assert np.isfinite(float(out.split("worst difference ")[1].split()[0]))


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--controller", "nonsense"], ["unknown controller 'nonsense'", "ctc, feedforward, pd, pd_gravity, adaptive"]),
        (["--controller", "task_space"], ["controller.task", "robot 'two_link' has 2 joints"]),
        (["--check", "no/such/run"], ["no/such/run", "no such run folder"]),
        (["--robot", "no_such_arm.urdf"], ["no_such_arm.urdf"]),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, words):
    """An unknown kind, task_space with 3 axes on 2 joints, a missing run folder, a missing robot: one line, exit 2."""
    code, out, err = cli(capsys, "export", *argv, "--out", str(tmp_path / "law"))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("ctc export: error: ")
    for w in words:
        assert w in err
    assert not (tmp_path / "law").exists()


def test_a_task_space_config_is_exported(tmp_path, capsys):
    """A config whose controller is task_space is exported (issue 26): frame and axes printed, the task ABI declared."""
    config = tmp_path / "run.toml"
    config.write_text('[controller]\nkind = "task_space"\naxes = ["x", "z"]\n')
    code, out, err = cli(capsys, "export", "--config", str(config), "--out", str(tmp_path / "law"))
    assert code == 0 and err == ""
    assert "law 'task_space' of two_link: nq = 2, nv = 2, frame 'tool', axes x, z" in out
    header = (tmp_path / "law" / "ctc_law.h").read_text()
    assert "#define CTC_LAW_TASK_AXES 2 " in header and "int    ctc_law_task_step(" in header
