"""The progress bar of sweeps: chunks done / total and the rate, on stderr.

One bar for every engine (this process, local workers, Dask, shards,
checkpoints): engines report ``(chunks done, chunks total)``; chunks found in
a checkpoint count as done from the start, and the rate counts only chunks
computed in this run.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console

# rich.progress is imported where a bar is drawn: a redirected or quiet run
# (CI, --json) never draws one and need not pay for its import.

Callback = Callable[[int, int], None]

#: Overrides the seconds before a counter or spinner is drawn (default 2); the tests
#: set 0 so that a quick run on a fast machine still shows it.
DELAY_ENV = "SINGSCAN_PROGRESS_DELAY"


def _delay(given: float | None) -> float:
    if given is not None:
        return given
    try:
        value = float(os.environ.get(DELAY_ENV, "2"))
    except ValueError:
        return 2.0
    return value if 0.0 <= value < float("inf") else 2.0


def _redirect() -> bool:
    """Route ``print`` through the live display only when stdout is a terminal too:
    a redirected stdout (``> out.json``, a pipe) must get every byte, never stderr."""
    try:
        return sys.stdout.isatty()
    except (AttributeError, ValueError):
        return False


@contextmanager
def progress_bar(
    show: bool, chunk_samples: int, console: Console | None = None
) -> Iterator[Callback | None]:
    """A transient bar on ``console`` (stderr by default) while the block runs.

    Args:
        show: draw it at all (callers pass False when stderr is not a terminal
            or ``--quiet`` is given); the callback is then ``None``.
        chunk_samples: samples per chunk, for the rate in samples/s.
        console: where to draw.

    Yields:
        The callback ``(done, total)`` to hand to the sweep, or ``None``.
    """
    if not show:
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    bar = Progress(
        TextColumn("sweeping"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("chunks  {task.fields[rate]}"),
        TimeRemainingColumn(),
        console=console or Console(stderr=True),
        transient=True,
        redirect_stdout=_redirect(),
        redirect_stderr=False,
    )
    task_id = bar.add_task("sweep", total=None, rate="")
    start: list[float] = []  # time and chunks done at the first report

    def update(done: int, total: int) -> None:
        now = time.perf_counter()
        if not start:
            start.extend([now, float(done)])
        dt = now - start[0]
        rate = f"{(done - start[1]) * chunk_samples / dt:,.0f} samples/s" if dt > 0 else ""
        bar.update(task_id, completed=done, total=total, rate=rate, refresh=True)

    with bar:
        yield update


@contextmanager
def activity(
    show: bool,
    label: str,
    unit: str,
    console: Console | None = None,
    delay: float | None = None,
) -> Iterator[Callback | None]:
    """A transient counter on stderr for work that may run long (poses, searches).

    Nothing is drawn during the first ``delay`` seconds, so quick runs print nothing;
    after that (a timer starts it, so a step that reports nothing yet shows too) a bar
    (pulsing while the total is unknown) shows ``done / total unit`` and the time
    elapsed.  With ``unit`` empty it is a spinner with the time elapsed (:func:`busy`).

    Args:
        show: draw it at all (False when stderr is not a terminal); the callback is
            then ``None``.
        label: what is running (``"checking poses"``).
        unit: what is counted (``"poses"``), or ``""`` for nothing counted.
        console: where to draw.
        delay: seconds before anything is drawn (default ``$SINGSCAN_PROGRESS_DELAY``,
            else 2).

    Yields:
        The callback ``(done, total)`` (``total`` 0 when unknown), or ``None``.
    """
    if not show:
        yield None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        SpinnerColumn,
        TextColumn,
        TimeElapsedColumn,
    )

    wait = _delay(delay)
    counted = [BarColumn(), MofNCompleteColumn(), TextColumn(unit)] if unit else []
    bar = Progress(
        SpinnerColumn(),
        TextColumn(label),
        *counted,
        TimeElapsedColumn(),
        console=console or Console(stderr=True),
        transient=True,
        redirect_stdout=_redirect(),
        redirect_stderr=False,
    )
    task = bar.add_task(label, total=None)
    lock = threading.Lock()
    state = {"started": False, "done": False}

    t0 = time.perf_counter()

    def begin() -> None:  # under the lock
        if not state["done"] and not state["started"]:
            bar.start()
            state["started"] = True

    def start() -> None:
        with lock:
            begin()

    def update(done: int, total: int) -> None:
        with lock:
            bar.update(task, completed=done, total=total or None)
            if time.perf_counter() - t0 >= wait:  # do not wait for the timer's thread
                begin()

    timer = threading.Timer(wait, start)
    timer.daemon = True
    timer.start()
    try:
        yield update
    finally:
        timer.cancel()
        with lock:
            state["done"] = True
            if state["started"]:
                bar.stop()


@contextmanager
def busy(
    show: bool, label: str, console: Console | None = None, delay: float | None = None
) -> Iterator[None]:
    """A transient spinner with the time elapsed, for one long step that reports no
    count (a whole path check, servo thresholds): :func:`activity` without a counter.

    Args:
        show: draw it at all (False when stderr is not a terminal).
        label: what is running (``"checking the path"``).
        console: where to draw (stderr by default).
        delay: seconds before anything is drawn.
    """
    with activity(show, label, "", console, delay):
        yield
