"""The task-space replay: ctc_law_task_step fed a sampled task run's record and x_des reproduces its commands."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ctc.assembly import hold_steps
from ctc.cli import main
from ctc.exceptions import InvalidConfig
from ctc.export import check_run, compile_export, law_of_run, replay_record, task_at_steps, write_export
from ctc.runs.run import build_run
from ctc.runs.saved import simulate_to_folder
from ctc.spec.run_spec import RunSpec

#: The paper's arm bent at q0 = (0.4, 0.8), its tool along a line in its plane (x, z), measured with noise, an
#: encoder, filtered differences, the command 2 periods late, sampled every 2 ms.
ARM = {
    "robot.source": "two_link",
    "controller.kind": "task_space",
    "controller.axes": ["x", "z"],
    "controller.wn": 6.0,
    "controller.zeta": 0.8,
    "controller.delay_periods": 2,
    "trajectory.kind": "task_line",
    "trajectory.start": [-0.33, 0.0, -0.34],
    "trajectory.end": [-0.30, 0.0, -0.30],
    "trajectory.duration": 0.4,
    "simulation.duration": 0.5,
    "simulation.q0": [0.4, 0.8],
    "simulation.control_period": 0.002,
    "sensor.position_noise": 2e-4,
    "sensor.encoder_counts": 200_000,
    "sensor.velocity": "difference",
    "sensor.velocity_filter_hz": 40.0,
}
#: The UR5's tool0 on a pose task: a line with its orientation turning, noisy and delayed, sampled every 3 ms.
UR5 = {
    "robot.source": "ur5",
    "controller.kind": "task_space",
    "controller.frame": "tool0",
    "controller.task": "pose",
    "controller.wn": 8.0,
    "controller.zeta": 0.9,
    "controller.delay_periods": 1,
    "trajectory.kind": "task_line",
    "trajectory.start": "current",
    "trajectory.end": [0.45, 0.10, 0.30, 3.14159, 0.0, 0.0],
    "trajectory.duration": 0.3,
    "simulation.duration": 0.36,
    "simulation.q0": [0.0, -1.2, 1.5, -1.9, -1.57, 0.0],
    "simulation.control_period": 0.003,
    "sensor.position_noise": 1e-4,
}


def _replay(spec: RunSpec, tmp_path, task=None):
    run = build_run(spec)
    result = run.simulate()
    law = law_of_run(run)
    write_export(law, tmp_path / "law")
    compiled = compile_export(tmp_path / "law")
    s = spec.simulation
    grid = task_at_steps(run) if task is None else task
    return result, replay_record(compiled, law, result, s.dt, hold_steps(s.control_period, s.dt), task=grid)


@pytest.mark.parametrize("engine", ["python", "kernel", "auto"])
def test_a_noisy_delayed_sampled_task_run_replays_to_1e_12(tmp_path, engine):
    """Noise, encoder, filtered differences, a 2-period delay: ctc_law_task_step gives every recorded command."""
    result, check = _replay(RunSpec().with_values({**ARM, "simulation.engine": engine}), tmp_path)
    assert result.q_meas is not None and result.tau_cmd is not None
    assert engine == "auto" or result.info.engine == engine  # both engines' records
    assert check.periods == 251 and check.fed == "q_meas, v_meas, x_des" and check.compared == "tau_cmd"
    assert check.function == "ctc_law_task_step" and "ctc_law_task_step" in check.line()
    assert check.worst_rel <= 1e-12 and check.passed, check.line()


def test_a_pose_task_on_the_ur5_replays_to_1e_12(tmp_path):
    """The UR5's tool0 turning on six axes (log3 of a changing orientation error), noisy, delayed: equal to 1e-12."""
    _, check = _replay(RunSpec().with_values(UR5), tmp_path)
    assert check.periods == 121 and check.passed, check.line()


def test_the_target_fed_matters(tmp_path):
    """The replay can fail: x_des one step late (the row of step k + 1 at step k) gives other commands."""
    spec = RunSpec().with_values(ARM)
    task = task_at_steps(build_run(spec))
    assert task is not None
    late = dataclasses.replace(task, p=np.roll(task.p, -1, axis=0), v=np.roll(task.v, -1, axis=0),
                               a=np.roll(task.a, -1, axis=0))  # fmt: skip
    _, check = _replay(spec, tmp_path, task=late)
    assert not check.passed and check.worst_rel > 1e-9


def test_task_at_steps_is_the_engines_grid_at_the_steps(tmp_path):
    """task_at_steps gives the frame's target at t = k dt: p_des(0) is the line's start, the rows one per step."""
    run = build_run(RunSpec().with_values(ARM))
    task = task_at_steps(run)
    assert task is not None and task.p.shape == (501, 3) and task.rot.shape == (501, 9)
    np.testing.assert_allclose(task.p[0], ARM["trajectory.start"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(task.p[400], ARM["trajectory.end"], rtol=0, atol=1e-15)  # the line ends at 0.4 s
    assert task_at_steps(build_run(RunSpec())) is None  # a joint-space run has none


def test_a_task_law_without_its_target_is_refused(tmp_path):
    """Replaying a task-space record without x_des is refused by name (task_at_steps)."""
    spec = RunSpec().with_values({**ARM, "simulation.duration": 0.02})
    run = build_run(spec)
    law = law_of_run(run)
    write_export(law, tmp_path)
    with pytest.raises(InvalidConfig, match="task_at_steps"):
        replay_record(compile_export(tmp_path), law, run.simulate(), 1e-3, 2)


def test_check_run_and_the_cli_on_a_task_run_folder(tmp_path, capsys):
    """check_run and `ctc export --check RUN` replay a task-space run folder: equal, exit 0."""
    run = build_run(RunSpec().with_values(ARM))
    simulate_to_folder(run, tmp_path / "run", figures=False)
    check = check_run(tmp_path / "run", out=tmp_path / "law")
    assert check.passed and check.periods == 251 and check.function == "ctc_law_task_step"
    assert "#define CTC_LAW_TASK_AXES 2 " in (tmp_path / "law" / "ctc_law.h").read_text()
    capsys.readouterr()
    assert main(["export", "--check", str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    assert "through ctc_law_task_step (q_meas, v_meas, x_des in, tau_cmd compared)" in out and "equal to 1e-12" in out
