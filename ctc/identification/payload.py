r"""The payload of a run: mass and centre of mass of a body added to a link, from the link's regressor columns.

The robot without the payload is known (its model, and its friction if given), so the torque it
does not explain is the payload's alone. With j the joint that carries the link,

.. math::

    \tau - \mathrm{RNEA}_0(q, \dot q, \ddot q) - F_0(\dot q) = Y_j(q, \dot q, \ddot q)\,\Delta\phi_j,

Y_j the ten regressor columns of body j and Δφ_j = [m, m c, I] of the payload about joint j's frame.
Not every entry need be identifiable from these columns (the paper's arm moves in a plane: the
payload's m·c_y and I_xx … never enter); the identifiable combinations come from the same
structural analysis as the robot's base parameters, and the mass and each component of the
centre of mass are reported when the columns determine them, NaN otherwise. The centre of mass
is given in the link's frame, as :class:`ctc.plant.payload.Payload` takes it; standard errors of
c = (m c)/m follow by first-order propagation of the fit's covariance.

From positions and torques only, the columns Y_j and the unexplained torque are low-passed alike
and decimated before the fit, as in :func:`~ctc.identification.identify.identify`
(:mod:`~ctc.identification.filtering`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ctc.exceptions import InvalidConfig
from ctc.identification.base_parameters import BaseParameters, base_from_regressor
from ctc.identification.data import DataSource, IdentificationData, as_data, recorded_plant
from ctc.identification.filtering import DEFAULT_TORQUE_TIMING
from ctc.identification.least_squares import LeastSquaresFit, fit
from ctc.plant.friction import DEFAULT_SMOOTHING, Friction, joint_vector
from ctc.plant.payload import link_names
from ctc.regressor import (
    FloatArray,
    FrictionColumns,
    Regressor,
    body_link_names,
    random_states,
)
from ctc.robot import Robot


@dataclass(frozen=True, eq=False)
class PayloadEstimate:
    """The identified payload.

    Attributes:
        link: the link it is attached to.
        mass: [kg] (NaN if not identifiable).
        mass_std: its standard error [kg].
        com: centre of mass in the link's frame [m], shape (3,); NaN where not identifiable.
        com_std: standard errors [m], shape (3,).
        base: the identifiable combinations of the payload's ten parameters.
        fit: the least-squares fit of those.
        data: the motion it was identified from, or None.
        friction: the robot's friction taken as known (F_v, F_c, ε), or None.
        level: the confidence level of :meth:`intervals`.
    """

    link: str
    mass: float
    mass_std: float
    com: FloatArray
    com_std: FloatArray
    base: BaseParameters
    fit: LeastSquaresFit
    data: IdentificationData | None = None
    friction: Friction | None = None
    level: float = 0.95

    def intervals(self) -> FloatArray:
        """The ``level`` confidence intervals of the identifiable combinations, shape (r, 2)."""
        return self.fit.intervals(self.level)

    def to_dict(self) -> dict[str, Any]:
        """Plain facts, for JSON (NaN as None)."""

        def clean(x: FloatArray) -> list[float | None]:
            return [None if np.isnan(v) else float(v) for v in np.atleast_1d(x)]

        lo_hi = self.intervals()
        return {
            "link": self.link,
            "mass_kg": clean(np.array(self.mass))[0],
            "mass_std_kg": clean(np.array(self.mass_std))[0],
            "com_m": clean(self.com),
            "com_std_m": clean(self.com_std),
            "method": self.fit.method,
            "confidence_level": self.level,
            "known_friction": None if self.friction is None else self.friction.describe(),
            "data": None if self.data is None else self.data.to_dict(),
            "parameters": [
                {"name": n, "expression": e, "value": float(v), "std_error": float(s), "interval": lo_hi_b.tolist()}
                for n, e, v, s, lo_hi_b in zip(
                    self.base.names, self.base.expressions, self.fit.values, self.fit.std_errors, lo_hi, strict=True
                )
            ],
        }


def known_friction(source: DataSource, robot: Robot, smoothing: float | None = None) -> Friction | None:
    """The friction of the robot without its payload, as ctc's plant has it: None when there is none.

    F_v and F_c are the URDF's ``<dynamics damping friction>``, each replaced by the run's
    ``[plant] viscous`` / ``coulomb`` when the source is a ctc run folder that sets them; ε is
    ``smoothing`` [rad/s], else the run's ``[plant] coulomb_smoothing``, else the plant's default 1 mm/s.

    Raises:
        InvalidConfig: a run's friction that is not a number or one per joint (the key named).
    """
    plant = recorded_plant(source)
    nv = robot.nv
    viscous = np.array(robot.model.damping, dtype=float)
    coulomb = np.array(robot.model.friction, dtype=float)
    if plant.get("viscous") is not None:
        viscous = joint_vector(plant["viscous"], nv, "plant.viscous")
    if plant.get("coulomb") is not None:
        coulomb = joint_vector(plant["coulomb"], nv, "plant.coulomb")
    if not (np.any(viscous) or np.any(coulomb)):
        return None
    eps = smoothing if smoothing is not None else plant.get("coulomb_smoothing", DEFAULT_SMOOTHING)
    return Friction(viscous, coulomb, eps)


def _carrier(robot: Robot, link: str | None) -> tuple[str, int, pin.SE3]:
    """The link, the joint carrying it (index into the bodies) and the link's placement in the joint frame."""
    model = robot.model
    if link is None:
        link = body_link_names(model)[-1]
    if not model.existBodyName(link):
        raise InvalidConfig("link", f"no link {link!r} in robot {robot.name!r}", valid=link_names(model))
    frame = model.frames[model.getBodyId(link)]
    if frame.parentJoint == 0:
        raise InvalidConfig("link", f"link {link!r} is fixed to the world: a payload on it never moves")
    return link, frame.parentJoint - 1, frame.placement


