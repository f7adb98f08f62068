"""`ctc simulate --html/--view` and `ctc view RESULT_DIR`: the animation from the command line."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from processes import wait_until_ended

from ctc.cli import main
from ctc.viz.server import BRIDGE_SCRIPT


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("view") / "run"
    argv = ["simulate", "--duration", "2", "--out", str(out), "--html", str(out / "animation.html"), "--quiet"]
    assert main(argv) == 0
    return out


def test_simulate_html_lands_in_the_run_folder(run_dir):
    """--html inside --out is written with the run and listed in its manifest; it needs no network."""
    html = (run_dir / "animation.html").read_text()
    assert "<html" in html.lower() and len(html) > 100_000
    assert not re.search(r"""(src|href)=["']https?://""", html)
    assert "animation.html" in json.loads((run_dir / ".ctc-run.json").read_text())["files"]


def test_view_writes_html_and_adopts_it(run_dir, capsys):
    """`ctc view DIR --html DIR/replay.html` writes the file and adds it to the run's manifest."""
    assert main(["view", str(run_dir), "--html", str(run_dir / "replay.html"), "--rate", "0.5"]) == 0
    assert (run_dir / "replay.html").stat().st_size > 100_000
    assert "replay.html" in json.loads((run_dir / ".ctc-run.json").read_text())["files"]
    # the folder is still a ctc run: a new run may replace it without --force
    assert main(["simulate", "--duration", "0.1", "--out", str(run_dir), "--quiet", "--no-figures"]) == 0
    assert not (run_dir / "replay.html").exists()


