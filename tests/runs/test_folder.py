"""Output: atomic files, run folders refused when foreign, replaced as a whole, partial runs recorded."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from ctc.exceptions import OutputDirError
from ctc.runs import folder as output
from ctc.runs.folder import MANIFEST, RunDir, foreign_files, read_manifest, write_atomic


def listing(folder: Path) -> set[str]:
    """Every file under ``folder``, as relative POSIX paths (independent of ctc.runs.folder)."""
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}


def siblings(folder: Path) -> set[str]:
    return {p.name for p in folder.parent.iterdir()}


def manifest(folder: Path) -> dict:
    return json.loads((folder / MANIFEST).read_text())


# ------------------------------------------------------------ write_atomic


def test_write_atomic_writes_and_replaces(tmp_path):
    """Bytes and text land complete; a second write replaces the first; no temp file stays."""
    path = tmp_path / "a.txt"
    write_atomic(path, b"one")
    write_atomic(path, "twø")
    assert path.read_text(encoding="utf-8") == "twø"
    assert listing(tmp_path) == {"a.txt"}


@pytest.mark.parametrize("where", ["replace", "fsync"])
def test_crash_mid_write_keeps_old_file(tmp_path, monkeypatch, where):
    """A crash between writing and renaming leaves the old file intact and no temporary file."""
    path = tmp_path / "a.txt"
    path.write_text("old")

    def crash(*args):
        raise OSError(5, "simulated crash")

    monkeypatch.setattr(output.os, where, crash)
    with pytest.raises(OSError, match="simulated crash"):
        write_atomic(path, "new content")
    monkeypatch.undo()
    assert path.read_text() == "old"
    assert listing(tmp_path) == {"a.txt"}


# ------------------------------------------------------------ one run


def test_run_folder_is_made_and_manifest_lists_exactly_the_files(tmp_path):
    """A new nested folder gets the run's files and a manifest that lists exactly them."""
    target = tmp_path / "runs" / "r1"
    run = RunDir(target)
    assert target.is_dir()
    run.write_text("summary.txt", "ok\n")
    run.write_bytes("plots/q.bin", b"\x00\x01")
    assert listing(target) == set()  # nothing in place before commit
    assert run.commit() == target.resolve()
    assert listing(target) == {"summary.txt", "plots/q.bin", MANIFEST}
    m = manifest(target)
    assert m["files"] == sorted(listing(target) - {MANIFEST})
    assert m["status"] == "completed" and m["missing"] == []
    assert (target / "plots" / "q.bin").read_bytes() == b"\x00\x01"
    assert siblings(target) == {"r1"}  # no staging folder left


def test_path_for_library_written_file(tmp_path):
    """A file written by a library at path_for() lands at commit; an unwritten one is listed as missing."""
    target = tmp_path / "out"
    run = RunDir(target)
    with open(run.path_for("fig/plot.svg"), "w") as f:  # as savefig would
        f.write("<svg/>")
    run.path_for("never/written.png")
    run.commit()
    assert listing(target) == {"fig/plot.svg", MANIFEST}
    assert manifest(target)["missing"] == ["never/written.png"]
    assert not (target / "never").exists()


def test_partial_commit_records_status(tmp_path):
    """commit(status="diverged", ...) puts the partial record on disk with the status and facts."""
    run = RunDir(tmp_path / "out")
    run.write_text("log.csv", "t,q\n0,0\n")
    run.commit("diverged", time=1.25, step=125)
    m = manifest(tmp_path / "out")
    assert (m["status"], m["time"], m["step"], m["files"]) == ("diverged", 1.25, 125, ["log.csv"])


def test_context_manager_commits_failed_run_and_reraises(tmp_path):
    """An exception inside ``with RunDir(...)`` commits what was written as "failed" and propagates."""
    target = tmp_path / "out"
    with pytest.raises(ZeroDivisionError), RunDir(target) as run:
        run.write_text("part.csv", "t\n0\n")
        _ = 1 / 0
    m = manifest(target)
    assert m["status"] == "failed" and "ZeroDivisionError" in m["error"] and m["files"] == ["part.csv"]


