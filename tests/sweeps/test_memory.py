"""A large sweep's memory stays bounded (records dropped, rows on disk); the sweep benchmark's keys."""

from __future__ import annotations

import pytest

pytest.importorskip("pyarrow")

from ctc.bench.sweep import sweep_bench, sweep_memory


@pytest.mark.slow
def test_a_20000_case_sweep_peaks_under_400_mb():
    """20 000 cases of 0.05 s into a folder, in a child process: peak RSS < 400 MB (import ctc alone: ~150 MB)."""
    measured = sweep_memory(20_000, 0.05)
    assert measured["cases"] == 20_000
    assert measured["rss_mb"] < 400


@pytest.mark.slow
def test_the_sweep_benchmark_reports_every_key_at_quick_sizes():
    """sweep_bench(quick=True) gives the executors' times per case, the ratios, the overhead, memory and goals."""
    report = sweep_bench(quick=True)
    for key in ("threads_1", "threads_2", "kernel_1", "simulate_kernel", "simulate_python", "dask_1", "dask_2"):
        assert report[key]["wall_ms_per_case"] > 0 and report[key]["cpu_ms_per_case"] >= 0
    assert set(report["ratios"]) == {
        "threads_2_vs_1", "threads_2_vs_simulate_kernel", "threads_2_vs_simulate_python", "dask_2_vs_1",
        "dask_2_over_threads_2",
    }  # fmt: skip
    assert report["memory"]["rss_mb"] > 0 and len(report["goals"]) == 7
