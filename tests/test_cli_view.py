"""`ctc simulate --html/--view` and `ctc view RESULT_DIR`: the animation from the command line."""

from __future__ import annotations

import json
import re
import socket
import subprocess
import sys

import pytest

from ctc.cli import main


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
    assert str(tmp_path) in err and "record.csv" in err and "Traceback" not in err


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
