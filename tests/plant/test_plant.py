"""The plant's parts (eq. 1): friction (2.4), disturbance (2.6), payloads, perturbations, sensors."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from ctc.exceptions import InvalidConfig
from ctc.plant.disturbance import Disturbance, disturbance_grid
from ctc.plant.friction import Friction, friction_of_model, stiffness
from ctc.plant.payload import Payload, parse_payload_flag, with_payloads
from ctc.plant.perturb import perturbed, pseudo_inertia
from ctc.plant.plant import build_plant
from ctc.plant.sensor import Sensor, quantize
from ctc.robot import load_robot
from ctc.spec import schema
from ctc.two_link import closed_form
from ctc.two_link.params import TABLE1

DYNAMICS_URDF = """<robot name="damped">
<link name="base"/>
<link name="l1"><inertial><origin xyz="0 0 -0.1"/><mass value="1"/>
  <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial></link>
<link name="l2"><inertial><origin xyz="0 0 -0.1"/><mass value="1"/>
  <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
  <limit effort="10" velocity="5" lower="-3" upper="3"/><dynamics damping="0.5" friction="0.2"/></joint>
<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0 0 -0.2"/><axis xyz="0 0 1"/>
  <limit effort="10" velocity="5" lower="-0.1" upper="0.1"/><dynamics damping="0.7" friction="0.4"/></joint>
