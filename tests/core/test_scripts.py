"""The scripts are runnable documentation: each runs quickly and does what its docstring says."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_reproduce_paper_writes_both_runs(tmp_path):
    """reproduce_paper.py (short) writes the continuous and the 1 ms sampled run and prints the comparison."""
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "reproduce_paper.py"),
            "--out",
            str(tmp_path / "paper"),
            "--sampled-out",
            str(tmp_path / "paper_sampled_1ms"),
            "--duration",
            "1",
            "--no-html",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "paper (Figs. 2–5)" in proc.stdout
    continuous = json.loads((tmp_path / "paper" / "summary.json").read_text())
    sampled = json.loads((tmp_path / "paper_sampled_1ms" / "summary.json").read_text())
    assert max(continuous["max_abs_error_rad"]) <= 1e-9
    assert 1e-5 < max(sampled["max_abs_error_rad"]) < 1e-2
    assert (tmp_path / "paper" / "errors.png").exists()


@pytest.mark.slow
def test_reproduce_paper_writes_the_animation_with_the_run(tmp_path):
    """With the animation, animation.html is part of the paper run's folder (its manifest lists it)."""
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "reproduce_paper.py"),
            "--out",
            str(tmp_path / "paper"),
            "--sampled-out",
            str(tmp_path / "sampled"),
            "--duration",
            "0.5",
        ],
        capture_output=True,
        check=True,
    )
    manifest = json.loads((tmp_path / "paper" / ".ctc-run.json").read_text())
    assert "animation.html" in manifest["files"] and (tmp_path / "paper" / "animation.html").stat().st_size > 10_000


@pytest.mark.slow
def test_make_two_link_urdf_script_writes_where_asked(tmp_path):
    """make_two_link_urdf.py --out FILE writes a URDF that Pinocchio loads with two joints."""
    import pinocchio as pin

    out = tmp_path / "arm.urdf"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "make_two_link_urdf.py"), "--out", str(out)], check=True)
    assert pin.buildModelFromUrdf(str(out)).nv == 2


@pytest.mark.slow
@pytest.mark.browser
def test_viewer_screenshot_draws_the_paper_run(tmp_path):
    """scripts/viewer_screenshot.py (make figures) writes a PNG of the animation with the arm drawn in it."""
    from browser import chromium

    chromium()  # skips with the hint without it, fails under CI
    out = tmp_path / "shot.png"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "viewer_screenshot.py"), str(out)], check=True,
                   capture_output=True, timeout=1200)  # fmt: skip
    from PIL import Image

    img = np.asarray(Image.open(out).convert("RGB"), dtype=int)
    orange = np.sum((img[:, :, 0] > 200) & (img[:, :, 1] > 100) & (img[:, :, 1] < 180) & (img[:, :, 2] < 80))
    assert img.shape == (640, 1000, 3) and orange > 500  # the upper arm's orange cylinder
