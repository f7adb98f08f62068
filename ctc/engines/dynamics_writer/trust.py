"""What ctc agrees to load from the cache: private folders, the user's own files, the bytes it built.

A compiled model is native code that runs as the user running ctc, so nothing reaches
:class:`ctypes.CDLL` unless:

1. its folder and the cache's root (``$CTC_CACHE`` or ``~/.cache/ctc``) are directories owned by this
   user and not writable by group or others (:func:`private_folder`; the folders above the root are
   trusted, as your home is);
2. the library and its integrity record (``ctc_dynamics_<key>.json``: the key, the library's size and
   SHA-256, written when ctc built it) are regular files, not links, owned by this user and not
   writable by group or others;
3. the library's bytes, read once through one open file, have the record's key, size and SHA-256, and
   are an ELF shared object whose loadable segments lie inside the file (:func:`elf_problem`: a
   truncated library would be mapped past its end and kill the process with SIGBUS);
4. after loading, the file loaded under that name is the one checked (same device and inode), and it
   has the functions its record lists: all of :data:`SYMBOLS` always, ``ctc_forward_lanes``
   (:data:`LANES_SYMBOL`) when its C had it (the writer adds it to files of at most
   :data:`~ctc.engines.dynamics_writer.writer.LANES_MAX_LINES` lines; ctc writes the list when it builds
   the library: a record without one, or listing other functions, is none of ctc's).

A folder or file that fails 1 or 2 raises :class:`~ctc.exceptions.KernelUnavailable` (never loaded,
never built over); a library that fails 3 or 4 raises :class:`~ctc.exceptions.CacheEntryDamaged`,
which the caller answers by building it again, once.
"""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import stat
import struct
from dataclasses import dataclass
from pathlib import Path

from ctc.engines.dynamics_writer.lanes import LANES_FUNCTION
from ctc.exceptions import CacheEntryDamaged, KernelUnavailable

__all__ = [
    "LANES_SYMBOL",
    "MAX_LIBRARY_BYTES",
    "MAX_RECORD_BYTES",
    "SYMBOLS",
    "Loaded",
    "elf_problem",
    "load_checked",
    "private_folder",
    "read_checked",
    "read_library",
    "untrusted",
    "write_record",
]

#: The functions every library must have: τ = RNEA(q, v, a) and q̈ = FD(q, v, u), and both on the trig of q given.
SYMBOLS = ("ctc_rnea", "ctc_forward", "ctc_rnea_trig", "ctc_forward_trig")
#: The function a library has when its C had it: q̈ of LANES cases at once (lane-interleaved arrays).
LANES_SYMBOL = LANES_FUNCTION
#: The largest library ctc reads [bytes] (the 30-joint chain's is ~2 MiB); larger ones are damaged.
MAX_LIBRARY_BYTES = 64 * 2**20
#: The largest integrity record ctc reads [bytes].
MAX_RECORD_BYTES = 4096


@dataclass(frozen=True, eq=False)
class Loaded:
    """A checked library, loaded: the handle and its functions' addresses (``forward_lanes`` 0: it has none)."""

    library: ctypes.CDLL
    rnea: int
    forward: int
    forward_lanes: int
    rnea_trig: int
    forward_trig: int


def untrusted(st: os.stat_result) -> str | None:
    """Why a file or folder of this status cannot be trusted (another owner, writable by others); None: it can."""
    me = os.geteuid()
    if st.st_uid != me:
        return f"owned by another user (uid {st.st_uid}, not {me})"
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        return f"writable by group or others (mode {stat.S_IMODE(st.st_mode):#o})"
    return None


def _refuse(folder: Path, why: str) -> KernelUnavailable:
    return KernelUnavailable(
        f"generated dynamics: the cache folder {folder} is {why}: nothing there is loaded or built; "
        "chmod 700 it or set CTC_CACHE to a folder of your own"
    )


