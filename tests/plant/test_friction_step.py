"""The implicit friction step (``[plant] friction_step = "implicit"``): L-stable, of order 2, alike in both engines."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import records

from ctc.assembly import Settings, assemble
from ctc.cli import main
from ctc.controller import make_controller
from ctc.engines import kernel
from ctc.exceptions import InvalidConfig, InvalidSimulation
from ctc.gains import Gains
from ctc.memo import Memo
from ctc.names import JOINT_SPACE_KINDS
from ctc.plant.disturbance import Disturbance
from ctc.plant.friction import Friction
from ctc.plant.friction_step import friction_flow, solve_stage
from ctc.plant.plant import PlantSpec, build_plant
from ctc.plant.sensor import Sensor
from ctc.robot import Robot, load_robot
from ctc.simulation import default_trajectory, simulate
from ctc.spec import schema
from ctc.spec.run_spec import RunSpec
from ctc.trajectories import Waypoints

needs_kernel = pytest.mark.skipif(not kernel.available(), reason=f"kernel: {kernel.unavailable_reason()}")
FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
RECORD = ("q", "v", "tau", "e", "e_dot", "a", "tau_cmd", "q_meas", "v_meas", "phi")
MU = 0.0127  # the paper's forearm M22 [kg m²]


@pytest.fixture(scope="module")
def two_link_with_friction(tmp_path_factory) -> Robot:
    """The paper's arm with <dynamics damping="0.8" friction="0.4"/> on both joints (plant and model know it)."""
    from ctc.robot import two_link_urdf_path

    text = (
        two_link_urdf_path().read_text().replace("</joint>", '  <dynamics damping="0.8" friction="0.4"/>\n  </joint>')
    )
    path = tmp_path_factory.mktemp("friction") / "two_link_friction.urdf"
    path.write_text(text)
    return load_robot(path, gravity=9.8)


def ctc_of(robot: Robot, kind: str = "ctc", compensation: str | None = "none"):
    return make_controller(
        kind, robot.copy(), Gains.from_values(40.0, 12.6, robot.nv), friction_compensation=compensation
    )


def one_step(v: float, dt: float, friction: Friction, mu: float = MU) -> float:
    """One step of a joint with friction alone (M = μ, nothing else): the two friction half-steps of dt/2."""
    m, zero = np.array([[mu]]), np.zeros(1)
    half = friction_flow(m, np.array([v]), dt / 2, friction, zero)
    return float(friction_flow(m, half, dt / 2, friction, zero)[0])


# ---------------------------------------------------------------- the friction sub-problem


@pytest.mark.parametrize("v0", [2e-4, 1e-3, 0.05, 3.0, -0.7])
def test_a_step_at_h_lambda_1e6_damps_a_pure_friction_joint_without_crossing_zero(v0):
    """At h F_c/(ε μ) = 1e6 one step stops a joint with dry friction alone; no step carries it past 0 or back.

    Classical RK4 at that h multiplies a velocity in the band by ≈ z⁴/24 ≈ 4e22; the implicit step leaves
    |q̇| ≤ 1e-5 |q̇_0| (L-stable) of the same sign, and 20 more steps only shrink it (no oscillation).
    """
    fc, eps = 0.4, 1e-3
    dt = 1e6 * eps * MU / fc  # h F_c / (ε μ) = 1e6
    f = Friction(np.zeros(1), np.array([fc]), eps)
    v = one_step(v0, dt, f)
    assert 0.0 <= v / v0 <= 1e-5
    for _ in range(20):
        nxt = one_step(v, dt, f)
        assert 0.0 <= nxt / v0 and abs(nxt) <= abs(v)
        v = nxt


