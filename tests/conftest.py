"""Shared fixtures: the Table 1 robot and helpers for random states."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import settings

from ctc.robot import Robot, load_robot

# CI replays the same generated examples every run (derandomized); a developer's run explores new ones.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """A browser test is also a slow one (Chromium renders for seconds): ``-m "not slow"`` leaves it out."""
    for item in items:
        if item.get_closest_marker("browser") is not None:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(scope="session", autouse=True)
def generated_cache(tmp_path_factory: pytest.TempPathFactory):
    """Engine "generated" compiles into this session's own cache folder ($CTC_CACHE), never the user's."""
    before = os.environ.get("CTC_CACHE")
    folder = tmp_path_factory.mktemp("ctc-cache")
    os.environ["CTC_CACHE"] = str(folder)
    yield folder
    if before is None:
        os.environ.pop("CTC_CACHE", None)
    else:
        os.environ["CTC_CACHE"] = before


@pytest.fixture(scope="session")
def two_link() -> Robot:
    """The paper's arm, loaded by name (robots/two_link.urdf, |g| = 9.8)."""
    return load_robot("two_link")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded random generator (same draws in every run)."""
    return np.random.default_rng(20261213)
