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

Python runs a signal handler between two bytecodes of whatever the main
thread is running, and some of that code swallows exceptions: a weakref
callback (the import system's module locks have one), a ``__del__``, a garbage
collector callback.  An interrupt raised there would be printed as "Exception
ignored" and lost, and the command would run on to its end.  While
:func:`handling_interrupts` is active such an interrupt is caught by
``sys.unraisablehook`` and raised again in the main thread a moment later.

Worker processes leave interrupts to their parent.  A pool is built inside
:func:`held` (interrupts blocked: one arriving while the pool is half built
would leave workers the parent cannot yet terminate, or reach a worker before
its handlers are set) and each worker starts with :func:`worker_init`: it
moves to a process group of its own, so that a signal sent to the command's
group (a terminal's Ctrl-C, ``timeout``, a CI runner's SIGTERM) reaches only
the parent; SIGINT is ignored and SIGTERM back to its default, since that is
how the parent stops its workers.  A worker killed by a signal of the group
could die holding a lock of the pool's queues, and the parent, stopping the
pool, would wait for that lock for ever.  The parent stops a pool inside
:func:`teardown` (interrupts held) and merges each finished chunk inside
:func:`held`, so that an interrupt can neither leave the pool half stopped
nor count half a chunk.
"""

from __future__ import annotations

import _thread
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, TypeVar

_T = TypeVar("_T")

#: Seconds after the first interrupt during which further ones are ignored.
GRACE = 5.0

#: Seconds after a swallowed interrupt before it is raised again.
REDELIVER = 0.005

_first: list[tuple[int, float]] = []
# The signal of an interrupt that was swallowed and is on its way again.
_swallowed: list[int] = []
# Depth of held() blocks, and the first interrupt that arrived inside them.
_holding: list[int] = [0]
_deferred: list[int] = []
# Whether the command's exit code is decided (settle): interrupts are then ignored.
_settled: list[bool] = [False]


class Interrupted(KeyboardInterrupt):
    """The command was interrupted by ``signum`` (SIGINT or SIGTERM)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


#: The signals the CLI handles as an interrupt.
INTERRUPTS = frozenset({signal.SIGINT, signal.SIGTERM})


def _handler(signum: int, frame: FrameType | None) -> None:
    if _settled[0]:  # the report is out and the exit code decided: nothing to stop
        return
    if _holding[0]:  # inside held(): raised when the block ends
        _deferred[:] = [_deferred[0] if _deferred else signum]
        return
    if _swallowed:  # raised again: a swallowed interrupt is not a repeat
        _swallowed.clear()
        raise Interrupted(_first[0][0] if _first else signum)
    if _first and time.monotonic() - _first[0][1] < GRACE:
        return
    if not _first:
        _first.append((signum, time.monotonic()))
    raise Interrupted(signum)


def _redeliver(signum: int) -> None:
    time.sleep(REDELIVER)  # the swallowing code (and the hook) have returned by then
    _thread.interrupt_main(signal.Signals(signum))


def _unraisable_hook(previous: Callable[[Any], object]) -> Callable[[Any], None]:
    def hook(unraisable: Any) -> None:
        exc = unraisable.exc_value
        if not isinstance(exc, Interrupted):
            previous(unraisable)
            return
        # The hook runs in the main thread, where a raise would be swallowed
        # again: another thread asks for the interrupt once this code is done.
        _swallowed[:] = [exc.signum]
        _thread.start_new_thread(_redeliver, (exc.signum,))

    return hook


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
    _swallowed.clear()
    _deferred.clear()
    _settled[0] = False
    previous: dict[int, object] = {}
    # Only the main thread may set handlers (and receives signals): elsewhere, none.
    main = threading.current_thread() is threading.main_thread()
    for signum in (int(signal.SIGINT), int(signal.SIGTERM)) if main else ():
        current = signal.getsignal(signum)
        if signum == signal.SIGINT and current == signal.SIG_IGN:
            continue
        previous[signum] = current
        signal.signal(signum, _handler)
    previous_hook = sys.unraisablehook
    if previous:
        sys.unraisablehook = _unraisable_hook(previous_hook)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]
        sys.unraisablehook = previous_hook


