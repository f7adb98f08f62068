"""A run saved as a folder: what ``ctc simulate`` writes and ``ctc view`` reads.

A run folder holds its record (``record.parquet``, or ``record.csv`` / ``record.npz`` as asked,
:mod:`ctc.record.folder`),
``config.toml`` (the resolved :class:`~ctc.spec.run_spec.RunSpec`, which repeats the run),
``summary.json`` (:func:`~ctc.runs.summary.summary`), optionally the four figures of
:mod:`ctc.runs.plots` and the HTML animation, and the manifest of :mod:`ctc.runs.folder`::

    done = simulate_to_folder(run, "results", html="results/animation.html")  # ctc simulate
    simulate_to_folder(run, "long", figures=False, record="csv", record_every=10)  # --record csv --record-every 10
    written = write_run("results", run, result)  # a result simulated before
    saved = load_run("results")  # config -> robot -> record, from any working folder
    saved.view(html="replay.html")

The output options are checked before anything is simulated or written (:mod:`ctc.runs.targets`).
A memory error while drawing the figures or the animation leaves them out with a warning; the
record, config and summary are still written. ``summary.json`` is strict JSON: a figure that is
not finite is written as null and named in its ``non_finite`` list.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, NamedTuple

from ctc.atomic import write_atomic
from ctc.exceptions import CtcError, OutputDirError, SimulationDiverged
from ctc.names import RUN_STATUSES, GeometryKind, RunStatus
from ctc.record.files import RECORD_FILES, RecordFormat, record_format, record_in
from ctc.record.folder import read_record, write_record
from ctc.record.result import SimulationResult
from ctc.robot import Robot
from ctc.runs import strict_json
from ctc.runs.folder import RunDir, adopt_file, folder_status, run_files
from ctc.runs.interrupts import holding_interrupts
from ctc.runs.run import Run, ideal_error
from ctc.runs.summary import summary
from ctc.runs.targets import CONFIG_FILE, SUMMARY_FILE, check_rate, html_target, require
from ctc.simulation import ProgressFn
from ctc.spec.run_spec import RunSpec

__all__ = [
    "CONFIG_FILE",
    "RECORD_FILES",
    "SUMMARY_FILE",
    "FolderRun",
    "SavedRun",
    "WrittenRun",
    "load_run",
    "run",
    "simulate_to_folder",
    "write_run",
]


class WrittenRun(NamedTuple):
    """What :func:`write_run` wrote.

    Attributes:
        folder: the run folder (absolute).
        files: the final paths of the files written, the animation's last (wherever it is).
        summary: the facts written to summary.json.
        ctrl_c_held: Ctrl-C (or SIGTERM, see :mod:`ctc.runs.interrupts`) came while writing; it was
            held until the folder was in place.
        warnings: what was left out or left behind, one sentence each (the figures after a memory
            error, the old run where it could not be deleted ...).
    """

    folder: Path
    files: list[Path]
    summary: dict[str, Any]
    ctrl_c_held: bool
    warnings: tuple[str, ...] = ()


class FolderRun(NamedTuple):
    """What :func:`simulate_to_folder` did.

    Attributes:
        result: the record, complete or partial (``result.status`` says which).
        written: what was written, and where.
        diverged: the divergence that stopped the run (its partial record is written), or None.
    """

    result: SimulationResult
    written: WrittenRun
    diverged: SimulationDiverged | None


def simulate_to_folder(
    run: Run,
    target: str | os.PathLike[str],
    *,
    progress: ProgressFn | None = None,
    figures: bool = True,
    html: str | os.PathLike[str] | None = None,
    rate: float = 1.0,
    force: bool = False,
    record: RecordFormat = "parquet",
    record_every: int = 1,
    geometry: GeometryKind = "visual",
) -> FolderRun:
    """Simulate ``run`` and write its folder with :func:`write_run`: what ``ctc simulate`` does.

    The folder and the output options are checked first, so a folder of foreign files, an
    ``html`` that is a folder or one of the run's files, or a bad ``rate`` is refused before a
    long run. A run that diverges or is interrupted (Ctrl-C) is written too, with its partial
    record; the divergence is returned, not raised.

    Args:
        run: the run.
        target: the output folder.
        progress: called as ``progress(k, n)`` while simulating (see :func:`ctc.simulation.simulate`).
        figures: also write the four figures.
        html: also write the animation to this file (see :func:`write_run`).
        rate: playback speed of the animation (a finite number > 0, checked even without ``html``).
        force: write into a folder that holds files ctc did not write.
        record: the record file's format, one of :data:`~ctc.record.files.RECORD_FORMATS`.
        record_every: record every n-th step only (see :func:`ctc.simulation.simulate`).
        geometry: what the animation draws of the robot (see :func:`ctc.viz.geometry.shown_geometry`).

    Raises:
        OutputDirError: as for :func:`write_run` (a foreign folder, a bad ``html``: before the run).
        InvalidConfig: a bad ``rate`` or ``geometry`` (before the run).
        InvalidSimulation: a bad ``record_every`` (before the run).
        CtcError: matplotlib (figures) or meshcat (``html``) is not installed (before the run).
    """
    out = RunDir(target, force=force)
    diverged = None
    try:
        rate, geometry = check_rate(rate), _check_geometry(geometry)
        record = record_format(record)
        html = None if html is None else html_target(out.path, html)
        if figures:
            require("figures", "leave them out (--no-figures)")
        if html is not None:
            require("animation", "leave out --html")
        run.resolved_spec()  # what config.toml will hold: a value it refuses is refused before the run
        result = run.simulate(progress=progress, record_every=record_every)
    except SimulationDiverged as err:
        result, diverged = err.result, err
    except BaseException:
        out.abort()
        raise
    written = write_run(out, run, result, figures=figures, html=html, rate=rate, record=record, geometry=geometry)
    return FolderRun(result=result, written=written, diverged=diverged)


def write_run(
    target: str | os.PathLike[str] | RunDir,
    run: Run,
    result: SimulationResult,
    *,
    figures: bool = True,
    html: str | os.PathLike[str] | None = None,
    rate: float = 1.0,
    force: bool = False,
    record: RecordFormat = "parquet",
    geometry: GeometryKind = "visual",
) -> WrittenRun:
    """Write a run folder as a whole: record, config, summary, figures and animation.

    The files are staged and the folder is committed with the result's status (see
    :mod:`ctc.runs.folder`); Ctrl-C (in the main thread) is held until then, so an
    interrupted write never leaves half a run. An animation outside the folder is written
    after the commit, atomically (never truncated).

    Args:
        target: the output folder, or a :class:`~ctc.runs.folder.RunDir` opened before the run
            (it refuses a folder of foreign files before a long run).
        run: the run.
        result: its record (complete or partial).
        figures: also write positions.png, velocities.png, errors.png, torques.png.
        html: also write the meshcat animation to this file (inside the folder: it is part of
            the run; outside: written beside it). Not written for a record without rows.
        rate: playback speed of the animation relative to true time.
        force: write into a folder that holds files ctc did not write (when ``target`` is a path).
        record: the record file's format (``record.parquet``, ``record.csv`` or ``record.npz``).
        geometry: what the animation draws of the robot (see :func:`ctc.viz.geometry.shown_geometry`).

    Returns:
        the folder, the files, the summary, whether Ctrl-C was held, and the warnings.

    Raises:
        OutputDirError: the folder holds foreign files (without force; a foreign file that
            appears during the writing leaves the staged run in place, named), ``html`` is a
            folder or a file of the run, or a file cannot be written (named; the previous run
            there is kept; for an animation outside the folder, the new run is in place).
        InvalidConfig: a bad ``rate`` or ``geometry``.
    """
    out = target if isinstance(target, RunDir) else RunDir(target, force=force)
    try:
        rate, geometry = check_rate(rate), _check_geometry(geometry)
        record = record_format(record)
        final_html = None if html is None or not len(result.t) else html_target(out.path, html)
    except BaseException:
        out.abort()
        raise
    with holding_interrupts() as pressed:
        try:
            files, info, notes, outside_html = _write_files(
                out, run, result, figures, final_html, rate, record, geometry
            )
        except BaseException as err:
            out.abort()
            if isinstance(err, OSError) and not isinstance(err, CtcError):  # disk full, permission denied
                raise OutputDirError(f"cannot write the results in {out.path}: {err}") from err
            raise
        try:
            out.commit(folder_status(result.status))
        except CtcError:
            raise  # foreign files appeared: the staged run is kept and named
        except OSError as err:
            out.abort()
            raise OutputDirError(f"cannot write the results in {out.path}: {err}") from err
        if outside_html is not None:
            _write_outside(*outside_html, out.path)
    warnings = (*notes, *out.warnings)
    return WrittenRun(folder=out.path, files=files, summary=info, ctrl_c_held=bool(pressed), warnings=warnings)


def _write_outside(path: Path, page: str, folder: Path) -> None:
    """The animation outside the run folder, written atomically after the commit."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, page)
    except OSError as err:
        raise OutputDirError(
            f"cannot write the animation {path}: {err.strerror or err}; the run is in {folder}"
        ) from err


