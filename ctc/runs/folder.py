"""Writing a run's results safely: atomic files and an output folder replaced as a whole.

:func:`write_atomic` writes one file so that a crash never leaves it half-written:
the data go to a temporary file in the same folder, are flushed to disk
(``fsync``), and the temporary file is renamed over the target (``os.replace``,
atomic on POSIX and Windows).

:class:`RunDir` is the output folder of one ctc run. Its design:

- **Staging.** Files are written into a private sibling folder
  ``.<name>.ctc-staging-XXXX`` next to the target (same filesystem, so renames
  are atomic). Nothing appears in the target before :meth:`RunDir.commit`.
  Libraries that write files themselves (``fig.savefig``) get a staging path
  from :meth:`RunDir.path_for`; a file they leave half-written is in staging,
  never in the target, and a name asked for but never written is recorded as
  ``missing`` in the manifest.
- **Manifest.** ctc marks its folders with ``.ctc-run.json``: the format version,
  ctc's version, the status (:data:`FolderStatus`: how the run ended, ``"completed"``,
  ``"diverged"`` or ``"interrupted"``, or ``"failed"``), the UTC time, the sorted list of the run's files
  (relative POSIX paths, the manifest excluded), the missing names and any extra
  facts given to ``commit``. A file in the target that the manifest does not list
  is *foreign*.
- **Refusal.** A target that holds foreign files is refused with
  :class:`~ctc.exceptions.OutputDirError` (naming the folder and a few of the
  files), when the ``RunDir`` is made (before a long run) and again at commit,
  unless ``force=True``.
- **Commit.** The manifest is written into staging last, every staged file is
  fsynced, then staging is swapped in: over a missing or empty target by one
  ``rename``; over a previous ctc run by an atomic exchange of the two folders
  (Linux ``renameat2(RENAME_EXCHANGE)``), after which the old run is deleted.
  Where the exchange is not available the swap takes two renames (target to
  ``.<name>.ctc-old-XXXX``, staging to target): a crash between them leaves no
  target but both complete runs as hidden siblings, never a mix of two runs.
  Because the folder itself is replaced, a shell whose working directory is
  inside it keeps seeing the old (deleted) folder until it ``cd``-s again.
- **Force.** With ``force=True`` foreign files are kept, not deleted: the old
  manifest is removed first, then the old run's files, then the new files are
  moved in one by one and the manifest comes last. A crash in between leaves a
  folder without a manifest (so it does not claim to be a complete run); a
  foreign file with the name of a new file is overwritten.
- **Partial results.** ``commit(status="diverged", time=1.2)`` commits whatever
  was written so far. Used as a context manager, a ``RunDir`` commits with
  status ``"completed"`` on normal exit, and on an exception commits what it has
  with status ``"failed"`` (``"interrupted"`` for Ctrl-C) and the error text,
  then lets the exception propagate; :meth:`RunDir.abort` drops the staging
  folder instead and leaves the target untouched.

Stale staging folders of a crashed process are left for the user to inspect; ctc
never deletes a folder it did not make in this process. Two processes writing
the same target at once are not coordinated: the last commit wins.
"""

from __future__ import annotations

import contextlib
import ctypes
import datetime as dt
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path, PurePosixPath
from typing import Any, Literal, get_args

from ctc.engines.contract import RunStatus
from ctc.exceptions import OutputDirError

#: The manifest file that marks a folder as a ctc run.
MANIFEST = ".ctc-run.json"
#: Version of the manifest format.
MANIFEST_FORMAT = 1
_SHOW = 5  # foreign files named in a message

#: The status of a run folder: how its run ended (:data:`~ctc.engines.contract.RunStatus`), or
#: ``"failed"`` when an error stopped the writing (``with RunDir(...)`` around code that raised).
FolderStatus = Literal[RunStatus, "failed"]
FOLDER_STATUSES: tuple[FolderStatus, ...] = get_args(FolderStatus)


def folder_status(status: str) -> FolderStatus:
    """``status`` as a :data:`FolderStatus` (a run's status is one).

    Raises:
        OutputDirError: ``status`` is none of :data:`FOLDER_STATUSES`.
    """
    for known in FOLDER_STATUSES:
        if status == known:
            return known
    raise OutputDirError(f"invalid run folder status {status!r}: expected one of {', '.join(FOLDER_STATUSES)}")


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
    path = Path(path)
    raw = data.encode(encoding) if isinstance(data, str) else bytes(data)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; a result file is as readable as any other
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)
    return path