def test_context_manager_commits_completed(tmp_path):
    """Normal exit of ``with RunDir(...)`` commits with status "completed"."""
    with RunDir(tmp_path / "out") as run:
        run.write_text("a.txt", "a")
    assert manifest(tmp_path / "out")["status"] == "completed"


def test_statuses_are_the_run_statuses_and_failed(tmp_path):
    """A folder's statuses are the engines' run statuses plus "failed"; another word is refused, nothing committed."""
    from ctc.names import RUN_STATUSES

    assert output.FOLDER_STATUSES == (*RUN_STATUSES, "failed")
    run = RunDir(tmp_path / "out")
    with pytest.raises(OutputDirError, match=r"invalid run folder status 'complete': expected one of completed"):
        run.commit("complete")  # type: ignore[arg-type]
    assert not run.committed and not (tmp_path / "out" / MANIFEST).exists()


def test_abort_leaves_target_untouched(tmp_path):
    """abort() drops the staged files: the old run stays and no staging folder remains."""
    target = tmp_path / "out"
    with RunDir(target) as run:
        run.write_text("a.txt", "first")
    run = RunDir(target)
    run.write_text("a.txt", "second")
    run.abort()
    assert (target / "a.txt").read_text() == "first" and siblings(target) == {"out"}


def test_writes_after_commit_and_bad_names_are_refused(tmp_path):
    """Names outside the folder or equal to the manifest are refused; so is writing after commit."""
    run = RunDir(tmp_path / "out")
    for bad in ("", "/etc/x", "../x", "a/../../x", MANIFEST):
        with pytest.raises(OutputDirError, match="invalid output file name"):
            run.write_text(bad, "x")
    run.commit()
    with pytest.raises(OutputDirError, match="already committed"):
        run.write_text("late.txt", "x")


def test_manifest_keys_cannot_be_overridden(tmp_path):
    """commit(files=...) is refused: the manifest's own keys are not extra facts."""
    run = RunDir(tmp_path / "out")
    with pytest.raises(OutputDirError, match="files"):
        run.commit(files=["fake"])


# ------------------------------------------------------------ foreign files


def test_foreign_files_refused_without_force(tmp_path):
    """A folder holding files ctc did not write is refused, naming the folder and a few files."""
    target = tmp_path / "mine"
    target.mkdir()
    for k in range(7):
        (target / f"notes{k}.txt").write_text("mine")
    with pytest.raises(OutputDirError) as info:
        RunDir(target)
    message = str(info.value)
    assert str(target.resolve()) in message and "notes0.txt" in message and "(and 2 more)" in message
    assert listing(target) == {f"notes{k}.txt" for k in range(7)}
    assert siblings(target) == {"mine"}


def test_foreign_files_kept_with_force(tmp_path):
    """With force, the run is written beside the foreign files, which stay; the manifest lists only the run."""
    target = tmp_path / "mine"
    target.mkdir()
    (target / "notes.txt").write_text("mine")
    with RunDir(target, force=True) as run:
        run.write_text("a.txt", "run 1")
        run.write_text("sub/b.txt", "run 1")
    with RunDir(target, force=True) as run:
        run.write_text("c.txt", "run 2")
    assert listing(target) == {"notes.txt", "c.txt", MANIFEST}
    assert (target / "notes.txt").read_text() == "mine"
    assert manifest(target)["files"] == ["c.txt"]
    assert foreign_files(target) == ["notes.txt"]


def test_foreign_file_appearing_before_commit_is_refused(tmp_path):
    """Foreign files that appear during the run are refused at commit; the staged run is kept and named."""
    target = tmp_path / "out"
    run = RunDir(target)
    run.write_text("a.txt", "run")
    (target / "intruder.txt").write_text("x")
    with pytest.raises(OutputDirError, match=r"intruder\.txt") as info:
        run.commit()
    assert str(run.staging) in str(info.value) and (run.staging / "a.txt").read_text() == "run"


def test_corrupt_manifest_makes_everything_foreign(tmp_path):
    """A manifest that is not valid JSON proves nothing: its folder's files are foreign."""
    target = tmp_path / "out"
    target.mkdir()
    (target / MANIFEST).write_text("{not json")
    (target / "a.txt").write_text("x")
    assert read_manifest(target) is None
    assert foreign_files(target) == [MANIFEST, "a.txt"]
    with pytest.raises(OutputDirError):
        RunDir(target)


