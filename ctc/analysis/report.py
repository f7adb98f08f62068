r"""``ctc analyze`` as a library call: every joint's sampled loop of a run, and what the analysis leaves out.

:func:`analyze` takes a built run (:func:`ctc.runs.run.build_run`) under sampled control and answers per
joint (diagonal K_p, K_d; off-diagonal entries are left out and said): the closed-loop poles, their
spectral radius, stability, gain/phase/delay margins, bandwidth, the sampled step-response specs next
to the continuous design's (:mod:`ctc.gains`), and the K_p limit at the joint's K_d.

Model error (item 4). With the controller's M̂ ≠ the plant's M (a payload, a perturbation, another
model) the commanded acceleration arrives as Γ u with Γ = M(q)⁻¹M̂(q): the joints couple and the loop
changes with q. For a frozen configuration and the same gains on every joint the coupled loop splits
into the scalar loops γ L(z) over the eigenvalues γ of Γ, which are real and lie in
[μ̂1/μ2, μ̂2/μ1] (μ1 I ≤ M ≤ μ2 I, property 2.1, and μ̂1, μ̂2 those of M̂): the run stays stable when that
interval lies inside the stable gain range (k_lo, k_hi) of L. For unequal gains the small-gain theorem
needs ‖Γ − I‖₂ < 1/max_i ‖L_i/(1 + L_i)‖_∞. Both are sufficient conditions of the frozen-q linearisation,
not of the nonlinear run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ctc.analysis.linearise import coupled_loop_of_run, linearisation_point
from ctc.analysis.loop import STABILITY_TOL, JointLoop
from ctc.analysis.margins import Margins, loop_gain, margins, response
from ctc.analysis.region import kp_factor_limit, kp_limit
from ctc.analysis.response import SampledSpecs, coupled_specs
from ctc.gains import ResponseSpecs, response_specs

if TYPE_CHECKING:
    from ctc.runs.run import Run

__all__ = ["Analysis", "JointAnalysis", "Robustness", "analyze", "loops_of_run"]

#: Configurations sampled for μ1, μ2 of M and M̂.
INERTIA_SAMPLES = 64


@dataclass(frozen=True, eq=False)
class JointAnalysis:
    """One joint's sampled loop, analysed.

    Attributes:
        joint: the joint's name.
        loop: its loop alone (its diagonal entry of K_g).
        poles: the closed-loop poles of ``loop``, by decreasing modulus.
        spectral_radius: ρ = max |pole| of ``loop``.
        margins: gain, phase, delay margins and bandwidth of ``loop``.
        specs: the step-response specs of the joint in the loop of all joints coupled by K_g, every joint
            started from the same error (``--initial-error``): what ``ctc simulate`` shows.
        continuous: the continuous design's specs of these gains (eq. 5).
        kp_limit: the K_p [1/s²] at which this K_d stops being stable.
    """

    joint: str
    loop: JointLoop
    poles: np.ndarray
    spectral_radius: float
    margins: Margins
    specs: SampledSpecs
    continuous: ResponseSpecs
    kp_limit: float

    @property
    def stable(self) -> bool:
        """True when ρ < 1."""
        return self.loop.stable

    def as_dict(self) -> dict[str, Any]:
        """The JSON of one joint (the keys of ``ctc analyze --json``)."""
        m, c = self.margins, self.continuous
        return {
            "stable": self.stable,
            "spectral_radius": self.spectral_radius,
            "gain_margin_db": m.gain_margin_db,
            "phase_margin_deg": m.phase_margin_deg,
            "delay_margin_s": m.delay_margin_s,
            "bandwidth_rad_s": m.bandwidth_rad_s,
            "overshoot_percent": self.specs.overshoot_percent,
            "settling_time_s": self.specs.settling_time_s,
            "rise_time_s": self.specs.rise_time_s,
            "kp": self.loop.kp,
            "kd": self.loop.kd,
            "kp_limit": self.kp_limit,
            "gain_range": list(m.gain_range),
            "gain_crossover_rad_s": m.gain_crossover_rad_s,
            "phase_crossover_rad_s": m.phase_crossover_rad_s,
            "poles": [[float(p.real), float(p.imag)] for p in self.poles],
            "continuous": {
                "overshoot_percent": float(c.overshoot_percent[0]),
                "rise_time_s": float(c.rise_time_s[0]),
                "settling_time_s": float(c.settling_time_s[0]),
                "bandwidth_rad_s": float(c.bandwidth_rad_s[0]),
                "wn_rad_s": float(c.wn[0]),
                "zeta": float(c.zeta[0]),
            },
        }


@dataclass(frozen=True)
class Robustness:
    """The model-error margin of the module docstring.

    Attributes:
        mu: (μ1, μ2) of the plant's M [kg m²] over the sampled configurations (property 2.1).
        mu_model: (μ̂1, μ̂2) of the controller's M̂ [kg m²].
        gamma_bounds: [μ̂1/μ2, μ̂2/μ1], where the eigenvalues of M⁻¹M̂ lie (Sec. 2's bounds: conservative, as
            μ1 and μ2 are taken at different configurations).
        gamma_range: the least and largest eigenvalue of M(q)⁻¹M̂(q) over the sampled configurations.
        gain_range: the stable gain range of the loops, (max k_lo, min k_hi) over the joints.
        equal_gains: the same K_p, K_d on every joint (the eigenvalue condition applies).
        delta: max over the samples of ‖M⁻¹M̂ − I‖₂.
        small_gain_margin: 1 / max_i ‖L_i/(1 + L_i)‖_∞.
    """

    mu: tuple[float, float]
    mu_model: tuple[float, float]
    gamma_bounds: tuple[float, float]
    gamma_range: tuple[float, float]
    gain_range: tuple[float, float]
    equal_gains: bool
    delta: float
    small_gain_margin: float

    def _inside(self, bounds: tuple[float, float]) -> bool:
        return bool(self.equal_gains and self.gain_range[0] < bounds[0] and bounds[1] < self.gain_range[1])

    @property
    def holds_by_bounds(self) -> bool:
        """Equal gains and [μ̂1/μ2, μ̂2/μ1] inside the stable gain range (Sec. 2's bounds)."""
        return self._inside(self.gamma_bounds)

    @property
    def holds(self) -> bool:
        """True when a condition of the module docstring holds.

        Sec. 2's bounds or the sampled eigenvalues of M⁻¹M̂ inside the gain range (equal gains), or the small gain.
        """
        return self.holds_by_bounds or self._inside(self.gamma_range) or self.delta < self.small_gain_margin

    def as_dict(self) -> dict[str, Any]:
        """As JSON, with the condition in words."""
        return {
            "mu": list(self.mu),
            "mu_model": list(self.mu_model),
            "gamma_bounds": list(self.gamma_bounds),
            "gamma_range": list(self.gamma_range),
            "holds_by_bounds": self.holds_by_bounds,
            "gain_range": list(self.gain_range),
            "equal_gains": self.equal_gains,
            "delta": self.delta,
            "small_gain_margin": self.small_gain_margin,
            "holds": self.holds,
            "condition": (
                "frozen q, equal gains: stable if gain_range[0] < gamma and gamma < gain_range[1] for the eigenvalues "
                "gamma of M^-1 M_hat, which lie in gamma_bounds = [mu_model[0]/mu[1], mu_model[1]/mu[0]] (Sec. 2) "
                "and were sampled in gamma_range; any gains: stable if delta = ||M^-1 M_hat - I|| < small_gain_margin"
            ),
        }


@dataclass(frozen=True, eq=False)
class Analysis:
    """Every joint's loop of a run, and what the analysis leaves out.

    Attributes:
        joints: one :class:`JointAnalysis` per joint (its loop alone, with its diagonal entry of K_g).
        not_covered: what of the run the linear per-joint model leaves out, one sentence each.
        robustness: the model-error margin (None without model error).
        settings: the sampling, the linearisation point q* and K_g.
        coupled_spectral_radius: ρ of all joints coupled by K_g (:class:`~ctc.analysis.loop.CoupledLoop`).
        kp_factor_limit: the factor on every K_p (K_d held) at which the coupled loop turns unstable.
    """

    joints: tuple[JointAnalysis, ...]
    not_covered: tuple[str, ...] = ()
    robustness: Robustness | None = None
    settings: dict[str, Any] = field(default_factory=dict)
    coupled_spectral_radius: float = math.nan
    kp_factor_limit: float = math.nan

    @property
    def stable(self) -> bool:
        """True when every joint's loop is stable, alone and coupled by gravity."""
        coupled = not self.coupled_spectral_radius >= 1.0 - STABILITY_TOL  # nan (not computed): the joints decide
        return coupled and all(j.stable for j in self.joints)

    def as_dict(self) -> dict[str, Any]:
        """The JSON of ``ctc analyze --json`` (``joints`` by name)."""
        return {
            "stable": self.stable,
            "coupled_spectral_radius": self.coupled_spectral_radius,
            "kp_factor_limit": self.kp_factor_limit,
            "settings": self.settings,
            "joints": {j.joint: j.as_dict() for j in self.joints},
            "not_covered": list(self.not_covered),
            "robustness": None if self.robustness is None else self.robustness.as_dict(),
        }

    def table(self) -> str:
        """A readable table, one row per joint."""
        head = ["joint", "stable", "rho", "GM [dB]", "PM [deg]", "DM [ms]", "bw [rad/s]", "OS [%]", "ts [s]"]
        head += ["OS cont [%]", "ts cont [s]", "kp limit"]
        rows = []
        for j in self.joints:
            m, s, c = j.margins, j.specs, j.continuous
            dm = "-" if m.delay_margin_s is None else f"{1e3 * m.delay_margin_s:.4g}"
            rows.append([
                j.joint, "yes" if j.stable else "NO", f"{j.spectral_radius:.6g}", f"{m.gain_margin_db:.4g}",
                f"{m.phase_margin_deg:.4g}", dm, f"{m.bandwidth_rad_s:.4g}", f"{s.overshoot_percent:.4g}",
                f"{s.settling_time_s:.4g}", f"{c.overshoot_percent[0]:.4g}", f"{c.settling_time_s[0]:.4g}",
                f"{j.kp_limit:.6g}",
            ])  # fmt: skip
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True))]
        lines += ["  ".join(x.rjust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
        lines.append(
            f"all joints coupled by gravity at q*: spectral radius {self.coupled_spectral_radius:.6g}, "
            f"unstable from {self.kp_factor_limit:.6g} x every K_p"
        )
        lines += [f"not covered: {text}" for text in self.not_covered]
        if self.robustness is not None:
            r = self.robustness
            lines.append(
                f"model error: eig(M^-1 M_hat) in [{r.gamma_bounds[0]:.4g}, {r.gamma_bounds[1]:.4g}] by Sec. 2's "
                f"bounds, sampled [{r.gamma_range[0]:.4g}, {r.gamma_range[1]:.4g}] "
                f"(mu1, mu2 = {r.mu[0]:.4g}, {r.mu[1]:.4g}; model {r.mu_model[0]:.4g}, {r.mu_model[1]:.4g}), "
                f"stable gain range ({r.gain_range[0]:.4g}, {r.gain_range[1]:.4g}); ||M^-1 M_hat - I|| = "
                f"{r.delta:.4g} vs small-gain margin {r.small_gain_margin:.4g}: "
                + ("robustly stable (frozen q)" if r.holds else "not shown robust")
            )
        return "\n".join(lines)


def loops_of_run(run: Run) -> list[JointLoop]:
    """One :class:`JointLoop` per joint of a run under sampled control (diagonal K_p, K_d, K_g at q*).

    Raises:
        InvalidConfig: the run is under continuous control (no ``simulation.control_period``).
    """
    return coupled_loop_of_run(run).joints()


def analyze(run: Run) -> Analysis:
    """The analysis of every joint's sampled loop of ``run`` (see the module docstring).

    Raises:
        InvalidConfig: continuous control.
        CtcError: python-control is not installed.
    """
    coupled = coupled_loop_of_run(run)
    names = run.robot.dof_names
    specs = coupled_specs(coupled)  # each joint's response in the coupled loop, every joint from the same error
    joints = tuple(_joint(name, loop, spec) for name, loop, spec in zip(names, coupled.joints(), specs, strict=True))
    robust = _robustness(run, joints) if _model_error(run) else None
    sampling = coupled.sampling
    sensor = run.sensor
    settings = {
        "control_period_s": sampling.period,
        "delay_periods": sampling.delay_periods,
        "actuator_time_constant_s": sampling.actuator_time_constant,
        "velocity": sampling.velocity,
        "velocity_filter_hz": None if sensor is None else sensor.velocity_filter_hz,
        "velocity_filter_gain": sampling.filter_gain,
        "linearised_at_q": linearisation_point(run).tolist(),
        "gravity_stiffness": coupled.stiffness.tolist(),
    }
    return Analysis(
        joints, tuple(not_covered(run)), robust, settings, coupled.spectral_radius(), kp_factor_limit(coupled)
    )


def _joint(name: str, loop: JointLoop, specs: SampledSpecs) -> JointAnalysis:
    return JointAnalysis(
        joint=name,
        loop=loop,
        poles=loop.poles(),
        spectral_radius=loop.spectral_radius(),
        margins=margins(loop),
        specs=specs,
        continuous=response_specs(loop.kp, max(loop.kd, 1e-300)),
        kp_limit=kp_limit(loop),
    )


def _model_error(run: Run) -> bool:
    return run.controller.robot.model is not run.plant.robot.model and bool(
        run.plant.payloads or run.plant.perturbation is not None or run.spec.controller.model not in (None, "nominal")
    )


def not_covered(run: Run) -> list[str]:
    """What of this run the per-joint linear model leaves out, one sentence each."""
    out = []
    gains = run.controller.gains
    if not gains.is_diagonal:
        out.append("off-diagonal gains: the joints are analysed with the diagonal of K_p, K_d only")
    if run.controller.kind != "ctc":
        out.append(
            f"controller kind {run.controller.kind!r} is not computed torque on the exact model: the per-joint "
            "double integrator does not hold"
        )
    if _model_error(run):
        out.append(
            "model error (payload, perturbation or another model): M^-1 M_hat != I couples the joints and varies "
            "with q; see 'robustness' for the margin of Sec. 2's bounds"
        )
    p = run.plant
    if not p.friction.is_zero:
        out.append("plant friction: viscous friction the controller does not cancel adds damping, dry friction is "
                   "not linear (stick-slip, limit cycles)")  # fmt: skip
    if p.disturbances:
        out.append("the disturbance tau_d forces the loop; it moves the error, not the poles")
    if p.torque_limit is not None:
        out.append("the torque limit saturates large commands: stability is local (small errors) only")
    sensor = run.sensor
    if sensor is not None and (np.any(sensor.position_noise) or sensor.encoder_counts or sensor.encoder_resolution):
        out.append("sensor noise and quantisation: the loop filters them, the poles do not see them")
    if run.robot.gravity_magnitude > 0:
        out.append(
            "gravity away from q*: the loops are linearised at the start (K_g = M^-1 dG/dq there); a motion "
            "far from it changes K_g, and each joint's own row uses the diagonal of K_g (the coupled radius the whole)"
        )
    duration = run.spec.simulation.duration
    sample = run.trajectory.sample(np.linspace(0.0, duration, 101))
    if np.any(sample.v) or np.any(sample.a):
        out.append(
            "the desired motion: its feed-forward, sampled and delayed, forces the loop (a tracking error that grows "
            "with T and d), which the poles and margins do not measure"
        )
    out.append("large errors: Coriolis terms (quadratic in the velocity error) and M(q) between instants")
    return out


def _inertia_bounds(robot: Any, samples: Any) -> tuple[float, float, list[np.ndarray]]:
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    ms = []
    for q in samples.q:
        m = pin.crba(model, data, q)
        ms.append(np.triu(m) + np.triu(m, 1).T)
    eig = np.array([np.linalg.eigvalsh(m) for m in ms])
    return float(eig[:, 0].min()), float(eig[:, -1].max()), ms


def _robustness(run: Run, joints: tuple[JointAnalysis, ...]) -> Robustness:
    from ctc.checks.properties import sample_states

    samples = sample_states(run.robot, INERTIA_SAMPLES, seed=0)
    mu1, mu2, m_true = _inertia_bounds(run.plant.robot, samples)
    h1, h2, m_model = _inertia_bounds(run.controller.robot, samples)
    ratios = [np.linalg.solve(a, b) for a, b in zip(m_true, m_model, strict=True)]  # M⁻¹M̂, (nv, nv) each
    delta = max(float(np.linalg.norm(g - np.eye(len(g)), 2)) for g in ratios)
    gammas = np.concatenate([np.linalg.eigvals(g).real for g in ratios])  # real: M⁻¹M̂ is similar to an SPD
    lo = max(j.margins.gain_range[0] for j in joints)
    hi = min(j.margins.gain_range[1] for j in joints)
    peak = 0.0
    for j in joints:
        w = np.linspace(0.0, math.pi / j.loop.period, 4001)
        lval = response(loop_gain(j.loop), w[1:], j.loop.period)
        peak = max(peak, float(np.max(np.abs(lval / (1.0 + lval)))))
    equal = len({(j.loop.kp, j.loop.kd) for j in joints}) == 1
    return Robustness(
        (mu1, mu2),
        (h1, h2),
        (h1 / mu2, h2 / mu1),
        (float(gammas.min()), float(gammas.max())),
        (lo, hi),
        equal,
        delta,
        1.0 / peak if peak else math.inf,
    )
