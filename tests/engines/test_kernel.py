"""The compiled closed loop (ctc.engines.kernel) against a plain-Python RK4 loop written from the same semantics."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from ctc.controller import ComputedTorque, make_controller
from ctc.engines import kernel
from ctc.engines.contract import RECORD_FIELDS, DesiredGrid, KernelLaw, LoopInput, LoopOutput, PlantTerms
from ctc.exceptions import InvalidGain, InvalidSimulation, InvalidTrajectory, KernelUnavailable
from ctc.gains import Gains
from ctc.names import (
    CONTROL_MODES,
    CONTROLLER_KINDS,
    FRICTION_COMPENSATIONS,
    JOINT_SPACE_KINDS,
    KERNEL_STATUSES,
    VELOCITY_ESTIMATES,
)
from ctc.plant.friction import friction_of_model
from ctc.robot import Robot, load_robot

TOL = 1e-12
DT = 1e-3
DURATION = 0.5
N_STEPS = round(DURATION / DT)
HOLD = 5  # sampled control: period 5 ms
ROBOTS: dict[str, dict[str, Any]] = {
    "two_link": {},
    "panda": {"lock": ["panda_finger_joint1", "panda_finger_joint2"]},
    "double_pendulum_continuous": {},
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request: pytest.FixtureRequest) -> Robot:
    return load_robot(request.param, **ROBOTS[request.param])


# --- an independent plain-Python reference of the loop -------------------------------------------


def reference_loop(inp: LoopInput) -> dict[str, np.ndarray]:
    """Straightforward RK4 loop with pin.rnea/aba/integrate/difference, full record (no divergence stop).

    An adaptive law's estimates Φ̂ ride along: RK4 with (q, v) under continuous control, forward Euler over
    the period under sampled control; its regressor by polarisation of pin.computeJointTorqueRegressor.
    """
    law = inp.controller.kernel_law()
    assert law is not None
    plant, ctrl = inp.plant, law.model
    pdata, cdata = plant.createData(), ctrl.createData()
    kp, kd, m0, dt = law.kp, law.kd, law.m0, inp.dt
    q_des, v_des, a_des = inp.grid.q, inp.grid.v, inp.grid.a

    fv, fc, eps = law.friction_model.viscous, law.friction_model.coulomb, law.friction_model.smoothing
    rate = np.zeros(0)  # Φ̂̇ of the last torque call (adaptive law only)

    def regressor(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.reshape(pin.computeJointTorqueRegressor(ctrl, cdata, q, v, a), (ctrl.nv, -1))

    def torque(q: np.ndarray, v: np.ndarray, j: int, phi: np.ndarray = rate) -> np.ndarray:
        nonlocal rate
        e = pin.difference(ctrl, q, q_des[j])
        e_dot = v_des[j] - v
        if law.adaptation is not None:  # Slotine-Li: s = ė + Λe, v_r = v_des + Λe, a_r = a_des + Λė
            lam, zero = law.adaptation.lambda_, np.zeros(ctrl.nv)
            s, v_r, a_r = e_dot + lam @ e, v_des[j] + lam @ e, a_des[j] + lam @ e_dot
            y = regressor(q, zero, a_r) + 0.25 * (regressor(q, v + v_r, zero) - regressor(q, v - v_r, zero))
            tau = y @ phi + ctrl.armature * a_r + law.adaptation.damping @ s
            rate = law.adaptation.gamma @ (y.T @ s)
        elif law.kind == "ctc":
            tau = pin.rnea(ctrl, cdata, q, v, a_des[j] + kd @ e_dot + kp @ e).copy()
        elif law.kind == "feedforward":
            tau = pin.rnea(ctrl, cdata, q_des[j], v_des[j], a_des[j]) + m0 @ (kp @ e + kd @ e_dot)
        else:
            tau = m0 @ (kp @ e + kd @ e_dot)
            if law.kind == "pd_gravity":
                tau = tau + pin.computeGeneralizedGravity(ctrl, cdata, q)
        if law.compensation != "none":  # the model's friction at the measured or the desired velocity
            u = v if law.compensation == "model" else v_des[j]
            tau = tau + fv * u + fc * np.tanh(u / eps)
        return tau

    friction = inp.plant_terms.friction  # the plant's F(v) = F_v v + F_c tanh(v / ε), if any

    def acc(q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        f = friction.viscous * v + friction.coulomb * np.tanh(v / friction.smoothing)
        return pin.aba(plant, pdata, q, v, tau - f).copy()

    sampled = inp.hold > 0
    q, v = inp.q0.copy(), inp.v0.copy()
    phi = np.zeros(0) if law.adaptation is None else law.adaptation.phi0
    rec: dict[str, list[np.ndarray]] = {k: [] for k in RECORD_FIELDS}
    held = np.zeros(plant.nv)
    for k in range(inp.n_steps + 1):
        if not sampled:
            tau1 = torque(q, v, 2 * k, phi)
            r1 = rate
        else:
            if k % inp.hold == 0:
                held = torque(q, v, 2 * k, phi)
                phi = phi + inp.hold * dt * rate
            tau1 = held
        rec["q"].append(q)
        rec["v"].append(v)
        rec["tau"].append(tau1)
        rec["e"].append(pin.difference(plant, q, q_des[2 * k]))
        rec["e_dot"].append(v_des[2 * k] - v)
        if k == inp.n_steps:
            break
        a1 = acc(q, v, tau1)
        q2, v2 = pin.integrate(plant, q, dt / 2 * v), v + dt / 2 * a1
        if not sampled:
            phi2 = phi + dt / 2 * r1
        a2 = acc(q2, v2, held if sampled else torque(q2, v2, 2 * k + 1, phi2))
        r2 = rate
        q3, v3 = pin.integrate(plant, q, dt / 2 * v2), v + dt / 2 * a2
        if not sampled:
            phi3 = phi + dt / 2 * r2
        a3 = acc(q3, v3, held if sampled else torque(q3, v3, 2 * k + 1, phi3))
        r3 = rate
        q4, v4 = pin.integrate(plant, q, dt * v3), v + dt * a3
        if not sampled:
            phi4 = phi + dt * r3
        a4 = acc(q4, v4, held if sampled else torque(q4, v4, 2 * k + 2, phi4))
        q = pin.integrate(plant, q, dt / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        if not sampled:
            phi = phi + dt / 6 * (r1 + 2 * r2 + 2 * r3 + rate)
    return {key: np.array(rows) for key, rows in rec.items()}


# --- cases ------------------------------------------------------------------------------------------


def sine_grid(model: pin.Model, q_ref: np.ndarray, n_steps: int, dt: float, amp: float = 0.3) -> DesiredGrid:
    """q_des(t) = q_ref ⊕ δ(t), δ_i = amp sin(ω t + φ_i), on the half-step grid (1-DoF joints: v_des = δ')."""
    t = np.arange(2 * n_steps + 1) * dt / 2
    w = 2 * np.pi * 0.5
    phase = np.arange(model.nv)[None, :]
    delta = amp * np.sin(w * t[:, None] + phase)
    q_des = np.array([pin.integrate(model, q_ref, d) for d in delta])
    v_des, a_des = amp * w * np.cos(w * t[:, None] + phase), -amp * w**2 * np.sin(w * t[:, None] + phase)
    return DesiredGrid(t=t, q=q_des, v=v_des, a=a_des)


def make_input(
    robot: Robot,
    controller: str = "ctc",
    control: str = "continuous",
    *,
    n_steps: int = N_STEPS,
    kp: float = 40.0,
    kd: float = 12.6,
    offset: float = 0.05,
) -> LoopInput:
    """A run starting `offset` rad off the trajectory (at rest; at v_des(0) if offset = 0), PD's m0 = M(q_ref).

    The plant has the URDF's friction (the double pendulum's and the Panda's damping), which the controller
    compensates by default.
    """
    model, nv = robot.model, robot.nv
    grid = sine_grid(model, robot.q_ref, n_steps, DT)
    friction = friction_of_model(model)
    return LoopInput(
        terms=None if friction.is_zero else PlantTerms(friction),
        plant=model,
        # copy_model=False: the inputs of a batch share one controller model
        controller=make_controller(controller, robot, Gains.from_values(kp, kd, nv), copy_model=False),
        grid=grid,
        q0=pin.integrate(model, grid.q[0], np.full(nv, offset)),
        v0=grid.v[0] if offset == 0 else np.zeros(nv),
        dt=DT,
        n_steps=n_steps,
        hold=HOLD if control == "sampled" else 0,
    )


def max_diff(result: LoopOutput, ref: dict[str, np.ndarray], rows: int | None = None) -> float:
    n = result.rows if rows is None else rows
    return max(float(np.max(np.abs(getattr(result, key) - ref[key][:n]))) for key in ref)


def assert_same_output(got: LoopOutput, expected: LoopOutput) -> None:
    """Two outputs are equal to the bit: status, every record array, the failing row and its description."""
    assert got.status == expected.status and got.rows == expected.rows
    for key in RECORD_FIELDS:
        np.testing.assert_array_equal(getattr(got, key), getattr(expected, key))
    assert (got.divergence is None) == (expected.divergence is None)
    if got.divergence is not None and expected.divergence is not None:
        a, b = got.divergence, expected.divergence
        assert (a.step, a.cause, a.joint, a.message) == (b.step, b.cause, b.joint, b.message)
        for key in RECORD_FIELDS:
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))