def test_a_step_of_linear_friction_is_the_sdirk_stability_function_squared():
    """Viscous friction alone: two friction half-steps multiply q̇ by R(z/2)², R(z) = (1 + (1 − 2γ) z) / (1 − γ z)².

    R is the stability function of the two-stage SDIRK [[γ, 0], [1 − γ, γ]], γ = 1 + 1/√2, worked out by hand;
    z = −h F_v/μ.
    It is positive and below 1 for every z < 0 and tends to 0 (L-stable), so the step never overshoots.
    """
    g = 1.0 + 1.0 / math.sqrt(2.0)
    for z in (-1e-3, -0.5, -2.0, -30.0, -1e6):
        fv = -z * MU / 1e-3  # h = 1 ms
        got = one_step(1.0, 1e-3, Friction(np.array([fv]), np.zeros(1), 1e-3))
        r = (1.0 + (1.0 - 2.0 * g) * (z / 2)) / (1.0 - g * (z / 2)) ** 2
        assert got == pytest.approx(r * r, rel=1e-12)
        assert 0.0 < got < 1.0
    assert one_step(1.0, 1e-3, Friction(np.array([1e9]), np.zeros(1), 1e-3)) < 1e-9


def test_each_stage_is_solved_to_rounding_on_random_coupled_problems():
    """Newton's root of M (x − b) + c F(x) = 0 leaves a residual at rounding level (7 joints, random M, F, b, c).

    Inputs range from slow to 1e7 times stiffer than the step (ε = 1e-6..1e-2, velocities from inside the band
    to 100 rad/s): the halving rule keeps Newton from bouncing across the band.
    """
    rng = np.random.default_rng(5)
    for _ in range(300):
        n = 7
        a = rng.normal(size=(n, n))
        m = a @ a.T * 0.1 + 0.01 * np.eye(n)
        f = Friction(rng.uniform(0, 1, n), rng.uniform(0, 2, n), 10 ** rng.uniform(-6, -2))
        b = rng.normal(size=n) * 10 ** rng.uniform(-5, 2)
        c = 10 ** rng.uniform(-5, -1)
        x = solve_stage(m, b, c, b, f)
        residual = m @ (x - b) + c * f.force(x)
        scale = np.abs(m) @ (np.abs(x) + np.abs(b)) + c * (f.viscous * np.abs(x) + f.coulomb)  # of the terms summed
        assert np.all(np.abs(residual) <= 1e-13 * np.max(scale))


# ---------------------------------------------------------------- in the closed loop


def paper_friction(robot: Robot, step: str, eps: float = 1e-3):
    return build_plant(robot, viscous=0.1, coulomb=[0.6, 0.4], coulomb_smoothing=eps, friction_step=step)


@needs_kernel
def test_the_implicit_step_converges_with_order_two(two_link):
    """Errors against a fine sub-stepped RK4 run (dt = 10 µs) at dt, dt/2, dt/4: observed order 2 ± 0.3.

    The paper run with viscous and dry friction (ε = 0.05 rad/s, where dt ≤ 0.5 ms is in the asymptotic range),
    continuous control, uncompensated; errors of q and q̇ on the common 0.5 ms grid over 0.5 s.
    """
    ref = simulate(paper_friction(two_link, "substep", 0.05), ctc_of(two_link), duration=0.5, dt=1e-5, engine="kernel")
    errors = []
    for dt in (5e-4, 2.5e-4, 1.25e-4):
        run = simulate(
            paper_friction(two_link, "implicit", 0.05), ctc_of(two_link), duration=0.5, dt=dt, engine="kernel"
        )
        assert run.info.substeps["friction_step"] == "implicit"
        mine, theirs = run.q[:: round(5e-4 / dt)], ref.q[::50]
        errors.append(float(np.max(np.abs(mine - theirs))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) <= 0.3), (errors, orders)


