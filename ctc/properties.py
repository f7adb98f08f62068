"""The structural properties of manipulator dynamics (paper Sec. 2), checked on any robot.

Each check evaluates the dynamics through a :class:`Dynamics` bundle of functions
(Pinocchio's by default, see :func:`pinocchio_dynamics`) over sampled states and
returns :class:`ctc.check.CheckRow` s: the figure (an estimated bound such as μ1,
or a relative error), the bound it is judged against and pass/fail. Any function
of the bundle can be replaced (``dataclasses.replace``) to show that a check fails
on dynamics built to break it.

Relative errors are ``max |got − ref| / max |ref|`` over all samples and entries.
Derivatives that the properties relate (Ṁ, ∂U/∂q) are central finite differences
along ``pin.integrate``, independent of the quantity they are checked against.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ctc.check import CheckRow, StateSamples
from ctc.robot import Robot

Vec = np.ndarray

#: Agreement required of two exact computations of the same quantity (relative).
EXACT_TOL = 1e-9
#: Agreement required where one side is a central finite difference (relative).
FD_TOL = 1e-6
#: Agreement required of the energy balance along the RK4 run (relative to ∫|q̇ᵀτ| dt).
ENERGY_TOL = 1e-6
#: Step of the central finite differences (along q ⊕ h·δ).
FD_STEP = 1e-5
#: M must have λ_min(M) > POSDEF_RTOL · λ_max(M) to count as positive definite.
POSDEF_RTOL = 1e-12


@dataclass(frozen=True)
class Dynamics:
    """The functions of eq. (1) that the property checks evaluate.

    Shapes: q (nq,), v and a (nv,), M and C (nv, nv), Y (nv, p), parameters (p,).

    Attributes:
        model: the Pinocchio model (used for ``integrate`` and gravity only).
        mass: q -> M(q) [kg m²].
        coriolis: (q, v) -> C(q, v) [kg m²/s], with C(q, v) v the Coriolis/centripetal torques.
        gravity: q -> G(q) [N m].
        inverse: (q, v, a) -> τ [N m] (inverse dynamics).
        forward: (q, v, tau) -> a [rad/s²] (forward dynamics).
        regressor: (q, v, a) -> Y(q, v, a), eq. (1.a).
        parameters: Φ, the dynamic parameters that go with ``regressor``.
        kinetic: (q, v) -> kinetic energy [J].
        potential: q -> potential energy [J].
    """

    model: pin.Model
    mass: Callable[[Vec], Vec]
    coriolis: Callable[[Vec, Vec], Vec]
    gravity: Callable[[Vec], Vec]
    inverse: Callable[[Vec, Vec, Vec], Vec]
    forward: Callable[[Vec, Vec, Vec], Vec]
    regressor: Callable[[Vec, Vec, Vec], Vec]
    parameters: Vec
    kinetic: Callable[[Vec, Vec], float]
    potential: Callable[[Vec], float]

    def integrate(self, q: Vec, dq: Vec) -> Vec:
        """Return q ⊕ dq on the configuration space (``pin.integrate``), shape (nq,)."""
        return pin.integrate(self.model, q, dq)


def dynamic_parameters(model: pin.Model) -> Vec:
    """Φ of eq. (1.a): per body [m, m·c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] (joint frame), then the armatures.

    Returns:
        shape (10·(njoints − 1) + nv,).
    """
    bodies = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    return np.concatenate([*bodies, np.asarray(model.armature, dtype=float)])


def pinocchio_dynamics(model: pin.Model) -> Dynamics:
    """Pinocchio's CRBA, Coriolis matrix, gravity, RNEA, ABA, regressor and energies for ``model``.

    The regressor is ``pin.computeJointTorqueRegressor`` extended by diag(a), whose
    parameters are the rotor inertias (``model.armature``) that RNEA adds to τ.
    """
    data = model.createData()

    def regressor(q: Vec, v: Vec, a: Vec) -> Vec:
        # (nv, 10·(njoints − 1)); Pinocchio hands a single row back as a 1-D array
        y = np.reshape(pin.computeJointTorqueRegressor(model, data, q, v, a), (model.nv, -1))
        return np.hstack([y, np.diag(a)])

    return Dynamics(
        model=model,
        mass=lambda q: pin.crba(model, data, q).copy(),
        coriolis=lambda q, v: pin.computeCoriolisMatrix(model, data, q, v).copy(),
        gravity=lambda q: pin.computeGeneralizedGravity(model, data, q).copy(),
        inverse=lambda q, v, a: pin.rnea(model, data, q, v, a).copy(),
        forward=lambda q, v, tau: pin.aba(model, data, q, v, tau).copy(),
        regressor=regressor,
        parameters=dynamic_parameters(model),
        kinetic=lambda q, v: float(pin.computeKineticEnergy(model, data, q, v)),
        potential=lambda q: float(pin.computePotentialEnergy(model, data, q)),
    )


def sample_states(robot: Robot, samples: int, seed: int, v_max: float = 2.0, a_max: float = 5.0) -> StateSamples:
    """Random states inside the joint limits.

    Each degree of freedom draws a displacement δ uniformly within its position limits
    (±π where the joint has none, as for continuous joints) and q = neutral ⊕ δ, so q
    stays valid for any joint type. Speeds are uniform in ±min(v_max, limit), and
    accelerations in ±a_max.

    Args:
        robot: the robot.
        samples: number of states N.
        seed: seed of the random generator.
        v_max: speed bound [rad/s or m/s].
        a_max: acceleration bound [rad/s² or m/s²].

    Returns:
        states with q (N, nq), v (N, nv), a (N, nv).
    """
    model = robot.model
    lower, upper = robot.position_limits()
    lo, hi = np.full(model.nv, -np.pi), np.full(model.nv, np.pi)
    for jid in range(1, model.njoints):
        j = model.joints[jid]
        if j.nq == j.nv:
            span = slice(j.idx_q, j.idx_q + j.nq)
            finite = np.isfinite(lower[span]) & np.isfinite(upper[span])
            lo[j.idx_v : j.idx_v + j.nv] = np.where(finite, lower[span], -np.pi)
            hi[j.idx_v : j.idx_v + j.nv] = np.where(finite, upper[span], np.pi)
    v_bound = np.minimum(v_max, robot.velocity_limits())
    rng = np.random.default_rng(seed)
    neutral = pin.neutral(model)
    delta = rng.uniform(lo, hi, (samples, model.nv))
    return StateSamples(
        q=np.array([pin.integrate(model, neutral, d) for d in delta]),
        v=rng.uniform(-v_bound, v_bound, (samples, model.nv)),
        a=rng.uniform(-a_max, a_max, (samples, model.nv)),
    )


#: Fraction of a quantity's natural scale used as the floor of its relative errors.
SCALE_FLOOR = 1e-4


def _rel(got: np.ndarray, ref: np.ndarray, floor: float = 0.0) -> float:
    """Return max |got − ref| / max(max |ref|, floor).

    The floor keeps rounding noise of a quantity that is zero (C of a single joint, G
    about a vertical axis) from counting as a relative error of 1.
    """
    err = float(np.max(np.abs(got - ref)))
    scale = max(float(np.max(np.abs(ref))), floor)
    return err / scale if scale > 0 else (0.0 if err == 0 else np.inf)


def _coriolis_floor(dyn: Dynamics, s: StateSamples) -> float:
    """SCALE_FLOOR · max |M| · max |q̇|: the size C(q, q̇) has for links of unit lever [kg m²/s]."""
    m_max = max(float(np.max(np.abs(dyn.mass(q)))) for q in s.q[:20])
    return SCALE_FLOOR * m_max * float(np.max(np.abs(s.v)))


def _gravity_floor(dyn: Dynamics) -> float:
    """SCALE_FLOOR · total mass · |g| · 1 m: the size G has for a unit lever [N m]."""
    mass = sum(abs(dyn.model.inertias[i].mass) for i in range(1, dyn.model.njoints))
    return SCALE_FLOOR * mass * float(np.linalg.norm(dyn.model.gravity.linear))


def _within(section: str, name: str, rel: float, tol: float, note: str) -> CheckRow:
    ok = bool(np.isfinite(rel) and rel <= tol)
    return CheckRow(name, rel, rel, tol, ok, unit="max rel", note=note, section=section)


def _estimate(section: str, name: str, value: float, unit: str, note: str, ok: bool = True) -> CheckRow:
    ok = bool(ok and np.isfinite(value))
    return CheckRow(name, value, None, None, ok, unit=unit, note=note, section=section, kind="estimate")


def mass_matrix_rows(dyn: Dynamics, s: StateSamples) -> list[CheckRow]:
    """Property 2.1: M(q) symmetric positive definite, μ1 I ≤ M(q) ≤ μ2 I.

    μ1 = min λ_min(M) and μ2 = max λ_max(M) over the samples; M counts as positive
    definite when μ1 > POSDEF_RTOL · μ2.
    """
    m = np.array([dyn.mass(q) for q in s.q])  # (N, nv, nv)
    asym = _rel(m, np.swapaxes(m, 1, 2))
    eig = np.linalg.eigvalsh((m + np.swapaxes(m, 1, 2)) / 2)  # (N, nv), ascending
    mu1, mu2 = float(eig[:, 0].min()), float(eig[:, -1].max())
    floor = POSDEF_RTOL * abs(mu2)
    worst = s.q[int(np.argmin(eig[:, 0]))]
    return [
        _within("2.1", "M(q) symmetric", asym, EXACT_TOL, "max |M − Mᵀ| / max |M|"),
        CheckRow(
            "M(q) positive definite: μ1 = min λ_min",
            mu1,
            None,
            floor,
            bool(mu1 > floor),
            unit="kg m²",
            note="must exceed the bound" + ("" if mu1 > floor else f"; worst q = {np.round(worst, 4).tolist()}"),
            section="2.1",
            kind="min",
        ),
        _estimate("2.1", "M(q) bounded: μ2 = max λ_max", mu2, "kg m²", "μ1 I ≤ M(q) ≤ μ2 I", ok=mu2 >= mu1),
    ]


def coriolis_rows(dyn: Dynamics, s: StateSamples, seed: int = 0) -> list[CheckRow]:
    """Property 2.2: C(q, q̇) linear in q̇ (so C q̇ is quadratic), ‖C(q, q̇)‖ ≤ c_B ‖q̇‖.

    Linearity is checked as C(q, σ q̇) = σ C(q, q̇) for a random σ in [−3, 3] per
    sample; c_B = max ‖C(q, q̇)‖₂ / ‖q̇‖ (spectral norm).
    """
    sigma = np.random.default_rng(seed).uniform(-3.0, 3.0, len(s.q))
    floor = 3.0 * _coriolis_floor(dyn, s)
    c = np.array([dyn.coriolis(q, v) for q, v in zip(s.q, s.v, strict=True)])  # (N, nv, nv)
    c_scaled = np.array([dyn.coriolis(q, k * v) for q, v, k in zip(s.q, s.v, sigma, strict=True)])
    speed = np.linalg.norm(s.v, axis=1)
    moving = speed > 0
    c_b = float(np.max(np.linalg.norm(c[moving], ord=2, axis=(1, 2)) / speed[moving])) if moving.any() else 0.0
    return [
        _within(
            "2.2",
            "C(q, σq̇) = σ C(q, q̇) (C q̇ quadratic)",
            _rel(c_scaled, sigma[:, None, None] * c, floor),
            EXACT_TOL,
            "",
        ),
        _estimate("2.2", "C bounded: c_B = max ‖C‖/‖q̇‖", c_b, "kg m²", "‖C(q, q̇)‖ ≤ c_B ‖q̇‖"),
    ]


def mass_derivative(dyn: Dynamics, q: Vec, v: Vec, h: float = FD_STEP) -> Vec:
    """Ṁ(q, q̇) by central differences of M along q ⊕ ±h q̇ [kg m²/s], shape (nv, nv)."""
    return (dyn.mass(dyn.integrate(q, h * v)) - dyn.mass(dyn.integrate(q, -h * v))) / (2 * h)


def skew_rows(dyn: Dynamics, s: StateSamples) -> list[CheckRow]:
    """Property 2.3: Ṁ − 2C skew-symmetric, Ṁ from finite differences of M (not from C).

    The figure is max |N + Nᵀ| / max(|Ṁ|, |2C|) with N = Ṁ − 2C.
    """
    worst, scale = 0.0, 2 * _coriolis_floor(dyn, s)
    for q, v in zip(s.q, s.v, strict=True):
        m_dot = mass_derivative(dyn, q, v)
        two_c = 2 * dyn.coriolis(q, v)
        n = m_dot - two_c
        worst = max(worst, float(np.max(np.abs(n + n.T))))
        scale = max(scale, float(np.max(np.abs(m_dot))), float(np.max(np.abs(two_c))))
    rel = worst / scale if scale > 0 else (0.0 if worst == 0 else np.inf)
    return [_within("2.3", "Ṁ − 2C skew-symmetric", rel, FD_TOL, "max |N + Nᵀ|, N = Ṁ − 2C, Ṁ by central diff.")]


def gravity_rows(dyn: Dynamics, s: StateSamples, h: float = FD_STEP) -> list[CheckRow]:
    """Property 2.5: ‖G(q)‖ ≤ g_B, with G = ∂U/∂q checked by central differences of U."""
    nv = dyn.model.nv
    g = np.array([dyn.gravity(q) for q in s.q])  # (N, nv)
    eye = np.eye(nv)
    grad = np.array(
        [
            [(dyn.potential(dyn.integrate(q, h * e)) - dyn.potential(dyn.integrate(q, -h * e))) / (2 * h) for e in eye]
            for q in s.q
        ]
    )  # (N, nv)
    g_b = float(np.max(np.linalg.norm(g, axis=1)))
    return [
        _within("2.5", "G(q) = ∂U/∂q", _rel(g, grad, _gravity_floor(dyn)), FD_TOL, "U potential energy, central diff."),
        _estimate("2.5", "G bounded: g_B = max ‖G(q)‖", g_b, "N m", f"g = {dyn.model.gravity.linear.tolist()} m/s²"),
    ]


def regressor_rows(dyn: Dynamics, s: StateSamples) -> list[CheckRow]:
    """Property 1.a: τ = Y(q, q̇, q̈) Φ, compared with inverse dynamics (RNEA)."""
    got = np.array([dyn.regressor(q, v, a) @ dyn.parameters for q, v, a in zip(s.q, s.v, s.a, strict=True)])
    ref = np.array([dyn.inverse(q, v, a) for q, v, a in zip(s.q, s.v, s.a, strict=True)])
    p = len(dyn.parameters)
    return [_within("1.a", "Y(q, q̇, q̈) Φ = RNEA", _rel(got, ref), EXACT_TOL, f"p = {p} parameters")]


def inertia_rows(model: pin.Model) -> list[CheckRow]:
    """The physical parameters Φ of eq. (1.a) are those of real bodies.

    Every body has m ≥ 0 and a rotational inertia about its centre of mass whose
    principal moments e1 ≤ e2 ≤ e3 satisfy e1 ≥ 0 and e1 + e2 ≥ e3 (triangle
    inequality). The figure is the worst of min(e1, e1 + e2 − e3) over the bodies
    [kg m²]; it must not be below −1e-12 · max e3. A negative mass fails the row too.
    """
    worst, worst_body, scale, light = np.inf, "", 0.0, []
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        e = np.linalg.eigvalsh(np.asarray(inertia.inertia, dtype=float))  # ascending
        slack = min(e[0], e[0] + e[1] - e[2])
        scale = max(scale, float(e[2]))
        if slack < worst:
            worst, worst_body = float(slack), model.names[i]
        if inertia.mass < 0:
            light.append(f"{model.names[i]} (m = {inertia.mass:g} kg)")
    floor = -1e-12 * scale
    ok = bool(worst >= floor and not light)
    note = "min(e1, e1 + e2 − e3) of the body inertias"
    if worst < floor:
        note += f"; worst: body of joint {worst_body!r}"
    if light:
        note += "; negative mass: " + ", ".join(light)
    return [CheckRow("link inertias physically valid", worst, None, floor, ok, "kg m²", note, "1.a", "min")]


def consistency_rows(dyn: Dynamics, s: StateSamples) -> list[CheckRow]:
    """Eq. (1): RNEA = M q̈ + C q̇ + G, and forward dynamics (ABA) inverts RNEA."""
    tau = np.array([dyn.inverse(q, v, a) for q, v, a in zip(s.q, s.v, s.a, strict=True)])  # (N, nv)
    split = np.array(
        [
            dyn.mass(q) @ a + dyn.coriolis(q, v) @ v + dyn.gravity(q)  # eq. (1) without F, τ_d
            for q, v, a in zip(s.q, s.v, s.a, strict=True)
        ]
    )
    back = np.array([dyn.forward(q, v, t) for q, v, t in zip(s.q, s.v, tau, strict=True)])
    return [
        _within("eq. 1", "RNEA = M q̈ + C q̇ + G", _rel(split, tau), EXACT_TOL, "M by CRBA"),
        _within("eq. 1", "ABA(q, q̇, RNEA(q, q̇, q̈)) = q̈", _rel(back, s.a), EXACT_TOL, ""),
    ]


@dataclass(frozen=True)
class EnergyRun:
    """A forward-dynamics run with the energy and the work of the input torque.

    Attributes:
        t: times [s], shape (K,).
        energy: kinetic + potential energy E [J], shape (K,).
        work: ∫ q̇ᵀτ dt from 0 [J], shape (K,).
        abs_work: ∫ |q̇ᵀτ| dt from 0 [J], shape (K,) (the scale of the balance).
    """

    t: np.ndarray
    energy: np.ndarray
    work: np.ndarray
    abs_work: np.ndarray

    def balance_error(self) -> float:
        """Return max |E(t) − E(0) − W(t)| / ∫|q̇ᵀτ| dt over the run (inf if the run broke off)."""
        err = np.abs(self.energy - self.energy[0] - self.work)
        if not np.all(np.isfinite(err)):
            return float("inf")
        return float(err.max() / self.abs_work[-1]) if self.abs_work[-1] > 0 else float(err.max())


def probe_torque(dyn: Dynamics, q_ref: Vec, period: float = 1.0) -> Callable[[float, Vec, Vec], Vec]:
    """τ(t, q, q̇) = G(q) + diag(M(q_ref)) · 1 rad/s² · sin(2π t/period + φ_i), a smooth bounded input [N m]."""
    nv = dyn.model.nv
    amplitude = np.diag(dyn.mass(q_ref)) * 1.0  # (nv,)
    phase = np.linspace(0.0, np.pi, nv, endpoint=False)

    def torque(t: float, q: Vec, v: Vec) -> Vec:
        return dyn.gravity(q) + amplitude * np.sin(2 * np.pi * t / period + phase)

    return torque


def simulate_energy(
    dyn: Dynamics,
    q0: Vec,
    v0: Vec,
    torque: Callable[[float, Vec, Vec], Vec],
    duration: float = 1.0,
    dt: float = 1e-3,
) -> EnergyRun:
    """Integrate q̈ = forward(q, q̇, τ) and Ẇ = q̇ᵀτ with classical RK4 (positions by ``pin.integrate``).

    Args:
        dyn: the dynamics.
        q0: initial configuration, shape (nq,).
        v0: initial velocity [rad/s], shape (nv,).
        torque: τ(t, q, q̇) [N m], shape (nv,).
        duration: simulated time [s].
        dt: step [s].

    Returns:
        the run; it stops early (last values non-finite) if the state stops being finite.
    """

    def deriv(t: float, q: Vec, v: Vec) -> tuple[Vec, Vec, float, float]:
        tau = torque(t, q, v)
        power = float(v @ tau)
        return v, dyn.forward(q, v, tau), power, abs(power)

    steps = round(duration / dt)
    q, v, w, w_abs = np.array(q0, dtype=float), np.array(v0, dtype=float), 0.0, 0.0
    ts, es, ws, was = [0.0], [dyn.kinetic(q, v) + dyn.potential(q)], [0.0], [0.0]
    with np.errstate(all="ignore"):
        for k in range(steps):
            t = k * dt
            k1 = deriv(t, q, v)
            k2 = deriv(t + dt / 2, dyn.integrate(q, dt / 2 * k1[0]), v + dt / 2 * k1[1])
            k3 = deriv(t + dt / 2, dyn.integrate(q, dt / 2 * k2[0]), v + dt / 2 * k2[1])
            k4 = deriv(t + dt, dyn.integrate(q, dt * k3[0]), v + dt * k3[1])
            q = dyn.integrate(q, dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]))
            v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            w += dt / 6 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
            w_abs += dt / 6 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
            ts.append(t + dt)
            es.append(dyn.kinetic(q, v) + dyn.potential(q))
            ws.append(w)
            was.append(w_abs)
            if not (np.all(np.isfinite(v)) and np.isfinite(es[-1])):
                break
    return EnergyRun(np.array(ts), np.array(es), np.array(ws), np.array(was))


def energy_rows(dyn: Dynamics, q_ref: Vec, duration: float = 1.0, dt: float = 1e-3) -> list[CheckRow]:
    """Energy balance d/dt (T + U) = q̇ᵀτ along an RK4 run from rest at q_ref under :func:`probe_torque`."""
    run = simulate_energy(dyn, q_ref, np.zeros(dyn.model.nv), probe_torque(dyn, q_ref), duration, dt)
    return [
        _within(
            "energy",
            "ΔE = ∫ q̇ᵀτ dt along a motion",
            run.balance_error(),
            ENERGY_TOL,
            f"RK4 {duration:g} s, dt {dt:g} s; / ∫|q̇ᵀτ| dt",
        )
    ]


def property_rows(robot: Robot, samples: int = 500, seed: int = 0, dyn: Dynamics | None = None) -> list[CheckRow]:
    """All the Sec. 2 property checks of a robot over ``samples`` states drawn with ``seed``.

    Args:
        robot: the robot (its joint limits bound the sampled q).
        samples: number of sampled states N.
        seed: random seed.
        dyn: the dynamics to check; default Pinocchio's for ``robot.model``.
    """
    dyn = pinocchio_dynamics(robot.model) if dyn is None else dyn
    s = sample_states(robot, samples, seed)
    return [
        *mass_matrix_rows(dyn, s),
        *coriolis_rows(dyn, s, seed),
        *skew_rows(dyn, s),
        *gravity_rows(dyn, s),
        *inertia_rows(dyn.model),
        *regressor_rows(dyn, s),
        *consistency_rows(dyn, s),
        *energy_rows(dyn, robot.q_ref),
    ]
