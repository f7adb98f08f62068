r"""``identify``: the base parameters of a robot from one recorded motion, and what follows from them.

The pipeline (eq. 1.a, τ = Y(q, q̇, q̈) Φ):

1. data: a run folder, any CSV, a :class:`~ctc.record.result.SimulationResult` or arrays
   (:mod:`ctc.identification.data`; velocities and accelerations filtered from positions when missing);
2. the stacked regressor, Pinocchio's ``computeJointTorqueRegressor`` plus optional friction columns
   (:mod:`~ctc.regressor`), reduced to the base parameters
   (:mod:`~ctc.identification.base_parameters`); when the derivatives were filtered, every column of
   it and the torques pass through the same low-pass and every n_d-th row is kept (parallel
   filtering and decimation, :mod:`~ctc.identification.filtering`);
3. OLS or per-joint WLS with standard errors and intervals (:mod:`~ctc.identification.least_squares`);
4. optionally a physically consistent fit of all standard parameters
   (:mod:`~ctc.identification.consistent`), which gives a model and a URDF.

The model's ``armature`` term (in ``rnea``, not in Y) is subtracted from the torques as known.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig
from ctc.identification.base_parameters import BaseParameters, base_parameters
from ctc.identification.consistent import DEFAULT_REGULARIZATION, ConsistentFit, fit_consistent
from ctc.identification.data import DataSource, IdentificationData, as_data, recorded_smoothing
from ctc.identification.filtering import DEFAULT_TORQUE_TIMING
from ctc.identification.least_squares import METHODS, LeastSquaresFit, fit
from ctc.regressor import DEFAULT_COULOMB_SMOOTHING, FloatArray, FrictionColumns, Regressor
from ctc.robot import Robot


@dataclass(frozen=True, eq=False)
class Validation:
    """Torque prediction on a motion not used for fitting.

    Attributes:
        source: where the motion came from.
        times: its sample times [s], shape (N,).
        measured: its torques [N m], shape (N, nv).
        predicted: the identified model's torques [N m], shape (N, nv).
        rms: RMS of the prediction error per joint [N m], shape (nv,).
        rms_total: RMS over all joints [N m].
        relative_rms: ‖τ_pred − τ‖ / ‖τ‖ (dimensionless).
    """

    source: str
    times: FloatArray
    measured: FloatArray
    predicted: FloatArray
    rms: FloatArray
    rms_total: float
    relative_rms: float

    def to_dict(self) -> dict[str, Any]:
        """The figures, for JSON."""
        return {
            "source": self.source,
            "samples": len(self.measured),
            "rms_nm": self.rms.tolist(),
            "rms_total_nm": self.rms_total,
            "relative_rms": self.relative_rms,
            "max_abs_error_nm": np.max(np.abs(self.predicted - self.measured), axis=0).tolist(),
        }


@dataclass(frozen=True, eq=False)
class Identification:
    """The identified base parameters of a robot, their uncertainty, and the consistent model.

    Attributes:
        robot: the robot whose kinematics were used (its inertias are the nominal values).
        regressor: the regressor (with its friction columns).
        base: the base-parameter map Φ_b = K Φ with names and expressions.
        fit: the least-squares fit of Φ_b.
        nominal: the base parameters of the robot as loaded (URDF), shape (r,).
        data: the motion it was fitted on.
        consistent: the physically consistent fit of all standard parameters, or None.
        level: the confidence level of :attr:`intervals`.
    """

    robot: Robot
    regressor: Regressor
    base: BaseParameters
    fit: LeastSquaresFit
    nominal: FloatArray
    data: IdentificationData
    consistent: ConsistentFit | None = None
    level: float = 0.95

    @property
    def names(self) -> list[str]:
        """Base parameter names (lead standard parameter, ``R`` when grouped), length r."""
        return self.base.names

    @property
    def base_map(self) -> FloatArray:
        """K, shape (r, p): Φ_b = K Φ for the standard parameters Φ in ``regressor.names`` order."""
        return self.base.combination

    @property
    def expressions(self) -> list[str]:
        """Each base parameter as its combination of standard parameters."""
        return self.base.expressions

    @property
    def values(self) -> FloatArray:
        """Identified Φ̂_b, shape (r,) [SI: kg, kg m, kg m², N m s/rad, N m]."""
        return self.fit.values

    @property
    def std_errors(self) -> FloatArray:
        """Standard errors of Φ̂_b, shape (r,)."""
        return self.fit.std_errors

    @property
    def intervals(self) -> FloatArray:
        """The ``level`` confidence intervals, shape (r, 2)."""
        return self.fit.intervals(self.level)

    @property
    def rank(self) -> int:
        """Numeric rank of the data's stacked base regressor (= r when the motion excites every parameter)."""
        return self.fit.rank

    @property
    def cond(self) -> float:
        """The condition number (2-norm) of the data's stacked base regressor W."""
        return self.fit.cond

    @property
    def relative_errors(self) -> FloatArray:
        """|Φ̂_b − Φ_b,nominal| / |Φ_b,nominal|, shape (r,); NaN where the nominal value is 0."""
        nominal = np.abs(self.nominal)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(nominal > 0, np.abs(self.values - self.nominal) / nominal, np.nan)

    def predict(self, q: ArrayLike, v: ArrayLike, a: ArrayLike, *, consistent: bool = False) -> FloatArray:
        """Joint torques τ = Y_b(q, v, a) Φ̂_b (+ armature·a) [N m], shape (N, nv), or (nv,) for one state.

        Args:
            q: configurations [rad], shape (N, nq) or (nq,).
            v: velocities [rad/s], shape (N, nv) or (nv,).
            a: accelerations [rad/s²], shape (N, nv) or (nv,).
            consistent: use the base parameters of the consistent fit instead of the least-squares ones.
        """
        single = np.ndim(v) == 1
        values = self._consistent().base if consistent else self.values
        w = self.base.reduce(self.regressor.stacked(q, v, a))
        a_rows = np.atleast_2d(np.asarray(a, dtype=float))
        tau = (w @ values).reshape(len(a_rows), self.robot.nv) + self.regressor.known_torque(a_rows)
        return tau[0] if single else tau

    def validate(self, data: IdentificationData, *, consistent: bool = False) -> Validation:
        """Torque prediction on another motion (:class:`Validation`), against its measured (not low-passed) torques."""
        predicted = self.predict(data.q, data.v, data.a, consistent=consistent)
        err = predicted - data.tau
        return Validation(
            source=data.source,
            times=data.t,
            measured=data.tau,
            predicted=predicted,
            rms=np.sqrt(np.mean(err**2, axis=0)),
            rms_total=float(np.sqrt(np.mean(err**2))),
            relative_rms=float(np.linalg.norm(err)) / max(float(np.linalg.norm(data.tau)), 1e-300),
        )

    def standard_parameters(self) -> FloatArray:
        """A full standard Φ (p,) that gives the identified base parameters.

        The consistent fit's when there is one; else the nominal Φ₀ moved by the minimum-norm
        correction Φ₀ + K⁺(Φ̂_b − K Φ₀) (exact dynamics, but possibly not physically consistent).
        """
        if self.consistent is not None:
            return self.consistent.standard
        phi0 = self.regressor.nominal()
        k = self.base.combination
        return phi0 + np.linalg.pinv(k) @ (self.values - k @ phi0)

    def model(self) -> pin.Model:
        """A copy of the robot's model with the identified inertias (and friction as damping/friction)."""
        phi = self.standard_parameters()
        model = self.robot.model.copy()
        for b in range(self.regressor.n_inertial // 10):
            model.inertias[b + 1] = pin.Inertia.FromDynamicParameters(phi[10 * b : 10 * b + 10])
        viscous, coulomb, _ = self.friction_coefficients()
        model.damping = viscous
        model.friction = coulomb
        return model

    def identified_robot(self) -> Robot:
        """The robot with :meth:`model`: give it to a controller (``ComputedTorque(ident.identified_robot(), ...)``)."""
        return dataclasses.replace(self.robot, model=self.model())

    def friction_coefficients(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Identified (f_v [N m s/rad], f_c [N m], f_0 [N m]), each (nv,); zeros for columns not identified."""
        phi = self.standard_parameters()[self.regressor.n_inertial :]
        nv = self.robot.nv
        out = {kind: np.zeros(nv) for kind in ("viscous", "coulomb", "offset")}
        for b, kind in enumerate(self.regressor.friction.kinds):
            out[kind] = phi[b * nv : (b + 1) * nv].copy()
        return out["viscous"], out["coulomb"], out["offset"]

    def to_urdf(self, path: str | os.PathLike) -> Path:
        """Write the consistent fit into a copy of the robot's URDF (``<inertial>``, ``<dynamics>``).

        Raises:
            InvalidConfig: there is no consistent fit (identify with ``consistent=True``).
            RobotFileError: the robot has no URDF file.
        """
        from ctc.identification.urdf_export import write_urdf

        cons = self._consistent()
        viscous, coulomb, _ = self.friction_coefficients()
        has = self.regressor.friction.kinds
        return write_urdf(
            self.robot,
            cons.free,
            path,
            viscous=viscous if "viscous" in has else None,
            coulomb=coulomb if "coulomb" in has else None,
        )

    def _consistent(self) -> ConsistentFit:
        if self.consistent is None:
            raise InvalidConfig("consistent", "this identification has no physically consistent fit (consistent=True)")
        return self.consistent

    def to_dict(self) -> dict[str, Any]:
        """Everything of ``identified.json``: names, values, std errors, intervals, nominal values and errors."""
        lo_hi = self.intervals
        rel = self.relative_errors
        params = []
        for b, name in enumerate(self.names):
            params.append(
                {
                    "name": name,
                    "expression": self.expressions[b],
                    "value": float(self.values[b]),
                    "std_error": float(self.std_errors[b]),
                    "interval": [float(lo_hi[b, 0]), float(lo_hi[b, 1])],
                    "nominal": float(self.nominal[b]),
                    "relative_error": None if np.isnan(rel[b]) else float(rel[b]),
                    "consistent_value": None if self.consistent is None else float(self.consistent.base[b]),
                }
            )
        return {
            "robot": self.robot.name,
            "robot_source": self.robot.source,
            "data": self.data.to_dict(),
            "method": self.fit.method,
            "friction": list(self.regressor.friction.kinds),
            "coulomb_smoothing": self.regressor.friction.smoothing,
            "standard_parameters": len(self.regressor.names),
            "base_parameters": self.base.size,
            "rank": self.rank,
            "cond": self.cond,
            "confidence_level": self.level,
            "noise_std_nm": self.fit.noise_std.tolist(),
            "rms_residual_nm": self.fit.rms_residual().tolist(),
            "parameters": params,
            "unidentifiable": self.base.unidentifiable,
            "consistent": None if self.consistent is None else self._consistent_dict(),
        }

    def _consistent_dict(self) -> dict[str, Any]:
        cons = self._consistent()
        viscous, coulomb, offset = self.friction_coefficients()
        bodies = {}
        links = self.regressor.names[: self.regressor.n_inertial : 10]
        for b, inertia in enumerate(cons.inertias()):
            bodies[links[b].removeprefix("m_")] = {
                "mass_kg": float(inertia.mass),
                "com_m": np.asarray(inertia.lever).tolist(),
                "inertia_about_com_kg_m2": np.asarray(inertia.inertia).tolist(),
            }
        return {
            "misfit_std_errors": cons.misfit,
            "success": cons.success,
            "bodies": bodies,
            "viscous": viscous.tolist(),
            "coulomb": coulomb.tolist(),
            "offset": offset.tolist(),
        }


def identify(
    source: DataSource,
    robot: Robot,
    *,
    friction: Sequence[str] | str = (),
    coulomb_smoothing: float | None = None,
    method: str = "ols",
    consistent: bool = True,
    columns: Mapping[str, str] | None = None,
    cutoff_hz: float | None = None,
    torque_timing: str = DEFAULT_TORQUE_TIMING,
    level: float = 0.95,
    regularization: float = DEFAULT_REGULARIZATION,
    seed: int = 0,
) -> Identification:
    """Identify the base parameters of ``robot`` from one motion.

    Args:
        source: the motion: a run folder or CSV path, a ``SimulationResult``, arrays
            ``{"q", "v", "a", "tau"[, "t"]}`` or ``([t,] q, v, a, tau)``, or :class:`IdentificationData`.
        robot: the robot (kinematics, gravity; its inertias are the nominal values).
        friction: friction columns, any of "viscous", "coulomb", "offset" (or "viscous,coulomb").
        coulomb_smoothing: ε [rad/s] of the Coulomb column tanh(q̇/ε), 0 for sign(q̇); default
            the run's ``[plant] coulomb_smoothing``, else 1e-3 (the plant's default).
        method: "ols" or "wls" (per-joint noise weights).
        consistent: also fit the physically consistent standard parameters (model, URDF).
        columns: CSV column mapping (see :mod:`ctc.identification.data`).
        cutoff_hz: low-pass cut-off [Hz] when derivatives are estimated; default chosen from the
            data's bandwidth (10× the motion's, at most 0.4 f_s).
        torque_timing: when a torque sample acts. "sampled" (default): τ_k at t_k, as the positions
            (torque sensors, currents, ctc's continuous-control records); no shift is made unless
            asked, since a wrong half-step shift costs as much as a missing one. "held": τ_k applied
            over [t_k, t_{k+1}), as a sampled controller logs its commands; the torques are delayed
            half a step, (τ_{k−1} + τ_k)/2, when the accelerations are estimated (with recorded
            accelerations no shift is made, and a warning says so).
        level: confidence level of the intervals.
        regularization: λ of the consistent fit's pull towards the nominal parameters.
        seed: seed of the random states that find the base parameters.

    Raises:
        InvalidData: unreadable data or missing columns (named).
        InvalidConfig: unknown friction column, method or torque timing.
        NotIdentifiable: the motion does not excite every base parameter.
    """
    if method not in METHODS:
        raise InvalidConfig("method", f"unknown least-squares method {method!r}", valid=METHODS)
    data = as_data(source, robot, columns=columns, cutoff_hz=cutoff_hz, torque_timing=torque_timing)
    kinds = FrictionColumns.parse(friction).kinds if isinstance(friction, str) else tuple(friction)
    eps = coulomb_smoothing if coulomb_smoothing is not None else recorded_smoothing(source)
    regressor = Regressor(robot, FrictionColumns(kinds, DEFAULT_COULOMB_SMOOTHING if eps is None else eps))
    base = base_parameters(regressor, seed=seed)
    w = base.reduce(regressor.stacked(data.q, data.v, data.a))  # (N·nv, r)
    y = (data.tau - regressor.known_torque(data.a)).ravel()  # (N·nv,)
    w, y = data.fit_rows(w, y)  # filtered derivatives: F W, F y, every n_d-th sample
    result = fit(w, y, robot.nv, method, base.names)
    nominal = base.of(regressor.nominal())
    cons = None
    if consistent:
        from ctc.identification.urdf_export import locked_parts

        weights = np.tile(1.0 / result.noise_std, len(y) // robot.nv) if method == "wls" else np.ones_like(y)
        y_rms = float(np.sqrt(np.mean((y * weights) ** 2)))
        cons = fit_consistent(regressor, base, result, y_rms, fixed=locked_parts(robot), regularization=regularization)
    return Identification(
        robot=robot,
        regressor=regressor,
        base=base,
        fit=result,
        nominal=nominal,
        data=data,
        consistent=cons,
        level=level,
    )