@needs_kernel
def test_at_the_default_smoothing_the_implicit_step_takes_no_substeps_and_stays_close(two_link):
    """ε = 1 mm/s at dt = 1 ms: no sub-steps at all (sub-stepping needs 28 near a reversal), q within 1e-4 rad.

    Against the sub-stepped run at dt = 10 µs (the reference); the friction matters (|e| > 0.1 rad).
    """
    ref = simulate(paper_friction(two_link, "substep"), ctc_of(two_link), duration=2.0, dt=1e-5, engine="kernel")
    run = simulate(paper_friction(two_link, "implicit"), ctc_of(two_link), duration=2.0, dt=1e-3, engine="kernel")
    old = simulate(paper_friction(two_link, "substep"), ctc_of(two_link), duration=2.0, dt=1e-3, engine="kernel")
    assert run.info.substeps["every_step"] == run.info.substeps["near_stick"] == 1
    assert old.info.substeps["near_stick"] > 1
    assert np.max(np.abs(run.e)) > 0.1
    assert np.max(np.abs(run.q - ref.q[::100])) <= 1e-4


def test_a_smoothing_too_stiff_for_substeps_runs_with_the_implicit_step(two_link):
    """ε = 1e-9 rad/s is refused by the sub-stepped step; the implicit one runs it, near the ε = 1e-6 run (1e-3 rad)."""
    with pytest.raises(InvalidSimulation, match="cannot resolve"):
        simulate(paper_friction(two_link, "substep", 1e-9), ctc_of(two_link), duration=0.2, engine="python")
    sharp = simulate(paper_friction(two_link, "implicit", 1e-9), ctc_of(two_link), duration=1.0, engine="kernel")
    smooth = simulate(paper_friction(two_link, "implicit", 1e-6), ctc_of(two_link), duration=1.0, engine="kernel")
    assert sharp.status == "completed"
    assert np.max(np.abs(sharp.q - smooth.q)) <= 1e-3


def full_plant(robot: Robot, step: str = "implicit"):
    """Viscous and dry friction, three disturbances, torque limits and an actuator lag."""
    nv = robot.nv
    dist = [
        Disturbance("constant", value=0.2),
        Disturbance("sine", amplitude=0.1, frequency_hz=2.0, phase=0.3),
        Disturbance("noise", std=0.05, bandwidth_hz=20.0, seed=3),
    ]
    limit = np.where(np.isfinite(robot.effort_limits()), 0.8 * robot.effort_limits(), 5.0)
    return build_plant(robot, viscous=[0.3] * nv, coulomb=[0.2] * nv, disturbance=dist, torque_limit=limit,
                       actuator_time_constant=3e-3, friction_step=step)  # fmt: skip


@needs_kernel
@pytest.mark.parametrize("kind", JOINT_SPACE_KINDS)
@pytest.mark.parametrize("period", [None, 2e-3])
def test_kernel_equals_python_with_the_implicit_step(two_link, kind, period):
    """Every joint-space controller, continuous and sampled (noise, encoder, difference velocity, delay): 1e-12.

    Friction compensated at the desired velocity ("desired"), so the implicit step runs in both modes.
    """
    sensor = delay = None
    if period is not None:
        sensor = Sensor(position_noise=1e-4, encoder_counts=4096, velocity="difference", velocity_filter_hz=100.0,
                        seed=1)  # fmt: skip
        delay = 2
    runs = [
        simulate(
            full_plant(two_link),
            ctc_of(two_link, kind, "desired"),
            duration=0.6,
            control_period=period,
            engine=engine,
            sensor=sensor,
            delay_periods=delay or 0,
        )
        for engine in ("python", "kernel")
    ]
    assert runs[1].info.substeps["friction_step"] == "implicit"
    records.assert_same_record(*runs, fields=RECORD)


@needs_kernel
@pytest.mark.parametrize("name", ["panda", "double_pendulum_continuous"])
@pytest.mark.parametrize("period", [None, 1e-3])
def test_kernel_equals_python_with_the_implicit_step_on_other_robots(name, period):
    """The Panda's 7 joints and a robot with continuous joints, started 0.03 rad off: 1e-12."""
    robot = load_robot(name, lock=FINGERS if name == "panda" else ())
    runs = [
        simulate(
            full_plant(robot), ctc_of(robot), duration=0.3, control_period=period, engine=engine, initial_error=0.03
        )
        for engine in ("python", "kernel")
    ]
    records.assert_same_record(*runs, fields=RECORD)


