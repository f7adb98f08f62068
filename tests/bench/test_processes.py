"""Whole-process figures: a command's own peak RSS and exit code, whatever the size of the process that asks."""

from __future__ import annotations

import subprocess
import sys

import pytest

from ctc.bench.processes import run_child

ALLOCATE = "x = bytearray({mb} * 2**20); x[::4096] = b'1' * len(x[::4096])"  # touches every page


def test_peak_rss_is_the_commands_own_not_the_callers():
    """A tiny command reports tens of MB even from a caller holding 300 MB; one touching 200 MB reports >= 200 MB."""
    ballast = bytearray(300 * 2**20)
    ballast[::4096] = b"1" * len(ballast[::4096])  # this process's RSS is now > 300 MB
    small = run_child([sys.executable, "-c", "pass"])
    big = run_child([sys.executable, "-c", ALLOCATE.format(mb=200)])
    assert small.rss_mb < 100, small
    assert 200 <= big.rss_mb < 300, big
    assert small.wall_s > 0 and small.cpu_s > 0
    del ballast


def test_a_failing_command_raises_with_its_exit_code_and_stderr():
    """A command that exits non-zero raises CalledProcessError with its code and the end of its stderr."""
    with pytest.raises(subprocess.CalledProcessError) as err:
        run_child([sys.executable, "-c", "import sys; sys.stderr.write('broken here'); sys.exit(3)"])
    assert err.value.returncode == 3 and "broken here" in err.value.stderr
