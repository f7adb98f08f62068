"""The compiled library of one model's generated dynamics: built once, checked, cached on disk by the model's hash.

:func:`compiled` writes the model's C (:func:`ctc.engines.dynamics_writer.writer.c_source`), compiles it with
the C compiler (``$CC``, else ``cc`` or ``gcc``; ``-O2``, no fast-math, no FMA contraction) into the cache
folder (:mod:`ctc.engines.dynamics_writer.cache`) under a name holding :func:`model_key`, with an integrity
record beside it, and loads it with :mod:`ctypes`. A library already in the cache is loaded without
compiling once it passes the checks of :mod:`ctc.engines.dynamics_writer.trust` (private folder, the user's
own files, the bytes of the record, a whole ELF library with the functions its record lists); one that fails
them is built again, once; a folder or file that is not the user's own is refused. One loaded in this process is reused.

Bounds (each refusal is a :class:`~ctc.exceptions.KernelUnavailable`: engine "auto" then runs the kernel
and says why in one line):

- the C: at most :data:`MAX_SOURCE_LINES` lines (written until the bound, never past it): the old writer's
  13 536 lines of a 30-joint chain took gcc 18–25 s and 490 MB here; the ABA's C of a 30-joint chain has
  5 384 lines (6.2 s), of a 45-joint one about 8 000 (13 s modelled, :mod:`ctc.engines.dynamics_writer.choice`);
  the whole file's lines, ``ctc_forward_lanes`` included where written (a model whose file fits only without
  it is built without it: :mod:`ctc.engines.dynamics_writer.writer`);
- the compiler: at most ``$CTC_COMPILE_TIMEOUT`` seconds (default :data:`COMPILE_TIMEOUT_S`), then it and
  every process it started are killed;
- engine "auto" builds only models of at most :data:`AUTO_MAX_LINES` lines of C, lets the compiler run at
  most :data:`AUTO_COMPILE_TIMEOUT_S` (or ``$CTC_COMPILE_TIMEOUT`` if shorter), and only where the run
  repays the build (:func:`repaid`, the rule of :mod:`ctc.engines.dynamics_writer.choice`);
- the cache: the size cap of :mod:`ctc.engines.dynamics_writer.cache`, least recently used entries
  evicted after each build.

Two processes that compile the same model at once both succeed: each compiles in its own temporary folder
inside the cache folder, loads what it built from there, and moves the library and its record into place
with :func:`os.replace` (atomic on one file system). A build that fails, times out or is interrupted
leaves nothing: its temporary folder is removed (a killed one is removed by a later build once stale).
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import re
import shlex
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ctc.engines.dynamics_writer import cache
from ctc.engines.dynamics_writer.choice import BuildChoice, build_choice, choose, surely_unpaid
from ctc.engines.dynamics_writer.trust import (
    SYMBOLS,
    Loaded,
    load_checked,
    private_folder,
    read_checked,
    read_library,
    write_record,
)
from ctc.engines.dynamics_writer.writer import c_file, function_bodies, joint_kind
from ctc.exceptions import CacheEntryDamaged, InvalidConfig, KernelUnavailable

__all__ = [
    "AUTO_COMPILE_TIMEOUT_S",
    "AUTO_MAX_LINES",
    "COMPILE_TIMEOUT_S",
    "GENERATOR_VERSION",
    "MAX_SOURCE_LINES",
    "TIMEOUT_VARIABLE",
    "GeneratedDynamics",
    "compile_library",
    "compile_timeout",
    "compiled",
    "model_key",
    "repaid",
]

#: Part of every model key: a change of the C writer that changes its output bumps it (old libraries stay unused).
GENERATOR_VERSION = "5"

#: The compiler's flags: optimised, no errno from sqrt (pure functions), IEEE arithmetic kept (no FMA contraction).
CFLAGS = ("-O2", "-shared", "-fPIC", "-fno-math-errno", "-ffp-contract=off")

#: The most lines of C written for a model: about a 45-joint chain (the ABA's C: ~180 lines a joint; 13 s of
#: gcc modelled, :mod:`ctc.engines.dynamics_writer.choice`).
MAX_SOURCE_LINES = 8_000
#: The most lines of C engine "auto" compiles: about a 33-joint chain (7.6 s of gcc modelled; the 30-joint
#: chain's 5 384 lines took 6.2 s here), the Panda's 1 142 lines 0.6 s, the two-link arm's 89 lines 0.07 s.
AUTO_MAX_LINES = 6_000
#: The longest engine "auto" lets the compiler run [s] (4× the modelled time of AUTO_MAX_LINES lines): then
#: it is stopped and the kernel runs.
AUTO_COMPILE_TIMEOUT_S = 30.0
#: The compiler's time bound where ``$CTC_COMPILE_TIMEOUT`` is not set [s].
COMPILE_TIMEOUT_S = 120.0
#: The environment variable of the compiler's time bound [s].
TIMEOUT_VARIABLE = "CTC_COMPILE_TIMEOUT"


@dataclass(frozen=True, eq=False)
class GeneratedDynamics:
    """One model's compiled dynamics: the shared library and its functions' addresses.

    Attributes:
        path: the shared library in the cache.
        rnea: the address of ``ctc_rnea(q, v, a, tau)``: τ = RNEA(q, v, a) [N·m | N], q (nq,), the rest (nv,).
        forward: the address of ``ctc_forward(q, v, u, acc)``: q̈ = M(q)⁻¹ (u − h(q, v)), u and acc (nv,).
        library: the loaded library (kept alive while the addresses are used).
        compiled_now: whether this call compiled it (False: it came from the disk cache).
        forward_lanes: the address of ``ctc_forward_lanes(q, v, u, acc)``: ``ctc_forward`` on
            :data:`~ctc.engines.dynamics_writer.lanes.LANES` cases at once, lane-interleaved (entry i of lane l
            at ``[i * LANES + l]``; q (nq·LANES,), the rest (nv·LANES,)), each lane bit for bit ``ctc_forward``'s;
            0 when the model's C has none (more than :data:`~ctc.engines.dynamics_writer.writer.LANES_MAX_LINES`
            lines without it).
        rnea_trig: the address of ``ctc_rnea_trig(q, trig, v, a, tau)``: ``ctc_rnea`` given the cos and sin of the
            revolute joints' angles (cos q[k] at ``trig[2k]``, sin q[k] at ``trig[2k + 1]``; 2 nq entries).
        forward_trig: the address of ``ctc_forward_trig(q, trig, v, u, acc)``, likewise.
    """

    path: Path
    rnea: int
    forward: int
    library: ctypes.CDLL
    compiled_now: bool
    forward_lanes: int = 0
    rnea_trig: int = 0
    forward_trig: int = 0


_LOADED: dict[str, GeneratedDynamics] = {}
#: The rule's figures of each model written in this process, by model key (the C written once).
_CHOICES: dict[str, BuildChoice] = {}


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


def compiled(model: pin.Model, *, auto: bool = False, key: str | None = None) -> GeneratedDynamics:
    """The model's generated dynamics, compiled on first use and cached by :func:`model_key` (on disk and here).

    Args:
        model: the model to generate.
        auto: for engine "auto": build only a model of at most :data:`AUTO_MAX_LINES` lines of C, the compiler
            stopped after :data:`AUTO_COMPILE_TIMEOUT_S` (whether the run repays the build is :func:`repaid`'s
            question, asked before). A library already in the cache is loaded whatever its size (nothing to pay).
        key: the model's :func:`model_key`, when the caller has it (None: hashed here).

    Raises:
        KernelUnavailable: an unsupported joint (named in ``joint``) or a non-finite number in the model, C
            longer than the bound, no C compiler, a compiler error or timeout, a cache folder that cannot be
            written or is not private, a library there that is not the user's own.
        InvalidConfig: ``$CTC_COMPILE_TIMEOUT`` or ``$CTC_CACHE_MAX_BYTES`` is no valid value.
    """
    key = model_key(model) if key is None else key
    if key in _LOADED:
        return _LOADED[key]
    folder = private_folder(cache.cache_root(), cache.cache_folder())
    library = cache.library_path(folder, key)
    loaded = _from_disk(library, key)
    compiled_now = loaded is None
    if loaded is None:
        cap = cache.max_bytes()
        loaded = _build(model, library, AUTO_MAX_LINES if auto else MAX_SOURCE_LINES, auto)
        cache.evict(folder, key, cap)
    out = GeneratedDynamics(
        library, loaded.rnea, loaded.forward, loaded.library, compiled_now, loaded.forward_lanes, loaded.rnea_trig,
        loaded.forward_trig,
    )  # fmt: skip
    _LOADED[key] = out
    return out


def repaid(model: pin.Model, steps: int, *, if_built: bool = True, key: str | None = None) -> bool:
    """Whether engine "auto" should take generated code for a run of ``steps`` steps on this model.

    True when its library is loaded or in the cache (nothing to pay; unless ``if_built`` is False: then the
    model's figures alone decide, whatever this machine holds), or when the run repays its build
    (:func:`ctc.engines.dynamics_writer.choice.build_choice`); False when it does not. A model whose C
    cannot be written within :data:`AUTO_MAX_LINES` lines raises (:func:`compiled` says why in the note).
    ``key``: the model's :func:`model_key`, when the caller has it (None: hashed here).

    Raises:
        KernelUnavailable: the model cannot be written as C, or its C is longer than :data:`AUTO_MAX_LINES`.
        InvalidConfig: ``$CTC_COMPILE_TIMEOUT`` is no valid value.
    """
    compile_timeout()  # a bad $CTC_COMPILE_TIMEOUT is named whether or not this run builds
    key = model_key(model) if key is None else key
    if if_built and (key in _LOADED or os.path.lexists(cache.library_path(cache.cache_folder(), key))):
        return True
    if surely_unpaid(model.nv, steps):  # no C to write: even the least a model can be would not pay
        return False
    if key not in _CHOICES:  # the C written once per set of model numbers and process (18 ms for the Panda)
        _CHOICES[key] = build_choice(model, 1, max_lines=AUTO_MAX_LINES, bound=_size_bound(True))
    figures = _CHOICES[key]
    return choose(figures.lines, model.nv, figures.forward_flops, figures.rnea_flops, steps, figures.lanes_lines).build


def _from_disk(library: Path, key: str) -> Loaded | None:
    """The cached library, checked and loaded (and marked used); None when absent or damaged (built again)."""
    if not os.path.lexists(library):
        return None
    record = cache.record_path(library)
    try:
        _, st, functions = read_checked(library, record, key)
        loaded = load_checked(library, st, functions)
    except CacheEntryDamaged:
        return None
    try:
        os.utime(record)  # the entry's last use, for eviction
    except OSError:
        pass  # evicted meanwhile by another process: the library is loaded all the same
    return loaded


def compile_library(model: pin.Model, library: Path, *, max_lines: int = MAX_SOURCE_LINES) -> Loaded:
    """Write the model's C and compile it into ``library`` with its record (the first use's cost, once per model).

    ``library``'s folder must be private (:func:`~ctc.engines.dynamics_writer.trust.private_folder`).

    Raises:
        KernelUnavailable: an unsupported joint, C beyond ``max_lines``, no C compiler, a compiler error or
            timeout, or what it built is no loadable library with the functions its C defines.
    """
    private_folder(library.parent)
    return _build(model, library, max_lines, auto=False)


def _size_bound(auto: bool) -> str:
    if auto:
        return (
            f"more than engine 'auto' builds ({AUTO_MAX_LINES}: ~8 s of the C compiler, about 33 joints; "
            "engine 'generated' builds it)"
        )
    return f"the bound of generated code ({MAX_SOURCE_LINES}: ~45 joints, ~13 s of the C compiler)"


def _build(model: pin.Model, library: Path, max_lines: int, auto: bool) -> Loaded:
    """Compile the model into a private temporary folder beside ``library``, load it there, move it into place.

    Raises:
        KernelUnavailable: see :func:`compile_library`; also a folder that cannot be written (named).
    """
    bodies = function_bodies(model, max_lines=max_lines, bound=_size_bound(auto))
    source = c_file(bodies)
    functions = (*SYMBOLS, *(name for name in bodies if name not in SYMBOLS))  # what it defines, checked once built
    command, timeout = _compiler(), compile_timeout()
    if auto:
        timeout = min(timeout, AUTO_COMPILE_TIMEOUT_S)
    start = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(
            dir=library.parent, prefix=cache.BUILD_PREFIX, ignore_cleanup_errors=True
        ) as tmp:
            build = Path(tmp)
            (build / "dynamics.c").write_text(source)
            _run_compiler(command, build, library.name, timeout)
            data, loaded = _load_built(build / library.name, command[0], functions)
            facts = {
                "robot": model.name, "nq": model.nq, "nv": model.nv, "source_lines": source.count("\n"),
                "build_s": round(time.perf_counter() - start, 3),
            }  # fmt: skip
            record = build / cache.record_path(library).name
            write_record(record, model_key(model), data, functions, facts)
            os.replace(build / library.name, library)  # atomic: another process may compile the same model meanwhile
            os.replace(record, cache.record_path(library))
    except OSError as err:  # the folder cannot be written (full, read-only ...)
        raise KernelUnavailable(
            f"generated dynamics: cannot write the compiled model in {library.parent} ({err.strerror or err}); "
            "set CTC_CACHE to a writable folder"
        ) from err
    return loaded


def _load_built(built: Path, compiler: str, functions: tuple[str, ...]) -> tuple[bytes, Loaded]:
    """What the compiler made, as bytes and loaded (before it is moved into the cache)."""
    try:
        os.chmod(built, 0o600)  # the compiler's umask may leave it group-writable
        data, st = read_library(built)
        return data, load_checked(built, st, functions)
    except (CacheEntryDamaged, OSError) as err:
        raise KernelUnavailable(
            f"generated dynamics: the C compiler {compiler!r} made no usable library: {err}"
        ) from err


def _compiler() -> list[str]:
    """The C compiler's command: ``$CC`` (split as a shell would), else ``cc`` or ``gcc`` on the PATH."""
    cc = os.environ.get("CC")
    try:
        command = shlex.split(cc) if cc else []
    except ValueError as err:
        raise KernelUnavailable(f"generated dynamics: $CC = {cc!r} is no command ({err})") from err
    if not command:
        found = shutil.which("cc") or shutil.which("gcc")
        if not found:
            raise KernelUnavailable("generated dynamics: no C compiler (cc or gcc on the PATH; or set CC)")
        return [found]
    if os.sep in command[0]:  # the compiler runs in the build folder: a relative path from here
        command[0] = os.path.abspath(command[0])
    return command


