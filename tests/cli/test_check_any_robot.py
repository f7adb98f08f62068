"""`ctc check --robot R` runs the Sec. 2 properties on any robot; `ctc robots` lists the names that load."""

from __future__ import annotations

import json
import re

import pytest
from hypothesis import HealthCheck, given, settings
from strategies import chain_urdf, random_chain_urdf

from ctc.cli import main
from ctc.exceptions import InvalidConfig
from ctc.robot import two_link_urdf_path

FINGERS = "panda_finger_joint1,panda_finger_joint2"
SECTIONS = {"2.1", "2.2", "2.3", "2.5", "1.a", "eq. 1", "energy"}


def _json(capsys, argv) -> tuple[int, dict]:
    code = main([*argv, "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_panda_with_the_default_samples_passes(capsys):
    """The Panda, fingers locked, passes every property over the default 500 states (μ1 > 0 reported)."""
    code, report = _json(capsys, ["check", "--robot", "panda", "--lock", FINGERS])
    assert code == 0 and report["passed"] is True
    assert report["samples"] == 500 and report["closed_form_samples"] is None
    assert {c["section"] for c in report["checks"]} == SECTIONS
    mu1 = next(c for c in report["checks"] if c["name"].startswith("M(q) positive definite"))
    assert mu1["value"] > 0


def test_ur5_table(capsys):
    """The UR5 passes; the table shows a row per property with its figure and 'overall: PASS'."""
    assert main(["check", "--robot", "ur5", "--samples", "100"]) == 0
    out = capsys.readouterr().out
    for name in ("μ1 = min λ_min", "μ2 = max λ_max", "c_B = max", "g_B = max", "Ṁ − 2C skew", "Y(q, q̇, q̈) Φ"):
        assert name in out
    assert "overall: PASS" in out and "FAIL" not in out


def test_continuous_double_pendulum_passes(capsys):
    """double_pendulum_continuous (nq = 4, nv = 2, zero limits and efforts) passes."""
    code, report = _json(capsys, ["check", "--robot", "double_pendulum_continuous", "--samples", "100"])
    assert code == 0 and report["passed"] is True


def test_a_file_named_two_link_is_not_the_paper_arm(capsys):
    """The committed URDF given by path (robot name 'two_link') gets no closed-form rows unless --paper-params."""
    code, report = _json(capsys, ["check", "--robot", str(two_link_urdf_path()), "--samples", "50"])
    assert code == 0 and "closed form" not in {c["section"] for c in report["checks"]}


def test_two_link_runs_properties_then_the_closed_form(capsys):
    """The default robot: the properties over 500 states, then the closed-form rows over 1000."""
    code, report = _json(capsys, ["check"])
    assert code == 0 and (report["samples"], report["closed_form_samples"]) == (500, 1000)
    sections = [c["section"] for c in report["checks"]]
    assert set(sections) == SECTIONS | {"closed form"} and sections[-1] == "closed form"


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(urdf=random_chain_urdf())
def test_random_chain_files_pass(urdf, tmp_path_factory):
    """A random valid chain given as a URDF file passes: exit 0."""
    path = tmp_path_factory.mktemp("chain") / "chain.urdf"
    path.write_text(urdf)
    assert main(["check", "--robot", str(path), "--samples", "30"]) == 0


def _two_link_with(tmp_path, old: str, new: str) -> str:
    text, count = re.subn(old, new, two_link_urdf_path().read_text(), count=1)
    assert count == 1
    path = tmp_path / "broken.urdf"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("old", "new"),
    [(r'iyy="[^"]+"', 'iyy="-1.0"'), (r'ixx="[^"]+"', 'ixx="5.0"'), (r'ixx="[^"]+"', 'ixx="abc"')],
    ids=["negative", "triangle", "unreadable"],
)
def test_invalid_inertia_is_refused_from_the_cli(tmp_path, capsys, old, new):
    """A URDF whose link1 inertia is negative, breaks the triangle inequality or does not parse: exit 2, link named."""
    path = _two_link_with(tmp_path, old, new)
    assert main(["check", "--robot", path, "--samples", "50"]) == 2
    err = capsys.readouterr().err
    assert "link1" in err and "Traceback" not in err and err.count("\n") == 1


def test_bad_robots_exit_2(capsys):
    """A floating-base name, and --paper-params on a six-joint arm, are one-line errors with exit 2."""
    assert main(["check", "--robot", "so100"]) == 2
    assert "floating base" in capsys.readouterr().err
    assert main(["check", "--robot", "ur5", "--paper-params"]) == 2
    err = capsys.readouterr().err
    assert "nq = nv = 2" in err and "Traceback" not in err


def test_robots_lists_the_names_that_load(monkeypatch, capsys):
    """`ctc robots` prints the loadable names with nq and nv; free-flyer robots are left out (--json too)."""
    from example_robot_data import robots_loader

    subset = {n: robots_loader.ROBOTS[n] for n in ("double_pendulum_continuous", "so100", "ur5")}
    monkeypatch.setattr(robots_loader, "ROBOTS", subset)
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"double_pendulum_continuous\s+4\s+2", out) and re.search(r"ur5\s+6\s+6", out)
    assert "so100" not in out
    code, listed = _json(capsys, ["robots"])
    assert code == 0 and listed["warnings"] == []
    assert [r["name"] for r in listed["robots"]] == ["two_link", "double_pendulum_continuous", "ur5"]


def test_a_check_that_would_not_fit_in_memory_is_refused_with_the_numbers(tmp_path, capsys, monkeypatch):
    """A 300-joint chain with a budget of 1 GiB: refused before any matrix is made, naming GiB and --samples to use.

    500 states × 6 matrices × 300² × 8 bytes = 2.0 GiB; 1 GiB holds 248 states. (The 1000-joint chain of the
    issue grew to 23 GB before this.)
    """
    import ctc.checks.suite as suite

    monkeypatch.setattr(suite, "memory_budget", lambda: 2**30)
    urdf = tmp_path / "chain300.urdf"
    urdf.write_text(chain_urdf(300))
    assert main(["check", "--robot", str(urdf)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == (
        "ctc check: error: config 'samples': 500 sampled states of a robot of 300 joints need about 2.01 GiB for "
        "their M and C matrices, more than the budget of 1 GiB: use --samples 248 or fewer"
    )
    suite.check_memory(248, 300, budget=2**30)  # what it offers fits
    with pytest.raises(InvalidConfig):
        suite.check_memory(249, 300, budget=2**30)
