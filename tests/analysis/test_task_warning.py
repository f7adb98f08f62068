"""The pre-run warning of a task-space run: one sampled loop per task axis, named by its axis.

The task-space law makes each task axis's error the double integrator the joint-space law makes of each joint's
(issue 23), so the same exact sampled loop (issue 24) warns of gains a control period and a delay make unstable —
naming the axis, not a joint whose gains they are not.
"""

from __future__ import annotations

from ctc.cli import main

TASK_RUN = """[robot]
source = "ur5"
[controller]
kind = "task_space"
frame = "tool0"
task = "position"
wn = 150.0
zeta = 1.0
delay_periods = {delay}
[trajectory]
kind = "task_line"
end = [0.45, 0.10, 0.30]
duration = 2.0
[simulation]
duration = 0.3
control_period = 0.005
q0 = [0.0, -1.2, 1.5, -1.9, -1.57, 0.0]
"""


def _warnings(tmp_path, capsys, delay: int) -> list[str]:
    config = tmp_path / f"task{delay}.toml"
    config.write_text(TASK_RUN.format(delay=delay))
    main(["simulate", "--config", str(config), "--out", str(tmp_path / f"run{delay}"), "--no-figures"])
    return [line for line in capsys.readouterr().err.splitlines() if "make the sampled loop unstable" in line]


def test_a_task_space_run_is_warned_per_task_axis_before_it_diverges(tmp_path, capsys):
    """ω_n 150, T 5 ms, d 2: each of x, y, z warned with the joint-space case's spectral radius 1.448."""
    warned = _warnings(tmp_path, capsys, 2)
    assert [line.split("'")[1] for line in warned] == ["x", "y", "z"]
    assert all("task axis" in line and "1.448" in line for line in warned)


def test_without_the_delay_the_task_space_run_is_not_warned(tmp_path, capsys):
    assert _warnings(tmp_path, capsys, 0) == []


def test_analyze_refuses_a_task_space_law_by_name(tmp_path, capsys):
    config = tmp_path / "task.toml"
    config.write_text(TASK_RUN.format(delay=2))
    assert main(["analyze", "--config", str(config)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controller.kind" in err[0] and "task-space" in err[0]
