"""Meshcat animation of a run: the robot, a translucent ghost of the desired motion, and end-effector paths.

The scene is built with Pinocchio's ``pin.visualize.MeshcatVisualizer`` from a record of plain arrays
``t`` (N,) [s], ``q`` (N, nq) and optionally ``q_des`` (N, nq), the fields of a simulation result.
Frames are taken from the record on a uniform grid at ``fps`` and stored as one meshcat animation,
which the browser plays at true speed times ``rate`` (its "Animations" panel can replay and scrub).

- :func:`export_html` writes one self-contained HTML file (no server, no network; opens by double-click).
- :class:`LiveViewer` / :func:`play` start a meshcat server bound to 127.0.0.1 and show the run there.
- :func:`view_arrays` is what ``ctc simulate --view/--html`` and ``ctc view RESULT_DIR`` call.
- In a notebook, the same animation shows inline::

      from ctc.viz.viewer import show_inline
      show_inline(robot, result.t, result.q, result.q_des)   # last line of the cell

Every function that builds a scene takes ``geometry``, what is drawn of the robot: ``"visual"`` (the
default), ``"collision"`` or ``"skeleton"``, with the fallbacks of :func:`ctc.viz.geometry.shown_geometry`
(a robot without meshes shows its collision geometry or its kinematic skeleton, never nothing); and
``warn``, a callable that receives each warning once, as one line (the meshes that cannot be found or
read, a fallback taken, geometry Pinocchio cannot show); without it they go to Python's
:func:`warnings.warn`. Nothing here prints a warning itself.

meshcat is imported only when a scene is built, never when this module is imported.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ctc.exceptions import InvalidConfig, InvalidTrajectory
from ctc.names import GeometryKind
from ctc.viz.camera import Camera, camera_for, tool_positions
from ctc.viz.geometry import Warn, check_geometry, python_warning, shown_geometry
from ctc.viz.record import check_record, frame_indices
from ctc.viz.server import LocalScene, LoopbackServer, import_meshcat

if TYPE_CHECKING:
    from IPython.display import HTML
    from meshcat import Visualizer
    from meshcat.geometry import MeshPhongMaterial
    from pinocchio.visualize import MeshcatVisualizer

    from ctc.record.result import SimulationResult
    from ctc.robot import Robot

__all__ = [
    "Camera",
    "LiveViewer",
    "Warn",
    "desired_of",
    "export_html",
    "play",
    "scene_html",
    "set_camera",
    "show_inline",
    "style_scene",
    "view_arrays",
]

#: Colors (RGB in [0, 1]) and opacity of the desired-motion ghost, and of the two end-effector paths.
GHOST_RGBA = (0.1, 0.75, 0.3, 0.35)
DESIRED_PATH_RGB = (0.1, 0.6, 0.25)
ACTUAL_PATH_RGB = (0.8, 0.1, 0.1)
_BACKGROUND = ((0.98, 0.98, 0.98), (0.82, 0.82, 0.85))  # top, bottom


def _once(warn: Warn | None) -> Warn:
    """``warn`` (None: Python's warnings) passing each distinct message once."""
    sink = python_warning if warn is None else warn
    seen: set[str] = set()

    def once(message: str) -> None:
        if message not in seen:
            seen.add(message)
            sink(message)

    return once


@contextmanager
def _warnings_to(warn: Warn) -> Iterator[None]:
    """Send the ``UserWarning``s raised inside (Pinocchio's visualizer warns so) to ``warn``, one line each."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    for w in caught:
        if issubclass(w.category, UserWarning):
            warn(" ".join(str(w.message).split()))
        else:  # not ours to judge: let Python's filters decide, as if not caught
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise InvalidConfig(name, f"expected a finite number > 0, got {value!r}")
    return value


def _rgb_int(rgb: Sequence[float]) -> int:
    r, g, b = (round(255 * float(c)) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def set_camera(vis: Visualizer, camera: Camera) -> None:
    """Point meshcat's camera at ``camera.target`` from ``camera.position``; size the floor grid to the robot.

    meshcat's orbit controls always look at the world origin, so the scene (``vis``'s root and the
    grid) is shifted by ``-target`` instead of moving the camera's target. meshcat's grid (20 m,
    0.5 m cells) is scaled to 4 ``camera.extent`` across, so that its cells mean something at the
    robot's size (and no line passes behind the camera, which the software renderer draws wrongly).
    """
    import meshcat.transformations as tf

    shift = tf.translation_matrix(-np.asarray(camera.target, dtype=float))
    vis.set_transform(shift)
    vis["/Grid"].set_transform(shift @ tf.scale_matrix(4.0 * camera.extent / 20.0))
    rel = np.asarray(camera.position, dtype=float) - np.asarray(camera.target, dtype=float)
    # meshcat's camera lives in a y-up frame: world (x, y, z) -> (x, z, -y).
    vis["/Cameras/default/rotated/<object>"].set_property("position", [rel[0], rel[2], -rel[1]])


def style_scene(vis: Visualizer) -> None:
    """A light background (the robots' blues and greys stand out on it), no axes triad."""
    vis["/Background"].set_property("top_color", list(_BACKGROUND[0]))
    vis["/Background"].set_property("bottom_color", list(_BACKGROUND[1]))
    vis["/Axes"].set_property("visible", False)


def _add_path(vis: Visualizer, name: str, points: np.ndarray, rgb: Sequence[float]) -> None:
    import meshcat.geometry as mg

    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    vis["paths"][name].set_object(mg.Line(geometry, mg.LineBasicMaterial(color=_rgb_int(rgb), linewidth=2)))


def _ghost_material(rgba: Sequence[float]) -> MeshPhongMaterial:
    import meshcat.geometry as mg

    # Drawn behind coincident robot surfaces (polygon offset) and without depth writes, so that a
    # ghost that matches the robot leaves it clean instead of z-fighting with it.
    return mg.MeshPhongMaterial(
        color=_rgb_int(rgba),
        opacity=float(rgba[3]),
        transparent=True,
        depthWrite=False,
        polygonOffset=True,
        polygonOffsetFactor=1.0,
        polygonOffsetUnits=1.0,
    )


def _ghost_visualizer_class(rgba: Sequence[float]) -> type[MeshcatVisualizer]:
    """Pinocchio's meshcat visualizer, drawing the robot's meshes see-through in ``rgba``."""
    from ctc.viz.pin_meshcat import meshcat_visualizer

    class GhostVisualizer(meshcat_visualizer()):  # type: ignore[misc]
        def loadViewerGeometryObject(  # noqa: N802 (Pinocchio's name)
            self,
            geometry_object: pin.GeometryObject,
            geometry_type: pin.GeometryType,
            color: Sequence[float] | None = None,
        ) -> None:
            import coal
            import meshcat.geometry as mg
            from pinocchio.visualize.meshcat_visualizer import loadMesh

            node = self.viewer[self.getViewerNodeName(geometry_object, geometry_type)]
            geometry = geometry_object.geometry
            try:
                obj = (
                    self.loadPrimitive(geometry_object) if isinstance(geometry, coal.ShapeBase) else loadMesh(geometry)
                )
            except Exception as err:  # an unsupported geometry: no ghost for it, as Pinocchio does
                warnings.warn(f"ghost: cannot show {geometry_object.name!r}: {err}", stacklevel=2)
                return
            if isinstance(obj, mg.Object):
                node.set_object(obj)
            elif obj is not None:
                node.set_object(obj, _ghost_material(rgba))

    return GhostVisualizer


def _robot_visualizer(
    vis: Visualizer,
    robot: Robot,
    geom: pin.GeometryModel,
    root: str,
    warn: Warn,
    rgba: Sequence[float] | None = None,
) -> MeshcatVisualizer:
    """Pinocchio's meshcat visualizer of ``robot`` under ``root``; with ``rgba``, a see-through ghost."""
    from ctc.viz.pin_meshcat import meshcat_visualizer

    kind = meshcat_visualizer() if rgba is None else _ghost_visualizer_class(rgba)
    viz = kind(robot.model, None, geom)
    viz.initViewer(viewer=vis)
    with _warnings_to(warn):
        viz.loadViewerModel(rootNodeName=root)
    return viz


def build_scene(
    vis: Visualizer,
    robot: Robot,
    t: ArrayLike,
    q: ArrayLike,
    q_des: ArrayLike | None = None,
    *,
    fps: float = 30.0,
    rate: float = 1.0,
    geometry: GeometryKind = "visual",
    warn: Warn | None = None,
    target: ArrayLike | None = None,
) -> None:
    """Fill a meshcat visualizer with the robot, the ghost, the paths, the camera and the animation.

    Args:
        vis: a ``meshcat.Visualizer`` (live or in-process).
        robot: the robot whose configurations ``q`` are.
        t: sample times [s], shape (N,), increasing.
        q: actual joint positions [rad or m], shape (N, nq).
        q_des: desired joint positions, shape (N, nq), or None (no ghost, no desired path).
        fps: animation frames per second of record time [1/s].
        rate: playback speed relative to true time (0.5 = slow motion).
        geometry: what is drawn of the robot, "visual", "collision" or "skeleton", with the fallbacks of
            :func:`ctc.viz.geometry.shown_geometry` (a fallback is said to ``warn``).
        warn: receives each warning once, one line (None: Python's ``warnings.warn``).
        target: a task-space run's desired frame poses ``x_des``, shape (N, 6) (x, y, z [m], rotation vector
            [rad]), or None: its path is drawn as the desired path and a triad follows the target frame (give
            ``q_des`` None: a task-space run's q_des is the posture, not a motion).

    Raises:
        InvalidTrajectory: the arrays have wrong shapes, non-finite values or times that do not increase
            (the message names the first bad sample, see :func:`ctc.viz.record.check_record`).
        InvalidConfig: fps or rate is not a finite number > 0, or ``geometry`` is none of the three.
    """
    import meshcat.animation

    times, qs_actual, qs_des = check_record(robot, t, q, q_des)
    fps, rate = _check_positive("fps", fps), _check_positive("rate", rate)
    geometry, warn = check_geometry(geometry), _once(warn)
    idx = frame_indices(times, fps)  # (K,)
    shown = shown_geometry(robot, geometry, warn)
    style_scene(vis)
    viz = {"robot": (_robot_visualizer(vis, robot, shown.model, "robot", warn), qs_actual)}
    if qs_des is not None:
        viz["desired"] = (_robot_visualizer(vis, robot, shown.ghost, "desired", warn, GHOST_RGBA), qs_des)
        _add_path(vis, "desired", tool_positions(robot, qs_des[idx]), DESIRED_PATH_RGB)
    _add_path(vis, "actual", tool_positions(robot, qs_actual[idx]), ACTUAL_PATH_RGB)
    poses = None if target is None else _target_poses(target, len(times))
    if poses is not None:
        _add_path(vis, "desired", poses[idx, :3, 3], DESIRED_PATH_RGB)
        _add_target(vis, camera_for(robot, qs_actual[idx], None).extent)
    set_camera(vis, camera_for(robot, qs_actual[idx], None if qs_des is None else qs_des[idx]))
    for v, qs in viz.values():
        v.display(qs[idx[0]])
    if poses is not None:
        vis["target"].set_transform(poses[idx[0]])
    anim = meshcat.animation.Animation(default_framerate=fps * rate)
    for k, i in enumerate(idx):
        with anim.at_frame(vis, k) as frame:
            for v, qs in viz.values():
                v.viewer = frame
                v.display(qs[i])
                v.viewer = vis
            if poses is not None:
                frame["target"].set_transform(poses[i])
    vis.set_animation(anim, play=True, repetitions=1)


def desired_of(result: SimulationResult) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The desired motion to animate: (q_des, None), or for a task-space run (None, x_des) (q_des: its posture)."""
    return (result.q_des, None) if result.x_des is None else (None, result.x_des)


def _target_poses(target: ArrayLike, rows: int) -> np.ndarray:
    """Homogeneous transforms (rows, 4, 4) of desired frame poses (rows, 6): position [m], rotation vector [rad].

    Raises:
        InvalidTrajectory: another shape or values that are not finite.
    """
    x = np.asarray(target, dtype=float)
    if x.shape != (rows, 6) or not np.all(np.isfinite(x)):
        raise InvalidTrajectory(f"target: expected finite poses of shape ({rows}, 6), got {x.shape}")
    out = np.tile(np.eye(4), (rows, 1, 1))
    out[:, :3, 3] = x[:, :3]
    out[:, :3, :3] = np.array([pin.exp3(r) for r in x[:, 3:]]).reshape(rows, 3, 3)
    return out


def _add_target(vis: Visualizer, extent: float) -> None:
    """The target frame: a triad (x red, y green, z blue) a tenth of the scene's size."""
    import meshcat.geometry as mg

    vis["target"].set_object(mg.triad(scale=max(0.1 * extent, 0.02)))


def scene_html(
    robot: Robot,
    t: ArrayLike,
    q: ArrayLike,
    q_des: ArrayLike | None = None,
    *,
    fps: float = 30.0,
    rate: float = 1.0,
    geometry: GeometryKind = "visual",
    warn: Warn | None = None,
    target: ArrayLike | None = None,
) -> str:
    """The self-contained HTML page of the animated scene (meshcat's ``static_html()``), as text.

    Arguments as for :func:`build_scene`.
    """
    vis = import_meshcat().Visualizer(window=LocalScene())
    build_scene(vis, robot, t, q, q_des, fps=fps, rate=rate, geometry=geometry, warn=warn, target=target)
    return vis.static_html()


def export_html(
    robot: Robot,
    t: ArrayLike,
    q: ArrayLike,
    q_des: ArrayLike | None = None,
    path: str | os.PathLike[str] = "run.html",
    *,
    fps: float = 30.0,
    rate: float = 1.0,
    geometry: GeometryKind = "visual",
    warn: Warn | None = None,
    target: ArrayLike | None = None,
) -> Path:
    """Write the animation as one HTML file that opens offline (no server, no network).

    Arguments as for :func:`build_scene`; ``path`` is the file to write (folders are created).

    Returns:
        the absolute path written.
    """
    out = Path(path).expanduser().resolve()
    html = scene_html(robot, t, q, q_des, fps=fps, rate=rate, geometry=geometry, warn=warn, target=target)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html, encoding="utf-8")
    return out


