"""The meshcat server process that :class:`ctc.viz.server.LoopbackServer` starts.

Run as a script, ``python -P bridge.py PARENT_PID`` (it imports meshcat and tornado, never ctc):

- meshcat's ``ZMQWebSocketBridge`` with its web server bound to 127.0.0.1 (meshcat's own binds
  every interface and passes its host only to the zmq socket and the printed URL);
- every HTTP request and WebSocket handshake must name the server by a loopback name, ``Host`` being
  ``127.0.0.1:PORT``, ``localhost:PORT`` or ``[::1]:PORT`` and ``Origin`` (when sent) ``http://`` one
  of those; others get 403. This stops DNS rebinding: a page of ``evil.example`` whose name
  re-resolves to 127.0.0.1 reaches the port, but its requests carry ``Host: evil.example:PORT``;
- it ends with its parent: when its stdin (a pipe the parent holds and never writes) reaches end
  of file, which the kernel makes happen on any death of the parent, SIGKILL included; and when it is
  reparented (the parent's pid is no longer its parent's), in case a forked child of the parent
  kept the pipe open.

After printing its two URLs it sends its output to /dev/null, so that no pipe fills up and closing
the parent's end cannot break it.
"""

from __future__ import annotations

import os
import sys
import threading
from typing import Any

#: The names by which a browser on this machine may address the server.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")
#: How often the server checks that its parent is still its parent [s].
PARENT_POLL_S = 0.5


def allowed_authorities(port: int) -> frozenset[str]:
    """The ``Host`` values that name the server on ``port``: ``127.0.0.1:PORT``, ``localhost:PORT``, ``[::1]:PORT``."""
    return frozenset(f"{host}:{port}" for host in LOOPBACK_HOSTS)


def request_allowed(host: str | None, origin: str | None, port: int) -> bool:
    """True when a request's ``Host`` names the server by a loopback name, and its ``Origin``, if any, too.

    Args:
        host: the ``Host`` header, or None when absent (refused).
        origin: the ``Origin`` header, or None when absent (a non-browser client, or a same-origin GET).
        port: the port the server listens on.
    """
    names = allowed_authorities(port)
    if host is None or host.strip().lower() not in names:
        return False
    return origin is None or origin.strip().lower() in {f"http://{name}" for name in names}


def _exit_at_eof(fd: int) -> None:
    """Block reading ``fd``; at end of file (the parent closed it or died), end the process at once."""
    while os.read(fd, 4096):
        pass
    os._exit(0)


def _make_bridge_class() -> type[Any]:
    """The class of meshcat's bridge, bound to 127.0.0.1 and answering loopback names only."""
    import tornado.web
    from meshcat.servers import zmqserver

    class LoopbackOnly(tornado.web.RequestHandler):
        """Refuses, with 403, a request whose Host or Origin is not a loopback name of this server."""

        def prepare(self) -> None:
            port = self.application.settings["loopback_port"]()
            headers = self.request.headers
            if not request_allowed(headers.get("Host"), headers.get("Origin"), port):
                raise tornado.web.HTTPError(403, "Host and Origin must be a loopback name of this server")

    class StaticFiles(LoopbackOnly, zmqserver.StaticFileHandlerNoCache):
        pass

    class WebSocket(LoopbackOnly, zmqserver.WebSocketHandler):
        def check_origin(self, origin: str) -> bool:
            port = self.application.settings["loopback_port"]()
            return request_allowed(self.request.headers.get("Host"), origin, port)

    class LoopbackBridge(zmqserver.ZMQWebSocketBridge):
        fileserver_port = 0

        def make_app(self) -> tornado.web.Application:
            app = tornado.web.Application(
                [
                    (
                        r"/static/(.*)",
                        StaticFiles,
                        {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                    ),
                    (r"/", WebSocket, {"bridge": self}),
                ],
                loopback_port=lambda: self.fileserver_port,
            )
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address="127.0.0.1", **kw)  # type: ignore[method-assign]
            return app

    return LoopbackBridge


def main(parent_pid: int) -> None:
    """Serve until the parent dies, closes our stdin, or sends SIGTERM/SIGINT."""
    import tornado.ioloop

    threading.Thread(target=_exit_at_eof, args=(sys.stdin.fileno(),), daemon=True).start()
    bridge = _make_bridge_class()(host="127.0.0.1")
    print("zmq_url=" + bridge.zmq_url, flush=True)
    print("web_url=" + bridge.web_url, flush=True)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)

    def check_parent() -> None:
        if os.getppid() != parent_pid:
            os._exit(0)

    tornado.ioloop.PeriodicCallback(check_parent, PARENT_POLL_S * 1000).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main(int(sys.argv[1]))