def test_target_that_is_a_file_is_refused(tmp_path):
    """An output path that is a file is refused."""
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputDirError, match="is a file"):
        RunDir(tmp_path / "f")


# ------------------------------------------------------------ a second run replaces the first


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_second_run_replaces_first_completely(tmp_path, monkeypatch, exchange):
    """A file only the first run wrote is gone after the second; no staging or old folder remains."""
    if not exchange:
        monkeypatch.setattr(output, "exchange", lambda a, b: False)
    target = tmp_path / "out"
    with RunDir(target) as run:
        run.write_text("only_first.txt", "1")
        run.write_text("plots/shared.txt", "1")
    with RunDir(target) as run:
        run.write_text("plots/shared.txt", "2")
        run.write_text("only_second.txt", "2")
    assert listing(target) == {"plots/shared.txt", "only_second.txt", MANIFEST}
    assert (target / "plots" / "shared.txt").read_text() == "2"
    assert manifest(target)["files"] == ["only_second.txt", "plots/shared.txt"]
    assert siblings(target) == {"out"}


def test_renameat2_exchange_is_used_on_linux(tmp_path):
    """The atomic exchange swaps two folders' contents in one call where the kernel allows it."""
    from ctc import atomic

    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("a")
    (b / "y").write_text("b")
    if not atomic.exchange(a, b):
        pytest.fail("renameat2(RENAME_EXCHANGE) unavailable here: the fallback path is then the only one")
    assert listing(a) == {"y"} and listing(b) == {"x"}


def test_crash_during_commit_keeps_previous_run(tmp_path, monkeypatch):
    """A crash while the new manifest is written leaves the first run exactly as it was."""
    target = tmp_path / "out"
    with RunDir(target) as run:
        run.write_text("a.txt", "first")
    before = {f: (target / f).read_bytes() for f in listing(target)}
    run = RunDir(target)
    run.write_text("b.txt", "second")
    real = output.write_atomic

    def crash(path, data, **kwargs):
        if Path(path).name == MANIFEST:
            raise OSError(28, "No space left on device")
        return real(path, data, **kwargs)

    monkeypatch.setattr(output, "write_atomic", crash)
    with pytest.raises(OSError, match="No space"):
        run.commit()
    assert {f: (target / f).read_bytes() for f in listing(target)} == before


def test_crash_between_the_two_renames_leaves_no_mix(tmp_path, monkeypatch):
    """Without renameat2, a failure of the second rename puts the old run back whole."""
    monkeypatch.setattr(output, "exchange", lambda a, b: False)
    target = tmp_path / "out"
    with RunDir(target) as run:
        run.write_text("a.txt", "first")
    run = RunDir(target)
    run.write_text("b.txt", "second")
    real, calls = os.rename, []

    def second_fails(src, dst):
        calls.append(src)
        if len(calls) == 2:
            raise OSError(5, "simulated crash")
        return real(src, dst)

    monkeypatch.setattr(output.os, "rename", second_fails)
    with pytest.raises(OSError, match="simulated crash"):
        run.commit()
    monkeypatch.undo()
    assert listing(target) == {"a.txt", MANIFEST} and manifest(target)["files"] == ["a.txt"]


def test_written_files_and_folders_follow_the_umask(tmp_path):
    """Run files and the run folder get the usual permissions (0644/0755 under umask 022), not mkstemp's 0600."""
    import os
    import stat

    old = os.umask(0o022)
    try:
        run = RunDir(tmp_path / "perm")
        run.write_text("summary.json", "{}")
        run.commit()
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "perm").stat().st_mode) == 0o755
    assert stat.S_IMODE((tmp_path / "perm" / "summary.json").stat().st_mode) == 0o644


# ------------------------------------------------------------ hostile folders (hardening issue, items 1, 4, 9)


def tree(folder: Path) -> dict[str, str | bytes]:
    """Every file (its bytes) and symbolic link ("-> target") under ``folder``, by relative path."""
    found: dict[str, str | bytes] = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            rel = path.relative_to(folder).as_posix()
            if path.is_symlink():
                found[rel] = "-> " + os.readlink(path)
            elif path.is_file():
                found[rel] = path.read_bytes()
    return found