def _staging(out: RunDir, name: str, err: OSError) -> OutputDirError:
    """The error of a file that could not be staged, naming it (the previous run is kept)."""
    return OutputDirError(f"cannot write the results in {out.path}: {out.path / name}: {err.strerror or err}")


def _write_files(
    out: RunDir,
    run: Run,
    result: SimulationResult,
    figures: bool,
    html: Path | None,
    rate: float,
    fmt: RecordFormat,
    geometry: GeometryKind,
) -> tuple[list[Path], dict[str, Any], list[str], tuple[Path, str] | None]:
    """Stage the run's files in ``out``; return their final paths, the summary, the notes and the outside page."""
    try:
        record, notes = write_record(out.path_for, result, fmt)
    except OSError as err:
        raise _staging(out, RECORD_FILES[fmt], err) from err
    info = summary(run, result)
    info["record_file"] = record
    info, non_finite = strict_json.finite_or_none(info)
    if non_finite:
        info["non_finite"] = non_finite
    names = [record, CONFIG_FILE, SUMMARY_FILE]
    for name, text in ((CONFIG_FILE, run.resolved_spec().to_toml()), (SUMMARY_FILE, strict_json.dumps(info, indent=2))):
        try:
            out.write_text(name, text if name == CONFIG_FILE else text + "\n")
        except OSError as err:
            raise _staging(out, name, err) from err
    if figures and len(result.t) > 1:
        names += _stage_figures(out, run, result, notes)
    files = [out.path / name for name in names]
    outside = None
    if html is not None:
        page = _animation(run, result, rate, notes, geometry)
        if page is not None and html.is_relative_to(out.path):
            rel = html.relative_to(out.path).as_posix()
            try:
                out.write_text(rel, page)
            except OSError as err:
                raise _staging(out, rel, err) from err
            files.append(html)
        elif page is not None:
            outside = (html, page)
            files.append(html)
    return files, info, notes, outside