# --- tests ------------------------------------------------------------------------------------------


def test_kernel_is_built_against_the_installed_pin():
    """The test environment has the kernel, built against the very pin and eigenpy versions that run."""
    assert kernel.available(), kernel.unavailable_reason()
    assert kernel.unavailable_reason() is None
    ext = kernel.extension()
    assert ext is not None and ext.PINOCCHIO_VERSION == pin.__version__


def test_kernel_tables_equal_the_contract():
    """The C++ module's controller kinds, compensations, velocity estimates and statuses are the contract's tables."""
    ext = kernel.extension()
    assert ext is not None
    assert (
        ext.CONTROLLER_KINDS == CONTROLLER_KINDS == ("ctc", "feedforward", "pd", "pd_gravity", "adaptive", "task_space")
    )
    assert ext.FRICTION_COMPENSATIONS == FRICTION_COMPENSATIONS == ("model", "desired", "none")
    assert ext.VELOCITY_ESTIMATES == VELOCITY_ESTIMATES == ("exact", "difference")
    assert (
        ext.STATUS_NAMES
        == KERNEL_STATUSES
        == ("completed", "non_finite", "tau_bound", "v_bound", "error", "interrupted")
    )


@pytest.mark.parametrize("table", ["CONTROLLER_KINDS", "FRICTION_COMPENSATIONS", "VELOCITY_ESTIMATES", "STATUS_NAMES"])
def test_kernel_with_other_tables_is_unavailable(monkeypatch, table):
    """An extension whose table differs from the contract's is refused at import, the reason naming the table."""
    monkeypatch.setattr(kernel.extension(), table, ("ok",))
    ext, reason = kernel.load_extension()
    assert ext is None and reason is not None
    assert f"_kernel's {table} ('ok',) differ from ctc.engines.contract's" in reason


