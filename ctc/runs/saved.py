"""A run saved as a folder: what ``ctc simulate`` writes and ``ctc view`` reads.

A run folder holds ``record.csv`` (:meth:`~ctc.result.SimulationResult.to_csv_text`),
``config.toml`` (the resolved :class:`~ctc.runs.config.RunConfig`, which repeats the run),
``summary.json`` (:func:`~ctc.runs.summary.summary`), optionally the four figures of
:mod:`ctc.runs.plots` and the HTML animation, and the manifest of :mod:`ctc.runs.folder`::

    done = simulate_to_folder(run, "results", html="results/animation.html")  # ctc simulate
    written = write_run("results", run, result)  # a result simulated before
    saved = load_run("results")  # config -> robot -> record, from any working folder
    saved.view(html="replay.html")
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from ctc.engines.contract import RUN_STATUSES, RunStatus
from ctc.exceptions import CtcError, OutputDirError, SimulationDiverged
from ctc.result import SimulationResult
from ctc.robot import Robot, load_robot
from ctc.runs.config import RunConfig, config_to_toml, load_config
from ctc.runs.folder import RunDir, adopt_file, folder_status
from ctc.runs.run import Run, ideal_error
from ctc.runs.summary import summary
from ctc.simulation import ProgressFn

#: Files a run writes besides the figures and the animation.
RECORD_FILE, CONFIG_FILE, SUMMARY_FILE = "record.csv", "config.toml", "summary.json"


class WrittenRun(NamedTuple):
    """What :func:`write_run` wrote.

    Attributes:
        folder: the run folder (absolute).
        files: the final paths of the files written, the animation's last (wherever it is).
        summary: the facts written to summary.json.
        ctrl_c_held: Ctrl-C was pressed while writing; it was held until the folder was in place.
    """

    folder: Path
    files: list[Path]
    summary: dict[str, Any]
    ctrl_c_held: bool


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
) -> FolderRun:
    """Simulate ``run`` and write its folder with :func:`write_run`: what ``ctc simulate`` does.

    The folder is checked first, so a folder of foreign files is refused before a long run.
    A run that diverges or is interrupted (Ctrl-C) is written too, with its partial record;
    the divergence is returned, not raised.

    Args:
        run: the run.
        target: the output folder.
        progress: called as ``progress(k, n)`` while simulating (see :func:`ctc.simulation.simulate`).
        figures: also write the four figures.
        html: also write the animation to this file (see :func:`write_run`).
        rate: playback speed of the animation.
        force: write into a folder that holds files ctc did not write.

    Raises:
        OutputDirError: as for :func:`write_run` (a foreign folder: before the run).
    """
    out = RunDir(target, force=force)
    diverged = None
    try:
        result = run.simulate(progress=progress)
    except SimulationDiverged as err:
        result, diverged = err.result, err
    except BaseException:
        out.abort()
        raise
    written = write_run(out, run, result, figures=figures, html=html, rate=rate)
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
) -> WrittenRun:
    """Write a run folder as a whole: record, config, summary, figures and animation.

    The files are staged and the folder is committed with the result's status (see
    :mod:`ctc.runs.folder`); Ctrl-C (in the main thread) is held until then, so an
    interrupted write never leaves half a run.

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

    Returns:
        the folder, the files, the summary, and whether Ctrl-C was held.

    Raises:
        OutputDirError: the folder holds foreign files (without force; a foreign file that
            appears during the writing leaves the staged run in place, named), or a file cannot
            be written (the previous run there is kept).
    """
    out = target if isinstance(target, RunDir) else RunDir(target, force=force)
    with _holding_ctrl_c() as pressed:
        try:
            files, info = _write_files(out, run, result, figures, html, rate)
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
    return WrittenRun(folder=out.path, files=files, summary=info, ctrl_c_held=bool(pressed))


def _write_files(
    out: RunDir,
    run: Run,
    result: SimulationResult,
    figures: bool,
    html: str | os.PathLike[str] | None,
    rate: float,
) -> tuple[list[Path], dict[str, Any]]:
    """Stage the run's files in ``out``; return their final paths and the summary."""
    info = summary(run, result)
    names = [RECORD_FILE, CONFIG_FILE, SUMMARY_FILE]
    out.write_text(RECORD_FILE, result.to_csv_text())
    out.write_text(CONFIG_FILE, config_to_toml(run.config))
    out.write_text(SUMMARY_FILE, json.dumps(info, indent=2) + "\n")
    if figures and len(result.t) > 1:
        from ctc.runs.plots import FIGURES, save_figures

        save_figures(result, out.path_for, ideal_error(run, result))
        names += list(FIGURES)
    files = [out.path / name for name in names]
    if html is not None and len(result.t):
        from ctc.viz.viewer import export_html

        final = Path(html).expanduser().resolve()
        inside = final.is_relative_to(out.path)
        staged = out.path_for(final.relative_to(out.path).as_posix()) if inside else final
        export_html(run.robot, result.t, result.q, result.q_des, staged, rate=rate)
        files.append(final)
    return files, info


