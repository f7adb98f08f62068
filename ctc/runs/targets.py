"""Output options checked before a run: the HTML animation's file, the playback rate, the libraries.

``ctc simulate`` checks these before it simulates, and ``ctc view`` before it writes, so a bad
option costs nothing and never leaves a run stranded: an ``--html`` that is a folder, one of the
run's own files (``record.parquet``, the manifest ...), or under a file; a ``--rate`` that is not a
finite number > 0; figures without matplotlib, an animation without meshcat.
"""

from __future__ import annotations

import importlib.util
import math
import os
from pathlib import Path, PurePosixPath

from ctc.exceptions import CtcError, InvalidConfig, OutputDirError
from ctc.record.files import RECORD_FILES
from ctc.runs.folder import MANIFEST, run_files, valid_name

#: The files a run folder holds besides its record (one of :data:`~ctc.record.files.RECORD_FILES`), the figures and
#: the animation.
CONFIG_FILE, SUMMARY_FILE = "config.toml", "summary.json"


def own_files(folder: Path) -> set[str]:
    """Names in ``folder`` that an animation must not replace.

    They are the run's files, the manifest, and any file the folder's manifest lists that is not an
    animation (``.html``).
    """
    from ctc.runs.plots import FIGURES

    listed = {f for f in run_files(folder) if not f.endswith(".html")}
    return {MANIFEST, *RECORD_FILES.values(), CONFIG_FILE, SUMMARY_FILE, *FIGURES, *listed}


def check_rate(rate: object) -> float:
    """The playback rate as a float.

    Raises:
        InvalidConfig: ``rate`` is not a finite number > 0 (key ``rate``).
    """
    try:
        value = float(rate)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(rate, bool) or not (math.isfinite(value) and value > 0):
        raise InvalidConfig("rate", f"expected a finite number > 0 (the playback speed), got {rate!r}")
    return value


def html_target(folder: Path, html: str | os.PathLike[str]) -> Path:
    """The absolute path of the animation file ``html`` for the run folder ``folder``, checked.

    Args:
        folder: the run folder (absolute), written now or before.
        html: the file asked for (``~`` expanded, links resolved).

    Returns:
        the resolved path (inside ``folder``, it joins the run; outside, it is written beside).

    Raises:
        OutputDirError: ``html`` is the run folder, an existing folder, under a file, one of the
            files of the run (:func:`own_files`) or of the ctc run folder it is in.
    """
    final = Path(html).expanduser().resolve()
    if final == folder:
        raise OutputDirError(f"--html {final} is the run folder itself: give a file name, e.g. {final / 'run.html'}")
    if final.is_dir():
        raise OutputDirError(f"--html {final} is a folder: give a file name, e.g. {final / 'run.html'}")
    for parent in final.parents:
        if parent.exists():
            if not parent.is_dir():
                raise OutputDirError(f"--html {final}: {parent} is a file, not a folder")
            break
    base, rel = (
        (folder, final.relative_to(folder).as_posix()) if final.is_relative_to(folder) else (final.parent, final.name)
    )
    own = own_files(base) if base == folder or run_files(base) else set()
    clash = [p for p in (rel, *(str(q) for q in PurePosixPath(rel).parents)) if p in own]
    if clash:
        raise OutputDirError(f"--html {final} would overwrite {base / clash[0]}, a file of the run in {base}")
    if not valid_name(rel):
        raise OutputDirError(f"--html {final}: not a file name inside {base}")
    return final


#: The optional libraries of the outputs: (module, what needs it, the install extra).
OPTIONAL = {
    "figures": ("matplotlib", "the figures need", "plots"),
    "animation": ("meshcat", "the animation needs", "viz"),
}


def require(output: str, instead: str) -> None:
    """Refuse an output whose library is not installed, naming the install extra and the flag to drop it.

    Args:
        output: ``"figures"`` or ``"animation"`` (:data:`OPTIONAL`).
        instead: what to do without it ("--no-figures").

    Raises:
        CtcError: the library is missing.
    """
    module, what, extra = OPTIONAL[output]
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise CtcError(f"{what} {module}, which is not installed: pip install 'ctc[{extra}]', or {instead}")
