"""Sweep specs: axis keys onto run configs, designs, case ids and seeds, and what is refused."""

from __future__ import annotations

import numpy as np
import pytest

from ctc.controller.spec import ControllerSpec
from ctc.exceptions import InvalidConfig
from ctc.plant.payload import Payload
from ctc.plant.plant import PlantSpec
from ctc.spec.paths import parse_path
from ctc.spec.run_spec import RunSpec
from ctc.sweeps import CaseSet, spec_from_dict
from ctc.sweeps.cases import case_seed
from ctc.sweeps.spec import spec_diff


def test_dotted_keys_map_onto_run_config_fields():
    """controller.kp is kp, simulation.control_period control_period, a bare field name its own section's key."""
    spec = RunSpec().with_values({"controller.kp": 20.0, "simulation.control_period": 0.002, "duration": 2.0})
    assert (spec.controller.kp, spec.simulation.control_period, spec.simulation.duration) == (20.0, 0.002, 2.0)
    assert parse_path("duration", RunSpec).dotted == "simulation.duration"


def test_wn_replaces_the_base_gains_as_in_runs():
    """controller.wn over a base with kp/kd drops them and keeps the base's zeta (RunSpec.with_values's rule)."""
    spec = RunSpec(controller=ControllerSpec(kp=40.0, kd=12.6))
    c = spec.with_values({"controller.wn": 5.0, "controller.zeta": 1.0}).controller
    assert (c.kp, c.kd, c.wn, c.zeta) == (None, None, 5.0, 1.0)


def test_a_scalar_over_a_per_joint_list_applies_to_every_joint():
    """plant.coulomb = 0.5 over the base's [0.6, 0.4] is [0.5, 0.5]."""
    spec = RunSpec(plant=PlantSpec(coulomb=(0.6, 0.4))).with_values({"plant.coulomb": 0.5})
    assert spec.plant == PlantSpec(coulomb=(0.5, 0.5))


def test_a_nested_key_changes_the_base_table_or_builds_it_with_its_link():
    """plant.payload.mass changes the base's payload; with plant.payload.link given it builds one."""
    base = RunSpec.from_dict({"plant": {"payload": {"link": "link2", "mass": 0.1, "com": [0, 0, 0.2]}}})
    assert base.with_values({"plant.payload.mass": 0.5}).plant.payload == (Payload("link2", 0.5, (0, 0, 0.2)),)
    built = RunSpec().with_values({"plant.payload.link": "link2", "plant.payload.mass": 0.5})
    assert built.plant == PlantSpec(payload=(Payload("link2", 0.5),))


def test_a_key_into_a_list_of_payloads_applies_to_each_or_to_the_indexed_one():
    """plant.payload.mass sets every payload of a list; plant.payload[1].mass only the second."""
    base = RunSpec(plant=PlantSpec(payload=(Payload("link1", 0.1), Payload("link2", 0.2))))
    every = base.with_values({"plant.payload.mass": 0.5}).plant.payload
    one = base.with_values({"plant.payload[1].mass": 0.5}).plant.payload
    assert [p.mass for p in every] == [0.5, 0.5]
    assert [p.mass for p in one] == [0.1, 0.5]


@pytest.mark.parametrize(
    ("axes", "named"),
    [
        ({"controller.kq": [1, 2]}, "controller.kq"),
        ({"plant.payloads.mass": [1, 2]}, "plant.payloads.mass"),
        ({"controller.kp": ["ten"]}, "controller.kp"),
        ({"controller.kp": [10, 10.0]}, "controller.kp"),
        ({"controller.kp": []}, "controller.kp"),
        ({"simulation.seed": [1, 2]}, "simulation.seed"),
        ({"controller.kp": {"uniform": [1, 2]}}, "controller.kp"),
    ],
)
def test_a_bad_axis_key_or_value_is_refused_naming_it(axes, named):
    """Unknown keys, wrong types, repeated or empty grid lists, a seed axis, a grid distribution: named."""
    with pytest.raises(InvalidConfig, match=named.replace(".", r"\.")):
        spec_from_dict({"sweep": axes})


def test_grid_cases_are_the_product_in_c_order():
    """A 3 x 2 grid has 6 cases, the first axis slowest."""
    cases = CaseSet(spec_from_dict({"sweep": {"controller.kp": [10, 20, 40], "controller.kd": [5.0, 9.0]}}))
    assert len(cases) == 6
    assert [tuple(c.values.values()) for c in cases] == [(k, d) for k in (10, 20, 40) for d in (5.0, 9.0)]


def test_lhs_puts_one_case_in_every_stratum_of_every_axis():
    """Latin hypercube, n = 50: each axis's values fall once in each of the 50 equal strata of its range."""
    spec = spec_from_dict(
        {"sweep": {"kind": "lhs", "n": 50, "seed": 3, "plant.coulomb": {"uniform": [0.0, 1.0]},
                   "controller.kp": {"uniform": [10.0, 60.0]}}}
    )  # fmt: skip
    cases = list(CaseSet(spec))
    for key, (lo, hi) in (("plant.coulomb", (0.0, 1.0)), ("controller.kp", (10.0, 60.0))):
        strata = sorted(int((c.values[key] - lo) / (hi - lo) * 50) for c in cases)
        assert strata == list(range(50))


def test_ids_are_stable_and_seeds_derive_from_the_spec_seed_and_index():
    """The same spec gives the same ids; case i's seed is SeedSequence(seed).spawn's i-th, shifted to 63 bits."""
    data = {"sweep": {"kind": "random", "n": 5, "seed": 7, "plant.coulomb": {"uniform": [0.0, 1.0]}}}
    a, b = CaseSet(spec_from_dict(data)), CaseSet(spec_from_dict(data))
    assert a.ids == b.ids and len(set(a.ids)) == 5
    spawned = np.random.SeedSequence(7).spawn(5)
    assert [c.seed for c in a] == [int(s.generate_state(1, np.uint64)[0]) >> 1 for s in spawned]
    assert [c.seed for c in a] == [case_seed(7, i) for i in range(5)]
    assert a[2].spec(a.spec.base).simulation.seed == a[2].seed


def test_seeds_same_gives_every_case_the_spec_seed():
    """With `seeds = "same"` every case runs with the spec's seed."""
    cases = CaseSet(spec_from_dict({"sweep": {"seed": 11, "seeds": "same", "controller.kp": [10, 20]}}))
    assert {c.seed for c in cases} == {11}


def test_spec_diff_names_the_keys_that_differ():
    """A changed axis and a changed base value are named by their dotted keys."""
    a = spec_from_dict({"duration": 1.0, "sweep": {"controller.kp": [10, 20]}}).canonical()
    b = spec_from_dict({"duration": 2.0, "sweep": {"controller.kp": [10, 30]}}).canonical()
    assert spec_diff(a, b) == ["base.simulation.duration", "sweep.axes.controller.kp"]
