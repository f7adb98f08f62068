r"""Adaptive computed torque: the Slotine–Li controller, with the parameter estimates as a state of the loop.

Slotine & Li (1987), "On the adaptive control of robot manipulators", Int. J. Robotics Research 6(3).
With our errors :math:`e = q_{des} \ominus q`, :math:`\dot e = \dot q_{des} - \dot q` (their
:math:`\tilde q = -e`, so their :math:`s` is :math:`-s` here):

.. math::

    s = \dot e + \Lambda e, \qquad \dot q_r = \dot q_{des} + \Lambda e, \qquad
    \ddot q_r = \ddot q_{des} + \Lambda \dot e

    \tau = Y(q, \dot q, \dot q_r, \ddot q_r)\,\hat\Phi + K_D\, s, \qquad
    \dot{\hat\Phi} = \Gamma\, Y(q, \dot q, \dot q_r, \ddot q_r)^\top s

with :math:`Y \Phi = M(q)\ddot q_r + C(q, \dot q)\dot q_r + G(q)` the Slotine–Li regressor of the
standard inertial parameters (:func:`ctc.regressor.mixed_regressor`; the controller
model's armature is added as the known term :math:`\operatorname{diag}(a_m)\ddot q_r`).

Derivation of the signs. The plant :math:`M\ddot q + C\dot q + G = \tau` with
:math:`\ddot q = \ddot q_r - \dot s` and :math:`\dot q = \dot q_r - s` gives
:math:`M\ddot q_r + C\dot q_r + G - M\dot s - Cs = Y\hat\Phi + K_D s`, that is

.. math::

    M\dot s + (C + K_D)\, s = -Y\tilde\Phi, \qquad \tilde\Phi = \hat\Phi - \Phi.

With :math:`V = \tfrac12 s^\top M s + \tfrac12 \tilde\Phi^\top\Gamma^{-1}\tilde\Phi` and
:math:`\dot M = C + C^\top` (Pinocchio's Christoffel C),

.. math::

    \dot V = s^\top M\dot s + \tfrac12 s^\top\dot M s + \tilde\Phi^\top\Gamma^{-1}\dot{\hat\Phi}
           = -s^\top K_D s - s^\top Y\tilde\Phi + \tilde\Phi^\top Y^\top s = -s^\top K_D s \le 0,

so s is square-integrable, s → 0 and e → 0 (Barbalat), whatever the parameter error; Φ̂ tends to
the true base parameters when the motion excites them persistently.

The gains. The run's K_p, K_d mean what eqs. (5)–(7) say as far as this structure allows: with the
exact parameters and near the reference configuration q_ref at low speed (M ≈ M_0, C ≈ 0) the loop
is :math:`\dot s = -M_0^{-1}K_D s` and :math:`\dot e = -\Lambda e + s`. Per joint, with
:math:`\Lambda = \operatorname{diag}(\lambda_i)` and :math:`K_D = D^{1/2} M_0 D^{1/2}`,
:math:`D = \operatorname{diag}(\kappa_i)`, the error obeys (exactly for a uniform κ)

.. math::

    \ddot e + (\lambda + \kappa)\,\dot e + \lambda\kappa\, e = 0
    \quad = \quad \ddot e + K_d \dot e + K_p e = 0 \quad \text{(eq. 5)}

when λ, κ are the roots of :math:`x^2 - K_d x + K_p`: the slow one is Λ, the fast one κ (both
real when ζ ≥ 1). An underdamped pair (ζ < 1, complex roots) cannot be built from two first-order
loops: then λ = κ = ω_n = √K_p (critical damping at the same ω_n; the paper's K_p = 40,
K_d = 12.6, ζ = 0.996, becomes K_d = 12.65). :attr:`AdaptiveComputedTorque.effective_gains` holds
the K_p, K_d obtained.

The adaptation gain. With Φ̃ slow, :math:`s \approx -K_D^{-1}Y\tilde\Phi` and
:math:`\dot{\tilde\Phi} \approx -\Gamma\,\overline{Y^\top K_D^{-1} Y}\,\tilde\Phi`. By default Γ is a
scaled identity per body and parameter group (mass, first moments, inertias), each scaled so that
the group's fastest mode adapts at the rate γ [1/s] on seeded random states (:func:`default_gamma`):
masses, first moments and inertias then adapt at comparable rates, although gravity makes the
first moments' columns of Y far larger than the inertias'. The default γ = min κ / 4 keeps a mode
from oscillating against s (the pair :math:`x^2 + \kappa x + \kappa\gamma` has real roots for
γ ≤ κ/4).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.controller.base import Controller, is_builtin
from ctc.engines.contract import Adaptation, KernelLaw
from ctc.exceptions import InvalidConfig, InvalidGain
from ctc.gains import DiagonalGains, Gains
from ctc.joints import has_mimic_joints
from ctc.names import FrictionCompensation
from ctc.plant.friction import Friction
from ctc.plant.perturb import dynamic_parameters as parameters_of
from ctc.plant.perturb import pseudo_inertia
from ctc.regressor import (
    FloatArray,
    inertial_names,
    inertial_parameters,
    joint_torque_regressor,
    mixed_regressor,
    random_states,
)
from ctc.robot import Robot

if TYPE_CHECKING:
    from ctc.record.result import SimulationResult

__all__ = ["AdaptiveComputedTorque", "default_gamma", "project_consistent", "sliding_gains"]

#: Seeded random states on which the default Γ is normalised.
GAMMA_SAMPLES = 32
#: The parameter groups of a body (indices into its ten parameters): mass, first moments, inertias.
PARAMETER_GROUPS = ((0,), (1, 2, 3), (4, 5, 6, 7, 8, 9))
#: A group whose largest eigenvalue is below this fraction of the whole's never enters the torques.
GROUP_RTOL = 1e-12


def sliding_gains(gains: Gains, m0: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(Λ [1/s], K_D [N m s/rad], κ [1/s]) of the run's diagonal gains (module docstring), shapes (nv, nv), (nv,).

    Args:
        gains: K_p [1/s²], K_d [1/s], diagonal.
        m0: M_0 = M(q_ref) [kg m²], shape (nv, nv), symmetric positive definite.

    Raises:
        InvalidGain: gains that are not diagonal (give ``lambda_`` and ``damping`` instead).
    """
    for name in ("kp", "kd"):
        k = getattr(gains, name)
        if np.count_nonzero(k - np.diag(np.diag(k))):
            raise InvalidGain(
                name, k.tolist(), "adaptive control derives Λ and K_D per joint from diagonal gains; give lambda_ "
                "and damping for coupled gains"
            )  # fmt: skip
    kp, kd = np.diag(gains.kp), np.diag(gains.kd)
    disc = kd * kd - 4.0 * kp
    root = np.sqrt(np.maximum(disc, 0.0))
    lam = np.where(disc >= 0, 2.0 * kp / (kd + root), np.sqrt(kp))  # the slow root kp / (fast root), or ω_n
    kappa = np.where(disc >= 0, 0.5 * (kd + root), np.sqrt(kp))
    half = np.sqrt(kappa)
    return np.diag(lam), half[:, None] * m0 * half[None, :], kappa


