"""signals: SIGINT and SIGTERM as one KeyboardInterrupt, the first remembered, repeats held,
swallowed ones raised again, workers out of the group's reach, teardown not interrupted."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
import time
import weakref

import pytest

import singscan._util.signals as signals


def _wait_for(signum: int) -> None:
    os.kill(os.getpid(), signum)
    # The handler runs at the next bytecode boundary of the main thread.
    for _ in range(100):
        time.sleep(0.001)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_is_a_keyboard_interrupt_and_sets_the_exit_code(signum, code):
    before = signal.getsignal(signum)
    with signals.handling_interrupts():
        with pytest.raises(KeyboardInterrupt) as info:
            _wait_for(signum)
        assert isinstance(info.value, signals.Interrupted) and info.value.signum == signum
        assert signals.received() == signum and signals.exit_code() == code
    assert signal.getsignal(signum) == before


def test_repeats_within_the_grace_period_are_held_then_raise_again(monkeypatch):
    with signals.handling_interrupts():
        with pytest.raises(KeyboardInterrupt):
            _wait_for(signal.SIGINT)
        _wait_for(signal.SIGTERM)  # ignored: the first interrupt is being handled
        assert signals.exit_code() == 130  # the first one decides
        monkeypatch.setattr(signals, "GRACE", 0.0)
        with pytest.raises(KeyboardInterrupt):
            _wait_for(signal.SIGINT)


def test_an_ignored_sigint_stays_ignored():
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with signals.handling_interrupts():
            assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
            assert signals.received() is None and signals.exit_code() == 130
    finally:
        signal.signal(signal.SIGINT, previous)


def _spin(seconds: float) -> None:
    """Run bytecodes (where Python runs signal handlers) for ``seconds``."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pass


class _Referent:
    pass


def test_an_interrupt_swallowed_by_a_weakref_callback_is_raised_again(capfd):
    # The import system's module locks die through such callbacks: a Ctrl-C
    # landing in one was printed as "Exception ignored" and lost.
    def callback(ref):
        os.kill(os.getpid(), signal.SIGINT)
        _spin(0.01)  # the handler runs (and its exception is swallowed) here

    with signals.handling_interrupts():
        with pytest.raises(signals.Interrupted) as info:
            thing = _Referent()
            ref = weakref.ref(thing, callback)
            del thing
            _spin(2.0)
        assert info.value.signum == signal.SIGINT and signals.exit_code() == 130
        assert ref() is None
    assert "Exception ignored" not in capfd.readouterr().err


def test_other_unraisable_exceptions_still_reach_the_previous_hook():
    seen = []
    previous = sys.unraisablehook
    sys.unraisablehook = seen.append
    try:
        with signals.handling_interrupts():
            thing = _Referent()
            ref = weakref.ref(thing, lambda r: 1 / 0)
            del thing
        assert ref() is None and [type(u.exc_value) for u in seen] == [ZeroDivisionError]
        assert sys.unraisablehook == seen.append
    finally:
        sys.unraisablehook = previous


def test_a_worker_has_a_process_group_of_its_own():
    # A signal to the command's group (Ctrl-C, timeout, a CI runner) must not
    # kill a worker holding a lock of the pool's queues: the parent's teardown
    # would wait for that lock for ever.
    ctx = multiprocessing.get_context("fork")
    with signals.held():
        pool = ctx.Pool(1, initializer=signals.worker_init)
    try:
        pid, group, sigint = pool.apply(_worker_facts)
    finally:
        assert signals.teardown(pool) is False  # no interrupt: nothing to say
    assert group == pid != os.getpgid(0)
    assert sigint == signal.SIG_IGN


def _worker_facts():
    return os.getpid(), os.getpgid(0), signal.getsignal(signal.SIGINT)


@pytest.fixture
def other_thread():
    """A thread that does not block signals: the kernel may deliver a
    process-directed signal to it (Python still runs the handler in the main thread)."""
    stop = threading.Event()
    t = threading.Thread(target=stop.wait)
    t.start()
    yield t
    stop.set()
    t.join()


def test_held_defers_an_interrupt_another_thread_received(other_thread):
    with signals.handling_interrupts():
        done = []
        with pytest.raises(signals.Interrupted):
            with signals.held():
                for _ in range(20):  # one of these lands on the other thread
                    os.kill(os.getpid(), signal.SIGINT)
                    _spin(0.005)
                done.append(True)
        assert done == [True] and signals.exit_code() == 130


class _SlowPool:
    """A pool whose teardown is interrupted halfway."""

    def __init__(self) -> None:
        self.stopped = self.joined = False

    def terminate(self) -> None:
        os.kill(os.getpid(), signal.SIGINT)
        _spin(0.05)  # held: the handler does not run here
        self.stopped = True

    def join(self) -> None:
        self.joined = True


def test_a_first_interrupt_during_teardown_waits_for_it_and_is_recorded(other_thread):
    with signals.handling_interrupts():
        pool = _SlowPool()
        try:
            said = signals.teardown(pool)  # not raised: the chunks done are still reported
            _spin(0.01)
        except KeyboardInterrupt:
            pytest.fail(f"the interrupt escaped the teardown (stopped: {pool.stopped})")
        assert said is True and pool.stopped and pool.joined
        assert signals.received() == signal.SIGINT


def test_a_repeated_interrupt_during_teardown_is_raised_once_it_is_done(monkeypatch, other_thread):
    with signals.handling_interrupts():
        with pytest.raises(KeyboardInterrupt):
            _wait_for(signal.SIGTERM)
        monkeypatch.setattr(signals, "GRACE", 0.0)
        pool = _SlowPool()
        with pytest.raises(KeyboardInterrupt):
            signals.teardown(pool)
            _spin(0.01)
        assert pool.stopped and pool.joined and signals.exit_code() == 143


def test_once_settled_interrupts_are_ignored():
    with signals.handling_interrupts():
        signals.settle()
        _wait_for(signal.SIGINT)  # the output is written and the code decided: no raise
        _wait_for(signal.SIGTERM)
        assert signals.received() is None
    with signals.handling_interrupts():  # the next command starts unsettled
        with pytest.raises(KeyboardInterrupt):
            _wait_for(signal.SIGINT)
