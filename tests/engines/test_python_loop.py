"""The two engines on one contract: the kernel gives the Python loop's record, for every built-in controller."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ctc import simulation
from ctc.assembly import DEFAULT_MAX_SPEED, desired_grid, initial_state, steps_for
from ctc.controller import ComputedTorque, Controller, make_controller
from ctc.engines import kernel, python_loop
from ctc.engines.contract import RECORD_FIELDS, LoopInput, empty_record
from ctc.exceptions import InvalidSimulation, KernelUnavailable, SimulationDiverged
from ctc.gains import Gains
from ctc.names import JOINT_SPACE_KINDS
from ctc.robot import Robot, load_robot
from ctc.simulation import simulate, tracking_errors

ROBOTS = {
    "two_link": lambda: load_robot("two_link"),
    "panda": lambda: load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"]),
    "double_pendulum_continuous": lambda: load_robot("double_pendulum_continuous"),
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request: pytest.FixtureRequest) -> Robot:
    return ROBOTS[request.param]()


def _controller(robot: Robot, kind: str) -> Controller:
    return make_controller(kind, robot, Gains.from_values(40.0, 12.6, robot.nv), copy_model=True)


@pytest.mark.parametrize("period", [None, 5e-3], ids=["continuous", "sampled"])
@pytest.mark.parametrize("kind", JOINT_SPACE_KINDS)  # task_space: tests/controller/test_task_space.py
def test_kernel_equals_python(robot, kind, period):
    """Same robot, controller, mode and start off the trajectory: records agree to ≤ 1e-12."""
    ctrl = _controller(robot, kind)
    kwargs = {"duration": 0.5, "control_period": period, "initial_error": 0.05}
    py = simulate(robot, ctrl, engine="python", **kwargs)
    kern = simulate(robot, ctrl, engine="kernel", **kwargs)
    assert py.info.engine == "python" and kern.info.engine == "kernel"
    assert len(py.t) == len(kern.t) == 501
    for name in ("q", "v", "tau", "e", "e_dot"):
        assert np.max(np.abs(getattr(py, name) - getattr(kern, name))) <= 1e-12, name


def test_kernel_stops_at_once_when_the_stop_flag_is_set():
    """A stop flag set before the run: the kernel ends at its first check with no rows, "interrupted"."""
    robot = load_robot("two_link")
    n = steps_for(1.0, 1e-3)
    grid = desired_grid(robot, simulation.default_trajectory(robot), 1e-3, n)
    q0, v0 = initial_state(robot, grid)
    inp = LoopInput(robot.model, _controller(robot, "ctc"), grid, q0, v0, 1e-3, n)
    law = inp.controller.kernel_law()
    assert law is not None
    flags = np.array([0, 1], dtype=np.int64)
    [case] = kernel.run_cases([inp], [law], [empty_record(inp.plant, n)], 1, flags)
    assert (case.rows, case.status, case.steps) == (0, "interrupted", 0)


def test_auto_picks_generated_code_for_builtins_and_python_otherwise():
    """engine="auto": generated dynamics for computed torque (a 150-s run repays the build), Python for a user's."""
    from ctc.controller import ComputedTorque

    class Mine(ComputedTorque):
        """A user's variant (its torque could be anything)."""

    robot = load_robot("two_link")
    run = simulate(robot, duration=150.0)
    assert (run.info.engine, run.info.engine_note) == ("generated", None)
    same = simulate(robot, duration=150.0, engine="kernel")
    assert np.max(np.abs(run.q - same.q)) <= 1e-12 and np.max(np.abs(run.tau - same.tau)) <= 1e-12 * np.max(
        np.abs(same.tau)
    )
    mine = Mine(robot, Gains.from_values(40.0, 12.6, 2))
    assert simulate(robot, mine, duration=0.1).info.engine == "python"
    with pytest.raises(KernelUnavailable, match="Mine"):
        simulate(robot, mine, duration=0.1, engine="kernel")


