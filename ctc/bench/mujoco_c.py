"""The benchmark's MuJoCo-from-C anchor: ``mujoco_loop.c``, compiled at bench time, on the same MJCF.

The C program runs the paper run's sampled and continuous computed-torque loops of
:func:`ctc.bench.mujoco.mujoco_loop` with no Python in the loop; it is compiled with the C compiler
the kernel's build already needs (``$CC``, else ``cc`` or ``gcc``) against the headers and the
library that the ``mujoco`` wheel ships (``site-packages/mujoco/include`` and ``libmujoco.so.*``).
Its wall time is the loop's own (``clock_gettime`` around it: no process start, no model load).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ctc.bench.mujoco import mjcf_from_model
from ctc.controller import PAPER_KD, PAPER_KP
from ctc.exceptions import CtcError
from ctc.robot import Robot
from ctc.trajectories import Trajectory

SOURCE = Path(__file__).with_name("mujoco_loop.c")


class MujocoRun(NamedTuple):
    """One run of the C program: its loop's wall time [s] and the final state."""

    seconds: float
    q: np.ndarray
    v: np.ndarray


def mujoco_files() -> tuple[Path, Path]:
    """The ``mujoco`` wheel's include folder and shared library.

    Raises:
        CtcError: mujoco is not installed, or its wheel has no headers or library.
    """
    try:
        import mujoco
    except ImportError:
        raise CtcError("mujoco is not installed (pip install 'ctc[bench]')") from None
    root = Path(mujoco.__file__).parent
    libraries = sorted(root.glob("libmujoco.so*")) + sorted(root.glob("libmujoco*.dylib"))
    if not (root / "include" / "mujoco" / "mujoco.h").is_file() or not libraries:
        raise CtcError(f"the mujoco wheel in {root} ships no include/mujoco/mujoco.h or libmujoco")
    return root / "include", libraries[0]


def build_program(folder: Path) -> Path:
    """Compile ``mujoco_loop.c`` into ``folder`` (-O2); the program's path.

    Raises:
        CtcError: no C compiler, no mujoco headers or library, or the compiler failed (its message).
    """
    include, library = mujoco_files()
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise CtcError("no C compiler (cc or gcc; or set CC)")
    program = folder / "mujoco_loop"
    cmd = [cc, "-O2", "-o", str(program), str(SOURCE), f"-I{include}", str(library), f"-Wl,-rpath,{library.parent}"]
    done = subprocess.run([*cmd, "-lm"], capture_output=True, text=True)
    if done.returncode != 0:
        raise CtcError(f"compiling {SOURCE.name} failed: {done.stderr.strip()[-500:]}")
    return program


def run_program(
    program: Path, folder: Path, robot: Robot, trajectory: Trajectory, duration: float, dt: float, continuous: bool
) -> MujocoRun:
    """Run the compiled loop on the robot's MJCF and the desired motion sampled on the half-step grid.

    Raises:
        CtcError: the program failed (its message).
    """
    model = folder / f"{robot.name}.xml"
    if not model.is_file():
        model.write_text(mjcf_from_model(robot.model, dt))
    n = round(duration / dt)
    s = trajectory.sample(np.arange(2 * n + 1) * (dt / 2))
    nv = robot.nv
    gains = [PAPER_KP * np.eye(nv), PAPER_KD * np.eye(nv)]
    samples = folder / f"{robot.name}_{n}.bin"
    np.concatenate([np.ascontiguousarray(x, dtype="<f8").ravel() for x in (s.q, s.v, s.a, *gains)]).tofile(samples)
    done = subprocess.run(
        [str(program), str(model), str(samples), str(n), repr(dt), "1" if continuous else "0"],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise CtcError(f"{program.name} failed: {done.stderr.strip()[-500:]}")
    numbers = np.array(done.stdout.split(), dtype=float)
    return MujocoRun(float(numbers[0]), numbers[1 : 1 + robot.nq], numbers[1 + robot.nq :])
