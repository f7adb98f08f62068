"""The compiled closed loop (ctc.engines.kernel) against a plain-Python RK4 loop written from the same semantics."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from ctc.engines import kernel
from ctc.engines.kernel import KernelCase
from ctc.exceptions import InvalidGain, InvalidSimulation, InvalidTrajectory, KernelUnavailable
from ctc.robot import load_robot

TOL = 1e-12
DT = 1e-3
DURATION = 0.5
N_STEPS = round(DURATION / DT)
HOLD = 5  # sampled control: period 5 ms
ROBOTS = {
    "two_link": {},
    "panda": {"lock": ["panda_finger_joint1", "panda_finger_joint2"]},
    "double_pendulum_continuous": {},
}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return load_robot(request.param, **ROBOTS[request.param])


# --- an independent plain-Python reference of the loop -------------------------------------------


def reference_loop(plant: pin.Model, ctrl: pin.Model, case: KernelCase) -> dict:
    """Straightforward RK4 loop with pin.rnea/aba/integrate/difference, full record (no divergence stop)."""
    pdata, cdata = plant.createData(), ctrl.createData()
    kp, kd, m0, dt = case.kp, case.kd, case.m0, case.dt

    def law(q, v, j):
        e = pin.difference(ctrl, q, case.q_des[j])
        edot = case.v_des[j] - v
        if case.controller == "ctc":
            return pin.rnea(ctrl, cdata, q, v, case.a_des[j] + kd @ edot + kp @ e).copy()
        tau = m0 @ (kp @ e + kd @ edot)
        if case.controller == "pd_gravity":
            tau = tau + pin.computeGeneralizedGravity(ctrl, cdata, q)
        return tau

    def acc(q, v, tau):
        return pin.aba(plant, pdata, q, v, tau).copy()

    sampled = case.control == "sampled"
    q, v = case.q0.copy(), case.v0.copy()
    rec = {k: [] for k in ("q", "v", "tau", "e", "edot")}
    held = None
    for k in range(case.n_steps + 1):
        if not sampled:
            tau1 = law(q, v, 2 * k)
        else:
            if k % case.hold == 0:
                held = law(q, v, 2 * k)
            tau1 = held
        rec["q"].append(q)
        rec["v"].append(v)
        rec["tau"].append(tau1)
        rec["e"].append(pin.difference(plant, q, case.q_des[2 * k]))
        rec["edot"].append(case.v_des[2 * k] - v)
        if k == case.n_steps:
            break
        a1 = acc(q, v, tau1)
        q2, v2 = pin.integrate(plant, q, dt / 2 * v), v + dt / 2 * a1
        a2 = acc(q2, v2, held if sampled else law(q2, v2, 2 * k + 1))
        q3, v3 = pin.integrate(plant, q, dt / 2 * v2), v + dt / 2 * a2
        a3 = acc(q3, v3, held if sampled else law(q3, v3, 2 * k + 1))
        q4, v4 = pin.integrate(plant, q, dt * v3), v + dt * a3
        a4 = acc(q4, v4, held if sampled else law(q4, v4, 2 * k + 2))
        q = pin.integrate(plant, q, dt / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v = v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
    return {key: np.array(rows) for key, rows in rec.items()}


# --- cases ------------------------------------------------------------------------------------------


def sine_trajectory(model: pin.Model, q_ref: np.ndarray, n_steps: int, dt: float, amp: float = 0.3):
    """q_des(t) = q_ref ⊕ δ(t), δ_i = amp sin(ω t + φ_i), on the half-step grid (1-DoF joints: v_des = δ')."""
    t = np.arange(2 * n_steps + 1) * dt / 2
    w = 2 * np.pi * 0.5
    phase = np.arange(model.nv)[None, :]
    delta = amp * np.sin(w * t[:, None] + phase)
    q_des = np.array([pin.integrate(model, q_ref, d) for d in delta])
    return q_des, amp * w * np.cos(w * t[:, None] + phase), -amp * w**2 * np.sin(w * t[:, None] + phase)


def make_case(robot, controller="ctc", control="continuous", *, n_steps=N_STEPS, kp=40.0, kd=12.6, offset=0.05):
    """A run starting `offset` rad off the trajectory (at rest; at v_des(0) if offset = 0), m0 = M(q_ref)."""
    model, nv = robot.model, robot.nv
    q_des, v_des, a_des = sine_trajectory(model, robot.q_ref, n_steps, DT)
    return KernelCase(
        controller=controller,
        kp=kp * np.eye(nv),
        kd=kd * np.eye(nv),
        m0=pin.crba(model, model.createData(), robot.q_ref),
        dt=DT,
        n_steps=n_steps,
        q0=pin.integrate(model, q_des[0], np.full(nv, offset)),
        v0=v_des[0] if offset == 0 else np.zeros(nv),
        q_des=q_des,
        v_des=v_des,
        a_des=a_des,
        control=control,
        hold=HOLD,
    )


def max_diff(result: kernel.KernelResult, ref: dict, rows: int | None = None) -> float:
    n = result.n_valid if rows is None else rows
    return max(float(np.max(np.abs(getattr(result, key) - ref[key][:n]))) for key in ref)


# --- tests ------------------------------------------------------------------------------------------


def test_kernel_is_built_against_the_installed_pin():
    """The test environment has the kernel, built against the very pin and eigenpy versions that run."""
    assert kernel.available(), kernel.unavailable_reason()
    assert kernel.unavailable_reason() is None
    assert kernel._kernel.PINOCCHIO_VERSION == pin.__version__


def test_other_pin_version_disables_the_kernel(monkeypatch, two_link):
    """A pin other than the one the kernel was built against makes it unavailable, and run() says why."""
    monkeypatch.setattr(pin, "__version__", "9.9.9")
    ext, reason = kernel._load_extension()
    assert ext is None
    assert f"built against pin {kernel._kernel.PINOCCHIO_VERSION}" in reason and "pin 9.9.9" in reason
    monkeypatch.setattr(kernel, "_kernel", None)
    monkeypatch.setattr(kernel, "_UNAVAILABLE", reason)
    assert not kernel.available() and kernel.unavailable_reason() == reason
    with pytest.raises(KernelUnavailable, match=r"pin 9\.9\.9"):
        kernel.run(two_link.model, make_case(two_link, n_steps=2))


@pytest.mark.parametrize("control", kernel.CONTROL_MODES)
@pytest.mark.parametrize("controller", kernel.CONTROLLERS)
def test_kernel_equals_python_loop(robot, controller, control):
    """Every built-in controller in both control modes: kernel record = plain-Python RK4 loop to 1e-12."""
    case = make_case(robot, controller, control)
    result = kernel.run(robot.model, case)
    ref = reference_loop(robot.model, robot.model, case)
    assert result.status == "ok" and result.message == ""
    assert result.n_valid == N_STEPS + 1
    assert result.q.shape == (N_STEPS + 1, robot.nq) and result.tau.shape == (N_STEPS + 1, robot.nv)
    assert np.max(np.abs(result.e[0])) > 0.01  # the run starts off the trajectory: a non-trivial loop
    assert max_diff(result, ref) <= TOL


def test_ctc_error_follows_eq5_closed_form(two_link):
    """Continuous CTC on the exact model: each joint's e(t) is the solution of ë + kd ė + kp e = 0 (eq. 5)."""
    kp, kd, e0 = 40.0, 12.6, 0.05
    result = kernel.run(two_link.model, make_case(two_link, kp=kp, kd=kd, offset=-e0))
    # e(0) = e0, ė(0) = v_des(0) − 0 = amp ω cos(φ) per joint.
    edot0 = result.edot[0]
    sigma, wd = kd / 2, math.sqrt(kp - kd**2 / 4)
    t = result.t[:, None]
    expected = np.exp(-sigma * t) * (e0 * np.cos(wd * t) + (edot0 + sigma * e0) / wd * np.sin(wd * t))
    assert np.max(np.abs(result.e - expected)) <= 1e-9


def test_batch_equals_cases_run_one_by_one(two_link):
    """A threaded batch of cases with different gains, modes, starts and lengths equals each case run alone."""
    base = make_case(two_link)
    cases = [
        base,
        replace(make_case(two_link, "pd_gravity", "sampled", kp=60.0, kd=15.0), hold=3),
        make_case(two_link, "pd", offset=-0.1, n_steps=200),
        replace(base, v0=np.array([0.5, -0.2]), tau_bound=2.0),
        make_case(two_link, "ctc", "sampled", kp=100.0, kd=20.0),
    ]
    batch = kernel.run_batch(two_link.model, cases, threads=3)
    assert len(batch) == len(cases)
    for case, got in zip(cases, batch, strict=True):
        alone = kernel.run(two_link.model, case)
        assert got.status == alone.status and got.n_valid == alone.n_valid
        for key in ("q", "v", "tau", "e", "edot"):
            np.testing.assert_array_equal(getattr(got, key), getattr(alone, key))
    assert batch[3].status == "tau_bound"  # the batch carries a truncated case along


def test_batch_sharing_one_desired_grid_equals_separate_copies(two_link):
    """Cases reading one read-only desired grid (the same arrays) give the records of cases with their own copies."""
    base = make_case(two_link)
    grid = [x.copy() for x in (base.q_des, base.v_des, base.a_des)]
    for x in grid:
        x.flags.writeable = False
    variants = [
        {},
        {"controller": "pd", "kp": 60.0 * np.eye(2)},
        {"control": "sampled", "q0": base.q0 + 0.02},
        {"controller": "pd_gravity", "v0": np.array([0.3, -0.1])},
    ]
    shared = [replace(base, q_des=grid[0], v_des=grid[1], a_des=grid[2], **kw) for kw in variants]
    separate = [replace(c, q_des=c.q_des.copy(), v_des=c.v_des.copy(), a_des=c.a_des.copy()) for c in shared]
    got, expected = (kernel.run_batch(two_link.model, cases, threads=2) for cases in (shared, separate))
    for a, b in zip(got, expected, strict=True):
        assert a.status == b.status == "ok"
        for key in ("q", "v", "tau", "e", "edot"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key))
    assert len({tuple(r.q[-1]) for r in got}) == len(variants)  # the variants are different runs
    for x, original in zip(grid, (base.q_des, base.v_des, base.a_des), strict=True):
        np.testing.assert_array_equal(x, original)  # the kernel read the shared grid and left it alone


