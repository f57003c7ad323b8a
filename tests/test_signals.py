"""signals: SIGINT and SIGTERM as one KeyboardInterrupt, the first remembered, repeats held."""

from __future__ import annotations

import os
import signal
import time

import pytest

from singscan import signals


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
