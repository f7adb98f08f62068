"""`ctc gains`: a table or JSON of gains and specs per joint; impossible specs exit 2 with one line."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys

import pytest

from ctc.cli import main
from ctc.cli.common import parse_floats

KEYS = ["kp", "kd", "wn", "zeta", "overshoot_percent", "rise_time_s", "settling_time_s", "bandwidth_rad_s"]


def test_paper_wn_gives_the_printed_gains(capsys):
    """`ctc gains --wn 6.3246 --zeta 1` prints kp = 40.0006 and kd = 12.6492 (errata item 1) for both joints."""
    assert main(["gains", "--wn", "6.3246", "--zeta", "1"]) == 0
    out = capsys.readouterr().out
    header, *rows = out.strip().splitlines()
    assert "kp [1/s²]" in header and "settling 2% [s]" in header and "bandwidth -3dB [rad/s]" in header
    assert [row.split()[0] for row in rows] == ["joint1", "joint2"]  # the paper's arm's joints, was "0"
    for row in rows:
        cells = row.split()
        assert float(cells[1]) == pytest.approx(6.3246**2, rel=1e-6) and float(cells[2]) == pytest.approx(12.6492)


def test_rows_are_the_robots_joints(capsys):
    """--robot names the rows by the robot's joints (one number is every joint's); a wrong count is one line."""
    assert main(["gains", "--robot", "ur5", "--overshoot", "5", "--settling-time", "0.8"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()[1:]
    assert [row.split()[0] for row in rows] == [
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
    ]  # fmt: skip
    assert main(["gains", "--robot", "ur5", "--wn", "6,7", "--zeta", "1"]) == 2
    err = capsys.readouterr().err
    assert (
        err == "ctc gains: error: invalid --wn = [6.0, 7.0]: 2 values for the 6 joints of ur5: give one number or 6\n"
    )


def test_json_has_one_list_per_key_and_joint(capsys):
    """--json prints every spec as a list per joint; --wn 6,7 --zeta 1 gives kp = wn², kd = 2 wn."""
    assert main(["gains", "--wn", "6,7", "--zeta", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data.pop("warnings") == []  # as every --json: the warnings in the JSON, none here
    assert data.pop("joints") == ["joint1", "joint2"]
    assert list(data) == KEYS
    assert all(len(v) == 2 for v in data.values())
    assert data["kp"] == pytest.approx([36.0, 49.0]) and data["kd"] == pytest.approx([12.0, 14.0])
    assert data["overshoot_percent"] == [0.0, 0.0]
    # at zeta = 1 the -3 dB bandwidth is sqrt(sqrt(2) - 1) wn
    assert data["bandwidth_rad_s"] == pytest.approx([w * math.sqrt(math.sqrt(2) - 1) for w in (6, 7)], rel=1e-12)


def test_inverse_direction_from_kp_kd(capsys):
    """--kp 40 --kd 12.6 reports wn = sqrt(40) and zeta = 12.6/(2 sqrt 40)."""
    assert main(["gains", "--kp", "40", "--kd", "12.6", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["wn"] == pytest.approx([math.sqrt(40)] * 2)
    assert data["zeta"] == pytest.approx([12.6 / (2 * math.sqrt(40))] * 2)


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--overshoot", "5", "--settling-time", "1.5"], {"overshoot_percent": 5.0, "settling_time_s": 1.5}),
        (["--rise-time", "0.2", "--zeta", "0.7"], {"rise_time_s": 0.2, "zeta": 0.7}),
        (["--bandwidth", "5.6", "--zeta", "1"], {"bandwidth_rad_s": 5.6, "zeta": 1.0}),
    ],
)
def test_each_spec_pair_is_met(capsys, args, expected):
    """Each spec pair prints gains whose reported specs equal the ones asked for."""
    assert main(["gains", *args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    for key, value in expected.items():
        assert data[key][0] == pytest.approx(value, rel=1e-9)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--overshoot", "100", "--settling-time", "1"], "invalid overshoot_percent = 100.0"),
        (["--overshoot", "5", "--settling-time", "-1"], "invalid settling_time_s = -1.0"),
        (["--rise-time", "0.2", "--zeta", "0"], "invalid zeta = 0.0"),
        (["--bandwidth", "inf", "--zeta", "1"], "invalid bandwidth_rad_s = inf"),
        (["--kp", "40", "--kd", "0"], "invalid kd = 0.0"),
        (["--wn", "6,7", "--zeta", "1,1,1"], "expected 1 or 2 values"),
        (["--wn", "6"], "give exactly one of"),
        (["--wn", "6", "--zeta", "1", "--overshoot", "5"], "--wn --overshoot --zeta"),
        ([], "invalid options = 'none'"),
    ],
)
def test_impossible_specs_exit_2_with_one_line(capsys, args, words):
    """Impossible specs and bad flag combinations: one line on stderr naming the spec, exit 2, no traceback."""
    assert main(["gains", *args]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ctc gains: error: ") and words in lines[0]


def testparse_floats():
    """One number or a comma list parses to floats; empty items and words are refused."""
    assert parse_floats("6") == [6.0]
    assert parse_floats(" 6, 7.5 ,1e-3") == [6.0, 7.5, 0.001]
    for bad in ("", "6,", "6,,7", "fast", "6;7"):
        with pytest.raises(argparse.ArgumentTypeError, match="comma-separated"):
            parse_floats(bad)


def test_unparsable_number_is_argparse_exit_2(capsys):
    """A malformed list is an argparse error: exit 2 naming the flag."""
    with pytest.raises(SystemExit) as exc:
        main(["gains", "--wn", "6,x", "--zeta", "1"])
    assert exc.value.code == 2
    assert "argument --wn" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--wn", "1", "--zeta", "1e-30"], "invalid zeta = 1e-30: joint 0: expected 1e-09 <= zeta <= 1e+09"),
        (["--kp", "1e-300", "--kd", "1e-300"], "invalid kp = 1e-300: joint 0: expected 1e-200 <= kp <= 1e+200"),
        (["--kp", "1", "--kd", "1e-300"], "invalid kd = 1e-300: joint 0: expected 2e-09 <= kd <= 2e+09"),
    ],
)
def test_specs_that_looped_for_ever_exit_2_quickly_naming_the_range(args, words):
    """Specs outside the exact range (they used to loop for ever) exit 2 within 60 s, one line naming the range."""
    code = f"import sys; from ctc.cli import main; sys.exit(main({['gains', *args]!r}))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ctc gains: error: ") and words in lines[0], proc.stderr