def show_inline(
    robot: Robot,
    t: ArrayLike,
    q: ArrayLike,
    q_des: ArrayLike | None = None,
    *,
    fps: float = 30.0,
    rate: float = 1.0,
    height: int = 400,
    geometry: GeometryKind = "visual",
    warn: Warn | None = None,
    target: ArrayLike | None = None,
) -> HTML:
    """The animation as an IPython HTML object for a notebook cell (no server needed).

    Arguments as for :func:`build_scene`; ``height`` of the cell [px].
    """
    from IPython.display import HTML
    from meshcat.visualizer import srcdoc_escape

    page = srcdoc_escape(
        scene_html(robot, t, q, q_des, fps=fps, rate=rate, geometry=geometry, warn=warn, target=target)
    )
    return HTML(
        f'<div style="height: {int(height)}px; width: 100%; overflow: hidden; resize: both">'
        f'<iframe srcdoc="{page}" style="width: 100%; height: 100%; border: none"></iframe></div>'
    )


class LiveViewer:
    """A meshcat server on 127.0.0.1 (own process) showing runs to a browser.

    Use as a context manager, or call :meth:`close`; the server also stops when the object is
    garbage-collected or Python exits.

    Attributes:
        url: the page to open in a browser, ``http://127.0.0.1:PORT/static/``.
        zmq_url: the server's command socket.
        vis: the ``meshcat.Visualizer`` connected to it (None once closed).
    """

    def __init__(self, *, print_url: bool = True) -> None:
        self._server = LoopbackServer()
        self.url, self.zmq_url, self.pid = self._server.web_url, self._server.zmq_url, self._server.pid
        self.vis: Visualizer | None = import_meshcat().Visualizer(window=self._server.window())
        if print_url:
            print(f"meshcat viewer: open {self.url}")

    @property
    def running(self) -> bool:
        """True while the server process is alive."""
        return self._server.running

    def show(
        self,
        robot: Robot,
        t: ArrayLike,
        q: ArrayLike,
        q_des: ArrayLike | None = None,
        *,
        fps: float = 30.0,
        rate: float = 1.0,
        geometry: GeometryKind = "visual",
        warn: Warn | None = None,
        target: ArrayLike | None = None,
    ) -> None:
        """Replace the scene with this run and start its animation (arguments as for :func:`build_scene`).

        Raises:
            RuntimeError: the viewer is closed.
        """
        if self.vis is None:
            raise RuntimeError("LiveViewer.show: the viewer is closed")
        self.vis.delete()
        build_scene(self.vis, robot, t, q, q_des, fps=fps, rate=rate, geometry=geometry, warn=warn, target=target)

    def close(self) -> None:
        """Stop the server process and close the connection (idempotent)."""
        if self.vis is not None:
            self.vis.window.zmq_socket.close(linger=0)
            self.vis = None
        self._server.stop()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def play(
    robot: Robot,
    t: ArrayLike,
    q: ArrayLike,
    q_des: ArrayLike | None = None,
    *,
    fps: float = 30.0,
    rate: float = 1.0,
    geometry: GeometryKind = "visual",
    warn: Warn | None = None,
    target: ArrayLike | None = None,
) -> LiveViewer:
    """Start a :class:`LiveViewer`, print its URL and show the run; the caller closes it."""
    viewer = LiveViewer()
    try:
        viewer.show(robot, t, q, q_des, fps=fps, rate=rate, geometry=geometry, warn=warn, target=target)
    except BaseException:
        viewer.close()
        raise
    return viewer


