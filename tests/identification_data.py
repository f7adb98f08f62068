"""Known-answer motions for the identification tests: exact torques of a known robot on known motions.

``from identification_data import exact_data`` works from any test module (pytest puts the tests
folder on the path, as for ``strategies``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ctc.identification.data import IdentificationData, to_configurations
from ctc.robot import Robot
from ctc.trajectories.fourier import Fourier


def multisine(nv: int, seed: int, amplitude: float = 0.6, period: float = 10.0, harmonics: int = 5) -> Fourier:
    """A seeded Fourier motion of nv joints (random coefficients decaying as 1/l, no rest condition)."""
    rng = np.random.default_rng(seed)
    scale = amplitude / np.arange(1, harmonics + 1)[:, None]
    return Fourier(
        period,
        scale * rng.uniform(-1, 1, (harmonics, nv)),
        scale * rng.uniform(-1, 1, (harmonics, nv)),
        rng.uniform(-0.3, 0.3, nv),
    )


def rigid_torques(robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, model: pin.Model | None = None):
    """RNEA torques (N, nv) [N m] of ``model`` (default the robot's) at the states."""
    model = robot.model if model is None else model
    data = model.createData()
    return np.array([pin.rnea(model, data, q[k], v[k], a[k]) for k in range(len(q))]).reshape(len(q), robot.nv)


def exact_data(
    robot: Robot,
    seed: int = 1,
    *,
    duration: float = 10.0,
    dt: float = 0.01,
    friction=None,
    model: pin.Model | None = None,
    noise: float | np.ndarray = 0.0,
    noise_seed: int = 0,
) -> IdentificationData:
    """Samples of a seeded multisine with τ = RNEA(q, v, a) + F(v) + noise (σ [N m] per joint).

    Args:
        robot: the robot (kinematics; and the inertias unless ``model`` is given).
        seed: seed of the motion.
        duration: [s].
        dt: sampling step [s].
        friction: a ``ctc.plant.friction.Friction`` added to the torques, or None.
        model: the plant's model (e.g. with a payload), default the robot's.
        noise: standard deviation of white Gaussian torque noise [N m], scalar or (nv,).
        noise_seed: seed of the noise.
    """
    t = np.arange(0.0, duration, dt)
    s = multisine(robot.nv, seed).sample(t)
    q = to_configurations(robot, s.q)
    tau = rigid_torques(robot, q, s.v, s.a, model)
    if friction is not None:
        tau = tau + friction.force(s.v)
    if np.any(np.asarray(noise) > 0):
        tau = tau + np.asarray(noise) * np.random.default_rng(noise_seed).standard_normal(tau.shape)
    return IdentificationData.from_arrays(robot, q, s.v, s.a, tau, t=t, source=f"multisine seed {seed}")


def plant_acceleration(robot: Robot, result) -> np.ndarray:
    """a_k = ABA(q_k, v_k, τ_k) of a closed-loop record (N, nv): the plant's acceleration at each row."""
    data = robot.model.createData()
    return np.array(
        [pin.aba(robot.model, data, q, v, tau) for q, v, tau in zip(result.q, result.v, result.tau, strict=True)]
    ).reshape(len(result.t), robot.nv)


def positions_and_torques(data: IdentificationData) -> dict[str, np.ndarray]:
    """The log a robot without velocity or acceleration sensors gives: t [s], q [rad], τ [N m] only."""
    return {"t": data.t, "q": data.q, "tau": data.tau}


def true_base(ident, friction=None) -> np.ndarray:
    """K Φ_true (r,) of an identification: the URDF's inertias, and ``friction``'s F_v, F_c in its columns."""
    reg = ident.regressor
    phi = reg.nominal().copy()
    nv = ident.robot.nv
    for b, kind in enumerate(reg.friction.kinds):
        value = {"viscous": friction.viscous, "coulomb": friction.coulomb}.get(kind, np.zeros(nv))
        phi[reg.n_inertial + b * nv : reg.n_inertial + (b + 1) * nv] = value
    return ident.base.of(phi)


def relative_errors(values: np.ndarray, true: np.ndarray) -> np.ndarray:
    """|value − true| / |true| per parameter (over ‖true‖ where the true value is 0)."""
    scale = np.where(true != 0, np.abs(true), np.linalg.norm(true))
    return np.abs(values - true) / scale


def computed_torque_log(robot: Robot, dt: float, *, sampled: bool, duration: float = 10.0, seed: int = 3):
    """A closed-loop run (computed torque, paper gains) of a multisine at step dt [s], as t, q, τ only.

    ``sampled=True``: the controller holds each τ_k over [t_k, t_k + dt) (zero-order hold, the log's
    torque is "held"); False: continuous control (τ_k is the torque at t_k, "sampled").
    """
    from ctc.controller import ComputedTorque
    from ctc.gains import Gains
    from ctc.simulation import simulate

    controller = ComputedTorque(robot.copy(), Gains.from_values(40.0, 12.6, robot.nv))
    motion = multisine(robot.nv, seed, amplitude=0.4)
    result = simulate(robot, controller, motion, duration=duration, dt=dt, control_period=dt if sampled else None)
    return {"t": result.t, "q": result.q, "tau": result.tau}