def identify_payload(
    source: DataSource,
    robot: Robot,
    link: str | None = None,
    *,
    friction: Friction | None = None,
    method: str = "ols",
    columns: Any = None,
    cutoff_hz: float | None = None,
    torque_timing: str = DEFAULT_TORQUE_TIMING,
    level: float = 0.95,
    seed: int = 0,
) -> PayloadEstimate:
    """Identify a payload on ``link`` (default the last link) from a run of the robot carrying it.

    Args:
        source: the motion with the payload (as :func:`~ctc.identification.identify.identify` takes).
        robot: the robot without the payload (its model is the known part).
        link: the link that carries the payload; default the child link of the last joint.
        friction: the plant's known friction (a :class:`ctc.plant.friction.Friction`), or None.
        method: "ols" or "wls".
        columns: CSV column mapping.
        cutoff_hz: low-pass cut-off [Hz] when derivatives are estimated.
        torque_timing: "sampled" or "held" (:func:`~ctc.identification.identify.identify`).
        level: the confidence level of the intervals.
        seed: seed of the random states of the structural analysis.

    Raises:
        InvalidConfig: an unknown link, a link fixed to the world, or an unknown torque timing.
        NotIdentifiable: the motion does not excite the identifiable payload parameters.
    """
    name, body, placement = _carrier(robot, link)
    data = as_data(source, robot, columns=columns, cutoff_hz=cutoff_hz, torque_timing=torque_timing)
    regressor = Regressor(robot, FrictionColumns())
    cols = slice(10 * body, 10 * body + 10)
    q, v, a = random_states(robot, 100, np.random.default_rng(seed))
    base = base_from_regressor(regressor.stacked(q, v, a)[:, cols], regressor.names[cols])
    known = regressor.torque(regressor.nominal(), data.q, data.v, data.a)  # (N, nv)
    if friction is not None:
        known = known + friction.force(data.v)
    y = (data.tau - known).ravel()
    w = base.reduce(regressor.stacked(data.q, data.v, data.a)[:, cols])
    w, y = data.fit_rows(w, y)  # filtered derivatives: F W, F y, every n_d-th sample
    result = fit(w, y, robot.nv, method, base.names)
    mass, mass_std, com_joint, cov = _mass_and_com(base, result)
    com, com_std = _in_link_frame(placement, com_joint, np.diag(cov))
    return PayloadEstimate(
        link=name,
        mass=mass,
        mass_std=mass_std,
        com=com,
        com_std=com_std,
        base=base,
        fit=result,
        data=data,
        friction=friction,
        level=level,
    )


def _in_link_frame(placement: pin.SE3, com: FloatArray, var: FloatArray) -> tuple[FloatArray, FloatArray]:
    """c_link = Rᵀ (c_joint − p) and its standard errors; a NaN component spreads only where R mixes it in."""
    rt = np.asarray(placement.rotation).T  # (3, 3)
    mixes = np.abs(rt) > 1e-12
    terms = np.where(mixes, rt * (com - np.asarray(placement.translation))[None, :], 0.0)
    spread = np.where(mixes, rt**2 * var[None, :], 0.0)
    return terms.sum(axis=1), np.sqrt(spread.sum(axis=1))


def _mass_and_com(base: BaseParameters, result: LeastSquaresFit) -> tuple[float, float, FloatArray, FloatArray]:
    """m, its std error, c in the joint frame (NaN where not identifiable) and cov(c) (3, 3)."""
    lead = {int(i): b for b, i in enumerate(base.independent)}

    def alone(k: int) -> int | None:
        """The base parameter that is exactly standard parameter k, if any."""
        b = lead.get(k)
        return b if b is not None and np.count_nonzero(base.combination[b]) == 1 else None

    bm = alone(0)
    if bm is None:
        return float("nan"), float("nan"), np.full(3, np.nan), np.full((3, 3), np.nan)
    m = float(result.values[bm])
    com = np.full(3, np.nan)
    var = np.full(3, np.nan)
    for axis in range(3):
        bh = alone(1 + axis)
        if bh is None:
            continue
        h = float(result.values[bh])
        com[axis] = h / m
        grad = np.zeros(len(result.values))
        grad[bh], grad[bm] = 1.0 / m, -h / m**2  # ∂c/∂h, ∂c/∂m
        var[axis] = float(grad @ result.covariance @ grad)
    return m, float(result.std_errors[bm]), com, np.diag(var)
