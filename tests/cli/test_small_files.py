"""Small text files are read as configs are: regular files of at most 8 MiB (issue 21, items 8 and the rest).

A ``--trajectory`` TOML file and a run folder's ``summary.json`` (read by ``ctc compare RUN_A RUN_B`` and by the
run folder's status) go through the one reader of configs: a FIFO is never opened for reading, a device never
read, a longer file refused with its size.
"""

from __future__ import annotations

import os
import subprocess
import sys

from ctc.budget import TOML_FILE_LIMIT
from ctc.cli import main


def test_a_trajectory_file_over_the_limit_is_refused_with_its_size(tmp_path, capsys):
    big = tmp_path / "motion.toml"
    big.write_text('kind = "quintic"\n' + "#" * (TOML_FILE_LIMIT + 1) + "\n")
    code = main(["simulate", "--trajectory", str(big), "--out", str(tmp_path / "out"), "--no-figures", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert str(big) in err[0] and f"{big.stat().st_size} bytes, more than" in err[0]


def test_a_trajectory_file_that_is_a_fifo_is_refused_without_waiting(tmp_path, capsys):
    fifo = tmp_path / "motion.toml"
    os.mkfifo(fifo)  # nobody ever writes: a reader that opened it for reading would wait for ever
    code = main(["simulate", "--trajectory", str(fifo), "--out", str(tmp_path / "out"), "--no-figures", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "not a regular file" in err[0], err


def test_compare_of_folders_whose_summary_is_a_fifo_ends(tmp_path):
    """A summary.json that is a FIFO is taken as missing (status "completed"): compare ends, exit 0."""
    for name in ("a", "b"):
        args = ["simulate", "--duration", "0.2", "--out", str(tmp_path / name), "--no-figures", "--quiet"]
        assert main(args) == 0
    (tmp_path / "a" / "summary.json").unlink()
    os.mkfifo(tmp_path / "a" / "summary.json")
    proc = subprocess.run(
        [sys.executable, "-m", "ctc.cli", "compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out",
         str(tmp_path / "cmp"), "--no-figures", "--quiet"],
        capture_output=True, text=True, timeout=600,  # a hang guard only: alone it ends in a few seconds
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
