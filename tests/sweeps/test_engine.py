"""A sweep's engine "auto": generated code when its cases share one model and all their steps repay the build.

Each test runs in a fresh cache folder and on a payload of its own mass, so no library of its model is built
or loaded before it (the rule takes a built library whatever the run, as a run's "auto" does).
"""

from __future__ import annotations

import pytest

pytest.importorskip("pyarrow")

from ctc.engines.dynamics_writer import repaid
from ctc.runs.run import build_run
from ctc.spec.run_spec import RunSpec
from ctc.sweeps import replay, sweep
from ctc.sweeps.engine import KERNEL_ONLY, AutoRule, auto_rule
from ctc.sweeps.metrics import JOINT_METRICS

METRICS = ("steps", "peak_abs_error", *JOINT_METRICS)


@pytest.fixture
def fresh_cache(tmp_path, monkeypatch):
    """An empty cache folder of compiled models for this test."""
    monkeypatch.setenv("CTC_CACHE", str(tmp_path / "cache"))


def payload_model(mass: float):
    """The plant model of the specs below: the paper's arm with a payload of ``mass`` [kg] on link2."""
    spec = RunSpec.from_dict({"plant": {"payload": {"link": "link2", "mass": mass}}})
    return build_run(spec).plant.robot.model


def gain_sweep(mass: float, kp: int, kd: int, duration: float) -> dict:
    """K_p × K_d cases of ``duration`` s each on the arm with a payload of ``mass`` [kg], continuous control."""
    return {
        "duration": duration,
        "plant": {"payload": {"link": "link2", "mass": mass}},
        "sweep": {"controller.kp": [20.0 + 10.0 * i for i in range(kp)], "controller.kd": [8.0 + i for i in range(kd)]},
    }


def test_a_gain_sweep_whose_steps_repay_the_build_runs_generated_code(fresh_cache):
    """80 one-second cases on one model: 80 000 steps repay the build, 1 000 (one case) do not; every row generated."""
    model = payload_model(0.311)
    assert not repaid(model, 1000) and repaid(
        model, 80_000, if_built=False
    )  # the premise, by the rule of a run's "auto"
    result = sweep(gain_sweep(0.311, 8, 10, 1.0), workers=2)
    assert set(result.table.column("engine").to_pylist()) == {"generated"}
    for row in result.table.to_pylist()[:3]:
        again = result.replay(row["id"])  # on the row's engine
        assert again.result.info.engine == "generated"
        assert {k: row[k] for k in METRICS} == again.metrics  # bit for bit
        alone = replay(result.spec, row["id"])  # the sweep's rule again, from the spec alone
        assert alone.result.info.engine == "generated" and alone.metrics == again.metrics


def test_a_short_gain_sweep_stays_on_the_kernel(fresh_cache):
    """Four cases of 0.2 s (800 steps) do not repay building the model's library: the kernel runs every row."""
    result = sweep(gain_sweep(0.312, 2, 2, 0.2), workers=1)
    assert set(result.table.column("engine").to_pylist()) == {"kernel"}
    row = result.table.to_pylist()[0]
    again = replay(result.spec, row["id"])
    assert again.result.info.engine == "kernel" and {k: row[k] for k in METRICS} == again.metrics


def test_a_sweep_over_a_model_parameter_stays_on_the_kernel_however_long(fresh_cache):
    """Payload masses change the plant's model: a library per case would be built, so "auto" is the kernel."""
    spec = gain_sweep(0.313, 1, 1, 1.0)
    spec["sweep"] = {"plant.payload.mass": [0.1 + 0.01 * i for i in range(80)]}
    assert repaid(payload_model(0.1), 80_000, if_built=False)  # one model would repay it
    result = sweep(spec, workers=2)
    assert set(result.table.column("engine").to_pylist()) == {"kernel"}


def test_an_explicit_engine_is_kept_and_named_in_every_row(fresh_cache):
    """Engine "kernel" on a sweep whose steps would repay the build runs the kernel; "python" the Python loop."""
    spec = {**gain_sweep(0.314, 8, 10, 1.0), "engine": "kernel"}
    assert set(sweep(spec, workers=2).table.column("engine").to_pylist()) == {"kernel"}
    spec = {**gain_sweep(0.314, 2, 1, 0.05), "engine": "python"}
    assert set(sweep(spec, workers=1).table.column("engine").to_pylist()) == {"python"}


def test_the_rule_counts_every_case_steps_and_needs_one_model(fresh_cache):
    """check_cases' rule: the first case's steps times the cases, by the model's figures; one model only."""
    from ctc.sweeps.cases import CaseSet
    from ctc.sweeps.check import check_cases
    from ctc.sweeps.spec import as_spec

    def rule(spec: dict) -> AutoRule:
        s = as_spec(spec)
        return check_cases(s, CaseSet(s))

    assert rule(gain_sweep(0.315, 8, 10, 1.0)) == AutoRule(True, 80_000)
    assert rule(gain_sweep(0.315, 2, 2, 0.2)) == KERNEL_ONLY  # 800 steps
    payloads = {**gain_sweep(0.315, 1, 1, 1.0), "sweep": {"plant.payload.mass": [0.1 + 0.01 * i for i in range(80)]}}
    assert rule(payloads) == KERNEL_ONLY

    class Checked:  # two cases on other model objects
        def __init__(self, plant: int, controller: int) -> None:
            self.batch = (plant, controller, "kernel")

    assert auto_rule(2000, [Checked(1, 2), Checked(3, 2)]) == KERNEL_ONLY
    assert auto_rule(2000, [Checked(1, 2), Checked(1, 4)]) == KERNEL_ONLY
    assert auto_rule(5, []) == KERNEL_ONLY


def test_a_built_library_does_not_change_a_short_sweep_engine(fresh_cache):
    """A run's "auto" takes a built library whatever the run; a sweep's does not (a resume elsewhere would differ)."""
    spec = gain_sweep(0.316, 2, 2, 0.2)
    base = {"plant": spec["plant"], "simulation": {"duration": 0.2}}
    run = build_run(RunSpec.from_dict({**base, "simulation": {"duration": 0.2, "engine": "generated"}}))
    assert run.simulate().info.engine == "generated"  # built and cached now
    assert build_run(RunSpec.from_dict(base)).simulate().info.engine == "generated"  # a run's "auto" takes it
    assert set(sweep(spec, workers=1).table.column("engine").to_pylist()) == {"kernel"}
