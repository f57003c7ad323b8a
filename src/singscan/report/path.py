"""The ``path`` renderers: the rich report and the streamed ``singscan.path/2`` JSON."""

from __future__ import annotations

import json
from typing import IO, TYPE_CHECKING, Any

from rich.console import Console
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from singscan._util.json_safe import dumps
from singscan.classify.analysis import Analysis
from singscan.model.robot import Robot
from singscan.report.format import CLASS_STYLE, fmt, q_vec

if TYPE_CHECKING:
    from singscan.path.check import PathPoint, PathResult

__all__ = ["KIND_STYLE", "WAYPOINT_BLOCK", "render_path", "write_path_json"]

KIND_STYLE = {
    "singular": "bold red",
    "near-singular": "red",
    "ill-conditioned": "yellow",
    "gimbal-lock": "yellow",
}


def _kind(p: PathPoint) -> str:
    """The kind of an event (every event has one; a plain point has none)."""
    return p.kind or ""


def _point_columns(table: Table, unit: str, class_title: str) -> None:
    """The columns :func:`_point_cells` fills."""
    table.add_column("q" + unit)
    table.add_column("σ_min", justify="right")
    table.add_column("κ", justify="right")
    table.add_column(class_title)


def _point_cells(a: Analysis, robot: Robot, deg: bool) -> list[str | Text]:
    """q, σ_min, κ and class of an analysed path point, as table cells."""
    kind = a.classification.kind
    return [
        q_vec(a.q, robot, deg),
        fmt(a.sigma_min, 3),
        fmt(a.condition_number, 3),
        Text(kind, style=CLASS_STYLE[kind]),
    ]


def _where(p: PathPoint) -> str:
    if p.waypoint is not None:
        return f"waypoint {p.waypoint}"
    return f"segment {p.segment}, t = {p.t:.6f}"


def render_path(
    res: PathResult, console: Console, deg: bool = False, waypoints: bool = False
) -> None:
    """The ``path`` report: verdict, worst point, the summary table, the events,
    the clearance (when computed) and, with ``waypoints``, every waypoint
    (printed in blocks as analysed; not after an interrupted check)."""
    r = res.robot
    traj = res.trajectory
    K = res.waypoint_total
    head = Text()
    if res.interrupted:
        head.append(
            f"INTERRUPTED: the path is checked up to waypoint {int(res.reached)} "
            f"(s = {res.reached:.6g}) of the {K:,} read; everything below covers that part\n",
            style="bold yellow",
        )
    head.append(
        f"{K} waypoint{'s' if K != 1 else ''}{' read' if res.interrupted else ''}, "
        f"{max(K - 1, 0)} segment{'s' if K != 2 else ''}, {res.checked_points:,} points checked "
        f"(step {res.step:g} rad, path length {res.length:.4g} rad)\n"
    )
    if res.events:
        counts: dict[str, int] = {}
        for e in res.events:
            counts[_kind(e)] = counts.get(_kind(e), 0) + 1
        head.append(f"{len(res.events)} EVENT{'S' if len(res.events) != 1 else ''}: ", style="bold")
        for k, (kind, n) in enumerate(counts.items()):
            head.append(("" if k == 0 else ", ") + f"{n} {kind}", style=KIND_STYLE.get(kind, ""))
        head.append("\n")
    else:
        head.append(
            "no singular, near-singular, ill-conditioned or gimbal-lock point on the path\n",
            style="bold green",
        )
    w = res.worst
    head.append(
        f"worst: σ_min/σ_max = {w.ratio:.3g} (κ = {fmt(w.analysis.condition_number)}) "
        f"at {_where(w)}, {w.analysis.classification.kind}\n"
    )
    head.append(
        f"ill-conditioned (κ > {res.settings.kappa:g}) over "
        f"{res.ill_conditioned_fraction:.1%} of the path; near-singular below "
        f"σ_min/σ_max = {res.near:g}\n"
    )
    if res.margin is not None:
        if res.below_margin:
            head.append(
                f"margin {res.margin:g}: BELOW (σ_min/σ_max reaches {w.ratio:.3g})\n",
                style="bold red",
            )
        else:
            head.append(
                f"margin {res.margin:g}: kept (σ_min/σ_max ≥ {w.ratio:.3g})\n", style="green"
            )
    title = f"{r.name} · frame {r.frame} · task {' '.join(r.task)}"
    title += "  [PARTIAL: interrupted]" if res.interrupted else ""
    console.print(Panel(head, title=title, subtitle=traj.source or "", expand=False))

    unit = " (deg)" if deg else ""
    st = Table(title="summary (waypoints from the checked measures)")
    for title in ("condition", "events", "waypoints", "first event at s", "last event at s"):
        st.add_column(title, justify="left" if title == "condition" else "right")
    for srow in res.summary():
        st.add_row(
            Text(srow["kind"], style=KIND_STYLE[srow["kind"]] if srow["events"] else ""),
            str(srow["events"]),
            f"{srow['waypoints']:,}",
            fmt(srow["first_s"], 8),
            fmt(srow["last_s"], 8),
        )
    console.print(st)
    if res.clearance is not None:
        console.print(res.clearance.describe(r), markup=False, highlight=False)
    if waypoints and not res.interrupted:
        _render_waypoints(res, console, deg, unit)

    if not res.events:
        return
    et = Table(title="events (lowest point of each dip)")
    et.add_column("kind")
    et.add_column("where")
    if traj.has_time:
        et.add_column("time (s)", justify="right")
    _point_columns(et, unit, "classification")
    for e in res.events:
        row: list[str | Text] = [Text(_kind(e), style=KIND_STYLE.get(_kind(e), "")), _where(e)]
        if traj.has_time:
            row.append(f"{e.time:.4g}")
        row += _point_cells(e.analysis, r, deg)
        et.add_row(*row)
    console.print(et)
    for e in res.events:
        if e.analysis.singular:
            console.print(f"  {_where(e)}: {e.analysis.classification.reason}")


