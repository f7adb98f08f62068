"""The [controller] section: K_p, K_d or one pair of time-domain specs, as `ctc gains` takes them."""

from __future__ import annotations

import numpy as np
import pytest

import ctc.gains as gains
from ctc.cli import main
from ctc.controller.spec import ControllerSpec
from ctc.exceptions import InvalidConfig
from ctc.spec.run_spec import RunSpec

PAIRS = {
    "wn/zeta": ({"wn": 7.0, "zeta": 0.8}, gains.gains_from_wn_zeta(7.0, 0.8)),
    "overshoot/settling_time": (
        {"overshoot": 5.0, "settling_time": 0.8},
        gains.gains_from_overshoot_settling(5.0, 0.8),
    ),
    "rise_time/zeta": ({"rise_time": 0.3, "zeta": 0.9}, gains.gains_from_rise_time(0.3, 0.9)),
    "bandwidth/zeta": ({"bandwidth": 4.0, "zeta": 1.0}, gains.gains_from_bandwidth(4.0, 1.0)),
}


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_each_pair_of_specs_gives_the_gains_ctc_gains_gives(name):
    """A spec pair in [controller] makes the K_p, K_d of its ctc.gains function, on every joint."""
    given, expected = PAIRS[name]
    made = ControllerSpec(**given).gains(2)
    np.testing.assert_array_equal(made.kp, expected.to_gains(2).kp)
    np.testing.assert_array_equal(made.kd, expected.to_gains(2).kd)


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_ctc_simulate_takes_every_spec_of_ctc_gains(name, tmp_path):
    """`ctc simulate --overshoot 5 --settling-time 0.8` (each pair): the run's config holds the gains it gives."""
    given, expected = PAIRS[name]
    flags = [x for k, v in given.items() for x in (f"--{k.replace('_', '-')}", str(v))]
    out = tmp_path / "run"
    assert main(["simulate", *flags, "--duration", "0.05", "--no-figures", "--quiet", "--out", str(out)]) == 0
    resolved = RunSpec.load(out / "config.toml").controller
    np.testing.assert_allclose(resolved.gains(2).kp, expected.to_gains(2).kp, rtol=1e-15)
    np.testing.assert_allclose(resolved.gains(2).kd, expected.to_gains(2).kd, rtol=1e-15)
    assert resolved.overshoot is None and resolved.wn is None  # resolved to the gains


def test_half_a_pair_names_the_missing_key_and_two_pairs_are_refused():
    """--overshoot alone asks for settling_time; specs of two pairs, or specs with kp, are refused by name."""
    with pytest.raises(InvalidConfig) as err:
        ControllerSpec(overshoot=5.0).gains(2)
    assert err.value.key == "controller.settling_time" and "go together" in str(err.value)
    with pytest.raises(InvalidConfig, match="not several"):
        ControllerSpec(overshoot=5.0, wn=6.0)
    with pytest.raises(InvalidConfig, match="either kp/kd"):
        ControllerSpec(kp=40.0, bandwidth=4.0)


def test_a_pair_given_over_a_file_replaces_the_files_gains_and_an_axis_keeps_its_partner():
    """Flags over a file: a new pair drops the file's other gains; one key of a pair keeps the other (a sweep axis)."""
    base = RunSpec.from_dict({"controller": {"wn": 6.0, "zeta": 0.9}})
    over = base.with_values({"controller.overshoot": 5.0, "controller.settling_time": 0.8})
    assert (over.controller.wn, over.controller.zeta, over.controller.overshoot) == (None, None, 5.0)
    axis = base.with_values({"controller.wn": 9.0})
    assert (axis.controller.wn, axis.controller.zeta) == (9.0, 0.9)
    rise = base.with_values({"controller.rise_time": 0.3})  # zeta serves both pairs
    assert (rise.controller.wn, rise.controller.zeta, rise.controller.rise_time) == (None, 0.9, 0.3)
