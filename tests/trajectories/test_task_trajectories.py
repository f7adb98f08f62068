"""Task-space trajectories: straight lines, circles, waypoints and tables of poses, with exact derivatives."""

import numpy as np
import pinocchio as pin
import pytest

from ctc.exceptions import InvalidConfig, InvalidData, InvalidTrajectory
from ctc.trajectories import trajectory_from_dict
from ctc.trajectories.task import Pose, TaskCircle, TaskData, TaskLine, TaskWaypoints

CURRENT = Pose(np.array([0.3, -0.1, 0.5]), pin.exp3(np.array([0.2, -0.4, 0.1])))
H = 1e-5


def finite_differences(traj, t, current=CURRENT):
    """Central differences of p and of R (ω = log₃(R(t+h) R(t−h)ᵀ) / 2h, world frame) and of the velocities."""
    plus, minus = traj.task_sample(t + H, current), traj.task_sample(t - H, current)
    dp = (plus.p - minus.p) / (2 * H)
    omega = np.array([pin.log3(a @ b.T) for a, b in zip(plus.rot, minus.rot, strict=True)]) / (2 * H)
    acc = (plus.v - minus.v) / (2 * H)
    return np.hstack([dp, omega]), acc


def all_kinds():
    waypoints = [[0.4, 0.0, 0.4, 0.0, 1.0, 0.0], [0.4, 0.2, 0.4], [0.2, 0.1, 0.6, 0.5, 0.5, 0.5]]
    table = [
        [0.3, 0.0, 0.5, 0.1, 0.0, 0.0],
        [0.35, 0.05, 0.5, 0.3, 0.2, 0.0],
        [0.4, 0.0, 0.45, 0.6, 0.1, -0.2],
        [0.4, -0.05, 0.4, 0.8, 0.0, 0.0],
    ]
    return [
        TaskLine(end=[0.5, 0.1, 0.3, 3.0, 0.1, 0.0], duration=2.0, t_start=0.25),
        TaskCircle(center=[0.3, 0.0, 0.5], normal=[0.0, 0.3, 1.0], radius=0.12, duration=3.0, turns=1.5),
        TaskWaypoints(poses=waypoints, times=[1.0, 1.5, 3.0]),
        TaskData(t=[0.0, 0.5, 1.2, 2.0], poses=table),
    ]


@pytest.mark.parametrize("traj", all_kinds(), ids=lambda t: t.kind)
def test_velocities_and_accelerations_are_the_derivatives_of_the_poses(traj):
    """ν_des and ν̇_des equal central differences of (p, R) and of ν_des (ω in the world frame) to 1e-6."""
    t = np.linspace(0.05, traj.t_end - 0.05, 37)
    t = t[np.min(np.abs(t[:, None] - np.array([0.25, 1.0, 1.5, 2.25, 3.0])), axis=1) > 1e-3]  # a jerk jumps at knots
    s = traj.task_sample(t, CURRENT)
    nu, dnu = finite_differences(traj, t)
    assert np.max(np.abs(s.v - nu)) < 1e-6
    assert np.max(np.abs(s.a - dnu)) < 1e-4


@pytest.mark.parametrize("traj", all_kinds(), ids=lambda t: t.kind)
def test_every_kind_reads_back_from_its_table(traj):
    """trajectory_from_dict(t.to_dict()) is the same trajectory (the saved config runs the same)."""
    back = trajectory_from_dict(traj.to_dict(), None)
    assert back == traj
    t = np.linspace(0, traj.t_end, 11)
    assert np.array_equal(back.task_sample(t, CURRENT).p, traj.task_sample(t, CURRENT).p)


def test_a_line_is_straight_and_rests_at_both_ends():
    """task_line: p on the segment, R on the geodesic (angle ∝ s), at rest before t_start and after the end."""
    end = np.array([0.5, 0.1, 0.3, 0.0, 2.5, 0.0])
    traj = TaskLine(end=end, duration=2.0, t_start=0.5)
    t = np.linspace(0, 3.0, 61)
    s = traj.task_sample(t, CURRENT)
    d = end[:3] - CURRENT.p
    along = (s.p - CURRENT.p) @ d / (d @ d)
    assert np.allclose(s.p, CURRENT.p + along[:, None] * d, atol=1e-15)
    u = np.clip((t - 0.5) / 2.0, 0, 1)
    assert np.allclose(along, 10 * u**3 - 15 * u**4 + 6 * u**5, atol=1e-14)
    w = pin.log3(pin.exp3(end[3:]) @ CURRENT.rot.T)
    for k, r in enumerate(s.rot):
        assert np.allclose(pin.log3(r @ CURRENT.rot.T), along[k] * w, atol=1e-12)
    rest = (t <= 0.5) | (t >= 2.5)
    assert np.all(s.v[rest] == 0) and np.all(s.a[rest] == 0)
    assert np.allclose(s.p[-1], end[:3], atol=1e-15) and np.allclose(s.rot[-1], pin.exp3(end[3:]), atol=1e-14)


def test_a_line_given_a_position_keeps_the_start_orientation():
    """An end [x, y, z] keeps the orientation of the start all along."""
    s = TaskLine(end=[0.1, 0.2, 0.3], duration=1.0).task_sample(np.linspace(0, 1, 5), CURRENT)
    assert np.allclose(s.rot, CURRENT.rot, atol=1e-15) and np.allclose(s.v[:, 3:], 0.0, atol=1e-15)


