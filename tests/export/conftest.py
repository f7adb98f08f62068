"""Fixtures of the export tests: the test robots, their gains, and laws exported and compiled once per session."""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from urdf_text import joint, link, robot

from ctc.controller import Controller, make_controller
from ctc.export import CompiledLaw, compile_export, law_of_controller, write_export
from ctc.gains import Gains
from ctc.robot import Robot, load_robot

#: A tree of revolute (x, unaligned), prismatic (unaligned) and continuous (z, unaligned) joints, a fixed tool,
#: with URDF friction (damping, friction) on some joints: nq = 7, nv = 5.
MIXED = robot(
    link("base", inertial=False),
    link("a"),
    link("b", com="0.05 0 -0.1"),
    link("c"),
    link("d"),
    link("e", com="0.02 0.03 -0.1"),
    link("tool", mass=0.2),
    joint("ja", "base", "a", axis="1 0 0", extra='<dynamics damping="0.3" friction="0.2"/>'),
    joint("jb", "a", "b", axis="0.6 0 0.8"),
    joint("jc", "a", "c", kind="prismatic", axis="0 0.6 0.8", xyz="0.1 0.2 -0.3",
          extra='<dynamics damping="1.5" friction="0.5"/>'),
    joint("jd", "c", "d", kind="continuous", axis="0 0 1", xyz="0.1 0 -0.2", extra='<dynamics damping="0.1"/>'),
    joint("je", "d", "e", kind="continuous", axis="0.48 0.6 0.64", xyz="0 0.1 -0.2"),
    joint("jt", "e", "tool", kind="fixed", xyz="0 0 -0.1"),
)  # fmt: skip


def gains_for(robot: Robot) -> Gains:
    """Diagonal gains that differ per joint (the adaptive law needs them diagonal): ω_n 5 to 8 rad/s, ζ = 0.9."""
    wn = np.linspace(5.0, 8.0, robot.nv)
    return Gains.from_values(list(wn * wn), list(1.8 * wn), robot.nv)


def robot_from_text(text: str) -> Robot:
    """The robot of a URDF text, loaded with ctc's checks from a temporary file."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "mixed.urdf"
        path.write_text(text)
        return load_robot(path)


@pytest.fixture(scope="session")
def robots() -> dict[str, Robot]:
    """The three test robots: the paper's arm, a 6-DoF arm (UR5), the mixed tree (continuous and prismatic)."""
    return {"two_link": load_robot("two_link"), "ur5": load_robot("ur5"), "mixed": robot_from_text(MIXED)}


@pytest.fixture(scope="session")
def mixed_urdf() -> str:
    """The mixed tree's URDF text."""
    return MIXED


@pytest.fixture(scope="session")
def gains() -> Callable[[Robot], Gains]:
    """The tests' diagonal gains of a robot: ω_n from 5 to 8 rad/s along the joints, ζ = 0.9."""
    return gains_for


@pytest.fixture(scope="session")
def compiled(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., tuple[Controller, CompiledLaw]]:
    """A function (robot, kind, compensation=None, **law options) -> (controller, compiled law), each built once."""
    cache: dict[tuple, tuple[Controller, CompiledLaw]] = {}

    def make(robot: Robot, kind: str, compensation: str | None = None, **options: object):
        key = (id(robot), kind, compensation, tuple(sorted(options.items())))
        if key not in cache:
            controller = make_controller(kind, robot, gains_for(robot), friction_compensation=compensation)
            period = float(options.pop("period", 1e-3))  # type: ignore[arg-type]
            law = law_of_controller(controller, period=period, **options)  # type: ignore[arg-type]
            folder = tmp_path_factory.mktemp(f"law-{kind}")
            write_export(law, folder)
            cache[key] = (controller, compile_export(folder, folder / "libctc_law.so"))
        return cache[key]

    return make