def test_other_pin_version_disables_the_kernel(monkeypatch, two_link):
    """A pin other than the one the kernel was built against makes it unavailable, and run_loop() says why."""
    ext = kernel.extension()
    assert ext is not None
    built = ext.PINOCCHIO_VERSION
    monkeypatch.setattr(pin, "__version__", "9.9.9")
    ext, reason = kernel.load_extension()
    assert ext is None and reason is not None
    assert f"built against pin {built}" in reason and "pin 9.9.9" in reason
    monkeypatch.setattr(kernel, "_kernel", None)
    monkeypatch.setattr(kernel, "_UNAVAILABLE", reason)
    assert not kernel.available() and kernel.unavailable_reason() == reason
    with pytest.raises(KernelUnavailable, match=r"pin 9\.9\.9"):
        kernel.run_loop(make_input(two_link, n_steps=2))


@pytest.mark.parametrize("control", CONTROL_MODES)
@pytest.mark.parametrize("controller", JOINT_SPACE_KINDS)  # task_space: tests/controller/test_task_space.py
def test_kernel_equals_python_loop(robot, controller, control):
    """Every built-in controller in both control modes: kernel record = plain-Python RK4 loop to 1e-12."""
    inp = make_input(robot, controller, control)
    result = kernel.run_loop(inp)
    ref = reference_loop(inp)
    assert result.status == "completed" and result.divergence is None
    assert result.rows == N_STEPS + 1
    assert result.q.shape == (N_STEPS + 1, robot.nq) and result.tau.shape == (N_STEPS + 1, robot.nv)
    assert np.max(np.abs(result.e[0])) > 0.01  # the run starts off the trajectory: a non-trivial loop
    assert max_diff(result, ref) <= TOL


