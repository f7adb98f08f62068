"""Hostile sweep folders (issue 21, items 10-12): damaged parts, links, and --force over foreign files.

Each folder is made by the test in its tmp folder: a finished 4-case sweep (a part per case), then
damaged. Resuming reads only regular files: a damaged part is moved to ``quarantine/`` with one
warning and its case runs again, foreign rows are left out, and the table is the undamaged sweep's;
a link where the sweep keeps its parts is refused; ``--force`` never writes over a file of a
sweep's names that no sweep wrote. Nothing outside the output folder is read, written or deleted.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pa = pytest.importorskip("pyarrow")
pq = pytest.importorskip("pyarrow.parquet")

import ctc.sweeps.runner as runner  # noqa: E402
from ctc.cli import main  # noqa: E402
from ctc.sweeps import sweep  # noqa: E402

SPEC = 'duration = 0.05\n[sweep]\n"controller.kp" = [10, 40]\n"controller.kd" = [5.0, 9.0]\n'
OTHER = 'duration = 0.05\n[sweep]\n"controller.kp" = [20, 80]\n"controller.kd" = [5.0, 9.0]\n'


def without_times(table):
    return table.drop_columns(["wall_time_s"])


@pytest.fixture
def finished(tmp_path, monkeypatch):
    """A finished sweep folder tmp/s of SPEC with one part per case, its results.parquet removed; the full table."""
    monkeypatch.setattr(runner, "PART_ROWS", 1)
    (tmp_path / "spec.toml").write_text(SPEC)
    full = sweep(tmp_path / "spec.toml", out=tmp_path / "s", chunk_size=1, workers=1, figures=False)
    (tmp_path / "s" / "results.parquet").unlink()
    monkeypatch.undo()
    return tmp_path / "s", without_times(full.table)


def parts(folder: Path) -> list[Path]:
    return sorted((folder / "parts").glob("part-*.arrow"))


def resume(capsys, tmp_path: Path, *flags: str) -> tuple[int, str]:
    """``ctc sweep spec.toml --out tmp/s`` (in this process); (exit code, stderr)."""
    code = main(["sweep", str(tmp_path / "spec.toml"), "--out", str(tmp_path / "s"), "--no-figures", *flags])
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    return code, err


def _truncate(path: Path, outside: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _garbage(path: Path, outside: Path) -> None:
    path.write_bytes(b"not an arrow file " * 64)


def _empty(path: Path, outside: Path) -> None:
    path.write_bytes(b"")


def _folder(path: Path, outside: Path) -> None:
    path.unlink()
    path.mkdir()
    (path / "inside").write_text("a folder named like a part")


def _no_id(path: Path, outside: Path) -> None:
    with pa.memory_map(str(path)) as source:
        table = pa.ipc.open_file(source).read_all().drop_columns(["id"])
    path.unlink()
    with pa.ipc.new_file(str(path), table.schema) as writer:
        writer.write_table(table)


def _link_out(path: Path, outside: Path) -> None:
    shutil.copy(path, outside / "copy.arrow")
    path.unlink()
    path.symlink_to(outside / "copy.arrow")


DAMAGES = {"truncated": _truncate, "garbage": _garbage, "empty": _empty, "a folder": _folder,
           "without id": _no_id, "a link outside": _link_out}  # fmt: skip


@pytest.mark.parametrize("damage", sorted(DAMAGES))
def test_a_damaged_part_is_quarantined_and_its_case_run_again(capsys, tmp_path, finished, damage):
    """A part truncated, garbage, empty, a folder, without id, or a link: exit 0, one warning, the full table."""
    folder, full = finished
    outside = tmp_path / "outside"
    outside.mkdir()
    bad = parts(folder)[1]
    DAMAGES[damage](bad, outside)
    before = {p.name: p.read_bytes() for p in outside.iterdir()}
    code, err = resume(capsys, tmp_path)  # not --quiet: it drops warnings
    assert code == 0, err
    warning = [ln for ln in err.splitlines() if ln.startswith("ctc sweep: warning: ")]
    assert len(warning) == 1 and bad.name in warning[0] and "quarantine" in warning[0], err
    assert os.path.lexists(folder / "quarantine" / bad.name)  # moved aside, not deleted
    assert without_times(pq.read_table(folder / "results.parquet")).equals(full)
    assert {p.name: p.read_bytes() for p in outside.iterdir()} == before  # the link's target untouched


@pytest.mark.slow
def test_a_fifo_part_is_never_opened_and_the_sweep_ends(tmp_path, finished):
    """A FIFO named like a part (today: the resume blocks on it forever): exit 0, the FIFO quarantined."""
    folder, full = finished
    fifo = parts(folder)[0]
    fifo.unlink()
    os.mkfifo(fifo)
    done = subprocess.run(
        [sys.executable, "-m", "ctc.cli", "sweep", "spec.toml", "--out", "s", "--no-figures"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and fifo.name in done.stderr
    assert (folder / "quarantine" / fifo.name).is_fifo()
    assert without_times(pq.read_table(folder / "results.parquet")).equals(full)


def test_parts_of_ids_the_spec_does_not_have_are_left_out(capsys, tmp_path, finished):
    """A part of another spec's cases in parts/ (today: "4 of its 2 cases: run it again", forever): the spec's table."""
    folder, full = finished
    (tmp_path / "other.toml").write_text(OTHER)
    sweep(tmp_path / "other.toml", out=tmp_path / "o", workers=1, figures=False)
    for k, part in enumerate(parts(tmp_path / "o")):
        shutil.copy(part, folder / "parts" / f"part-{k:016x}-9.arrow")
    code, err = resume(capsys, tmp_path, "--quiet")
    assert code == 0, err
    assert without_times(pq.read_table(folder / "results.parquet")).equals(full)
    (folder / "results.parquet").unlink()
    code, err = resume(capsys, tmp_path, "--quiet")  # and again: the same, not "run it again"
    assert code == 0, err


@pytest.mark.parametrize("name", ["parts", "quarantine"])
def test_a_linked_parts_or_quarantine_folder_is_refused(capsys, tmp_path, finished, name):
    """parts/ or quarantine/ a link to a folder outside: exit 2 naming it; the outside folder unchanged."""
    folder, _ = finished
    outside = tmp_path / "outside"
    (outside / "keep").mkdir(parents=True)
    (outside / ".stale.tmp").write_text("not the sweep's")
    (outside / "keep" / "data.txt").write_text("someone's")
    if name == "parts":
        shutil.rmtree(folder / "parts")
    (folder / name).symlink_to(outside, target_is_directory=True)
    before = sorted((str(p.relative_to(outside)), p.is_file() and p.read_text()) for p in outside.rglob("*"))
    code, err = resume(capsys, tmp_path, "--quiet")
    assert code == 2 and len(err.splitlines()) == 1 and f"{name} is a link" in err, err
    assert sorted((str(p.relative_to(outside)), p.is_file() and p.read_text()) for p in outside.rglob("*")) == before


def test_force_never_writes_over_a_run_folders_summary(capsys, tmp_path):
    """`ctc sweep --out RUN --force` over a `ctc simulate` folder: exit 2 naming summary.json; RUN unchanged."""
    run = tmp_path / "run"
    assert main(["simulate", "--out", str(run), "--duration", "0.01", "--quiet", "--no-figures"]) == 0
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    (tmp_path / "spec.toml").write_text(SPEC)
    code = main(["sweep", str(tmp_path / "spec.toml"), "--out", str(run), "--force", "--quiet", "--no-figures"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and "summary.json" in err and "no sweep wrote" in err, err
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before


def test_force_writes_beside_foreign_files_of_other_names(capsys, tmp_path):
    """--force into a folder of notes.txt: the sweep is written, notes.txt untouched."""
    out = tmp_path / "s"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    (tmp_path / "spec.toml").write_text(SPEC)
    code, err = resume(capsys, tmp_path, "--force", "--quiet")
    assert code == 0, err
    assert (out / "notes.txt").read_text() == "mine" and (out / "results.parquet").is_file()


def test_force_over_another_spec_removes_only_what_a_sweep_writes(capsys, tmp_path, finished):
    """--force over a sweep of another spec starts anew; the user's picture.png in the folder stays."""
    folder, _ = finished
    (folder / "picture.png").write_bytes(b"\x89PNG not the sweep's")
    (tmp_path / "spec.toml").write_text(OTHER)
    code, err = resume(capsys, tmp_path, "--force", "--quiet")
    assert code == 0, err
    assert (folder / "picture.png").read_bytes() == b"\x89PNG not the sweep's"
    assert pq.read_table(folder / "results.parquet").column("controller.kp").to_pylist().count(80) == 2
