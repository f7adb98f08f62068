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
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    try:
        root = etree.parse(str(urdf), parser).getroot()
    except (etree.XMLSyntaxError, OSError):
        return []  # the URDF check (ctc.urdf.validation) accepts or refuses the file
    names: list[str] = []
    for mesh in root.iter("{*}mesh"):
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


def missing_mesh_warning(link: str, filename: str, dirs: Sequence[Path]) -> str:
    """The warning for a mesh not found: the link, the file, the folders searched, and a hint if one is the package.

    A folder named like the package of a ``package://NAME/rest`` path is the package
    itself; the folder to give is its parent (which holds ``NAME/``).
    """
    searched = ", ".join(str(d) for d in dirs) or "no folder"
    hint = ""
    if filename.startswith("package://"):
        name, _, rest = filename.removeprefix("package://").lstrip("/").partition("/")
        inside = next((d for d in dirs if d.name == name and not (d / name).is_dir()), None)
        if inside is not None:
            found = " (the mesh is there)" if (inside / rest).is_file() else ""
            hint = (
                f"; {inside} is the package {name!r} itself{found}: give its parent folder, {inside.parent}, "
                "which holds the package"
            )
    return f"link {link!r}: mesh {filename!r} not found (searched {searched}){hint}; its visuals will be skipped"
