"""Bad input, faults and long runs (issue 7): one clear line naming the item, exit 2, nothing lost.

Every input class of the issue goes once through the ``ctc`` command (``ctc.cli.main``): exit
code 2 (1 for a run that diverged: a run failing on its own terms), exactly one line on stderr
besides warnings, no traceback, and the message names the offending item. Where no other test
module covers a class at the library level, the specific :class:`~ctc.exceptions.CtcError`
subclass is asserted here too.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from ctc.cli import main
from ctc.controller import ComputedTorque
from ctc.exceptions import CtcError, InvalidConfig, InvalidGain, InvalidTrajectory, SimulationDiverged
from ctc.gains import Gains
from ctc.record.result import SimulationResult
from ctc.runs.folder import MANIFEST
from ctc.runs.run import build_run
from ctc.simulation import simulate
from ctc.spec.run_spec import RunSpec

# ------------------------------------------------------------ helpers


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    """Run ``ctc ARGV``; return (exit code, stdout, stderr)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def error_line(err: str, command: str) -> str:
    """The single error line of ``err`` (warning lines aside); fails on a traceback or more lines."""
    assert "Traceback" not in err, err
    lines = [ln for ln in err.splitlines() if not ln.startswith(f"ctc {command}: warning: ")]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"ctc {command}: error: "), lines[0]
    return lines[0]


def refused(capsys, command: str, *argv: str, code: int = 2) -> str:
    """Run ``ctc COMMAND ARGV`` expecting a refusal; return the error line."""
    got, _, err = cli(capsys, command, *argv)
    assert got == code, err
    return error_line(err, command)


def short_run(tmp_path: Path, *argv: str) -> list[str]:
    """``simulate`` arguments for a 10 ms run into tmp_path/out, quiet, no figures."""
    return ["--out", str(tmp_path / "out"), "--duration", "0.01", "--quiet", "--no-figures", *argv]


def toml(tmp_path: Path, text: str, name: str = "run.toml") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# ------------------------------------------------------------ tiny URDFs

ROD = 'ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"'


def link(name: str, mass: str = "1", inertia: str = ROD, inertial: bool = True, visual: str = "") -> str:
    body = f'<inertial><origin xyz="0 0 -0.1"/><mass value="{mass}"/><inertia {inertia}/></inertial>' * inertial
    return f'<link name="{name}">{body}{visual}</link>'


def joint(name: str, parent: str, child: str, kind: str = "revolute") -> str:
    limit = '<limit lower="-3" upper="3" effort="10" velocity="5"/>' if kind != "fixed" else ""
    return (
        f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 -0.3"/><axis xyz="0 1 0"/>{limit}</joint>'
    )


def robot(*items: str) -> str:
    return '<robot name="r">' + "".join(items) + "</robot>"


def arm(*extra: str, **l2) -> str:
    """A two-joint arm: base, j1, l1, j2, l2 (revolute), plus ``extra`` elements; ``l2`` overrides the second link."""
    links = [link("base", inertial=False), link("l1"), link("l2", **l2)]
    return robot(*links, joint("j1", "base", "l1"), joint("j2", "l1", "l2"), *extra)


MESH = '<visual><geometry><mesh filename="meshes/gone.stl"/></geometry></visual>'