@pytest.mark.parametrize(
    "bad",
    ["../victim.txt", "/etc/passwd", "a/../../victim.txt", "a\\..\\victim.txt", "", ".", "./a", "a//b", "a/", "a\0b"],
)
def test_a_manifest_naming_a_path_outside_the_folder_is_not_valid(tmp_path, bad):
    """A manifest that lists anything but a plain relative name inside the folder is no manifest."""
    (tmp_path / MANIFEST).write_text(json.dumps({"ctc_run": 1, "files": ["record.csv", bad]}))
    assert read_manifest(tmp_path) is None
    assert MANIFEST in foreign_files(tmp_path)


def test_force_with_a_tampered_manifest_deletes_nothing_outside_the_folder(tmp_path):
    """--force over a manifest naming ../victim, an absolute victim and link/victim: all three survive."""
    outside = tmp_path / "outside"
    outside.mkdir()
    victims = [tmp_path / "victim.txt", outside / "absolute.txt", outside / "linked.txt"]
    for v in victims:
        v.write_text("precious")
    target = tmp_path / "out"
    target.mkdir()
    (target / "link").symlink_to(outside)
    (target / "notes.txt").write_text("mine")
    names = ["../victim.txt", str(victims[1]), "link/linked.txt", "notes.txt"]
    (target / MANIFEST).write_text(json.dumps({"ctc_run": 1, "status": "completed", "files": names}))
    with RunDir(target, force=True) as run:
        run.write_text("record.csv", "t\n")
    assert all(v.read_text() == "precious" for v in victims)
    assert (target / "notes.txt").read_text() == "mine" and os.readlink(target / "link") == str(outside)
    assert manifest(target)["files"] == ["record.csv"]


