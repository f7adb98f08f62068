"""Where a URDF's mesh files are: the folders to search, one filename resolved in them, and the warning when not found.

Paths are resolved as Pinocchio does, plus the URDF's own folder (which
:func:`mesh_package_dirs` puts among the folders): ``package://pkg/rest`` as
``DIR/pkg/rest`` for each ``DIR`` of the folders; a relative path against each
``DIR``; ``file://`` and absolute paths as they are; other URLs not at all.

A folder given for a package may be the folder that holds the package (``.../src``,
holding ``panda_description/``: Pinocchio's own rule) or the package's folder itself
(``.../src/panda_description``, named like the package, as ROS finds it): for the latter,
:func:`mesh_package_dirs` adds its parent, so that Pinocchio finds the same files, and
:func:`resolve_mesh` looks there too.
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
    """Folders to search for the meshes of a URDF file, each once.

    In order: the ``extra`` folders (``--package-dir``), each followed by its parent when it is
    named like a ``package://NAME`` of the URDF (it is the package itself; Pinocchio looks for
    ``DIR/NAME/...``), the URDF's folder (for relative mesh paths), then for each
    ``package://NAME`` the nearest ancestor of the URDF holding a folder NAME (the usual
    ``NAME/urdf/robot.urdf`` layout).

    Args:
        urdf: the URDF file.
        extra: folders given by the user, searched first.
    """
    packages = _mesh_packages(urdf)
    dirs: list[str] = []
    for d in extra:
        folder = Path(d).expanduser().resolve()
        dirs.append(os.fspath(folder))
        if folder.name in packages:
            dirs.append(os.fspath(folder.parent))
    dirs.append(os.fspath(urdf.parent))
    for name in packages:
        for ancestor in urdf.parents:
            if (ancestor / name).is_dir():
                dirs.append(os.fspath(ancestor))
                break
    return tuple(dict.fromkeys(dirs))


def resolve_mesh(filename: str, dirs: Sequence[Path]) -> Path | None:
    """The mesh file, resolved as described in the module docstring, or None (used by the URDF check and the viewer)."""
    if filename.startswith("package://"):
        rest = filename.removeprefix("package://").lstrip("/")
        name = rest.split("/", 1)[0]
        candidates = [d / rest for d in dirs] + [d.parent / rest for d in dirs if d.name == name]
    elif filename.startswith("file://"):
        candidates = [Path(filename.removeprefix("file://"))]
    elif "://" in filename:
        return None
    elif Path(filename).is_absolute():
        candidates = [Path(filename)]
    else:
        candidates = [d / filename for d in dirs]
    return next((c for c in candidates if c.is_file()), None)


def _package_dir_hint(filename: str) -> str:
    """What to give ``--package-dir`` so that ``filename`` resolves."""
    if filename.startswith("package://"):
        name = filename.removeprefix("package://").lstrip("/").split("/", 1)[0]
        return f"give --package-dir DIR, DIR being the package folder {name!r} itself or the folder that holds it"
    if filename.startswith("file://") or Path(filename).is_absolute():
        return "the path is absolute: --package-dir cannot help, fix the path in the URDF"
    if "://" in filename:
        return "only package://, file:// and plain paths are read: fix the path in the URDF"
    return f"give --package-dir DIR, a folder that holds {filename}"


def missing_meshes_warning(
    missing: Sequence[tuple[str, str]], dirs: Sequence[Path], kind: str = "visual", consequence: str = ""
) -> str:
    """One line for all the meshes of a URDF that are not found: how many, the first, the folders searched, a hint.

    ``link 'l1': mesh 'package://ghost/x.stl' and 2 other visual meshes not found (searched A, B);
    give --package-dir DIR, ...; their visuals will be skipped``

    Args:
        missing: (link, filename) of each mesh not found, in the URDF's order (at least one).
        dirs: the folders searched (each named once, in order).
        kind: "visual" or "collision" (the URDF element).
        consequence: the last clause (default: the loader's "its/their visuals will be skipped").
    """
    link, filename = missing[0]
    searched = ", ".join(dict.fromkeys(str(d) for d in dirs)) or "no folder"
    others = len(missing) - 1
    what = "mesh" if kind == "visual" else f"{kind} mesh"
    more = f" and {others} other {kind} mesh{'es' if others > 1 else ''}" if others else ""
    tail = consequence or f"{'their' if others else 'its'} {kind}s will be skipped"
    hint = _package_dir_hint(filename)
    return f"link {link!r}: {what} {filename!r}{more} not found (searched {searched}); {hint}; {tail}"
