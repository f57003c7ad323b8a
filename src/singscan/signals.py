"""Interrupts: Ctrl-C (SIGINT) and SIGTERM as one ``KeyboardInterrupt`` the commands handle.

A sweep that is interrupted still reports what it covered; for that the
interrupt must arrive as an exception at a point the code expects it, and only
once.  :func:`handling_interrupts` installs, for the duration of a command, a
handler for both signals that raises :class:`Interrupted` (a
``KeyboardInterrupt``, so library code that stops cleanly on Ctrl-C, such as
:func:`singscan.run_sweep`, stops the same way on SIGTERM) and remembers which
signal came first: :func:`exit_code` is then ``128 + signum`` (130 for
SIGINT, 143 for SIGTERM).

While the interrupted command tears down its worker processes and prints its
report, a repeated signal (a second Ctrl-C, or the SIGTERM a CI runner sends
after SIGINT) must not throw that report away: signals after the first are
ignored for :data:`GRACE` seconds, then raise again, so that a command that
does not stop can still be stopped.

A SIGINT that was ignored when the process started (a background job of a
non-interactive shell, ``nohup``) stays ignored, as the shell intended.

Worker processes leave interrupts to their parent.  A pool is built inside
:func:`held` (interrupts blocked: one arriving while the pool is half built
would leave workers the parent cannot yet terminate, or reach a worker before
its handlers are set) and each worker starts with :func:`worker_init`
(SIGINT ignored, SIGTERM back to its default, since that is how a pool stops
its workers, then unblocked).
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

#: Seconds after the first interrupt during which further ones are ignored.
GRACE = 5.0

_first: list[tuple[int, float]] = []


class Interrupted(KeyboardInterrupt):
    """The command was interrupted by ``signum`` (SIGINT or SIGTERM)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: The signals the CLI handles as an interrupt.
INTERRUPTS = frozenset({signal.SIGINT, signal.SIGTERM})


def _handler(signum: int, frame: FrameType | None) -> None:
    if _first and time.monotonic() - _first[0][1] < GRACE:
        return
    if not _first:
        _first.append((signum, time.monotonic()))
    raise Interrupted(signum)


def received() -> int | None:
    """The first interrupting signal received by the running command, if any."""
    return _first[0][0] if _first else None


def exit_code(default: int = signal.SIGINT) -> int:
    """``128 + signum`` of the first interrupt (130 for SIGINT, 143 for SIGTERM).

    Args:
        default: the signal assumed when none was received through the handler
            (a ``KeyboardInterrupt`` raised some other way).

    Returns:
        The exit code.
    """
    return 128 + (received() or default)


@contextmanager
def handling_interrupts() -> Iterator[None]:
    """Turn SIGINT and SIGTERM into :class:`Interrupted` while the block runs.

    Yields:
        Nothing; the previous handlers are restored afterwards.
    """
    _first.clear()
    previous: dict[int, object] = {}
    # Only the main thread may set handlers (and receives signals): elsewhere, none.
    main = threading.current_thread() is threading.main_thread()
    for signum in (int(signal.SIGINT), int(signal.SIGTERM)) if main else ():
        current = signal.getsignal(signum)
        if signum == signal.SIGINT and current == signal.SIG_IGN:
            continue
        previous[signum] = current
        signal.signal(signum, _handler)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]


@contextmanager
def held() -> Iterator[None]:
    """Block SIGINT and SIGTERM in this thread while the block runs (building a pool).

    Processes forked inside inherit the block (:func:`worker_init` lifts it);
    an interrupt that arrives meanwhile is delivered when the block ends.

    Yields:
        Nothing; the previous signal mask is restored afterwards.
    """
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, INTERRUPTS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def worker_init() -> None:
    """Make a worker process leave interrupts to its parent (a pool's initializer)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, INTERRUPTS)