#: Waypoint rows per printed table: rich lays a table out whole, so a long
#: trajectory is printed block by block.
WAYPOINT_BLOCK = 500


def _render_waypoints(res: PathResult, console: Console, deg: bool, unit: str) -> None:
    r, timed = res.robot, res.trajectory.has_time

    def table(first: bool) -> Table:
        wt = Table(title="waypoints" if first else None, show_header=first)
        wt.add_column("#", justify="right")
        if timed:
            wt.add_column("time (s)", justify="right")
        _point_columns(wt, unit, "class")
        wt.add_column("det T", justify="right")
        wt.add_column("flags")
        return wt

    wt = table(True)
    try:
        for p in res.iter_waypoints():
            a = p.analysis
            row: list[str | Text] = [str(p.waypoint)]
            if timed:
                row.append(f"{p.time:.4g}")
            row += _point_cells(a, r, deg)
            row += [
                Text(f"{a.euler.det_T:.3g}", style="yellow" if a.euler.gimbal_lock else ""),
                ", ".join(a.flags),
            ]
            wt.add_row(*row)
            if wt.row_count == WAYPOINT_BLOCK:
                console.print(wt)
                wt = table(False)
    except KeyboardInterrupt:
        if wt.row_count:
            console.print(wt)
        console.print("waypoints: INTERRUPTED after the rows above", style="bold yellow")
        raise
    if wt.row_count:
        console.print(wt)


def write_path_json(
    res: PathResult, fh: IO[str], waypoints: bool = False, extra: dict[str, Any] | None = None
) -> None:
    """The ``singscan.path/2`` JSON of ``path --json``, written to ``fh``.

    With ``waypoints``, the ``waypoints`` array comes last and is written one
    entry at a time as each waypoint is analysed, so memory does not grow with
    the trajectory.  The text equals ``dumps(res.to_json(waypoints))``; ``extra``
    keys are added before the waypoints.  After an interrupted check the
    waypoints are not listed; an interrupt during the listing closes the
    array, adds ``"waypoints_complete": false`` (the document stays valid) and
    is raised again.
    """
    from singscan.path.check import waypoint_json

    doc = {**res.to_json(), **(extra or {})}
    if not waypoints or res.interrupted:
        fh.write(dumps(doc) + "\n")
        return
    marker = "\u0000waypoints\u0000"
    doc["waypoints"] = marker
    before, after = dumps(doc).split(json.dumps(marker))
    fh.write(before + "[")
    try:
        for k, p in enumerate(res.iter_waypoints()):
            entry = dumps(waypoint_json(p)).replace("\n", "\n    ")
            fh.write(("," if k else "") + "\n    " + entry)
    except KeyboardInterrupt:
        fh.write('\n  ],\n  "waypoints_complete": false' + after + "\n")
        raise
    fh.write("\n  ]" + after + "\n")