def test_torque_bound_truncates_the_record(two_link):
    """With tau_bound below the peak torque the run stops at the first row above it, keeping the rows before."""
    case = make_case(two_link, offset=0.0)
    ref = reference_loop(two_link.model, two_link.model, case)
    peak = np.max(np.abs(ref["tau"]), axis=1)
    bound = 1.01 * float(peak[:100].max())
    assert peak.max() > bound
    first = int(np.argmax(peak > bound))
    result = kernel.run(two_link.model, replace(case, tau_bound=bound))
    assert result.diverged and result.status == "tau_bound"
    assert result.n_valid == first
    assert max_diff(result, ref, rows=first) <= TOL
    assert "tau_bound" in result.message and f"step {first}" in result.message


def test_unstable_loop_stops_before_non_finite_rows(two_link):
    """A gain far beyond RK4's stability limit blows up: status non_finite, every kept row finite."""
    case = make_case(two_link, kp=1e8, kd=0.0)
    result = kernel.run(two_link.model, case)
    assert result.status == "non_finite"
    assert 1 < result.n_valid < N_STEPS + 1
    assert all(np.all(np.isfinite(getattr(result, key))) for key in ("q", "v", "tau", "e", "edot"))
    capped = kernel.run(two_link.model, replace(case, v_bound=1e3))
    assert capped.status == "v_bound" and capped.n_valid < result.n_valid
    assert np.max(np.abs(capped.v)) <= 1e3


