"""Payload identification from a log: `ctc identify --payload LINK`, the robot's own friction known, filtered data."""

from __future__ import annotations

import json

import numpy as np
import pytest
from identification_data import exact_data

from ctc.cli import main
from ctc.identification.payload import identify_payload, known_friction
from ctc.plant.friction import Friction
from ctc.plant.payload import Payload, with_payloads

FRICTION = Friction(np.array([0.3, 0.2]), np.array([0.5, 0.4]))
PAYLOAD = Payload(link="tool", mass=0.5, com=(0.01, 0.02, 0.03))


def test_cli_payload_of_a_ctc_run_is_written_and_printed(tmp_path, capsys):
    """`ctc identify RUN --payload tool` on a run with a 0.5 kg payload and F_v = 0.2: payload.json holds m, c (1e-8).

    The run's [plant] viscous friction is taken as known (the URDF has none); c_y is not identifiable
    (planar arm) and says so; the summary prints the mass with its standard error.
    """
    run, out = tmp_path / "run", tmp_path / "payload"
    sim = ["simulate", "--payload", "0.5@tool:0.01,0.02,0.03", "--viscous", "0.2", "--duration", "4"]
    assert main([*sim, "--out", str(run), "--no-figures", "--quiet", "--allow-limits"]) == 0
    capsys.readouterr()
    assert main(["identify", str(run), "--payload", "tool", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "payload.json").read_text())
    assert doc["link"] == "tool" and doc["robot"] == "two_link"
    assert doc["mass_kg"] == pytest.approx(0.5, rel=1e-8)
    assert doc["com_m"][0] == pytest.approx(0.01, abs=1e-8) and doc["com_m"][2] == pytest.approx(0.03, abs=1e-8)
    assert doc["com_m"][1] is None
    assert doc["known_friction"]["viscous"] == [0.2, 0.2] and doc["data"]["derivatives"] == "recorded"
    assert "mass: 0.5 ± " in text and "y not identifiable" in text


def test_known_friction_is_the_urdfs_unless_the_run_gives_its_own(two_link, tmp_path):
    """known_friction: None for the paper's arm (no <dynamics>); a run's [plant] viscous/coulomb/ε replace it."""
    assert known_friction(exact_data(two_link, 1), two_link) is None
    (tmp_path / "config.toml").write_text("[plant]\nviscous = 0.3\ncoulomb = [0.5, 0.4]\ncoulomb_smoothing = 0.002\n")
    (tmp_path / "record.csv").write_text("t,q_joint1,q_joint2,tau_joint1,tau_joint2\n")
    got = known_friction(tmp_path, two_link)
    assert got is not None and got.smoothing == 0.002
    np.testing.assert_array_equal(got.viscous, [0.3, 0.3])
    np.testing.assert_array_equal(got.coulomb, [0.5, 0.4])
    assert known_friction(tmp_path, two_link, smoothing=0.01).smoothing == 0.01


def test_payload_from_positions_and_torques_with_coulomb_friction(two_link, tmp_path):
    """t, q, τ only (1 kHz, noise-free, known F_v and F_c): m to 3e-6, its standard error ≤ 1e-5 kg (was 1e-3).

    The known friction torque and the payload's columns are filtered as τ is (parallel filtering).
    """
    plant = with_payloads(two_link.model, [PAYLOAD])
    data = exact_data(two_link, 1, dt=1e-3, friction=FRICTION, model=plant)
    path = tmp_path / "log.csv"
    header = "t,q_joint1,q_joint2,tau_joint1,tau_joint2"
    np.savetxt(path, np.column_stack([data.t, data.q, data.tau]), delimiter=",", header=header, comments="")
    est = identify_payload(path, two_link, "tool", friction=FRICTION)
    assert abs(est.mass - 0.5) <= 3e-6 * 0.5 and est.mass_std <= 1e-5
    assert abs(est.com[0] - 0.01) <= 1e-6 and abs(est.com[2] - 0.03) <= 1e-6
