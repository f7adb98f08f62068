"""Pinocchio's ``MeshcatVisualizer`` without the cost of the Viser visualizer beside it (issue 25, item 4).

``import pinocchio.visualize`` imports every visualizer Pinocchio has, and its Viser one imports
``trimesh`` (here: a dependency of yourdfpy), which imports ``scipy.spatial``: 1.0 s of the 1.7 s that
the paper run's HTML animation took, for a module the animation never uses. :func:`meshcat_visualizer`
imports the package with that one submodule stood in for by a placeholder, then removes the
placeholder: ``pinocchio.visualize.ViserVisualizer`` is imported, for real, the first time someone
asks for it (a module ``__getattr__``), and ``import pinocchio.visualize.viser_visualizer`` works as
before. When ``pinocchio.visualize`` was imported already, nothing is replaced.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pinocchio.visualize import MeshcatVisualizer

__all__ = ["meshcat_visualizer"]

_PACKAGE = "pinocchio.visualize"
_VISER = "pinocchio.visualize.viser_visualizer"


def _viser_on_demand(name: str) -> Any:
    """``pinocchio.visualize.ViserVisualizer``, imported when first asked for (the package's ``__getattr__``)."""
    if name != "ViserVisualizer":
        raise AttributeError(f"module {_PACKAGE!r} has no attribute {name!r}")
    module = sys.modules[_PACKAGE]
    value = importlib.import_module(_VISER).ViserVisualizer
    setattr(module, name, value)
    return value


def _import_without_viser() -> None:
    if _PACKAGE in sys.modules:
        return
    placeholder = types.ModuleType(_VISER)
    placeholder.ViserVisualizer = None  # type: ignore[attr-defined]
    sys.modules[_VISER] = placeholder
    try:
        package = importlib.import_module(_PACKAGE)
    finally:
        if sys.modules.get(_VISER) is placeholder:
            del sys.modules[_VISER]
    if getattr(package, "ViserVisualizer", 0) is None:  # the placeholder's: asked for later, imported then
        delattr(package, "ViserVisualizer")
        setattr(package, "__getattr__", _viser_on_demand)  # noqa: B010 - a module attribute mypy cannot see
    if getattr(package, "viser_visualizer", None) is placeholder:
        delattr(package, "viser_visualizer")


def meshcat_visualizer() -> type[MeshcatVisualizer]:
    """Pinocchio's ``MeshcatVisualizer`` class (module docstring: what is not imported with it)."""
    _import_without_viser()
    from pinocchio.visualize import MeshcatVisualizer

    return MeshcatVisualizer
