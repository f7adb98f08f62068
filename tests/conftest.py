"""Shared fixtures: the Table 1 robot and helpers for random states."""

from __future__ import annotations

import numpy as np
import pytest

from ctc.robot import Robot, load_robot


@pytest.fixture(scope="session")
def two_link() -> Robot:
    """The paper's arm, loaded by name (robots/two_link.urdf, |g| = 9.8)."""
    return load_robot("two_link")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator (same draws in every run)."""
    return np.random.default_rng(20261213)