def private_folder(*folders: Path) -> Path:
    """The last of ``folders``, each checked private in turn (made with mode 0o700 where missing).

    Raises:
        KernelUnavailable: one cannot be made, is no directory, or fails :func:`untrusted` (named).
    """
    for path in folders:
        try:
            if not path.exists():
                path.mkdir(mode=0o700, parents=True, exist_ok=True)
            st = path.stat()
        except OSError as err:
            raise KernelUnavailable(
                f"generated dynamics: cannot make the cache folder {path} ({err.strerror or err}); "
                "set CTC_CACHE to a writable folder"
            ) from err
        if not stat.S_ISDIR(st.st_mode):
            raise _refuse(path, "not a directory")
        why = untrusted(st)
        if why:
            raise _refuse(path, why)
    return folders[-1]


def _read_own(path: Path, limit: int) -> tuple[bytes, os.stat_result]:
    """The bytes of a regular file of this user's (no link), read through one descriptor, and its status.

    Raises:
        KernelUnavailable: another owner or writable by others.
        CacheEntryDamaged: missing, a link, not a regular file, larger than ``limit``, unreadable.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as err:
        raise CacheEntryDamaged(f"{path.name}: cannot be opened ({err.strerror or err})", path=str(path)) from err
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise CacheEntryDamaged(f"{path.name}: not a regular file", path=str(path))
        why = untrusted(st)
        if why:
            raise KernelUnavailable(f"generated dynamics: {path} is {why}: not loaded; remove it (ctc cache clear)")
        if st.st_size > limit:
            raise CacheEntryDamaged(f"{path.name}: {st.st_size} bytes, more than {limit}", path=str(path))
        chunks, left = [], st.st_size + 1
        while left > 0 and (chunk := os.read(fd, min(left, 2**20))):
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks), st
    finally:
        os.close(fd)


def write_record(record: Path, key: str, data: bytes, functions: tuple[str, ...], facts: dict[str, object]) -> None:
    """Write the integrity record of a library's bytes ``data`` and ``functions`` (mode 0o600; ``facts``: listing)."""
    body = {
        "key": key, "size": len(data), "sha256": hashlib.sha256(data).hexdigest(), "functions": list(functions),
        **facts,
    }  # fmt: skip
    fd = os.open(record, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, 0o600)
    with os.fdopen(fd, "w") as out:
        json.dump(body, out)


def read_library(library: Path) -> tuple[bytes, os.stat_result]:
    """A library's bytes and status, read through one descriptor: a regular file of this user's, a whole ELF library.

    Raises:
        KernelUnavailable: another user's file or one writable by others.
        CacheEntryDamaged: missing, a link, too large, or not a whole ELF shared library (:func:`elf_problem`).
    """
    data, st = _read_own(library, MAX_LIBRARY_BYTES)
    problem = elf_problem(data)
    if problem:
        raise CacheEntryDamaged(f"{library.name}: {problem}", path=str(library))
    return data, st


def read_checked(library: Path, record: Path, key: str) -> tuple[bytes, os.stat_result, tuple[str, ...]]:
    """A cached library's bytes, status and functions, checked against its record (module docstring, rules 2–4).

    Raises:
        KernelUnavailable: the library or the record is another user's or writable by others.
        CacheEntryDamaged: no record, or one that does not describe these bytes or lists no valid functions; a
            library ctc cannot map.
    """
    data, st = read_library(library)
    text, _ = _read_own(record, MAX_RECORD_BYTES)
    try:
        facts = json.loads(text)
        want = (facts["key"], int(facts["size"]), facts["sha256"])
        functions = tuple(facts["functions"])
    except (ValueError, TypeError, KeyError) as err:
        raise CacheEntryDamaged(f"{record.name}: not an integrity record", path=str(record)) from err
    if functions not in (SYMBOLS, (*SYMBOLS, LANES_SYMBOL)):
        raise CacheEntryDamaged(f"{record.name}: lists the functions {functions!r}, not ctc's", path=str(record))
    if want != (key, len(data), hashlib.sha256(data).hexdigest()):
        raise CacheEntryDamaged(
            f"{library.name}: {len(data)} bytes that are not the ones its record describes", path=str(library)
        )
    return data, st, functions


