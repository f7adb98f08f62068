"""The viewer's picture for the site: the paper's run as its HTML animation, drawn by headless Chromium.

Usage: ``python scripts/viewer_screenshot.py [OUT.png]`` (default ``docs/figures/viewer/paper_animation.png``;
``make figures`` runs it). Needs Debian's ``chromium`` (``sudo make browser``); nothing is fetched.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import ctc
from ctc.viz import viewer

#: Headless, offline, software WebGL (PITFALLS.md); no virtual-time budget, which hangs large pages under load.
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
         "--disable-background-networking", "--disable-component-update", "--no-first-run", "--window-size=1000,640",
         "--proxy-server=http://127.0.0.1:9", "--proxy-bypass-list=<-loopback>"]  # fmt: skip


def main(out: Path) -> None:
    """Simulate the paper's run, export its animation, screenshot it into ``out``."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        raise SystemExit("chromium not found: `sudo make browser` installs Debian's")
    robot = ctc.load_robot("two_link")
    result = ctc.simulate(robot, None, ctc.paper_trajectory(), duration=10.0, control_period=1e-3)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        page = viewer.export_html(robot, result.t, result.q, result.q_des, Path(tmp) / "animation.html")
        cmd = [exe, *FLAGS, f"--user-data-dir={tmp}/profile", f"--screenshot={out.resolve()}", page.as_uri()]
        subprocess.run(cmd, check=True, capture_output=True, timeout=600)
    print(out)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures" / "viewer" / "paper_animation.png")
