"""The fixture of the loop analysis tests: ``ctc simulate`` on a regulation config."""

from __future__ import annotations

from pathlib import Path

import pytest
from analysis_runs import regulation_toml


@pytest.fixture
def simulate_regulation(tmp_path: Path):
    """Run ``ctc simulate`` on a regulation config; the record (SimulationResult) back."""
    from ctc.cli import main
    from ctc.record.result import SimulationResult

    count = iter(range(1000))

    def run(robot: str, kp: float, kd: float, period: float, **settings: object) -> SimulationResult:
        k = next(count)
        cfg = tmp_path / f"run{k}.toml"
        cfg.write_text(regulation_toml(robot, kp, kd, period, **settings))  # type: ignore[arg-type]
        main(["simulate", "--config", str(cfg), "--out", str(tmp_path / f"out{k}"), "--no-figures", "--quiet"])
        return SimulationResult.load(tmp_path / f"out{k}")

    return run
