"""``ctc analyze``: per joint the sampled loop's verdict, margins and specs, figures, and what it leaves out."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from ctc.cli import main

#: The keys every joint has in ``ctc analyze --json`` (the issue's, exactly), and the continuous design's.
KEYS = {"stable", "spectral_radius", "gain_margin_db", "phase_margin_deg", "delay_margin_s", "bandwidth_rad_s",
        "overshoot_percent", "settling_time_s"}  # fmt: skip
CONTINUOUS = {"overshoot_percent", "rise_time_s", "settling_time_s", "bandwidth_rad_s", "wn_rad_s", "zeta"}


def _analyze(capsys, *flags: str) -> dict:
    assert main(["analyze", *flags, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_json_has_the_issues_keys_per_joint_and_the_continuous_specs_beside_them(capsys):
    """Every joint carries the eight keys of the issue and the continuous design's specs of the same gains."""
    out = _analyze(capsys, "--control-period", "0.01", "--delay-periods", "1")
    assert set(out["joints"]) == {"joint1", "joint2"}
    for joint in out["joints"].values():
        assert KEYS <= set(joint) and set(joint["continuous"]) == CONTINUOUS
        assert joint["stable"] is True and 0 < joint["spectral_radius"] < 1
        assert joint["continuous"]["zeta"] == pytest.approx(12.6 / (2 * 40**0.5))  # the paper's gains
    assert out["stable"] is True and out["settings"]["delay_periods"] == 1


@pytest.mark.slow
def test_the_case_of_the_issue_is_reported_unstable(capsys):
    """ω_n 150, T 5 ms, d 2: stable false, ρ > 1, no delay margin; with d = 0 stable, delay margin under a period."""
    out = _analyze(capsys, "--wn", "150", "--zeta", "1", "--control-period", "0.005", "--delay-periods", "2")
    assert out["stable"] is False and out["coupled_spectral_radius"] > 1
    for joint in out["joints"].values():
        assert joint["stable"] is False and joint["spectral_radius"] > 1 and joint["delay_margin_s"] is None
    out = _analyze(capsys, "--wn", "150", "--zeta", "1", "--control-period", "0.005")
    for joint in out["joints"].values():
        assert joint["stable"] is True and 0 < joint["delay_margin_s"] < 0.005  # one period of delay is too much