</robot>
"""


# ---------------------------------------------------------------- friction (2.4)


def test_friction_is_viscous_plus_smoothed_coulomb():
    """F(q̇) = F_v q̇ + F_c tanh(q̇/ε), entry by entry, for single states and batches."""
    f = Friction(np.array([0.8, 0.5]), np.array([0.6, 0.4]), 1e-3)
    v = np.array([[0.1, -0.002], [0.0, 3.0]])
    expected = [[0.8 * 0.1 + 0.6 * math.tanh(100.0), -0.5 * 0.002 - 0.4 * math.tanh(2.0)], [0.0, 1.5 + 0.4]]
    np.testing.assert_allclose(f.force(v), expected, rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(f.force(v[0]), expected[0], rtol=1e-15)


def test_friction_obeys_its_bound_of_property_2_4():
    """‖F(q̇)‖ ≤ f_B ‖q̇‖ + k_B over random velocities, with f_B = max F_v and k_B = ‖F_c‖; k_B is reached."""
    f = Friction(np.array([0.8, 0.5, 0.1]), np.array([0.6, 0.4, 0.0]), 1e-2)
    f_b, k_b = f.bounds()
    assert (f_b, k_b) == (0.8, pytest.approx(math.hypot(0.6, 0.4)))
    v = np.random.default_rng(0).normal(0.0, 2.0, (2000, 3))
    lhs = np.linalg.norm(f.force(v), axis=1)
    assert np.all(lhs <= f_b * np.linalg.norm(v, axis=1) + k_b + 1e-12)
    assert np.linalg.norm(f.force(np.array([1e3, 1e3, 0.0])) - 0.8 * np.array([1e3, 0, 0])) > 0.0


def test_urdf_damping_and_friction_are_read(tmp_path):
    """<dynamics damping friction> become F_v and F_c of the joints, in model order."""
    path = tmp_path / "damped.urdf"
    path.write_text(DYNAMICS_URDF)
    f = friction_of_model(load_robot(path).model)
    np.testing.assert_array_equal(f.viscous, [0.5, 0.7])
    np.testing.assert_array_equal(f.coulomb, [0.2, 0.4])


def test_dry_friction_stiffness_is_its_slope_at_rest_over_mu1():
    """The stiffness bound is (F_v + F_c/ε)/μ1: 400/0.0127 ≈ 3e4 1/s for 0.4 N m at ε = 1e-3 on a light link."""
    f = Friction(np.array([0.0, 0.0]), np.array([0.0, 0.4]), 1e-3)
    assert stiffness(f, 0.0127) == pytest.approx(0.4 / 1e-3 / 0.0127)


def test_bad_friction_is_refused_with_its_key():
    """A wrong length, a negative coefficient or a zero smoothing names the key."""
    with pytest.raises(InvalidConfig, match=r"plant\.coulomb"):
        Friction(np.zeros(2), np.zeros(3))
    with pytest.raises(InvalidConfig, match=r"plant\.viscous.*>= 0"):
        Friction(np.array([-1.0, 0.0]), np.zeros(2))
    with pytest.raises(InvalidConfig, match=r"plant\.coulomb_smoothing"):
        Friction(np.zeros(2), np.zeros(2), 0.0)


# ---------------------------------------------------------------- disturbance (2.6)


def test_deterministic_disturbances_follow_their_formulas():
    """constant, step (0 before its time) and sine (A sin(2π f t + φ)) are summed on the grid."""
    t = np.arange(0, 2001) * 5e-4
    terms = [
        Disturbance("constant", value=(0.3, 0.0)),
        Disturbance("step", time=0.5, value=1.0),
        Disturbance("sine", amplitude=(0.0, 2.0), frequency_hz=3.0, phase=0.25),
    ]
    d = disturbance_grid(terms, t, 2)
    expected = np.stack([0.3 + (t >= 0.5), (t >= 0.5) + 2.0 * np.sin(2 * np.pi * 3.0 * t + 0.25)], axis=1)
    np.testing.assert_allclose(d, expected, rtol=0, atol=1e-15)


def test_noise_disturbance_has_its_std_and_bandwidth_and_its_seed():
    """Filtered noise: sample std within 3 % of σ, lag correlation exp(−2π f_c Δt), same seed same numbers."""
    t = np.arange(0, 400_001) * 5e-4
    table = {"kind": "noise", "std": [0.2, 0.05], "bandwidth_hz": 20.0, "seed": 3}
    d = disturbance_grid([Disturbance(**table)], t, 2)
    np.testing.assert_allclose(d.std(axis=0), [0.2, 0.05], rtol=0.03)
    lag = 20  # 10 ms
    corr = np.mean(d[:-lag, 0] * d[lag:, 0]) / np.var(d[:, 0])
    assert corr == pytest.approx(math.exp(-2 * math.pi * 20.0 * lag * 5e-4), abs=0.03)
    again = disturbance_grid([Disturbance(**table)], t[:100], 2)
    np.testing.assert_array_equal(again, d[:100])
    other = disturbance_grid([Disturbance(**{**table, "seed": 4})], t[:100], 2)
    assert not np.array_equal(other, d[:100])


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ({"kind": "gust"}, "plant.disturbance.kind"),
        ({"kind": "step", "value": 1.0}, "plant.disturbance.time"),
        ({"kind": "constant", "value": [1.0, 2.0, 3.0]}, "plant.disturbance.value"),
        ({"kind": "sine", "amplitude": 1.0, "frequency_hz": -1.0}, "plant.disturbance.frequency_hz"),
        ({"kind": "noise", "std": 1.0, "bandwidth_hz": 5.0, "seed": "x"}, "plant.disturbance.seed"),
        ({"kind": "constant", "value": 1.0, "offset": 2}, "plant.disturbance.offset"),
    ],
)
def test_bad_disturbances_name_their_key(two_link, table, key):
    """An unknown kind or key, a missing key, a wrong length or sign is refused naming the key.

    The table is read as a spec reads it, and the term given to the two-link plant (nv = 2).
    """
    with pytest.raises(InvalidConfig, match=key.replace(".", r"\.")) as err:
        build_plant(two_link, disturbance=[schema.parse_table(Disturbance, table, "plant.disturbance")])
    assert err.value.key == key


# ---------------------------------------------------------------- payloads


def test_payload_on_the_forearm_equals_the_closed_form_with_new_m2_lc2_i2(two_link, rng):
    """A point mass on link 2 gives the paper's M, C, G with the new mass, centre of mass and inertia.

    m2 + m_p, the combined centre of mass and the parallel-axis inertia are an independent formula; 1e-12.
    """
    mp, d, ip = 0.5, 0.2, 0.002
    model = with_payloads(two_link.model, [Payload(**{"link": "link2", "mass": mp, "com": [0, 0, -d],
                                                                "inertia": [ip, ip, 0, 0, 0, 0]})])  # fmt: skip
    p = TABLE1
    m2 = p.m2 + mp
    lc2 = (p.m2 * p.lc2 + mp * d) / m2
    i2 = p.I2 + p.m2 * (p.lc2 - lc2) ** 2 + ip + mp * (d - lc2) ** 2
    loaded = dataclasses.replace(p, m2=m2, lc2=lc2, I2=i2)
    data = model.createData()
    for _ in range(20):
        q, v = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)
        np.testing.assert_allclose(pin.crba(model, data, q), closed_form.mass_matrix(q, loaded), atol=1e-12)
        c = pin.computeCoriolisMatrix(model, data, q, v)
        np.testing.assert_allclose(c, closed_form.coriolis_matrix(q, v, loaded), atol=1e-12)
        g = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(g, closed_form.gravity_vector(q, loaded, 9.8), atol=1e-12)


def test_payload_never_writes_over_the_original_model(two_link, rng):
    """After adding (and then dropping) a payload, the original model's M, C, G are bit for bit what they were."""
    q, v = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2)

    def terms(model: pin.Model) -> list[np.ndarray]:
        data = model.createData()
        return [
            pin.crba(model, data, q).copy(),
            pin.computeCoriolisMatrix(model, data, q, v).copy(),
            pin.computeGeneralizedGravity(model, data, q).copy(),
        ]

    before = terms(two_link.model)
    loaded = with_payloads(two_link.model, [parse_payload_flag("0.5@link2:0,0,-0.2")])
    assert not np.allclose(terms(loaded)[0], before[0])
    for a, b in zip(terms(two_link.model), before, strict=True):
        np.testing.assert_array_equal(a, b)


