"""The benchmark: controller step, closed-loop paper run, anchors, batch throughput and memory, as one report.

Every figure is a median over repeated runs, and every comparison is a ratio of two figures measured
in the same process run, ``ours / theirs`` (below 1: ours is faster); the sides of a comparison run
in alternating rounds (:mod:`ctc.bench.timing`: wall time and CPU time of each call):

1. **controller step**: one call of the public API ``controller(q, v, q_des, v_des, a_des)``
   (computed torque, the paper's gains) against a bare ``pin.rnea`` call on the same inputs;
2. **paper run**: 10 s at 1 ms RK4, sampled (1 ms zero-order hold) and continuous control,
   ``ctc.simulate`` end to end (default, kernel, generated and Python engines; the generated dynamics'
   first use, writing and compiling them, timed apart in :mod:`ctc.bench.generated`), against a
   plain reference loop written here as a user would (RK4 with 4 ``pin.aba`` and 1 ``pin.rnea`` per
   step; 4 of each in continuous control), and, when ``mujoco`` is installed, the same arm in MuJoCo
   (its MJCF written here from the very ``pin.Model``) driven from Python and by the C loops of
   :mod:`ctc.bench.mujoco_c` called in this process: ``ratio_vs_mujoco_c`` is ours ÷ the **tight** C
   loop (τ = M y + bias from MuJoCo's own forward pass), CPU time, and ``ratio_vs_mujoco_c_loose`` ours ÷
   the first, loose one (``mj_inverse``). Each comparison checks that both end in the same state;
   ``python_around_share`` is the share of a default-engine call's wall time outside its compiled loop;
3. **anchors** of issue 25: generated dynamics ÷ the tight C loop on a 30-joint chain
   (:mod:`ctc.bench.chain`), ``ctc.sweep`` ÷ ``mujoco.rollout`` per case (:mod:`ctc.bench.rollout`),
   the full plant ÷ the plain run on the default engine, start-up against the import floors
   (:mod:`ctc.bench.processes`), and the benchmark's own wall time (``bench_wall_s``);
4. **batch**: cases per second for many cases sharing one model, one by one in Python
   (``ctc.simulate(engine="python")``, a subset timed) and in the kernel (``run_batch``) with 1 and 2
   threads, the batch checked against single runs;
5. **memory**: peak RSS (VmHWM) of the paper run and of the batch, each in a child process
   (:mod:`ctc.bench.memory`).

``run_benchmark(quick=True)`` runs tiny sizes (seconds) with the same keys; :mod:`ctc.bench.report`
holds the machine description, the goals (:data:`~ctc.bench.report.GOALS`: issue 25's table) and the table.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.assembly import desired_grid, initial_state, steps_for
from ctc.bench.chain import CHAIN_JOINTS, chain_anchor
from ctc.bench.forward_dynamics import forward_dynamics
from ctc.bench.generated import first_use
from ctc.bench.memory import memory, peak_rss_mb
from ctc.bench.mujoco import MUJOCO_NOTES, mujoco_loop, mujoco_model
from ctc.bench.mujoco_c import MujocoC, MujocoEnd, build_library
from ctc.bench.processes import whole_process
from ctc.bench.reference import reference_loop
from ctc.bench.report import EARLIER_GOALS, GOALS, busy_cpu_s, format_table, goals, machine_info
from ctc.bench.timing import interleaved
from ctc.bench.urdf_check import urdf_check
from ctc.controller import PAPER_KD, PAPER_KP, ComputedTorque
from ctc.engines.contract import LoopInput, LoopOutput
from ctc.gains import Gains
from ctc.names import EngineName, FrictionStep
from ctc.plant.disturbance import Disturbance
from ctc.plant.friction import DEFAULT_FRICTION_STEP
from ctc.plant.payload import Payload
from ctc.plant.plant import Plant, build_plant
from ctc.plant.sensor import Sensor
from ctc.record.result import SimulationResult
from ctc.robot import Robot, load_robot
from ctc.simulation import default_controller, default_trajectory, simulate
from ctc.trajectories import Trajectory

__all__ = [
    "EARLIER_GOALS",
    "FULL",
    "FULL_PLANT_FRICTION_STEP",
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
    """Median wall time [s] of each function, timed in turn in every round (:func:`ctc.bench.timing.interleaved`)."""
    return {key: t.wall_s for key, t in interleaved(fns, repeats, warmup).items()}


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


#: What the C loops are (report["mujoco_c"]["note"]).
MUJOCO_C_NOTE = (
    "mujoco_loop.c built as a shared library against the wheel, called through ctypes in this process: tight "
    "(tau = M y + bias from MuJoCo's own forward pass; ratio_vs_mujoco_c) and loose (mj_inverse; *_loose)"
)
#: What ``generated_wall_s`` measures.
GENERATED_NOTE = (
    "engine 'generated': the kernel on the model's RNEA and forward dynamics generated as C and compiled once per "
    "model (ctc.engines.dynamics_writer; compiled before timing, cached by model hash; first use: report['generated'])"
)
#: The generated engine's end state against the kernel's (the same arithmetic up to round-off).
GENERATED_TOL = 1e-12


def _generated_ready(robot: Robot) -> tuple[bool, str]:
    """Whether engine "generated" runs this robot (loading or compiling its dynamics now, untimed), and the note."""
    from ctc.engines.dynamics_writer import compiled
    from ctc.exceptions import KernelUnavailable

    try:
        compiled(robot.model)
        compiled(default_controller(robot).robot.model)
    except KernelUnavailable as err:
        return False, str(err)
    return True, GENERATED_NOTE


def paper_run(robot: Robot, mode: str, sizes: Sizes, mujoco_model=None, mujoco_c: MujocoC | None = None) -> dict:
    """Times and ratios of one paper run (``mode`` "sampled" or "continuous"), with end-state checks.

    Every side runs once per round, in turn (:func:`ctc.bench.timing.interleaved`, ``sizes.run_repeats``
    rounds, medians); the ``*_wall_s`` figures are wall times, ``cpu_s`` holds the CPU times of the same
    calls, and the ratios to MuJoCo from C are ratios of CPU times (steady under load).

    Args:
        robot: the robot.
        mode: "sampled" or "continuous".
        sizes: the sizes.
        mujoco_model: its ``mujoco.MjModel`` (None: no MuJoCo figures).
        mujoco_c: the compiled C loops (:class:`ctc.bench.mujoco_c.MujocoC`), or None.

    Returns:
        dict with wall_s (``ctc.simulate`` with the default engine, end to end), kernel_wall_s (engine "kernel"),
        generated_wall_s (engine "generated", None when it cannot run: see generated_note), generated_check (its
        end state against the kernel's, 1e-12), ratio_generated_vs_kernel, ratio_generated_vs_mujoco_c, loop_s (the
        kernel loop's own time), default_loop_s (the default engine's), python_around_share (the share of a
        default-engine ``ctc.simulate`` call's wall time outside its compiled loop, median over the calls),
        python_around_share_kernel (the same for engine "kernel"), rtf (simulated / wall time), python_wall_s,
        reference_wall_s, ratio_vs_reference, reference_check, mujoco_wall_s (from Python, callbacks reset),
        ratio_vs_mujoco, mujoco_check, mujoco_c_wall_s and mujoco_c_cpu_s (the tight C loop), ratio_vs_mujoco_c
        (ours ÷ tight, CPU), mujoco_c_check, mujoco_c_loose_cpu_s, ratio_vs_mujoco_c_loose, mujoco_c_loose_check,
        tight_over_loose (MuJoCo entries None, with a note, when MuJoCo or the C loops are missing), cpu_s (every
        side's CPU time), clock, duration_s, dt_s, repeats.
    """
    duration, continuous = sizes.run_duration, mode == "continuous"
    ctrl, trajectory = default_controller(robot), default_trajectory(robot)
    period = None if continuous else DT
    loops: dict[str, list[float]] = {"kernel": [], "auto": []}
    around: dict[str, list[float]] = {"kernel": [], "auto": []}

    def ours(engine: EngineName) -> SimulationResult:
        start = time.perf_counter()
        result = simulate(robot, ctrl, trajectory, duration=duration, dt=DT, control_period=period, engine=engine)
        call = time.perf_counter() - start
        if engine in loops and result.info.loop_s is not None:  # the loop's own wall time (steady clock, in C++)
            loops[engine].append(result.info.loop_s)
            around[engine].append(1.0 - result.info.loop_s / call)
        return result

    def plain():
        return reference_loop(robot, trajectory, duration, DT, continuous)

    def theirs():
        return mujoco_loop(mujoco_model, trajectory, duration, DT, continuous)

    timed = {"wall_s": lambda: ours("auto"), "kernel_wall_s": lambda: ours("kernel"), "reference_wall_s": plain}
    generated, generated_note = _generated_ready(robot)
    if generated:
        timed["generated_wall_s"] = lambda: ours("generated")
    if mujoco_model is not None:
        timed["mujoco_wall_s"] = theirs
    c_side = _c_loops(mujoco_c, mujoco_model, robot, trajectory, duration, continuous) if mujoco_model else None
    if c_side is not None:
        timed["mujoco_c_wall_s"] = lambda: c_side(True)
        timed["mujoco_c_loose_wall_s"] = lambda: c_side(False)
    if mujoco_model is not None:
        import mujoco

        mujoco.mj_resetCallbacks()  # the bindings' timer callback costs ~3 µs a step: not MuJoCo's own
    out: dict[str, Any] = {
        "duration_s": duration, "dt_s": DT, "repeats": sizes.run_repeats, "mujoco_wall_s": None,
        "generated_wall_s": None, "mujoco_c_wall_s": None,
    }  # fmt: skip
    times = interleaved(timed, sizes.run_repeats)
    out.update({key: t.wall_s for key, t in times.items()})
    cpu = out["cpu_s"] = {
        ("ours" if key == "wall_s" else key.removesuffix("_wall_s")): t.cpu_s for key, t in times.items()
    }
    out["python_wall_s"] = _median_time(lambda: ours("python"), sizes.python_run_repeats)
    end = ours("kernel")
    q_end, v_end = end.q[-1], end.v[-1]
    wall = out["wall_s"]
    out.update(
        engine=ours("auto").info.engine,  # the default engine's name
        generated_note=generated_note,
        loop_s=statistics.median(loops["kernel"]),
        default_loop_s=statistics.median(loops["auto"]) if loops["auto"] else None,
        python_around_share=statistics.median(around["auto"]) if around["auto"] else None,
        python_around_share_kernel=statistics.median(around["kernel"]),
        python_around_note="per default-engine ctc.simulate call: 1 - info.loop_s / the call's wall time "
        "(perf_counter around the whole call; loop_s: steady_clock around the compiled loop on its thread), median",
        rtf=duration / wall,
        ratio_vs_reference=wall / out["reference_wall_s"],
        reference_check=_end_check(plain(), q_end, v_end, REFERENCE_TOL),
        ratio_vs_mujoco=None,
        mujoco_check=None,
        mujoco_c_cpu_s=None,
        ratio_vs_mujoco_c=None,
        mujoco_c_check=None,
        mujoco_c_loose_cpu_s=None,
        ratio_vs_mujoco_c_loose=None,
        mujoco_c_loose_check=None,
        tight_over_loose=None,
        clock="wall: time.perf_counter; cpu_s and the ratios to MuJoCo-C: time.process_time (ctc.bench.timing)",
    )
    out.update(generated_check=None, ratio_generated_vs_kernel=None, ratio_generated_vs_mujoco_c=None)
    if generated:
        last = ours("generated")
        out["generated_check"] = _end_check((last.q[-1], last.v[-1]), q_end, v_end, GENERATED_TOL)
        out["ratio_generated_vs_kernel"] = out["generated_wall_s"] / out["kernel_wall_s"]
    if mujoco_model is None:
        out["mujoco_note"] = "mujoco is not installed (pip install 'ctc[bench]')"
        return out
    out["ratio_vs_mujoco"] = wall / out["mujoco_wall_s"]
    out["mujoco_check"] = _end_check(theirs(), q_end, v_end, MUJOCO_TOL)
    out["mujoco_note"] = MUJOCO_NOTES[mode]
    if c_side is not None:
        tight, loose = c_side(True), c_side(False)
        out.update(
            mujoco_c_cpu_s=cpu["mujoco_c"],
            ratio_vs_mujoco_c=cpu["ours"] / cpu["mujoco_c"],
            mujoco_c_check=_end_check(tight, q_end, v_end, MUJOCO_TOL),
            mujoco_c_loose_cpu_s=cpu["mujoco_c_loose"],
            ratio_vs_mujoco_c_loose=cpu["ours"] / cpu["mujoco_c_loose"],
            mujoco_c_loose_check=_end_check(loose, q_end, v_end, MUJOCO_TOL),
            mujoco_c_tight_vs_loose_check=_end_check(tight, loose.q, loose.v, MUJOCO_TOL),
            tight_over_loose=cpu["mujoco_c"] / cpu["mujoco_c_loose"],
        )
        if generated:
            out["ratio_generated_vs_mujoco_c"] = cpu["generated"] / cpu["mujoco_c"]
    return out


def _c_loops(
    loops: MujocoC | None, model: Any, robot: Robot, trajectory: Trajectory, duration: float, continuous: bool
) -> Callable[[bool], MujocoEnd] | None:
    """The C loops on this run: a function of ``tight`` that runs one (its desired motion set first) and ends."""
    if loops is None:
        return None
    import mujoco

    n = round(duration / DT)
    s = trajectory.sample(np.arange(2 * n + 1) * (DT / 2))
    data = mujoco.MjData(model)
    kp, kd = np.full(robot.nv, PAPER_KP), np.full(robot.nv, PAPER_KD)

    def run(tight: bool) -> MujocoEnd:
        loops.set_desired(s.q, s.v, s.a, DT)  # the library holds one motion: each run sets its own (µs)
        loops.run(model, data, s.q[0], s.v[0], kp, kd, n, continuous, tight)
        return MujocoC.end(data)

    return run


#: The dry-friction step of the full plant's second measurement (the plant's default is "substep").
FULL_PLANT_FRICTION_STEP: FrictionStep = "implicit"


def full_plant(robot: Robot, friction_step: FrictionStep = DEFAULT_FRICTION_STEP) -> tuple[Plant, Sensor]:
    """The paper run's plant with every term the issue names: friction, disturbance, a payload, sensor noise.

    Viscous 0.8/0.5 N m s/rad and dry friction 0.6/0.4 N m (ε = 1e-3 rad/s; near velocity reversals
    sub-stepped, or the implicit ``friction_step``), τ_d = 0.3 N m + a 2 Hz sine + 20 Hz filtered noise,
    0.5 kg on the forearm, 1e-4 rad noise.
    """
    nv = robot.nv
    dist = (
        Disturbance("constant", value=(0.3,) + (0.0,) * (nv - 1)),
        Disturbance("sine", amplitude=0.1, frequency_hz=2.0),
        Disturbance("noise", std=0.05, bandwidth_hz=20.0, seed=3),
    )
    viscous, coulomb = [0.8, 0.5][:nv] + [0.5] * max(0, nv - 2), [0.6, 0.4][:nv] + [0.4] * max(0, nv - 2)
    payload = Payload("link2", 0.5, (0.0, 0.0, -0.2))
    plant = build_plant(robot, viscous=viscous, coulomb=coulomb, payload=[payload], disturbance=dist,
                        friction_step=friction_step)  # fmt: skip
    return plant, Sensor(position_noise=1e-4, seed=1)


def full_plant_run(robot: Robot, sizes: Sizes) -> dict:
    """The sampled paper run on the full plant (:func:`full_plant`) against the plain (rigid) paper run.

    The four runs (full and plain plant, default engine and kernel) alternate in rounds
    (:func:`ctc.bench.timing.interleaved`); the ratios are of CPU times. The full plant's generated dynamics (its
    payload makes it another model than the rigid arm's) are built before timing, as the paper run's are: the
    default engine is then generated code for both plants (a 10-s run alone would not repay the build, and the
    ratio would compare the kernel with generated code by the state of the cache).

    Returns:
        dict with default_wall_s (default engine, full plant), plain_default_wall_s (default engine, rigid plant),
        ratio_vs_plain (their CPU-time ratio: the goal's figure), ratio_vs_plain_implicit (the same with
        friction_step = "implicit": implicit_default_wall_s), engines (the engine "auto" took for each), wall_s
        (kernel, full plant), plain_kernel_wall_s (kernel, rigid plant), ratio_vs_plain_kernel, python_wall_s (the
        Python loop on the full plant) and kernel_speedup_vs_python, cpu_s, duration_s, dt_s.
    """
    plant, sensor = full_plant(robot)
    implicit, _ = full_plant(robot, FULL_PLANT_FRICTION_STEP)
    duration, trajectory = sizes.run_duration, default_trajectory(robot)

    def run(target: Robot | Plant, engine: EngineName, noisy: bool) -> SimulationResult:
        return simulate(target, default_controller(robot), trajectory, duration=duration, dt=DT, control_period=DT,
                        engine=engine, sensor=sensor if noisy else None)  # fmt: skip

    for target in (plant, implicit, robot):  # built (or loaded) once: "auto" then takes them
        run(target, "generated", target is not robot)
    t = interleaved(
        {
            "default_wall_s": lambda: run(plant, "auto", True),
            "plain_default_wall_s": lambda: run(robot, "auto", False),
            "wall_s": lambda: run(plant, "kernel", True),
            "plain_kernel_wall_s": lambda: run(robot, "kernel", False),
            "implicit_default_wall_s": lambda: run(implicit, "auto", True),
        },
        sizes.run_repeats,
    )
    python = _median_time(lambda: run(plant, "python", True), sizes.python_run_repeats)
    return {
        **{key: x.wall_s for key, x in t.items()},
        "cpu_s": {key.removesuffix("_wall_s"): x.cpu_s for key, x in t.items()},
        "ratio_vs_plain": t["default_wall_s"].cpu_s / t["plain_default_wall_s"].cpu_s,
        "ratio_vs_plain_implicit": t["implicit_default_wall_s"].cpu_s / t["plain_default_wall_s"].cpu_s,
        "engines": {"full": run(plant, "auto", True).info.engine, "plain": run(robot, "auto", False).info.engine},
        "ratio_vs_plain_kernel": t["wall_s"].wall_s / t["plain_kernel_wall_s"].wall_s,
        "python_wall_s": python,
        "kernel_speedup_vs_python": python / t["wall_s"].wall_s,
        "duration_s": duration,
        "dt_s": DT,
        "terms": "viscous + dry friction, constant + sine + noise disturbance, 0.5 kg payload, 1e-4 rad position noise",
        "friction_step": {"default": DEFAULT_FRICTION_STEP, "implicit_default_wall_s": FULL_PLANT_FRICTION_STEP},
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
        ctrl = ComputedTorque(robot, c["gains"], copy_model=False)  # a batch shares one controller model
        runs.append(LoopInput(robot.model, ctrl, grid, q0, v0, DT, n))
    return kernel.run_batch(runs, threads=threads)


def _timed_batch(robot: Robot, trajectory: Trajectory, cases: list[dict], threads: int, repeats: int) -> dict:
    """Wall and CPU time of the kernel batch with ``threads`` threads (medians), and the cores the others used."""
    _kernel_batch(robot, trajectory, cases, threads)  # warm-up
    walls, cpus, others = [], [], []
    for _ in range(repeats):
        busy0, cpu0, start = busy_cpu_s(), time.process_time(), time.perf_counter()
        _kernel_batch(robot, trajectory, cases, threads)
        wall, cpu, busy1 = time.perf_counter() - start, time.process_time() - cpu0, busy_cpu_s()
        walls.append(wall)
        cpus.append(cpu)
        if busy0 is not None and busy1 is not None:
            others.append(max(0.0, (busy1 - busy0 - cpu) / wall))
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    return {
        "threads": threads,
        "wall_s": wall,
        "cpu_s": cpu,
        "wall_per_case_ms": 1e3 * wall / len(cases),
        "cpu_per_case_ms": 1e3 * cpu / len(cases),
        "cores_used": cpu / wall,
        "cases_per_s": len(cases) / wall,
        "others_busy_cores": statistics.median(others) if others else None,
    }


def batch(robot: Robot, sizes: Sizes, threads: int = 2) -> dict:
    """Cases per second, wall and CPU time per case: one by one in Python, and in the kernel with 1, 2 (``threads``).

    The cores that were free come from the machine's busy time during the 2-thread batch minus this
    process's (/proc/stat): ``free_cores`` = usable cores − what the others kept busy. The goal "2 threads
    ≥ 1.7× 1 thread" means something only when 2 cores were free (``two_cores_free``); ``cpu_scaling``
    (CPU per case with 1 thread / with 2) says how well the threads scale whatever the machine did.

    Returns:
        dict with cases, case_duration_s, control ("continuous"), python_cases_timed, python_cases_per_s,
        python_wall_per_case_ms, kernel_<n>thread(s) (wall_s, cpu_s, wall_per_case_ms, cpu_per_case_ms, cores_used,
        cases_per_s, others_busy_cores), kernel_1thread_cases_per_s, kernel_2threads_cases_per_s, threads_speedup
        (wall 1 thread / wall 2 threads), cpu_scaling, free_cores, two_cores_free, check (the batch's end states
        against single runs).
    """
    from ctc.engines import kernel

    trajectory = default_trajectory(robot)
    cases = batch_cases(robot, sizes.batch_cases, sizes.batch_duration)
    subset = cases[: sizes.batch_python_cases]

    def one(c: dict, engine: EngineName) -> SimulationResult:
        ctrl = ComputedTorque(robot, c["gains"])
        return simulate(
            robot, ctrl, trajectory, duration=c["duration"], dt=DT, initial_error=c["initial_error"], engine=engine
        )

    python_wall = _median_time(lambda: [one(c, "python") for c in subset], 1, warmup=False)
    out: dict[str, Any] = {
        "cases": len(cases),
        "case_duration_s": sizes.batch_duration,
        "dt_s": DT,
        "control": "continuous",
        "controller": "ctc",
        "python_cases_timed": len(subset),
        "python_cases_per_s": len(subset) / python_wall,
        "python_wall_per_case_ms": 1e3 * python_wall / len(subset),
        "repeats": sizes.batch_repeats,
    }
    for n in sorted({1, 2, threads}):
        key = "kernel_1thread" if n == 1 else f"kernel_{n}threads"
        out[key] = _timed_batch(robot, trajectory, cases, n, sizes.batch_repeats)
        out[f"{key}_cases_per_s"] = out[key]["cases_per_s"]
    one_thread, two = out["kernel_1thread"], out["kernel_2threads"]
    usable = kernel.usable_cores()
    others = two["others_busy_cores"]
    free = None if others is None else max(0.0, usable - others)
    out.update(
        threads_speedup=one_thread["wall_s"] / two["wall_s"],
        cpu_scaling=one_thread["cpu_s"] / two["cpu_s"],
        usable_cores=usable,
        free_cores=free,
        two_cores_free=None if free is None else free >= 1.9,
    )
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


def _mujoco_loops(folder: Path) -> tuple[MujocoC | None, str | None]:
    """The compiled C loops of ``mujoco_loop.c`` (a library in ``folder``, loaded), or None and why not."""
    from ctc.exceptions import CtcError

    try:
        return MujocoC(build_library(folder)), None
    except (CtcError, OSError) as err:
        return None, str(err)


def run_benchmark(quick: bool = False, threads: int = 2, progress: Callable[[str], None] | None = None) -> dict:
    """Run every measurement; return the report (JSON-ready dict, see the module docstring).

    Args:
        quick: tiny sizes (a few seconds, the same keys) instead of the real ones.
        threads: the batch's thread count besides 1 and 2.
        progress: called with a short text before each part.
    """
    start = time.perf_counter()
    sizes = QUICK if quick else FULL
    parts: list[tuple[str, float]] = []  # (what, when it started [s since start])

    def say(text: str) -> None:
        parts.append((text, time.perf_counter() - start))
        if progress is not None:
            progress(text)

    robots = load_robots()
    report: dict = {"quick": quick, "sizes": asdict(sizes), "machine": machine_info(), "controller_step": {}}
    for key, robot in robots.items():
        say(f"controller step: {key}")
        report["controller_step"][key] = controller_step(robot, sizes.step_calls, sizes.step_repeats)
    say("generated dynamics: first use (write the C, compile it)")
    report["generated"] = first_use(robots)
    report["paper_run"] = {}
    with tempfile.TemporaryDirectory(prefix="ctc-bench-mujoco-") as tmp:
        loops, why = _mujoco_loops(Path(tmp))
        report["mujoco_c"] = {"built": loops is not None, "note": why or MUJOCO_C_NOTE}
        for key, robot in robots.items():
            model = mujoco_model(robot)
            for mode in MODES:
                say(f"paper run: {key}, {mode}")
                report["paper_run"].setdefault(key, {})[mode] = paper_run(robot, mode, sizes, model, loops)
        if loops is not None:
            say(f"generated dynamics on a {CHAIN_JOINTS}-joint chain against MuJoCo-C (first use, then rounds)")
            report["chain"] = chain_anchor(loops, sizes.run_repeats, quick)
        report["sweep"] = _sweeps(quick, say, loops)
    say("paper run: two_link, sampled, full plant")
    report["paper_run"]["two_link"]["sampled_full_plant"] = full_plant_run(robots["two_link"], sizes)
    say("batch")
    b = report["batch"] = batch(robots["two_link"], sizes, threads)
    b["kernel_2threads_vs_python"] = b["kernel_2threads_cases_per_s"] / b["python_cases_per_s"]
    say("URDF check of a 10 000-link file")
    report["urdf_check"] = urdf_check(links=1000, movable=10, repeats=1) if quick else urdf_check()
    say("forward dynamics: ABA vs CRBA + Cholesky on chains")
    report["forward_dynamics"] = forward_dynamics(repeats=1, steps=50, dofs=(2, 7)) if quick else forward_dynamics()
    say("memory")
    report["memory"] = memory(quick, threads)
    say("whole processes: ctc simulate against the plain loop, start-up against the import floors")
    report["whole_process"] = whole_process(quick)
    report["bench_wall_s"] = time.perf_counter() - start
    ends = [when for _, when in parts[1:]] + [report["bench_wall_s"]]
    report["parts_s"] = {text: end - when for (text, when), end in zip(parts, ends, strict=True)}
    report["goals"] = goals(report)
    report["earlier_goals"] = goals(report, EARLIER_GOALS)
    return report


def _sweeps(quick: bool, say: Callable[[str], None], loops: MujocoC | None) -> dict:
    """The ``sweep`` keys (:func:`ctc.bench.sweep.sweep_bench`, and the rollout anchor), or a note without pyarrow."""
    from importlib.util import find_spec

    if find_spec("pyarrow") is None:
        return {"note": "not measured: sweeps need pyarrow (pip install 'ctc[sweep]')"}
    from ctc.bench.rollout import rollout_anchor
    from ctc.bench.sweep import sweep_bench

    out = sweep_bench(quick, say)
    if loops is not None:
        out["mujoco_rollout"] = anchor = rollout_anchor(loops, quick, say)
        out["per_case_vs_mujoco_rollout"] = anchor["per_case_vs_mujoco_rollout"]
    return out
