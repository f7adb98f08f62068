"""Writing an export folder, compiling it with the strict flags, and calling it from Python (:class:`CompiledLaw`).

::

    law = ctc.export.law_of_controller(controller, period=0.001)
    files = write_export(law, "law/")          # ctc_law.h, ctc_law.c, CMakeLists.txt, README.md
    compiled = compile_export("law/")          # gcc -std=c99 -Wall -Wextra -Werror -pedantic, a shared library
    tau = compiled.torque(q, v, q_des, v_des, a_des)
    state = compiled.new_state(); tau = compiled.step(state, t, q, v, q_des, v_des, a_des)
    tau = compiled.task_torque(q, v, q_des, v_des, a_des, x_des)   # a task-space law: x_des (24,) too
"""

from __future__ import annotations

import ctypes
import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig, KernelUnavailable, OutputDirError
from ctc.export.c_code import source_text
from ctc.export.c_header import header_text
from ctc.export.c_task import TARGET_SIZE
from ctc.export.law import ExportedLaw
from ctc.export.readme import cmake_text, readme_text

__all__ = [
    "EXPORT_FILES",
    "STRICT_FLAGS",
    "CompiledLaw",
    "LawStepError",
    "c_compiler",
    "compile_export",
    "write_export",
]

#: The files of an export folder, in the order written.
EXPORT_FILES = ("ctc_law.h", "ctc_law.c", "CMakeLists.txt", "README.md")
#: The flags the export must compile with (the issue's), and what a shared library needs.
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
_LIBRARY_FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")
_DOUBLES = ctypes.POINTER(ctypes.c_double)


class LawStepError(RuntimeError):
    """``ctc_law_step`` or ``ctc_law_torque`` returned a negative code (a non-finite input or torque)."""

    def __init__(self, code: int) -> None:
        super().__init__(
            f"the exported law returned {code} (-1: a non-finite input, -2: a non-finite torque, -3: a task-space law "
            "needs its frame target: call task_torque or task_step)"
        )
        self.code = code


def write_export(law: ExportedLaw, out: str | os.PathLike[str]) -> list[Path]:
    """Write the export folder: ``ctc_law.h``, ``ctc_law.c``, ``CMakeLists.txt``, ``README.md``.

    Raises:
        OutputDirError: ``out`` is a file, or holds other files named like the export's that are not regular files.
    """
    folder = Path(out).expanduser()
    if folder.exists() and not folder.is_dir():
        raise OutputDirError(f"{folder}: expected a folder for the export, got a file")
    texts = {
        "ctc_law.h": header_text(law),
        "ctc_law.c": source_text(law),
        "CMakeLists.txt": cmake_text(law),
        "README.md": readme_text(law),
    }
    try:
        folder.mkdir(parents=True, exist_ok=True)
        written = []
        for name in EXPORT_FILES:
            path = folder / name
            if path.exists() and not path.is_file():
                raise OutputDirError(f"{path}: expected a file, got a folder or a device")
            path.write_text(texts[name])
            written.append(path.resolve())
    except OSError as err:
        raise OutputDirError(f"cannot write the export into {folder}: {err.strerror or err}") from err
    return written


def c_compiler() -> str:
    """The C compiler: ``$CC``, else ``gcc`` or ``cc``.

    Raises:
        KernelUnavailable: none is found.
    """
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return name
    raise KernelUnavailable("no C compiler found (gcc, cc or $CC): the export cannot be compiled here")


