"""`ctc check`: exit 0 on the paper's arm, 1 on a perturbed copy, 2 on bad usage."""

from __future__ import annotations

import json
import re

import pytest

from ctc.cli import main
from ctc.robot import two_link_urdf_path


def test_check_passes_on_the_paper_arm(capsys):
    """The default robot passes every closed-form comparison and prints a table."""
    assert main(["check"]) == 0
    out = capsys.readouterr().out
    assert "overall: PASS" in out
    assert "M (CRBA) vs closed form" in out


def test_check_json_reports_errors_below_1e9(capsys):
    """--json prints every comparison with its max abs and relative error, all ≤ 1e-9."""
    assert main(["check", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] is True
    names = [c["name"] for c in report["checks"]]
    assert any(n.startswith("M ") for n in names) and any(n.startswith("RNEA") for n in names)
    assert all(c["value"] <= 1e-9 for c in report["checks"] if c["section"] == "closed form")


def test_check_fails_on_a_perturbed_mass(tmp_path, capsys):
    """A copy of the URDF with m2 changed by 1 % fails the comparison with Table 1: exit 1."""
    text = two_link_urdf_path().read_text()
    perturbed, count = re.subn(r'<mass value="2.0458"/>', '<mass value="2.066258"/>', text)
    assert count == 1
    path = tmp_path / "wrong.urdf"
    path.write_text(perturbed)
    assert main(["check", "--robot", str(path), "--paper-params"]) == 1
    assert "FAIL" in capsys.readouterr().out


def test_check_of_the_committed_file_passes(capsys):
    """The committed file, given by path with --paper-params, passes too (any gravity)."""
    assert main(["check", "--robot", str(two_link_urdf_path()), "--paper-params"]) == 0


def test_bad_usage_exits_2(capsys, tmp_path):
    """A missing file is one line on stderr and exit 2; a bad flag is argparse's exit 2."""
    assert main(["check", "--robot", str(tmp_path / "nope.urdf")]) == 2
    err = capsys.readouterr().err
    assert "nope.urdf" in err and "Traceback" not in err
    with pytest.raises(SystemExit) as exc:
        main(["check", "--samples", "-3"])
    assert exc.value.code == 2