def _wait_for_enter() -> None:
    input("press Enter (or Ctrl-C) to stop the viewer ")


def view_arrays(
    robot: Robot,
    t: ArrayLike,
    q: ArrayLike,
    q_des: ArrayLike | None = None,
    *,
    html: str | os.PathLike[str] | None = None,
    live: bool = False,
    fps: float = 30.0,
    rate: float = 1.0,
    wait: Callable[[], Any] = _wait_for_enter,
    geometry: GeometryKind = "visual",
    warn: Warn | None = None,
    target: ArrayLike | None = None,
) -> Path | None:
    """What the CLI calls: write ``html`` if given, and/or show the run live until ``wait()`` returns.

    Args:
        robot: the robot.
        t: sample times [s], shape (N,).
        q: actual joint positions, shape (N, nq).
        q_des: desired joint positions, shape (N, nq), or None.
        html: file to write with :func:`export_html`, or None.
        live: start a :class:`LiveViewer` on 127.0.0.1, print its URL, block in ``wait()``
            (Enter or Ctrl-C by default), then stop the server.
        fps: animation frames per second of record time [1/s].
        rate: playback speed relative to true time.
        wait: the blocking call of the live mode.
        geometry: what is drawn of the robot (see :func:`build_scene`).
        warn: receives each warning once, one line (None: Python's ``warnings.warn``).
        target: a task-space run's desired frame poses (N, 6) (see :func:`build_scene`), or None.

    Returns:
        the HTML file written, or None.

    Raises:
        InvalidTrajectory: a bad record (see :func:`ctc.viz.record.check_record`), before any file or server.
        InvalidConfig: fps or rate is not a finite number > 0, or a bad ``geometry``, before any file or server.
    """
    t, q, q_des = check_record(robot, t, q, q_des)
    fps, rate, warn = _check_positive("fps", fps), _check_positive("rate", rate), _once(warn)
    geometry = check_geometry(geometry)
    written = None
    if html is not None:
        written = export_html(robot, t, q, q_des, html, fps=fps, rate=rate, geometry=geometry, warn=warn, target=target)
    if written is not None:
        print(f"animation written to {written}")
    if live:
        with play(robot, t, q, q_des, fps=fps, rate=rate, geometry=geometry, warn=warn, target=target):
            try:
                wait()
            except (KeyboardInterrupt, EOFError):
                pass
    return written