def compile_timeout() -> float:
    """The compiler's time bound [s]: ``$CTC_COMPILE_TIMEOUT``, else :data:`COMPILE_TIMEOUT_S`.

    Raises:
        InvalidConfig: a value that is not a number of seconds > 0.
    """
    text = os.environ.get(TIMEOUT_VARIABLE, "").strip()
    if not text:
        return COMPILE_TIMEOUT_S
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InvalidConfig(TIMEOUT_VARIABLE, f"expected a number of seconds > 0, got {text!r}")
    return value


def _run_compiler(command: list[str], build: Path, output: str, timeout: float) -> None:
    """Run the compiler in ``build`` (its own process group), at most ``timeout`` seconds.

    Raises:
        KernelUnavailable: it cannot start, fails, makes no file, or runs too long (then it and its children
            are killed); Ctrl-C kills them too and is raised again.
    """
    argv = [*command, *CFLAGS, "-o", output, "dynamics.c", "-lm"]
    held: list[int] = []
    previous = _hold_interrupts(held)  # a Ctrl-C while Popen starts it would leave the compiler running
    try:
        proc = subprocess.Popen(
            argv, cwd=build, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True, errors="replace", start_new_session=True,
        )  # fmt: skip
    except OSError as err:
        _release_interrupts(previous, held)
        raise KernelUnavailable(f"generated dynamics: cannot run the C compiler {command[0]!r}: {err}") from err
    try:
        _release_interrupts(previous, held)  # one that came meanwhile is raised here, where it stops the compiler
        stdout, stderr = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _stop(proc)
        raise KernelUnavailable(
            f"generated dynamics: the C compiler {command[0]!r} ran longer than {timeout:g} s "
            f"(${TIMEOUT_VARIABLE}) and was stopped; nothing was kept"
        ) from None
    except BaseException:  # Ctrl-C: the compiler, in its own session, did not get it
        _stop(proc)
        raise
    if proc.returncode != 0 or not (build / output).is_file():
        raise KernelUnavailable(
            f"generated dynamics: the C compiler {command[0]!r} failed: {_one_line(stderr or stdout)}"
        )