def _umask() -> int:
    """The process's file-creation mask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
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


def _exchange(a: Path, b: Path) -> bool:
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


def _files_under(folder: Path) -> set[str]:
    """Relative POSIX paths of all files and empty folders under ``folder``."""
    found: set[str] = set()
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        found.update((rel / f).as_posix() for f in files)
        found.update((rel / d).as_posix() + "/" for d in dirs if not any(os.scandir(Path(root) / d)))
    return found


def read_manifest(folder: str | os.PathLike) -> dict[str, Any] | None:
    """The manifest of a ctc run folder, or None if there is none or it is not a valid one."""
    try:
        manifest = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, list) or not all(isinstance(f, str) for f in files):
        return None
    return manifest


def adopt_file(folder: str | os.PathLike, name: str) -> None:
    """Record ``name`` (already written in a committed ctc run folder) in that run's manifest.

    Used for files added to a finished run (``ctc view RUN --html RUN/animation.html``), so
    the folder stays a ctc run and the next run there replaces that file too.

    Raises:
        OutputDirError: ``folder`` is not a ctc run folder.
    """
    manifest = read_manifest(folder)
    if manifest is None:
        raise OutputDirError(f"{folder} is not a ctc run folder (no valid {MANIFEST})")
    rel = _check_name(name)
    manifest["files"] = sorted({*manifest["files"], rel})
    write_atomic(Path(folder) / MANIFEST, json.dumps(manifest, indent=2, default=str) + "\n")


def foreign_files(folder: str | os.PathLike) -> list[str]:
    """Files (and empty folders, with a trailing ``/``) in ``folder`` that no ctc manifest lists, sorted."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    manifest = read_manifest(folder)
    ours = {MANIFEST, *manifest["files"]} if manifest else set()
    return sorted(_files_under(folder) - ours)


def _check_name(name: str) -> str:
    rel = PurePosixPath(name)
    if not name or rel.is_absolute() or ".." in rel.parts or "\\" in name or rel.as_posix() in (".", MANIFEST):
        raise OutputDirError(f"invalid output file name {name!r}: expected a relative path inside the run folder")
    return rel.as_posix()


