"""The package's public face: sorted exports, a version, and no optional imports at import time."""

from __future__ import annotations

import subprocess
import sys

import ctc


def test_public_names_are_sorted_and_importable():
    """__all__ is sorted (constants, classes, functions; ruff's RUF022 order) and every name in it exists."""

    def kind(name: str) -> tuple[int, str]:
        return (0 if name.isupper() else 1 if name[0].isupper() else 2, name)

    assert ctc.__all__ == sorted(ctc.__all__, key=kind)
    assert len(set(ctc.__all__)) == len(ctc.__all__)
    assert all(hasattr(ctc, name) for name in ctc.__all__)
    assert ctc.__version__


def test_core_does_not_import_viewer_or_plotting():
    """`import ctc` loads neither meshcat nor matplotlib (they are imported when used)."""
    code = "import sys, ctc; print('meshcat' in sys.modules, 'matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_the_version_is_the_one_pip_installed_from_pyproject():
    """ctc.__version__ (a constant, read by `ctc --version` without importing anything) = pyproject's = the wheel's."""
    import tomllib
    from importlib.metadata import version
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).resolve().parents[2] / "pyproject.toml").read_text())
    assert ctc.__version__ == pyproject["project"]["version"] == version("ctc")


def test_the_parser_imports_no_library():
    """Building the `ctc` parser (`ctc --version`, `--help`, any usage) loads no library.

    Neither numpy nor Pinocchio, scipy, matplotlib, pyarrow or importlib.metadata: they come with the command that
    runs (`ctc --version` took 0.72 s, 6x `python -c "import numpy"`, before; 0.07 s after).
    """
    code = (
        "import sys; from ctc.cli import build_parser; build_parser(); "
        "print(sorted(m for m in ('numpy', 'pinocchio', 'scipy', 'matplotlib', 'pyarrow', 'importlib.metadata') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
