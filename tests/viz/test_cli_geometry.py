"""``--geometry`` and ``--package-dir`` on ``ctc simulate --html`` and ``ctc view``: what pages draw, what is said."""

from __future__ import annotations

from pathlib import Path

import pytest
from visual_arms import chain_urdf, scene_objects, stl_box

from ctc.cli import main

ROBOT = "/meshcat/robot/visuals/"
COLLISION = "the <collision> geometry instead"


def ghost_mesh(i: int) -> str:
    """Link ``l{i}``'s visual: ``package://ghost/meshes/l{i}.stl``."""
    return f'<visual><geometry><mesh filename="package://ghost/meshes/l{i}.stl"/></geometry></visual>'


def boxes(i: int) -> str:
    """A collision box of link ``l{i}``."""
    return f'<collision><geometry><box size="0.05 0.05 {0.1 * i:g}"/></geometry></collision>'


def cli(capsys, *argv: str) -> tuple[int, str, list[str]]:
    """Run ``ctc ARGV`` in this process; (exit code, stdout, stderr lines)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err.splitlines()


def drawn(html: Path) -> list[str]:
    """The names of the robot's objects in a written page (below ``robot/visuals/``)."""
    objects = scene_objects(html.read_text(encoding="utf-8"))
    return sorted(p.removeprefix(ROBOT) for p in objects if p.startswith(ROBOT))


def short_run(out: Path, *argv: str) -> list[str]:
    """``simulate`` flags of a 50 ms run into ``out``, no figures, the record as npz (no Parquet writer needed)."""
    return ["--duration", "0.05", "--no-figures", "--record", "npz", "--out", str(out), *argv]


@pytest.fixture
def meshless(tmp_path) -> Path:
    """The chain whose three visual meshes are in a package 'ghost' that is nowhere, with collision boxes."""
    (tmp_path / "robot").mkdir()
    return chain_urdf(tmp_path / "robot", lambda i: ghost_mesh(i) + boxes(i))


def test_simulate_html_of_a_meshless_robot_draws_its_collision_boxes(meshless, tmp_path, capsys):
    """`ctc simulate --html`: the page draws the 3 collision boxes; one line for the 3 meshes, one for the choice."""
    out = tmp_path / "run"
    code, _, err = cli(capsys, "simulate", "--robot", str(meshless), *short_run(out, "--html", str(out / "a.html")))
    assert code == 0
    assert drawn(out / "a.html") == ["l1_0", "l2_0", "l3_0"]
    mesh_lines = [line for line in err if "not found" in line]
    assert len(mesh_lines) == 1 and "'package://ghost/meshes/l1.stl' and 2 other visual meshes" in mesh_lines[0]
    assert "--package-dir" in mesh_lines[0]
    said = (
        f"ctc simulate: warning: {meshless}: none of its 3 <visual> loads: the animation shows the <collision> geometry"
    )
    assert [line for line in err if "the animation shows" in line] == [f"{said} instead"]
    assert len(err) == 2


@pytest.fixture
def run_dir(meshless, tmp_path, capsys) -> Path:
    """A run of the meshless chain, without an animation."""
    out = tmp_path / "run"
    assert main(["simulate", "--robot", str(meshless), *short_run(out, "--quiet")]) == 0
    capsys.readouterr()
    return out


@pytest.mark.parametrize(
    ("geometry", "names"),
    [
        ("collision", ["l1_0", "l2_0", "l3_0"]),
        ("skeleton", ["skeleton/bone/j1", "skeleton/bone/j2", "skeleton/bone/j3"]),
    ],
)
def test_view_draws_the_geometry_asked_for(run_dir, capsys, geometry, names):
    """`ctc view --geometry collision|skeleton`: the page draws those objects, and no line says a fallback."""
    code, _, err = cli(capsys, "view", str(run_dir), "--html", str(run_dir / "b.html"), "--geometry", geometry)
    assert code == 0
    assert [n for n in drawn(run_dir / "b.html") if "/" not in n or n.startswith("skeleton/bone/")] == names
    assert not [line for line in err if "the animation shows" in line]


@pytest.mark.parametrize("form", ["holding", "itself"])
def test_view_package_dir_brings_the_meshes_back(run_dir, tmp_path, capsys, form):
    """`ctc view --package-dir ws` or `ws/ghost` (the package itself): the page draws the 3 meshes, nothing said."""
    for i in (1, 2, 3):
        stl_box(tmp_path / "ws" / "ghost" / "meshes" / f"l{i}.stl", (0.03, 0.03, 0.01 * i))
    folder = tmp_path / "ws" if form == "holding" else tmp_path / "ws" / "ghost"
    page = run_dir / "c.html"
    code, _, err = cli(capsys, "view", str(run_dir), "--html", str(page), "--package-dir", str(folder))
    assert (code, err) == (0, [])
    objects = scene_objects(page.read_text(encoding="utf-8"))
    meshes = {p: o for p, o in objects.items() if p.startswith(ROBOT)}
    assert sorted(meshes) == [f"{ROBOT}l{i}_0" for i in (1, 2, 3)]
    assert all(o["geometries"][0]["type"] == "BufferGeometry" for o in meshes.values())  # triangles, not boxes


@pytest.mark.parametrize("command", ["view", "simulate"])
def test_a_bad_geometry_is_one_line_and_exit_2(run_dir, tmp_path, capsys, command):
    """--geometry bogus: exit 2, one line naming it and the valid values, no traceback, no page written."""
    page = tmp_path / "x.html"
    if command == "view":
        argv = ["view", str(run_dir), "--html", str(page), "--geometry", "bogus"]
    else:
        argv = ["simulate", *short_run(tmp_path / "other", "--html", str(page), "--geometry", "bogus")]
    code, _, err = cli(capsys, *argv)
    assert code == 2
    assert err == [
        f"ctc {command}: error: config 'geometry': expected what the animation draws, got 'bogus' "
        "(valid: visual, collision, skeleton)"
    ]
    assert not page.exists() and not (tmp_path / "other").exists()


@pytest.mark.parametrize("command", ["view", "simulate"])
def test_a_missing_package_dir_is_one_line_and_exit_2(run_dir, tmp_path, capsys, command):
    """--package-dir of a folder that does not exist: exit 2, one line naming that folder, no page written."""
    page, nowhere = tmp_path / "x.html", tmp_path / "nowhere"
    if command == "view":
        argv = ["view", str(run_dir), "--html", str(page), "--package-dir", str(nowhere)]
    else:
        argv = ["simulate", *short_run(tmp_path / "other", "--html", str(page), "--package-dir", str(nowhere))]
    code, _, err = cli(capsys, *argv)
    assert (code, err) == (2, [f"ctc {command}: error: {nowhere}: package dir (--package-dir): no such folder"])
    assert not page.exists()
