"""Checks of a URDF file before Pinocchio parses it (placeholder; see issue 7)."""

from __future__ import annotations

from pathlib import Path

from ctc.exceptions import RobotFileError


def validate_urdf_file(path: Path) -> list[str]:
    """Refuse a missing or unreadable file; return warnings (none yet).

    Args:
        path: the URDF file.

    Raises:
        RobotFileError: the file does not exist or cannot be read.
    """
    if not path.is_file():
        raise RobotFileError("no such file", path=str(path))
    try:
        path.read_bytes()
    except OSError as err:
        raise RobotFileError(f"cannot read it: {err.strerror}", path=str(path)) from err
    return []
