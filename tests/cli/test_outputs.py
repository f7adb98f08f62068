"""`ctc simulate` and `ctc view` outputs under hostile options and faults (hardening issue, items 1, 2, 4, 5, 9, 12).

Each output option is checked before the run (a trap on ``Run.simulate`` proves it), a run's own
files are never overwritten by an animation, a full disk leaves no truncated file, a memory error
keeps the simulated run, SIGTERM ends a run like Ctrl-C, and run folders never lose what they hold.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from processes import AT_STEP_10000, start_paused
from strategies import chain_urdf

from ctc.cli import main
from ctc.record.result import SimulationResult
from ctc.runs.folder import MANIFEST


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    """Run ``ctc ARGV`` in this process; return (exit code, stdout, stderr)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error(err: str, command: str = "simulate") -> str:
    """The one line of ``err``: an error of ``command``, no traceback."""
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ctc {command}: error: "), err
    return lines[0]


def tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` and its bytes (links by their target), by relative path."""
    found = {}
    for path in sorted(folder.rglob("*")):
        rel = path.relative_to(folder).as_posix()
        if path.is_symlink():
            found[rel] = os.readlink(path).encode()
        elif path.is_file():
            found[rel] = path.read_bytes()
    return found


def quick(out: Path, *argv: str) -> list[str]:
    """``simulate`` arguments for a 10 ms run into ``out``, quiet, no figures."""
    return ["simulate", "--out", str(out), "--duration", "0.01", "--quiet", "--no-figures", *argv]


@pytest.fixture
def previous(tmp_path, capsys) -> Path:
    """A finished ctc run in tmp_path/out (10 ms, no figures)."""
    out = tmp_path / "out"
    assert cli(capsys, *quick(out))[0] == 0
    return out


@pytest.fixture
def no_simulation(monkeypatch) -> None:
    """Fail the test if anything is simulated (the options must be refused before the run)."""
    from ctc.runs.run import Run

    def trap(self, progress=None):
        pytest.fail("simulated before the output options were checked")

    monkeypatch.setattr(Run, "simulate", trap)


# ------------------------------------------------------------ --html and --rate, before the run (item 2)


@pytest.mark.parametrize("name", ["record.parquet", "summary.json", "config.toml", MANIFEST, "positions.png"])
def test_html_onto_a_file_of_the_run_is_refused_before_the_run(previous, capsys, no_simulation, name):
    """--html OUT/record.parquet (or another file of the run): exit 2 naming it; the previous run is intact."""
    before = tree(previous)
    code, _, err = cli(capsys, *quick(previous, "--html", str(previous / name)))
    assert code == 2
    line = one_error(err)
    assert f"--html {previous / name} would overwrite {previous / name}, a file of the run" in line
    assert tree(previous) == before and sorted(p.name for p in previous.parent.iterdir()) == ["out"]


def test_html_onto_a_file_of_another_run_is_refused(previous, tmp_path, capsys, no_simulation):
    """--html pointing at the record of another ctc run folder: refused, that record intact."""
    before = tree(previous)
    code, _, err = cli(capsys, *quick(tmp_path / "new", "--html", str(previous / "record.parquet")))
    assert code == 2 and "would overwrite" in one_error(err) and tree(previous) == before
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("where", ["a folder", "under a file", "the run folder"])
def test_html_that_is_no_file_name_is_refused_before_the_run(tmp_path, capsys, no_simulation, where):
    """--html naming a folder, a path under a file, or the output folder itself: exit 2 before the run, nothing made."""
    (tmp_path / "folder").mkdir()
    (tmp_path / "file.txt").write_text("x")
    out = tmp_path / "out"
    html = {"a folder": tmp_path / "folder", "under a file": tmp_path / "file.txt" / "a.html", "the run folder": out}
    code, _, err = cli(capsys, *quick(out, "--html", str(html[where])))
    assert code == 2 and str(html[where]) in one_error(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt", "folder"]


@pytest.mark.parametrize("rate", ["0", "-1", "nan", "inf"])
@pytest.mark.parametrize("extra", [[], ["--html", "ANIM"], ["--view"]], ids=["alone", "html", "view"])
def test_a_bad_rate_is_refused_before_the_run(previous, capsys, no_simulation, rate, extra):
    """--rate 0, -1, nan or inf (alone, with --html or --view): exit 2 naming 'rate' before the run."""
    before = tree(previous)
    extra = [str(previous / "animation.html") if a == "ANIM" else a for a in extra]
    code, _, err = cli(capsys, *quick(previous, "--rate", rate, *extra))
    assert code == 2
    assert "config 'rate': expected a finite number > 0" in one_error(err)
    assert tree(previous) == before and sorted(p.name for p in previous.parent.iterdir()) == ["out"]


@pytest.mark.parametrize("name", [MANIFEST, "record.parquet", "config.toml"])
def test_view_refuses_html_onto_the_runs_own_files(previous, capsys, name):
    """`ctc view RUN --html RUN/.ctc-run.json` (or record.parquet ...): exit 2, the file untouched."""
    before = tree(previous)
    code, _, err = cli(capsys, "view", str(previous), "--html", str(previous / name))
    assert code == 2 and "would overwrite" in one_error(err, "view")
    assert tree(previous) == before


def test_view_may_replace_the_runs_animation(previous, capsys):
    """An animation of the run is no data file: `ctc view RUN --html RUN/animation.html` twice succeeds."""
    for _ in range(2):
        code, out, _ = cli(capsys, "view", str(previous), "--html", str(previous / "animation.html"))
        assert code == 0 and f"animation written to {previous / 'animation.html'}" in out
    assert json.loads((previous / MANIFEST).read_text())["files"] == [
        "animation.html",
        "config.toml",
        "record.parquet",
        "summary.json",
    ]


def _file_size_limit(limit: int):
    def apply() -> None:
        import resource

        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # writes beyond fail with EFBIG

    return apply


def _ctc(*argv: str, limit: int | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ctc.cli", *argv],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=None if limit is None else _file_size_limit(limit),
    )


@pytest.mark.slow
def test_a_full_disk_while_writing_the_html_leaves_no_truncated_file(tmp_path):
    """The animation does not fit (file size limit): exit 2 naming the file; no part of it left; the run is kept."""
    out, elsewhere = tmp_path / "run", tmp_path / "elsewhere"
    elsewhere.mkdir()
    html = elsewhere / "anim.html"
    proc = _ctc("simulate", "--duration", "0.1", "--no-figures", "--quiet", "--out", str(out), "--html", str(html),
                limit=300_000)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    line = one_error(proc.stderr)
    assert f"cannot write the animation {html}: File too large; the run is in {out}" in line
    assert list(elsewhere.iterdir()) == []  # no truncated page, no temporary file
    assert len(SimulationResult.load(out).t) == 101
    proc = _ctc("view", str(out), "--html", str(html), limit=300_000)
    assert proc.returncode == 2
    assert f"cannot write the animation {html}: File too large" in one_error(proc.stderr, "view")
    assert list(elsewhere.iterdir()) == []


@pytest.mark.slow
def test_a_full_disk_while_staging_the_html_keeps_the_previous_run(previous, tmp_path):
    """The animation inside the run folder does not fit: exit 2 naming it; the previous run is intact."""
    before = tree(previous)
    html = previous / "anim.html"
    proc = _ctc(*quick(previous, "--duration", "0.1", "--html", str(html)), limit=300_000)
    assert proc.returncode == 2, proc.stderr
    assert f"cannot write the results in {previous}: {html}: File too large" in one_error(proc.stderr)
    assert tree(previous) == before and sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# ------------------------------------------------------------ memory errors while writing (item 9)


def test_a_memory_error_writing_the_csv_keeps_the_run_as_npz(tmp_path, capsys, monkeypatch):
    """MemoryError while formatting record.csv: exit 0, record.npz instead (named in a warning), readable by ctc."""
    from ctc.runs.saved import load_run

    def no_memory(*args, **kwargs):
        raise MemoryError

    import ctc.record.files

    monkeypatch.setattr(ctc.record.files, "write_csv", no_memory)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "simulate", "--out", str(out), "--duration", "0.05", "--no-figures", "--record", "csv")
    assert code == 0, err
    (line,) = err.splitlines()
    assert line == "ctc simulate: warning: not enough memory to write record.csv: the record is in record.npz" + (
        " (numpy.load reads it)"
    )
    assert json.loads((out / "summary.json").read_text())["record_file"] == "record.npz"
    assert json.loads((out / MANIFEST).read_text())["files"] == ["config.toml", "record.npz", "summary.json"]
    saved = load_run(out)
    assert len(saved.result.t) == 51 and saved.result.v_names == ["joint1", "joint2"]
    assert np.all(np.isfinite(saved.result.q)) and saved.result.t[-1] == pytest.approx(0.05)


def test_a_memory_error_drawing_the_figures_keeps_the_record(tmp_path, capsys, monkeypatch):
    """MemoryError while drawing: exit 0, a warning, no figures; record, config and summary are written."""
    import ctc.runs.plots

    def no_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(ctc.runs.plots, "save_figures", no_memory)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "simulate", "--out", str(out), "--duration", "0.05", "--quiet")
    assert code == 0 and "Traceback" not in err
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "config.toml", "record.parquet", "summary.json"]
    assert cli(capsys, "simulate", "--out", str(out), "--duration", "0.05")[2].splitlines() == [
        "ctc simulate: warning: not enough memory to draw the figures: none written"
    ]


# ------------------------------------------------------------ strict JSON (item 12)


def _strict(text: str):
    def refuse(constant: str):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_summary_of_a_run_with_huge_errors_is_strict_json(tmp_path, capsys):
    """--initial-error 1e300 (errors near the float limit): summary.json has no NaN or Infinity."""
    out = tmp_path / "out"
    code, _, _ = cli(capsys, *quick(out, "--initial-error", "1e300"))
    assert code == 1
    summary = _strict((out / "summary.json").read_text())
    assert summary["status"] == "diverged" and summary["rms_error_rad"] == [1e300, 1e300]
    _strict((out / MANIFEST).read_text())


# ------------------------------------------------------------ run folders (items 1, 4, 9)


def test_force_over_a_tampered_manifest_deletes_nothing_outside(tmp_path, capsys):
    """A manifest naming ../victim.txt and an absolute victim, plus a foreign file: --force keeps all three."""
    out = tmp_path / "out"
    out.mkdir()
    victims = [tmp_path / "victim.txt", tmp_path / "absolute.txt"]
    for v in victims:
        v.write_text("precious")
    (out / "notes.txt").write_text("mine")
    tampered = {"ctc_run": 1, "status": "completed", "files": ["../victim.txt", str(victims[1]), "notes.txt"]}
    (out / MANIFEST).write_text(json.dumps(tampered))
    assert cli(capsys, *quick(out, "--force"))[0] == 0
    assert all(v.read_text() == "precious" for v in victims) and (out / "notes.txt").read_text() == "mine"


def test_a_folder_holding_only_a_link_to_a_full_folder_is_refused(tmp_path, capsys):
    """An --out that holds only a link to a full folder is not empty: exit 2 naming the link; link and folder kept."""
    data = tmp_path / "data"
    data.mkdir()
    (data / "precious.txt").write_text("x")
    out = tmp_path / "out"
    out.mkdir()
    (out / "link").symlink_to(data)
    code, _, err = cli(capsys, *quick(out))
    assert code == 2 and "holds files ctc did not write: link;" in one_error(err)
    assert tree(out) == {"link": str(data).encode()} and tree(data) == {"precious.txt": b"x"}
    assert cli(capsys, *quick(out, "--force"))[0] == 0
    assert (out / "link").is_symlink() and tree(data) == {"precious.txt": b"x"}


def test_failing_to_delete_the_old_run_is_a_warning(previous, capsys, monkeypatch):
    """The new run is in place but the old one cannot be deleted: exit 0 with a warning saying where it is."""
    import ctc.runs.folder

    def fails(path, *args, **kwargs):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(ctc.runs.folder.shutil, "rmtree", fails)
    code, _, err = cli(capsys, "simulate", "--out", str(previous), "--duration", "0.02", "--no-figures")
    assert code == 0, err
    (line,) = err.splitlines()
    assert re.fullmatch(
        rf"ctc simulate: warning: the previous run could not be deleted \(Permission denied\); "
        rf"it is left in {re.escape(str(previous.parent))}/\.out\.ctc-staging-\w+",
        line,
    ), line
    assert len(SimulationResult.load(previous).t) == 21


def test_the_filesystem_root_is_refused(capsys, monkeypatch, no_simulation):
    """--out /: exit 2 at once, one line (the filesystem is never walked)."""

    def walk(*args, **kwargs):
        raise AssertionError("walked the filesystem")

    monkeypatch.setattr(os, "walk", walk)
    code, _, err = cli(capsys, *quick(Path("/")))
    assert code == 2 and "output folder / is the filesystem root" in one_error(err)


def test_an_unreadable_subfolder_is_refused_in_one_line(tmp_path, capsys, monkeypatch, no_simulation):
    """An --out with a subfolder that cannot be listed: exit 2 naming it, no PermissionError traceback."""
    out = tmp_path / "out"
    (out / "locked").mkdir(parents=True)
    real = os.scandir

    def scandir(path="."):
        if Path(path).name == "locked":
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", scandir)
    code, _, err = cli(capsys, *quick(out))
    assert code == 2 and "locked/ (cannot be read)" in one_error(err)


# ------------------------------------------------------------ names matplotlib cannot parse (item 9)


@pytest.mark.slow
def test_joint_names_with_dollar_signs_get_their_figures(tmp_path, capsys):
    r"""A robot whose joints are named "$\frac{$" and "$x^$": exit 0 with the four figures."""
    urdf = tmp_path / "dollars.urdf"
    text = chain_urdf(2, name="$\\sqrt{$").replace('joint name="joint1"', 'joint name="$\\frac{$"')
    urdf.write_text(text.replace('joint name="joint2"', 'joint name="$x^$"'))
    out = tmp_path / "out"
    code, _, err = cli(capsys, "simulate", "--robot", str(urdf), "--duration", "0.05", "--out", str(out), "--quiet")
    assert code == 0, err
    assert all((out / name).stat().st_size > 1000 for name in ("positions.png", "torques.png"))


# ------------------------------------------------------------ SIGTERM (item 5)


class _SigtermAt:
    """A progress callback that sends SIGTERM to this process at step ``k`` (in place of the progress bar)."""

    def __init__(self, *args) -> None:
        pass

    def __call__(self, k: int, n: int) -> None:
        if k == 100:
            os.kill(os.getpid(), signal.SIGTERM)


@pytest.fixture
def sigterm_caught():
    """A SIGTERM handler that only counts, so that a SIGTERM the command does not handle cannot end pytest."""
    got: list[int] = []
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: got.append(signum))
    yield got
    signal.signal(signal.SIGTERM, previous)


def test_sigterm_during_the_run_keeps_the_partial_record(tmp_path, capsys, monkeypatch, sigterm_caught):
    """SIGTERM at step 100: exit 130 like Ctrl-C, the time and the folder named, a valid partial record."""
    import ctc.cli

    monkeypatch.setattr(ctc.cli.simulate, "ProgressBar", _SigtermAt)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "simulate", "--out", str(out), "--duration", "10", "--no-figures", "--engine", "python")
    assert code == 130 and not sigterm_caught, err
    assert re.fullmatch(rf"ctc simulate: interrupted at t = [0-9.]+ s; partial record in {re.escape(str(out))}\n", err)
    rec = SimulationResult.load(out)
    assert 100 <= len(rec.t) < 10_001 and json.loads((out / "summary.json").read_text())["status"] == "interrupted"


def test_sigterm_while_writing_finishes_the_files_first(tmp_path, capsys, monkeypatch, sigterm_caught):
    """SIGTERM as the files are written is held like Ctrl-C: exit 130, every file whole."""
    from ctc.runs.folder import RunDir

    real, sent = RunDir.write_text, []

    def write_text(self, *args, **kwargs):
        if not sent:
            sent.append(os.kill(os.getpid(), signal.SIGTERM))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(RunDir, "write_text", write_text)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "simulate", "--out", str(out), "--duration", "0.02", "--quiet")
    assert code == 130 and not sigterm_caught, err
    assert err == f"ctc simulate: interrupted while writing the results; finished writing them first, in {out}\n"
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["status"] == "completed" and manifest["missing"] == [] and "torques.png" in manifest["files"]


@pytest.mark.slow
def test_sigterm_to_a_long_run_keeps_what_was_done(tmp_path):
    """`ctc simulate` as a process, SIGTERM (as `timeout` sends) after 10 000 steps: exit 130, valid partial files."""
    out = tmp_path / "long"
    argv = ["simulate", "--duration", "1000", "--progress", "--no-figures", "--out", str(out)]
    proc = start_paused(AT_STEP_10000, argv)  # holds at step 10 000 until the signal, however loaded the machine
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 130, err.decode()[-3000:]
    assert b"interrupted at t =" in err and b"Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 10_000 <= summary["steps"] < 1_000_000
    rec = SimulationResult.load(out)
    assert len(rec.t) == summary["steps"] + 1 and np.all(np.isfinite(rec.q))


@pytest.mark.parametrize(
    ("module", "flags", "needle"),
    [
        ("matplotlib", [], "the figures need matplotlib, which is not installed: pip install 'ctc[plots]', or leave"),
        ("meshcat", ["--no-figures", "--html", "ANIM"], "the animation needs meshcat"),
        ("meshcat", ["--no-figures", "--view"], "leave out --view"),
    ],
)
def test_a_missing_library_is_named_before_the_run(tmp_path, capsys, monkeypatch, no_simulation, module, flags, needle):
    """Figures without matplotlib, --html or --view without meshcat: exit 2 naming the extra, before the run."""
    monkeypatch.setitem(sys.modules, module, None)  # `import module` now fails, as when it is not installed
    out = tmp_path / "out"
    argv = ["simulate", "--out", str(out), "--duration", "0.01", "--quiet"]
    code, _, err = cli(capsys, *argv, *[str(out / "a.html") if f == "ANIM" else f for f in flags])
    assert code == 2 and needle in one_error(err) and not out.exists()
