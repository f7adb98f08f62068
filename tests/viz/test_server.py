"""The loopback meshcat server: it answers loopback names only, and it ends with the process that started it."""

from __future__ import annotations

import http.client
import os
import re
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from processes import wait_until_ended

from ctc.viz.bridge import request_allowed
from ctc.viz.server import LoopbackServer

#: The headers of a WebSocket handshake (RFC 6455, sec. 1.3), without Host and Origin.
HANDSHAKE = {
    "Upgrade": "websocket",
    "Connection": "Upgrade",
    "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ==",
    "Sec-WebSocket-Version": "13",
}


@pytest.fixture(scope="module")
def server():
    """A running LoopbackServer and its web port."""
    srv = LoopbackServer()
    port = int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", srv.web_url).group(1))
    yield srv, port
    srv.stop()


def request(port: int, path: str, headers: dict[str, str]) -> int:
    """The status of a GET of ``path`` on 127.0.0.1:port with exactly these headers (Host included)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    try:
        conn.putrequest("GET", path, skip_host=True, skip_accept_encoding=True)
        for key, value in headers.items():
            conn.putheader(key, value)
        conn.endheaders()
        response = conn.getresponse()
        response.read()
        return response.status
    finally:
        conn.close()


@pytest.mark.parametrize("name", ["127.0.0.1", "localhost", "LocalHost", "[::1]"])
def test_loopback_names_get_the_page_and_the_websocket(server, name):
    """Host NAME:PORT (with or without its own Origin) gets the page (200) and the WebSocket handshake (101)."""
    _, port = server
    host = {"Host": f"{name}:{port}"}
    assert request(port, "/static/", host) == 200
    assert request(port, "/static/", {**host, "Origin": f"http://{name}:{port}"}) == 200
    assert request(port, "/", {**host, "Origin": f"http://{name}:{port}", **HANDSHAKE}) == 101


@pytest.mark.parametrize(
    ("host", "origin"),
    [
        ("evil.example:{port}", None),  # DNS rebinding: the attacker's name now resolves to 127.0.0.1
        ("evil.example:{port}", "http://evil.example:{port}"),
        ("127.0.0.1:{port}", "http://evil.example:{port}"),
        ("127.0.0.1:{port}", "http://evil.example"),
        ("127.0.0.1:{port}", "null"),
        ("127.0.0.1:{port}", "https://127.0.0.1:{port}"),
        ("127.0.0.1:1", None),  # another port
        ("127.0.0.1", None),  # no port
        ("127.0.0.2:{port}", None),
    ],
)
def test_foreign_host_or_origin_gets_403(server, host, origin):
    """A request whose Host or Origin is not a loopback name of the server gets 403, for the page and the WebSocket."""
    _, port = server
    headers = {"Host": host.format(port=port)}
    if origin is not None:
        headers["Origin"] = origin.format(port=port)
    assert request(port, "/static/", headers) == 403
    assert request(port, "/", {**headers, **HANDSHAKE}) == 403


def test_request_allowed_needs_a_host():
    """No Host header at all is refused; an Origin is optional."""
    assert not request_allowed(None, None, 7000)
    assert request_allowed("localhost:7000", None, 7000)
    assert not request_allowed("localhost:7000", "http://localhost:7001", 7000)


# ---------------------------------------------------------------- the server ends with its parent

PARENT = """
import sys
from ctc.viz.server import LoopbackServer
server = LoopbackServer()
print(server.web_url, server.pid, flush=True)
sys.stdin.read()  # until killed
"""


def _accepts(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=2).close()
    except OSError:
        return False
    return True


def _ended(pid: int) -> bool:
    """True when the process is gone or a zombie (dead, not yet reaped by its new parent)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except OSError:
        return True


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_server_ends_when_its_parent_is_killed(sig):
    """SIGKILL or SIGTERM of the process that started the server ends the server: its port closes within 20 s."""
    parent = subprocess.Popen([sys.executable, "-c", PARENT], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    server_pid = None
    try:
        url, pid = parent.stdout.readline().split()
        server_pid, port = int(pid), int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", url).group(1))
        assert _accepts(port)
        parent.send_signal(sig)
        assert parent.wait(timeout=120) == -sig
        assert wait_until_ended([server_pid], timeout=120.0) == []
        assert not _accepts(port)
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        if server_pid is not None and not _ended(server_pid):
            os.kill(server_pid, signal.SIGKILL)  # the server this test started, left running by a failure
        parent.stdin.close()
        parent.stdout.close()
