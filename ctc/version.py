"""The version of ctc, a constant: ``ctc --version`` imports nothing to say it.

tests/core/test_package.py checks that it is the version ``pip install`` wrote from pyproject.toml.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
