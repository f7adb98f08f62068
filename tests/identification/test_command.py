"""`ctc identify` on logs ctc did not write: --torque-timing, --payload, and their bad input (one line, exit 2)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from identification_data import computed_torque_log, exact_data

from ctc.cli import main


def write_log(path, log) -> str:
    """A CSV of t, positions and torques of the paper's arm (what a real robot's logger gives)."""
    table = np.column_stack([log["t"], log["q"], log["tau"]])
    header = "time [s],pos_joint1 [rad],pos_joint2 [rad],effort_joint1 [N m],effort_joint2 [N m]"
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.17g")
    return str(path)


def relative_errors_in(doc: dict) -> list[float]:
    """Relative errors of identified.json's parameters, |Φ̂ − Φ| over ‖Φ_b‖ for those whose nominal value is 0."""
    norm = float(np.linalg.norm([p["nominal"] for p in doc["parameters"]]))
    return [abs(p["value"] - p["nominal"]) / (abs(p["nominal"]) or norm) for p in doc["parameters"]]


def error_line(capsys) -> str:
    """The one line on stderr (fails on a traceback or more lines)."""
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "Traceback" not in err and len(lines) == 1, err
    assert lines[0].startswith("ctc identify: error: "), lines[0]
    return lines[0]


def test_torque_timing_held_reaches_the_fit_of_a_sampled_controllers_log(two_link, tmp_path):
    """--torque-timing held on a zero-order-hold controller's CSV: base parameters to 1e-4, shift Δt/2 in the json.

    The default (sampled) leaves ≥ 1e-2 on the same log: the half step matters.
    """
    path = write_log(tmp_path / "log.csv", computed_torque_log(two_link, 2e-3, sampled=True))
    docs = {}
    for timing in ("held", None):
        out = tmp_path / f"out_{timing}"
        extra = [] if timing is None else ["--torque-timing", timing]
        assert main(["identify", path, "--out", str(out), "--no-figures", "--no-consistent", *extra]) == 0
        docs[timing] = json.loads((out / "identified.json").read_text())
    held, default = docs["held"], docs[None]
    assert held["data"]["torque_timing"] == "held" and held["data"]["torque_shift_s"] == pytest.approx(1e-3)
    assert default["data"]["torque_timing"] == "sampled" and default["data"]["torque_shift_s"] == 0.0
    assert max(relative_errors_in(held)) <= 1e-4 and max(relative_errors_in(default)) >= 1e-2


def test_help_states_the_torque_timing_default_and_why_and_the_payload(capsys):
    """`ctc identify --help` says 'sampled' is the default and why, what 'held' shifts, and what --payload does."""
    with pytest.raises(SystemExit) as done:
        main(["identify", "--help"])
    assert done.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--torque-timing {sampled,held}" in text
    assert (
        "'sampled' (default: tau_k at t_k" in text and "a wrong half-step shift costs as much as a missing one" in text
    )
    assert "'held' (tau_k applied over [t_k, t_k+1)" in text and "shifted half a step" in text
    assert "--payload LINK" in text and "payload.json" in text
    assert "default: 10x the motion's bandwidth" in text


@pytest.mark.parametrize(
    ("flags", "names"),
    [
        (["--torque-timing", "bogus"], ["'bogus'", "sampled, held"]),
        (["--payload", "nosuchlink"], ["'nosuchlink'", "tool"]),
        (["--payload", "tool", "--friction", "viscous"], ["--friction does not apply"]),
        (["--payload", "tool", "--validate", "other"], ["--validate does not apply"]),
        (["--payload", "base"], ["'base' is fixed to the world"]),
    ],
)
def test_bad_identify_flags_give_one_line_and_exit_2(two_link, tmp_path, capsys, flags, names):
    """A bad --torque-timing or --payload: exit 2, one line naming it (and the valid ones), no output folder."""
    path = write_log(
        tmp_path / "log.csv", {"t": np.arange(100) * 0.01, "q": np.zeros((100, 2)), "tau": np.zeros((100, 2))}
    )
    out = tmp_path / "out"
    assert main(["identify", path, "--out", str(out), *flags]) == 2
    line = error_line(capsys)
    for name in names:
        assert name in line, line
    assert not out.exists()


def test_payload_of_a_log_states_its_filter(two_link, tmp_path, capsys):
    """--payload on t, q, τ with --cutoff 5: m to 1e-4; payload.json and the summary say the cut-off was given."""
    from ctc.plant.payload import Payload, with_payloads

    plant = with_payloads(two_link.model, [Payload(link="tool", mass=0.5, com=(0.01, 0.0, 0.03))])
    data = exact_data(two_link, 1, dt=2e-3, model=plant)
    path = write_log(tmp_path / "log.csv", {"t": data.t, "q": data.q, "tau": data.tau})
    out = tmp_path / "p"
    argv = ["identify", path, "--payload", "tool", "--cutoff", "5", "--out", str(out)]
    assert main(argv) == 0
    doc = json.loads((out / "payload.json").read_text())
    assert doc["data"]["filter"]["cutoff"] == "given" and doc["data"]["cutoff_hz"] == 5.0
    assert doc["mass_kg"] == pytest.approx(0.5, rel=1e-4)
    assert "cut-off 5 Hz, given" in capsys.readouterr().out