def test_auto_falls_back_to_the_kernel_with_one_line_saying_why(tmp_path, monkeypatch):
    """No working C compiler for a model not compiled yet: "auto" runs the kernel and the note names the compiler."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    robot = load_robot("two_link", gravity=7.25)  # numbers no other test compiled in this process
    run = simulate(robot, duration=150.0)  # a run that repays a build: "auto" tries to build
    assert run.info.engine == "kernel"
    note = run.info.engine_note
    assert "\n" not in note and "not generated dynamics" in note and "C compiler 'false' failed" in note
    with pytest.raises(KernelUnavailable, match="C compiler 'false' failed"):
        simulate(robot, duration=0.1, engine="generated")


def test_auto_falls_back_to_the_kernel_for_a_joint_generated_code_does_not_write():
    """The Panda's mimic fingers: "auto" runs the kernel, and the note names the joint."""
    panda = load_robot("panda")
    assert panda.mimic_joints
    run = simulate(panda, duration=0.05)
    assert run.info.engine == "kernel"
    assert "not generated dynamics" in run.info.engine_note and "mimic" in run.info.engine_note


def test_the_cli_prints_the_fallback_once(tmp_path, monkeypatch, capsys):
    """`ctc simulate` says in one warning line why "auto" did not take generated code, and still runs."""
    from ctc.cli import main

    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "false")
    out = tmp_path / "run"
    code = main(["simulate", "--gravity", "7.5", "--duration", "150", "--no-figures", "--out", str(out)])
    assert code == 0
    lines = [x for x in capsys.readouterr().err.splitlines() if "engine 'auto'" in x]
    assert len(lines) == 1 and lines[0].startswith("ctc simulate: warning: engine 'auto': the Pinocchio kernel runs")


@pytest.fixture(scope="module")
def stiff_divergence() -> dict[str, SimulationDiverged]:
    """The stiff sampled run (K_p = 1e6, 10 ms hold) diverging in each engine: the errors by engine."""
    robot = load_robot("two_link")
    stiff = make_controller("ctc", robot, Gains.from_values(1e6, 2e3, 2))
    errors = {}
    for engine in ("python", "kernel"):
        with pytest.raises(SimulationDiverged) as info:
            simulate(robot, stiff, control_period=1e-2, duration=5.0, engine=engine)
        errors[engine] = info.value
    return errors


def test_kernel_divergence_keeps_the_partial_record(stiff_divergence):
    """The stiff sampled run diverges in the kernel at the same step as in Python, with the same rows (1e-9).

    (The kernel computes the two-link plant's acceleration by CRBA + Cholesky, Python by ABA: equal to
    ~1e-14 per step, which the diverging run amplifies.)
    """
    errors = stiff_divergence
    assert errors["python"].step == errors["kernel"].step
    np.testing.assert_allclose(errors["python"].result.q, errors["kernel"].result.q, rtol=1e-9, atol=1e-12)


def test_unknown_engine_is_refused():
    """An engine name that does not exist is an InvalidSimulation naming the valid ones."""
    with pytest.raises(InvalidSimulation, match="auto, python, kernel"):
        simulate(load_robot("two_link"), duration=0.1, engine="gpu")  # type: ignore[arg-type]


def test_kernel_divergence_names_the_joint_like_python(stiff_divergence):
    """The kernel's divergence message names the same quantity and joints as the Python loop's."""
    messages = {engine: (str(err), err.joint) for engine, err in stiff_divergence.items()}
    assert messages["python"] == messages["kernel"]
    assert "joint1" in messages["kernel"][0]


@pytest.mark.parametrize("engine", ["python", "kernel"])
def test_recorded_errors_are_the_tracking_errors_of_the_record(robot, engine):
    """Each engine's e and e_dot are exactly tracking_errors() of its recorded q, v against the desired samples."""
    result = simulate(robot, _controller(robot, "pd"), duration=0.2, initial_error=0.05, engine=engine)
    e, e_dot = tracking_errors(robot, result.q, result.v, result.q_des, result.v_des)
    np.testing.assert_array_equal(result.e, e)
    np.testing.assert_array_equal(result.e_dot, e_dot)


