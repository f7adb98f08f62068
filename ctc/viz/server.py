"""Where the viewer's meshcat commands go: an in-memory scene (for files) or a server on 127.0.0.1.

- :class:`LocalScene` runs meshcat's own server logic in this process, so ``static_html()``
  works without a process or a port (the exported file and notebooks use it).
- :class:`LoopbackServer` runs meshcat's server in a child process (:mod:`ctc.viz.bridge`) whose web
  and zmq sockets bind 127.0.0.1 only (meshcat's own web server binds every interface), which answers
  only requests that name it by a loopback name (no DNS rebinding), and which stops on
  :meth:`~LoopbackServer.stop`, on garbage collection, at exit, and when this process dies by any
  signal, SIGKILL included (it watches a pipe from us).

meshcat is imported inside the functions, never when this module is imported.
"""

from __future__ import annotations

import os
import subprocess
import sys
import warnings
import weakref
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from meshcat.visualizer import ViewerWindow


def import_meshcat() -> ModuleType:
    """``import meshcat`` (and its server module), without pyzmq's DeprecationWarning about its ioloop."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.servers.zmqserver
    return meshcat


class _Reply:
    """Stands in for the zmq socket through which meshcat's server answers."""

    data = b""

    def send(self, data: bytes) -> None:
        self.data = data


class LocalScene:
    """A ``meshcat.visualizer.ViewerWindow`` without a server: keeps the scene tree in memory.

    Commands run through meshcat's own ``ZMQWebSocketBridge.handle_zmq``, so :meth:`get_scene`
    returns exactly the page that meshcat's ``static_html()`` returns from a real server.

    Attributes:
        tree: meshcat's scene tree (per node: packed object, properties, transform, animation).
    """

    web_url = None

    def __init__(self) -> None:
        import_meshcat()
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.websocket_pool: set[Any] = set()  # no browser attached
        self.zmq_socket = _Reply()

    def forward_to_websockets(self, frames: list[bytes]) -> None:
        """Nothing to forward: no browser is attached."""

    def _handle(self, frames: list[bytes]) -> bytes:
        from meshcat.servers.zmqserver import ZMQWebSocketBridge

        ZMQWebSocketBridge.handle_zmq(self, frames)  # self stands in for the bridge
        return self.zmq_socket.data

    def send(self, command: Any) -> None:
        """Apply a meshcat command (``SetObject``, ``SetTransform``, ``SetAnimation``...)."""
        import umsgpack

        data = command.lower()
        reply = self._handle([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])
        if reply != b"ok":
            raise RuntimeError(f"meshcat refused {data['type']} at {data['path']!r}: {reply!r}")

    def get_scene(self) -> str:
        """The self-contained HTML page of the scene (meshcat's JavaScript inlined, commands as data: URLs)."""
        return self._handle([b"get_scene"]).decode("utf-8")


#: The server program, run as a script so that the child imports meshcat but not ctc.
BRIDGE_SCRIPT = Path(__file__).with_name("bridge.py")


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.stdin is not None:
        proc.stdin.close()  # the server's signal to end, if it still runs
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for pipe in (proc.stdout, proc.stderr):
        if pipe is not None:
            pipe.close()


class LoopbackServer:
    """A meshcat server process listening on 127.0.0.1 only.

    Attributes:
        web_url: the page for a browser, ``http://127.0.0.1:PORT/static/``.
        zmq_url: the command socket, ``tcp://127.0.0.1:PORT``.
        pid: the server's process id.
    """

    def __init__(self) -> None:
        self._proc = subprocess.Popen(
            [sys.executable, "-u", "-P", str(BRIDGE_SCRIPT), str(os.getpid())],  # -P: no ctc/viz on sys.path
            stdin=subprocess.PIPE,  # never written: the server ends when it reads end of file, i.e. when we die
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,  # Ctrl-C in a terminal reaches only us; we stop the server
        )
        self._finalizer = weakref.finalize(self, _stop, self._proc)
        self.pid = self._proc.pid
        stdout, stderr = self._proc.stdout, self._proc.stderr
        assert stdout is not None and stderr is not None  # both are pipes
        urls: dict[str, str] = {}
        while len(urls) < 2:
            key, _, value = stdout.readline().decode().strip().partition("=")
            if not value:
                err = stderr.read().decode(errors="replace").strip().splitlines()
                self.stop()
                raise RuntimeError(f"the meshcat server did not start: {err[-1] if err else 'no output'}")
            urls[key] = value
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]

    @property
    def running(self) -> bool:
        """True while the server process is alive."""
        return self._proc.poll() is None

    def window(self) -> ViewerWindow:
        """A ``meshcat.visualizer.ViewerWindow`` connected to this server (one socket, prints nothing)."""
        ViewerWindow = import_meshcat().visualizer.ViewerWindow
        window = ViewerWindow.__new__(ViewerWindow)  # its __init__ prints and opens two sockets
        window.server_proc, window.zmq_url, window.web_url = None, self.zmq_url, self.web_url
        window.connect_zmq()
        return window

    def stop(self) -> None:
        """Terminate the server process and wait for it (idempotent)."""
        self._finalizer()
