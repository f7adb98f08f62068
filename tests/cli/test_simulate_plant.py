"""The plant on the command line: [plant]/[sensor] in configs, the plant flags, ctc compare, and the new commands."""

from __future__ import annotations

import json

import numpy as np
import pytest
from strategies import chain_urdf

from ctc.cli import main
from ctc.compare import compare_run, parse_controllers
from ctc.exceptions import InvalidConfig
from ctc.plant.disturbance import Disturbance
from ctc.plant.payload import Payload
from ctc.plant.plant import PlantSpec
from ctc.plant.sensor import Sensor
from ctc.record.info import RunInfo
from ctc.record.result import SimulationResult
from ctc.runs.plots import run_figure
from ctc.runs.run import build_run
from ctc.spec.run_spec import RunSpec

PLANT_TOML = """
[plant]
viscous = [0.8, 0.5]
coulomb = [0.0, 0.1]
coulomb_smoothing = 0.01
payload = { link = "link2", mass = 0.5, com = [0.0, 0.0, -0.0229] }
disturbance = [{ kind = "constant", value = [0.3, 0.0] }, { kind = "noise", std = 0.02, bandwidth_hz = 10.0 }]
torque_limit = "urdf"
actuator_time_constant = 0.002

[sensor]
position_noise = [1e-4, 1e-4]
encoder_counts = 4096

[controller]
kind = "ctc"
friction_compensation = "desired"
delay_periods = 1

[simulation]
duration = 0.5
control_period = 0.002
seed = 3
"""


