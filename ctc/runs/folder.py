"""The output folder of a ctc run, replaced as a whole.

:class:`RunDir` is the output folder of one ctc run. Its design:

- **Staging.** Files are written (atomically, :mod:`ctc.atomic`) into a private
  sibling folder ``.<name>.ctc-staging-XXXX`` next to the target (same filesystem, so
  renames are atomic). Nothing appears in the target before :meth:`RunDir.commit`.
  Libraries that write files themselves (``fig.savefig``) get a staging path
  from :meth:`RunDir.path_for`; a file they leave half-written is in staging,
  never in the target, and a name asked for but never written is recorded as
  ``missing`` in the manifest.
- **Manifest.** ctc marks its folders with ``.ctc-run.json``: the format version,
  ctc's version, the status (:data:`FolderStatus`: how the run ended, ``"completed"``,
  ``"diverged"`` or ``"interrupted"``, or ``"failed"``), the UTC time, the sorted list of the run's files
  (relative POSIX paths, the manifest excluded), the missing names and any extra
  facts given to ``commit``, as strict JSON. A manifest is valid only when every name it
  lists is a plain relative path inside the folder (no ``..``, no absolute path, no
  backslash): a tampered one makes the whole folder foreign. A file in the target that a
  valid manifest does not list is *foreign*; so is a symbolic link (never followed) and a
  folder that cannot be read.
- **Refusal.** The filesystem root is refused; a target that holds foreign files is refused
  with :class:`~ctc.exceptions.OutputDirError` (naming the folder and a few of the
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
  Deleting the old run is the last step: if it fails, or if a file that is not
  the old run's appeared in the target during the commit, the old folder is
  left as a hidden sibling and :attr:`RunDir.warnings` says where; the new run
  is in place all the same.
- **Force.** With ``force=True`` foreign files are kept, not deleted, and the
  folder itself stays (a shell inside it stays inside it): the old manifest, the
  old run's files and any foreign file with the name of a new file are moved
  (renamed) into a hidden sibling ``.<name>.ctc-old-XXXX``, the new files are
  moved in, the new manifest comes last, and the sibling is deleted. An error at
  any step moves everything back, so the folder holds the old run or the new one,
  never a mix; a crash midway leaves a folder without a manifest (it does not
  claim to be a run) and the old files in the sibling. Names are only followed
  through real folders, never through a symbolic link; a foreign folder or link
  where the run has a file (or the reverse) is refused before anything moves.
- **Partial results.** ``commit(status="diverged", time=1.2)`` commits whatever
  was written so far. Used as a context manager, a ``RunDir`` commits with
  status ``"completed"`` on normal exit, and on an exception commits what it has
  with status ``"failed"`` (``"interrupted"`` for Ctrl-C) and the error text,
  then lets the exception propagate; :meth:`RunDir.abort` drops the staging
  folder instead and leaves the target untouched.

Stale staging folders of a crashed process are left for the user to inspect; ctc
never deletes a folder it did not make in this process, nor anything outside the
target. Two processes writing the same target at once are not coordinated: the
last commit wins.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import os
import shutil
import tempfile
from pathlib import Path, PurePosixPath
from typing import Any, Literal, get_args

from ctc.atomic import current_umask, exchange, fsync_dir, fsync_file, write_atomic
from ctc.exceptions import OutputDirError
from ctc.names import RunStatus
from ctc.runs import strict_json

__all__ = [
    "FOLDER_STATUSES",
    "MANIFEST",
    "MANIFEST_FORMAT",
    "FolderStatus",
    "RunDir",
    "adopt_file",
    "folder_status",
    "foreign_files",
    "read_manifest",
    "run_files",
    "valid_name",
    "write_atomic",
]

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


def valid_name(name: object) -> bool:
    """Whether ``name`` is a plain relative POSIX path inside a run folder (not the manifest itself).

    Refused: empty names, absolute paths, ``..`` parts, backslashes, NUL, and names that are not
    in their normal form (``./a``, ``a//b``, ``a/``), so that a name means one file inside the folder.
    """
    if not isinstance(name, str) or not name or "\\" in name or "\0" in name:
        return False
    rel = PurePosixPath(name)
    return not rel.is_absolute() and ".." not in rel.parts and rel.as_posix() == name and name not in (".", MANIFEST)


def _check_name(name: str) -> str:
    if not valid_name(name):
        raise OutputDirError(f"invalid output file name {name!r}: expected a relative path inside the run folder")
    return name


class _Scan:
    """What is under a folder: files, symbolic links and empty folders (relative POSIX paths).

    Empty folders get a trailing ``/``; so do folders that cannot be read (also in ``unreadable``).
    Symbolic links are entries of their own, never followed.
    """

    def __init__(self, folder: Path) -> None:
        self.entries: set[str] = set()
        self.unreadable: list[str] = []
        errors: list[OSError] = []
        for root, dirs, files in os.walk(folder, onerror=errors.append):
            rel = Path(root).relative_to(folder)
            self.entries.update((rel / f).as_posix() for f in files)
            for d in dirs:
                path, name = Path(root) / d, (rel / d).as_posix()
                if path.is_symlink():
                    self.entries.add(name)
                    continue
                try:
                    with os.scandir(path) as it:
                        empty = next(it, None) is None
                except OSError:
                    self.entries.add(name + "/")
                    self.unreadable.append(name + "/")
                    continue
                if empty:
                    self.entries.add(name + "/")
        top = [e for e in errors if e.filename is not None and Path(e.filename) == folder]
        if top:
            raise OutputDirError(f"cannot read output folder {folder}: {top[0].strerror}")


def read_manifest(folder: str | os.PathLike) -> dict[str, Any] | None:
    """The manifest of a ctc run folder, or None if there is none or it is not a valid one.

    Valid: a JSON object whose ``files`` is a list of names that :func:`valid_name` accepts.
    """
    try:
        manifest = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, list) or not all(valid_name(f) for f in files):
        return None
    return manifest


def run_files(folder: str | os.PathLike) -> set[str]:
    """The names of a ctc run folder's own files, the manifest included (empty: not a ctc run folder)."""
    manifest = read_manifest(folder)
    return {MANIFEST, *manifest["files"]} if manifest else set()


def adopt_file(folder: str | os.PathLike, name: str) -> None:
    """Record ``name`` (already written in a committed ctc run folder) in that run's manifest.

    Used for files added to a finished run (``ctc view RUN --html RUN/animation.html``), so
    the folder stays a ctc run and the next run there replaces that file too.

    Raises:
        OutputDirError: ``folder`` is not a ctc run folder, or ``name`` is not a plain name inside it.
    """
    rel = _check_name(name)
    manifest = read_manifest(folder)
    if manifest is None:
        raise OutputDirError(f"{folder} is not a ctc run folder (no valid {MANIFEST})")
    manifest["files"] = sorted({*manifest["files"], rel})
    write_atomic(Path(folder) / MANIFEST, strict_json.dumps(manifest, indent=2, default=str) + "\n")


def foreign_files(folder: str | os.PathLike) -> list[str]:
    """Entries in ``folder`` that no valid ctc manifest lists, sorted (see :class:`RunDir`).

    Files and symbolic links by their relative path; empty or unreadable folders with a trailing ``/``.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(_Scan(folder).entries - run_files(folder))


class RunDir:
    """The output folder of one ctc run, committed as a whole (see the module docstring).

    Args:
        path: the output folder; made (with its parents) if missing.
        force: accept a folder that holds files ctc did not write (they are kept).

    Attributes:
        path: the output folder (absolute, links resolved).
        staging: the private folder the files are written into before the commit.
        warnings: what the commit could not finish but did not need (the old run left where it could
            not be deleted), one sentence each.

    Raises:
        OutputDirError: ``path`` is empty, the filesystem root or a file, cannot be made or read, or
            holds foreign files and ``force`` is False.
    """

    def __init__(self, path: str | os.PathLike, *, force: bool = False) -> None:
        if not os.fspath(path):
            raise OutputDirError("output folder: the path is empty (give a folder, e.g. results)")
        self.path = Path(path).expanduser().resolve()
        self.force = force
        self.committed = False
        self.warnings: list[str] = []
        self._wanted: set[str] = set()
        if self.path.parent == self.path:
            raise OutputDirError(f"output folder {self.path} is the filesystem root: choose a folder inside it")
        if self.path.exists() and not self.path.is_dir():
            raise OutputDirError(f"output folder {self.path} is a file, not a folder")
        self._refuse_foreign()
        self._made = not self.path.exists()  # abort() removes a folder it made, so bad input leaves nothing
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            self.staging = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}.ctc-staging-"))
            self.staging.chmod(0o777 & ~current_umask())  # it becomes the run folder: not mkdtemp's 0700
        except OSError as err:
            raise OutputDirError(f"cannot make output folder {self.path}: {err.strerror}") from err

    def _refuse_foreign(self, staging_note: str = "") -> _Scan | None:
        """The scan of the target when it holds foreign files (None when it holds none or is missing)."""
        if not self.path.is_dir():
            return None
        scan = _Scan(self.path)
        foreign = sorted(scan.entries - run_files(self.path))
        if not foreign:
            return None
        if not self.force:
            shown = ", ".join(f + (" (cannot be read)" if f in scan.unreadable else "") for f in foreign[:_SHOW])
            more = f" (and {len(foreign) - _SHOW} more)" if len(foreign) > _SHOW else ""
            raise OutputDirError(
                f"output folder {self.path} holds files ctc did not write: {shown}{more}; "
                f"choose another folder or use force (--force) to write beside them{staging_note}"
            )
        return scan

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
                written as ``str(value)``, non-finite numbers as null); the manifest's own keys are refused.

        Returns:
            the run folder.

        Raises:
            OutputDirError: an unknown status, foreign files appeared in the target meanwhile
                (without force), or with force a foreign entry that cannot be kept (a folder where
                the run has a file, an unreadable folder); the staged run is kept and its folder
                named in the message.
            OSError: the filesystem failed before the swap; the target is as it was.
        """
        self._open()
        status = folder_status(status)
        from ctc.version import __version__

        clash = sorted(set(info) & {"ctc_run", "ctc_version", "status", "created_utc", "files", "missing"})
        if clash:
            raise OutputDirError(f"commit(): {', '.join(clash)} are manifest keys, not extra facts")
        _remove_empty_dirs(self.staging)
        files = sorted(f for f in _Scan(self.staging).entries if not f.endswith("/"))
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
            fsync_file(self.staging / f)
        note = f" (this run is kept in {self.staging})"
        scan = self._refuse_foreign(note)
        old_files = run_files(self.path)
        write_atomic(self.staging / MANIFEST, strict_json.dumps(manifest, indent=2, default=str) + "\n")
        fsync_dir(self.staging)
        if scan is None:
            self._swap(old_files)
        else:
            self._merge(scan, old_files, files, note)
            fsync_dir(self.path)
        fsync_dir(self.path.parent)
        self.committed = True
        return self.path

    def _merge(self, scan: _Scan, old_files: set[str], files: list[str], note: str) -> None:
        """Forced commit beside foreign files: moves that are undone on any error (see the module docstring)."""
        target, new = self.path, set(files)
        ours = {f for f in old_files if _reachable(target, f)}  # never through a link: a tampered name moves nothing
        self._refuse_clashes(scan.entries - old_files, new, note)
        backup = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.ctc-old-"))
        moves = _Moves()
        try:
            out_first = [MANIFEST] if MANIFEST in ours else []  # the folder stops claiming a whole run first
            out_first += sorted(ours - {MANIFEST}) + sorted(new - ours)
            for f in out_first:
                if os.path.lexists(target / f) and not (target / f).is_dir():
                    moves.move(target / f, backup / f)
            for f in [*files, MANIFEST]:
                moves.move(self.staging / f, target / f)
        except BaseException:
            moves.undo()
            shutil.rmtree(backup, ignore_errors=True)
            raise
        for f in ours - {MANIFEST}:  # folders the old run made, once empty
            for parent in (target / f).parents:
                if parent == target:
                    break
                with contextlib.suppress(OSError):
                    parent.rmdir()
        shutil.rmtree(self.staging, ignore_errors=True)
        try:
            shutil.rmtree(backup)
        except OSError as err:
            self.warnings.append(
                f"the previous run could not be deleted ({err.strerror or err}); it is left in {backup}"
            )

    def _refuse_clashes(self, foreign: set[str], new: set[str], note: str) -> None:
        """Refuse a forced commit whose files cannot go beside the foreign entries (before anything moves)."""
        new_dirs = {str(d) for f in new for d in PurePosixPath(f).parents if str(d) != "."}
        for entry in sorted(foreign):
            name = entry.rstrip("/")
            as_folder = name in new_dirs and not entry.endswith("/")  # a file or link where the run needs a folder
            under_file = any(str(d) in new for d in PurePosixPath(name).parents)
            if as_folder or under_file or (name in new and entry.endswith("/")):
                raise OutputDirError(f"cannot keep {self.path / name} beside the run's files of the same name{note}")
        for f in sorted(new):
            if not _reachable(self.path, f):
                raise OutputDirError(f"cannot write {self.path / f}: a folder on its way is a link or a file{note}")

    def _swap(self, expected_old: set[str]) -> None:
        """Replace the target folder by staging (see the module docstring), then delete the old run."""
        if not self.path.exists() or not any(self.path.iterdir()):
            os.rename(self.staging, self.path)  # POSIX rename replaces an empty folder atomically
            return
        if exchange(self.staging, self.path):
            old = self.staging
        else:
            old = Path(tempfile.mkdtemp(dir=self.path.parent, prefix=f".{self.path.name}.ctc-old-"))
            os.rmdir(old)
            os.rename(self.path, old)
            try:
                os.rename(self.staging, self.path)
            except BaseException:
                os.rename(old, self.path)
                raise
        self._delete_old_run(old, expected_old)

    def _delete_old_run(self, old: Path, expected: set[str]) -> None:
        """Delete the swapped-out folder; keep it (with a warning) if it holds more than ``expected``."""
        try:
            extra = sorted(_Scan(old).entries - expected - {MANIFEST})
            extra = [e for e in extra if not e.endswith("/") or not _holds_any(expected, e)]
            if extra:
                self.warnings.append(
                    f"{', '.join(extra[:_SHOW])} appeared in {self.path} while the run was committed; "
                    f"the previous content is kept in {old}"
                )
                return
            shutil.rmtree(old)
        except OSError as err:
            self.warnings.append(f"the previous run could not be deleted ({err.strerror or err}); it is left in {old}")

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

    def __exit__(self, kind: type[BaseException] | None, err: BaseException | None, _tb: object) -> None:
        if self.committed:
            return
        if err is None:
            self.commit()
        else:
            status: FolderStatus = "interrupted" if isinstance(err, KeyboardInterrupt) else "failed"
            self.commit(status, error=f"{type(err).__name__}: {err}")


def _holds_any(names: set[str], folder: str) -> bool:
    """Whether ``folder`` (with its trailing ``/``) is a parent of one of ``names``."""
    return any(n.startswith(folder) for n in names)


def _reachable(folder: Path, name: str) -> bool:
    """Whether ``folder/name`` is reached through real folders only (no link or file on the way)."""
    for parent in (folder / name).parents:
        if parent == folder:
            return True
        if parent.is_symlink() or (os.path.lexists(parent) and not parent.is_dir()):
            return False
    return True


class _Moves:
    """Renames done so far, undone in reverse order on an error, with the folders they made."""

    def __init__(self) -> None:
        self.done: list[tuple[Path, Path]] = []
        self.made: list[Path] = []

    def move(self, src: Path, dst: Path) -> None:
        """Rename ``src`` to ``dst``, making ``dst``'s missing folders first."""
        for folder in [p for p in reversed(dst.parents) if not p.exists()]:
            folder.mkdir()
            self.made.append(folder)
        os.rename(src, dst)
        self.done.append((src, dst))

    def undo(self) -> None:
        """Move everything back and remove the folders made (each step tried, errors ignored)."""
        for src, dst in reversed(self.done):
            with contextlib.suppress(OSError):
                os.rename(dst, src)
        for folder in reversed(self.made):
            with contextlib.suppress(OSError):
                folder.rmdir()


def _remove_empty_dirs(folder: Path) -> None:
    """Remove empty folders under ``folder`` (left by ``path_for`` names never written)."""
    for root, _dirs, _files in os.walk(folder, topdown=False):
        if Path(root) != folder:
            with contextlib.suppress(OSError):
                os.rmdir(root)
