"""Warnings of the ``ctc`` command (hardening issue, item 18): once each, in ctc's format, none with --quiet.

``ctc check --json`` carries them in its JSON, and answers bad input with a JSON error.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from strategies import chain_urdf

from ctc.cli import main

MESH = '<visual><geometry><mesh filename="meshes/gone.stl"/></geometry></visual>'


@pytest.fixture
def mesh_robot(tmp_path):
    """A two-joint chain whose first link names a mesh file that does not exist."""
    path = tmp_path / "mesh.urdf"
    path.write_text(chain_urdf(2).replace('<link name="link1">', f'<link name="link1">{MESH}', 1))
    return path


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_python_warnings_are_printed_once_in_ctcs_format(tmp_path, capsys, monkeypatch):
    """Warnings raised during a run (twice each) come out once, as 'ctc simulate: warning: ...'; --quiet drops them."""
    from ctc.runs.run import Run

    real = Run.simulate

    def noisy(self, progress=None, **kwargs):
        for _ in range(2):
            warnings.warn("the plant is tired", UserWarning, stacklevel=1)
            warnings.warn("the plant is tired", UserWarning, stacklevel=2)
            with np.errstate(over="warn"):
                _ = np.float64(1e308) * 10
        return real(self, progress, **kwargs)

    monkeypatch.setattr(Run, "simulate", noisy)
    argv = ["simulate", "--out", str(tmp_path / "out"), "--duration", "0.01", "--no-figures"]
    code, _, err = cli(capsys, *argv)
    assert code == 0
    assert err.splitlines() == [
        "ctc simulate: warning: the plant is tired",
        "ctc simulate: warning: overflow encountered in scalar multiply (RuntimeWarning)",
    ]
    assert cli(capsys, *argv, "--quiet")[::2] == (0, "")


def test_the_same_mesh_warning_of_loader_and_viewer_is_printed_once(mesh_robot, tmp_path, capsys):
    """A missing mesh, reported by the loader and again by the viewer (--html): one warning line about it.

    (The other line says what the animation shows instead: no <visual> loads.)
    """
    out = tmp_path / "out"
    argv = ["--robot", str(mesh_robot), "--duration", "0.05", "--no-figures", "--out", str(out)]
    code, _, err = cli(capsys, "simulate", *argv, "--html", str(out / "a.html"))
    assert code == 0
    (line,) = [line for line in err.splitlines() if "gone.stl" in line]
    assert line.startswith("ctc simulate: warning: ") and "'meshes/gone.stl' not found" in line
    code, _, err = cli(capsys, "view", str(out), "--html", str(out / "b.html"))
    assert code == 0 and len([line for line in err.splitlines() if "gone.stl" in line]) == 1
    assert all(line.startswith("ctc view: warning: ") for line in err.splitlines())
    assert cli(capsys, "view", str(out), "--html", str(out / "b.html"), "--quiet")[::2] == (0, "")


def test_check_json_carries_the_warnings(mesh_robot, capsys):
    """`ctc check --json`: the warnings are in the JSON's 'warnings' list, not on stderr; --quiet drops them."""
    code, out, err = cli(capsys, "check", "--robot", str(mesh_robot), "--samples", "5", "--json")
    assert code == 0 and err == ""
    report = json.loads(out)
    (warning,) = report["warnings"]
    assert "'meshes/gone.stl' not found" in warning and report["passed"] is True
    code, out, err = cli(capsys, "check", "--robot", str(mesh_robot), "--samples", "5", "--quiet")
    assert code == 0 and err == "" and "ctc check:" in out


def test_check_json_answers_bad_input_with_a_json_error(tmp_path, capsys):
    """`ctc check --json` on a missing robot: exit 2, one line on stderr, {"error", "exit_code": 2} on stdout."""
    path = tmp_path / "nope.urdf"
    code, out, err = cli(capsys, "check", "--robot", str(path), "--json")
    assert code == 2 and err == f"ctc check: error: {path}: no such file\n"
    assert json.loads(out) == {"error": f"{path}: no such file", "exit_code": 2, "warnings": []}


def test_check_json_answers_a_bad_command_line_with_a_json_error(capsys):
    """`ctc check --json --samples 0`: argparse's exit 2 and usage on stderr, and the JSON error on stdout."""
    with pytest.raises(SystemExit) as info:
        main(["check", "--json", "--samples", "0"])
    out, err = capsys.readouterr()
    assert info.value.code == 2 and "usage: ctc check" in err
    assert json.loads(out) == {
        "error": "ctc check: argument --samples: expected a positive number, got 0",
        "exit_code": 2,
        "warnings": [],
    }


@pytest.mark.parametrize("seed", ["-1", "x", "1.5"])
def test_a_negative_seed_is_a_usage_error(capsys, seed):
    """`ctc check --seed -1`: argparse's exit 2 naming --seed (NumPy's ValueError traceback before)."""
    with pytest.raises(SystemExit) as info:
        main(["check", "--seed", seed, "--samples", "5"])
    err = capsys.readouterr().err
    assert info.value.code == 2 and "argument --seed: expected a whole number >= 0" in err and "Traceback" not in err