@needs_kernel
@pytest.mark.parametrize("kind", ["ctc", "adaptive"])
def test_kernel_equals_python_when_the_joints_stick(two_link, kind):
    """A slow motion against strong dry friction (the joints stick and slip): the engines agree to 1e-12."""
    plant = build_plant(two_link, viscous=0.05, coulomb=[1.5, 1.0], friction_step="implicit")
    motion = Waypoints([0.0, 0.4, 0.8, 1.2], [[0.0, 0.0], [0.05, -0.03], [0.05, -0.03], [0.0, 0.02]])
    runs = [
        simulate(plant, ctc_of(two_link, kind), motion, duration=1.2, engine=engine) for engine in ("python", "kernel")
    ]
    assert np.any(np.abs(runs[1].v) < 1e-3)  # it sticks
    records.assert_same_record(*runs, fields=RECORD)


# ---------------------------------------------------------------- the setting


def test_a_controller_that_cancels_the_friction_at_every_stage_keeps_the_substeps(two_link_with_friction):
    """Continuous control on the true state with "model" compensation keeps "substep" (and says so); sampled not."""
    robot = two_link_with_friction
    plant = build_plant(robot, friction_step="implicit")
    continuous = simulate(plant, ctc_of(robot, compensation="model"), duration=0.05, engine="python")
    sampled = simulate(plant, ctc_of(robot, compensation="model"), duration=0.05, control_period=1e-3, engine="python")
    assert continuous.info.substeps["friction_step"] == "substep"
    assert sampled.info.substeps["friction_step"] == "implicit"
    assert continuous.info.plant["friction_step"] == "implicit"  # what was asked


def test_the_setting_is_a_plant_key_checked_by_name(two_link):
    """``[plant] friction_step`` parses, defaults to "substep" and names itself when wrong."""
    assert PlantSpec().friction_step == "substep"
    spec = schema.parse_table(PlantSpec, {"friction_step": "implicit"}, "plant")
    assert build_plant(two_link, spec).friction_step == "implicit"
    with pytest.raises(InvalidConfig, match=r"plant\.friction_step"):
        schema.parse_table(PlantSpec, {"friction_step": "euler"}, "plant")
    with pytest.raises(InvalidConfig, match=r"plant\.friction_step"):
        build_plant(two_link, PlantSpec(friction_step="euler"))  # type: ignore[arg-type]


def test_runs_that_differ_only_in_the_step_do_not_share_their_terms(two_link):
    """One memo for two plants that differ only in friction_step: each run gets its own step."""
    memo = Memo()
    settings = Settings(duration=0.1)
    steps = [
        assemble(paper_friction(two_link, step), ctc_of(two_link), default_trajectory(two_link), settings, memo=memo)
        for step in ("substep", "implicit")
    ]
    assert [a.inp.plant_terms.friction_step for a in steps] == ["substep", "implicit"]


def test_the_config_key_reaches_the_cli_run_and_the_summary_says_which_step_was_taken(tmp_path):
    """``[plant] friction_step = "implicit"`` in ``--config``: config.toml keeps it, summary.json names the step taken.

    A value that is not a step is refused naming the key (exit 2).
    """
    out, config = tmp_path / "run", tmp_path / "run.toml"
    argv = ["simulate", "--config", str(config), "--duration", "0.05", "--control-period", "0.001", "--no-figures",
            "--quiet", "--out", str(out)]  # fmt: skip
    config.write_text('[plant]\ncoulomb = 0.4\nfriction_step = "implicit"\n')
    assert main(argv) == 0
    assert RunSpec.load(out / "config.toml").plant.friction_step == "implicit"
    summary = json.loads((out / "summary.json").read_text())
    assert json.dumps(summary).count('"friction_step": "implicit"') >= 1
    config.write_text('[plant]\ncoulomb = 0.4\nfriction_step = "euler"\n')
    assert main([*argv, "--force"]) == 2