def compile_export(folder: str | os.PathLike[str], library: str | os.PathLike[str] | None = None) -> CompiledLaw:
    """Compile an export folder's ``ctc_law.c`` with :data:`STRICT_FLAGS` into a shared library and load it.

    Args:
        folder: an export folder (:func:`write_export`).
        library: where to put the shared library (default: in a new temporary folder, left for the process's use).

    Raises:
        InvalidConfig: the folder holds no ``ctc_law.c`` / ``ctc_law.h``.
        KernelUnavailable: no compiler, or the compiler refused the code (its first lines in the message).
    """
    src = Path(folder).expanduser().resolve()
    for name in ("ctc_law.c", "ctc_law.h"):
        if not (src / name).is_file():
            raise InvalidConfig("export", f"{src}: no {name} (write the export first: ctc export --out {src})")
    target = Path(library) if library is not None else Path(tempfile.mkdtemp(prefix="ctc-law-")) / "libctc_law.so"
    cmd = [
        c_compiler(),
        *STRICT_FLAGS,
        *_LIBRARY_FLAGS,
        "-I",
        str(src),
        str(src / "ctc_law.c"),
        "-o",
        str(target),
        "-lm",
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        first = " | ".join(done.stderr.strip().splitlines()[:3])
        raise KernelUnavailable(f"the exported law does not compile with {' '.join(STRICT_FLAGS)}: {first}")
    return CompiledLaw.load(target, src / "ctc_law.h")


def _define(header: str, name: str) -> str:
    found = re.search(rf"^#define {name} (\S+)", header, flags=re.M)
    if found is None:
        raise InvalidConfig("export", f"ctc_law.h defines no {name}")
    return found.group(1).strip("()")


@dataclass(eq=False)
class CompiledLaw:
    """The compiled export, called through :mod:`ctypes`.

    Attributes:
        library: the loaded shared library.
        path: its file.
        nq: CTC_LAW_NQ.
        nv: CTC_LAW_NV.
        n_parameters: CTC_LAW_NP (adaptive estimates).
        period: CTC_LAW_PERIOD [s].
        task_axes: CTC_LAW_TASK_AXES (m of a task-space law, 0 for a joint-space law).
    """

    library: ctypes.CDLL
    path: Path
    nq: int
    nv: int
    n_parameters: int
    period: float
    task_axes: int = 0

    @classmethod
    def load(cls, path: Path, header: Path) -> CompiledLaw:
        """Load a compiled export and declare its functions (sizes from its header)."""
        text = header.read_text()
        lib = ctypes.CDLL(str(path))
        lib.ctc_law_state_size.restype = ctypes.c_size_t
        lib.ctc_law_state_size.argtypes = []
        lib.ctc_law_init.restype = None
        lib.ctc_law_init.argtypes = [ctypes.c_void_p]
        lib.ctc_law_step.restype = ctypes.c_int
        lib.ctc_law_step.argtypes = [ctypes.c_void_p, ctypes.c_double, *(_DOUBLES,) * 6]
        lib.ctc_law_torque.restype = ctypes.c_int
        lib.ctc_law_torque.argtypes = [_DOUBLES] * 6
        lib.ctc_law_estimates.restype = _DOUBLES
        lib.ctc_law_estimates.argtypes = [ctypes.c_void_p]
        axes = re.search(r"^#define CTC_LAW_TASK_AXES (\d+)", text, flags=re.M)
        task_axes = int(axes.group(1)) if axes is not None else 0
        if task_axes:
            lib.ctc_law_task_torque.restype = ctypes.c_int
            lib.ctc_law_task_torque.argtypes = [_DOUBLES] * 7
            lib.ctc_law_task_step.restype = ctypes.c_int
            lib.ctc_law_task_step.argtypes = [ctypes.c_void_p, ctypes.c_double, *(_DOUBLES,) * 7]
        return cls(
            lib, path, int(_define(text, "CTC_LAW_NQ")), int(_define(text, "CTC_LAW_NV")),
            int(_define(text, "CTC_LAW_NP")), float(_define(text, "CTC_LAW_PERIOD")), task_axes,
        )  # fmt: skip

    def _vector(self, x: ArrayLike, n: int, name: str) -> np.ndarray:
        arr = np.ascontiguousarray(x, dtype=float)
        if arr.shape != (n,):
            raise InvalidConfig(name, f"expected shape ({n},), got {arr.shape}")
        return arr

    def _inputs(self, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike, a_des: ArrayLike) -> list:
        arrays = [
            self._vector(q, self.nq, "q"), self._vector(v, self.nv, "v"), self._vector(q_des, self.nq, "q_des"),
            self._vector(v_des, self.nv, "v_des"), self._vector(a_des, self.nv, "a_des"),
        ]  # fmt: skip
        return arrays

    def new_state(self) -> ctypes.Array:
        """A fresh state (``ctc_law_state_size()`` bytes, double-aligned), initialised by ``ctc_law_init``."""
        doubles = -(-int(self.library.ctc_law_state_size()) // 8)
        state = (ctypes.c_double * doubles)()
        self.library.ctc_law_init(ctypes.addressof(state))
        return state

    def torque(self, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike, a_des: ArrayLike) -> np.ndarray:
        """``ctc_law_torque``: τ [N m], shape (nv,).

        Raises:
            LawStepError: a negative code.
        """
        return self._torque(self.library.ctc_law_torque, (), self._inputs(q, v, q_des, v_des, a_des))

    def step(
        self, state: ctypes.Array, t: float, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike,
        a_des: ArrayLike,
    ) -> np.ndarray:  # fmt: skip
        """``ctc_law_step`` on ``state``: τ [N m], shape (nv,).

        Raises:
            LawStepError: a negative code.
        """
        leading = (ctypes.addressof(state), float(t))
        return self._torque(self.library.ctc_law_step, leading, self._inputs(q, v, q_des, v_des, a_des))

    def _target(self, x_des: ArrayLike) -> np.ndarray:
        if not self.task_axes:
            raise InvalidConfig("export", f"{self.path}: a joint-space law takes no frame target (x_des)")
        return self._vector(x_des, TARGET_SIZE, "x_des")

    def task_torque(
        self, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike, a_des: ArrayLike, x_des: ArrayLike
    ) -> np.ndarray:
        """``ctc_law_task_torque`` of a task-space law: τ [N m], shape (nv,).

        Args:
            q: measured configuration (nq,).
            v: measured velocity (nv,).
            q_des: the posture q_0 (nq,).
            v_des: its velocity (nv,).
            a_des: its acceleration (nv,).
            x_des: the frame's target (24,): p [m], R row-major, ν [m/s, rad/s], ν̇ (:func:`x_des_vector`).

        Raises:
            InvalidConfig: a joint-space law, or arrays of the wrong shapes.
            LawStepError: a negative code.
        """
        arrays = [*self._inputs(q, v, q_des, v_des, a_des), self._target(x_des)]
        return self._torque(self.library.ctc_law_task_torque, (), arrays)

    def task_step(
        self, state: ctypes.Array, t: float, q: ArrayLike, v: ArrayLike, q_des: ArrayLike, v_des: ArrayLike,
        a_des: ArrayLike, x_des: ArrayLike,
    ) -> np.ndarray:  # fmt: skip
        """``ctc_law_task_step`` on ``state``: τ [N m], shape (nv,) (arguments as :meth:`task_torque`).

        Raises:
            InvalidConfig: a joint-space law, or arrays of the wrong shapes.
            LawStepError: a negative code.
        """
        arrays = [*self._inputs(q, v, q_des, v_des, a_des), self._target(x_des)]
        return self._torque(self.library.ctc_law_task_step, (ctypes.addressof(state), float(t)), arrays)

    def _torque(self, function: Any, leading: tuple[Any, ...], arrays: Sequence[np.ndarray]) -> np.ndarray:
        """τ [N m] (nv,) of one of the four law functions, called on ``leading`` then the arrays' pointers and τ's.

        Raises:
            LawStepError: a negative code.
        """
        tau = np.zeros(self.nv)
        code = function(*leading, *(a.ctypes.data_as(_DOUBLES) for a in [*arrays, tau]))
        if code != 0:
            raise LawStepError(code)
        return tau

    def step_code(self, state: ctypes.Array, t: float, *arrays: np.ndarray) -> int:
        """The code ``ctc_law_step`` returns on raw arrays (q, v, q_des, v_des, a_des, tau): tests of bad input."""
        return int(
            self.library.ctc_law_step(ctypes.addressof(state), float(t), *(a.ctypes.data_as(_DOUBLES) for a in arrays))
        )

    def estimates(self, state: ctypes.Array) -> np.ndarray | None:
        """Φ̂ of an adaptive law's state, shape (p,) (a copy), None for the other laws."""
        ptr = self.library.ctc_law_estimates(ctypes.addressof(state))
        if not ptr:
            return None
        return np.ctypeslib.as_array(ptr, shape=(self.n_parameters,)).copy()