def settle() -> None:
    """Ignore every later interrupt: the command's output is written and its exit
    code decided (an interrupt in the last moments must not turn a finished run
    into an interrupted one, nor pass unreported)."""
    _settled[0] = True


def ignore_until_exit() -> None:
    """Ignore SIGINT and SIGTERM in this process from now on (its entry point
    calls it once the exit code is decided, after the handlers of
    :func:`handling_interrupts` are gone, for the interpreter's own shutdown)."""
    if threading.current_thread() is threading.main_thread():
        for signum in INTERRUPTS:
            signal.signal(signum, signal.SIG_IGN)


@contextmanager
def held() -> Iterator[None]:
    """Hold SIGINT and SIGTERM while the block runs (building or stopping a pool,
    merging a chunk); an interrupt that arrives meanwhile is raised when it ends.

    Two mechanisms, because either alone has a hole: the signals are blocked
    in this thread, so that processes forked inside inherit the block
    (:func:`worker_init` lifts it), and the handler of
    :func:`handling_interrupts` defers them, because a signal sent to the
    process is delivered to any thread that does not block it (the pool's own
    threads, a progress bar's) and Python then runs the handler in the main
    thread all the same.

    Yields:
        Nothing; the previous signal mask is restored afterwards.

    Raises:
        Interrupted: an interrupt arrived while the block ran (as the handler
            raises it: a repeat within :data:`GRACE` is ignored).
    """
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, INTERRUPTS)
    _holding[0] += 1
    try:
        yield
    finally:
        _holding[0] -= 1
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        if not _holding[0] and _deferred:
            signum = _deferred.pop()
            _handler(signum, None)


def run_held(step: Callable[[], _T]) -> tuple[_T, bool]:
    """Run ``step`` to its end inside :func:`held`.

    Args:
        step: the work that must not be cut off (it should be short: the
            command cannot be stopped meanwhile).

    Returns:
        Its value, and whether an interrupt arrived meanwhile (recorded for
        :func:`exit_code`, not raised: the caller reports as interrupted).

    Raises:
        KeyboardInterrupt: raised by ``step`` itself.
    """
    value: list[_T] = []
    try:
        with held():
            value.append(step())
    except KeyboardInterrupt:
        if not value:
            raise
        return value[0], True
    return value[0], False


def teardown(pool: Any) -> bool:
    """Stop a pool's worker processes (``terminate`` and ``join``) with interrupts held.

    An interrupt that arrives meanwhile cannot leave the pool half stopped
    (the pool's own clean-up at exit would then wait for a lock for ever);
    it is delivered when the workers are gone.  The first interrupt of the
    command is then recorded (:func:`exit_code`) and returned, not raised, so
    that the chunks already done are still reported; a later one (past
    :data:`GRACE`, meant to stop a command that does not stop) is raised.

    Args:
        pool: a ``multiprocessing`` pool.

    Returns:
        Whether an interrupt arrived while stopping (the caller stops as if
        interrupted: a multi-limb sweep sweeps no further limb).

    Raises:
        KeyboardInterrupt: a repeated interrupt arrived while stopping.
    """
    before = received()
    try:
        with held():
            pool.terminate()
            pool.join()
    except KeyboardInterrupt:
        if before is not None:
            raise
        return True
    return False


def worker_init() -> None:
    """Make a worker process leave interrupts to its parent (a pool's initializer).

    The worker moves to a process group of its own (signals sent to the
    command's group reach only the parent), ignores SIGINT, dies of SIGTERM
    (the parent's way of stopping it), then unblocks both.
    """
    if hasattr(os, "setpgid"):
        try:
            os.setpgid(0, 0)
        except OSError:  # a session leader cannot: it stays in its group
            pass
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, INTERRUPTS)
