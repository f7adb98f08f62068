"""The output folders of ``ctc identify`` and ``ctc excite``, and the text summary of an identification.

``ctc identify``:

Files (written through :class:`~ctc.runs.folder.RunDir`: staged, then committed as a whole):

- ``identified.json``: :meth:`Identification.to_dict` (names, expressions, values, standard errors,
  intervals, nominal values and relative errors, rank, cond(W), the consistent bodies) plus the
  robot's gravity and, with a validation run, its torque-prediction RMS;
- ``identified.urdf``: the physically consistent fit written into a copy of the robot's URDF
  (when there is one); load it with the same gravity as the identification;
- ``torque_fit.png``, ``residuals.png``, ``parameters.png`` (and ``torque_validation.png``).

``ctc identify --payload LINK``: ``payload.json`` (:meth:`PayloadEstimate.to_dict`: mass, centre of
mass in the link's frame, standard errors, the identifiable combinations with intervals, the
friction taken as known, the data and filter) plus the robot and its gravity.

``ctc excite``: ``excitation.toml`` (a run configuration: ``ctc simulate --config`` runs it),
``excitation.json`` (cond, the random baseline, limit usage predicted and in closed loop, the
coefficients), ``record.csv`` (the closed-loop check run) and ``excitation.png``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from ctc.controller.spec import ControllerSpec
from ctc.identification.data import IdentificationData
from ctc.identification.excitation import Excitation
from ctc.identification.identify import Identification, Validation
from ctc.identification.payload import PayloadEstimate
from ctc.robot import Robot, RobotSpec
from ctc.runs.folder import RunDir
from ctc.spec.run_spec import RunSpec, SimulationSpec

#: File names of the output folder.
JSON_FILE = "identified.json"
URDF_FILE = "identified.urdf"
PAYLOAD_FILE = "payload.json"


def identification_document(ident: Identification, validation: Validation | None = None) -> dict[str, Any]:
    """The content of identified.json."""
    doc = ident.to_dict()
    doc["gravity_m_s2"] = ident.robot.gravity.tolist()
    doc["validation"] = None if validation is None else validation.to_dict()
    return doc


def write_identification(
    ident: Identification,
    out: str | os.PathLike | RunDir,
    *,
    validation: Validation | None = None,
    figures: bool = True,
    force: bool = False,
) -> Path:
    """Write identified.json, identified.urdf (with a consistent fit) and the figures into a folder.

    Args:
        ident: the identification.
        out: the output folder, or an open RunDir (the caller commits it).
        validation: a held-out prediction to report and plot.
        figures: also write the PNG figures (needs matplotlib, the ``plots`` extra).
        force: write into a folder that holds files ctc did not write.

    Returns:
        the output folder.

    Raises:
        OutputDirError: the folder holds foreign files and ``force`` is False.
    """
    folder = out if isinstance(out, RunDir) else RunDir(out, force=force)
    folder.write_text(JSON_FILE, json.dumps(identification_document(ident, validation), indent=2) + "\n")
    if ident.consistent is not None:
        ident.to_urdf(folder.path_for(URDF_FILE))
    if figures:
        from ctc.identification.figures import save_figures

        save_figures(ident, folder.path_for, validation)
    if not isinstance(out, RunDir):
        folder.commit("completed")
    return folder.path


def data_line(data: IdentificationData) -> str:
    """The samples, how their derivatives came (the filter, its cut-off and why, the rows fitted), the torque timing."""
    if data.lowpass is None:
        held = "; torque timing held: no shift, the accelerations are recorded" if data.torque_timing == "held" else ""
        return f"{data.n} samples ({data.derivatives}{held})"
    shift = f", shifted {data.torque_shift_s:.3g} s" if data.torque_shift_s else ""
    return (
        f"{data.n} samples ({data.derivatives}: {data.fitted_samples} rows; torque timing {data.torque_timing}{shift})"
    )


def summary_text(ident: Identification, validation: Validation | None = None) -> str:
    """A table of the base parameters and the fit's figures, for the terminal."""
    lo_hi = ident.intervals
    width = max(len(e) for e in ident.expressions)
    lines = [
        f"ctc identify: {ident.robot.name}, {data_line(ident.data)}, "
        f"{ident.fit.method.upper()}, friction: {', '.join(ident.regressor.friction.kinds) or 'none'}",
        f"base parameters: {ident.base.size} of {len(ident.regressor.names)} standard; "
        f"rank {ident.rank}, cond(W) = {ident.cond:.4g}",
        f"{'base parameter':<{width}}  {'value':>12}  {'std error':>10}  {f'{ident.level:.0%} interval':>27}  "
        f"{'nominal':>12}  {'rel. error':>10}",
    ]
    for b, expr in enumerate(ident.expressions):
        rel = ident.relative_errors[b]
        lines.append(
            f"{expr:<{width}}  {ident.values[b]:>12.6g}  {ident.std_errors[b]:>10.3g}  "
            f"[{lo_hi[b, 0]:>12.6g}, {lo_hi[b, 1]:>12.6g}]  {ident.nominal[b]:>12.6g}  "
            f"{'—' if rel != rel else f'{rel:.3g}':>10}"
        )
    rms = ", ".join(f"{x:.3g}" for x in ident.fit.rms_residual())
    rows = "" if ident.data.lowpass is None else f" (of the {ident.data.fitted_samples} low-passed rows fitted)"
    lines.append(f"torque residual RMS per joint [N m]{rows}: {rms}")
    if ident.consistent is not None:
        lines.append(
            f"physically consistent fit: misfit {ident.consistent.misfit:.3g} standard errors "
            f"({'converged' if ident.consistent.success else 'not converged: ' + ident.consistent.message})"
        )
    if validation is not None:
        per = ", ".join(f"{x:.3g}" for x in validation.rms)
        lines.append(
            f"validation on {validation.source}: torque RMS {validation.rms_total:.4g} N m "
            f"(per joint {per}; relative {validation.relative_rms:.3g})"
        )
    return "\n".join(lines)


