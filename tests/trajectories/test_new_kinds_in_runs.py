"""Every new kind of issue 22 in runs: both engines, run folders, sweeps and the ``--trajectory`` flag.

The Python loop and the compiled kernel give the same record; a run folder repeats its run.
"""

from __future__ import annotations

import numpy as np
import pytest
from trajectories.motions import motion_csv, rest_to_rest, smooth_motion

import ctc
from ctc.cli import main
from ctc.runs.run import build_run
from ctc.trajectories import FunctionTrajectory, trajectory_from_samples

T = np.round(np.arange(0.0, 1.0 + 0.005, 0.01), 12)
WAYPOINTS = {"kind": "waypoints", "times": [0.0, 0.3, 0.7, 1.0], "positions": [[0, 0], [0.5, 0.2], [0.2, 0.6], [0, 0]]}
TIMED = {"kind": "waypoints", "positions": [[0.0, 0.0], [0.8, 1.2], [1.5, 0.3]], "velocity_limit": [3.0, 4.0],
         "acceleration_limit": [20.0, 30.0]}  # fmt: skip


def _tables(tmp_path) -> dict[str, dict]:
    q = smooth_motion(T)
    plain = motion_csv(tmp_path / "plain.csv", T, q)
    hermite = motion_csv(tmp_path / "hermite.csv", T, q, v=smooth_motion(T, 1), a=smooth_motion(T, 2))
    return {
        "data": {"kind": "data", "file": str(plain)},
        "data_hermite": {"kind": "data", "file": str(hermite)},
        "data_smoothing": {"kind": "data", "file": str(plain), "smoothing": 1e-6},
        "data_inline": trajectory_from_samples(T, q).to_dict(),
        "waypoints": WAYPOINTS,
        "minimum_jerk": {**WAYPOINTS, "interpolation": "minimum_jerk"},
        "time_optimal": {**TIMED, "timing": "time_optimal", "torque_limit": [15.0, 5.0]},
        "jerk_limited": {**TIMED, "timing": "jerk_limited", "jerk_limit": [200.0, 300.0]},
        "data_time_optimal": {"kind": "data", "file": str(plain), "timing": "time_optimal", "velocity_limit": 2.0},
    }


KINDS = ["data", "data_hermite", "data_smoothing", "data_inline", "waypoints", "minimum_jerk", "time_optimal",
         "jerk_limited", "data_time_optimal"]  # fmt: skip
ARRAYS = ("t", "q", "v", "q_des", "v_des", "a_des", "tau", "e", "e_dot", "a")
ENGINES = ("python", "kernel")


@pytest.mark.parametrize("control_period", [None, 0.002], ids=["continuous", "sampled"])
@pytest.mark.parametrize("kind", KINDS)
def test_both_engines_give_the_same_record_on_every_new_kind(tmp_path, kind, control_period):
    """The Python loop and the compiled kernel run a spec of each new kind to the same record (1e-12 of its scale)."""
    table = _tables(tmp_path)[kind]
    sim = {"duration": 1.0, "control_period": control_period} if control_period else {"duration": 1.0}
    records = [
        ctc.run(ctc.RunSpec.from_dict({"trajectory": table, "simulation": {**sim, "engine": engine}}))
        for engine in ("python", "kernel")
    ]
    for name in ARRAYS:
        a, b = getattr(records[0], name), getattr(records[1], name)
        scale = max(1.0, float(np.max(np.abs(a))))
        assert float(np.max(np.abs(a - b))) <= 1e-12 * scale, name


def test_both_engines_give_the_same_record_on_a_function_trajectory(two_link):
    """A function trajectory runs on both engines of ctc.simulate with the same record (1e-12)."""
    traj = FunctionTrajectory(lambda t: (rest_to_rest(t), rest_to_rest(t, 1), rest_to_rest(t, 2)), 2, t_end=1.0)
    a, b = (ctc.simulate(two_link, None, traj, duration=1.0, engine=e, initial_error=0.01) for e in ENGINES)
    for name in ARRAYS:
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["data", "data_inline", "minimum_jerk", "time_optimal", "jerk_limited"])
def test_a_run_folder_of_a_new_kind_repeats_its_run(tmp_path, kind):
    """A run folder's config.toml holds the trajectory's table (a file as its path and SHA-256): it runs the same."""
    table = _tables(tmp_path)[kind]
    spec = ctc.RunSpec.from_dict({"trajectory": table, "simulation": {"duration": 1.0, "engine": "kernel"}})
    first = ctc.run(spec, out=tmp_path / "run", figures=False)
    saved = ctc.RunSpec.load(tmp_path / "run" / "config.toml")
    assert saved.trajectory == build_run(spec).trajectory
    again = ctc.run(saved)
    np.testing.assert_array_equal(again.q, first.q)
    np.testing.assert_array_equal(again.q_des, first.q_des)


def test_a_sweep_runs_a_data_table_and_a_timing_limit_as_an_axis(tmp_path):
    """A sweep over K_p on a data table, and one over the time-optimal torque limit (each value retimed once)."""
    table = _tables(tmp_path)
    gains = ctc.sweep({"duration": 1.0, "trajectory": table["data"],
                       "sweep": {"kind": "grid", "controller.kp": [20.0, 80.0]}}, workers=1, figures=False)  # fmt: skip
    errors = gains.table.column("max_abs_error").to_pylist()
    assert len(errors) == 2 and max(max(e) for e in errors) <= 1e-10  # exact plant, started on the spline
    limits = ctc.sweep({"duration": 1.5, "trajectory": table["time_optimal"],
                        "sweep": {"kind": "grid", "trajectory.torque_limit": [[15.0, 5.0], [30.0, 10.0]]}},
                       workers=1, figures=False)  # fmt: skip
    assert limits.table.num_rows == 2 and set(limits.table.column("status").to_pylist()) == {"completed"}


def test_the_trajectory_flag_takes_a_toml_table_with_a_file_beside_it(tmp_path, capsys, monkeypatch):
    """``--trajectory motion.toml`` whose ``file`` is relative: taken from the TOML file's folder, wherever ctc runs."""
    folder = tmp_path / "motions"
    folder.mkdir()
    motion_csv(folder / "m.csv", T, rest_to_rest(T))
    (folder / "motion.toml").write_text('[trajectory]\nkind = "data"\nfile = "m.csv"\n')
    monkeypatch.chdir(tmp_path)
    code = main(["simulate", "--trajectory", str(folder / "motion.toml"), "--duration", "1.0", "--out", "out",
                 "--no-figures", "--quiet"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    saved = ctc.RunSpec.load(tmp_path / "out" / "config.toml").trajectory
    assert saved is not None and saved.to_dict()["file"] == str(folder / "m.csv")


def test_the_flag_overrides_the_config_s_trajectory(tmp_path, capsys):
    """``--config`` with a [trajectory] and ``--trajectory`` too: the flag's motion runs."""
    config = tmp_path / "run.toml"
    config.write_text('[trajectory]\nkind = "quintic"\nq_start = 0.0\nq_end = 1.0\nduration = 1.0\n')
    table = motion_csv(tmp_path / "m.csv", T, rest_to_rest(T))
    code = main(["simulate", "--config", str(config), "--trajectory", str(table), "--duration", "1.0",
                 "--out", str(tmp_path / "out"), "--no-figures", "--quiet"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert ctc.RunSpec.load(tmp_path / "out" / "config.toml").trajectory.kind == "data"