def test_view_live_serves_on_loopback_and_stops(tmp_path):
    """`ctc view DIR` prints a 127.0.0.1 URL, stops when stdin closes (like Enter), and leaves no server."""
    out = tmp_path / "run"
    assert main(["simulate", "--duration", "0.5", "--out", str(out), "--quiet", "--no-figures"]) == 0
    proc = subprocess.run(
        [sys.executable, "-m", "ctc.cli", "view", str(out)],
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    urls = re.findall(r"http://127\.0\.0\.1:(\d+)", proc.stdout)
    assert urls, proc.stdout
    for port in urls:  # the server is gone: its port refuses connections
        with pytest.raises(ConnectionRefusedError), socket.create_connection(("127.0.0.1", int(port)), timeout=5):
            pass


def test_view_of_a_folder_without_a_record_is_refused(tmp_path, capsys):
    """A folder that holds no ctc record: exit 2, one line naming it."""
    assert main(["view", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path) in err and "record.parquet" in err and "Traceback" not in err


def test_simulate_view_plays_live_and_returns(tmp_path):
    """`ctc simulate --view` runs, serves the motion on 127.0.0.1, and returns when stdin closes."""
    proc = subprocess.run(
        [sys.executable, "-m", "ctc.cli", "simulate", "--duration", "0.5", "--view", "--no-figures", "--out",
         str(tmp_path / "run")],
        stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    ports = re.findall(r"http://127\.0\.0\.1:(\d+)", proc.stdout)
    assert ports and (tmp_path / "run" / "summary.json").exists()
    for port in ports:
        with pytest.raises(ConnectionRefusedError), socket.create_connection(("127.0.0.1", int(port)), timeout=5):
            pass


def _servers_of(parent_pid: int) -> list[int]:
    """Pids of live meshcat servers started by ``parent_pid`` (their command line ends with bridge.py PARENT_PID)."""
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            args = (entry / "cmdline").read_bytes().split(b"\0")[:-1]
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if args[-2:] == [bytes(BRIDGE_SCRIPT), str(parent_pid).encode()] and state != "Z":
            pids.append(int(entry.name))
    return pids


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_view_leaves_no_server(run_dir, sig):
    """SIGKILL or SIGTERM of a live `ctc view` ends its meshcat server too: the port closes within 20 s.

    (SIGTERM is handled as Ctrl-C: at the prompt it stops the viewer, exit 0, else 130; SIGKILL kills it.)
    """
    proc = subprocess.Popen(
        [sys.executable, "-m", "ctc.cli", "view", str(run_dir)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )  # fmt: skip
    try:
        seen = ""
        while "press Enter" not in seen:  # the URL comes once the scene is sent, then the prompt (no newline)
            chunk = os.read(proc.stdout.fileno(), 256).decode()
            assert chunk, "ctc view ended without its prompt"
            seen += chunk
        found = re.search(r"http://127\.0\.0\.1:(\d+)", seen)
        assert found, seen
        port = int(found.group(1))
        servers = _servers_of(proc.pid)
        assert servers
        proc.send_signal(sig)
        assert proc.wait(timeout=120) in ((-sig,) if sig == signal.SIGKILL else (0, 130))  # Ctrl-C at the prompt: 0
        assert wait_until_ended(servers, timeout=120.0) == []
        with pytest.raises(ConnectionRefusedError), socket.create_connection(("127.0.0.1", port), timeout=5):
            pass
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for pid in _servers_of(proc.pid):  # servers this test started, left running by a failure
            os.kill(pid, signal.SIGKILL)
        proc.stdin.close()
        proc.stdout.close()


def _tamper_time(folder: Path, row: int, value: str) -> None:
    """Overwrite the time of data row ``row`` of the folder's record.csv."""
    path = folder / "record.csv"
    lines = path.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("t [s]")) + 1
    cells = lines[first + row].split(",")
    lines[first + row] = ",".join([value, *cells[1:]])
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize(
    ("row", "value", "words"),
    [
        (10, "0.0085", "t[10] = 0.0085 s is not after t[9] = 0.009 s: expected increasing sample times"),
        (5, "nan", "t[5] = nan: expected finite sample times [s]"),
        (3, "inf", "t[3] = inf: expected finite sample times [s]"),
    ],
)
@pytest.mark.parametrize("live", [False, True])
def test_view_of_a_tampered_record_time_is_one_line(tmp_path, capsys, row, value, words, live):
    """A record.csv whose t does not increase or is not finite: exit 2, one line naming t[k], no page, no server."""
    out = tmp_path / "run"
    assert (
        main(["simulate", "--duration", "0.05", "--out", str(out), "--quiet", "--no-figures", "--record", "csv"]) == 0
    )
    _tamper_time(out, row, value)
    capsys.readouterr()
    argv = ["view", str(out)] + ([] if live else ["--html", str(tmp_path / "x.html")])
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and not (tmp_path / "x.html").exists()  # no URL printed: no server started
    assert captured.err.strip().splitlines() == [f"ctc view: error: {words}"]


@pytest.fixture
def arm_with_bad_meshes(tmp_path) -> Path:
    """A two-link URDF whose second link has a missing mesh (gone.stl) and an unreadable one (broken.stl)."""
    from visual_arms import BAR_RGB, BOX_RGB, arm_urdf, visual

    (tmp_path / "broken.stl").write_bytes(b"solid broken\x00\x01 not an STL file")
    bad = visual('<mesh filename="gone.stl"/>', BAR_RGB) + visual('<mesh filename="broken.stl"/>', BAR_RGB)
    return arm_urdf(tmp_path, visual('<box size="0.1 0.1 0.3"/>', BOX_RGB), bad)


@pytest.mark.parametrize("quiet", [False, True])
def test_html_says_each_mesh_warning_once_in_ctc_format(arm_with_bad_meshes, tmp_path, quiet):
    """`simulate --html` then `view --html`: each bad mesh named once per command as `ctc CMD: warning:`, none quiet."""
    out = tmp_path / "run"
    flags = ["--quiet"] if quiet else []
    commands = {
        "simulate": ["simulate", "--robot", str(arm_with_bad_meshes), "--duration", "0.1", "--no-figures"],
        "view": ["view", str(out)],
    }
    commands["simulate"] += ["--out", str(out), "--html", str(out / "a.html"), *flags]
    commands["view"] += ["--html", str(out / "b.html"), *flags]
    for name, argv in commands.items():
        proc = subprocess.run([sys.executable, "-m", "ctc.cli", *argv], capture_output=True, text=True, timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert "UserWarning" not in proc.stderr and "Traceback" not in proc.stderr
        for mesh in ("gone.stl", "broken.stl"):
            lines = [line for line in proc.stderr.splitlines() if mesh in line]
            if quiet:
                assert lines == [], proc.stderr
            else:
                assert len(lines) == 1 and lines[0].startswith(f"ctc {name}: warning: "), proc.stderr


def test_view_reads_a_run_whose_joints_are_named_des_and_hold_commas(tmp_path):
    """A robot with joints 'desk_joint' and 'a,b': `ctc view` reads ctc's own record back and writes the animation."""
    from strategies import chain_urdf

    from ctc.runs.saved import load_run

    urdf = tmp_path / "desk.urdf"
    text = chain_urdf(2).replace('joint name="joint1"', 'joint name="desk_joint"')
    urdf.write_text(text.replace('joint name="joint2"', 'joint name="a,b"'))
    out = tmp_path / "run"
    argv = ["simulate", "--robot", str(urdf), "--duration", "0.1", "--out", str(out), "--quiet", "--no-figures"]
    assert main(argv) == 0
    assert main(["view", str(out), "--html", str(out / "replay.html")]) == 0
    assert (out / "replay.html").stat().st_size > 10_000
    assert load_run(out).result.v_names == ["desk_joint", "a,b"]