def identify_to_folder(
    source: Any,
    robot: Any,
    out: str | os.PathLike,
    *,
    validate: Any = None,
    figures: bool = True,
    force: bool = False,
    **options: Any,
) -> tuple[Identification, Validation | None]:
    """``ctc identify`` in one call: identify, validate on another run if given, write the folder.

    Args:
        source: the motion to fit (run folder, CSV, record, arrays).
        robot: the robot.
        out: the output folder.
        validate: a motion not used for fitting (same kinds of source), or None.
        figures: write the figures.
        force: write into a folder with foreign files.
        **options: passed to :func:`~ctc.identification.identify.identify` (friction, method,
            coulomb_smoothing, consistent, columns, cutoff_hz, torque_timing, level, regularization, seed).

    Returns:
        the identification and the validation (None without ``validate``).
    """
    from ctc.identification.identify import as_data, identify

    folder = RunDir(out, force=force)  # refuse a foreign folder before the work
    try:
        ident = identify(source, robot, **options)
        validation = None
        if validate is not None:
            reading = {k: options[k] for k in ("columns", "cutoff_hz", "torque_timing") if k in options}
            validation = ident.validate(as_data(validate, robot, **reading))
        write_identification(ident, folder, validation=validation, figures=figures)
    except BaseException:
        folder.abort()
        raise
    folder.commit("completed")
    return ident, validation


def payload_document(est: PayloadEstimate, robot: Robot) -> dict[str, Any]:
    """The content of payload.json: the estimate, the robot it was attached to and its gravity."""
    return {
        "robot": robot.name,
        "robot_source": robot.source,
        "gravity_m_s2": robot.gravity.tolist(),
        **est.to_dict(),
    }