@pytest.mark.slow
def test_the_figures_are_written_per_joint(tmp_path, capsys):
    """--out DIR writes a Bode, a Nyquist and a region PNG per joint and names them in the JSON."""
    out = _analyze(capsys, "--control-period", "0.01", "--out", str(tmp_path / "fig"))
    names = sorted(p.name for p in (tmp_path / "fig").iterdir())
    assert names == sorted(f"joint{j}_{k}.png" for j in (1, 2) for k in ("bode", "nyquist", "region"))
    assert all((tmp_path / "fig" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in names)
    assert len(out["files"]) == 6


def test_continuous_control_is_refused_in_one_line(capsys):
    """Without a control period: exit 2 and one line naming simulation.control_period."""
    assert main(["analyze"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "control_period" in err[0]


def test_the_table_names_what_the_analysis_leaves_out(capsys):
    """The table ends with the parts of the run outside the linear model: friction, the limit, model error."""
    argv = ["analyze", "--control-period", "0.01", "--viscous", "0.1", "--torque-limit", "5", "--payload", "0.5@link2"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "plant friction" in out and "torque limit" in out and "model error" in out


@pytest.mark.slow
def test_model_error_reports_the_margin_of_the_inertia_bounds(tmp_path, capsys):
    """With a payload the robustness figures are those of the inertia bounds, and a case said robust is stable.

    μ1, μ2 of the plant's M (against brute force over q2, the only angle M of this arm depends on), the bounds
    [μ̂1/μ2, μ̂2/μ1] of eig(M⁻¹M̂), its sampled eigenvalues inside the loop's stable gain range, and the verdict;
    the case said robust settles in ctc simulate.
    """
    from ctc.plant.payload import Payload, with_payloads
    from ctc.record.result import SimulationResult
    from ctc.robot import RobotSpec

    flags = ["--control-period", "0.01", "--delay-periods", "1", "--payload", "0.5@link2:0,0,0.1"]
    out = _analyze(capsys, *flags)
    r = out["robustness"]
    heavy = with_payloads(RobotSpec("two_link").load().model, (Payload("link2", 0.5, (0.0, 0.0, 0.1)),))
    data = heavy.createData()
    eig = np.array([np.linalg.eigvalsh(pin.crba(heavy, data, np.array([0.0, a]))) for a in np.linspace(-3, 3, 601)])
    assert r["mu"] == pytest.approx([eig[:, 0].min(), eig[:, -1].max()], rel=2e-3)
    assert r["gamma_bounds"] == pytest.approx([r["mu_model"][0] / r["mu"][1], r["mu_model"][1] / r["mu"][0]])
    lo, hi = r["gamma_bounds"]
    assert lo <= r["gamma_range"][0] <= r["gamma_range"][1] <= hi  # Sec. 2's bounds hold the sampled eigenvalues
    assert r["holds"] is True and r["gain_range"][0] < r["gamma_range"][0] and r["gamma_range"][1] < r["gain_range"][1]
    assert any("model error" in text for text in out["not_covered"])
    config = tmp_path / "hold.toml"  # hold q* = (0.3, 0.5): the payload's weight leaves an offset, not a divergence
    config.write_text('[trajectory]\nkind = "quintic"\nq_start = [0.3, 0.5]\nq_end = [0.3, 0.5]\nduration = 1.0\n')
    folder = tmp_path / "run"
    argv = ["simulate", "--config", str(config), *flags, "--initial-error", "0.01", "--duration", "5",
            "--out", str(folder), "--no-figures", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    e = SimulationResult.load(folder).e
    settled = e[-1000:]  # the last second
    assert np.max(np.abs(settled - settled[-1])) < 1e-6


def test_a_sweep_has_the_predicted_verdict_per_case(tmp_path):
    """The sweep's table gets stable_predicted: True for K_p = 40, False for 1e5 at T = 10 ms; null when continuous."""
    pytest.importorskip("pyarrow")
    from ctc.sweeps import sweep

    with pytest.warns(UserWarning, match="predicted unstable"):
        result = sweep({"duration": 1.0, "control_period": 0.01, "sweep": {"controller.kp": [40.0, 1e5]}})
    rows = {row["controller.kp"]: row for row in result.table.to_pylist()}
    assert rows[40.0]["stable_predicted"] is True and rows[40.0]["status"] == "completed"
    assert rows[1e5]["stable_predicted"] is False and rows[1e5]["status"] == "diverged"
    continuous = sweep({"duration": 0.2, "sweep": {"controller.kp": [40.0]}})
    assert continuous.table.to_pylist()[0]["stable_predicted"] is None


def test_a_sweep_warns_before_it_runs_when_an_axis_value_is_predicted_unstable():
    """An axis value whose sampled loop is unstable is warned up front, by key and value."""
    pytest.importorskip("pyarrow")
    from ctc.sweeps import sweep

    with pytest.warns(UserWarning, match=r"predicted unstable at controller\.kp = 100000\.0"):
        sweep({"duration": 0.05, "control_period": 0.01, "sweep": {"controller.kp": [40.0, 1e5]}})


def test_the_specs_of_analyze_are_those_simulate_shows(tmp_path, capsys):
    """Overshoot and 2 % settling of each joint from `ctc analyze` equal the simulated ones (initial error) to 1 %."""
    from analysis_runs import regulation_toml

    from ctc.record.result import SimulationResult

    config = tmp_path / "run.toml"
    config.write_text(regulation_toml("two_link", 300.0, 22.0, 0.005, delay=2, duration=2.0, error=1e-3))
    out = _analyze(capsys, "--config", str(config))
    assert main(["simulate", "--config", str(config), "--out", str(tmp_path / "r"), "--no-figures", "--quiet"]) == 0
    res = SimulationResult.load(tmp_path / "r")
    for j, joint in enumerate(out["joints"].values()):
        y = 1.0 - res.e[:, j] / res.e[0, j]
        outside = np.flatnonzero(np.abs(y - 1.0) > 0.02)
        assert joint["overshoot_percent"] == pytest.approx(100 * (y.max() - 1), rel=0.01)
        assert res.t[outside[-1]] <= joint["settling_time_s"] <= res.t[outside[-1] + 1]
