"""The progress bar of sweeps: chunks done / total and the rate, on stderr.

One bar for every engine (this process, local workers, Dask, shards,
checkpoints): engines report ``(chunks done, chunks total)``; chunks found in
a checkpoint count as done from the start, and the rate counts only chunks
computed in this run.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeRemainingColumn,
)

Callback = Callable[[int, int], None]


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
    bar = Progress(
        TextColumn("sweeping"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("chunks  {task.fields[rate]}"),
        TimeRemainingColumn(),
        console=console or Console(stderr=True),
        transient=True,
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
    show: bool, label: str, unit: str, console: Console | None = None, delay: float = 2.0
) -> Iterator[Callback | None]:
    """A transient counter on stderr for work that may run long (poses, searches).

    Nothing is drawn during the first ``delay`` seconds, so quick runs print nothing;
    after that a bar (a spinner when the total is unknown) shows ``done / total unit``.

    Args:
        show: draw it at all (False when stderr is not a terminal); the callback is
            then ``None``.
        label: what is running (``"checking poses"``).
        unit: what is counted (``"poses"``).
        console: where to draw.
        delay: seconds before anything is drawn.

    Yields:
        The callback ``(done, total)`` (``total`` 0 when unknown), or ``None``.
    """
    if not show:
        yield None
        return
    t0 = time.perf_counter()
    bar = Progress(
        TextColumn(label),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(unit),
        console=console or Console(stderr=True),
        transient=True,
    )
    state: dict[str, TaskID] = {}

    def update(done: int, total: int) -> None:
        if "task" not in state:
            if time.perf_counter() - t0 < delay:
                return
            bar.start()
            state["task"] = bar.add_task(label, total=None)
        bar.update(state["task"], completed=done, total=total or None)

    try:
        yield update
    finally:
        if "task" in state:
            bar.stop()
