"""`ctc simulate` and `ctc compare` with a task-space controller: config keys, records, summary, figures, refusals."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import ctc
from ctc.cli import main
from ctc.record.result import SimulationResult

#: The paper's arm bent at q0 = (0.4, 0.8): its tool is at (-0.34358, 0, -0.33369) [m]; a planar task on x, z.
ARM = """
[robot]
source = "two_link"

[controller]
kind = "task_space"
axes = ["x", "z"]
{gains}

[trajectory]
{trajectory}

[simulation]
duration = 1.2
q0 = [0.4, 0.8]
"""
LINE = 'kind = "task_line"\nstart = [-0.33, 0.0, -0.34]\nend = [-0.30, 0.0, -0.30]\nduration = 0.8'
CIRCLE = (  # through the tool's start, 4 cm to its right
    'kind = "task_circle"\ncenter = [-0.30357893, 0.0, -0.33368887]\nnormal = [0.0, 1.0, 0.0]\nradius = 0.04\n'
    "duration = 1.0"
)


def write(tmp_path, gains="wn = 6.0\nzeta = 0.8", trajectory=LINE, name="run.toml"):
    path = tmp_path / name
    path.write_text(ARM.format(gains=gains, trajectory=trajectory))
    return path


def tool_position(q):
    robot = ctc.load_robot("two_link")
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    return pin.updateFramePlacement(robot.model, data, robot.model.getFrameId("tool")).translation


def test_simulate_writes_task_columns_summary_and_figures(tmp_path, capsys):
    """A task_space run: x_des_*, x_*, ex_* columns, max/RMS task error in summary.json and the table, the figures."""
    out = tmp_path / "run"
    assert main(["simulate", "--config", str(write(tmp_path)), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "task axis" in printed and "x [m]" in printed and "z [m]" in printed
    summary = json.loads((out / "summary.json").read_text())
    task = summary["task"]
    assert task["frame"] == "tool" and task["axes"] == ["x", "z"] and summary["controller"] == "task_space"
    result = SimulationResult.load(out / "record.parquet")
    for name in ("x_des_x [m]", "x_rz [rad]", "ex_z [m]"):
        assert name in result.columns()
    p = np.array([tool_position(q) for q in result.q])
    assert np.allclose(result.x[:, :3], p, atol=1e-15)  # the recorded pose is the tool's
    assert np.allclose(result.ex[:, :3], result.x_des[:, :3] - p, atol=1e-15)
    assert task["max_abs_task_error"] == pytest.approx(np.max(np.abs(result.ex[:, [0, 2]]), axis=0).tolist())
    assert task["rms_task_error"] == pytest.approx(np.sqrt(np.mean(result.ex[:, [0, 2]] ** 2, axis=0)).tolist())
    for name in ("task_errors.png", "path.png"):
        assert (out / name).stat().st_size > 0


def test_a_saved_config_runs_again_the_same(tmp_path):
    """The run folder's config.toml (kp, kd resolved from wn, zeta; the task keys) gives the same record."""
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["simulate", "--config", str(write(tmp_path)), "--out", str(first), "--no-figures", "--quiet"]) == 0
    saved = (first / "config.toml").read_text()
    assert 'kind = "task_space"' in saved and "axes = [" in saved and 'kind = "task_line"' in saved
    assert main(["simulate", "--config", str(first / "config.toml"), "--out", str(again), "--no-figures"]) == 0
    a, b = (SimulationResult.load(d / "record.parquet") for d in (first, again))
    assert np.array_equal(a.q, b.q) and np.array_equal(a.ex, b.ex)


