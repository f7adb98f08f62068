"""The HTML animation does not import Pinocchio's Viser visualizer (trimesh, scipy.spatial), which it never uses."""

from __future__ import annotations

import subprocess
import sys

CHILD = """
import sys
{before}
from ctc.viz.pin_meshcat import meshcat_visualizer
cls = meshcat_visualizer()
print(cls.__module__, cls.__name__)
print("trimesh" in sys.modules, "pinocchio.visualize.viser_visualizer" in sys.modules)
import pinocchio.visualize as package
viser = package.ViserVisualizer  # asked for: imported then, for real
print(viser.__module__, viser.__name__, "trimesh" in sys.modules)
from pinocchio.visualize.viser_visualizer import ViserVisualizer
print(ViserVisualizer is viser)
"""


def _child(before: str = "") -> list[str]:
    done = subprocess.run([sys.executable, "-c", CHILD.format(before=before)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return done.stdout.split("\n")


def test_meshcat_visualizer_is_pinocchios_and_comes_without_viser_or_trimesh():
    lines = _child()
    assert lines[0] == "pinocchio.visualize.meshcat_visualizer MeshcatVisualizer"
    assert lines[1] == "False False"
    assert lines[2] == "pinocchio.visualize.viser_visualizer ViserVisualizer True"  # imported when asked for
    assert lines[3] == "True"


def test_a_package_imported_before_is_left_as_it_was():
    lines = _child("import pinocchio.visualize")
    assert lines[1] == "True True"  # Pinocchio's own import brought them: nothing replaced
    assert lines[3] == "True"


def test_the_animation_page_is_written_without_trimesh(tmp_path):
    code = (
        "import sys, ctc\n"
        "from ctc.viz.viewer import scene_html\n"
        "robot = ctc.load_robot('two_link')\n"
        "r = ctc.simulate(robot, duration=0.1)\n"
        "page = scene_html(robot, r.t, r.q, None)\n"
        "print('trimesh' in sys.modules, 'three' in page.lower() or 'meshcat' in page.lower())\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[0] == "False True"