def payload_to_folder(
    source: Any,
    robot: Robot,
    out: str | os.PathLike,
    link: str | None = None,
    *,
    force: bool = False,
    coulomb_smoothing: float | None = None,
    **options: Any,
) -> PayloadEstimate:
    """``ctc identify --payload LINK`` in one call: the payload on ``link``, written to payload.json.

    The robot's own parameters are known: its inertias as loaded and its friction
    (:func:`~ctc.identification.payload.known_friction`: the URDF's, or the run's ``[plant]``).

    Args:
        source: the motion carrying the payload (run folder, CSV, record, arrays).
        robot: the robot without the payload.
        out: the output folder.
        link: the link that carries the payload (default the last one).
        force: write into a folder with files ctc did not write.
        coulomb_smoothing: ε [rad/s] of the known Coulomb friction (default the run's, else 1 mm/s).
        **options: passed to :func:`~ctc.identification.payload.identify_payload` (method, columns,
            cutoff_hz, torque_timing, level, seed).

    Raises:
        InvalidConfig: an unknown link (the valid ones listed), a link fixed to the world.
    """
    from ctc.identification.payload import identify_payload, known_friction

    folder = RunDir(out, force=force)  # refuse a foreign folder before the work
    try:
        friction = known_friction(source, robot, coulomb_smoothing)
        est = identify_payload(source, robot, link, friction=friction, **options)
        folder.write_text(PAYLOAD_FILE, json.dumps(payload_document(est, robot), indent=2) + "\n")
    except BaseException:
        folder.abort()
        raise
    folder.commit("completed")
    return est


def payload_summary_text(est: PayloadEstimate) -> str:
    """The payload's mass and centre of mass with standard errors, and the combinations fitted, for the terminal."""

    def pm(value: float, std: float, unit: str) -> str:
        return "not identifiable" if value != value else f"{value:.6g} ± {std:.3g} {unit}"

    friction = "none" if est.friction is None else ", ".join(f"{k} {v}" for k, v in est.friction.describe().items())
    lines = [
        f"ctc identify --payload {est.link}: {'' if est.data is None else data_line(est.data) + ', '}"
        f"{est.fit.method.upper()}; known friction: {friction}",
        f"mass: {pm(est.mass, est.mass_std, 'kg')} (± one standard error)",
        "centre of mass in the link's frame: "
        + ", ".join(f"{axis} {pm(c, s, 'm')}" for axis, c, s in zip("xyz", est.com, est.com_std, strict=True)),
    ]
    width = max(len(e) for e in est.base.expressions)
    lo_hi = est.intervals()
    lines.append(f"{'combination':<{width}}  {'value':>12}  {'std error':>10}  {f'{est.level:.0%} interval':>27}")
    for b, expr in enumerate(est.base.expressions):
        lines.append(
            f"{expr:<{width}}  {est.fit.values[b]:>12.6g}  {est.fit.std_errors[b]:>10.3g}  "
            f"[{lo_hi[b, 0]:>12.6g}, {lo_hi[b, 1]:>12.6g}]"
        )
    return "\n".join(lines)


#: Files of the ``ctc excite`` output folder.
EXCITE_CONFIG_FILE, EXCITE_SUMMARY_FILE, EXCITE_RECORD_FILE, EXCITE_FIGURE_FILE = (
    "excitation.toml",
    "excitation.json",
    "record.csv",
    "excitation.png",
)


def run_spec(exc: Excitation, *, kp: float = 40.0, kd: float = 12.6, dt: float = 1e-3, periods: int = 1) -> RunSpec:
    """The run spec that simulates the excitation.

    ``ctc simulate --config excitation.toml`` runs it: the robot as loaded (source, gravity, locked
    joints), computed torque with K_p = kp, K_d = kd, the Fourier trajectory, ``periods`` periods.
    """
    robot = exc.robot
    g = robot.gravity
    gravity = float(-g[2]) if np.allclose(g[:2], 0.0) and g[2] <= 0 else None
    return RunSpec(
        robot=RobotSpec(source=str(robot.source), gravity=gravity, lock=tuple(robot.locked_joints)),
        controller=ControllerSpec(kind="ctc", kp=kp, kd=kd),
        trajectory=exc.trajectory,
        simulation=SimulationSpec(duration=round(periods * exc.trajectory.period / dt) * dt, dt=dt),
    )


