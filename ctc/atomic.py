"""Files written so that a crash never leaves one half-written, and durable renames.

:func:`write_atomic` and :func:`open_atomic` write to a temporary file in the target's
folder, flush it to disk (``fsync``) and rename it over the target (``os.replace``,
atomic on POSIX and Windows): a reader sees the old file or the complete new one, and a
failure (disk full, Ctrl-C) leaves the old one and no temporary file. :func:`exchange`
swaps two folders in one call where Linux allows it.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO


def current_umask() -> int:
    """The process's file-creation mask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def open_atomic(path: str | os.PathLike, mode: str = "w", *, encoding: str | None = "utf-8") -> Iterator[IO]:
    """Open a temporary file that replaces ``path`` when the block ends without an error.

    Use it for data written in pieces (a long record): ``with open_atomic(p) as f: f.write(...)``.

    Args:
        path: the file to write; its folder must exist.
        mode: ``"w"`` (text) or ``"wb"`` (bytes).
        encoding: text encoding (text mode only).

    Raises:
        OSError: the folder is missing or not writable, or a write fails; the target is as it
            was and no temporary file is left (as for any exception raised in the block).
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"open_atomic: expected mode 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp makes 0600; a result file is as readable as any other
        text = mode == "w"
        with os.fdopen(fd, mode, encoding=encoding if text else None, newline="" if text else None) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


def write_atomic(path: str | os.PathLike, data: bytes | str, *, encoding: str = "utf-8") -> Path:
    """Write ``data`` to ``path`` so that the file is either the old one or the complete new one.

    Args:
        path: the file to write; its folder must exist.
        data: the content; ``str`` is encoded with ``encoding``.
        encoding: text encoding for ``str`` data.

    Returns:
        the path written.

    Raises:
        OSError: the folder is missing or not writable (no temporary file is left).
    """
    raw = data.encode(encoding) if isinstance(data, str) else bytes(data)
    with open_atomic(path, "wb") as f:
        f.write(raw)
    return Path(path)


def fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (POSIX; a no-op where folders cannot be opened)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def fsync_file(path: Path) -> None:
    """Flush a written file to disk."""
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    at_fdcwd, rename_exchange = -100, 2
    return renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0
