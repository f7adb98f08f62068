"""Payloads and perturbations whose inertia overflows are refused naming the key (issue 21, item 4)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from ctc.cli import main
from ctc.exceptions import InvalidConfig
from ctc.plant.payload import Payload, parse_payload_flag, with_payloads
from ctc.plant.perturb import perturbed
from ctc.plant.plant import build_plant


def test_the_cli_refuses_a_payload_whose_inertia_overflows(tmp_path, capsys):
    """``--payload "1e300@link2:1e10,0,0"`` (m |c|² = 1e320 kg m²): one line naming --payload, exit 2, no output."""
    out = tmp_path / "run"
    code = main(
        ["simulate", "--payload", "1e300@link2:1e10,0,0", "--duration", "0.05", "--no-figures", "--out", str(out)]
    )
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "--payload mass" in err and "inertia about the link's origin that is not finite" in err
    assert not out.exists()


@pytest.mark.parametrize(("mass", "com"), [(1e300, (1e10, 0, 0)), (1.0, (0, 3e154, 0))], ids=["heavy", "far"])
def test_a_payload_table_whose_inertia_overflows_is_refused(mass, com):
    """A payload of finite mass and centre of mass whose inertia about the link's origin overflows: key ``mass``."""
    with pytest.raises(InvalidConfig, match=r"config 'mass': .* not finite \(m \|c\|\^2 overflows\)"):
        Payload("link2", mass, com)


def test_payloads_whose_sum_overflows_on_one_joint_are_refused(two_link):
    """Two 1e308 kg payloads on link2, each finite: the joint's summed inertia is not, refused as plant.payload."""
    heavy = [Payload("link2", 1e308), Payload("link2", 1e308)]
    with pytest.raises(InvalidConfig, match=r"config 'plant.payload': the inertia of joint 'joint2' .* is not finite"):
        with_payloads(two_link.model, heavy)
    with pytest.raises(InvalidConfig, match=r"plant\.payload"):
        build_plant(two_link, payload=heavy)


def test_a_perturbation_whose_inertia_overflows_is_refused(two_link):
    """A body of 1e308 kg (finite) perturbed by 10 %: its pseudo-inertia overflows; refused naming plant.perturb."""
    model = two_link.model.copy()
    model.inertias[1] = pin.Inertia(1e308, np.zeros(3), 1e308 * np.eye(3))
    with pytest.raises(InvalidConfig, match=r"config 'plant.perturb': the perturbed inertia of joint 'joint1'"):
        perturbed(model, 10.0, 7)


def test_finite_payloads_and_perturbations_still_pass(two_link):
    """The refusals leave ordinary values alone: a 0.5 kg payload 0.2 m out and a 10 % perturbation are finite."""
    model = perturbed(with_payloads(two_link.model, [parse_payload_flag("0.5@link2:0,0,-0.2")]), 10.0, 7)
    assert all(np.all(np.isfinite(model.inertias[i].toDynamicParameters())) for i in range(1, model.njoints))