def _stage_figures(out: RunDir, run: Run, result: SimulationResult, notes: list[str]) -> list[str]:
    """Draw the figures into staging; none (and a note) after a memory error."""
    from ctc.runs.plots import FIGURES, TASK_FIGURES, save_figures

    try:
        written = save_figures(result, out.path_for, ideal_error(run, result))
    except MemoryError:
        for name in (*FIGURES, *TASK_FIGURES):
            with_path = out.staging / name
            with_path.unlink(missing_ok=True)
        notes.append("not enough memory to draw the figures: none written")
        return []
    return [Path(p).name for p in written]  # FIGURES, and a task-space run's TASK_FIGURES


def _animation(run: Run, result: SimulationResult, rate: float, notes: list[str], geometry: GeometryKind) -> str | None:
    """The animation page, or None (and a note) after a memory error."""
    from ctc.viz.viewer import desired_of, scene_html

    try:
        q_des, target = desired_of(result)
        return scene_html(run.robot, result.t, result.q, q_des, rate=rate, geometry=geometry, target=target)
    except MemoryError:
        notes.append("not enough memory to build the animation: none written")
        return None


@dataclass(frozen=True)
class SavedRun:
    """A run folder read back by :func:`load_run`.

    Attributes:
        folder: the run folder (absolute).
        spec: its resolved run spec (``config.toml``).
        robot: the robot, loaded from that spec.
        result: the record; its status is the one in ``summary.json`` ("completed" without it).
    """

    folder: Path
    spec: RunSpec
    robot: Robot
    result: SimulationResult

    def write_html(self, html: str | os.PathLike[str], *, rate: float = 1.0, geometry: GeometryKind = "visual") -> Path:
        """Write the animation to ``html``, atomically; a file inside the run folder joins its manifest.

        Checked before anything is written: ``html`` may not be a folder or one of the run's files
        (``record.parquet``, the manifest ...), ``rate`` must be a finite number > 0, and ``geometry``
        one of :data:`~ctc.names.GEOMETRY_KINDS` (what the animation draws of the robot).

        Returns:
            the file written (absolute).

        Raises:
            OutputDirError: a bad ``html``, a run folder without a manifest for a file inside it, or
                the file cannot be written (named; no partial file is left).
            InvalidConfig: a bad ``rate`` or ``geometry``.
        """
        from ctc.viz.viewer import desired_of, scene_html

        rate, geometry = check_rate(rate), _check_geometry(geometry)
        path = html_target(self.folder, html)
        inside = path.is_relative_to(self.folder)
        if inside and not run_files(self.folder):
            raise OutputDirError(
                f"{self.folder} is not a ctc run folder (no valid manifest): write {path.name} elsewhere"
            )
        r = self.result
        q_des, target = desired_of(r)
        page = scene_html(self.robot, r.t, r.q, q_des, rate=rate, geometry=geometry, target=target)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, page)
        except OSError as err:
            raise OutputDirError(f"cannot write the animation {path}: {err.strerror or err}") from err
        if inside:
            adopt_file(self.folder, path.relative_to(self.folder).as_posix())
        return path

    def view(
        self,
        *,
        html: str | os.PathLike[str] | None = None,
        live: bool = False,
        rate: float = 1.0,
        geometry: GeometryKind = "visual",
    ) -> Path | None:
        """Write the animation to ``html`` (:meth:`write_html`) and/or show it live.

        Without ``html`` the run is shown live (:func:`ctc.viz.viewer.view_arrays`).

        Returns:
            the HTML file written, or None.
        """
        from ctc.viz.viewer import desired_of, view_arrays

        rate, geometry = check_rate(rate), _check_geometry(geometry)
        written = None if html is None else self.write_html(html, rate=rate, geometry=geometry)
        if written is None or live:
            r = self.result
            q_des, target = desired_of(r)
            view_arrays(self.robot, r.t, r.q, q_des, live=True, rate=rate, geometry=geometry, target=target)
        return written


