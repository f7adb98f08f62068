"""The cache of compiled models on disk: where it is, what it holds, and how large it may grow.

The folder is ``$CTC_CACHE/generated`` (else ``~/.cache/ctc/generated``; both made with mode 0o700 and
checked private before use: :mod:`ctc.engines.dynamics_writer.trust`). An entry is one model's library
``ctc_dynamics_<key>.so`` and its integrity record ``ctc_dynamics_<key>.json`` (key, size, SHA-256 and
what was built: robot, nq, nv, lines of C, build time); builds in progress are ``.build-*`` folders.

Size cap: ``CTC_CACHE_MAX_BYTES`` (a number of bytes, or with a binary suffix: ``500M``, ``2G``; default
:data:`DEFAULT_MAX_BYTES`, 256 MiB, room for thousands of small models and a hundred 30-joint ones).
After each build the least recently used entries are removed until the cache fits (each load from the
disk marks its entry used: the record's modification time), the entry just built always kept; a
``.build-*`` folder older than :data:`STALE_BUILD_S` (a build killed outright) goes too. ``ctc cache``
lists the entries, sums their size and clears them (:func:`entries`, :func:`clear`).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ctc.engines.dynamics_writer.trust import untrusted
from ctc.exceptions import InvalidConfig

__all__ = [
    "BUILD_PREFIX",
    "DEFAULT_MAX_BYTES",
    "MAX_BYTES_VARIABLE",
    "STALE_BUILD_S",
    "Entry",
    "cache_folder",
    "cache_root",
    "clear",
    "entries",
    "evict",
    "library_path",
    "max_bytes",
    "record_path",
    "total_bytes",
    "untrusted_folder",
]

#: The size cap where ``CTC_CACHE_MAX_BYTES`` is not set [bytes].
DEFAULT_MAX_BYTES = 256 * 2**20
#: The environment variable of the size cap.
MAX_BYTES_VARIABLE = "CTC_CACHE_MAX_BYTES"
#: The name of a build's temporary folder begins so.
BUILD_PREFIX = ".build-"
#: A build folder older than this [s] belongs to a build that was killed (a live one ends within its timeout).
STALE_BUILD_S = 24 * 3600.0

_NAME = re.compile(r"ctc_dynamics_([0-9a-f]{32})\.(so|json)")
_UNITS = {"": 1, "K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}


def cache_root() -> Path:
    """The cache's root: ``$CTC_CACHE``, else ``~/.cache/ctc``."""
    return Path(os.environ.get("CTC_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "ctc"))


def cache_folder() -> Path:
    """Where compiled models are kept: ``$CTC_CACHE/generated`` or ``~/.cache/ctc/generated``."""
    return cache_root() / "generated"


def library_path(folder: Path, key: str) -> Path:
    """The library of the model of ``key``."""
    return folder / f"ctc_dynamics_{key}.so"


def record_path(library: Path) -> Path:
    """The integrity record beside a library."""
    return library.with_suffix(".json")


def untrusted_folder() -> str | None:
    """Why engine "generated" will not use the cache (its root or folder is not private); None: it will.

    Looks only (a missing folder is fine: it is made private when first needed).
    """
    for path in (cache_root(), cache_folder()):
        try:
            st = path.stat()
        except FileNotFoundError:
            return None
        except OSError as err:
            return f"{path} cannot be read ({err.strerror or err})"
        why = "not a directory" if not stat.S_ISDIR(st.st_mode) else untrusted(st)
        if why:
            return f"{path} is {why}: engine 'generated' neither loads nor builds there"
    return None


def max_bytes() -> int:
    """The cache's size cap [bytes]: ``$CTC_CACHE_MAX_BYTES`` (``123``, ``500M``, ``2G``, ``1.5GiB``), else 256 MiB.

    Raises:
        InvalidConfig: a value that is not a size ≥ 0 (named).
    """
    text = os.environ.get(MAX_BYTES_VARIABLE, "").strip()
    if not text:
        return DEFAULT_MAX_BYTES
    match = re.fullmatch(r"(\d+(?:\.\d*)?)\s*([KMGT]?)(?:i?B)?", text, flags=re.IGNORECASE)
    if match is None:
        raise InvalidConfig(MAX_BYTES_VARIABLE, f"expected a size in bytes such as 268435456, 500M or 2G, got {text!r}")
    return int(float(match[1]) * _UNITS[match[2].upper()])


@dataclass(frozen=True)
class Entry:
    """One compiled model in the cache.

    Attributes:
        key: the model's key (:func:`ctc.engines.dynamics_writer.library.model_key`).
        files: its library and record (those present).
        size: their bytes together.
        last_used: when it was last built or loaded [s since the epoch].
        facts: its record's facts (robot, nq, nv, source_lines, build_s ...); empty without a readable record.
    """

    key: str
    files: tuple[Path, ...]
    size: int
    last_used: float
    facts: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The entry as JSON data (``ctc cache list --json``)."""
        names = [p.name for p in self.files]
        return {"key": self.key, "files": names, "bytes": self.size, "last_used": self.last_used, **self.facts}


def _facts(record: Path) -> dict[str, Any]:
    try:
        with open(record, "rb") as f:
            facts = json.loads(f.read(4096))
    except (OSError, ValueError):
        return {}
    keep = ("robot", "nq", "nv", "source_lines", "build_s")
    return {k: facts[k] for k in keep if isinstance(facts, dict) and k in facts}


def entries(folder: Path | None = None) -> list[Entry]:
    """The cache's entries, least recently used first (regular files of ctc's names only; links are ignored)."""
    folder = cache_folder() if folder is None else folder
    found: dict[str, list[tuple[Path, os.stat_result]]] = {}
    try:
        names = sorted(os.listdir(folder))
    except OSError:
        return []
    for name in names:
        match = _NAME.fullmatch(name)
        path = folder / name
        if match is None:
            continue
        try:
            st = path.lstat()
        except FileNotFoundError:
            continue  # removed meanwhile by another process
        if stat.S_ISREG(st.st_mode):
            found.setdefault(match[1], []).append((path, st))
    out = []
    for key, files in found.items():
        record = next((p for p, _ in files if p.suffix == ".json"), None)
        used = max(st.st_mtime for _, st in files)
        facts = _facts(record) if record else {}
        out.append(Entry(key, tuple(p for p, _ in files), sum(st.st_size for _, st in files), used, facts))
    return sorted(out, key=lambda e: (e.last_used, e.key))


def total_bytes(folder: Path | None = None) -> int:
    """The bytes of the cache's entries."""
    return sum(e.size for e in entries(folder))


def _remove(entry: Entry) -> None:
    for path in sorted(entry.files, key=lambda p: p.suffix != ".so"):  # the library first, then its record
        try:
            path.unlink()
        except FileNotFoundError:
            pass  # another process removed it meanwhile


def _stale_builds(folder: Path, now: float) -> list[Path]:
    try:
        names = os.listdir(folder)
    except OSError:
        return []
    out = []
    for name in names:
        path = folder / name
        try:
            st = path.lstat()
        except FileNotFoundError:
            continue  # a build that just ended
        if name.startswith(BUILD_PREFIX) and stat.S_ISDIR(st.st_mode) and now - st.st_mtime > STALE_BUILD_S:
            out.append(path)
    return out


def evict(folder: Path, keep: str, cap: int) -> list[Entry]:
    """Remove the least recently used entries until the cache is at most ``cap`` bytes; the removed ones.

    The entry of ``keep`` stays whatever its size; stale build folders go (:data:`STALE_BUILD_S`).
    """
    for path in _stale_builds(folder, time.time()):
        shutil.rmtree(path, ignore_errors=True)
    present = entries(folder)
    total = sum(e.size for e in present)
    removed = []
    for entry in present:
        if total <= cap:
            break
        if entry.key == keep:
            continue
        _remove(entry)
        total -= entry.size
        removed.append(entry)
    return removed


def clear(folder: Path | None = None) -> list[Entry]:
    """Remove every entry and every build folder left by a build that was killed; the entries removed.

    Only files of ctc's names are removed (never a link's target, never another file of the folder);
    a build folder younger than :data:`STALE_BUILD_S` may be a build in progress and stays.
    """
    folder = cache_folder() if folder is None else folder
    present = entries(folder)
    for entry in present:
        _remove(entry)
    for path in _stale_builds(folder, time.time()):
        shutil.rmtree(path, ignore_errors=True)
    return present