def test_a_folder_holding_only_a_link_to_a_full_folder_is_not_empty(tmp_path):
    """A symbolic link is a foreign entry (never followed): refused without force, kept as a link with it."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "data.txt").write_text("precious")
    target = tmp_path / "out"
    target.mkdir()
    (target / "data").symlink_to(elsewhere)
    assert foreign_files(target) == ["data"]
    with pytest.raises(OutputDirError, match=r"holds files ctc did not write: data;"):
        RunDir(target)
    with RunDir(target, force=True) as run:
        run.write_text("a.txt", "run")
    assert tree(target) == {"data": f"-> {elsewhere}", "a.txt": b"run", MANIFEST: (target / MANIFEST).read_bytes()}
    assert tree(elsewhere) == {"data.txt": b"precious"}


class Faults:
    """Fail the k-th filesystem call (os.replace, rename, link, symlink, unlink, rmdir, mkdir, chmod, exchange)."""

    CALLS = ("replace", "rename", "link", "symlink", "unlink", "rmdir", "mkdir", "chmod")

    def __init__(self, monkeypatch, k: int) -> None:
        self.k, self.count, self.fired = k, 0, False
        for name in self.CALLS:
            monkeypatch.setattr(os, name, self._wrap(getattr(os, name)))
        monkeypatch.setattr(output, "exchange", self._wrap(output.exchange))

    def _wrap(self, real):
        def call(*args, **kwargs):
            self.count += 1
            if self.count == self.k:
                self.fired = True
                raise OSError(5, f"fault injected at call {self.k}")
            return real(*args, **kwargs)

        return call


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_a_fault_anywhere_in_a_forced_commit_leaves_one_whole_state(tmp_path, monkeypatch, exchange):
    """An OSError at any filesystem call of a forced commit: the target is the old state or the new one, whole."""
    for k in range(1, 200):
        base = tmp_path / str(k)
        target = base / "out"
        target.mkdir(parents=True)
        (target / "notes.txt").write_text("mine")
        (target / "keep").mkdir()
        (target / "keep" / "deep.txt").write_text("mine too")
        with RunDir(target, force=True) as run:
            run.write_text("record.csv", "old")
            run.write_text("plots/old.png", "old")
        old = tree(target)
        run = RunDir(target, force=True)
        run.write_text("record.csv", "new")
        run.write_text("summary.json", "{}")
        with monkeypatch.context() as m:
            if not exchange:
                m.setattr(output, "exchange", lambda a, b: False)
            faults = Faults(m, k)
            try:
                run.commit()
            except OSError:
                pass
        now = tree(target)
        if now != old:
            assert {f: now[f] for f in now if f != MANIFEST} == {
                "notes.txt": b"mine",
                "keep/deep.txt": b"mine too",
                "record.csv": b"new",
                "summary.json": b"{}",
            }, f"fault at call {k}: {sorted(now)}"
            assert manifest(target)["files"] == ["record.csv", "summary.json"]
        if not faults.fired:
            assert now != old
            return
    pytest.fail("the commit never completed")


def test_failing_to_delete_the_old_run_is_a_warning_not_an_error(tmp_path, monkeypatch):
    """Deleting the swapped-out run fails: the new run is in place and a warning names where the old one is."""
    target = tmp_path / "out"
    with RunDir(target) as run:
        run.write_text("a.txt", "first")

    def fails(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    run = RunDir(target)
    run.write_text("a.txt", "second")
    monkeypatch.setattr(output.shutil, "rmtree", fails)
    run.commit()
    assert (target / "a.txt").read_text() == "second" and run.committed
    (warning,) = run.warnings
    assert "the previous run could not be deleted (Permission denied); it is left in" in warning
    left = Path(warning.rsplit(" ", 1)[-1])
    assert left.parent == tmp_path and (left / "a.txt").read_text() == "first"


def test_a_file_that_appears_during_the_swap_is_not_deleted(tmp_path, monkeypatch):
    """A file written into the target between the last check and the swap is kept (with the old run), not deleted."""
    target = tmp_path / "out"
    with RunDir(target) as run:
        run.write_text("a.txt", "first")
    real = output.exchange

    def late_writer(a, b):
        (target / "late.txt").write_text("late")
        return real(a, b)

    monkeypatch.setattr(output, "exchange", late_writer)
    run = RunDir(target)
    run.write_text("a.txt", "second")
    run.commit()
    (warning,) = run.warnings
    assert "late.txt appeared in" in warning
    left = Path(warning.rsplit(" ", 1)[-1])
    assert (left / "late.txt").read_text() == "late" and (target / "a.txt").read_text() == "second"


def test_an_unreadable_subfolder_is_a_foreign_entry(tmp_path, monkeypatch):
    """A subfolder that cannot be listed: refused naming it (no traceback); with force it stays as it is."""
    target = tmp_path / "out"
    (target / "secret").mkdir(parents=True)
    (target / "secret" / "x").write_text("x")
    real = os.scandir

    def scandir(path="."):
        if not isinstance(path, int) and Path(path).name == "secret":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    with pytest.raises(OutputDirError, match=r"secret/ \(cannot be read\)"):
        RunDir(target)
    with RunDir(target, force=True) as run:
        run.write_text("a.txt", "run")
    monkeypatch.undo()
    assert tree(target) == {"secret/x": b"x", "a.txt": b"run", MANIFEST: (target / MANIFEST).read_bytes()}


def test_the_filesystem_root_is_refused_without_looking_inside(monkeypatch):
    """RunDir("/") is refused at once (it never walks the whole filesystem)."""

    def walk(*args, **kwargs):
        raise AssertionError("walked the filesystem root")

    monkeypatch.setattr(os, "walk", walk)
    with pytest.raises(OutputDirError, match="is the filesystem root"):
        RunDir("/")


def test_a_forced_commit_keeps_the_folder_itself(tmp_path):
    """With force the folder is not replaced (same inode): a shell or process inside it stays inside it."""
    target = tmp_path / "mine"
    target.mkdir()
    (target / "notes.txt").write_text("mine")
    inode = target.stat().st_ino
    for k in range(2):
        with RunDir(target, force=True) as run:
            run.write_text("a.txt", str(k))
    assert target.stat().st_ino == inode and (target / "a.txt").read_text() == "1"
    assert siblings(target) == {"mine"}


def test_an_empty_path_is_refused():
    """RunDir("") is refused (it is not the working folder)."""
    with pytest.raises(OutputDirError, match="the path is empty"):
        RunDir("")