def load_run(folder: str | os.PathLike[str], package_dirs: Sequence[str | os.PathLike[str]] = ()) -> SavedRun:
    """Read a run folder written by :func:`write_run`: its config, then the robot, then the record.

    Args:
        folder: the run folder.
        package_dirs: mesh folders searched before those of the saved ``[robot]`` (``ctc view --package-dir``).

    Raises:
        CtcError: the folder holds no record file (``record.parquet``, ``.csv``, ``.npz``), or the record does not
            fit the robot (a different number of positions or velocities).
        InvalidConfig: ``config.toml`` is missing or invalid.
        RobotNotFound, RobotFileError: the robot of the config does not load.
    """
    path = Path(folder).expanduser().resolve()
    if record_in(path) is None:
        raise CtcError(f"{path}: not a ctc result folder (no {', '.join(RECORD_FILES.values())})")
    spec = RunSpec.load(path / CONFIG_FILE)
    dirs = tuple(os.fspath(d) for d in package_dirs)
    robot = (replace(spec.robot, package_dirs=(*dirs, *spec.robot.package_dirs)) if dirs else spec.robot).load()
    result = read_record(path, status=_saved_status(path))
    for what, got, size in (("positions", result.q.shape[1], "nq"), ("velocities", result.v.shape[1], "nv")):
        if got != getattr(robot, size):
            raise CtcError(
                f"{path}: the record has {got} {what}, robot {robot.name!r} has {size} = {getattr(robot, size)}"
            )
    return SavedRun(folder=path, spec=spec, robot=robot, result=result)


def _check_geometry(geometry: object) -> GeometryKind:
    """``geometry`` checked (:func:`ctc.viz.geometry.check_geometry`), before anything is simulated or written."""
    from ctc.viz.geometry import check_geometry

    return check_geometry(geometry)


def _saved_status(folder: Path) -> RunStatus:
    """The run status in the folder's summary.json ("completed" when it cannot be read)."""
    import json

    from ctc.spec.run_spec import read_regular

    try:
        status = json.loads(read_regular(folder / SUMMARY_FILE, "summary")).get("status")  # ≤ 8 MiB, never a FIFO
    except (CtcError, OSError, ValueError, AttributeError):
        return "completed"
    return next((s for s in RUN_STATUSES if s == status), "completed")


def run(
    spec: RunSpec | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    progress: ProgressFn | None = None,
    figures: bool = True,
    html: str | os.PathLike[str] | None = None,
    rate: float = 1.0,
    force: bool = False,
    record: RecordFormat = "parquet",
    record_every: int = 1,
    geometry: GeometryKind = "visual",
) -> SimulationResult:
    """Build and simulate a run spec; with ``out``, write its run folder too (what ``ctc simulate`` does).

    ::

        spec = ctc.RunSpec.from_objects(robot, controller, trajectory, duration=5.0)
        result = ctc.run(spec, out="results")      # then: ctc simulate --config results/config.toml
        again = ctc.run("results/config.toml")

    Args:
        spec: a :class:`~ctc.spec.run_spec.RunSpec`, or the path of a spec file (a run folder's ``config.toml``).
        out: the run folder to write (None: simulate only).
        progress: called as ``progress(k, n)`` while simulating.
        figures: also write the four figures (with ``out``).
        html: also write the animation to this file (with ``out``).
        rate: playback speed of the animation.
        force: write into a folder that holds files ctc did not write.
        record: the record file's format.
        record_every: record every n-th step only.
        geometry: what the animation draws of the robot (with ``html``).

    Returns:
        the record.

    Raises:
        SimulationDiverged: the run diverged (with ``out``, its folder holds the partial record).
        CtcError: a spec, robot or output that cannot be used (named).
    """
    from ctc.runs.run import build_run

    spec = spec if isinstance(spec, RunSpec) else RunSpec.load(spec)
    built = build_run(spec)
    if out is None:
        return built.simulate(progress=progress, record_every=record_every)
    done = simulate_to_folder(
        built, out, progress=progress, figures=figures, html=html, rate=rate, force=force, record=record,
        record_every=record_every, geometry=geometry,
    )  # fmt: skip
    if done.diverged is not None:
        raise done.diverged
    return done.result