@contextlib.contextmanager
def _holding_ctrl_c() -> Iterator[list[int]]:
    """Hold Ctrl-C (SIGINT) inside the block; the yielded list records each press (main thread only)."""
    pressed: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield pressed
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pressed.append(signum))
    try:
        yield pressed
    finally:
        signal.signal(signal.SIGINT, previous)


@dataclass(frozen=True)
class SavedRun:
    """A run folder read back by :func:`load_run`.

    Attributes:
        folder: the run folder (absolute).
        config: its resolved configuration (``config.toml``).
        robot: the robot, loaded from that configuration.
        result: the record; its status is the one in ``summary.json`` ("completed" without it).
    """

    folder: Path
    config: RunConfig
    robot: Robot
    result: SimulationResult

    def view(self, *, html: str | os.PathLike[str] | None = None, live: bool = False, rate: float = 1.0) -> Path | None:
        """Write the animation to ``html`` and/or show it live (see :func:`ctc.viz.viewer.view_arrays`).

        Without ``html`` the run is shown live. An ``html`` file inside the run folder joins the
        run's manifest, so the folder stays a ctc run (the next run there replaces it too).

        Returns:
            the HTML file written, or None.
        """
        from ctc.viz.viewer import view_arrays

        path = Path(html).expanduser().resolve() if html is not None else None
        r = self.result
        written = view_arrays(self.robot, r.t, r.q, r.q_des, html=path, live=path is None or live, rate=rate)
        if path is not None and path.is_relative_to(self.folder):
            adopt_file(self.folder, path.relative_to(self.folder).as_posix())
        return written


def load_run(folder: str | os.PathLike[str]) -> SavedRun:
    """Read a run folder written by :func:`write_run`: its config, then the robot, then the record.

    Raises:
        CtcError: the folder holds no ``record.csv``, or the record does not fit the robot
            (a different number of positions or velocities).
        InvalidConfig: ``config.toml`` is missing or invalid.
        RobotNotFound, RobotFileError: the robot of the config does not load.
    """
    path = Path(folder).expanduser().resolve()
    if not (path / RECORD_FILE).is_file():
        raise CtcError(f"{path}: not a ctc result folder (no {RECORD_FILE})")
    cfg = load_config(path / CONFIG_FILE)
    robot = load_robot(cfg.source, gravity=cfg.gravity, lock=cfg.lock, package_dirs=cfg.package_dirs)
    result = SimulationResult.from_csv(path / RECORD_FILE, status=_saved_status(path))
    for what, got, size in (("positions", result.q.shape[1], "nq"), ("velocities", result.v.shape[1], "nv")):
        if got != getattr(robot, size):
            raise CtcError(
                f"{path}: the record has {got} {what}, robot {robot.name!r} has {size} = {getattr(robot, size)}"
            )
    return SavedRun(folder=path, config=cfg, robot=robot, result=result)


def _saved_status(folder: Path) -> RunStatus:
    """The run status in the folder's summary.json ("completed" when it cannot be read)."""
    try:
        status = json.loads((folder / SUMMARY_FILE).read_text()).get("status")
    except (OSError, ValueError, AttributeError):
        return "completed"
    return next((s for s in RUN_STATUSES if s == status), "completed")