def test_ctc_error_follows_eq5_closed_form(two_link):
    """Continuous CTC on the exact model: each joint's e(t) is the solution of ë + kd ė + kp e = 0 (eq. 5)."""
    kp, kd, e0 = 40.0, 12.6, 0.05
    result = kernel.run_loop(make_input(two_link, kp=kp, kd=kd, offset=-e0))
    # e(0) = e0, ė(0) = v_des(0) − 0 = amp ω cos(φ) per joint.
    e_dot0 = result.e_dot[0]
    sigma, wd = kd / 2, math.sqrt(kp - kd**2 / 4)
    t = DT * np.arange(result.rows)[:, None]
    expected = np.exp(-sigma * t) * (e0 * np.cos(wd * t) + (e_dot0 + sigma * e0) / wd * np.sin(wd * t))
    assert np.max(np.abs(result.e - expected)) <= 1e-9


def test_batch_equals_inputs_run_one_by_one(two_link):
    """A threaded batch of inputs with different gains, modes, starts and lengths equals each input run alone."""
    base = make_input(two_link)
    inputs = [
        base,
        replace(make_input(two_link, "pd_gravity", "sampled", kp=60.0, kd=15.0), hold=3),
        make_input(two_link, "pd", offset=-0.1, n_steps=200),
        replace(base, v0=np.array([0.5, -0.2]), tau_bound=2.0),
        make_input(two_link, "ctc", "sampled", kp=100.0, kd=20.0),
    ]
    batch = kernel.run_batch(inputs, threads=3)
    assert len(batch) == len(inputs)
    for inp, got in zip(inputs, batch, strict=True):
        assert_same_output(got, kernel.run_loop(inp))
    assert batch[3].status == "diverged"  # the batch carries a truncated run along
    assert batch[3].divergence is not None and batch[3].divergence.cause == "tau_bound"


def test_batch_sharing_one_desired_grid_equals_separate_copies(two_link):
    """Inputs reading one read-only desired grid (the same arrays) give the records of inputs with their own copies."""
    base = make_input(two_link)
    arrays = [x.copy() for x in (base.grid.q, base.grid.v, base.grid.a)]
    for x in arrays:
        x.flags.writeable = False
    grid = DesiredGrid(t=base.grid.t, q=arrays[0], v=arrays[1], a=arrays[2])
    gains = Gains.from_values(60.0, 12.6, 2)
    variants: list[dict[str, Any]] = [
        {},
        {"controller": make_controller("pd", two_link, gains, copy_model=False)},
        {"hold": HOLD, "q0": base.q0 + 0.02},
        {"controller": make_controller("pd_gravity", two_link, gains, copy_model=False), "v0": np.array([0.3, -0.1])},
    ]
    shared = [replace(base, grid=grid, **kw) for kw in variants]
    separate = [
        replace(inp, grid=DesiredGrid(t=grid.t, q=grid.q.copy(), v=grid.v.copy(), a=grid.a.copy())) for inp in shared
    ]
    got, expected = (kernel.run_batch(inputs, threads=2) for inputs in (shared, separate))
    for a, b in zip(got, expected, strict=True):
        assert a.status == b.status == "completed"
        assert_same_output(a, b)
    assert len({tuple(r.q[-1]) for r in got}) == len(variants)  # the variants are different runs
    for x, original in zip(arrays, (base.grid.q, base.grid.v, base.grid.a), strict=True):
        np.testing.assert_array_equal(x, original)  # the kernel read the shared grid and left it alone