def load_checked(library: Path, st: os.stat_result, functions: tuple[str, ...] = SYMBOLS) -> Loaded:
    """Load a library whose bytes were checked (status ``st``), then check it is that file and has ``functions``.

    ``functions`` are the ones its C had (its record's): :data:`SYMBOLS`, and :data:`LANES_SYMBOL` when written.

    Raises:
        CacheEntryDamaged: the loader refuses it, the file changed meanwhile, or a function is missing.
    """
    try:
        lib = ctypes.CDLL(str(library))
        now = os.stat(library)
    except OSError as err:
        raise CacheEntryDamaged(f"{library.name}: the loader refuses it ({err})", path=str(library)) from err
    if (now.st_dev, now.st_ino) != (st.st_dev, st.st_ino):
        raise CacheEntryDamaged(f"{library.name}: replaced while it was loaded", path=str(library))
    wanted = tuple(dict.fromkeys((*SYMBOLS, *functions)))
    missing = [name for name in wanted if not hasattr(lib, name)]
    if missing:
        raise CacheEntryDamaged(f"{library.name}: has no function {', '.join(missing)}", path=str(library))
    rnea, forward, rnea_trig, forward_trig, lanes = (
        int(ctypes.cast(getattr(lib, name), ctypes.c_void_p).value or 0) if name in wanted else 0
        for name in (*SYMBOLS, LANES_SYMBOL)
    )
    return Loaded(lib, rnea, forward, lanes, rnea_trig, forward_trig)


#: ELF header fields by class (1: 32-bit, 2: 64-bit): (e_phoff format and offset, e_phentsize offset,
#: e_phnum offset, program header's p_offset / p_filesz formats and offsets, its least size).
_ELF = {
    1: ("I", 28, 42, 44, ("I", 4), ("I", 16), 32),
    2: ("Q", 32, 54, 56, ("Q", 8), ("Q", 32), 56),
}
_ET_DYN, _PT_LOAD = 3, 1


def elf_problem(data: bytes) -> str | None:
    """Why ``data`` is not a whole ELF shared object (no header, other type, a segment past the end); None: it is.

    The dynamic loader maps each loadable segment's bytes [p_offset, p_offset + p_filesz) of the file:
    bytes that are not there would be read as a SIGBUS, so every such range must lie inside ``data``.
    """
    if len(data) < 64 or data[:4] != b"\x7fELF" or data[4] not in _ELF or data[5] not in (1, 2):
        return "not an ELF shared library (empty, text, or another format)"
    end = "<" if data[5] == 1 else ">"
    phoff_fmt, phoff_at, entsize_at, num_at, (off_fmt, off_at), (size_fmt, size_at), least = _ELF[data[4]]
    (e_type,) = struct.unpack_from(end + "H", data, 16)
    if e_type != _ET_DYN:
        return f"an ELF file of type {e_type}, not a shared library"
    (phoff,) = struct.unpack_from(end + phoff_fmt, data, phoff_at)
    (entsize,) = struct.unpack_from(end + "H", data, entsize_at)
    (count,) = struct.unpack_from(end + "H", data, num_at)
    if count == 0 or entsize < least or phoff + count * entsize > len(data):
        return "truncated (its program headers are not all in the file)"
    for k in range(count):
        at = phoff + k * entsize
        (p_type,) = struct.unpack_from(end + "I", data, at)
        (p_offset,) = struct.unpack_from(end + off_fmt, data, at + off_at)
        (p_filesz,) = struct.unpack_from(end + size_fmt, data, at + size_at)
        if p_type == _PT_LOAD and p_offset + p_filesz > len(data):
            return f"truncated ({len(data)} bytes; a loadable segment ends at byte {p_offset + p_filesz})"
    return None
