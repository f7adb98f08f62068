"""Every command on a robot with a prismatic and a revolute joint: exit 0, each joint in its own units.

The slider arm (tests/urdf_text.py): "slide" [m, m/s, N], "hinge" [rad, rad/s, N m].
"""

from __future__ import annotations

import json

import pytest
from urdf_text import SLIDER_ARM

from ctc.cli import main
from ctc.record.result import SimulationResult
from ctc.runs.plots import run_figure


@pytest.fixture(scope="module")
def slider(tmp_path_factory):
    root = tmp_path_factory.mktemp("slider")
    urdf = root / "slider_arm.urdf"
    urdf.write_text(SLIDER_ARM)
    return root, urdf


def _ok(argv, capsys) -> str:
    capsys.readouterr()
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 0, f"ctc {' '.join(argv)}: {err}"
    assert "Traceback" not in err
    return out


def test_simulate_records_and_plots_each_joint_in_its_units(slider, capsys):
    """The record's columns and the figures' axes: m, m/s, N for the slide; rad, rad/s, N m for the hinge."""
    root, urdf = slider
    out = root / "run"
    _ok(["simulate", "--robot", str(urdf), "--duration", "0.5", "--out", str(out)], capsys)
    result = SimulationResult.load(out)
    cols = result.columns()
    for needed in ("q_slide [m]", "v_slide [m/s]", "tau_slide [N]", "e_hinge [rad]", "tau_hinge [N m]"):
        assert needed in cols
    labels = {name: [ax.get_ylabel() for ax in run_figure(result, name).axes if ax.get_visible()]
              for name in ("positions.png", "velocities.png", "torques.png")}  # fmt: skip
    assert labels == {
        "positions.png": ["position [m]", "position [rad]"],
        "velocities.png": ["velocity [m/s]", "velocity [rad/s]"],
        "torques.png": ["joint torque τ [N]", "joint torque τ [N m]"],
    }


def test_check_compare_view_sweep_and_derive_run(slider, capsys):
    """check, compare, view --html, a sweep and derive each end with exit 0 on the mixed robot."""
    root, urdf = slider
    assert _ok(["check", "--robot", str(urdf), "--samples", "30"], capsys).splitlines()[-1] == "overall: PASS"
    table = _ok(["compare", "--robot", str(urdf), "--duration", "0.3", "--out", str(root / "cmp"),
                 "--controllers", "ctc,pd"], capsys)  # fmt: skip
    assert [line.split()[:2] for line in table.splitlines()[1:3]] == [["ctc", "completed"], ["pd", "completed"]]
    _ok(["simulate", "--robot", str(urdf), "--duration", "0.3", "--out", str(root / "short"), "--no-figures",
         "--quiet"], capsys)  # fmt: skip
    _ok(["view", str(root / "short"), "--html", str(root / "short" / "anim.html")], capsys)
    assert (root / "short" / "anim.html").stat().st_size > 10_000
    spec = root / "sweep.toml"
    spec.write_text(f'duration = 0.2\n[robot]\nsource = "{urdf}"\n[sweep]\n"controller.kp" = [20, 40]\n')
    _ok(["sweep", str(spec), "--out", str(root / "sw"), "--no-figures", "--quiet"], capsys)
    summary = json.loads((root / "sw" / "summary.json").read_text())
    assert summary["counts"]["completed"] == 2
    derived = _ok(["derive", "--robot", str(urdf), "--format", "python"], capsys)
    assert "def M(" in derived


def test_excite_then_identify(slider, capsys):
    """An excitation motion, simulated, identifies the base parameters the URDF holds (noise-free: to 1e-9).

    The slide carries cart and pole (1.0 + 0.3 kg); the pole's first moment is 0.3 kg · 0.25 m and its
    inertia about the hinge 0.006 + 0.3 · 0.25² kg m².
    """
    root, urdf = slider
    _ok(["excite", "--robot", str(urdf), "--out", str(root / "exc"), "--no-figures", "--quiet"], capsys)
    _ok(["simulate", "--config", str(root / "exc" / "excitation.toml"), "--out", str(root / "exc_run"),
         "--no-figures", "--quiet"], capsys)  # fmt: skip
    _ok(["identify", str(root / "exc_run"), "--robot", str(urdf), "--out", str(root / "ident"), "--no-figures",
         "--quiet"], capsys)  # fmt: skip
    ident = json.loads((root / "ident" / "identified.json").read_text())
    values = {p["expression"]: p["value"] for p in ident["parameters"]}
    expected = {"m_cart + m_pole": 1.3, "mz_pole": 0.3 * 0.25, "Iyy_pole": 0.006 + 0.3 * 0.25**2}
    assert ident["base_parameters"] == 4
    for expression, value in expected.items():
        assert values[expression] == pytest.approx(value, rel=1e-9), expression