class RunDir:
    """The output folder of one ctc run, committed as a whole (see the module docstring).

    Args:
        path: the output folder; made (with its parents) if missing.
        force: accept a folder that holds files ctc did not write (they are kept).

    Raises:
        OutputDirError: ``path`` is a file, cannot be made, or holds foreign files
            and ``force`` is False.
    """

    def __init__(self, path: str | os.PathLike, *, force: bool = False) -> None:
        self.path = Path(path).expanduser().resolve()
        self.force = force
        self.committed = False
        self._wanted: set[str] = set()
        if self.path.exists() and not self.path.is_dir():
            raise OutputDirError(f"output folder {self.path} is a file, not a folder")
        self._refuse_foreign()
        self._made = not self.path.exists()  # abort() removes a folder it made, so bad input leaves nothing
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self.staging = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}.ctc-staging-"))
            self.staging.chmod(0o777 & ~_umask())  # it becomes the run folder: not mkdtemp's 0700
        except OSError as err:
            raise OutputDirError(f"cannot make output folder {self.path}: {err.strerror}") from err

    def _refuse_foreign(self, staging_note: str = "") -> list[str]:
        foreign = foreign_files(self.path)
        if foreign and not self.force:
            shown = ", ".join(foreign[:_SHOW]) + (f" (and {len(foreign) - _SHOW} more)" if len(foreign) > _SHOW else "")
            raise OutputDirError(
                f"output folder {self.path} holds files ctc did not write: {shown}; "
                f"choose another folder or use force (--force) to write beside them{staging_note}"
            )
        return foreign

    # ------------------------------------------------------------ adding files

    def path_for(self, name: str) -> Path:
        """Staging path for a file that a library writes itself (``fig.savefig(run.path_for("q.png"))``).

        The file lands in the run folder at commit; if it is never written, the
        manifest lists it under ``missing``.
        """
        self._open()
        rel = _check_name(name)
        self._wanted.add(rel)
        target = self.staging / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def write_bytes(self, name: str, data: bytes) -> Path:
        """Write a file of the run (atomically, in staging); returns its staging path."""
        return write_atomic(self.path_for(name), data)

    def write_text(self, name: str, text: str, *, encoding: str = "utf-8") -> Path:
        """Write a text file of the run (atomically, in staging); returns its staging path."""
        return write_atomic(self.path_for(name), text, encoding=encoding)

    def _open(self) -> None:
        if self.committed:
            raise OutputDirError(f"output folder {self.path}: the run is already committed or aborted")

    # ------------------------------------------------------------ commit

    def commit(self, status: FolderStatus = "completed", **info: Any) -> Path:
        """Put the run in place as a whole, partial or not.

        Args:
            status: how the run ended: ``"completed"``, ``"diverged"``, ``"interrupted"`` or ``"failed"``.
            **info: extra facts recorded in the manifest (values that JSON cannot hold are
                written as ``str(value)``); the manifest's own keys are refused.

        Returns:
            the run folder.

        Raises:
            OutputDirError: an unknown status, or foreign files appeared in the target meanwhile
                (without force); the staged run is kept and its folder named in the message.
        """
        self._open()
        status = folder_status(status)
        from ctc.version import __version__

        clash = sorted(set(info) & {"ctc_run", "ctc_version", "status", "created_utc", "files", "missing"})
        if clash:
            raise OutputDirError(f"commit(): {', '.join(clash)} are manifest keys, not extra facts")
        _remove_empty_dirs(self.staging)
        files = sorted(f for f in _files_under(self.staging) if not f.endswith("/"))
        manifest = {
            "ctc_run": MANIFEST_FORMAT,
            "ctc_version": __version__,
            "status": status,
            "created_utc": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
            "files": files,
            "missing": sorted(self._wanted - set(files)),
            **info,
        }
        for f in files:
            _fsync_file(self.staging / f)
        write_atomic(self.staging / MANIFEST, json.dumps(manifest, indent=2, default=str) + "\n")
        _fsync_dir(self.staging)
        foreign = self._refuse_foreign(f" (this run is kept in {self.staging})")
        if foreign:
            self._merge(files)
        else:
            self._swap()
        _fsync_dir(self.path.parent)
        self.committed = True
        return self.path

    def _swap(self) -> None:
        """Replace the target folder by staging (see the module docstring)."""
        if not self.path.exists() or not any(self.path.iterdir()):
            os.rename(self.staging, self.path)  # POSIX rename replaces an empty folder atomically
            return
        if _exchange(self.staging, self.path):
            shutil.rmtree(self.staging)
            return
        old = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}.ctc-old-"))
        os.rmdir(old)
        os.rename(self.path, old)
        try:
            os.rename(self.staging, self.path)
        except BaseException:
            os.rename(old, self.path)
            raise
        shutil.rmtree(old)

    def _merge(self, files: list[str]) -> None:
        """Forced commit beside foreign files: old manifest, old files, new files, new manifest."""
        old = read_manifest(self.path)
        with contextlib.suppress(FileNotFoundError):
            (self.path / MANIFEST).unlink()
        for f in old["files"] if old else []:
            with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                (self.path / f).unlink()
            for parent in (self.path / f).parents:  # folders the old run made, once empty
                if parent == self.path:
                    break
                with contextlib.suppress(OSError):
                    parent.rmdir()
        for f in files:
            (self.path / f).parent.mkdir(parents=True, exist_ok=True)
            os.replace(self.staging / f, self.path / f)
        os.replace(self.staging / MANIFEST, self.path / MANIFEST)
        shutil.rmtree(self.staging)

    def abort(self) -> None:
        """Drop the staged files; the target folder stays as it was (not there, if this ``RunDir`` made it)."""
        if not self.committed:
            shutil.rmtree(self.staging, ignore_errors=True)
            if self._made:
                with contextlib.suppress(OSError):  # only if still empty
                    self.path.rmdir()
            self.committed = True

    def __enter__(self) -> RunDir:
        return self

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None, tb: object) -> None:
        if self.committed:
            return
        if err is None:
            self.commit()
        else:
            status: FolderStatus = "interrupted" if isinstance(err, KeyboardInterrupt) else "failed"
            self.commit(status, error=f"{type(err).__name__}: {err}")


def _remove_empty_dirs(folder: Path) -> None:
    """Remove empty folders under ``folder`` (left by ``path_for`` names never written)."""
    for root, _dirs, _files in os.walk(folder, topdown=False):
        if Path(root) != folder:
            with contextlib.suppress(OSError):
                os.rmdir(root)


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())
