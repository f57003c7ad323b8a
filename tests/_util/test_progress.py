"""The sweep progress bar: chunks done / total and a rate, only when asked for."""

from __future__ import annotations

import io

from rich.console import Console

from singscan._util.progress import progress_bar


def test_no_bar_means_no_callback():
    with progress_bar(False, 100) as update:
        assert update is None


def test_bar_shows_chunks_and_rate():
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=120)
    with progress_bar(True, 1000, console) as update:
        assert update is not None
        update(2, 10)  # two chunks found done (a checkpoint): not in the rate
        update(5, 10)
        console.file.flush()
        bar = buf.getvalue()
    assert "5/10" in bar and "samples/s" in bar
