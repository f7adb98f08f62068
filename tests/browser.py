"""Headless Chromium for the viewer's tests: ``from browser import screenshot`` (pytest puts tests/ on sys.path).

The flags are those of PITFALLS.md: WebGL on the software renderer, no network, a fixed window.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--window-size=800,600",
]


def chromium() -> str:
    """Debian's chromium; without it the browser tests skip, saying how to get it (under CI they fail)."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        message = (
            "chromium not found on PATH: the viewer's browser tests need Debian's chromium; "
            "install it with `sudo make browser` (apt-get install -y chromium)"
        )
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return exe


#: A bound for a hung browser, not a measure of speed: the largest page here (the Panda, meshes and all) took
#: 15 s to export and render alone (`pytest tests/viz -k panda_page --durations=3`, idle 2-core machine): 40×
#: that, so a machine loaded 5-9 deep on 2 cores (what failed at 120 s) still gets there.
BROWSER_TIMEOUT_S = 600


def screenshot(url: str, tmp_path: Path, name: str, budget_ms: int | None, offline: bool = True) -> np.ndarray:
    """Load ``url`` in headless Chromium for ``budget_ms`` of virtual time; the picture, shape (600, 800, 3).

    ``budget_ms=None``: the picture once the page has loaded (its first frames drawn), in real time. A large
    page needs it: with a virtual-time budget, Chromium 156 waits for ever on the 7.6 MB Panda page when the
    machine's cores are busy (seen with two busy loops on 2 cores: asleep past 300 s; 15 s without the budget).
    """
    from PIL import Image

    out = tmp_path / f"{name}.png"
    flags = [*CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / ('profile-' + name)}"]
    if offline:  # any http(s) request goes to a closed port and fails
        flags += ["--proxy-server=http://127.0.0.1:9", "--proxy-bypass-list=<-loopback>"]
    budget = [] if budget_ms is None else [f"--virtual-time-budget={budget_ms}"]
    cmd = [chromium(), *flags, *budget, f"--screenshot={out}", url]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=BROWSER_TIMEOUT_S)
    assert proc.returncode == 0 and out.is_file(), f"chromium failed ({proc.returncode}): {proc.stderr[-2000:]}"
    return np.asarray(Image.open(out).convert("RGB"), dtype=int)


def changed_fraction(a: np.ndarray, b: np.ndarray, threshold: int = 40) -> float:
    """Fraction of pixels whose largest channel difference exceeds ``threshold`` (of 255)."""
    return float(np.mean(np.abs(a - b).max(axis=2) > threshold))


def color_pixels(img: np.ndarray, rgb, tol: int = 60) -> int:
    """Number of pixels within ``tol`` (per channel) of ``rgb`` in [0, 1]."""
    target = np.round(255 * np.asarray(rgb)).astype(int)
    return int(np.sum(np.all(np.abs(img - target) <= tol, axis=2)))