def test_batch_refuses_inputs_on_different_models(two_link):
    """run_batch runs one plant and one controller model: another model object in any input is refused by index."""
    base = make_input(two_link, n_steps=10)
    other = replace(two_link, model=two_link.model.copy())
    on_copy = replace(base, plant=other.model)
    with pytest.raises(InvalidSimulation, match=r"case 1: plant: expected the very plant object of case 0"):
        kernel.run_batch([base, on_copy])
    own = replace(base, controller=ComputedTorque(other, Gains.from_values(40.0, 12.6, 2)))
    with pytest.raises(InvalidSimulation, match=r"case 2: controller model: expected the very controller model"):
        kernel.run_batch([base, base, own])
    assert kernel.run_batch([own, own])[1].status == "completed"  # one model each, though not the same one


def test_torque_bound_truncates_the_record(two_link):
    """With tau_bound below the peak torque the run stops at the first row above it, keeping it apart."""
    inp = make_input(two_link, offset=0.0)
    ref = reference_loop(inp)
    peak = np.max(np.abs(ref["tau"]), axis=1)
    bound = 1.01 * float(peak[:100].max())
    assert peak.max() > bound
    first = int(np.argmax(peak > bound))
    result = kernel.run_loop(replace(inp, tau_bound=bound))
    failed = result.divergence
    assert result.status == "diverged" and failed is not None and failed.cause == "tau_bound"
    assert result.rows == failed.step == first
    assert max_diff(result, ref, rows=first) <= TOL
    assert np.max(np.abs(failed.tau - ref["tau"][first])) <= TOL  # the unhealthy row itself
    assert failed.message.startswith(f"|tau| > {bound:g} N m at joint")


def test_unstable_loop_stops_before_non_finite_rows(two_link):
    """A gain far beyond RK4's stability limit blows up: cause non_finite, every kept row finite."""
    inp = make_input(two_link, kp=1e8, kd=1e-3)  # Gains need kd > 0; RK4 is unstable anyway
    result = kernel.run_loop(inp)
    assert result.divergence is not None and result.divergence.cause == "non_finite"
    assert 1 < result.rows < N_STEPS + 1
    assert all(np.all(np.isfinite(getattr(result, key))) for key in RECORD_FIELDS)
    assert "not finite at joint" in result.divergence.message
    capped = kernel.run_loop(replace(inp, v_bound=1e3))
    assert capped.divergence is not None and capped.divergence.cause == "v_bound"
    assert capped.rows < result.rows
    assert np.max(np.abs(capped.v)) <= 1e3 < np.max(np.abs(capped.divergence.v))