@pytest.mark.parametrize(
    ("gains", "trajectory", "needle"),
    [
        ('kp = 25.0\nkd = 10.0\nframe = "flange"', LINE, "controller.frame"),
        ('kp = 25.0\nkd = 10.0\ntask = "pose"', LINE, "controller.axes"),
        ("kp = [25.0, 25.0, 25.0]\nkd = 10.0", LINE, "kp"),
        ("kp = 25.0\nkd = 10.0", 'kind = "task_line"\nstart = [0.9, 0.0, 0.0]\nend = [0.1, 0.0, -0.3]\nduration = 1.0',
         "out of reach"),
    ],
    ids=["unknown_frame", "rotation_axes_in_a_position_axes_list", "gains_per_axis", "start_out_of_reach"],
)  # fmt: skip
def test_bad_task_input_is_one_line_and_exit_2(tmp_path, capsys, gains, trajectory, needle):
    """An unknown frame, axes that do not fit, gains of another size, a start out of reach: exit 2, one line."""
    if "pose" in gains:
        gains = gains.replace('task = "pose"', 'task = "position"\n') + "\n"
        text = ARM.format(gains=gains, trajectory=trajectory).replace('axes = ["x", "z"]', 'axes = ["x", "rz"]')
        path = tmp_path / "run.toml"
        path.write_text(text)
    else:
        path = write(tmp_path, gains=gains, trajectory=trajectory)
    code = main(["simulate", "--config", str(path), "--out", str(tmp_path / "out"), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and needle in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_a_pose_task_with_more_axes_than_joints_is_refused(tmp_path, capsys):
    """A pose task on the 2-joint arm: 6 axes > 2 joints, refused by name (exit 2)."""
    path = write(tmp_path, gains='kp = 25.0\nkd = 10.0\ntask = "pose"').read_text().replace('axes = ["x", "z"]\n', "")
    (tmp_path / "pose.toml").write_text(path)
    code = main(["simulate", "--config", str(tmp_path / "pose.toml"), "--out", str(tmp_path / "o"), "--no-figures"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "6 axes" in err and "2 joints" in err


def test_task_keys_with_a_joint_controller_are_refused(tmp_path, capsys):
    """frame, axes ... belong to kind task_space: with kind "ctc" they are refused by key."""
    text = write(tmp_path).read_text().replace('kind = "task_space"', 'kind = "ctc"')
    (tmp_path / "ctc.toml").write_text(text)
    code = main(["simulate", "--config", str(tmp_path / "ctc.toml"), "--out", str(tmp_path / "o"), "--no-figures"])
    assert code == 2 and "controller.axes" in capsys.readouterr().err


def test_compare_task_space_with_joint_space_on_the_same_motion(tmp_path, capsys):
    """`ctc compare`: the task-space law and joint-space laws following the path by inverse kinematics; task errors."""
    out = tmp_path / "cmp"
    path = write(tmp_path, gains="kp = 25.0\nkd = 10.0", trajectory=CIRCLE)
    argv = ["compare", "--config", str(path), "--controllers", "task_space,ctc,pd_gravity", "--out", str(out)]
    assert main(argv) == 0
    assert "max |ex|" in capsys.readouterr().out
    doc = json.loads((out / "compare.json").read_text())
    rows = {row["controller"]: row for row in doc["rows"]}
    assert set(rows) == {"task_space", "ctc", "pd_gravity"}
    for row in rows.values():
        assert len(row["max_abs_task_error"]) == 2  # the task's axes x, z
    # exact model: both computed-torque laws track the frame's path closely; PD with gravity lags it
    assert max(rows["task_space"]["rms_task_error"]) < 1e-6 and max(rows["ctc"]["rms_task_error"]) < 1e-4
    assert max(rows["pd_gravity"]["rms_task_error"]) > 10 * max(rows["ctc"]["rms_task_error"])


def test_the_animation_draws_the_target_frame_and_the_desired_path(tmp_path):
    """The viewer of a task-space run: a triad at x_des on every frame, the desired path, no posture ghost."""
    import umsgpack

    from ctc.viz import viewer
    from ctc.viz.record import frame_indices
    from ctc.viz.server import LocalScene, import_meshcat

    out = tmp_path / "run"
    html = out / "run.html"
    path = write(tmp_path, trajectory=CIRCLE)
    assert main(["simulate", "--config", str(path), "--out", str(out), "--no-figures", "--html", str(html)]) == 0
    assert html.stat().st_size > 0
    result = SimulationResult.load(out / "record.parquet")
    q_des, target = viewer.desired_of(result)
    assert q_des is None and target is result.x_des
    scene = LocalScene()
    robot = ctc.load_robot("two_link")
    viewer.build_scene(import_meshcat().Visualizer(window=scene), robot, result.t, result.q, q_des, target=target)
    clips = umsgpack.unpackb(scene.tree.animation)["animations"]
    assert not any("/desired/" in c["path"] for c in clips)  # no ghost of the posture
    (clip,) = [c["clip"] for c in clips if c["path"] == "/meshcat/target"]
    track = next(tr for tr in clip["tracks"] if tr["name"] == ".position")
    idx = frame_indices(result.t, 30.0)
    shown = np.array([k["value"] for k in track["keys"]])
    assert np.allclose(shown, result.x_des[idx, :3], atol=1e-12)
    assert scene.tree["meshcat"]["paths"]["desired"].object is not None
