"""The report of ``singscan path`` on many trajectories: one row each, then the totals."""

from __future__ import annotations

import math
from typing import IO

from rich.console import Console
from rich.table import Table
from rich.text import Text

from singscan._util.json_safe import dumps
from singscan.clearance.distance import in_degrees
from singscan.path.many import ManyPaths
from singscan.path.result import EVENT_KINDS

__all__ = ["render_paths", "write_paths_json"]

_STATUS = {"ok": "green", "failed": "bold red", "error": "bold yellow"}


def render_paths(many: ManyPaths, console: Console) -> None:
    """A table of the trajectories (waypoints, events of each kind, lowest
    σ_min/σ_max, certified clearance, verdict) and a line of totals."""
    assert len(EVENT_KINDS) == 4
    deg = in_degrees(many.robot)
    table = Table(title=f"{many.robot.name}: {many.sources} trajectories", title_justify="left")
    table.add_column("trajectory", overflow="fold")
    table.add_column("waypoints", justify="right")
    for head in ("singular", "near", "ill-cond.", "gimbal"):  # events, as EVENT_KINDS
        table.add_column(head, justify="right")
    table.add_column("min ratio", justify="right")
    table.add_column("clearance" + (" °" if deg else ""), justify="right")
    table.add_column("verdict")
    for o in many.outcomes:
        status = Text(o.status, style=_STATUS[o.status])
        res = o.result
        if res is None:
            blanks = [""] * (len(EVENT_KINDS) + 3)
            table.add_row(o.source, *blanks, status)
            continue
        counts = {k: 0 for k in EVENT_KINDS}
        for e in res.events:
            counts[str(e.kind)] += 1
        gap = res.clearance
        clear = "" if gap is None else f"{math.degrees(gap.radius) if deg else gap.radius:.3g}"
        if res.interrupted:
            status.append(" (interrupted)", style="yellow")
        table.add_row(
            o.source,
            f"{res.waypoint_total:,}",
            *(str(counts[k]) for k in EVENT_KINDS),
            f"{res.min_ratio:.3g}",
            clear,
            status,
        )
    console.print(table)  # the errors themselves go to stderr (the command prints them)
    left = many.sources - len(many.outcomes)
    line = (
        f"{many.sources} trajectories: {many.count('ok')} ok, {many.count('failed')} failed, "
        f"{many.count('error')} could not be checked"
    )
    if left:
        line += f", {left} not checked (interrupted)"
    console.print(line, highlight=False)


def write_paths_json(many: ManyPaths, fh: IO[str]) -> None:
    """The ``singscan.paths/1`` JSON, written to ``fh``."""
    fh.write(dumps(many.to_json()) + "\n")