def test_mismatched_controller_model_is_used(two_link):
    """A controller model with a 30 % heavier link 2 gives the Python loop's record with it, not the exact one."""
    mass2 = float(two_link.model.inertias[2].mass)
    ctrl = two_link.model.copy()
    link2 = pin.Inertia(ctrl.inertias[2])
    ctrl.inertias[2] = pin.Inertia(1.3 * link2.mass, link2.lever, 1.3 * link2.inertia)
    inp = make_input(two_link, offset=0.0)  # on the trajectory: exact CTC tracks it to round-off
    heavier = ComputedTorque(replace(two_link, model=ctrl), Gains.from_values(40.0, 12.6, 2))
    exact = kernel.run_loop(inp)
    mismatched = kernel.run_loop(replace(inp, controller=heavier))
    assert max_diff(mismatched, reference_loop(replace(inp, controller=heavier))) <= TOL
    assert np.max(np.abs(exact.e)) <= 1e-9
    assert np.max(np.abs(mismatched.e)) >= 1e-4
    assert two_link.model.inertias[2].mass == mass2 and ctrl.inertias[2].mass == pytest.approx(1.3 * mass2)


def test_bad_inputs_raise_errors_that_name_them(two_link):
    """Wrong shapes and values raise the specific CtcError naming the argument."""
    inp = make_input(two_link, n_steps=10)
    g = inp.grid
    with pytest.raises(InvalidTrajectory, match=r"q_des.*expected shape \(21, 2\), got \(20, 2\)"):
        kernel.run_loop(replace(inp, grid=replace(g, q=g.q[:-1])))
    with pytest.raises(InvalidSimulation, match="hold"):
        kernel.run_loop(replace(inp, hold=-1))
    with pytest.raises(InvalidSimulation, match="dt"):
        kernel.run_loop(replace(inp, dt=-1e-3))
    with pytest.raises(InvalidSimulation, match=r"v0.*non-finite"):
        kernel.run_loop(replace(inp, v0=np.array([np.nan, 0.0])))
    panda = load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"])
    with pytest.raises(InvalidSimulation, match="controller model: expected nq = 2, nv = 2"):
        kernel.run_loop(replace(inp, controller=ComputedTorque(panda, Gains.from_values(40.0, 12.6, 7))))


def test_a_single_runs_message_names_no_case(two_link):
    """The prefix "case i:" marks an input of a batch of several; a single run's message starts with the error."""
    inp = make_input(two_link, n_steps=10)
    bad = replace(inp, v0=np.array([np.nan, 0.0]))
    with pytest.raises(InvalidSimulation) as single:
        kernel.run_loop(bad)
    assert str(single.value).startswith("v0: expected finite numbers")
    with pytest.raises(InvalidSimulation, match=r"^case 1: v0: expected finite numbers"):
        kernel.run_batch([inp, bad])


def test_kernel_law_refuses_bad_kinds_and_gains(two_link):
    """KernelLaw checks its kind, its model, its gains and M_0, naming them."""
    model, kp = two_link.model, np.eye(2)
    with pytest.raises(
        InvalidSimulation,
        match=r"kind: expected one of ctc, feedforward, pd, pd_gravity, adaptive, task_space, got 'lqr'",
    ):
        KernelLaw("lqr", model, kp, kp, kp)  # type: ignore[arg-type]
    with pytest.raises(InvalidGain, match=r"m0.*expected finite numbers"):
        KernelLaw("pd", model, kp, kp, np.full((2, 2), np.nan))
    with pytest.raises(InvalidGain, match=r"kd.*expected shape \(2, 2\)"):
        KernelLaw("ctc", model, kp, np.eye(3), kp)
    with pytest.raises(InvalidSimulation, match=r"kp: expected an array of numbers, got str"):
        KernelLaw("ctc", model, "stiff", kp, kp)  # type: ignore[arg-type]
    with pytest.raises(InvalidSimulation, match=r"model: expected a pin\.Model, got str"):
        KernelLaw("ctc", "two_link", kp, kp, kp)  # type: ignore[arg-type]


def test_continuous_joint_configurations_must_be_unit_pairs():
    """A (cos, sin) pair of a continuous joint with norm ≠ 1 is rejected, naming the joint."""
    robot = load_robot("double_pendulum_continuous")
    inp = make_input(robot, n_steps=10)
    with pytest.raises(InvalidTrajectory, match=r"q0.*continuous"):
        kernel.run_loop(replace(inp, q0=2 * inp.q0))