def _stiff_input(robot: Robot) -> LoopInput:
    """K_p = 1e6 held for 10 ms from the paper's start: diverges (|v| > 1000 rad/s) within 5 s."""
    n = steps_for(5.0, 1e-3)
    grid = desired_grid(robot, simulation.default_trajectory(robot), 1e-3, n)
    q0, v0 = initial_state(robot, grid)
    stiff = make_controller("ctc", robot, Gains.from_values(1e6, 2e3, 2))
    return LoopInput(robot.model, stiff, grid, q0, v0, 1e-3, n, hold=10, v_bound=DEFAULT_MAX_SPEED)


def test_both_engines_return_the_same_output_and_failing_row_on_divergence():
    """On a diverging run both loops keep the same rows and the same unhealthy row: same step, joint and message."""
    inp = _stiff_input(load_robot("two_link"))
    with np.errstate(over="ignore", invalid="ignore"):
        py, kern = python_loop.run_loop(inp), kernel.run_loop(inp)
    assert py.status == kern.status == "diverged" and py.rows == kern.rows > 0
    for key in RECORD_FIELDS:
        scale = max(1.0, float(np.max(np.abs(getattr(py, key)))))
        assert np.max(np.abs(getattr(py, key) - getattr(kern, key))) <= 1e-12 * scale, key
    a, b = py.divergence, kern.divergence
    assert a is not None and b is not None
    assert (a.step, a.cause, a.joint, a.message) == (b.step, b.cause, b.joint, b.message)
    assert a.step == py.rows and a.cause == "v_bound" and a.message.startswith("|v| > 1000 rad/s at joint")
    for key in RECORD_FIELDS:
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=1e-9, atol=1e-12, err_msg=key)
    assert np.max(np.abs(a.v)) > 1e3 >= np.max(np.abs(py.v))  # the failing row is past the bound, the rows are not


def test_a_controller_subclass_runs_in_python_only():
    """A subclass of a built-in controller hands the kernel no law: Python runs it, the kernel refuses it."""

    class Softer(ComputedTorque):
        """A user's variant: half the torque."""

        def torque(self, q, v, q_des, v_des, a_des):  # type: ignore[no-untyped-def]
            return 0.5 * super().torque(q, v, q_des, v_des, a_des)

    robot = load_robot("two_link")
    mine = Softer(robot, Gains.from_values(40.0, 12.6, 2))
    assert mine.kernel_law() is None
    stiff = _stiff_input(robot)
    inp = replace(stiff, controller=mine, hold=0, n_steps=50, grid=stiff.grid.window(0, 50))
    out = python_loop.run_loop(inp)
    assert out.status == "completed" and out.rows == 51
    desired = inp.grid.q[0], inp.grid.v[0], inp.grid.a[0]
    np.testing.assert_array_equal(out.tau[0], 0.5 * ComputedTorque.torque(mine, inp.q0, inp.v0, *desired))
    with pytest.raises(KernelUnavailable, match=r"built-in controllers only .* not Softer"):
        kernel.run_loop(inp)


@pytest.mark.parametrize("engine", ["python", "kernel"])
def test_ctrl_c_keeps_the_rows_so_far(engine):
    """Ctrl-C at the first progress report: status "interrupted" with the rows so far, which equal the reference's.

    The kernel runs on a worker thread and stops at its next check (every 1024 steps) once the flag is set.
    """
    robot = load_robot("two_link")
    n = steps_for(200.0 if engine == "kernel" else 2.0, 1e-3)  # the kernel: long enough to be interrupted
    grid = desired_grid(robot, simulation.default_trajectory(robot), 1e-3, n)
    q0, v0 = initial_state(robot, grid)
    inp = LoopInput(robot.model, _controller(robot, "ctc"), grid, q0, v0, 1e-3, n, hold=1)
    reports: list[int] = []

    def press(k: int, n: int) -> None:
        reports.append(k)
        raise KeyboardInterrupt

    out = (python_loop if engine == "python" else kernel).run_loop(inp, press)
    assert out.status == "interrupted" and out.divergence is None and reports
    assert 0 < out.rows < n + 1
    full = python_loop.run_loop(replace(inp, n_steps=out.rows - 1, grid=inp.grid.window(0, out.rows - 1)))
    for key in RECORD_FIELDS:
        np.testing.assert_allclose(getattr(out, key), getattr(full, key), rtol=0, atol=1e-12, err_msg=key)
