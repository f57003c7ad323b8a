"""The table of ``singscan aspects``: the count, each aspect, the evidence, the verdict."""

from __future__ import annotations

import math

from rich.console import Console
from rich.table import Table

from singscan.aspects.result import AspectsResult


def _q(values, deg: bool) -> str:
    return " ".join(f"{math.degrees(v) if deg else v:.3g}" for v in values)


def render_aspects(res: AspectsResult, console: Console, deg: bool = False) -> None:
    """Print ``res`` as tables and lines.

    Args:
        res: the result.
        console: where to print.
        deg: representative configurations in degrees (revolute joints).
    """
    ev = res.evidence
    sure = "settled" if res.certain else "NOT settled (certain: false)"
    console.print(
        f"{res.robot['name']}: {res.count} aspect{'s' if res.count != 1 else ''} ({sure}); "
        f"proven lower bound {ev.lower_bound}; domain {' × '.join(res.domain)}",
        markup=False,
        highlight=False,
    )
    console.print(res.note, markup=False, highlight=False)
    t = Table(title="aspects")
    for col in (
        "#",
        "share",
        "det J",
        "representative q" + (" (deg)" if deg else ""),
        "bounded by",
    ):
        t.add_column(col)
    for a in res.aspects:
        sign = {1: "+", -1: "-", None: ""}[a.det_sign]
        bounds = "; ".join(f"{o}: {sep}" for o, sep, _ in a.bounded_by[:4])
        t.add_row(
            str(a.index),
            f"{100 * a.volume_fraction:.1f}% ± {100 * a.volume_stderr:.1f}",
            sign,
            _q(a.representative, deg),
            bounds,
        )
    console.print(t)
    hist = ", ".join(f"{s}→{c}" for s, c, _ in ev.history)
    console.print(
        f"evidence: {ev.samples} samples ({ev.regular} regular), {ev.certified} of {ev.walks} "
        f"certified joins ({ev.evaluations} Jacobians on the walks); components by samples: "
        f"{hist}; {ev.minor} fragment(s) holding {ev.unassigned} sample(s) not counted; "
        f"separators: {', '.join(ev.separators) or 'none'}",
        markup=False,
        highlight=False,
    )
    b = res.branches
    if b is None:
        return
    console.print(
        f"IK: {b.poses} poses × {b.starts} starts: solutions per pose "
        f"{' '.join(map(str, b.solutions))}; per aspect {' '.join(map(str, b.per_aspect))}; "
        f"{b.unassigned} unassigned",
        markup=False,
        highlight=False,
    )
    style = "bold red" if b.verdict == "cuspidal" else ("green" if b.certain else "yellow")
    console.print(f"verdict: {b.verdict} ({b.rests_on})", style=style, markup=False)
    if b.witness is not None:
        w = b.witness
        console.print(
            f"witness: pose p = {_q(w.position, False)} m; aspect {w.aspect}; "
            f"q_a = {_q(w.solutions[0], deg)}; q_b = {_q(w.solutions[1], deg)}; "
            f"certified path of {len(w.path) - 1} segments (--json lists the waypoints)",
            markup=False,
            highlight=False,
        )
    console.print(f"{res.elapsed:.1f} s", markup=False, highlight=False)