#: The signals that end a command (SIGTERM is Ctrl-C under the CLI): held back while the compiler starts.
_INTERRUPTS = (signal.SIGINT, signal.SIGTERM)


def _hold_interrupts(held: list[int]) -> dict[int, object] | None:
    """Record SIGINT and SIGTERM in ``held`` instead of acting on them; return the handlers they replace.

    None off the main thread, where Python runs no signal handler and nothing is held.
    """
    if threading.current_thread() is not threading.main_thread():
        return None
    return {sig: signal.signal(sig, lambda signum, _frame: held.append(signum)) for sig in _INTERRUPTS}


def _release_interrupts(previous: dict[int, object] | None, held: list[int]) -> None:
    """Put the handlers back, then deliver the signals that came meanwhile (a Ctrl-C raises KeyboardInterrupt)."""
    if previous is None:
        return
    for sig, handler in previous.items():
        signal.signal(sig, handler)  # type: ignore[arg-type]
    for sig in dict.fromkeys(held):
        signal.raise_signal(sig)


def _stop(proc: subprocess.Popen[str]) -> None:
    """Kill the compiler's process group and reap it, without reading pipes a straggler may hold open."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except OSError:
        proc.kill()  # the group is gone already
    proc.wait()
    for pipe in (proc.stdout, proc.stderr):
        if pipe is not None:
            pipe.close()


_ESCAPES = re.compile(r"\x1b\[[0-?]*[ -/]*[@-~]|\x1b\][^\x07\x1b]*(?:\x07|\x1b\\)?|[\x00-\x08\x0b-\x1f\x7f-\x9f]")


def _one_line(text: str) -> str:
    """The compiler's output as one printable line: terminal escapes and control characters removed, last 500."""
    lines = [line.strip() for line in _ESCAPES.sub("", text.replace("\r", "\n")).splitlines()]
    return " | ".join(line for line in lines if line)[-500:] or "(no message)"
