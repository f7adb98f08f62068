"""The command line as one program: one module per command, shared run flags, one road to a robot and a seed.

`simulate` and `compare` take the same run flags (compare too takes --engine), every command that takes a
robot takes --config, every --seed is read by one type, and --json means the same in every command.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

import ctc.cli
from ctc.cli import build_parser, main

CLI = Path(ctc.cli.__file__).resolve().parent


def subparsers() -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings}


def test_one_module_per_command_none_over_300_lines():
    """Each command is its own module of the ctc.cli package, none over 300 lines."""
    commands = set(subparsers())
    modules = {p.stem for p in CLI.glob("*.py")} - {"__init__", "__main__", "app", "common"}
    assert modules == commands
    sizes = {p.name: len(p.read_text().splitlines()) for p in CLI.glob("*.py")}
    assert max(sizes.values()) <= 300, sizes


def test_simulate_and_compare_share_one_set_of_run_flags():
    """The run flags of simulate and compare are one set (compare takes --engine); each keeps only its own extras."""
    parsers = subparsers()
    simulate, compare = flags(parsers["simulate"]), flags(parsers["compare"])
    own_simulate = {"--controller", "--record", "--record-every", "--html", "--view", "--rate", "--progress"}
    own_simulate.add("--geometry")  # an animation flag, as --html and --rate
    own_compare = {"--controllers"}
    assert simulate - own_simulate == compare - own_compare
    assert {"--engine", "--seed", "--payload", "--kp", "--wn", "--control-period"} <= compare


def test_compare_runs_on_the_engine_asked_for(tmp_path):
    """`ctc compare --engine python` runs each controller in the Python loop (compare.json says which engine ran)."""
    out = tmp_path / "cmp"
    argv = ["compare", "--controllers", "ctc,pd", "--duration", "0.05", "--no-figures", "--out", str(out)]
    assert main([*argv, "--engine", "python"]) == 0
    rows = json.loads((out / "compare.json").read_text())["rows"]
    assert [r["engine"] for r in rows] == ["python", "python"]
    assert main([*argv, "--engine", "kernel", "--force"]) == 0
    assert [r["engine"] for r in json.loads((out / "compare.json").read_text())["rows"]] == ["kernel", "kernel"]


ROBOT_COMMANDS = ["check", "simulate", "compare", "derive", "identify", "excite", "gains", "export", "analyze"]


def test_every_command_that_takes_a_robot_takes_config():
    """--robot and --config come together: the same robot flags on every command that loads a robot."""
    parsers = subparsers()
    with_robot = sorted(name for name, p in parsers.items() if "--robot" in flags(p))
    assert with_robot == sorted(ROBOT_COMMANDS)
    for name in with_robot:
        assert {"--config", "--gravity", "--lock", "--package-dir", "--balance-inertia"} <= flags(parsers[name]), name


@pytest.mark.parametrize("command", ROBOT_COMMANDS)
def test_the_robot_of_config_is_the_one_loaded(command, tmp_path, capsys):
    """Each robot command loads the robot its --config names (a missing URDF there is named, exit 2)."""
    config = tmp_path / "run.toml"
    config.write_text('[robot]\nsource = "no_such_arm.urdf"\n')
    extra = {"identify": [str(tmp_path), "--out", str(tmp_path / "o")], "excite": ["--out", str(tmp_path / "o")],
             "gains": ["--wn", "6", "--zeta", "1"]}  # fmt: skip
    argv = [command, *extra.get(command, []), "--config", str(config)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert f"ctc {command}: error:" in err and "no_such_arm.urdf" in err and len(err.strip().splitlines()) == 1


SEED_COMMANDS = ["check", "simulate", "compare", "excite", "export", "analyze"]


def test_every_seed_flag_is_read_by_one_type():
    """Every --seed in the command line is parsed by ctc.cli.common.seed (one rule: a whole number >= 0)."""
    from ctc.cli.common import seed

    parsers = subparsers()
    found = {}
    for name, p in parsers.items():
        for a in p._actions:
            if "--seed" in a.option_strings:
                found[name] = a.type
    assert sorted(found) == sorted(SEED_COMMANDS) and set(found.values()) == {seed}


@pytest.mark.parametrize("command", SEED_COMMANDS)
def test_a_negative_seed_is_refused_alike_everywhere(command, capsys):
    """--seed -1: exit 2 with the same reason in every command, before anything runs."""
    with pytest.raises(SystemExit) as exit_:
        main([command, "--seed", "-1", *(["--out", "x"] if command == "excite" else [])])
    assert exit_.value.code == 2
    assert "argument --seed: expected a whole number >= 0, got -1" in capsys.readouterr().err


JSON_ERRORS = {
    "check": ["check", "--robot", "no_such_arm.urdf", "--json"],
    "analyze": ["analyze", "--robot", "no_such_arm.urdf", "--json"],
    "gains": ["gains", "--wn", "6", "--json"],  # --wn without --zeta
    "robots": ["robots", "--json", "--no-such-flag"],
    "bench": ["bench", "--json", "--threads", "0"],
    "cache": ["cache", "empty", "--json"],  # no such action
}


def test_json_is_a_flag_of_the_same_meaning_in_every_command():
    """--json is a plain switch (no file name) wherever it appears; bench writes its file with --out."""
    parsers = subparsers()
    with_json = sorted(name for name, p in parsers.items() if "--json" in flags(p))
    assert with_json == sorted(JSON_ERRORS)
    for name in with_json:
        action = next(a for a in parsers[name]._actions if "--json" in a.option_strings)
        assert action.nargs == 0, name
    assert "--out" in flags(parsers["bench"])


@pytest.mark.parametrize("command", sorted(JSON_ERRORS))
def test_with_json_an_error_is_json_too(command, capsys):
    """Bad input under --json: exit 2, one line on stderr, and {"error", "exit_code": 2, "warnings"} on stdout."""
    try:
        code = main(JSON_ERRORS[command])
    except SystemExit as exit_:
        code = exit_.code
    out, err = capsys.readouterr()
    assert code == 2 and "error:" in err
    doc = json.loads(out)
    assert set(doc) == {"error", "exit_code", "warnings"} and doc["exit_code"] == 2 and doc["error"]


def test_a_reader_that_leaves_the_pipe_gets_no_traceback():
    """`ctc gains --json | head -c0`: the reader is gone before ctc writes; exit 141, nothing on stderr.

    (Was a BrokenPipeError traceback and 'Exception ignored ... BrokenPipeError' at exit.)
    """
    import os
    import subprocess
    import sys

    read, write = os.pipe()
    os.close(read)  # the reader has left before the command writes a byte
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "ctc.cli", "gains", "--wn", "6.3", "--zeta", "1", "--json"],
            stdout=write, stderr=subprocess.PIPE, text=True, timeout=600,
        )  # fmt: skip
    finally:
        os.close(write)
    assert proc.returncode == 141 and proc.stderr == "", proc.stderr
