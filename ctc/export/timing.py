"""The exported law's speed: ns per ``ctc_law_step`` from C, per controller call from Python, against C++ RNEA.

Per robot (the bench's two-link arm and Panda with its fingers locked; computed torque, the paper's
gains, sampled at 1 ms):

- ``step_ns``: one ``ctc_law_step`` call, from a C program compiled with the export (``-O2``, the strict
  flags) that times a loop of calls with ``clock_gettime`` (no process start, no Python);
- ``python_api_ns``: one call of the same law through ctc's own API, ``controller(q, v, q_des, v_des,
  a_des)`` (the compiled kernel's law when it is built), from Python;
- ``rnea_cpp_ns``: one ``pinocchio::rnea`` from C++, as :func:`pinocchio.rneaInParallel` runs it with one
  thread over a batch of states (the C++ loop; the pin wheels ship no headers to build a C++ program
  against, Eigen's being a build-time dependency);
- ``ratio`` = step_ns / rnea_cpp_ns, ``python_ratio`` = python_api_ns / rnea_cpp_ns.

``two_link_task``: the task-space law on the two-link arm (its tool on x, z, bent at q = (0.4, 0.8)):
``ctc_law_task_step`` from C, ``TaskSpace.task_torque`` from Python, against the same C++ RNEA.

Medians of ``repeats`` rounds; ``quick`` takes tiny sizes (seconds; the keys, not the speed).
"""

from __future__ import annotations

import statistics
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.export.build import STRICT_FLAGS, c_compiler, compile_export, write_export
from ctc.export.law import law_of_controller

__all__ = ["BENCH_ROBOTS", "export_timing", "law_step_ns"]

#: The bench's robots: key -> (name, locked joints), as in :data:`ctc.bench.suite.ROBOTS`.
BENCH_ROBOTS = {"two_link": ("two_link", ()), "panda7": ("panda", ("panda_finger_joint1", "panda_finger_joint2"))}

_PROGRAM = r"""/* Times ctc_law_step: ns per call over CALLS calls (argv[1]). */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "ctc_law.h"

#ifdef CTC_LAW_TASK_TARGET_SIZE
#define LAW_STEP(t) ctc_law_task_step(s, (t), q, v, qd, vd, ad, XDES, tau)
#else
#define LAW_STEP(t) ctc_law_step(s, (t), q, v, qd, vd, ad, tau)
#endif

int main(int argc, char **argv) {
  static double buffer[CTC_LAW_STATE_DOUBLES];
  ctc_law_state *s = (ctc_law_state *)buffer;
  double q[CTC_LAW_NQ], v[CTC_LAW_NV], qd[CTC_LAW_NQ], vd[CTC_LAW_NV], ad[CTC_LAW_NV], tau[CTC_LAW_NV];
  const long calls = argc > 1 ? atol(argv[1]) : 1000;
  double sink = 0.0;
  long k;
  int i;
  struct timespec t0, t1;
  for (i = 0; i < CTC_LAW_NQ; ++i) { q[i] = QREF(i) + 0.01; qd[i] = QREF(i); }
  for (i = 0; i < CTC_LAW_NV; ++i) { v[i] = 0.3; vd[i] = 0.2; ad[i] = -0.2; }
  ctc_law_init(s);
  clock_gettime(CLOCK_MONOTONIC, &t0);
  for (k = 0; k < calls; ++k) {
    v[0] = 0.3 + 1e-9 * (double)(k & 7);
    if (LAW_STEP(1e-3 * (double)k) != 0) return 1;
    sink += tau[0];
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  printf("%.6f %.17g\n", (1e9 * (double)(t1.tv_sec - t0.tv_sec) + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)calls,
         sink);
  return 0;
}
"""