#: (case, URDF text or None for no file, needles the message must hold besides the file name).
BAD_URDFS = [
    ("missing file", None, ["no such file"]),
    ("not XML", '<robot name="r">\n<link name="a">\n</robot>', ["not XML", "line 3", "column"]),
    ("XML but not a robot", "<html><body/></html>", ["<robot>", "<html>"]),
    ("joint to a missing link", arm(joint("j3", "l2", "ghost")), ["'j3'", "'ghost'", "does not exist"]),
    ("cycle, no root", robot(link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a")), ["cycle"]),
    (
        "cycle beside the root",
        arm(link("c"), link("d"), joint("j3", "c", "d"), joint("j4", "d", "c")),
        ["(a cycle): c, d"],
    ),
    ("no movable joint", robot(link("base"), link("l1"), joint("j1", "base", "l1", "fixed")), ["no movable joint"]),
    ("negative mass", arm(mass="-2.5"), ["'l2'", "mass", "-2.5"]),
    ("NaN mass", arm(mass="nan"), ["'l2'", "mass", "nan"]),
    (
        "inertia not PSD",
        arm(inertia='ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="-0.01"'),
        ["'l2'", "positive semi-definite"],
    ),
    (
        "inertia breaks the triangle inequality",
        arm(inertia='ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.5"'),
        ["'l2'", "triangle inequality", "0.1 + 0.1 < 0.5"],
    ),
    (
        "movable joint moving no mass",
        arm(link("l3", inertial=False), joint("j3", "l2", "l3")),
        ["'j3'", "moves no mass", "M(q) is singular"],
    ),
]


@pytest.mark.parametrize("command", ["check", "simulate"])
@pytest.mark.parametrize(("case", "text", "needles"), BAD_URDFS, ids=[c[0] for c in BAD_URDFS])
def test_bad_urdf_is_one_line_naming_file_and_item(tmp_path, capsys, command, case, text, needles):
    """Each class of bad URDF: exit 2, one line naming the file and the link or joint concerned."""
    path = tmp_path / "bad.urdf"
    if text is not None:
        path.write_text(text)
    extra = short_run(tmp_path) if command == "simulate" else []
    line = refused(capsys, command, "--robot", str(path), *extra)
    assert str(path) in line
    for needle in needles:
        assert needle in line, line
    assert line.count("column") <= 1  # a place is said once
    assert not (tmp_path / "out").exists()


def test_folder_given_as_urdf(tmp_path, capsys):
    """A folder passed as the robot file is refused by name."""
    folder = tmp_path / "robot.urdf"
    folder.mkdir()
    line = refused(capsys, "check", "--robot", str(folder))
    assert str(folder) in line and "is a folder" in line


def test_unreadable_urdf(tmp_path, capsys, monkeypatch):
    """A file the OS refuses to read: exit 2, the file and the OS reason."""
    path = tmp_path / "r.urdf"
    path.write_text(arm())

    def deny(self):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", deny)
    line = refused(capsys, "check", "--robot", str(path))
    assert str(path) in line and "cannot read it: Permission denied" in line


def test_massless_frame_link_carrying_nothing_is_fine(tmp_path, capsys):
    """A massless link on a fixed joint (a tool frame) loads and runs: exit 0, nothing on stderr."""
    path = tmp_path / "tool.urdf"
    path.write_text(arm(link("tool", inertial=False), joint("tool_joint", "l2", "tool", "fixed")))
    code, _, err = cli(capsys, "simulate", "--robot", str(path), *short_run(tmp_path))
    assert code == 0 and err == ""
    assert (tmp_path / "out" / "record.parquet").is_file()


@pytest.mark.parametrize("command", ["check", "simulate"])
def test_missing_mesh_warns_and_continues(tmp_path, capsys, command):
    """A missing mesh file is a warning (one line naming link and file), not an error: exit 0; --quiet drops it."""
    path = tmp_path / "mesh.urdf"
    path.write_text(arm(visual=MESH))
    extra = ["--samples", "20"] if command == "check" else [a for a in short_run(tmp_path) if a != "--quiet"]
    code, _, err = cli(capsys, command, "--robot", str(path), *extra)
    assert code == 0 and "Traceback" not in err
    (line,) = err.splitlines()
    assert line.startswith(f"ctc {command}: warning: ") and str(path) in line
    assert "'l2'" in line and "meshes/gone.stl" in line and "visuals will be skipped" in line
    again = ["--quiet"] + (["--force"] if command == "simulate" else [])
    assert cli(capsys, command, "--robot", str(path), *extra, *again)[::2] == (0, "")


# ------------------------------------------------------------ robot names


@pytest.mark.parametrize("command", ["check", "simulate"])
@pytest.mark.parametrize(("name", "match"), [("pand", "panda"), ("two_lnk", "two_link"), ("ur5e_x", "ur5")])
def test_unknown_robot_name_lists_close_matches(tmp_path, capsys, command, name, match):
    """An unknown robot name: exit 2, the name and its close matches."""
    extra = short_run(tmp_path) if command == "simulate" else []
    line = refused(capsys, command, "--robot", name, *extra)
    assert f"unknown robot {name!r}" in line and "did you mean one of:" in line and match in line


# ------------------------------------------------------------ gains and specs

BAD_GAINS = [
    ("kp of wrong length", ["--kp", "40,40,40"], ["invalid kp = [40.0, 40.0, 40.0]", "nv = 2", "got (3,)"]),
    ("kd of wrong length", ["--kd", "1,2,3"], ["invalid kd = [1.0, 2.0, 3.0]", "got (3,)"]),
    ("negative kp", ["--kp", "-1"], ["invalid kp = -1.0", "joint 0", "> 0"]),
    ("zero kd on one joint", ["--kd", "12,0"], ["invalid kd = 0.0", "joint 1", "> 0"]),
    ("NaN kp", ["--kp", "nan"], ["'controller.kp'", "finite", "got nan"]),
    ("inf kp", ["--kp", "inf"], ["'controller.kp'", "finite", "got inf"]),
    ("inf kd on one joint", ["--kd", "5,inf"], ["'controller.kd[1]'", "finite", "got inf"]),
    ("negative wn", ["--wn", "-5", "--zeta", "1"], ["invalid wn = -5.0", "joint 0"]),
    ("zero zeta", ["--wn", "5", "--zeta", "0"], ["invalid zeta = 0.0", "damping ratio > 0"]),
    ("wn without zeta", ["--wn", "5"], ["'controller.zeta'", "wn and zeta go together"]),
    ("wn and zeta of other lengths", ["--wn", "5,6,7", "--zeta", "1,1"], ["invalid zeta = [1.0, 1.0]", "1 or 3"]),
]


@pytest.mark.parametrize(("case", "argv", "needles"), BAD_GAINS, ids=[c[0] for c in BAD_GAINS])
def test_bad_gain_flags_name_the_gain_and_value(tmp_path, capsys, case, argv, needles):
    """Gains of the wrong length, ≤ 0, NaN/inf, or specs that cannot be met: exit 2, gain and value named."""
    line = refused(capsys, "simulate", *short_run(tmp_path, *argv))
    for needle in needles:
        assert needle in line, line


BAD_GAIN_MATRICES = [
    ("non-symmetric", "[[40.0, 1.0], [0.0, 40.0]]", ["invalid kp = [[40.0, 1.0], [0.0, 40.0]]", "symmetric"]),
    ("indefinite", "[[1.0, 2.0], [2.0, 1.0]]", ["invalid kp", "positive definite", "smallest eigenvalue -1"]),
    ("wrong shape", "[[40.0, 0.0, 0.0], [0.0, 40.0, 0.0]]", ["invalid kp", "got (2, 3)"]),
    ("ragged", "[[40.0, 0.0], [0.0]]", ["invalid kp = [[40.0, 0.0], [0.0]]", "expected a number"]),
    ("not a number", '"stiff"', ["'controller.kp'", "got str 'stiff'"]),
]


@pytest.mark.parametrize(("case", "value", "needles"), BAD_GAIN_MATRICES, ids=[c[0] for c in BAD_GAIN_MATRICES])
def test_bad_gain_matrix_in_config(tmp_path, capsys, case, value, needles):
    """A K_p matrix that is not symmetric positive definite (nv × nv) in a config: exit 2, named."""
    cfg = toml(tmp_path, f"[controller]\nkp = {value}\n")
    line = refused(capsys, "simulate", "--config", cfg, *short_run(tmp_path))
    for needle in needles:
        assert needle in line, line


@pytest.mark.parametrize(
    ("argv", "needles"),
    [
        (["--overshoot", "120", "--settling-time", "1"], ["invalid overshoot_percent = 120.0", "< 100"]),
        (["--rise-time", "-0.5", "--zeta", "1"], ["invalid rise_time_s = -0.5", "> 0"]),
        (["--bandwidth", "10", "--zeta", "nan"], ["invalid zeta = nan", "finite"]),
        (["--wn", "5"], ["invalid options = '--wn'", "give exactly one of"]),
    ],
)
def test_impossible_specs_in_ctc_gains(capsys, argv, needles):
    """`ctc gains` with specs no gains can meet, or an incomplete pair: exit 2, the spec named."""
    line = refused(capsys, "gains", *argv)
    for needle in needles:
        assert needle in line, line


# ------------------------------------------------------------ trajectories (from a config file)

QUINTIC_OUT = '[trajectory]\nkind = "quintic"\nq_start = 0.0\nq_end = [3.5, 1.0]\nduration = 1.0\n'
BAD_TRAJECTORIES = [
    (
        "waypoint times not increasing",
        '[trajectory]\nkind = "waypoints"\ntimes = [0.0, 1.0, 1.0]\npositions = [[0.0, 0.0], [0.5, 0.5], [1.0, 1.0]]\n',
        ["config 'trajectory': times", "strictly increasing", "times[1] = 1.0 then times[2] = 1.0"],
    ),
    (
        "NaN waypoint",
        '[trajectory]\nkind = "waypoints"\ntimes = [0.0, 1.0]\npositions = [[0.0, 0.0], [nan, 0.5]]\n',
        ["config 'trajectory': positions", "finite", "nan"],
    ),
    (
        "infinite quintic end",
        '[trajectory]\nkind = "quintic"\nq_start = 0.0\nq_end = inf\nduration = 1.0\n',
        ["config 'trajectory': q_end", "finite", "inf"],
    ),
    (
        "desired motion outside the joint limits",
        QUINTIC_OUT,
        ["leaves the limits of 'two_link'", "joint 0 (joint1)", "q_des = 3.5", "upper limit 3.14159", "--allow-limits"],
    ),
]


@pytest.mark.parametrize(("case", "text", "needles"), BAD_TRAJECTORIES, ids=[c[0] for c in BAD_TRAJECTORIES])
def test_bad_trajectory_in_config(tmp_path, capsys, case, text, needles):
    """Non-finite values, times not increasing, a motion outside the limits: exit 2, the item named."""
    cfg = toml(tmp_path, text + "[simulation]\nduration = 1.0\n")
    line = refused(capsys, "simulate", "--config", cfg, "--out", str(tmp_path / "out"), "--quiet")
    for needle in needles:
        assert needle in line, line
    assert not (tmp_path / "out").exists()


def test_allow_limits_runs_and_warns(tmp_path, capsys):
    """The same motion with --allow-limits runs (exit 0) and prints the violation as a warning on stderr."""
    cfg = toml(tmp_path, QUINTIC_OUT + "[simulation]\nduration = 1.0\n")
    out = tmp_path / "out"
    argv = ["--config", cfg, "--out", str(out), "--no-figures", "--allow-limits"]
    code, _, err = cli(capsys, "simulate", *argv)
    assert code == 0 and "Traceback" not in err
    (line,) = err.splitlines()
    assert line.startswith("ctc simulate: warning: desired motion outside the limits (--allow-limits): ")
    assert "joint 0 (joint1): q_des = 3.5" in line and "above the upper limit 3.14159" in line
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["limit_warnings"] == [line.split("(--allow-limits): ")[1]]


# ------------------------------------------------------------ config files

BAD_CONFIGS = [
    (
        "unknown section",
        "[simulaton]\ndt = 0.001\n",
        ["'simulaton'", "unknown section", "valid: robot, controller, trajectory, plant, sensor, simulation"],
    ),
    (
        "unknown key",
        "[simulation]\nduraton = 1.0\n",
        ["'simulation.duraton'", "unknown key", "simulation.duration", "simulation.dt"],
    ),
    ("wrong type", '[simulation]\ndt = "fast"\n', ["'simulation.dt'", "got str 'fast'"]),
    ("bool for a number", "[simulation]\nduration = true\n", ["'simulation.duration'", "got bool True"]),
    ("not a table", "simulation = 3\n", ["'simulation'", "expected a table"]),
    ("TOML syntax error", "[simulation\ndt = 0.001\n", ["run.toml", "not valid TOML", "line 1"]),
    (
        "quintic without q_end",
        '[trajectory]\nkind = "quintic"\nq_start = 0.0\nduration = 1.0\n',
        ["'trajectory.q_end'", "missing", "valid: kind, q_start, q_end, duration"],
    ),
    ("trajectory without kind", "[trajectory]\nq_end = 1.0\n", ["'trajectory.kind'", "missing", "quintic"]),
    ("unknown trajectory kind", '[trajectory]\nkind = "spline"\n', ["'trajectory.kind'", "'spline'", "waypoints"]),
    (
        "unknown trajectory key",
        '[trajectory]\nkind = "quintic"\nq_start = 0.0\nq_end = 1.0\nduration = 1.0\nspeed = 2\n',
        ["'trajectory.speed'", "valid: kind, q_start, q_end"],
    ),
    (
        "per-joint list of the wrong length",
        '[trajectory]\nkind = "quintic"\nq_start = [0.0, 0.0, 0.0]\nq_end = 1.0\nduration = 1.0\n',
        ["'trajectory.q_start'", "expected 2 values", "got 3"],
    ),
    (
        "unknown controller",
        '[controller]\nkind = "lqr"\n',
        ["'controller.kind'", "'lqr'", "valid: ctc, feedforward, pd, pd_gravity, adaptive"],
    ),
    ("kp and wn both", "[controller]\nkp = 40.0\nwn = 6.0\nzeta = 1.0\n", ["'controller'", "not both"]),
    ("lock not a list", '[robot]\nlock = "joint1"\n', ["'robot.lock'", "list of joint names"]),
    # wrong types inside lists and tables (hardening issue, item 9): tracebacks before
    ("a string in q0", '[simulation]\nq0 = ["a", 1.0]\n', ["'simulation.q0[0]'", "expected a number", "str 'a'"]),
    ("a list in v0", "[simulation]\nv0 = [[1.0], 2.0]\n", ["'simulation.v0[0]'", "expected a number", "[1.0]"]),
    ("a bool in q0", "[simulation]\nq0 = [true, 0.0]\n", ["'simulation.q0[0]'", "bool True"]),
    ("numbers in lock", "[robot]\nlock = [1, 2]\n", ["'robot.lock[0]'", "expected a string", "int 1"]),
    ("a number in package_dirs", "[robot]\npackage_dirs = [1]\n", ["'robot.package_dirs[0]'", "expected a string"]),
    ("a list as trajectory kind", '[trajectory]\nkind = ["a"]\n', ["'trajectory.kind'", "trajectory name", "['a']"]),
    (
        "a table in a gain row",
        "[controller]\nkp = [[1.0, {a = 1}]]\n",
        ["'controller.kp[0][1]'", "expected a number", "dict"],
    ),
    ("a table for q0", "[simulation.q0]\na = 1\n", ["'simulation.q0'", "expected a list of numbers", "dict"]),
    ("an integer beyond floats", "[simulation]\nduration = 1" + "0" * 400 + "\n", ["'simulation.duration'", "401"]),
    (
        "an integer beyond floats in the trajectory",
        '[trajectory]\nkind = "quintic"\nq_start = 0.0\nq_end = 1' + "0" * 400 + "\nduration = 1.0\n",
        ["'trajectory.q_end'", "float range"],
    ),
]


@pytest.mark.parametrize(("case", "text", "needles"), BAD_CONFIGS, ids=[c[0] for c in BAD_CONFIGS])
def test_bad_config_names_key_path_and_valid_keys(tmp_path, capsys, case, text, needles):
    """Unknown keys, wrong types, syntax errors, missing or mis-sized values: exit 2, key path named."""
    cfg = toml(tmp_path, text)
    line = refused(capsys, "simulate", "--config", cfg, *short_run(tmp_path))
    for needle in needles:
        assert needle in line, line


def test_missing_config_file(tmp_path, capsys):
    """A config path that does not exist is named."""
    path = tmp_path / "nope.toml"
    line = refused(capsys, "simulate", "--config", str(path), *short_run(tmp_path))
    assert str(path) in line and "no such config file" in line


@pytest.mark.parametrize(
    ("data", "key", "valid"),
    [
        ({"simulaton": {}}, "simulaton", ("robot", "controller", "trajectory", "plant", "sensor", "simulation")),
        (
            {"robot": {"sorce": "x"}},
            "robot.sorce",
            tuple(f"robot.{k}" for k in ("source", "gravity", "lock", "package_dirs", "balance_inertia", "mimic")),
        ),
        ({"simulation": {"dt": "fast"}}, "simulation.dt", ()),
        ({"simulation": {"dt": math.inf}}, "simulation.dt", ()),
        ({"simulation": {"allow_limits": 1}}, "simulation.allow_limits", ()),
        ({"controller": {"kp": None}}, "controller.kp", ()),
        ({"robot": 1.0}, "robot", ()),
    ],
)
def test_config_from_dict_raises_invalid_config(data, key, valid):
    """Library: RunSpec.from_dict's InvalidConfig carries the key path and the valid keys, and says them."""
    with pytest.raises(InvalidConfig, match=re.escape(f"config {key!r}")) as info:
        RunSpec.from_dict(data)
    assert info.value.key == key and info.value.valid == valid
    assert all(v in str(info.value) for v in valid)


@pytest.mark.parametrize(
    ("content", "match"),
    [(b"[simulation\n", "not valid TOML"), (b"\xff\xfe[simulation]\n", "cannot read it"), (None, "no such config")],
)
def test_load_config_refuses_unreadable_files(tmp_path, content, match):
    """Library: RunSpec.load of bad TOML, bytes not UTF-8 or a missing file raises InvalidConfig naming the file."""
    path = tmp_path / "run.toml"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(InvalidConfig, match=match) as info:
        RunSpec.load(path)
    assert info.value.key == str(path)


def test_build_run_names_the_trajectory_table():
    """Library: a value the trajectory refuses is an InvalidTrajectory that names the config table and key."""
    table = {"trajectory": {"kind": "quintic", "q_start": 0.0, "q_end": 1.0, "duration": -1.0}}
    with pytest.raises(InvalidTrajectory, match=r"config 'trajectory': duration.*-1\.0"):
        build_run(RunSpec.from_dict(table))  # refused as the spec is read, or at the latest when the run is built


# ------------------------------------------------------------ simulation settings

BAD_SETTINGS = [
    ("zero step", ["--dt", "0"], ["dt", "finite positive", "got 0.0"]),
    ("negative step", ["--dt", "-0.001"], ["dt", "got -0.001"]),
    ("NaN step", ["--dt", "nan"], ["dt", "got nan"]),
    ("zero duration", ["--duration", "0"], ["duration", "got 0.0"]),
    ("infinite duration", ["--duration", "inf"], ["duration", "got inf"]),
    ("duration not a whole number of steps", ["--duration", "0.0105"], ["duration 0.0105 s", "dt = 0.001 s"]),
    ("control period not a multiple", ["--control-period", "0.0015"], ["control_period 0.0015 s", "nearest: 0.002"]),
    ("negative control period", ["--control-period", "-0.01"], ["control_period", "got -0.01"]),
    ("NaN control period", ["--control-period", "nan"], ["control_period", "got nan"]),
    ("NaN initial error", ["--initial-error", "nan"], ["initial_error", "got nan"]),
    ("NaN gravity", ["--gravity", "nan"], ["'robot.gravity'", "got nan"]),
    # inputs whose results are not finite, and runs too large for the memory (hardening issue, items 9, 12)
    ("gravity whose magnitude overflows", ["--gravity", "1e200"], ["'robot.gravity'", "|g| = inf", "finite"]),
    ("a step of 1e-300 s", ["--dt", "1e-300"], ["1e+298 steps", "memory budget", "--duration", "--dt"]),
    ("a duration of 1e9 s", ["--duration", "1e9"], ["1e+12 steps", "255 TiB", "memory budget", "--duration"]),
    ("steps beyond a float", ["--duration", "1e200", "--dt", "1e-200"], ["inf steps", "memory budget"]),
]


@pytest.mark.parametrize(("case", "argv", "needles"), BAD_SETTINGS, ids=[c[0] for c in BAD_SETTINGS])
def test_bad_simulation_settings(tmp_path, capsys, case, argv, needles):
    """A step or duration ≤ 0 or non-finite, a control period not a multiple of the step: exit 2, named."""
    base = short_run(tmp_path)
    if "--duration" in argv:
        i = base.index("--duration")
        del base[i : i + 2]
    line = refused(capsys, "simulate", *base, *argv)
    for needle in needles:
        assert needle in line, line
    assert not (tmp_path / "out").exists()


def test_initial_state_of_wrong_length(tmp_path, capsys):
    """q0 in the config with the wrong number of entries: exit 2, expected vs got."""
    cfg = toml(tmp_path, "[simulation]\nq0 = [0.0]\n")
    line = refused(capsys, "simulate", "--config", cfg, *short_run(tmp_path))
    assert "initial state" in line and "expected q0 (2,)" in line and "got (1,)" in line


# ------------------------------------------------------------ divergence

DIVERGED = re.compile(r"the run diverged at t = ([0-9.]+) s \(step (\d+) of 10000\): \|v\| > 1000 rad/s at joint[12]")


def test_divergent_run_stops_with_when_and_where_and_keeps_the_record(tmp_path, capsys):
    """K_p = 1e6 held for 10 ms diverges: exit 1, one line with t and the joint, readable partial files."""
    out = tmp_path / "out"
    stiff = ["--kp", "1e6", "--kd", "2000", "--control-period", "0.01"]
    line = refused(capsys, "simulate", *stiff, "--out", str(out), "--quiet", code=1)
    match = DIVERGED.search(line)
    assert match, line
    t_bad, step = float(match.group(1)), int(match.group(2))
    assert f"partial record in {out}" in line
    summary = json.loads((out / "summary.json").read_text())
    manifest = json.loads((out / MANIFEST).read_text())
    assert summary["status"] == "diverged" and manifest["status"] == "diverged"
    rec = SimulationResult.load(out)
    assert len(rec.t) == step == summary["steps"] + 1
    assert rec.t[-1] == pytest.approx(t_bad - 1e-3) and np.all(np.isfinite(rec.q)) and np.all(np.isfinite(rec.tau))
    assert 0 < t_bad < 1.0  # a stiff sampled loop blows up within a few holds


def test_divergence_names_the_joint_and_overflows_quietly(two_link):
    """Library: absurd gains overflow to inf/NaN without a RuntimeWarning; the error names the joint."""
    stiff = ComputedTorque(two_link, Gains.from_values(1e300, 1.0, 2))
    with pytest.raises(SimulationDiverged, match="not finite at joint1") as info:
        simulate(two_link, stiff, duration=0.1, initial_error=0.1)
    assert info.value.joint == "joint1" and info.value.step == 1 and len(info.value.result.t) == 1


def test_divergence_before_the_first_row(two_link):
    """Library: a start faster than the bound diverges at step 0, names the joint, and says nothing was recorded."""
    with pytest.raises(SimulationDiverged, match=r"at joint2 \(2000 rad/s\); nothing was recorded") as info:
        simulate(two_link, duration=0.1, v0=[0.0, 2000.0])
    assert info.value.joint == "joint2" and info.value.time == 0.0 and len(info.value.result.t) == 0


# ------------------------------------------------------------ output folders


def run_into(capsys, out: Path, *argv: str) -> tuple[int, str]:
    code, _, err = cli(capsys, "simulate", "--out", str(out), "--duration", "0.02", "--quiet", *argv)
    return code, err


def test_foreign_folder_refused_without_force_accepted_with_it(tmp_path, capsys):
    """A folder holding a file ctc did not write: exit 2 naming folder and file; --force writes beside it."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code, err = run_into(capsys, out, "--no-figures")
    assert code == 2
    line = error_line(err, "simulate")
    assert str(out) in line and "notes.txt" in line and "--force" in line
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    code, err = run_into(capsys, out, "--no-figures", "--force")
    assert code == 0 and err == ""
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["files"] == ["config.toml", "record.parquet", "summary.json"]
    assert (out / "notes.txt").read_text() == "mine"


def test_second_run_replaces_the_first_as_a_whole(tmp_path, capsys):
    """A run with figures, then one without: the figures are gone and the manifest lists exactly the files."""
    out = tmp_path / "out"
    assert run_into(capsys, out) == (0, "")
    assert (out / "torques.png").is_file()
    assert run_into(capsys, out, "--no-figures", "--duration", "0.01") == (0, "")
    on_disk = sorted(p.name for p in out.iterdir())
    manifest = json.loads((out / MANIFEST).read_text())
    assert (
        on_disk == sorted([MANIFEST, *manifest["files"]]) == [MANIFEST, "config.toml", "record.parquet", "summary.json"]
    )
    assert json.loads((out / "summary.json").read_text())["steps"] == 10
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no staging or old folder left beside it


def test_output_path_that_is_a_file(tmp_path, capsys):
    """--out naming an existing file: exit 2, the path named, the file untouched."""
    out = tmp_path / "results"
    out.write_text("not a folder")
    code, err = run_into(capsys, out, "--no-figures")
    assert code == 2
    line = error_line(err, "simulate")
    assert str(out) in line and "is a file" in line and out.read_text() == "not a folder"


# ------------------------------------------------------------ hypothesis: random gains

_ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True)
_SCALE = st.sampled_from([1e-300, 1e-3, 1.0, 40.0, 1e6, 1e150, 1e308])
_MATRIX = st.integers(1, 3).flatmap(
    lambda r: st.lists(st.lists(_ANY_FLOAT, min_size=1, max_size=3), min_size=r, max_size=r)
)


@st.composite
def _spd_like(draw) -> list[list[float]]:
    """A 2×2 matrix near the valid set: (A Aᵀ + c I)·scale, sometimes made non-symmetric."""
    a = np.array(draw(st.lists(st.floats(-10, 10), min_size=4, max_size=4))).reshape(2, 2)
    with np.errstate(over="ignore", invalid="ignore"):
        m = (a @ a.T + draw(st.floats(-1, 1)) * np.eye(2)) * draw(_SCALE)  # (2, 2)
    m[0, 1] += draw(st.sampled_from([0.0, 0.0, 1e-3, 1.0]))
    return m.tolist()


#: Positive scalars, positive 2-vectors and SPD-like 2×2 matrices: near the valid set for the two-link arm.
NEAR_VALID = st.one_of(_SCALE, st.lists(_SCALE, min_size=2, max_size=2), _spd_like())
#: Anything: near-valid values, any float, vectors of any length, random matrices, garbage.
GAIN_VALUES = st.one_of(
    NEAR_VALID,
    _ANY_FLOAT,
    st.lists(st.one_of(_ANY_FLOAT, _SCALE), max_size=4),
    _MATRIX,
    st.sampled_from([None, "40", [1.0, "x"], [[1.0, 2.0], [3.0]], np.ones((2, 2, 2))]),
)
#: Near-valid three times out of four, so that many runs get to simulate.
MOSTLY_NEAR_VALID = st.sampled_from([True, True, True, False]).flatmap(lambda near: NEAR_VALID if near else GAIN_VALUES)
HYPO = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@HYPO
@given(kp=GAIN_VALUES, kd=GAIN_VALUES, nv=st.integers(1, 3))
@example(kp=math.inf, kd=1.0, nv=2)  # inf * I once gave NaN and a RuntimeWarning
def test_random_gains_work_or_raise_invalid_gain(kp, kd, nv):
    """Gains.from_values on anything: a valid SPD pair of (nv, nv) matrices, or InvalidGain."""
    try:
        g = Gains.from_values(kp, kd, nv)
    except InvalidGain:
        event("refused")
        return
    event("accepted")
    for k in (g.kp, g.kd):
        assert k.shape == (nv, nv) and np.all(np.isfinite(k))
        assert np.max(np.abs(k - k.T)) <= 1e-9 * np.max(np.abs(k))  # symmetric to round-off at its scale
        assert np.linalg.eigvalsh(k)[0] > 0


@HYPO
@given(
    kp=MOSTLY_NEAR_VALID,
    kd=MOSTLY_NEAR_VALID,
    nv=st.sampled_from([2, 2, 2, 2, 2, 1, 3]),
    period=st.sampled_from([None, 0.001, 0.01]),
)
@example(kp=1e300, kd=1.0, nv=2, period=None)  # overflows to inf within a step
@example(kp=40.0, kd=12.6, nv=3, period=None)  # gains for another robot
def test_random_gains_in_a_simulation_work_or_raise_ctc_error(two_link, kp, kd, nv, period):
    """Random gains through ComputedTorque and simulate: a finite completed record, or a CtcError (never else)."""
    try:
        controller = ComputedTorque(two_link, Gains.from_values(kp, kd, nv))
        result = simulate(two_link, controller, duration=0.02, control_period=period, initial_error=0.1)
    except CtcError as err:
        event(type(err).__name__)
        return
    event("completed")
    assert result.status == "completed" and len(result.t) == 21
    assert np.all(np.isfinite(result.q)) and np.all(np.isfinite(result.tau))


# ------------------------------------------------------------ faults while writing the results


def _wrap_write_outputs(monkeypatch, before) -> None:
    """Make ``ctc simulate`` call ``before(out)`` just before it writes its first file (``out``: the RunDir)."""
    from ctc.runs.folder import RunDir

    real = RunDir.write_text
    calls = []

    def wrapped(self, *args, **kwargs):
        if not calls:
            calls.append(self)
            before(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(RunDir, "write_text", wrapped)


def test_ctrl_c_during_the_run_says_where_the_record_is(tmp_path, capsys, monkeypatch):
    """SIGINT at step 100 (sent from the progress callback): exit 130, the time and the folder, valid files."""
    import os
    import signal

    import ctc.cli

    class InterruptAt100:
        def __init__(self, *args) -> None:
            pass

        def __call__(self, k: int, n: int) -> None:
            if k == 100:
                os.kill(os.getpid(), signal.SIGINT)

    monkeypatch.setattr(ctc.cli.simulate, "ProgressBar", InterruptAt100)
    out = tmp_path / "out"
    code, err = run_into(capsys, out, "--duration", "10", "--no-figures", "--engine", "python")
    assert code == 130 and "Traceback" not in err
    (line,) = err.splitlines()
    match = re.fullmatch(r"ctc simulate: interrupted at t = ([0-9.]+) s; partial record in (.+)", line)
    assert match and match.group(2) == str(out), line
    rec = SimulationResult.load(out)
    assert rec.t[-1] == pytest.approx(float(match.group(1))) and 100 <= len(rec.t) <= 10_000
    assert json.loads((out / "summary.json").read_text())["status"] == "interrupted"
    assert json.loads((out / MANIFEST).read_text())["status"] == "interrupted"


def test_ctrl_c_while_writing_finishes_the_files_first(tmp_path, capsys, monkeypatch):
    """SIGINT arriving as the figures are written: exit 130, and every file is there and whole."""
    import os
    import signal

    _wrap_write_outputs(monkeypatch, lambda out: os.kill(os.getpid(), signal.SIGINT))
    out = tmp_path / "out"
    code, err = run_into(capsys, out)
    assert code == 130 and "Traceback" not in err
    (line,) = err.splitlines()
    assert line == f"ctc simulate: interrupted while writing the results; finished writing them first, in {out}"
    manifest = json.loads((out / MANIFEST).read_text())
    assert manifest["status"] == "completed" and manifest["missing"] == [] and "torques.png" in manifest["files"]
    assert len(SimulationResult.load(out).t) == 21
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Ctrl-C works again afterwards


def test_disk_error_while_writing_keeps_the_previous_run(tmp_path, capsys, monkeypatch):
    """An OSError while writing (disk full): exit 2, one line naming the folder; the previous run is intact."""
    out = tmp_path / "out"
    assert run_into(capsys, out, "--no-figures") == (0, "")
    before = (out / "record.parquet").read_bytes()

    def disk_full(out):
        raise OSError(28, "No space left on device")

    _wrap_write_outputs(monkeypatch, disk_full)
    code, err = run_into(capsys, out, "--no-figures", "--duration", "0.01")
    assert code == 2
    line = error_line(err, "simulate")
    assert f"cannot write the results in {out}" in line and "No space left on device" in line
    assert (out / "record.parquet").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # the staging folder is gone


def test_foreign_file_appearing_during_the_run_keeps_the_staged_run(tmp_path, capsys, monkeypatch):
    """A file dropped into --out while the run goes: exit 2 naming it; the finished run waits in staging."""
    out = tmp_path / "out"
    _wrap_write_outputs(monkeypatch, lambda run_dir: (out / "intruder.txt").write_text("x"))
    code, err = run_into(capsys, out, "--no-figures")
    assert code == 2
    line = error_line(err, "simulate")
    assert "intruder.txt" in line and "this run is kept in" in line
    staged = [p for p in tmp_path.iterdir() if p.name.startswith(".out.ctc-staging-")]
    assert len(staged) == 1 and (staged[0] / "record.parquet").is_file() and str(staged[0]) in line


def test_bad_animation_rate_leaves_no_staging_and_the_previous_run(tmp_path, capsys):
    """--html with --rate 0: exit 2 naming the rate; the previous run stays and no staging folder is left."""
    out = tmp_path / "out"
    assert run_into(capsys, out, "--no-figures") == (0, "")
    before = (out / "record.parquet").read_bytes()
    code, err = run_into(capsys, out, "--no-figures", "--html", str(out / "animation.html"), "--rate", "0")
    assert code == 2 and "'rate'" in error_line(err, "simulate")
    assert (out / "record.parquet").read_bytes() == before and not (out / "animation.html").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
