"""The benchmark's forward-dynamics part: ABA against CRBA + Cholesky in the kernel, on chains of 2 to 30 joints.

For each chain length n the same sampled 1-s run (computed torque, 1 ms steps) goes through the kernel
with each algorithm; the figure is the ratio of their medians, and the crossover the largest n for
which CRBA + Cholesky is faster — the value behind :data:`ctc.engines.contract.CRBA_MAX_NV`.
"""

from __future__ import annotations

import time
from pathlib import Path
from tempfile import TemporaryDirectory
from typing import Any

import numpy as np

from ctc.engines.contract import CRBA_MAX_NV, LoopInput
from ctc.names import ForwardDynamics
from ctc.robot import Robot, load_robot

#: Chain lengths measured.
CHAIN_DOFS = (2, 3, 4, 5, 6, 7, 8, 10, 12, 15, 20, 25, 30)


def chain_urdf(n: int) -> str:
    """URDF text of an n-joint serial chain: revolute joints about alternating y and x axes, 0.2 m links."""
    parts = ['<robot name="chain">', '<link name="base"/>']
    for i in range(1, n + 1):
        parts.append(
            f'<link name="l{i}"><inertial><origin xyz="0 0 -0.1"/><mass value="{1.0 + 0.1 * i}"/>'
            '<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.004"/></inertial></link>'
        )
        axis = "0 1 0" if i % 2 else "1 0 0"
        parts.append(
            f'<joint name="j{i}" type="revolute"><parent link="{"base" if i == 1 else f"l{i - 1}"}"/>'
            f'<child link="l{i}"/><origin xyz="0 0 {0 if i == 1 else -0.2}"/><axis xyz="{axis}"/>'
            '<limit effort="1000" velocity="100" lower="-3.14" upper="3.14"/></joint>'
        )
    parts.append("</robot>")
    return "\n".join(parts)


def chain_robot(n: int) -> Robot:
    """The n-joint chain of :func:`chain_urdf`, loaded."""
    with TemporaryDirectory() as tmp:
        path = Path(tmp) / f"chain{n}.urdf"
        path.write_text(chain_urdf(n))
        return load_robot(path)


def _input(robot: Robot, algorithm: ForwardDynamics, steps: int) -> LoopInput:
    from ctc.assembly import desired_grid, initial_state
    from ctc.simulation import default_controller
    from ctc.trajectories import random_reach

    grid = desired_grid(robot, random_reach(robot, duration=steps * 1e-3), 1e-3, steps)
    q0, v0 = initial_state(robot, grid)
    return LoopInput(robot.model, default_controller(robot), grid, q0, v0, 1e-3, steps, hold=1,
                     forward_dynamics=algorithm)  # fmt: skip


def forward_dynamics(repeats: int = 5, steps: int = 1000, dofs: tuple[int, ...] = CHAIN_DOFS) -> dict[str, Any]:
    """Median kernel wall time of a sampled run per chain length and algorithm, their ratio, the crossover."""
    from ctc.engines import kernel

    rows = []
    for n in dofs:
        robot = chain_robot(n)
        inputs = {alg: _input(robot, alg, steps) for alg in ("aba", "crba")}
        times: dict[str, list[float]] = {"aba": [], "crba": []}
        for _ in range(repeats):
            for alg, inp in inputs.items():  # interleaved: both see the same load
                start = time.perf_counter()
                kernel.run_batch([inp], threads=1)
                times[alg].append(time.perf_counter() - start)
        aba, crba = float(np.median(times["aba"])), float(np.median(times["crba"]))
        rows.append({"nv": n, "aba_s": aba, "crba_s": crba, "crba_over_aba": crba / aba})
    faster = [r["nv"] for r in rows if r["crba_over_aba"] < 1.0]
    return {
        "chains": rows,
        "steps": steps,
        "crossover_nv": max(faster) if faster else None,
        "crba_max_nv_in_code": CRBA_MAX_NV,
    }


__all__ = ["CHAIN_DOFS", "chain_robot", "chain_urdf", "forward_dynamics"]
