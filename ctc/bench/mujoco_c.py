"""The benchmark's MuJoCo-from-C anchors: ``mujoco_loop.c``, compiled at bench time, called in this process.

The C library runs the paper run's sampled and continuous computed-torque loops with no Python in the
loop, in two forms (see the C file's header): **tight**, τ = M y + bias from the forward pass MuJoCo has
already done at each stage (the anchor of every ``ratio_vs_mujoco_c``), and **loose**, τ =
``mj_inverse`` recomputed (the first anchor, kept as ``ratio_vs_mujoco_c_loose``). Its function
``ctc_mj_control`` is also the native closed-loop callback that :mod:`ctc.bench.rollout` gives
``mujoco.rollout``. It is compiled with the C compiler the kernel's build already needs (``$CC``, else
``cc`` or ``gcc``) against the headers and the library that the ``mujoco`` wheel ships
(``site-packages/mujoco/include`` and ``libmujoco.so.*``: the library the Python bindings have loaded,
so that the callback pointer ``mjcb_control`` is one global), and called through :mod:`ctypes` on the
bindings' own ``MjModel`` / ``MjData`` (their ``_address``): it runs interleaved with ctc in the same
process, under the same load.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ctc.exceptions import CtcError

SOURCE = Path(__file__).with_name("mujoco_loop.c")

__all__ = ["SOURCE", "MujocoC", "MujocoEnd", "build_library", "mujoco_files"]


class MujocoEnd(NamedTuple):
    """The final state of one run: q [rad], shape (nq,); v [rad/s], shape (nv,)."""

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


def build_library(folder: Path) -> Path:
    """Compile ``mujoco_loop.c`` into a shared library in ``folder`` (-O2 -fPIC -shared); the library's path.

    Raises:
        CtcError: no C compiler, no mujoco headers or library, or the compiler failed (its message).
    """
    include, library = mujoco_files()
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        raise CtcError("no C compiler (cc or gcc; or set CC)")
    out = folder / "libctc_mujoco_loop.so"
    cmd = [cc, "-O2", "-fPIC", "-shared", "-o", str(out), str(SOURCE), f"-I{include}", str(library)]
    done = subprocess.run([*cmd, f"-Wl,-rpath,{library.parent}", "-lm"], capture_output=True, text=True)
    if done.returncode != 0:
        raise CtcError(f"compiling {SOURCE.name} failed: {done.stderr.strip()[-500:]}")
    return out


class MujocoC:
    """The compiled loops, bound to one MuJoCo model and one desired motion.

    Args:
        library: the library of :func:`build_library`.

    ``set_desired`` gives the desired samples (kept alive here: C reads them in place); ``run`` runs
    the loop on an ``MjData``; ``control_callback`` is ``ctc_mj_control`` as a ctypes function pointer
    (for ``mujoco.set_mjcb_control``). The library's state (the desired samples) is global: one
    motion at a time, one thread.
    """

    CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)

    def __init__(self, library: Path) -> None:
        self._lib = ctypes.CDLL(str(library))
        dbl = ctypes.POINTER(ctypes.c_double)
        self._lib.ctc_mj_set_desired.argtypes = [dbl, dbl, dbl, ctypes.c_long, ctypes.c_int, ctypes.c_double]
        self._lib.ctc_mj_set_desired.restype = None
        self._lib.ctc_mj_run.argtypes = [ctypes.c_void_p, ctypes.c_void_p, dbl, dbl, dbl, dbl, ctypes.c_long,
                                         ctypes.c_int, ctypes.c_int]  # fmt: skip
        self._lib.ctc_mj_run.restype = ctypes.c_int
        self._lib.ctc_mj_max_nv.restype = ctypes.c_int
        self.max_nv = int(self._lib.ctc_mj_max_nv())
        self._desired: tuple[np.ndarray, ...] = ()

    @staticmethod
    def _ptr(x: np.ndarray) -> Any:
        return x.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def set_desired(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, dt: float) -> None:
        """The desired q [rad], v [rad/s], a [rad/s²] on the half-step grid t_j = j dt / 2, shape (2N + 1, nv) each.

        Raises:
            CtcError: arrays of different shapes, or more joints than the library takes.
        """
        arrays = tuple(np.ascontiguousarray(x, dtype=np.float64) for x in (q, v, a))
        if arrays[0].ndim != 2 or any(x.shape != arrays[0].shape for x in arrays):
            raise CtcError(f"desired q, v, a: expected three (rows, nv) arrays, got {[x.shape for x in arrays]}")
        rows, nv = arrays[0].shape
        if nv > self.max_nv:
            raise CtcError(f"the MuJoCo loop takes at most {self.max_nv} joints, got nv = {nv}")
        self._desired = arrays
        self._lib.ctc_mj_set_desired(*(self._ptr(x) for x in arrays), rows, nv, dt)

    def run(
        self, model: Any, data: Any, q0: np.ndarray, v0: np.ndarray, kp: np.ndarray, kd: np.ndarray, n: int,
        continuous: bool, tight: bool,
    ) -> None:  # fmt: skip
        """Run ``n`` steps on ``data`` from q0 [rad], v0 [rad/s] at t = 0, gains kp [1/s²], kd [1/s], (nv,) each.

        The final state is in ``data.qpos``, ``data.qvel`` (see :meth:`end`).

        Raises:
            CtcError: the model does not fit the desired samples (nv, ``nuserdata`` < 2 nv, fewer than 2 n + 1 rows).
        """
        arrays = [np.ascontiguousarray(x, dtype=np.float64) for x in (q0, v0, kp, kd)]
        if any(x.shape != (model.nv,) for x in arrays):
            raise CtcError(f"q0, v0, kp, kd: expected ({model.nv},) each, got {[x.shape for x in arrays]}")
        code = self._lib.ctc_mj_run(
            model._address, data._address, *(self._ptr(x) for x in arrays),
            n, int(continuous), int(tight),
        )  # fmt: skip
        if code != 0:
            raise CtcError(
                f"ctc_mj_run: the model (nv = {model.nv}, nuserdata = {model.nuserdata}) does not fit the desired "
                f"samples ({self._desired[0].shape}) for {n} steps"
            )

    @staticmethod
    def end(data: Any) -> MujocoEnd:
        """The state in ``data`` (copies)."""
        return MujocoEnd(data.qpos.copy(), data.qvel.copy())

    def control_callback(self) -> Any:
        """``ctc_mj_control`` as a ctypes function pointer (``mujoco.set_mjcb_control`` installs the C function)."""
        return self.CALLBACK(("ctc_mj_control", self._lib))