def test_mismatched_controller_model_is_used(two_link):
    """A controller model with a 30 % heavier link 2 gives the Python loop's record with it, not the exact one."""
    mass2 = float(two_link.model.inertias[2].mass)
    ctrl = two_link.model.copy()
    link2 = pin.Inertia(ctrl.inertias[2])
    ctrl.inertias[2] = pin.Inertia(1.3 * link2.mass, link2.lever, 1.3 * link2.inertia)
    case = make_case(two_link, offset=0.0)  # on the trajectory: exact CTC tracks it to round-off
    exact = kernel.run(two_link.model, case)
    mismatched = kernel.run(two_link.model, case, controller_model=ctrl)
    ref = reference_loop(two_link.model, ctrl, case)
    assert max_diff(mismatched, ref) <= TOL
    assert np.max(np.abs(exact.e)) <= 1e-9
    assert np.max(np.abs(mismatched.e)) >= 1e-4
    assert two_link.model.inertias[2].mass == mass2 and ctrl.inertias[2].mass == pytest.approx(1.3 * mass2)


def test_bad_inputs_raise_errors_that_name_them(two_link):
    """Wrong shapes and values raise the specific CtcError naming the argument."""
    case = make_case(two_link, n_steps=10)
    with pytest.raises(InvalidTrajectory, match=r"q_des.*expected shape \(21, 2\), got \(20, 2\)"):
        kernel.run(two_link.model, replace(case, q_des=case.q_des[:-1]))
    with pytest.raises(InvalidGain, match=r"kp.*expected shape \(2, 2\)"):
        kernel.run(two_link.model, replace(case, kp=np.ones(3)))
    with pytest.raises(InvalidGain, match="m0"):
        kernel.run(two_link.model, replace(case, controller="pd", m0=None))
    with pytest.raises(InvalidSimulation, match=r"controller: expected one of ctc, pd, pd_gravity, got 'lqr'"):
        kernel.run(two_link.model, replace(case, controller="lqr"))
    with pytest.raises(InvalidSimulation, match="hold"):
        kernel.run(two_link.model, replace(case, control="sampled", hold=0))
    with pytest.raises(InvalidSimulation, match="dt"):
        kernel.run(two_link.model, replace(case, dt=-1e-3))
    with pytest.raises(InvalidSimulation, match=r"v0.*non-finite"):
        kernel.run(two_link.model, replace(case, v0=np.array([np.nan, 0.0])))
    other = load_robot("panda", lock=["panda_finger_joint1", "panda_finger_joint2"]).model
    with pytest.raises(InvalidSimulation, match="controller_model: expected nq = 2, nv = 2"):
        kernel.run(two_link.model, case, controller_model=other)


def test_continuous_joint_configurations_must_be_unit_pairs():
    """A (cos, sin) pair of a continuous joint with norm ≠ 1 is rejected, naming the joint."""
    robot = load_robot("double_pendulum_continuous")
    case = make_case(robot, n_steps=10)
    with pytest.raises(InvalidTrajectory, match=r"q0.*continuous"):
        kernel.run(robot.model, replace(case, q0=2 * case.q0))