def test_payload_on_a_welded_link_goes_to_the_joint_that_carries_it(two_link):
    """The tool frame (welded to link 2 at its end, l2 = 0.26 m) carries a payload as link 2 would there."""
    on_tool = with_payloads(two_link.model, [parse_payload_flag("0.5@tool")])
    on_link2 = with_payloads(two_link.model, [parse_payload_flag("0.5@link2:0,0,-0.26")])
    q = np.array([0.3, -0.7])
    np.testing.assert_allclose(pin.crba(on_tool, on_tool.createData(), q), pin.crba(on_link2, on_link2.createData(), q),
                               atol=1e-14)  # fmt: skip


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ({"link": "link2", "mass": -1.0}, "plant.payload.mass"),
        ({"link": "link2"}, "plant.payload.mass"),
        ({"link": "link2", "mass": 1.0, "com": [0, 0]}, "plant.payload.com"),
        ({"link": "link2", "mass": 1.0, "inertia": [-1, 1, 1, 0, 0, 0]}, "plant.payload.inertia"),
        ({"link": "link2", "mass": 1.0, "colour": "red"}, "plant.payload.colour"),
        ([{"link": "link2", "mass": 1.0}, {"mass": 1.0}], r"plant.payload\[1\].link"),
    ],
)
def test_bad_payloads_name_their_key(two_link, value, message):
    """A negative mass, a missing key, a short com, a non-PSD inertia, an unknown key are refused by key.

    One table is read as a spec reads it, a list of tables by the plant.
    """
    with pytest.raises(InvalidConfig, match=message):
        if isinstance(value, dict):
            build_plant(two_link, payload=[schema.parse_table(Payload, value, "plant.payload")])
        else:
            build_plant(two_link, payload=value)


def test_payload_on_a_missing_link_names_it_and_the_links(two_link):
    """A link the robot does not have is refused, naming it and listing the robot's links."""
    with pytest.raises(InvalidConfig, match=r"no link 'hand'.*link1, link2"):
        with_payloads(two_link.model, [parse_payload_flag("1@hand")])
    with pytest.raises(InvalidConfig, match="MASS@LINK"):
        parse_payload_flag("1kg on link2")


# ---------------------------------------------------------------- perturbations


def test_zero_perturbation_is_the_identical_model(two_link):
    """A perturbation of 0 % leaves every inertia exactly as loaded."""
    model = perturbed(two_link.model, 0.0, 7)
    for i in range(1, model.njoints):
        np.testing.assert_array_equal(
            model.inertias[i].toDynamicParameters(), two_link.model.inertias[i].toDynamicParameters()
        )


def test_perturbations_are_seeded_consistent_and_of_their_size():
    """Perturbed Panda bodies stay consistent, move by their size, and repeat with their seed.

    Every pseudo-inertia is positive semi-definite; each mass moves by at most (1 ± p)²; the same
    seed repeats the model, another seed changes it.
    """
    panda = load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"]).model
    a, b, c = perturbed(panda, 10.0, 7), perturbed(panda, 10.0, 7), perturbed(panda, 10.0, 8)
    for i in range(1, panda.njoints):
        pa = np.asarray(a.inertias[i].toDynamicParameters())
        assert np.linalg.eigvalsh(pseudo_inertia(pa))[0] >= -1e-12
        ratio = pa[0] / panda.inertias[i].mass
        assert 0.9**2 - 1e-12 <= ratio <= 1.1**2 + 1e-12
        np.testing.assert_array_equal(pa, b.inertias[i].toDynamicParameters())
        assert not np.array_equal(pa, c.inertias[i].toDynamicParameters())
        assert not np.allclose(pa, panda.inertias[i].toDynamicParameters())


