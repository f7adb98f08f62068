"""Where a URDF's mesh files are: the folders to search, and one filename resolved in them.

Paths are resolved as Pinocchio does, plus the URDF's own folder (which
:func:`mesh_package_dirs` puts among the folders): ``package://pkg/rest`` as
``DIR/pkg/rest`` for each ``DIR`` of the folders; a relative path against each
``DIR``; ``file://`` and absolute paths as they are; other URLs not at all.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path


def _mesh_packages(urdf: Path) -> list[str]:
    """Names NAME of the ``package://NAME/...`` mesh paths of a URDF file, in order of appearance."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError):
        return []  # the URDF check (ctc.urdf.validation) accepts or refuses the file
    names: list[str] = []
    for mesh in root.iter("mesh"):
        filename = mesh.get("filename", "")
        if filename.startswith("package://"):
            name = filename.removeprefix("package://").split("/", 1)[0]
            if name and name not in names:
                names.append(name)
    return names


def mesh_package_dirs(urdf: Path, extra: Sequence[str] = ()) -> tuple[str, ...]:
    """Folders to search for the meshes of a URDF file.

    In order: the ``extra`` folders (``--package-dir``), the URDF's folder (for
    relative mesh paths), then for each ``package://NAME`` the nearest ancestor of the
    URDF holding a folder NAME (the usual ``NAME/urdf/robot.urdf`` layout).

    Args:
        urdf: the URDF file.
        extra: folders given by the user, searched first.
    """
    dirs = [os.fspath(Path(d).expanduser().resolve()) for d in extra]
    dirs.append(os.fspath(urdf.parent))
    for name in _mesh_packages(urdf):
        for ancestor in urdf.parents:
            if (ancestor / name).is_dir():
                dirs.append(os.fspath(ancestor))
                break
    return tuple(dict.fromkeys(dirs))


def resolve_mesh(filename: str, dirs: Sequence[Path]) -> Path | None:
    """The mesh file, resolved as described in the module docstring, or None (used by the URDF check and the viewer)."""
    if filename.startswith("package://"):
        candidates = [d / filename.removeprefix("package://").lstrip("/") for d in dirs]
    elif filename.startswith("file://"):
        candidates = [Path(filename.removeprefix("file://"))]
    elif "://" in filename:
        return None
    elif Path(filename).is_absolute():
        candidates = [Path(filename)]
    else:
        candidates = [d / filename for d in dirs]
    return next((c for c in candidates if c.is_file()), None)
