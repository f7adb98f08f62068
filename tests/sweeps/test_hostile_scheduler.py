"""Hostile dask schedulers (issue 21, item 13): a bad address or a server that is not dask's, refused in time.

Today a malformed address raises a traceback and then the client's threads keep the process alive
forever, and an HTTP server given as the scheduler hangs past the connect timeout. Each run here is a
child process with a generous timeout (120 s) as the hang bound: it must end by itself with exit 2
and one line.
"""

from __future__ import annotations

import http.server
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("distributed")

from ctc.cli import main
from ctc.exceptions import InvalidConfig

SPEC = 'duration = 0.05\n[sweep]\n"controller.kp" = [10, 20]\n'
#: The hang bound of a child: far beyond the 10 s a scheduler has to answer.
HANG_BOUND = 120.0


def sweep_on(tmp_path, scheduler: str) -> tuple[subprocess.CompletedProcess, float]:
    """``ctc sweep --executor dask --scheduler SCHEDULER`` in a child; (its result, its wall time [s])."""
    (tmp_path / "spec.toml").write_text(SPEC)
    argv = ["sweep", "spec.toml", "--out", "out", "--quiet", "--no-figures", "--executor", "dask"]
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "ctc.cli", *argv, "--scheduler", scheduler],
        cwd=tmp_path, capture_output=True, text=True, timeout=HANG_BOUND,
    )  # fmt: skip
    return done, time.monotonic() - start


@pytest.mark.slow
@pytest.mark.parametrize("address", ["bogus://head:8786", "not an address", "tcp://head", "tcp://head:99999"])
def test_a_malformed_scheduler_address_is_refused_and_the_process_ends(tmp_path, address):
    """A malformed address: exit 2 and one line naming 'scheduler', the process gone, no folder made."""
    done, _ = sweep_on(tmp_path, address)
    assert done.returncode == 2, done.stderr[-3000:]
    assert "Traceback" not in done.stderr and len(done.stderr.splitlines()) == 1, done.stderr[-3000:]
    assert "config 'scheduler'" in done.stderr
    assert not (tmp_path / "out").exists()


class _Silent(http.server.BaseHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        """No log lines on the test's stderr."""


@pytest.mark.slow
def test_an_http_server_as_scheduler_is_refused_within_the_connect_bound(tmp_path):
    """An HTTP server on 127.0.0.1 given as the scheduler: exit 2 within 10 s (+ start-up), one line."""
    from ctc.sweeps.executors.dask import CONNECT_TIMEOUT

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Silent)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        done, took = sweep_on(tmp_path, f"tcp://127.0.0.1:{server.server_address[1]}")
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=30)
    assert done.returncode == 2, done.stderr[-3000:]
    assert "Traceback" not in done.stderr and len(done.stderr.splitlines()) == 1, done.stderr[-3000:]
    assert "no scheduler answered" in done.stderr
    assert took < CONNECT_TIMEOUT + 30  # start-up (imports) on a loaded machine included


def test_the_address_form_is_checked_before_dask_is_asked():
    """tcp://, tls://, HOST:PORT and [IPv6] are accepted; other protocols, no port or ports > 65535 are refused."""
    from ctc.sweeps.executors.address import check_address

    for good in ("tcp://127.0.0.1:8786", "tls://head.example.org:8786", "head:8786", "tcp://[::1]:8786"):
        assert check_address(good) == good
    for bad in ("bogus://head:1", "not an address", "tcp://head", "tcp://head:0", "tcp://head:65536", " head:1", ""):
        with pytest.raises(InvalidConfig, match="scheduler"):
            check_address(bad)


def test_the_help_says_a_scheduler_is_trusted_with_pickles(capsys):
    """`ctc sweep --help` warns that the scheduler runs what ctc sends and ctc unpickles its answers."""
    with pytest.raises(SystemExit):
        main(["sweep", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "trusted with pickles" in text and "only a cluster you trust" in text


def test_a_failed_start_closes_the_client(monkeypatch):
    """A scheduler that answers but whose client fails to start: CtcError, and the client made is closed."""
    import distributed

    from ctc.exceptions import CtcError
    from ctc.sweeps.executors import dask as dask_executor

    closed: list[bool] = []

    class Client:
        def __init__(self, *args, **kwargs) -> None:
            pass

        def wait_for_workers(self, *args, **kwargs) -> None:
            raise ValueError("a reply dask does not expect")

        def close(self) -> None:
            closed.append(True)

    monkeypatch.setattr(dask_executor, "probe_scheduler", lambda address, timeout: None, raising=False)
    monkeypatch.setattr(distributed, "Client", Client)
    with pytest.raises(CtcError, match="ValueError: a reply dask does not expect"):
        dask_executor.DaskExecutor("tcp://127.0.0.1:8786")
    assert closed == [True]
