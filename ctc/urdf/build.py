"""Pinocchio's model of a checked URDF: built quietly, refused unless it is the robot the check read.

urdfdom prints what it cannot read to the process's stderr (file descriptor 2), 2 to
15 lines per item, and then either drops the item or refuses the file. :func:`build_model`
captures those lines: a refusal becomes one :class:`~ctc.exceptions.RobotFileError`
line with urdfdom's first message, and lines printed for a model that did load are
returned as warnings. The model is then compared with the checked document
(:func:`ctc.urdf.agreement.check_agreement`).
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pinocchio as pin
from lxml import etree

from ctc.exceptions import RobotFileError
from ctc.urdf.agreement import check_agreement
from ctc.urdf.parse import Urdf


@contextlib.contextmanager
def _captured_stderr() -> Iterator[list[str]]:
    """Collect what C++ code writes to file descriptor 2 inside the block (the yielded list, filled at exit)."""
    lines: list[str] = []
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to capture
        yield lines
        return
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            text = sink.read().decode("utf-8", errors="replace")
            lines.extend(_urdfdom_lines(text))


def _urdfdom_lines(text: str) -> list[str]:
    """The messages of urdfdom, one line each: "Error:" prefixes and "at line N in FILE" lines dropped."""
    out = []
    for line in text.splitlines():
        line = line.strip()
        if not line or re.fullmatch(r"at line \d+ in \S+", line):
            continue
        out.append(re.sub(r"^(Error|Warning):\s*", "", line))
    return out


def build_model(urdf: Urdf, path: Path | None, *, mimic: bool) -> tuple[pin.Model, list[str]]:
    """Pinocchio's model of a checked document, and urdfdom's messages for it as warnings.

    Pinocchio reads the file at ``path``, or, when the check changed the document
    (balanced inertias, ``urdf.notes``) or there is no file, the checked document's text.

    Args:
        urdf: the checked document (:func:`ctc.urdf.validation.check_urdf_text`).
        path: the file it was read from, if any.
        mimic: build ``<mimic>`` joints as mimic joints (else as independent joints).

    Raises:
        RobotFileError: Pinocchio cannot load it (urdfdom's first message given), or it
            built another robot than the check read (:func:`ctc.urdf.agreement.check_agreement`).
    """
    rewritten = path is None or bool(urdf.notes)
    with _captured_stderr() as messages:
        try:
            if rewritten:
                assert urdf.element is not None
                model = pin.buildModelFromXML(etree.tostring(urdf.element, encoding="unicode"), mimic=mimic)
            else:
                model = pin.buildModelFromUrdf(str(path), mimic=mimic)
        except (ValueError, RuntimeError) as err:  # Pinocchio's parser errors
            failure: Exception | None = err
        else:
            failure = None
    if failure is not None:
        said = f" (urdfdom: {messages[0]})" if messages else ""
        raise RobotFileError(f"Pinocchio cannot load it: {failure}{said}", path=urdf.source) from failure
    check_agreement(urdf, model)
    return model, [f"{urdf.source}: Pinocchio's URDF parser: {line}" for line in messages]