def test_bad_perturbations_are_refused():
    """A percentage outside [0, 100) and a negative seed name their key."""
    model = load_robot("two_link").model
    with pytest.raises(InvalidConfig, match=r"plant\.perturb\.percent"):
        perturbed(model, 120.0, 0)
    with pytest.raises(InvalidConfig, match=r"plant\.perturb\.seed"):
        perturbed(model, 10.0, -1)


# ---------------------------------------------------------------- sensors


def test_encoder_rounds_revolute_and_continuous_angles_and_prismatic_positions(tmp_path):
    """4096 counts round angles to multiples of 2π/4096; a prismatic joint to its resolution; (cos, sin) stay unit."""
    path = tmp_path / "damped.urdf"
    path.write_text(DYNAMICS_URDF)
    model = load_robot(path).model
    sensor = Sensor(encoder_counts=4096, encoder_resolution=1e-4)
    res = sensor.resolutions(model)
    np.testing.assert_allclose(res, [2 * np.pi / 4096, 1e-4])
    q = quantize(model, np.array([0.123456, 0.0123456]), res)
    np.testing.assert_allclose(q, [round(0.123456 / res[0]) * res[0], 0.0123], rtol=0, atol=1e-15)
    pendulum = load_robot("double_pendulum_continuous").model
    s2 = Sensor(encoder_counts=360)
    angles = np.array([0.4, -2.0])
    qm = quantize(pendulum, pin.integrate(pendulum, pin.neutral(pendulum), angles), s2.resolutions(pendulum))
    measured = pin.difference(pendulum, pin.neutral(pendulum), qm)
    np.testing.assert_allclose(measured, np.round(angles / (np.pi / 180)) * np.pi / 180, atol=1e-14)


def test_sensor_noise_is_seeded_and_has_its_std():
    """The noise grid has the given std per joint (within 2 %) and repeats with its seed."""
    sensor = Sensor(position_noise=(1e-4, 3e-4), seed=1)
    n = sensor.noise_grid(100_000, 2)
    np.testing.assert_allclose(n.std(axis=0), [1e-4, 3e-4], rtol=0.02)
    np.testing.assert_array_equal(n[:10], sensor.noise_grid(10, 2))
    assert Sensor().is_exact and not sensor.is_exact


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ({"velocity": "kalman"}, "sensor.velocity"),
        ({"encoder_counts": 0}, "sensor.encoder_counts"),
        ({"position_noise": [1e-4]}, "sensor.position_noise"),
        ({"position_noise": -1e-4}, "sensor.position_noise"),
        ({"noise": 1.0}, "sensor.noise"),
    ],
)
def test_bad_sensors_name_their_key(table, key):
    """An unknown estimate or key, a zero encoder, a wrong length or a negative std is refused by key.

    The table is read as a spec reads it, its noise then sized for two joints.
    """
    with pytest.raises(InvalidConfig, match=key.replace(".", r"\.")) as err:
        schema.parse_table(Sensor, table, "sensor").noise_std(2)
    assert err.value.key == key


def test_plant_modules_do_not_need_the_simulator():
    """The plant's parts import nothing of the engines (they are data for both)."""
    text = "".join(p.read_text() for p in (Path(__file__).resolve().parents[2] / "ctc" / "plant").glob("*.py"))
    assert "ctc.engines" not in text and "ctc.simulation" not in text


def test_a_sine_disturbance_takes_a_frequency_and_a_phase_per_joint(two_link):
    """frequency_hz and phase per joint like every other per-joint key: τ_d,i = A_i sin(2π f_i t + φ_i)."""
    term = Disturbance("sine", amplitude=(0.2, 0.1), frequency_hz=(1.0, 3.0), phase=(0.0, 0.5))
    t = np.linspace(0.0, 1.0, 101)
    expected = np.column_stack([0.2 * np.sin(2 * np.pi * 1.0 * t), 0.1 * np.sin(2 * np.pi * 3.0 * t + 0.5)])
    np.testing.assert_allclose(term.sample(t, 2), expected, rtol=0, atol=1e-15)
    one = Disturbance("sine", amplitude=0.2, frequency_hz=2.0, phase=0.3).sample(t, 2)
    np.testing.assert_array_equal(one[:, 0], one[:, 1])  # one number: every joint alike, as before
    with pytest.raises(InvalidConfig) as err:
        build_plant(two_link, disturbance=[Disturbance("sine", amplitude=0.2, frequency_hz=(1.0, 2.0, 3.0))])
    assert err.value.key == "plant.disturbance.frequency_hz"
    with pytest.raises(InvalidConfig, match="frequency_hz"):
        Disturbance("sine", amplitude=0.2, frequency_hz=(1.0, 0.0))
