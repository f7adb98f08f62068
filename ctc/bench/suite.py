"""The benchmark: controller step, closed-loop paper run, batch throughput and memory, as one report.

Every figure is a median over repeated runs (``time.perf_counter``), and every comparison is a
ratio of two figures measured in the same process run, ``ours / theirs`` (below 1: ours is faster):

1. **controller step**: one call of the public API ``controller(q, v, q_des, v_des, a_des)``
   (computed torque, the paper's gains) against a bare ``pin.rnea`` call on the same inputs;
2. **paper run**: 10 s at 1 ms RK4, sampled (1 ms zero-order hold) and continuous control,
   ``ctc.simulate`` end to end (kernel and Python engines), against a plain reference loop written
   here as a user would (RK4 with 4 ``pin.aba`` and 1 ``pin.rnea`` per step; 4 of each in continuous
   control) and, when ``mujoco`` is installed, the same arm in MuJoCo (its MJCF written here from the
   very ``pin.Model``). Each comparison checks that both end in the same state, so that both solve
   the same problem;
3. **batch**: cases per second for many cases sharing one model, one by one in Python
   (``ctc.simulate(engine="python")``, a subset timed) and in the kernel (``run_batch``) with 1 and 2
   threads, the batch checked against single runs;
4. **memory**: peak RSS (VmHWM) of the paper run and of the batch, each in a child process
   (:mod:`ctc.bench.memory`).

``run_benchmark(quick=True)`` runs tiny sizes (seconds) with the same keys; :mod:`ctc.bench.report`
holds the machine description, the goals and the table.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.bench.forward_dynamics import forward_dynamics
from ctc.bench.memory import memory, peak_rss_mb
from ctc.bench.mujoco import MUJOCO_NOTES, mujoco_loop, mujoco_model
from ctc.bench.report import GOALS, format_table, goals, machine_info
from ctc.bench.urdf_check import urdf_check
from ctc.controller import PAPER_KD, PAPER_KP, ComputedTorque
from ctc.engines.contract import EngineName, LoopInput, LoopOutput
from ctc.gains import Gains
from ctc.plant.disturbance import disturbances_from_config
from ctc.plant.payload import parse_payload_flag
from ctc.plant.plant import Plant, build_plant
from ctc.plant.sensor import Sensor, sensor_from_dict
from ctc.result import SimulationResult
from ctc.robot import Robot, load_robot
from ctc.simulation import default_controller, default_trajectory, desired_grid, initial_state, simulate, steps_for
from ctc.trajectories import Trajectory

__all__ = [
    "FULL",
    "GOALS",
    "QUICK",
    "ROBOTS",
    "Sizes",
    "batch",
    "batch_cases",
    "child_workload",
    "controller_step",
    "format_table",
    "goals",
    "load_robots",
    "machine_info",
    "memory",
    "mujoco_model",
    "paper_run",
    "peak_rss_mb",
    "reference_loop",
    "run_benchmark",
]

#: The benchmark's robots: the paper's arm and the Panda with its fingers locked (7 DoF).
ROBOTS = {"two_link": ("two_link", ()), "panda7": ("panda", ("panda_finger_joint1", "panda_finger_joint2"))}
MODES = ("sampled", "continuous")
DT = 1e-3
#: End states must agree this well [rad, rad/s]: the plain loop does the same arithmetic; MuJoCo its own.
REFERENCE_TOL, MUJOCO_TOL = 1e-9, 1e-6


@dataclass(frozen=True)
class Sizes:
    """How much to measure: calls, durations [s], case counts and repeats."""

    step_calls: int
    step_repeats: int
    run_duration: float
    run_repeats: int
    python_run_repeats: int
    batch_cases: int
    batch_duration: float
    batch_python_cases: int
    batch_repeats: int


FULL = Sizes(20_000, 7, 10.0, 5, 3, 1000, 1.0, 50, 3)
QUICK = Sizes(200, 3, 0.05, 2, 1, 20, 0.05, 4, 1)


def _interleaved(fns: dict[str, Callable[[], object]], repeats: int, warmup: bool = True) -> dict[str, float]:
    """Median wall time [s] of each function, timed in turn in every round (machine drifts hit all alike)."""
    for fn in fns.values() if warmup else ():
        fn()
    times: dict[str, list[float]] = {key: [] for key in fns}
    for _ in range(repeats):
        for key, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[key].append(time.perf_counter() - start)
    return {key: statistics.median(t) for key, t in times.items()}


def _median_time(fn: Callable[[], object], repeats: int, warmup: bool = True) -> float:
    """Median wall time [s] of ``fn()`` over ``repeats`` calls (after one unmeasured call if ``warmup``)."""
    return _interleaved({"fn": fn}, repeats, warmup)["fn"]


def load_robots() -> dict[str, Robot]:
    """The benchmark's robots by key ("two_link", "panda7"), as rigid bodies.

    The URDF's ``<dynamics damping friction>`` (the Panda's damping of 0.003 N m s/rad) is set to zero,
    so ctc's plant, the plain reference loop and the MuJoCo model integrate the same rigid-body dynamics.
    """
    robots = {key: load_robot(name, lock=list(lock)) for key, (name, lock) in ROBOTS.items()}
    for robot in robots.values():
        robot.model.damping[:] = 0.0
        robot.model.friction[:] = 0.0
    return robots


# --- 1. controller step ----------------------------------------------------------------------------


def controller_step(robot: Robot, calls: int, repeats: int, seed: int = 0) -> dict:
    """µs per call of ``controller(q, v, q_des, v_des, a_des)`` and of a bare ``pin.rnea`` on the same inputs.

    Returns:
        dict with step_us, bare_rnea_us, ratio (step / rnea), python_torque_us (the pure-Python
        ``torque()``, the simulator's oracle), engine ("kernel" or "python"), calls, repeats.
    """
    from ctc.engines import kernel  # the extension loads when used: the "import" memory figure is without it

    ctrl = default_controller(robot)
    rng = np.random.default_rng(seed)
    q = pin.integrate(robot.model, robot.q_ref, rng.uniform(-0.5, 0.5, robot.nv))
    v, q_des, v_des, a_des = (rng.uniform(-0.5, 0.5, robot.nv) for _ in range(4))
    q_des = pin.integrate(robot.model, robot.q_ref, q_des)
    model, data = ctrl.robot.model, ctrl.robot.data()
    rnea, torque = pin.rnea, ctrl.torque
    ctrl(q, v, q_des, v_des, a_des)  # builds the compiled step

    def step_loop():
        for _ in range(calls):
            ctrl(q, v, q_des, v_des, a_des)

    def rnea_loop():
        for _ in range(calls):
            rnea(model, data, q, v, a_des)

    def python_loop():
        for _ in range(calls):
            torque(q, v, q_des, v_des, a_des)

    per_loop = _interleaved({"step": step_loop, "rnea": rnea_loop, "python": python_loop}, repeats)
    step_us, bare_us = (1e6 * per_loop[key] / calls for key in ("step", "rnea"))
    return {
        "step_us": step_us,
        "bare_rnea_us": bare_us,
        "ratio": step_us / bare_us,
        "python_torque_us": 1e6 * per_loop["python"] / calls,
        "engine": "kernel" if kernel.available() else "python",
        "calls": calls,
        "repeats": repeats,
    }


# --- 2. paper run ----------------------------------------------------------------------------------


def reference_loop(robot: Robot, trajectory: Trajectory, duration: float, dt: float, continuous: bool):
    """The closed loop as a user would write it: paper gains, RK4 with bare pin.aba / pin.rnea calls.

    Revolute joints only (q + dt v, q_des − q). Returns the final (q, v).
    """
    model, data = robot.model, robot.model.createData()
    n = round(duration / dt)
    s = trajectory.sample(np.arange(2 * n + 1) * (dt / 2))
    q_des, v_des, a_des = s.q, s.v, s.a
    kp, kd = PAPER_KP * np.eye(robot.nv), PAPER_KD * np.eye(robot.nv)
    aba, rnea = pin.aba, pin.rnea
    q, v = q_des[0].copy(), v_des[0].copy()
    h = dt / 2
    for k in range(n):
        j = 2 * k
        tau = rnea(model, data, q, v, a_des[j] + kd @ (v_des[j] - v) + kp @ (q_des[j] - q))
        a1 = aba(model, data, q, v, tau)
        q2, v2 = q + h * v, v + h * a1
        if continuous:
            tau = rnea(model, data, q2, v2, a_des[j + 1] + kd @ (v_des[j + 1] - v2) + kp @ (q_des[j + 1] - q2))
        a2 = aba(model, data, q2, v2, tau)
        q3, v3 = q + h * v2, v + h * a2
        if continuous:
            tau = rnea(model, data, q3, v3, a_des[j + 1] + kd @ (v_des[j + 1] - v3) + kp @ (q_des[j + 1] - q3))
        a3 = aba(model, data, q3, v3, tau)
        q4, v4 = q + dt * v3, v + dt * a3
        if continuous:
            tau = rnea(model, data, q4, v4, a_des[j + 2] + kd @ (v_des[j + 2] - v4) + kp @ (q_des[j + 2] - q4))
        a4 = aba(model, data, q4, v4, tau)
        q = q + dt / 6 * (v + 2 * v2 + 2 * v3 + v4)
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return q, v


def paper_run(robot: Robot, mode: str, sizes: Sizes, mujoco_model=None) -> dict:
    """Wall times and ratios of one paper run (``mode`` "sampled" or "continuous"), with end-state checks.

    Returns:
        dict with wall_s (kernel engine), rtf (simulated / wall time), python_wall_s, reference_wall_s,
        ratio_vs_reference, reference_check, mujoco_wall_s, ratio_vs_mujoco, mujoco_check (MuJoCo
        entries None, with mujoco_note, when ``mujoco_model`` is None), duration_s, dt_s, repeats.
    """
    duration, continuous = sizes.run_duration, mode == "continuous"
    ctrl, trajectory = default_controller(robot), default_trajectory(robot)
    period = None if continuous else DT

    def ours(engine: EngineName) -> SimulationResult:
        return simulate(robot, ctrl, trajectory, duration=duration, dt=DT, control_period=period, engine=engine)

    def plain():
        return reference_loop(robot, trajectory, duration, DT, continuous)

    def theirs():
        return mujoco_loop(mujoco_model, trajectory, duration, DT, continuous)

    timed = {"wall_s": lambda: ours("kernel"), "reference_wall_s": plain}
    if mujoco_model is not None:
        timed["mujoco_wall_s"] = theirs
    out: dict[str, Any] = {"duration_s": duration, "dt_s": DT, "repeats": sizes.run_repeats, "mujoco_wall_s": None}
    out.update(_interleaved(timed, sizes.run_repeats))
    out["python_wall_s"] = _median_time(lambda: ours("python"), sizes.python_run_repeats)
    end = ours("kernel")
    q_end, v_end = end.q[-1], end.v[-1]
    wall = out["wall_s"]
    out.update(
        rtf=duration / wall,
        ratio_vs_reference=wall / out["reference_wall_s"],
        reference_check=_end_check(plain(), q_end, v_end, REFERENCE_TOL),
        ratio_vs_mujoco=None,
        mujoco_check=None,
    )
    if mujoco_model is None:
        out["mujoco_note"] = "mujoco is not installed (pip install 'ctc[bench]')"
        return out
    out["ratio_vs_mujoco"] = wall / out["mujoco_wall_s"]
    out["mujoco_check"] = _end_check(theirs(), q_end, v_end, MUJOCO_TOL)
    out["mujoco_note"] = MUJOCO_NOTES[mode]
    return out


def full_plant(robot: Robot) -> tuple[Plant, Sensor]:
    """The paper run's plant with every term the issue names: friction, disturbance, a payload, sensor noise.

    Viscous 0.8/0.5 N m s/rad and dry friction 0.6/0.4 N m (ε = 1e-3 rad/s, sub-stepped near velocity
    reversals), τ_d = 0.3 N m + a 2 Hz sine + 20 Hz filtered noise, 0.5 kg on the forearm, 1e-4 rad noise.
    """
    nv = robot.nv
    dist = disturbances_from_config(
        [
            {"kind": "constant", "value": [0.3] + [0.0] * (nv - 1)},
            {"kind": "sine", "amplitude": 0.1, "frequency_hz": 2.0},
            {"kind": "noise", "std": 0.05, "bandwidth_hz": 20.0, "seed": 3},
        ],
        nv,
    )
    viscous, coulomb = [0.8, 0.5][:nv] + [0.5] * max(0, nv - 2), [0.6, 0.4][:nv] + [0.4] * max(0, nv - 2)
    plant = build_plant(robot, viscous=viscous, coulomb=coulomb, payloads=[parse_payload_flag("0.5@link2:0,0,-0.2")],
                        disturbances=dist)  # fmt: skip
    return plant, sensor_from_dict({"position_noise": 1e-4, "seed": 1}, nv)


def full_plant_run(robot: Robot, sizes: Sizes) -> dict:
    """The sampled paper run on the full plant (:func:`full_plant`) against the plain (rigid) paper run.

    Returns:
        dict with wall_s (kernel, full plant), plain_kernel_wall_s (kernel, rigid plant), ratio_vs_plain_kernel,
        python_wall_s (the Python loop on the full plant) and kernel_speedup_vs_python, duration_s, dt_s.
    """
    plant, sensor = full_plant(robot)
    duration, trajectory = sizes.run_duration, default_trajectory(robot)

    def run(target: Robot | Plant, engine: EngineName, noisy: bool) -> SimulationResult:
        return simulate(target, default_controller(robot), trajectory, duration=duration, dt=DT, control_period=DT,
                        engine=engine, sensor=sensor if noisy else None)  # fmt: skip

    timed = _interleaved(
        {"wall_s": lambda: run(plant, "kernel", True), "plain_kernel_wall_s": lambda: run(robot, "kernel", False)},
        sizes.run_repeats,
    )
    python = _median_time(lambda: run(plant, "python", True), sizes.python_run_repeats)
    return {
        **timed,
        "ratio_vs_plain_kernel": timed["wall_s"] / timed["plain_kernel_wall_s"],
        "python_wall_s": python,
        "kernel_speedup_vs_python": python / timed["wall_s"],
        "duration_s": duration,
        "dt_s": DT,
        "terms": "viscous + dry friction (sub-stepped), constant + sine + noise disturbance, 0.5 kg payload, "
        "1e-4 rad position noise",
    }


def _end_check(theirs: tuple[np.ndarray, np.ndarray], q_end: np.ndarray, v_end: np.ndarray, tol: float) -> dict:
    dq, dv = float(np.max(np.abs(theirs[0] - q_end))), float(np.max(np.abs(theirs[1] - v_end)))
    return {"max_abs_q_diff_rad": dq, "max_abs_v_diff_rad_s": dv, "tolerance": tol, "passed": max(dq, dv) <= tol}


# --- 3. batch --------------------------------------------------------------------------------------


def batch_cases(robot: Robot, count: int, duration: float, seed: int = 0) -> list[dict]:
    """``count`` paper-trajectory runs with random gains (ω_n 4–9 rad/s, ζ 0.7–1.2) and initial errors (±0.1 rad)."""
    rng = np.random.default_rng(seed)
    wn, zeta = rng.uniform(4, 9, count), rng.uniform(0.7, 1.2, count)
    error = rng.uniform(-0.1, 0.1, count)
    return [
        {"gains": Gains.from_values(w * w, 2 * z * w, robot.nv), "initial_error": float(e), "duration": duration}
        for w, z, e in zip(wn, zeta, error, strict=True)
    ]


def _kernel_batch(robot: Robot, trajectory: Trajectory, cases: list[dict], threads: int) -> list[LoopOutput]:
    """The cases as one kernel batch: computed torque on the plant's own model, one shared desired grid."""
    from ctc.engines import kernel

    n = steps_for(cases[0]["duration"], DT)
    grid = desired_grid(robot, trajectory, DT, n)
    runs = []
    for c in cases:
        q0, v0 = initial_state(robot, grid, initial_error=c["initial_error"])
        runs.append(LoopInput(robot.model, ComputedTorque(robot, c["gains"]), grid, q0, v0, DT, n))
    return kernel.run_batch(runs, threads=threads)


def batch(robot: Robot, sizes: Sizes, threads: int = 2) -> dict:
    """Cases per second: one by one in Python, and in the kernel with 1, 2 (and ``threads``) threads.

    Returns:
        dict with cases, case_duration_s, control ("continuous"), python_cases_timed, python_cases_per_s,
        kernel_1thread_cases_per_s, kernel_2threads_cases_per_s (and kernel_<n>threads_cases_per_s),
        check (the batch's end states against single runs).
    """
    trajectory = default_trajectory(robot)
    cases = batch_cases(robot, sizes.batch_cases, sizes.batch_duration)
    subset = cases[: sizes.batch_python_cases]

    def one(c: dict, engine: EngineName) -> SimulationResult:
        ctrl = ComputedTorque(robot, c["gains"])
        return simulate(
            robot, ctrl, trajectory, duration=c["duration"], dt=DT, initial_error=c["initial_error"], engine=engine
        )

    python_wall = _median_time(lambda: [one(c, "python") for c in subset], 1, warmup=False)
    out = {
        "cases": len(cases),
        "case_duration_s": sizes.batch_duration,
        "dt_s": DT,
        "control": "continuous",
        "controller": "ctc",
        "python_cases_timed": len(subset),
        "python_cases_per_s": len(subset) / python_wall,
        "repeats": sizes.batch_repeats,
    }
    for n in sorted({1, 2, threads}):
        wall = _median_time(partial(_kernel_batch, robot, trajectory, cases, n), sizes.batch_repeats)
        key = "kernel_1thread_cases_per_s" if n == 1 else f"kernel_{n}threads_cases_per_s"
        out[key] = len(cases) / wall
    results = _kernel_batch(robot, trajectory, cases, 2)
    worst_single = max(float(np.max(np.abs(results[i].q - one(cases[i], "kernel").q))) for i in (0, len(cases) - 1))
    worst_python = max(float(np.max(np.abs(results[i].q[-1] - one(c, "python").q[-1]))) for i, c in enumerate(subset))
    out["check"] = {
        "max_abs_q_diff_vs_single_kernel_run_rad": worst_single,
        "max_abs_q_end_diff_vs_python_rad": worst_python,
        "passed": worst_single <= 1e-12 and worst_python <= REFERENCE_TOL,
    }
    return out


# --- 4. memory -------------------------------------------------------------------------------------


def child_workload(name: str, quick: bool, threads: int = 2) -> dict:
    """Run one workload ("import", "paper_run", "batch") and return this process's peak RSS [MB] (in a child)."""
    sizes = QUICK if quick else FULL
    robot = load_robot("two_link")
    if name == "paper_run":
        simulate(robot, duration=sizes.run_duration, dt=DT, control_period=DT)
    elif name == "batch":
        _kernel_batch(
            robot, default_trajectory(robot), batch_cases(robot, sizes.batch_cases, sizes.batch_duration), threads
        )
    return {"rss_mb": peak_rss_mb()}


# --- the report ------------------------------------------------------------------------------------


def run_benchmark(quick: bool = False, threads: int = 2, progress: Callable[[str], None] | None = None) -> dict:
    """Run every measurement; return the report (JSON-ready dict, see the module docstring).

    Args:
        quick: tiny sizes (a few seconds, the same keys) instead of the real ones.
        threads: the batch's thread count besides 1 and 2.
        progress: called with a short text before each part.
    """
    sizes = QUICK if quick else FULL
    say = progress or (lambda text: None)
    robots = load_robots()
    report: dict = {"quick": quick, "sizes": asdict(sizes), "machine": machine_info(), "controller_step": {}}
    for key, robot in robots.items():
        say(f"controller step: {key}")
        report["controller_step"][key] = controller_step(robot, sizes.step_calls, sizes.step_repeats)
    report["paper_run"] = {}
    for key, robot in robots.items():
        model = mujoco_model(robot)
        for mode in MODES:
            say(f"paper run: {key}, {mode}")
            report["paper_run"].setdefault(key, {})[mode] = paper_run(robot, mode, sizes, model)
    say("paper run: two_link, sampled, full plant")
    report["paper_run"]["two_link"]["sampled_full_plant"] = full_plant_run(robots["two_link"], sizes)
    say("batch")
    b = report["batch"] = batch(robots["two_link"], sizes, threads)
    b["threads_speedup"] = b["kernel_2threads_cases_per_s"] / b["kernel_1thread_cases_per_s"]
    b["kernel_2threads_vs_python"] = b["kernel_2threads_cases_per_s"] / b["python_cases_per_s"]
    say("URDF check of a 10 000-link file")
    report["urdf_check"] = urdf_check(links=1000, movable=10, repeats=1) if quick else urdf_check()
    say("forward dynamics: ABA vs CRBA + Cholesky on chains")
    report["forward_dynamics"] = forward_dynamics(repeats=1, steps=50, dofs=(2, 7)) if quick else forward_dynamics()
    say("memory")
    report["memory"] = memory(quick, threads)
    report["goals"] = goals(report)
    return report
