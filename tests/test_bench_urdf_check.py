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
def test_ten_thousand_links_are_checked_in_two_cpu_seconds():
    """A 10 000-link comb (100 revolute joints) is checked in ≤ 2 s of CPU time (it took hours before)."""
    assert cpu_seconds(comb_urdf(10_000, 100)) <= 2.0


@pytest.mark.slow
def test_the_check_is_linear_in_the_links():
    """Four times the links (8 000 vs 2 000, 20 movable joints) cost less than 6 times the CPU time (quadratic: 16)."""
    small = min(cpu_seconds(comb_urdf(2000, 20)) for _ in range(3))
    large = min(cpu_seconds(comb_urdf(8000, 20)) for _ in range(3))
    assert large < 6 * small


def test_two_hundred_revolute_joints_with_welded_links_take_under_two_cpu_seconds():
    """200 revolute joints carrying 4 000 welded links: ≤ 2 s of CPU time (M(q) by composite inertias).

    The check before took 2.9 s for the 200 joints alone and grew as links³. Larger nv
    cost O(nv³) in NumPy's eigenvalue solver, which turns multi-threaded past nv ≈ 256
    and then costs 0.1–2 s per call on a busy 2-core machine.
    """
    assert cpu_seconds(comb_urdf(4200, 200)) <= 2.0
