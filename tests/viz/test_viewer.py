"""The meshcat viewer: visual geometry, camera, exported HTML rendered by a real browser, live server."""

from __future__ import annotations

import gc
import html.parser
import os
import re
import socket
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from browser import changed_fraction, color_pixels, screenshot
from lxml import etree

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.robot import Robot, load_robot
from ctc.two_link.params import TABLE1
from ctc.viz import viewer
from ctc.viz.camera import CAMERA_ASPECT, CAMERA_FOV_DEG, camera_for, tool_positions
from ctc.viz.geometry import visual_model
from ctc.viz.record import frame_indices
from ctc.viz.server import BRIDGE_SCRIPT, LocalScene, import_meshcat

PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]


def motion(duration: float = 4.0, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth two-link run: q_des sinusoids, q lagging by a decaying offset (t (N,), q, q_des (N, 2))."""
    t = np.arange(0.0, duration + dt / 2, dt)
    q_des = np.stack([0.9 * np.sin(2 * np.pi * t / duration), 1.2 * np.sin(4 * np.pi * t / duration)], axis=1)
    q = q_des + np.array([0.3, -0.3]) * np.exp(-t / duration)[:, None]
    return t, q, q_des


def empty_scene_html(path: Path, robot: Robot, q: np.ndarray, q_des: np.ndarray) -> Path:
    """The same camera and background as the robot's page, with nothing in it."""
    vis = import_meshcat().Visualizer(window=LocalScene())
    viewer.style_scene(vis)
    idx = frame_indices(np.arange(len(q)) * 1e-3, 30.0)
    viewer.set_camera(vis, camera_for(robot, q[idx], q_des[idx]))
    path.write_text(vis.static_html(), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def page(tmp_path_factory, two_link) -> Path:
    """The two-link's exported page of :func:`motion`."""
    t, q, q_des = motion()
    return viewer.export_html(two_link, t, q, q_des, tmp_path_factory.mktemp("page") / "run.html")


@pytest.fixture(scope="module")
def shots(tmp_path_factory, two_link, page):
    """Screenshots of the two-link's exported page at two animation times, and of the empty scene."""
    tmp = tmp_path_factory.mktemp("shots")
    _, q, q_des = motion()
    empty = empty_scene_html(tmp / "empty.html", two_link, q, q_des)
    return {
        "early": screenshot(page.as_uri(), tmp, "early", 300),
        "late": screenshot(page.as_uri(), tmp, "late", 2500),
        "empty": screenshot(empty.as_uri(), tmp, "empty", 300),
    }


@pytest.mark.browser
def test_browser_shows_robot_ghost_and_paths(shots):
    """Chromium renders the exported file offline: the arm's two link colors and the green ghost show."""
    robot_vs_empty = changed_fraction(shots["early"], shots["empty"])
    assert robot_vs_empty > 0.03, f"only {robot_vs_empty:.1%} of the pixels differ from the empty scene"
    img = shots["early"]
    link1, link2 = (0.2, 0.4, 0.8), (0.9, 0.5, 0.1)  # URDF colors of robots/two_link.urdf
    assert color_pixels(img, link1) > 1000
    assert color_pixels(img, link2) > 1000
    greenish = (img[..., 1] > img[..., 0] + 25) & (img[..., 1] > img[..., 2] + 25)
    assert int(greenish.sum()) > 3500  # ghost and desired path (the thin path alone gives about 1800)
    assert color_pixels(shots["empty"], link2) < 50


@pytest.mark.browser
def test_browser_animation_moves_the_arm(shots):
    """Screenshots after 0.3 s and 2.5 s of playback differ: the arm moves."""
    moved = changed_fraction(shots["early"], shots["late"])
    assert moved > 0.01, f"only {moved:.1%} of the pixels changed between t = 0.3 s and t = 2.5 s"


def test_exported_file_fetches_nothing(page):
    """The page has no http(s) reference to fetch: no src/href but data:, only the XHTML namespace name."""
    text = page.read_text(encoding="utf-8")
    urls = set(re.findall(r"https?://[^\s\"'<>)]*", text))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls  # a namespace identifier, never fetched

    refs: list[str] = []

    class Refs(html.parser.HTMLParser):
        def handle_starttag(self, tag, attrs):
            refs.extend(v for k, v in attrs if k in ("src", "href") and v)

    Refs().feed(text)
    assert all(r.startswith("data:") for r in refs), refs
    assert len(text) < 3e6  # a few MB at most for the two-link


# ---------------------------------------------------------------- live server on loopback


def _listening(port: int) -> list[str]:
    """Local addresses listening on ``port`` (IPv4 and IPv6), from /proc/net/tcp*."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                addr, hexport = local.split(":")
                if state == "0A" and int(hexport, 16) == port:  # 0A = LISTEN
                    found.append(addr)
    return found


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_live_viewer_serves_on_loopback_and_stops(two_link, tmp_path, capsys):
    """The live server listens on 127.0.0.1 only, a browser sees the run there, and close() ends the process."""
    t, q, q_des = motion()
    with viewer.LiveViewer() as live:
        assert f"open {live.url}" in capsys.readouterr().out
        web_port = int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", live.url).group(1))
        zmq_port = int(re.fullmatch(r"tcp://127\.0\.0\.1:(\d+)", live.zmq_url).group(1))
        for port in (web_port, zmq_port):
            assert _listening(port) == ["0100007F"], f"port {port}: {_listening(port)}"  # 127.0.0.1 only
        live.show(two_link, t, q, q_des)
        img = screenshot(live.url, tmp_path, "live", 1500, offline=False)
        pid = live.pid
    empty = screenshot(empty_scene_html(tmp_path / "empty.html", two_link, q, q_des).as_uri(), tmp_path, "e", 300)
    assert changed_fraction(img, empty) > 0.03
    assert color_pixels(img, (0.9, 0.5, 0.1)) > 1000
    assert not live.running and _gone(pid)
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", web_port), timeout=2).close()


def test_live_viewer_stops_when_forgotten():
    """A LiveViewer dropped without close() still ends its server process."""
    live = viewer.LiveViewer(print_url=False)
    pid = live.pid
    del live
    gc.collect()
    assert _gone(pid)


def _server_children() -> list[int]:
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == os.getpid() and bytes(BRIDGE_SCRIPT) in cmdline.split(b"\0"):
            pids.append(int(entry.name))
    return pids


@pytest.mark.parametrize("stop", [lambda: None, KeyboardInterrupt])
def test_view_arrays_writes_html_and_serves_until_wait_returns(two_link, tmp_path, stop):
    """view_arrays writes the file, runs the server while wait() blocks, and stops it on return or Ctrl-C."""
    t, q, q_des = motion(1.0)
    seen: list[list[int]] = []

    def wait():
        seen.append(_server_children())
        if stop is KeyboardInterrupt:
            raise KeyboardInterrupt
        return stop()

    out = viewer.view_arrays(two_link, t, q, q_des, html=tmp_path / "sub" / "run.html", live=True, wait=wait)
    assert out == (tmp_path / "sub" / "run.html").resolve() and out.stat().st_size > 100_000
    assert len(seen) == 1 and len(seen[0]) == 1
    assert _gone(seen[0][0]) and _server_children() == []


# ---------------------------------------------------------------- scene content


def _scene(robot, t, q, q_des=None, **kw) -> LocalScene:
    scene = LocalScene()
    viewer.build_scene(import_meshcat().Visualizer(window=scene), robot, t, q, q_des, **kw)
    return scene


def _animation(scene) -> list[dict]:
    import umsgpack

    return umsgpack.unpackb(scene.tree.animation)["animations"]


@pytest.mark.parametrize("rate", [1.0, 0.25])
def test_animation_plays_at_the_chosen_rate(two_link, rate):
    """Playback lasts (t_end − t_0) / rate: frames every 1/fps of record time, clip at fps·rate."""
    t, q, q_des = motion(2.0)
    t = t + 5.0  # the record need not start at 0
    clips = _animation(_scene(two_link, t, q, q_des, fps=25, rate=rate))
    assert len(clips) == 8  # 2 links x (rod, sphere) for the robot and for the ghost
    for clip in clips:
        c = clip["clip"]
        last_key = max(k["time"] for track in c["tracks"] for k in track["keys"])
        assert last_key == 50  # frames 0..50 at 25 fps over 2 s of record
        assert last_key / c["fps"] == pytest.approx(2.0 / rate, rel=1e-12)


def test_without_desired_motion_there_is_no_ghost(two_link):
    """q_des=None: only the robot is animated."""
    t, q, _ = motion(1.0)
    clips = _animation(_scene(two_link, t, q))
    assert sorted({c["path"].split("/")[2] for c in clips}) == ["robot"]


def test_frame_indices_are_the_nearest_samples():
    """Frames sit on the grid t0 + k/fps; each takes the record sample nearest to its time."""
    t = np.arange(2001) * 1e-3
    assert np.array_equal(frame_indices(t, 30.0), np.rint(np.arange(61) / 30 / 1e-3).astype(int))
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.001, 0.05, 300))
    idx = frame_indices(t, 24.0)
    grid = t[0] + np.arange(len(idx)) / 24.0
    assert grid[-1] <= t[-1] < grid[-1] + 1 / 24.0
    brute = np.abs(t[None, :] - grid[:, None]).argmin(axis=1)
    assert np.array_equal(idx, brute)
    assert np.array_equal(frame_indices(np.array([3.0]), 30.0), [0])  # a one-sample record: one frame


def test_bad_records_are_refused(two_link):
    """Wrong shapes, non-finite values and a non-positive rate raise errors naming the array and first bad sample."""
    t, q, q_des = motion(1.0)
    with pytest.raises(InvalidTrajectory, match=r"q: expected shape \(1001, 2\).*got \(1001, 3\)"):
        viewer.scene_html(two_link, t, np.zeros((len(t), 3)))
    with pytest.raises(InvalidTrajectory, match=r"q_des: expected shape"):
        viewer.scene_html(two_link, t, q, q_des[:-1])
    with pytest.raises(
        InvalidTrajectory, match=r"^q\[501, 0\] = nan at t = 0\.501 s: expected finite joint positions$"
    ):
        viewer.scene_html(two_link, t, np.where(t[:, None] > 0.5, np.nan, q))
    with pytest.raises(InvalidTrajectory, match=r"^q_des\[3, 1\] = inf at t = 0\.003 s"):
        viewer.scene_html(two_link, t, q, np.where((t[:, None] == t[3]) & [False, True], np.inf, q_des))
    with pytest.raises(InvalidConfig, match=r"'rate'.*got 0.0"):
        viewer.scene_html(two_link, t, q, rate=0.0)
    with pytest.raises(
        InvalidTrajectory, match=r"^t: expected a 1-D array of at least one sample time \[s\], got shape \(0,\)$"
    ):
        viewer.scene_html(two_link, [], np.zeros((0, 2)))
    with pytest.raises(InvalidTrajectory, match=r"^t: expected an array of numbers, got str$"):
        viewer.scene_html(two_link, "soon", q)


@pytest.mark.parametrize(
    ("k", "value", "words"),
    [
        (10, 0.0085, r"^t\[10\] = 0\.0085 s is not after t\[9\] = 0\.009 s: expected increasing sample times$"),
        (11, 0.010, r"^t\[11\] = 0\.01 s is not after t\[10\] = 0\.01 s"),  # a repeated time
        (7, np.nan, r"^t\[7\] = nan: expected finite sample times \[s\]$"),
        (0, -np.inf, r"^t\[0\] = -inf: expected finite sample times"),
    ],
)
def test_tampered_times_name_the_first_bad_sample(two_link, k, value, words):
    """A time that is non-finite or does not increase is refused before any page or server, naming t[k] (and t[k-1])."""
    _, q, q_des = motion(0.1)
    t = np.arange(len(q)) / 1000.0
    t[k] = value
    calls = []
    with pytest.raises(InvalidTrajectory, match=words):
        viewer.view_arrays(two_link, t, q, q_des, live=True, wait=lambda: calls.append(1))
    assert calls == [] and _server_children() == []  # refused before the server started


def test_notebook_cell_holds_the_page(two_link):
    """show_inline returns an IPython HTML object with the whole page in an iframe's srcdoc."""
    t, q, q_des = motion(0.5)
    cell = viewer.show_inline(two_link, t, q, q_des, height=300)
    assert '<iframe srcdoc="' in cell.data and "height: 300px" in cell.data
    assert "MeshCat.Viewer" in cell.data and "&quot;" in cell.data


def test_importing_the_viewer_does_not_import_meshcat():
    """The viewer modules import meshcat only when a scene is built."""
    modules = "ctc.viz.viewer, ctc.viz.geometry, ctc.viz.camera, ctc.viz.skeleton, ctc.viz.server"
    code = f"import sys, {modules}; print([m for m in sys.modules if m.startswith('meshcat')])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------- geometry and camera


def test_tool_path_of_the_two_link_matches_the_closed_form(two_link, rng):
    """The end-effector path is the tip of the paper's arm: l1, l2 along −z, rotating about y."""
    q = rng.uniform(-np.pi, np.pi, (20, 2))
    l1, l2 = TABLE1.l1, TABLE1.l2
    tip = np.stack(
        [
            -(l1 * np.sin(q[:, 0]) + l2 * np.sin(q[:, 0] + q[:, 1])),
            np.zeros(len(q)),
            -(l1 * np.cos(q[:, 0]) + l2 * np.cos(q[:, 0] + q[:, 1])),
        ],
        axis=1,
    )
    assert np.allclose(tool_positions(two_link, q), tip, atol=1e-12)


def _project(camera, points):
    forward = camera.target - camera.position
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - camera.position
    depth = rel @ forward
    tan = np.tan(np.radians(CAMERA_FOV_DEG) / 2)
    return (rel @ right) / depth / (tan * CAMERA_ASPECT), (rel @ up) / depth / tan, depth  # in [-1, 1] if seen


@pytest.mark.parametrize("name", ["two_link", "ur5"])
def test_camera_frames_the_whole_motion_and_fills_the_picture(name):
    """Every joint and tool position of the run is in the picture, and the run spans over half of it."""
    robot = load_robot(name)
    t = np.linspace(0, 1, 31)
    q = robot.q_ref + np.outer(np.sin(2 * np.pi * t), 0.8 * np.ones(robot.nq))
    cam = camera_for(robot, q)
    data = robot.data()
    points = []
    for qk in q:
        pin.forwardKinematics(robot.model, data, qk)
        points += [data.oMi[j].translation.copy() for j in range(robot.model.njoints)]
    points = np.vstack([points, tool_positions(robot, q)])  # tool path: checked against the closed form above
    x, y, depth = _project(cam, points)
    assert np.all(depth > 0.05)
    assert np.all(np.abs(x) < 0.95) and np.all(np.abs(y) < 0.95)
    assert max(np.ptp(x), np.ptp(y)) > 1.0  # spans over half the width or height
    if name == "two_link":  # planar arm in x-z: the camera looks across the plane (along +y)
        d = (cam.target - cam.position) / np.linalg.norm(cam.target - cam.position)
        assert d[1] > 0.9


def test_two_link_visuals_are_its_four_shapes(two_link):
    """The two-link shows a rod and a joint sphere per link, on joints 1 and 2."""
    geom = visual_model(two_link)
    assert [(g.name, g.parentJoint, type(g.geometry).__name__) for g in geom.geometryObjects] == [
        ("link1_0", 1, "Cylinder"),
        ("link1_1", 1, "Sphere"),
        ("link2_0", 2, "Cylinder"),
        ("link2_1", 2, "Sphere"),
    ]


def _visual_count(urdf: Path) -> int:
    return len(etree.parse(str(urdf)).getroot().findall("link/visual"))


@pytest.mark.parametrize(("name", "lock"), [("panda", PANDA_FINGERS), ("ur5", [])])
def test_example_robot_meshes_load_on_the_reduced_model(name, lock):
    """Every <visual> mesh of panda (fingers locked) and ur5 loads, on a joint of the model used."""
    robot = load_robot(name, lock=lock)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        geom = visual_model(robot)
    assert geom.ngeoms == _visual_count(robot.urdf_path) > 5
    for g in geom.geometryObjects:
        assert 0 <= g.parentJoint < robot.model.njoints
        assert g.geometry.num_tris > 100 and g.meshPath == "" and np.all(g.meshScale == 1)


@pytest.mark.browser
@pytest.mark.slow
def test_panda_page_renders_in_the_browser(tmp_path):
    """The panda's meshes (robot and ghost) render in Chromium, and the page stays under 15 MB."""
    robot = load_robot("panda", lock=PANDA_FINGERS)
    t = np.linspace(0, 2, 2001)
    q_des = robot.q_ref + np.outer(np.sin(np.pi * t), 0.5 * np.ones(robot.nq))
    q = q_des + 0.3 * np.exp(-2 * t)[:, None]
    page = viewer.export_html(robot, t, q, q_des, tmp_path / "panda.html")
    assert page.stat().st_size < 15e6
    img = screenshot(page.as_uri(), tmp_path, "panda", None)  # at load: a virtual-time budget hangs under load
    empty = screenshot(empty_scene_html(tmp_path / "e.html", robot, q, q_des).as_uri(), tmp_path, "pe", None)
    assert changed_fraction(img, empty) > 0.02


def _urdf(tmp_path: Path, visual2: str) -> Path:
    path = tmp_path / "arm.urdf"
    path.write_text(
        f"""<robot name="arm"><link name="base"/>
  <link name="l1"><visual><geometry><box size="0.1 0.1 0.3"/></geometry></visual>
    <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="l2">{visual2}
    <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
</robot>"""
    )
    return path


def test_missing_mesh_warns_and_keeps_the_rest(tmp_path):
    """A mesh file that does not exist is named in a warning; the other links still show, and export works."""
    urdf = _urdf(tmp_path, '<visual><geometry><mesh filename="meshes/missing.stl"/></geometry></visual>')
    robot = load_robot(urdf)
    with pytest.warns(UserWarning, match=r"link 'l2': mesh 'meshes/missing.stl' not found"):
        geom = visual_model(robot)
    assert [type(g.geometry).__name__ for g in geom.geometryObjects] == ["Box"]
    t = np.linspace(0, 1, 11)
    with pytest.warns(UserWarning, match="missing.stl"):
        assert viewer.export_html(robot, t, np.zeros((11, 2)), path=tmp_path / "a.html").is_file()


def test_robot_without_urdf_warns_and_exports(two_link, tmp_path):
    """No URDF behind the model: a warning, the page is still written (with the skeleton, see test_geometry_choice)."""
    robot = Robot(model=two_link.model, name="bare", source="memory", tool_frame="tool")
    with pytest.warns(UserWarning, match="no URDF"):
        assert viewer.export_html(robot, np.array([0.0, 1.0]), np.zeros((2, 2)), path=tmp_path / "b.html").is_file()


def test_mesh_scale_is_applied_once(tmp_path):
    """A mesh with scale 2 is shown at twice its file size, not four times (Pinocchio pre-scales it)."""
    rel = Path("ur_description", "meshes", "ur5", "collision", "base.stl")
    dirs = [Path(d) for d in load_robot("ur5").package_dirs]
    stl = next(d / rel for d in dirs + [d / "example-robot-data" / "robots" for d in dirs] if (d / rel).is_file())
    extents = {}
    for s in (1, 2):
        mesh_xml = f'<mesh filename="{stl}" scale="{s} {s} {s}"/>'
        robot = load_robot(_urdf(tmp_path, f"<visual><geometry>{mesh_xml}</geometry></visual>"))
        mesh = visual_model(robot).geometryObjects[1]
        assert np.all(mesh.meshScale == 1)  # the transform meshcat gets carries no extra scale
        extents[s] = np.ptp(mesh.geometry.vertices(), axis=0)
    assert np.allclose(extents[2], 2 * extents[1], rtol=1e-6)
