"""Identification data: header names with units, continuous joints' cos/sin columns, arrays without derivatives."""

from __future__ import annotations

import json

import numpy as np
import pytest
from identification_data import exact_data, positions_and_torques

from ctc.cli import main
from ctc.exceptions import InvalidData
from ctc.identification.data import as_data, bare_name, read_data, to_configurations
from ctc.record.layout import record_columns
from ctc.robot import load_robot


@pytest.mark.parametrize(
    ("header", "name"),
    [
        ("q_joint1 [rad]", "q_joint1"),
        ("q_joint1[0] [1]", "q_joint1[0]"),  # a continuous joint's cos entry, as ctc records it
        ("q_joint1[0] [rad]", "q_joint1[0]"),
        ("q_joint1[0]", "q_joint1[0]"),  # brackets right after the name are part of it
        ("  time (s) ", "time"),
        ("tau_joint2 [N m]", "tau_joint2"),
        ("a_joint1 [rad/s^2]", "a_joint1"),
        ("pos_a", "pos_a"),
    ],
)
def test_only_a_bracket_after_a_blank_is_a_unit(header, name):
    """bare_name strips "[unit]" / "(unit)" after a blank only: "q_joint1[0] [rad]" keeps "q_joint1[0]"."""
    assert bare_name(header) == name


def test_continuous_joint_cos_sin_columns_are_read_as_configurations(tmp_path):
    """A CSV in ctc's naming (q_joint1[0] [1], q_joint1[1] [1] ...) gives the configurations written (1e-12).

    They were read as q_joint1 twice: the cos entry taken for the angle.
    """
    robot = load_robot("double_pendulum_continuous")
    t = np.arange(0.0, 2.0, 0.01)
    x = np.column_stack([np.pi * t, 0.3 * np.sin(2.0 * t)])  # joint 1 turns, joint 2 swings
    v = np.column_stack([np.full_like(t, np.pi), 0.6 * np.cos(2.0 * t)])
    a = np.column_stack([np.zeros_like(t), -1.2 * np.sin(2.0 * t)])
    q = to_configurations(robot, x)
    fields = (("q", "q", "config"), ("v", "v", "velocity"), ("tau", "v", "effort"), ("a", "v", "acceleration"))
    header = record_columns(robot.config_names, robot.dof_names, ["1"] * robot.nq, fields=fields)
    path = tmp_path / "continuous.csv"
    table = np.column_stack([t, q, v, np.zeros_like(v), a])
    np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    data = read_data(path, robot)
    assert data.derivatives == "recorded"
    np.testing.assert_allclose(data.q, q, rtol=0, atol=1e-12)


@pytest.mark.slow
def test_identify_on_ctcs_own_record_of_a_continuous_joint_robot_is_exact(tmp_path):
    """`ctc simulate` then `ctc identify --friction viscous` on double_pendulum_continuous: every base parameter 1e-6.

    Its record names the cos/sin entries q_joint1[0] [1], q_joint1[1] [1]; the URDF's damping 0.05 is the plant's.
    """
    run, out = tmp_path / "run", tmp_path / "ident"
    robot = ["--robot", "double_pendulum_continuous"]
    assert main(["simulate", *robot, "--duration", "3", "--record", "csv", "--out", str(run), "--no-figures"]) == 0
    argv = ["identify", str(run), *robot, "--friction", "viscous", "--out", str(out), "--no-figures", "--no-consistent"]
    assert main(argv) == 0
    doc = json.loads((out / "identified.json").read_text())
    errors = [p["relative_error"] for p in doc["parameters"]]
    assert doc["data"]["derivatives"] == "recorded" and max(errors) <= 1e-6, errors


def test_arrays_of_positions_and_torques_get_filtered_derivatives(two_link):
    """A mapping with t, q, τ only: v and a are estimated (filtered), the same as from the CSV of those columns."""
    data = exact_data(two_link, 1, dt=0.005)
    got = as_data(positions_and_torques(data), two_link)
    assert got.lowpass is not None and got.derivatives.startswith("filtered")
    trim = got.lowpass.edge_samples
    np.testing.assert_allclose(got.v, data.v[trim:-trim], rtol=0, atol=1e-3 * np.max(np.abs(data.v)))
    np.testing.assert_array_equal(got.tau, data.tau[trim:-trim])  # as measured: the fit filters τ with W


def test_arrays_without_derivatives_need_times(two_link):
    """Arrays q and τ without v, a and without t raise InvalidData naming t (derivatives need the sampling)."""
    data = exact_data(two_link, 1)
    with pytest.raises(InvalidData, match="arrays t missing"):
        as_data({"q": data.q, "tau": data.tau}, two_link)


def _log(path, t, q, tau):
    header = "t,q_joint1,q_joint2,tau_joint1,tau_joint2"
    np.savetxt(path, np.column_stack([t, q, tau]), delimiter=",", header=header, comments="")
    return path


@pytest.mark.parametrize(("where", "words"), [("q", "q: not finite at row 50 (joint1)"),
                                              ("tau", "tau: not finite at row 50 (joint2)"),
                                              ("t", "time column 't': not finite at row 50")])  # fmt: skip
def test_a_nan_in_a_log_is_named_at_its_row_before_any_filter(tmp_path, capsys, where, words):
    """One NaN at row 50 of a positions-and-torques log: named at row 50 (the filter spread it to row 0 before)."""
    t = np.arange(300) * 0.01
    q = np.column_stack([np.sin(t), np.cos(t)])
    tau = 2.0 * q
    {"q": q[:, 0], "tau": tau[:, 1], "t": t}[where][50] = np.nan
    log = _log(tmp_path / "log.csv", t, q, tau)
    assert main(["identify", str(log), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