def test_start_current_or_given():
    """Start = "current" starts at the frame's pose; a given start at that pose, whatever the robot's."""
    line = TaskLine(end=[0.1, 0.2, 0.3], duration=1.0)
    assert np.array_equal(line.task_sample(0.0, CURRENT).p[0], CURRENT.p)
    given = TaskLine(end=[0.1, 0.2, 0.3], duration=1.0, start=[0.0, 0.0, 0.1, 0.0, 0.0, 0.0])
    s = given.task_sample(0.0, CURRENT)
    assert np.array_equal(s.p[0], [0.0, 0.0, 0.1]) and np.allclose(s.rot[0], np.eye(3))


def test_a_circle_stays_on_its_circle_from_the_nearest_point():
    """task_circle: |p − c| = r in the plane ⟂ n, starting at the circle's point nearest the start, turns times."""
    n = np.array([0.0, 0.3, 1.0]) / np.linalg.norm([0.0, 0.3, 1.0])
    c = np.array([0.3, 0.0, 0.5])
    traj = TaskCircle(center=c, normal=[0.0, 0.3, 1.0], radius=0.12, duration=3.0, turns=1.25)
    t = np.linspace(0, 3, 301)
    s = traj.task_sample(t, CURRENT)
    assert np.allclose(np.linalg.norm(s.p - c, axis=1), 0.12, atol=1e-15)
    assert np.allclose((s.p - c) @ n, 0.0, atol=1e-15)
    d = CURRENT.p - c
    d = d - (d @ n) * n
    assert np.allclose(s.p[0], c + 0.12 * d / np.linalg.norm(d), atol=1e-15)
    rel = s.p[-1] - c
    angle = np.arctan2(np.cross(d, rel) @ n, d @ rel)
    assert angle == pytest.approx(0.5 * np.pi, abs=1e-12)  # 1.25 turns end a quarter turn on
    assert np.allclose(s.rot, CURRENT.rot)


def test_waypoints_are_reached_at_their_times_at_rest():
    """task_waypoints: pose k at times[k], at rest there; three numbers keep the orientation before."""
    poses = [[0.4, 0.0, 0.4, 0.0, 1.0, 0.0], [0.4, 0.2, 0.4], [0.2, 0.1, 0.6, 0.5, 0.5, 0.5]]
    traj = TaskWaypoints(poses=poses, times=[1.0, 1.5, 3.0])
    s = traj.task_sample([0.0, 1.0, 1.5, 3.0, 4.0], CURRENT)
    assert np.allclose(s.p[0], CURRENT.p)
    for k, row in zip((1, 2, 3), poses, strict=True):
        assert np.allclose(s.p[k], row[:3], atol=1e-15)
        assert np.allclose(s.v[k], 0.0) and np.allclose(s.a[k], 0.0, atol=1e-12)
    assert np.allclose(s.rot[2], pin.exp3(np.array([0.0, 1.0, 0.0])), atol=1e-14)
    assert np.allclose(s.p[4], poses[-1][:3])


def test_a_table_of_poses_passes_through_its_samples_and_rests_outside(tmp_path):
    """task_data: through every (t, pose) of a CSV table; at rest before the first and after the last time."""
    rows = np.array([[0.0, 0.3, 0.0, 0.5, 0.1, 0.0, 0.0], [0.5, 0.35, 0.05, 0.5, 0.3, 0.2, 0.0],
                     [1.2, 0.4, 0.0, 0.45, 0.6, 0.1, -0.2]])  # fmt: skip
    path = tmp_path / "poses.csv"
    np.savetxt(path, rows, delimiter=",", header="t,x,y,z,rx,ry,rz", comments="")
    traj = TaskData(file=str(path))
    s = traj.task_sample(np.concatenate([rows[:, 0], [2.0]]), CURRENT)
    assert np.allclose(s.p[:3], rows[:, 1:4], atol=1e-15)
    for k in range(3):
        assert np.allclose(s.rot[k], pin.exp3(rows[k, 4:]), atol=1e-12)
    assert np.all(s.v[3] == 0) and np.all(s.a[3] == 0) and np.allclose(s.p[3], rows[-1, 1:4])
    assert np.allclose(s.v[0, :3], 0.0, atol=1e-12) and np.allclose(s.v[2, :3], 0.0, atol=1e-12)  # clamped p


def test_bad_tables_and_values_are_refused_by_name(tmp_path):
    """Missing columns, a bad start, a pose of 4 numbers, times not increasing: one error naming the key."""
    path = tmp_path / "poses.csv"
    path.write_text("t,x,y,z\n0,1,2,3\n1,1,2,3\n")
    with pytest.raises(InvalidData, match="'rx'"):
        TaskData(file=str(path))
    with pytest.raises(InvalidTrajectory, match="start"):
        TaskLine(end=[0, 0, 0], duration=1.0, start="here")
    with pytest.raises(InvalidTrajectory, match="end"):
        TaskLine(end=[0, 0, 0, 1], duration=1.0)
    with pytest.raises(InvalidTrajectory, match="times"):
        TaskWaypoints(poses=[[0, 0, 0], [1, 0, 0]], times=[1.0, 0.5])
    with pytest.raises(InvalidConfig, match=r"trajectory\.end"):
        trajectory_from_dict({"kind": "task_line", "end": "far", "duration": 1.0}, None)
    with pytest.raises(InvalidConfig, match=r"trajectory\.normal"):
        trajectory_from_dict({"kind": "task_circle", "center": [0, 0, 0], "radius": 1.0, "duration": 1.0}, None)