def write_excitation(
    exc: Excitation, out: str | os.PathLike | RunDir, *, figures: bool = True, force: bool = False, **config: Any
) -> Path:
    """Write excitation.toml (a run config), excitation.json, record.csv (the check run) and excitation.png.

    Args:
        exc: the excitation.
        out: the output folder, or an open :class:`~ctc.runs.folder.RunDir` (the caller commits).
        figures: write excitation.png (needs matplotlib).
        force: write into a folder with files ctc did not write.
        **config: kp, kd, dt, periods of :func:`run_spec`.

    Returns:
        the output folder's path.
    """
    folder = out if isinstance(out, RunDir) else RunDir(out, force=force)
    folder.write_text(EXCITE_CONFIG_FILE, run_spec(exc, **config).to_toml())
    folder.write_text(EXCITE_SUMMARY_FILE, json.dumps(exc.to_dict(), indent=2) + "\n")
    if exc.closed_loop is not None:
        folder.write_text(EXCITE_RECORD_FILE, exc.closed_loop.to_csv_text())
    if figures:
        import matplotlib.pyplot as plt

        from ctc.identification.figures import excitation_figure

        fig = excitation_figure(exc)
        fig.savefig(folder.path_for(EXCITE_FIGURE_FILE), dpi=110)
        plt.close(fig)
    if not isinstance(out, RunDir):
        folder.commit("completed")
    return folder.path


def excite_to_folder(
    robot: Robot, out: str | os.PathLike, *, figures: bool = True, force: bool = False, **options: Any
) -> Excitation:
    """``ctc excite`` in one call: optimise, verify in closed loop, write the folder.

    Args:
        robot: the robot.
        out: the output folder.
        figures: write excitation.png.
        force: write into a folder with files ctc did not write.
        **options: passed to :func:`excitation` (harmonics, period, friction, margin, random_trials,
            starts, maxiter, kp, kd, dt, seed); kp, kd and dt also go into excitation.toml.
    """
    folder = RunDir(out, force=force)  # refuse a foreign folder before the optimisation
    try:
        from ctc.identification.excitation import excitation

        exc = excitation(robot, **options)
        keys = {k: options[k] for k in ("kp", "kd", "dt") if k in options}
        write_excitation(exc, folder, figures=figures, **keys)
    except BaseException:
        folder.abort()
        raise
    folder.commit("completed")
    return exc


def excitation_summary_text(exc: Excitation) -> str:
    """cond(W_b) against the random baseline and the limit usage (predicted, closed loop), for the terminal."""

    def usage(table: dict[str, Any], key: str) -> str:
        values = table.get(key) or []
        return ", ".join("—" if x is None else f"{x:.0%}" for x in values)

    lines = [
        f"ctc excite: {exc.robot.name}, {exc.trajectory.harmonics} harmonics, period {exc.trajectory.period:g} s "
        f"({exc.trajectory.bandwidth_hz:g} Hz), {exc.base.size} base parameters",
        f"cond(W_b) = {exc.cond:.4g}; median of {len(exc.random_conds)} random series {exc.random_median_cond:.4g} "
        f"({exc.improvement:.1f}× lower); {exc.optimiser}",
    ]
    for label, table in (("predicted", exc.predicted), ("closed loop", exc.closed_loop_limits)):
        if table:
            lines.append(
                f"limit usage ({label}) per joint: position {usage(table, 'position_range_fraction')}; "
                f"speed {usage(table, 'max_speed_fraction')}; effort {usage(table, 'max_effort_fraction')}"
            )
    return "\n".join(lines)
