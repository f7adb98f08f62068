"""The bench's export entries (ctc.export.timing, scripts/benchmark.py --export-only): the keys, on tiny sizes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_export_only_writes_the_step_ns_entries(tmp_path):
    """``benchmark.py --export-only --quick``: export.<robot>.step_ns (two_link_task too), ratios to one C++ rnea."""
    out = tmp_path / "export.json"
    subprocess.run([sys.executable, str(ROOT / "scripts" / "benchmark.py"), "--export-only", "--quick", "--out",
                    str(out)], check=True, capture_output=True)  # fmt: skip
    report = json.loads(out.read_text())["export"]
    assert sorted(report) == ["panda7", "two_link", "two_link_task"]
    for key, nv in (("two_link", 2), ("panda7", 7), ("two_link_task", 2)):
        entry = report[key]
        assert entry["nv"] == nv
        for name in ("step_ns", "python_api_ns", "rnea_cpp_ns"):
            assert entry[name] > 0
        assert entry["ratio"] == pytest.approx(entry["step_ns"] / entry["rnea_cpp_ns"])
        assert entry["python_ratio"] == pytest.approx(entry["python_api_ns"] / entry["rnea_cpp_ns"])