def default_gamma(robot: Robot, damping: FloatArray, rate: float, samples: int = GAMMA_SAMPLES) -> FloatArray:
    r"""Γ, shape (p, p): a scaled identity per body and parameter group, each group's fastest mode at ``rate``.

    .. math::

        \Gamma_{b,g} = \frac{\gamma}{\lambda_{max}(C_{b,g})}\,\mathbb 1, \qquad
        C = \overline{Y^\top K_D^{-1} Y}

    over seeded random states (module docstring); g: the mass, the three first moments, the six inertias
    of body b. A group that never enters the torques (C_{b,g} = 0, e.g. link 1's mass on a fixed axis)
    never moves: it gets γ over the largest eigenvalue of C.

    Args:
        robot: the controller's robot (its limits bound the random positions).
        damping: K_D [N m s/rad], shape (nv, nv).
        rate: γ [1/s] > 0.
        samples: seeded random states (standard normal velocities and accelerations).

    Raises:
        InvalidConfig: a regressor that is zero on every sampled state.
    """
    model, data = robot.model, robot.model.createData()
    p = 10 * (model.njoints - 1)
    q, v, a = random_states(robot, samples, np.random.default_rng(0))
    info = np.zeros((p, p))
    for k in range(samples):
        y = joint_torque_regressor(model, data, q[k], v[k], a[k])  # (nv, p)
        info += y.T @ np.linalg.solve(damping, y)
    info /= samples
    largest = float(np.linalg.eigvalsh(info)[-1])
    if not (math.isfinite(largest) and largest > 0):
        raise InvalidConfig("controller.gamma", "the regressor is zero on every sampled state: give gamma")
    diagonal = np.empty(p)
    for b in range(0, p, 10):
        for group in PARAMETER_GROUPS:
            idx = [b + i for i in group]
            c = float(np.linalg.eigvalsh(info[np.ix_(idx, idx)])[-1])
            diagonal[idx] = rate / (c if c > GROUP_RTOL * largest else largest)
    return np.diag(diagonal)


