"""The compiled library of one model's generated dynamics: compiled once, cached on disk by the model's hash.

:func:`compiled` writes the model's C (:func:`ctc.engines.dynamics_writer.writer.c_source`), compiles it with
the C compiler (``$CC``, else ``cc`` or ``gcc``; ``-O2``, no fast-math, no FMA contraction) into the
cache folder (``$CTC_CACHE/generated``, else ``~/.cache/ctc/generated``) under a name holding
:func:`model_key`, and loads it with :mod:`ctypes`. A library already in the cache is loaded without
compiling; one loaded in this process is reused. Two processes that compile the same model at once
both succeed: each compiles in its own temporary folder inside the cache folder and moves its library
into place with :func:`os.replace` (atomic on one file system), so a reader sees a whole library or none.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ctc.engines.dynamics_writer.writer import c_source, joint_kind
from ctc.exceptions import KernelUnavailable

__all__ = ["GENERATOR_VERSION", "GeneratedDynamics", "cache_folder", "compile_library", "compiled", "model_key"]

#: Part of every model key: a change of the C writer that changes its output bumps it (old libraries stay unused).
GENERATOR_VERSION = "2"

#: The compiler's flags: optimised, no errno from sqrt (pure functions), IEEE arithmetic kept (no FMA contraction).
CFLAGS = ("-O2", "-shared", "-fPIC", "-fno-math-errno", "-ffp-contract=off")


@dataclass(frozen=True, eq=False)
class GeneratedDynamics:
    """One model's compiled dynamics: the shared library and its two functions' addresses.

    Attributes:
        path: the shared library in the cache.
        rnea: the address of ``ctc_rnea(q, v, a, tau)``: τ = RNEA(q, v, a) [N·m | N], q (nq,), the rest (nv,).
        forward: the address of ``ctc_forward(q, v, u, acc)``: q̈ = M(q)⁻¹ (u − h(q, v)), u and acc (nv,).
        library: the loaded library (kept alive while the addresses are used).
        compiled_now: whether this call compiled it (False: it came from the disk cache).
    """

    path: Path
    rnea: int
    forward: int
    library: ctypes.CDLL
    compiled_now: bool


_LOADED: dict[str, GeneratedDynamics] = {}


def model_key(model: pin.Model) -> str:
    """A hash of all the generated code depends on: joint kinds, axes, indices, tree, placements, inertias, g.

    With :data:`GENERATOR_VERSION`; 32 hexadecimal digits.
    """
    digest = hashlib.sha256(f"ctc-generated-{GENERATOR_VERSION};nq={model.nq};nv={model.nv};".encode())
    for i in range(1, model.njoints):
        joint = model.joints[i]
        kind = joint_kind(model, i)
        digest.update(f"{joint.shortname()}:{model.parents[i]}:{joint.idx_q}:{joint.idx_v};".encode())
        parts = [
            model.jointPlacements[i].homogeneous, model.inertias[i].toDynamicParameters(),
            kind.axis if kind else np.zeros(3),
        ]  # fmt: skip
        for x in parts:
            digest.update(np.ascontiguousarray(x, dtype="<f8").tobytes())
    digest.update(np.ascontiguousarray(model.armature, dtype="<f8").tobytes())
    digest.update(np.ascontiguousarray(model.gravity.linear, dtype="<f8").tobytes())
    return digest.hexdigest()[:32]


def cache_folder() -> Path:
    """Where compiled models are kept: ``$CTC_CACHE/generated`` or ``~/.cache/ctc/generated``."""
    root = os.environ.get("CTC_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "ctc")
    return Path(root) / "generated"


def compiled(model: pin.Model) -> GeneratedDynamics:
    """The model's generated dynamics, compiled on first use and cached by :func:`model_key` (on disk and here).

    Raises:
        KernelUnavailable: an unsupported joint (named in ``joint``), no C compiler, a compiler error
            (its message), or a cache folder that cannot be written.
    """
    key = model_key(model)
    if key in _LOADED:
        return _LOADED[key]
    library = cache_folder() / f"ctc_dynamics_{key}.so"
    compiled_now = not library.is_file()
    if compiled_now:
        try:
            compile_library(model, library)
        except OSError as err:  # the cache folder cannot be made or written
            raise KernelUnavailable(
                f"generated dynamics: cannot write the compiled model in {library.parent} ({err.strerror or err}); "
                "set CTC_CACHE to a writable folder"
            ) from err
    lib = ctypes.CDLL(str(library))
    rnea, forward = (ctypes.cast(getattr(lib, name), ctypes.c_void_p).value for name in ("ctc_rnea", "ctc_forward"))
    out = GeneratedDynamics(library, int(rnea or 0), int(forward or 0), lib, compiled_now)
    _LOADED[key] = out
    return out


def _compiler() -> list[str]:
    """The C compiler's command: ``$CC`` (split as a shell would), else ``cc`` or ``gcc`` on the PATH."""
    cc = os.environ.get("CC")
    if cc:
        return shlex.split(cc)
    found = shutil.which("cc") or shutil.which("gcc")
    if not found:
        raise KernelUnavailable("generated dynamics: no C compiler (cc or gcc on the PATH; or set CC)")
    return [found]


def compile_library(model: pin.Model, library: Path) -> None:
    """Write the model's C and compile it into ``library`` (the first use's cost, paid once per model).

    The compiler writes into a private temporary folder beside ``library``; the result is moved into place
    with :func:`os.replace`.

    Raises:
        KernelUnavailable: an unsupported joint, no C compiler, or a compiler error.
    """
    source = c_source(model)
    command = _compiler()
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as tmp:
        c_file, built = Path(tmp) / "dynamics.c", Path(tmp) / library.name
        c_file.write_text(source)
        try:
            done = subprocess.run(
                [*command, *CFLAGS, "-o", str(built), str(c_file), "-lm"], capture_output=True, text=True
            )
        except OSError as err:
            raise KernelUnavailable(f"generated dynamics: cannot run the C compiler {command[0]!r}: {err}") from err
        if done.returncode != 0 or not built.is_file():
            message = (done.stderr or done.stdout).strip()[-500:]
            raise KernelUnavailable(f"generated dynamics: the C compiler {command[0]!r} failed: {message}")
        os.replace(built, library)  # atomic: another process may compile the same model meanwhile