def _program(folder: Path, q_ref: np.ndarray, x_des: np.ndarray | None = None) -> Path:
    """The timing program compiled with the export in ``folder`` (a task-space law: with its target x_des (24,))."""
    table = ", ".join(repr(float(x)) for x in q_ref)
    target = ""
    if x_des is not None:
        target = f"static const double xdes_[] = {{{', '.join(repr(float(x)) for x in x_des)}}};\n#define XDES xdes_\n"
    source = folder / "time_step.c"
    source.write_text(f"static const double qref_[] = {{{table}}};\n#define QREF(i) qref_[i]\n{target}" + _PROGRAM)
    exe = folder / "time_step"
    cmd = [c_compiler(), *STRICT_FLAGS, "-D_POSIX_C_SOURCE=199309L", "-O2", "-ffp-contract=off", "-I", str(folder),
           str(source), str(folder / "ctc_law.c"), "-o", str(exe), "-lm"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    return exe


def law_step_ns(exe: Path, calls: int, repeats: int) -> float:
    """Median ns per ``ctc_law_step`` call of a timing program over ``repeats`` runs of ``calls`` calls."""
    times = []
    for _ in range(repeats):
        out = subprocess.run([str(exe), str(calls)], check=True, capture_output=True, text=True).stdout
        times.append(float(out.split()[0]))
    return statistics.median(times)


def _rnea_cpp_ns(model: pin.Model, q: np.ndarray, states: int, repeats: int) -> float:
    """Median ns per ``pinocchio::rnea`` of ``pin.rneaInParallel`` (1 thread) over ``states`` states."""
    pool = pin.ModelPool(model, 1)
    qs = np.asfortranarray(np.tile(q[:, None], (1, states)))
    vs = np.asfortranarray(np.full((model.nv, states), 0.3))
    acc = np.asfortranarray(np.full((model.nv, states), -0.2))
    tau = np.asfortranarray(np.zeros((model.nv, states)))
    pin.rneaInParallel(1, pool, qs, vs, acc, tau)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        pin.rneaInParallel(1, pool, qs, vs, acc, tau)
        times.append(time.perf_counter() - start)
    return 1e9 * statistics.median(times) / states


def _python_api_ns(controller: Any, q: np.ndarray, nv: int, calls: int, repeats: int) -> float:
    v, vd, ad = np.full(nv, 0.3), np.full(nv, 0.2), np.full(nv, -0.2)
    qd = q.copy()
    q = pin.integrate(controller.robot.model, q, np.full(nv, 0.01))
    controller(q, v, qd, vd, ad)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            controller(q, v, qd, vd, ad)
        times.append(time.perf_counter() - start)
    return 1e9 * statistics.median(times) / calls


def _task_entry(folder: Path, calls: int, repeats: int, states: int) -> dict[str, Any]:
    """The ``two_link_task`` entry: the task-space law of the two-link arm's tool on x, z at q = (0.4, 0.8)."""
    from ctc.controller.task_space import TaskSpace
    from ctc.export.c_task import x_des_vector
    from ctc.gains import Gains
    from ctc.robot import load_robot

    robot = load_robot("two_link")
    law = TaskSpace(robot, Gains.from_values(40.0, 12.6, 2), axes=("x", "z"))
    q = np.array([0.4, 0.8])
    pose = law.frame_pose(q)
    x_des = (pose.p + np.array([0.01, 0.0, 0.01]), pose.rot, np.zeros(6), np.zeros(6))
    write_export(law_of_controller(law, period=1e-3), folder)
    compile_export(folder, folder / "libctc_law.so")
    # the program's state is q + 0.01 (its QREF + 0.01): the target near it
    step = law_step_ns(_program(folder, q - 0.01, x_des_vector(*x_des)), calls, repeats)
    rnea = _rnea_cpp_ns(robot.model, q, states, repeats)
    v, zero = np.full(2, 0.3), np.zeros(2)
    law.task_torque(q, v, q, zero, zero, x_des)
    times = []
    n = max(calls // 20, 100)
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(n):
            law.task_torque(q, v, q, zero, zero, x_des)
        times.append(time.perf_counter() - start)
    python = 1e9 * statistics.median(times) / n
    return {"step_ns": step, "python_api_ns": python, "rnea_cpp_ns": rnea, "ratio": step / rnea,
            "python_ratio": python / rnea, "nq": 2, "nv": 2, "calls": calls, "repeats": repeats,
            "law": "task_space (tool on x, z), exported; ctc_law_task_step timed from C"}  # fmt: skip


def export_timing(quick: bool = False) -> dict[str, dict[str, Any]]:
    """Per robot (and ``two_link_task``): step_ns, python_api_ns, rnea_cpp_ns, ratios, nq, nv, calls (module doc)."""
    from ctc.robot import load_robot
    from ctc.simulation import default_controller

    calls, repeats, states = (2_000, 3, 2_000) if quick else (200_000, 7, 50_000)
    out: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="ctc-export-timing-") as tmp:
        for key, (name, lock) in BENCH_ROBOTS.items():
            robot = load_robot(name, lock=list(lock))
            robot.model.damping[:] = 0.0  # rigid bodies, as the bench's robots
            robot.model.friction[:] = 0.0
            controller = default_controller(robot)
            folder = Path(tmp) / key
            write_export(law_of_controller(controller, period=1e-3), folder)
            compile_export(folder, folder / "libctc_law.so")  # the strict flags, as a user's build
            step = law_step_ns(_program(folder, robot.q_ref), calls, repeats)
            rnea = _rnea_cpp_ns(robot.model, robot.q_ref, states, repeats)
            python = _python_api_ns(controller, robot.q_ref, robot.nv, max(calls // 20, 100), repeats)
            out[key] = {
                "step_ns": step,
                "python_api_ns": python,
                "rnea_cpp_ns": rnea,
                "ratio": step / rnea,
                "python_ratio": python / rnea,
                "nq": robot.nq,
                "nv": robot.nv,
                "calls": calls,
                "repeats": repeats,
                "law": "ctc (paper gains), exported; ctc_law_step timed from C",
            }
        out["two_link_task"] = _task_entry(Path(tmp) / "two_link_task", calls, repeats, states)
    return out
