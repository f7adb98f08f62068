"""examples/export_loop: the exported law around the generated plant, C++ built by g++, prints ctc simulate's table."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ctc.cli import main

ROOT = Path(__file__).resolve().parents[2]
LOOP = ROOT / "examples" / "export_loop" / "loop.py"
CONFIG = """[controller]
kind = "{kind}"
delay_periods = 1
[plant]
viscous = [0.3, 0.1]
payload = {{ link = "link2", mass = 0.4, com = [0.0, 0.0, 0.15] }}
[simulation]
duration = 1.5
control_period = 0.002
engine = "generated"
"""


def _table(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith(("joint ", "joint1", "joint2"))]


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["ctc", "adaptive"])
def test_the_example_prints_the_figures_of_ctc_simulate(tmp_path, capsys, kind):
    """The C++ loop's table is ctc simulate's line for line, and its figures agree to 1e-9 relative."""
    config = tmp_path / "run.toml"
    config.write_text(CONFIG.format(kind=kind))
    done = subprocess.run([sys.executable, str(LOOP), "--config", str(config), "--out", str(tmp_path / "build"),
                           "--full"], capture_output=True, text=True, check=True)  # fmt: skip
    assert (tmp_path / "build" / "export_loop").is_file()  # built by g++
    assert main(["simulate", "--config", str(config), "--out", str(tmp_path / "sim"), "--no-figures"]) == 0
    simulated = capsys.readouterr().out
    assert _table(done.stdout) == _table(simulated) and len(_table(simulated)) == 3
    full = np.array([float(x) for x in done.stdout.split("full ")[1].split()]).reshape(2, 3)
    info = json.loads((tmp_path / "sim" / "summary.json").read_text())
    expected = np.array([info["max_abs_error"], info["rms_error"], info["max_abs_torque"]]).T  # (joint, figure)
    np.testing.assert_allclose(full, expected, rtol=1e-9)


def test_the_example_refuses_what_its_plant_lacks(tmp_path):
    """A run with a sensor model is refused in one line: the example's loop has none."""
    config = tmp_path / "run.toml"
    config.write_text("[sensor]\nposition_noise = 1e-4\n[simulation]\ncontrol_period = 0.001\nduration = 0.1\n")
    done = subprocess.run([sys.executable, str(LOOP), "--config", str(config), "--out", str(tmp_path / "b")],
                          capture_output=True, text=True, check=False)  # fmt: skip
    assert done.returncode == 1 and done.stderr.strip() == (
        "export_loop: the example's loop has no sensor model: run it with ctc simulate"
    )
