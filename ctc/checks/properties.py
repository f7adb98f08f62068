"""The structural properties of manipulator dynamics (paper Sec. 2), checked on any robot.

Each check evaluates the dynamics through a :class:`~ctc.checks.dynamics.Dynamics` bundle of
functions (Pinocchio's by default, :func:`~ctc.checks.dynamics.pinocchio_dynamics`) over sampled
states, or along a run for the energy balance (:mod:`ctc.checks.energy_balance`), and returns
:class:`ctc.checks.suite.CheckRow` s: the figure (an estimated bound such as μ1, or a relative
error), the bound it is judged against and pass/fail. Any function of the bundle can be
replaced (``dataclasses.replace``) to show that a check fails on dynamics built to break it.

Relative errors are ``max |got − ref| / max |ref|`` over all samples and entries.
Derivatives that the properties relate (Ṁ, ∂U/∂q) are central finite differences
along ``pin.integrate``, independent of the quantity they are checked against.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.checks.dynamics import Dynamics, Vec, pinocchio_dynamics
from ctc.checks.energy_balance import probe_torque, simulate_energy
from ctc.checks.report import CheckRow, StateSamples, error_ratio, relative_error
from ctc.robot import Robot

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
    asym = relative_error(m, np.swapaxes(m, 1, 2))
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
            relative_error(c_scaled, sigma[:, None, None] * c, floor),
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
    rel = error_ratio(worst, scale)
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
        _within(
            "2.5",
            "G(q) = ∂U/∂q",
            relative_error(g, grad, _gravity_floor(dyn)),
            FD_TOL,
            "U potential energy, central diff.",
        ),
        _estimate("2.5", "G bounded: g_B = max ‖G(q)‖", g_b, "N m", f"g = {dyn.model.gravity.linear.tolist()} m/s²"),
    ]


def regressor_rows(dyn: Dynamics, s: StateSamples) -> list[CheckRow]:
    """Property 1.a: τ = Y(q, q̇, q̈) Φ, vs inverse dynamics (RNEA); without a regressor, skipped saying why."""
    if dyn.regressor is None:
        why = "skipped: the model has mimic joints, which Pinocchio's regressor refuses"
        return [CheckRow("Y(q, q̇, q̈) Φ = RNEA", 0.0, None, None, True, note=why, section="1.a", kind="skipped")]
    regressor = dyn.regressor
    got = np.array([regressor(q, v, a) @ dyn.parameters for q, v, a in zip(s.q, s.v, s.a, strict=True)])
    ref = np.array([dyn.inverse(q, v, a) for q, v, a in zip(s.q, s.v, s.a, strict=True)])
    p = len(dyn.parameters)
    return [_within("1.a", "Y(q, q̇, q̈) Φ = RNEA", relative_error(got, ref), EXACT_TOL, f"p = {p} parameters")]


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
        _within("eq. 1", "RNEA = M q̈ + C q̇ + G", relative_error(split, tau), EXACT_TOL, "M by CRBA"),
        _within("eq. 1", "ABA(q, q̇, RNEA(q, q̇, q̈)) = q̈", relative_error(back, s.a), EXACT_TOL, ""),
    ]


def energy_rows(
    dyn: Dynamics, q_ref: Vec, duration: float = 1.0, dt: float = 2.5e-4, refinements: int = 2
) -> list[CheckRow]:
    """Energy balance d/dt (T + U) = q̇ᵀτ along an RK4 run from rest at q_ref under :func:`probe_torque`.

    A fast robot (a heavy tip on light links) may need a finer step than ``dt`` for RK4's O(dt⁴) error to
    fall below the tolerance: the step is halved up to ``refinements`` times while the balance misses it
    (broken dynamics do not converge, they fail at every step).
    """
    for attempt in range(refinements + 1):
        run = simulate_energy(dyn, q_ref, np.zeros(dyn.model.nv), probe_torque(dyn, q_ref), duration, dt)
        if run.balance_error() <= ENERGY_TOL or attempt == refinements:
            break
        dt /= 2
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
