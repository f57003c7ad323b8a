"""Dask contact: checking that a scheduler answers, and starting local workers quietly.

Two things :class:`singscan.engines.driver.DaskEngine` needs that Dask does not do:

* :func:`probe_scheduler` — Dask waits for ever for the handshake of a server
  that says nothing (an HTTP server, a silent port) and trusts the frame length
  a stranger announces (random bytes asked it to allocate exabytes); the probe
  tells within seconds what answered.
* :func:`quiet_spawn` — the spawned worker processes of a ``local:N`` cluster
  start with SIGINT ignored, so that a Ctrl-C while they import prints no
  tracebacks.

Only the standard library is used here (Dask is imported by the engine).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

from singscan.exceptions import SingscanError

#: Seconds to wait for a scheduler before giving up.
CONNECT_TIMEOUT = 3.0
#: Seconds a connected scheduler has to send its handshake (a Dask server sends
#: it at once), and then an HTTP server its answer to a request.
HANDSHAKE_TIMEOUT = 3.0
HTTP_TIMEOUT = 1.0
#: A Dask handshake's first 8 bytes are the little-endian length of its frames,
#: a few hundred bytes; anything past this is not one (random bytes would ask
#: Dask to allocate exabytes).
HANDSHAKE_MAX = 1 << 20


class SchedulerError(SingscanError):
    """A Dask scheduler cannot be reached or used."""


def probe_scheduler(address: str) -> None:
    """Check that a Dask scheduler answers at ``address`` (TCP), within seconds.

    A Dask server sends its handshake as soon as a connection is accepted: 8
    bytes, the little-endian length of the frames that follow, then the frames.
    The probe connects (:data:`CONNECT_TIMEOUT`), waits
    :data:`HANDSHAKE_TIMEOUT` for those 8 bytes and checks that the length is
    one of a handshake (at most :data:`HANDSHAKE_MAX`).  A silent server is
    then sent an HTTP request, to tell a web server (a Dask dashboard) from a
    listener that says nothing.  Addresses other than ``tcp://`` (``tls://``,
    whose client speaks first; ``inproc://``) and addresses without a port are
    left to Dask.

    Args:
        address: the scheduler's address (``tcp://host:port`` or ``host:port``).

    Raises:
        SchedulerError: nothing listens, or what answered is not a Dask
            scheduler; the message names what answered.
    """
    import socket
    import struct

    scheme, _, loc = address.rpartition("://")
    if (scheme or "tcp") != "tcp":
        return
    host, sep, port_text = loc.rpartition(":")
    if not sep or not port_text.isascii() or not port_text.isdigit():
        return
    host = host.strip("[]")  # an IPv6 literal
    where = f"tcp://{loc}"
    try:
        conn = socket.create_connection((host, int(port_text)), timeout=CONNECT_TIMEOUT)
    except (OSError, OverflowError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise SchedulerError(
            f"cannot reach the Dask scheduler at {where}: {reason or type(exc).__name__}"
        ) from None
    with conn:
        first = _receive(conn, 8, HANDSHAKE_TIMEOUT)
        if first is None:  # silent: a web server waits for a request
            try:
                conn.sendall(b"GET / HTTP/1.0\r\nHost: " + host.encode("idna") + b"\r\n\r\n")
            except (OSError, UnicodeError):
                pass
            answer = _receive(conn, 5, HTTP_TIMEOUT)
            if answer is not None and answer.startswith(b"HTTP/"):
                raise SchedulerError(_not_dask(where, "answered HTTP"))
            raise SchedulerError(
                f"{where} accepted the connection but did not answer the Dask handshake "
                f"within {HANDSHAKE_TIMEOUT:g} s: not a Dask scheduler, or one that is stuck"
            )
    if len(first) < 8:
        what = "closed the connection" if not first else f"sent only {len(first)} bytes"
        raise SchedulerError(_not_dask(where, f"{what} without a Dask handshake"))
    if first.startswith(b"HTTP/"):
        raise SchedulerError(_not_dask(where, "answered HTTP"))
    if first.startswith(b"SSH-"):
        raise SchedulerError(_not_dask(where, "answered as an SSH server"))
    (length,) = struct.unpack("<Q", first)
    if not 0 < length <= HANDSHAKE_MAX:
        raise SchedulerError(
            _not_dask(where, f"answered bytes that are not a Dask handshake ({first!r})")
        )


def _receive(conn: Any, size: int, timeout: float) -> bytes | None:
    """Up to ``size`` bytes from a socket within ``timeout`` seconds; fewer when
    it closes first; None when nothing came in time."""
    deadline = time.monotonic() + timeout
    data = b""
    while len(data) < size:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        conn.settimeout(left)
        try:
            more = conn.recv(size - len(data))
        except TimeoutError:
            break
        except OSError:  # reset by the peer
            return data
        if not more:
            return data
        data += more
    return data or None


def _not_dask(where: str, what: str) -> str:
    hint = " (a Dask dashboard? the scheduler's own port is usually 8786)"
    return f"{where} {what}, not a Dask scheduler" + (hint if "HTTP" in what else "")


_QUIET_SPAWN: dict[str, Any] = {"users": 0}


def quiet_spawn() -> Callable[[], None]:
    """Start ``spawn``-ed processes with SIGINT ignored, until the returned call.

    A ``local:N`` cluster's worker processes are spawned (a fresh interpreter)
    and leave the command's process group only once their preload runs, after
    seconds of imports; a Ctrl-C meanwhile reached them too, and each printed
    a ``KeyboardInterrupt`` traceback of its imports.  An ignored SIGINT
    survives ``exec`` and Python keeps it ignored, so ``multiprocessing``
    spawns through a two-line ``/bin/sh`` wrapper that ignores SIGINT and
    runs the interpreter by ``exec`` (:func:`multiprocessing.set_executable`).  The
    workers ignore SIGINT afterwards anyway (``WORKER_PRELOAD``); SIGTERM
    stays deadly, as the cluster's shutdown needs.  Calls nest; the last
    return call restores the interpreter.  Not on Windows (no such groups).

    Returns:
        The call that undoes it.
    """
    import multiprocessing.spawn as mp_spawn
    import shlex
    import shutil
    import tempfile

    if os.name != "posix" or not os.path.exists("/bin/sh"):
        return lambda: None
    state = _QUIET_SPAWN
    if state["users"] == 0:
        previous = mp_spawn.get_executable()
        folder = tempfile.mkdtemp(prefix="singscan-spawn-")
        wrapper = os.path.join(folder, "python")
        with open(wrapper, "w") as f:
            f.write(f"#!/bin/sh\ntrap '' INT\nexec {shlex.quote(os.fsdecode(previous))} \"$@\"\n")
        os.chmod(wrapper, 0o700)
        mp_spawn.set_executable(wrapper)
        state.update(previous=previous, folder=folder)
    state["users"] += 1
    done = [False]

    def restore() -> None:
        if done[0]:
            return
        done[0] = True
        state["users"] -= 1
        if state["users"] == 0:
            mp_spawn.set_executable(state["previous"])
            shutil.rmtree(state["folder"], ignore_errors=True)

    return restore
