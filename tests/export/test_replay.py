"""The replay (ctc export --check): ctc_law_step fed a sampled run's measured states gives its commands to 1e-12."""

from __future__ import annotations

import numpy as np
import pytest

from ctc.assembly import hold_steps
from ctc.exceptions import InvalidConfig
from ctc.export import check_run, compile_export, law_of_run, replay_record, write_export
from ctc.runs.run import build_run
from ctc.runs.saved import simulate_to_folder
from ctc.spec.run_spec import RunSpec

NOISY = {
    "simulation.duration": 0.6,
    "simulation.control_period": 0.002,
    "controller.delay_periods": 2,
    "sensor.position_noise": 2e-4,
    "sensor.encoder_counts": 200_000,
    "sensor.velocity": "difference",
    "sensor.velocity_filter_hz": 40.0,
    "plant.viscous": 0.2,
    "plant.payload": [{"link": "link2", "mass": 0.3, "com": [0.0, 0.0, -0.1]}],
}


def _replayed(spec: RunSpec, tmp_path):
    run = build_run(spec)
    result = run.simulate()
    law = law_of_run(run)
    write_export(law, tmp_path / "law")
    compiled = compile_export(tmp_path / "law")
    s = spec.simulation
    return run, result, law, compiled, replay_record(compiled, law, result, s.dt, hold_steps(s.control_period, s.dt))


@pytest.mark.parametrize("kind", ["ctc", "feedforward", "pd", "pd_gravity", "adaptive"])
def test_a_noisy_delayed_sampled_run_replays_to_1e_12(tmp_path, kind):
    """Sensor noise, encoder, filtered differences, a 2-period delay: the step reproduces every recorded command."""
    spec = RunSpec().with_values({**NOISY, "controller.kind": kind})
    _, result, _, _, check = _replayed(spec, tmp_path)
    assert result.q_meas is not None and result.tau_cmd is not None  # the measured states and commands recorded
    assert check.periods == 301 and check.fed == "q_meas, v_meas" and check.compared == "tau_cmd"
    assert check.worst_rel <= 1e-12 and check.passed


def test_the_adaptive_estimates_follow_the_record(tmp_path):
    """The step's Φ̂ after period p is the simulator's Φ̂ of period p + 1 (the record's phi), to 1e-12."""
    spec = RunSpec().with_values({**NOISY, "controller.kind": "adaptive"})
    _, result, _, compiled, check = _replayed(spec, tmp_path)
    assert check.passed
    state = compiled.new_state()
    rows = np.arange(0, len(result.t), 2)  # the control instants (2 steps a period)
    worst = 0.0
    for p, row in enumerate(rows[:-1]):
        compiled.step(state, result.t[row], result.q_meas[row], result.v_meas[row], result.q_des[row],
                      result.v_des[row], result.a_des[row])  # fmt: skip
        expected = result.phi[rows[p + 1]]
        worst = max(worst, float(np.max(np.abs(compiled.estimates(state) - expected)) / np.max(np.abs(expected))))
    assert worst <= 1e-12
    assert float(np.max(np.abs(result.phi[-1] - result.phi[0]))) > 1e-6  # the estimates adapted


def test_a_robot_with_continuous_and_prismatic_joints_replays(tmp_path, mixed_urdf):
    """On the mixed tree (nq = 7, nv = 5) the noisy delayed run replays to 1e-12 too."""
    urdf = tmp_path / "mixed.urdf"
    urdf.write_text(mixed_urdf)
    values = {k: v for k, v in NOISY.items() if k != "plant.payload"}
    spec = RunSpec().with_values({**values, "robot.source": str(urdf), "sensor.encoder_resolution": 1e-6})
    _, _, law, _, check = _replayed(spec, tmp_path)
    assert (law.nq, law.nv) == (7, 5)
    assert check.passed, check.line()


def test_a_wrong_law_is_found(tmp_path):
    """The replay can fail: an export of other gains, checked against the run's record, is reported different."""
    spec = RunSpec().with_values(NOISY)
    run = build_run(spec)
    result = run.simulate()
    other = build_run(spec.with_values({"controller.kp": 41.0}))
    law = law_of_run(other)
    write_export(law, tmp_path)
    check = replay_record(compile_export(tmp_path), law, result, 1e-3, 2)
    assert not check.passed and check.worst_rel > 1e-6
    assert "DIFFERENT" in check.line()


def test_check_run_on_a_run_folder(tmp_path):
    """check_run exports a run folder's config.toml, compiles it and replays its record file."""
    run = build_run(RunSpec().with_values({**NOISY, "controller.kind": "adaptive"}))
    simulate_to_folder(run, tmp_path / "run", figures=False)
    check = check_run(tmp_path / "run", out=tmp_path / "law")
    assert check.passed and check.periods == 301 and check.export == (tmp_path / "law").resolve()
    assert sorted(p.name for p in (tmp_path / "law").iterdir()) == [
        "CMakeLists.txt",
        "README.md",
        "ctc_law.c",
        "ctc_law.h",
    ]


def test_records_without_every_control_instant_are_refused(tmp_path):
    """A record of every 3rd step leaves out control instants of a 2-step period: refused, by name."""
    spec = RunSpec().with_values(NOISY)
    run = build_run(spec)
    result = run.simulate(record_every=3)
    law = law_of_run(run)
    write_export(law, tmp_path)
    with pytest.raises(InvalidConfig, match="record-every"):
        replay_record(compile_export(tmp_path), law, result, 1e-3, 2)


def test_continuous_adaptive_runs_are_refused(tmp_path):
    """Under continuous control the simulator integrates Φ̂ by RK4 inside its steps: that replay is refused."""
    spec = RunSpec().with_values({"controller.kind": "adaptive", "simulation.duration": 0.01})
    run = build_run(spec)
    law = law_of_run(run)
    assert not law.sampled and law.period == spec.simulation.dt
    write_export(law, tmp_path)
    with pytest.raises(InvalidConfig, match="continuous control"):
        replay_record(compile_export(tmp_path), law, run.simulate(), spec.simulation.dt, 0)


def test_continuous_runs_of_stateless_laws_replay(tmp_path):
    """Under continuous control a law without state replays row by row (the true state fed)."""
    spec = RunSpec().with_values({"controller.kind": "pd_gravity", "simulation.duration": 0.2})
    _, _, _, _, check = _replayed(spec, tmp_path)
    assert check.periods == 201 and check.fed == "q, v" and check.passed