def project_consistent(phi: FloatArray) -> FloatArray:
    r"""Φ (p,) with each body's pseudo-inertia J projected onto the PSD cone (negative eigenvalues set to 0).

    .. math::

        J = \begin{bmatrix} \tfrac12\operatorname{tr}(I)\mathbb 1 - I & h \\ h^\top & m \end{bmatrix}
        \ \to\ V \max(\Lambda_J, 0) V^\top

    (Wensing, Kim & Slotine 2017: J ⪰ 0 is physical consistency). Bodies whose J is PSD are left
    untouched, to the bit. The compiled kernel does the same (``_kernel.cpp``, ``project``).
    """
    out = phi.copy()
    for b in range(phi.size // 10):
        j = pseudo_inertia(phi[10 * b : 10 * b + 10])
        eig, vec = np.linalg.eigh(j)
        if eig[0] < 0.0:
            out[10 * b : 10 * b + 10] = parameters_of((vec * np.maximum(eig, 0.0)) @ vec.T)
    return out


def _matrix(name: str, value: ArrayLike, n: int, unit: str) -> FloatArray:
    """A scalar, a (n,) diagonal or a (n, n) symmetric positive definite matrix, checked."""
    arr = np.array(value, dtype=float)
    if arr.ndim == 0 or arr.shape == (n,):
        arr = np.diag(np.broadcast_to(arr, (n,)))
    if arr.shape != (n, n):
        raise InvalidGain(name, value, f"expected a number, shape ({n},) or ({n}, {n}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidGain(name, value, "expected finite numbers")
    if float(np.max(np.abs(arr - arr.T))) > 1e-12 * float(np.max(np.abs(arr))):
        raise InvalidGain(name, value, "expected a symmetric matrix")
    least = float(np.linalg.eigvalsh(arr)[0])
    if least <= 0:
        raise InvalidGain(
            name, value, f"expected a positive definite matrix [{unit}], got smallest eigenvalue {least:.6g}"
        )
    return arr


def _derived(derived: tuple[FloatArray, FloatArray, FloatArray] | None, index: int) -> FloatArray:
    assert derived is not None  # computed when Λ or K_D is not given
    return derived[index]


class AdaptiveComputedTorque(Controller, builtin=True):
    r"""Adaptive computed torque (Slotine & Li 1987): the law of the module docstring, Φ̂ a state of the loop.

    .. math::

        \tau = Y(q, \dot q, \dot q_r, \ddot q_r)\,\hat\Phi + \operatorname{diag}(a_m)\,\ddot q_r + K_D s
        + \hat F, \qquad \dot{\hat\Phi} = \Gamma Y^\top s

    Both engines carry Φ̂ (p = 10 per body, Pinocchio's order, see
    :mod:`ctc.regressor`) and record it (``result.phi``). :meth:`torque` is the law at
    the initial estimates Φ̂(0) (a one-call step has no state); :meth:`adaptive_torque` takes Φ̂ and
    returns its rate too.

    Args:
        robot: the controller's own robot model (its inertias are the default Φ̂(0)); no mimic joints.
        gains: K_p [1/s²], K_d [1/s] of eq. (4), diagonal: Λ and K_D follow (module docstring).
        lambda_: Λ [1/s] in place of the derived one: a number, (nv,) or SPD (nv, nv).
        damping: K_D [N m s/rad] in place of the derived one: a number, (nv,) or SPD (nv, nv).
        gamma: Γ itself, (p,) (diagonal) or SPD (p, p), in the units of Φ_i Φ_j / (N m rad).
        adaptation_rate: γ [1/s] of the default Γ (default min κ / 4); only without ``gamma``.
        phi0: Φ̂(0), shape (p,) (default: the controller model's inertial parameters).
        project: keep Φ̂ physically consistent (:func:`project_consistent` at every control instant).
        friction_compensation: "model" (default), "desired" or "none": the model's known friction F̂
            (not adapted).
        friction: the model's friction F̂ (default: the URDF's).

    Raises:
        InvalidConfig: a model with mimic joints (Pinocchio's joint torque regressor refuses them).
        InvalidGain: coupled gains without ``lambda_`` and ``damping``, or a gain of the wrong shape, not
            symmetric positive definite or not finite.
    """

    kind = "adaptive"
    model_terms: tuple[str, ...] = ("Y(q, v, v_r, a_r) phi_hat",)

    def __init__(
        self,
        robot: Robot,
        gains: Gains | DiagonalGains,
        *,
        lambda_: ArrayLike | None = None,
        damping: ArrayLike | None = None,
        gamma: ArrayLike | None = None,
        adaptation_rate: float | None = None,
        phi0: ArrayLike | None = None,
        project: bool = False,
        friction_compensation: FrictionCompensation | None = None,
        friction: Friction | None = None,
        copy_model: bool = True,
    ) -> None:
        if has_mimic_joints(robot.model):
            raise InvalidConfig(
                "controller.kind",
                f"adaptive control needs Pinocchio's joint torque regressor, which refuses the mimic joints of robot "
                f"{robot.name!r} ({', '.join(robot.mimic_joints)}): lock them or load the robot without mimic",
            )
        super().__init__(
            robot, gains, friction_compensation=friction_compensation, friction=friction, copy_model=copy_model
        )
        robot, gains = self.robot, self.gains
        given = {"lambda_": lambda_, "damping": damping, "gamma": gamma, "adaptation_rate": adaptation_rate}
        given |= {"phi0": phi0, "project": project or None}
        #: The options given beyond the gains (a run spec has no key for them).
        self.options = {k: v for k, v in given.items() if v is not None}
        nv, p = robot.nv, 10 * (robot.model.njoints - 1)
        m0 = pin.crba(self._model, self._data, robot.q_ref)  # (nv, nv)
        self.m0 = np.triu(m0) + np.triu(m0, 1).T
        derived = sliding_gains(gains, self.m0) if lambda_ is None or damping is None else None
        self.lambda_ = _matrix("lambda_", lambda_, nv, "1/s") if lambda_ is not None else _derived(derived, 0)
        self.damping = _matrix("damping", damping, nv, "N m s/rad") if damping is not None else _derived(derived, 1)
        self.phi0 = inertial_parameters(self._model) if phi0 is None else np.array(phi0, dtype=float)
        if self.phi0.shape != (p,) or not np.all(np.isfinite(self.phi0)):
            raise InvalidGain("phi0", phi0, f"expected {p} finite numbers (10 per body), got shape {self.phi0.shape}")
        if gamma is not None:
            if adaptation_rate is not None:
                raise InvalidConfig("controller.adaptation_rate", "give gamma or adaptation_rate, not both")
            self.gamma = _matrix("gamma", gamma, p, "parameter units² / (N m rad)")
        else:
            rate = float(np.min(self.kappa)) / 4.0 if adaptation_rate is None else adaptation_rate
            if isinstance(rate, bool) or not (isinstance(rate, int | float) and math.isfinite(rate) and rate > 0):
                raise InvalidGain("adaptation_rate", adaptation_rate, "expected a rate > 0 [1/s]")
            self.gamma = default_gamma(robot, self.damping, float(rate))
        self.project_estimates = bool(project)
        self.parameter_names = inertial_names(self._model)
        self._armature = np.array(self._model.armature, dtype=float)  # (nv,)
        self._adaptation = Adaptation(self.lambda_, self.damping, self.gamma, self.phi0, self.project_estimates)

    @property
    def kappa(self) -> FloatArray:
        """κ_i = K_D,ii / M_0,ii [1/s], shape (nv,): the rate of s per joint (exact for the derived K_D)."""
        return np.diag(self.damping) / np.diag(self.m0)

    @property
    def effective_gains(self) -> Gains:
        """K_p = λκ, K_d = λ + κ per joint (diagonals of Λ and κ): the eq. (5) gains of this law near q_ref."""
        lam, kappa = np.diag(self.lambda_), self.kappa
        return Gains.from_values(lam * kappa, lam + kappa, self.robot.nv)

    def adaptation(self) -> Adaptation:
        """Λ, K_D, Γ, Φ̂(0) and the projection flag, as both engines run them."""
        return self._adaptation

    def kernel_law(self) -> KernelLaw | None:
        """The compiled law: kind "adaptive", the controller model, its gains, M_0 and the adaptation."""
        if not is_builtin(self):
            return None
        return KernelLaw(
            "adaptive", self._model, self._kp, self._kd, self.m0,
            self.friction_compensation if self._compensates else "none", self.friction, self._adaptation,
        )  # fmt: skip

    def reference(
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""(s, q̇_r, q̈_r): the sliding variable [rad/s] and the reference velocity and acceleration, each (nv,).

        .. math:: s = \dot e + \Lambda e,\quad \dot q_r = \dot q_{des} + \Lambda e,\quad
            \ddot q_r = \ddot q_{des} + \Lambda \dot e
        """
        e, e_dot = self.errors(q, v, q_des, v_des)
        lam_e = self.lambda_ @ e  # (nv,)
        return e_dot + lam_e, v_des + lam_e, a_des + self.lambda_ @ e_dot

    def regressor(self, q: np.ndarray, v: np.ndarray, v_r: np.ndarray, a_r: np.ndarray) -> np.ndarray:
        """Y(q, q̇, q̇_r, q̈_r), shape (nv, p): Y Φ = M q̈_r + C(q, q̇) q̇_r + G (armature apart)."""
        return mixed_regressor(self._model, self._data, q, v, v_r, a_r)

    def adaptive_torque(
        self,
        q: np.ndarray,
        v: np.ndarray,
        q_des: np.ndarray,
        v_des: np.ndarray,
        a_des: np.ndarray,
        phi: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(τ [N m] (nv,), Φ̂̇ (p,)) at the measured state (q, v), the desired motion and the estimates Φ̂ (p,)."""
        s, v_r, a_r = self.reference(q, v, q_des, v_des, a_des)
        y = self.regressor(q, v, v_r, a_r)  # (nv, p)
        tau = y @ phi + self._armature * a_r + self.damping @ s
        return self._with_compensation(tau, v, v_des), self.gamma @ (y.T @ s)

    def torque(  # noqa: D102 - documented on the base
        self, q: np.ndarray, v: np.ndarray, q_des: np.ndarray, v_des: np.ndarray, a_des: np.ndarray
    ) -> np.ndarray:
        return self.adaptive_torque(q, v, q_des, v_des, a_des, self.phi0)[0]

    def project(self, phi: np.ndarray) -> np.ndarray:
        """Φ̂ made physically consistent (:func:`project_consistent`), whatever ``project`` says."""
        return project_consistent(phi)

    def lyapunov(self, result: SimulationResult, plant: Robot | pin.Model, phi: ArrayLike) -> np.ndarray:
        r"""V = ½ sᵀ M(q) s + ½ Φ̃ᵀ Γ⁻¹ Φ̃ along a record [J], shape (rows,), Φ̃ = Φ̂ − Φ.

        Args:
            result: a run of this controller (its ``phi`` recorded).
            plant: the plant's model (M(q) of the true robot, armature included).
            phi: the plant's true parameters Φ, shape (p,).
        """
        if result.phi is None:
            raise InvalidConfig("result.phi", "the record holds no parameter estimates (not an adaptive run)")
        model = plant if isinstance(plant, pin.Model) else plant.model
        data = model.createData()
        s = result.e_dot + result.e @ self.lambda_.T  # (rows, nv)
        err = result.phi - np.asarray(phi, dtype=float)  # (rows, p)
        kinetic = np.array([si @ pin.crba(model, data, qi) @ si for qi, si in zip(result.q, s, strict=True)])
        return 0.5 * kinetic + 0.5 * np.einsum("ij,ij->i", err, np.linalg.solve(self.gamma, err.T).T)

    def describe(self) -> dict[str, Any]:
        """The base facts, with Λ, K_D, the effective gains, the adaptation rate scale and the projection."""
        out = super().describe()
        out.update(
            lambda_=np.diag(self.lambda_).tolist(),
            damping=self.damping.tolist(),
            effective_gains=self.effective_gains.as_dict(),
            parameters=len(self.parameter_names),
            project=self.project_estimates,
        )
        return out