def test_a_config_with_every_plant_term_runs_and_repeats_bit_for_bit(tmp_path, capsys):
    """A run config with [plant], [sensor] and the controller's options runs; its config.toml repeats it exactly."""
    cfg = tmp_path / "run.toml"
    cfg.write_text(PLANT_TOML)
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["simulate", "--config", str(cfg), "--out", str(first), "--no-figures", "--quiet"]) == 0
    saved = RunSpec.load(first / "config.toml")
    assert saved.plant.payload[0].mass == 0.5 and len(saved.plant.payload) == 1
    assert saved.controller.delay_periods == 1
    assert saved.sensor == Sensor(position_noise=(1e-4, 1e-4), encoder_counts=4096)
    assert main(["simulate", "--config", str(first / "config.toml"), "--out", str(again), "--no-figures",
                 "--quiet"]) == 0  # fmt: skip
    a, b = (SimulationResult.load(d) for d in (first, again))
    for name in ("q", "tau", "tau_cmd", "q_meas"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    summary = json.loads((first / "summary.json").read_text())
    assert summary["plant"]["payloads"][0]["link"] == "link2"
    assert summary["controller_terms"] == ["M", "C", "G"]  # the nominal model has no friction to add
    assert summary["delay_periods"] == 1 and summary["sensor"]["encoder_counts"] == 4096


def test_plant_flags_reach_the_run(tmp_path):
    """--payload, --viscous, --coulomb, --disturbance, --torque-limit, --position-noise, --delay-periods, --seed."""
    out = tmp_path / "run"
    argv = ["simulate", "--duration", "0.2", "--control-period", "0.002", "--payload", "0.5@link2:0,0,-0.2",
            "--viscous", "0.8,0.5", "--coulomb", "0.1", "--disturbance", "0.3,0", "--torque-limit", "urdf",
            "--position-noise", "1e-4", "--delay-periods", "2", "--friction-compensation", "none", "--seed", "4",
            "--out", str(out), "--no-figures", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    cfg = RunSpec.load(out / "config.toml")
    assert cfg.plant == PlantSpec(
        viscous=(0.8, 0.5),
        coulomb=0.1,
        payload=(Payload("link2", 0.5, (0.0, 0.0, -0.2)),),  # a point mass
        disturbance=(Disturbance("constant", value=(0.3, 0.0)),),
        torque_limit="urdf",
    )
    assert cfg.sensor == Sensor(position_noise=1e-4) and cfg.controller.delay_periods == 2
    assert cfg.simulation.seed == 4
    assert cfg.controller.friction_compensation == "none"


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[plant]\nviscus = 1.0\n", "plant.viscus"),
        ("[plant]\nviscous = [1.0, 2.0, 3.0]\n", "plant.viscous"),
        ("[plant]\ncoulomb = -1.0\n", "plant.coulomb"),
        ('[plant]\npayload = { link = "hand", mass = 1.0 }\n', "plant.payload.link"),
        ('[plant]\npayload = { link = "link2", mass = -1.0 }\n', "plant.payload.mass"),
        ('[sensor]\nvelocity = "kalman"\n', "sensor.velocity"),
        ("[controller]\ndelay_periods = 2\n", "delay_periods"),
        ('[controller]\nfriction_compensation = "some"\n', "controller.friction_compensation"),
    ],
)
def test_bad_plant_settings_exit_2_naming_the_key(tmp_path, capsys, text, key):
    """Unknown keys, wrong lengths, negative friction or mass, a missing link, delay without a period: exit 2."""
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text + "[simulation]\nduration = 0.05\n")
    assert main(["simulate", "--config", str(cfg), "--out", str(tmp_path / "o"), "--no-figures", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0], err


def test_compare_runs_every_controller_on_one_plant(two_link):
    """Ctc compare's library call: the same plant for each kind; CTC beats PD under an unknown payload."""
    spec = RunSpec.from_dict({"simulation": {"duration": 2.0}, "controller": {"wn": 20.0, "zeta": 1.0},
                              "plant": {"payload": {"link": "link2", "mass": 0.5}}})  # fmt: skip
    run = build_run(spec)
    comparison = compare_run(run, parse_controllers("ctc,pd"))
    rows = {r["controller"]: r for r in comparison.rows()}
    assert set(rows) == {"ctc", "pd"}
    assert max(rows["ctc"]["max_abs_error"]) < max(rows["pd"]["max_abs_error"])
    for r in comparison.results.values():
        assert r.info.plant["payloads"][0]["mass"] == 0.5
    effort = float(np.trapezoid(np.sum(comparison.results["ctc"].tau ** 2, axis=1), comparison.results["ctc"].t))
    assert rows["ctc"]["effort_integral"] == pytest.approx(effort)
    with pytest.raises(InvalidConfig, match="lqr"):
        parse_controllers("ctc,lqr")


def test_compare_writes_its_table_and_figures(tmp_path, capsys):
    """`ctc compare` prints one row per controller and writes compare.json and the two overlay figures."""
    out = tmp_path / "cmp"
    argv = ["compare", "--controllers", "ctc,pd_gravity", "--duration", "0.5", "--payload", "0.2@link2", "--out",
            str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "ctc" in printed and "pd_gravity" in printed
    doc = json.loads((out / "compare.json").read_text())
    assert [r["controller"] for r in doc["rows"]] == ["ctc", "pd_gravity"]
    assert (out / "compare_errors.png").stat().st_size > 5000 and (out / "compare_torques.png").is_file()


def test_check_with_a_config_adds_the_plants_bounds(tmp_path, capsys):
    """`ctc check --config run.toml --json` holds the rows of (2.4) and (2.6) for that run's plant."""
    cfg = tmp_path / "run.toml"
    cfg.write_text('[plant]\nviscous = [0.8, 0.5]\ndisturbance = { kind = "constant", value = [0.3, 0.4] }\n')
    assert main(["check", "--config", str(cfg), "--samples", "50", "--json", "--quiet"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)["checks"]}
    assert rows["friction: f_B = max F_v"]["value"] == 0.8
    assert rows["disturbance: d_B = max ‖τ_d(t)‖"]["value"] == pytest.approx(0.5)


def test_check_symbolic_adds_the_derived_rows(capsys):
    """`ctc check --symbolic` adds the symbolic rows (M, C, G, τ, Y against Pinocchio; 2.3 exact) and passes."""
    assert main(["check", "--symbolic", "--samples", "50", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["checks"]
    symbolic = [r for r in rows if r["section"] in ("symbolic", "2.3")]
    assert len(symbolic) >= 5 and all(r["passed"] for r in symbolic)


def test_derive_prints_the_paper_arm_and_writes_c(tmp_path, capsys):
    """`ctc derive` prints the two-link M, C, G in markdown; --format c --out writes a header and a source."""
    assert main(["derive"]) == 0
    text = capsys.readouterr().out
    assert "## Symbols" in text and "l_{1}" in text and "paper symbols" in text
    assert main(["derive", "--format", "c", "--out", str(tmp_path / "arm")]) == 0
    assert (tmp_path / "arm.c").is_file() and (tmp_path / "arm.h").is_file()


@pytest.mark.slow
def test_identify_on_ctcs_own_record(tmp_path, capsys):
    """`ctc identify RUN` on a noise-free ctc run: the base parameters are the URDF's (relative error ≤ 1e-6)."""
    from ctc.identification.excitation import excitation
    from ctc.robot import load_robot

    robot = load_robot("two_link")
    exc = excitation(robot, harmonics=3, period=4.0, random_trials=5, seed=1)
    traj = tmp_path / "traj.toml"
    import tomli_w

    traj.write_text(tomli_w.dumps({"trajectory": exc.trajectory.to_dict(), "simulation": {"duration": 4.0}}))
    run = tmp_path / "run"
    assert (
        main(["simulate", "--config", str(traj), "--out", str(run), "--no-figures", "--quiet", "--allow-limits"]) == 0
    )
    out = tmp_path / "ident"
    assert main(["identify", str(run), "--out", str(out), "--no-figures", "--no-consistent"]) == 0
    doc = json.loads((out / "identified.json").read_text())
    assert doc["base_parameters"] == 6 and doc["rank"] == 6
    errors = [abs(p["relative_error"]) for p in doc["parameters"] if p.get("relative_error") is not None]
    assert errors and max(errors) <= 1e-6


def test_coulomb_smoothing_is_a_flag_too(tmp_path):
    """--coulomb-smoothing EPS sets [plant] coulomb_smoothing (it was TOML only); a non-positive one is refused."""
    out = tmp_path / "run"
    argv = ["simulate", "--coulomb", "0.2", "--duration", "0.05", "--no-figures", "--quiet", "--out", str(out)]
    assert main([*argv, "--coulomb-smoothing", "0.01"]) == 0
    assert RunSpec.load(out / "config.toml").plant.coulomb_smoothing == 0.01
    assert main([*argv, "--coulomb-smoothing", "-1", "--force"]) == 2


def test_friction_step_is_a_flag_and_the_summary_says_the_step_taken(tmp_path, capsys):
    """--friction-step implicit sets [plant] friction_step; the summary's sub-steps say it; an unknown one: exit 2."""
    out = tmp_path / "run"
    argv = ["simulate", "--coulomb", "0.5", "--duration", "0.5", "--no-figures", "--quiet", "--out", str(out)]
    assert main([*argv, "--friction-step", "implicit"]) == 0
    assert RunSpec.load(out / "config.toml").plant.friction_step == "implicit"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["substeps"]["friction_step"] == "implicit"
    assert main([*argv, "--force"]) == 0  # the default: sub-steps near a reversal
    assert json.loads((out / "summary.json").read_text())["substeps"]["friction_step"] == "substep"
    with pytest.raises(SystemExit) as stop:
        main([*argv, "--friction-step", "backward", "--force"])
    assert stop.value.code == 2 and "--friction-step: invalid choice: 'backward'" in capsys.readouterr().err


def test_the_summary_and_figures_name_what_the_controller_does_not_know(tmp_path, capsys):
    """Payload, friction, disturbance, noise and delay: listed in summary.json, in one printed line, in the titles."""
    out = tmp_path / "run"
    argv = ["simulate", "--payload", "0.5@link2:0,0,-0.2", "--coulomb", "0,0.4", "--disturbance", "0.3,0",
            "--position-noise", "1e-4", "--control-period", "0.001", "--delay-periods", "2", "--seed", "3",
            "--duration", "0.2", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    expected = ["payload 0.5 kg on link2", "coulomb friction", "constant disturbance", "position noise 0.0001",
                "delay 2 periods"]  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert summary["unmodelled"] == expected
    assert "the plant holds what the controller does not know: " + ", ".join(expected) in printed.splitlines()
    assert "--control-period 0.001" not in printed  # sampled already: no hint
    result = SimulationResult.load(out)
    result.info = RunInfo(**{k: summary[k] for k in ("robot", "control_mode", "plant", "sensor", "delay_periods")})
    title = run_figure(result, "errors.png")._suptitle.get_text()
    assert "payload 0.5 kg on link2" in title and "delay 2 periods" in title.replace("\n", " ")


def test_an_exact_continuous_run_says_where_the_papers_errors_come_from(tmp_path, capsys):
    """The default run tracks to ~1e-12: one line says the paper's 1e-3 errors come with --control-period 0.001."""
    assert main(["simulate", "--duration", "0.5", "--out", str(tmp_path / "run")]) == 0
    printed = capsys.readouterr().out.splitlines()
    hints = [line for line in printed if "--control-period 0.001" in line]
    assert len(hints) == 1 and "round-off" in hints[0]
    assert "nothing the controller does not know" in "\n".join(printed)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["unmodelled"] == [] and max(summary["max_abs_error"]) < 1e-9


def test_friction_the_law_compensates_with_the_urdfs_values_is_known(tmp_path):
    """URDF friction compensated by the law is not listed; a given Coulomb friction still is (not the model's)."""
    text = chain_urdf(2).replace("</joint>", '<dynamics damping="0.2" friction="0.0"/></joint>')
    urdf = tmp_path / "damped.urdf"
    urdf.write_text(text)
    runs = {}
    for name, extra in (("model", []), ("given", ["--coulomb", "0.3"])):
        out = tmp_path / name
        assert main(["simulate", "--robot", str(urdf), "--friction-compensation", "model", "--duration", "0.05",
                     "--out", str(out), "--quiet", "--no-figures", *extra]) == 0  # fmt: skip
        runs[name] = json.loads((out / "summary.json").read_text())["unmodelled"]
    assert runs == {"model": [], "given": ["coulomb friction"]}
