"""``--scheduler`` at something that is not a Dask scheduler (issue 24, defect 3).

An HTTP server (a Dask dashboard), a listener that says nothing, one that sends
random bytes and one that hangs up each used to hang for ever or end in exit 3
(``MemoryError: Unable to allocate 3.01 EiB``, the "length" in the first 8
random bytes).  Each must now be one ``error:`` line naming what answered and
exit 2, in seconds.  The listeners are this test's own, on 127.0.0.1, each
bounded (it stops when the test ends) and the command runs in a subprocess with
a timeout, so that a regression fails instead of hanging the suite."""

from __future__ import annotations

import contextlib
import http.server
import os
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator

import pytest

pytest.importorskip("distributed")

#: Seconds a command may take before it counts as hanging (start-up included).
HANG = 60


@contextlib.contextmanager
def listener(kind: str) -> Iterator[str]:
    """A TCP listener on 127.0.0.1 that answers as ``kind``; yields its address."""
    stop = threading.Event()
    if kind == "http":
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), _Quiet)
        thread = threading.Thread(target=server.serve_forever, args=(0.05,), daemon=True)
        thread.start()
        try:
            yield f"tcp://127.0.0.1:{server.server_address[1]}"
        finally:
            server.shutdown()
            server.server_close()
        return
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.bind(("127.0.0.1", 0))
    sock.listen(4)
    sock.settimeout(0.05)
    held: list[socket.socket] = []

    def serve() -> None:
        while not stop.is_set():
            try:
                conn, _ = sock.accept()
            except OSError:
                continue
            if kind == "random":
                with contextlib.suppress(OSError):
                    conn.settimeout(0.5)
                    for _ in range(64):  # 256 KiB at most
                        conn.sendall(os.urandom(4096))
            if kind in ("random", "close"):
                conn.close()
            else:  # silent: hold it open until the test ends
                held.append(conn)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(5)
        for conn in held:
            conn.close()
        sock.close()


class _Quiet(http.server.BaseHTTPRequestHandler):
    def do_GET(self) -> None:  # noqa: N802 (http.server's name)
        self.send_response(200)
        self.end_headers()
        with contextlib.suppress(OSError):
            self.wfile.write(b"<html>a dashboard</html>")

    def log_message(self, *args: object) -> None:
        pass


def singscan(*args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    return subprocess.run(
        [sys.executable, "-m", "singscan.cli", *args],
        capture_output=True,
        text=True,
        timeout=HANG,
        env=env,
    )


@pytest.mark.parametrize(
    ("kind", "says"),
    [
        ("http", "answered HTTP, not a Dask scheduler"),
        ("silent", "did not answer the Dask handshake within 3 s"),
        ("random", "answered bytes that are not a Dask handshake"),
        ("close", "closed the connection without a Dask handshake"),
    ],
)
def test_not_a_scheduler_is_one_line_and_exit_2(kind, says):
    with listener(kind) as address:
        proc = singscan("sweep", "planar_2r", "--grid", "20", "--scheduler", address)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert address in proc.stderr and says in proc.stderr
    assert proc.stdout == ""


@pytest.mark.parametrize("kind", ["http", "silent", "random", "close"])
def test_probe_names_the_address(kind):
    from singscan.engines.dask_contact import SchedulerError, probe_scheduler

    with listener(kind) as address, pytest.raises(SchedulerError, match=address):
        probe_scheduler(address)


def test_probe_lets_a_real_scheduler_through():
    from distributed import LocalCluster

    from singscan.engines.dask_contact import probe_scheduler
    from singscan.engines.driver import DaskEngine

    with LocalCluster(
        n_workers=1, processes=False, protocol="tcp://", host="127.0.0.1", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        probe_scheduler(address)
        probe_scheduler(address.removeprefix("tcp://"))  # host:port, no scheme
        engine = DaskEngine(address)
        try:
            assert engine.workers == 1
        finally:
            engine.close()


def test_probe_leaves_other_schemes_to_dask():
    from singscan.engines.dask_contact import SchedulerError, probe_scheduler

    probe_scheduler("tls://127.0.0.1:1")  # a TLS client speaks first: not probed
    probe_scheduler("inproc://x")
    with pytest.raises(SchedulerError, match="cannot reach"):
        probe_scheduler("tcp://127.0.0.1:1")
