"""The URDF check is linear in the links: the benchmark's workload, its figures, and the scaling."""

from __future__ import annotations

import time

import pytest

from ctc.bench.urdf_check import comb_urdf, urdf_check
from ctc.urdf.validation import validate_urdf_text


def cpu_seconds(text: str) -> float:
    start = time.process_time()
    validate_urdf_text(text)
    return time.process_time() - start


def test_the_comb_has_the_links_asked_for():
    """comb_urdf(n, m) has n links besides the root, m of them moved by revolute joints."""
    text = comb_urdf(1000, 10)
    assert text.count("<link ") == 1001 and text.count('type="revolute"') == 10


def test_the_benchmark_gives_its_figures():
    """urdf_check returns the check and Pinocchio times and their ratio (a small size here)."""
    out = urdf_check(links=500, movable=10, repeats=1)
    assert set(out) == {"links", "movable_joints", "check_s", "check_cpu_s", "pinocchio_load_s", "ratio_vs_pinocchio"}
    assert out["check_s"] > 0 and out["ratio_vs_pinocchio"] == pytest.approx(out["check_s"] / out["pinocchio_load_s"])


@pytest.mark.slow
def test_the_check_is_linear_in_the_links():
    """Four times the links (8 000 vs 2 000, 20 movable joints) cost less than 6 times the CPU time (quadratic: 16)."""
    small = min(cpu_seconds(comb_urdf(2000, 20)) for _ in range(3))
    large = min(cpu_seconds(comb_urdf(8000, 20)) for _ in range(3))
    assert large < 6 * small


@pytest.mark.slow
def test_the_check_is_not_cubic_in_the_joints():
    """Twice the revolute joints (200 vs 100, on 4 200 links) cost less than 4 times the CPU time (cubic: 8).

    The check before grew as links³; M(q) by composite inertias keeps it near linear. Its absolute time is a
    figure of ``make bench`` (urdf_check), not of a test.
    """
    small = min(cpu_seconds(comb_urdf(4200, 100)) for _ in range(3))
    large = min(cpu_seconds(comb_urdf(4200, 200)) for _ in range(3))
    assert large < 4 * small
