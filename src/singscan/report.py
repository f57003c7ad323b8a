"""Presenting results: rich tables for people, strict JSON for machines."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import IO, TYPE_CHECKING, Any

import numpy as np
from rich.console import Console
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from .analysis import Analysis
from .json_safe import dumps, json_safe  # noqa: F401 (report API)
from .limbs import end_effectors
from .robot import Robot
from .samples_file import SAMPLES_SCHEMA, sample_arrays, write_samples  # noqa: F401 (report API)
from .units import degree_factor

if TYPE_CHECKING:
    from .sweep import SweepResult

CLASS_STYLE = {
    "regular": "bold green",
    "boundary": "bold red",
    "interior": "bold magenta",
    "mixed": "bold yellow",
}


def fmt(x: float | None, digits: int = 4) -> str:
    """Compact number for tables: ``∞`` for infinity, ``–`` for missing."""
    if x is None:
        return "–"
    if not math.isfinite(x):
        return "∞"
    return f"{x:.{digits}g}"


def vec(v: Iterable[float], digits: int = 3) -> str:
    """``[a, b, …]`` with :func:`fmt` numbers (rounding noise below 5e-13 shown as 0)."""
    return "[" + ", ".join(fmt(0.0 if abs(x) < 5e-13 else x, digits) for x in v) + "]"


def _q_vec(q: np.ndarray, robot: Robot, deg: bool) -> str:
    return vec(np.asarray(q) * degree_factor(robot.prismatic, deg), 4)


def _q_text(robot: Robot, q: np.ndarray, deg: bool) -> str:
    shown = np.asarray(q) * degree_factor(robot.prismatic, deg)
    parts = []
    for k, name in enumerate(robot.joints):
        unit = "°" if deg and not robot.prismatic[k] else ""
        parts.append(f"{name} {shown[k]:.4g}{unit}")
    return ", ".join(parts)


def explain_lines(a: Analysis, deg: bool = False) -> list[str]:
    """The probe's evidence in a few sentences a person can check (``check --explain``)."""
    c = a.classification
    if not c.singular:
        return ["regular: the Jacobian has its generic rank, nothing to probe"]
    L, r = a.robot.length_scale, a.robot
    lin = [i for i, row in enumerate(r.task) if not row.startswith("w")]
    lines = []
    if c.method == "second-order":
        lines.append(
            "second order: every direction u of the lost subspace has λ_max(H_u) > 0, so the "
            "self-motions of q alone move the end effector to both sides"
        )
    for k, t in enumerate(c.evidence):
        d = t.direction
        name = f"u{k + 1} = {vec(d.u)}" + (f" ({t.words})" if t.words else "")
        lines.append(f"{name}: λ_max(H_u) = {d.lambda_max:.2g}, λ_min(H_u) = {d.lambda_min:.2g}")
        for sd in t.sides:
            a0 = sd.attempts[0]
            sign = "+" if sd.sign > 0 else "−"
            size = ", ".join(f"{x.epsilon:.2g}" for x in sd.attempts)
            size += f" (largest ×L = {a0.epsilon * L:.2g} length units)" if lin else ""
            reached = [x for x in sd.attempts if x.witness is not None]
            if reached:
                w = reached[-1]
                assert w.witness is not None
                text = (
                    f"  {sign}ε·u{k + 1} for ε = {size}: reached"
                    + ("" if len(reached) == len(sd.attempts) else " only at some ε")
                    + f"; at ε = {w.epsilon:.2g} by q = {_q_vec(w.witness, r, deg)} "
                    f"(residual {w.residual:.1g})"
                )
            else:
                ratio = min(x.residual / x.epsilon for x in sd.attempts)
                text = (
                    f"  {sign}ε·u{k + 1} for ε = {size}: NOT reached from {a0.starts} "
                    f"starts (best residuals {', '.join(f'{x.residual:.1g}' for x in sd.attempts)}"
                    f", at least {ratio:.2g}·ε)"
                )
            lines.append(text)
    lines.append(
        "certain: the verdict holds at every ε and every residual is clear"
        if c.certain
        else "UNCERTAIN: see the reason above"
    )
    return lines


def render_check(a: Analysis, console: Console, deg: bool = False, explain: bool = False) -> None:
    """The ``check`` panel: verdict first, then the numbers behind it."""
    c = a.classification
    head = Text()
    head.append(f"{c.kind.upper()}", style=CLASS_STYLE[c.kind])
    head.append(f"  rank {a.rank} of generic {a.generic_rank}")
    if not c.certain:
        head.append("  (UNCERTAIN)", style="bold yellow")
    head.append("\n" + c.reason + "\n")
    # Algorithmic singularities, stated apart so they are never mistaken for kinematic ones.
    e = a.euler
    if e.gimbal_lock:
        head.append(
            f"representation: GIMBAL LOCK in {e.convention} Euler angles "
            f"(|det T| = {abs(e.det_T):.2g} < {a.settings.gimbal_tol:g})"
            f"{' — the mechanism itself is regular' if not a.singular else ''}\n",
            style="bold yellow",
        )
    else:
        head.append(
            f"representation: {e.convention} Euler angles regular (det T = {e.det_T:.3g})\n"
        )
    if a.ill_conditioned:
        head.append(
            f"numerics: ILL-CONDITIONED for pseudoinverse IK (κ = "
            f"{fmt(a.condition_number)} > {a.settings.kappa:g}); use damping "
            f"λ = {a.damping:.3g}\n",
            style="bold yellow",
        )
    else:
        head.append(
            f"numerics: well conditioned (κ = {fmt(a.condition_number)} ≤ {a.settings.kappa:g})\n"
        )
    if a.outside_limits:
        # The boundary test searches within the limits: say it when q is not.
        head.append(
            "q is OUTSIDE the joint limits: the boundary/interior verdict "
            "considers configurations within the limits only\n",
            style="bold yellow",
        )
    r = a.robot
    title = f"{r.name} · frame {r.frame} · task {' '.join(r.task)}"
    head.rstrip()
    console.print(Panel(head, title=title, expand=False))

    t = Table(show_header=False, box=None, padding=(0, 2))
    t.add_column(style="cyan")
    t.add_column()
    t.add_row("q" + (" (deg)" if deg else ""), _q_text(r, a.q, deg))
    t.add_row("singular values", vec(a.singular_values, 4))
    t.add_row("σ_min (σ_rg)", fmt(a.sigma_min))
    t.add_row("condition number κ", fmt(a.condition_number))
    t.add_row("manipulability w", fmt(a.manipulability))
    t.add_row("‖J⁺‖₂ = 1/σ_rg", fmt(a.pinv_norm))
    t.add_row("‖J⁺‖₂ truncated 1/σ_r", fmt(a.pinv_truncated_norm))
    t.add_row("DLS damping λ", f"{a.damping:.3g}  → damped norm {fmt(a.damped_norm)}")
    t.add_row(f"Euler {e.convention} (rad)", vec(e.angles, 4))
    t.add_row("position", vec(a.position, 4))
    for k, u in enumerate(c.lost_directions):
        t.add_row("lost direction" + (f" {k + 1}" if len(c.lost_directions) > 1 else ""), vec(u))
    for k in range(a.null_space.shape[1]):
        t.add_row(
            "null space" + (f" {k + 1}" if a.null_space.shape[1] > 1 else ""),
            vec(a.null_space[:, k]),
        )
    t.add_row(
        "length scale L",
        f"{r.length_scale:.4g} length units per radian (linear rows "
        "divided by L, prismatic columns multiplied by L)",
    )
    console.print(t)
    if explain:
        console.print(Text("evidence", style="bold"))
        for line in explain_lines(a, deg):
            console.print(Text(line))


def info_json(robot: Robot, generic_rank: int) -> dict[str, Any]:
    """The ``singscan.info/1`` object."""
    model = robot.model
    return {
        "schema": "singscan.info/1",
        "robot": robot.summary(),
        "joints": [
            {
                "name": n,
                "type": "prismatic" if p else ("continuous" if c else "revolute"),
                "lower": float(lo),
                "upper": float(hi),
            }
            for n, p, c, (lo, hi) in zip(
                robot.joints, robot.prismatic, robot.continuous, robot.limits
            )
        ],
        "frames": [f.name for f in model.frames],
        "generic_rank": generic_rank,
        "end_effectors": end_effectors_json(robot),
    }


def end_effectors_json(robot: Robot) -> list[dict[str, Any]]:
    """The end effectors found in the robot's model (one per limb), with chain lengths."""
    return [
        {"frame": e.frame, "chain": e.chain, "preferred": e.preferred}
        for e in end_effectors(robot.model)
    ]


def end_effectors_line(robot: Robot) -> str:
    """``end effectors: tool0 (6 joints)``: the line ``info`` prints about them."""
    found = end_effectors_json(robot)
    if not found:
        return "end effectors: none found"
    return "end effectors: " + ", ".join(
        f"{e['frame']} ({e['chain']} joint{'s' if e['chain'] != 1 else ''})" for e in found
    )


def render_info(
    robot: Robot, generic_rank: int, console: Console, title: str | None = None
) -> None:
    """The ``info`` table: joints (limits in rad / length unit), frame, task, generic rank;
    then, without a ``title`` (one limb among several), the end effectors and frames."""
    t = Table(title=title or f"{robot.name}  ({robot.source})")
    t.add_column("#", justify="right")
    t.add_column("joint")
    t.add_column("type")
    t.add_column("lower", justify="right")
    t.add_column("upper", justify="right")
    for k, j in enumerate(info_json(robot, generic_rank)["joints"]):
        t.add_row(str(k + 1), j["name"], j["type"], f"{j['lower']:.4g}", f"{j['upper']:.4g}")
    console.print(t)
    console.print(
        f"frame [cyan]{robot.frame}[/]  task [cyan]{' '.join(robot.task)}[/]  "
        f"generic rank [cyan]{generic_rank}[/]  length scale "
        f"[cyan]{robot.length_scale:.4g}[/] length units per radian"
    )
    if title is None:
        console.print(end_effectors_line(robot), markup=False, highlight=False)
        frames = [f.name for f in robot.model.frames]
        console.print(f"frames ({len(frames)}): " + ", ".join(frames))


def render_robots(builtin: dict[str, str], erd: list[str], console: Console) -> None:
    """The ``robots`` listing: built-in specs and example-robot-data names."""
    t = Table(title="built-in specs")
    t.add_column("name")
    t.add_column("description")
    for name, desc in builtin.items():
        t.add_row(name, desc)
    console.print(t)
    console.print("[bold]example-robot-data[/] (use the name as ROBOT): " + ", ".join(erd))


def render_sweep(res: SweepResult, console: Console, deg: bool = False) -> None:
    """The ``sweep`` report: coverage, counts, statistics, families, worst samples."""
    j = res.to_json()
    r = res.robot
    sm = j["summary"]
    st = j["settings"]
    title = (
        f"{r.name} · frame {r.frame} · task {' '.join(r.task)} · generic rank {res.generic_rank}"
    )
    cov = Table(
        title=title + ("  [PARTIAL: interrupted]" if res.partial else ""),
        show_header=False,
        box=None,
        padding=(0, 2),
    )
    cov.add_column(style="cyan")
    cov.add_column()
    grid = f" ({'×'.join(map(str, st['grid']))})" if st["grid"] else ""
    cov.add_row(
        "coverage",
        f"{st['method']}{grid}, {sm['samples']:,} samples, seed {st['seed']}, "
        f"{res.workers} worker{'s' if res.workers > 1 else ''}",
    )
    cps = sm["configs_per_s"]
    cov.add_row("time", f"{sm['elapsed_s']:.2f} s ({fmt(cps, 3)} configs/s)")
    c = sm["counts"]
    cov.add_row(
        "classes",
        Text.assemble(
            (f"regular {c['regular']:,}", CLASS_STYLE["regular"]),
            "   ",
            (f"boundary {c['boundary']:,}", CLASS_STYLE["boundary"]),
            "   ",
            (f"interior {c['interior']:,}", CLASS_STYLE["interior"]),
        ),
    )
    cov.add_row(
        "flags",
        f"ill-conditioned (κ > {st['kappa']:g}) {sm['ill_conditioned']:,}   "
        f"gimbal lock ({st['euler']}) {sm['gimbal_lock']:,}   "
        f"in band (σ ratio < {st['band']:g}) {sm['in_band']:,}",
    )
    console.print(cov)

    qt = Table(title="distribution", box=None)
    qt.add_column("")
    keys = list(sm["sigma_min_quantiles"])
    for k in keys:
        qt.add_column(k, justify="right")
    qt.add_row("σ_min", *[fmt(sm["sigma_min_quantiles"][k], 3) for k in keys])
    kq = sm["condition_number_quantiles"]
    qt.add_row("condition number", *[fmt(math.inf if kq[k] is None else kq[k], 3) for k in keys])
    console.print(qt)

    ft = Table(
        title=f"singular families ({len(j['families'])}; "
        f"{sm['classified_points']} points classified)"
    )
    ft.add_column("family")
    ft.add_column("class")
    ft.add_column("refined", justify="right")
    ft.add_column("band fraction", justify="right")
    ft.add_column("example q")
    for f in j["families"]:
        kind = f["classification"]
        detail = (
            " — " + " / ".join(f"{k} {v}" for k, v in sorted(f["kinds"].items()))
            if kind == "mixed"
            else ""
        )
        if f.get("uncertain"):
            detail += f" ({f['uncertain']} uncertain)"
        ft.add_row(
            f["label"],
            Text(kind + detail, style=CLASS_STYLE.get(kind, "")),
            f"{f['count']:,}",
            f"{f['band_fraction']:.2%}",
            _q_vec(np.array(f["example_q"]), r, deg),
        )
    if not j["families"]:
        ft.add_row("none found", "", "", "", "")
    console.print(ft)
    for f in j["families"]:
        if f.get("separation"):
            console.print(f"  {f['label']}: {f['separation']}")
        if "structure" in f:
            console.print(f"  {f['label']}: {f['structure']['words']}")

    wt = Table(title="worst-conditioned samples")
    wt.add_column("q" + (" (deg)" if deg else ""))
    wt.add_column("σ_min", justify="right")
    wt.add_column("κ", justify="right")
    for w in j["worst"][:5]:
        kappa = w["condition_number"]
        wt.add_row(
            _q_vec(np.array(w["q"]), r, deg),
            fmt(w["sigma_min"], 3),
            fmt(math.inf if kappa is None else kappa, 3),
        )
    console.print(wt)


# ---------------------------------------------------------------------------
# singscan path
# ---------------------------------------------------------------------------
if TYPE_CHECKING:
    from .path import PathPoint, PathResult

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
        _q_vec(a.q, robot, deg),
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
    """The ``path`` report: verdict, worst point, the summary table, the events
    and, with ``waypoints``, every waypoint (printed in blocks as analysed)."""
    r = res.robot
    traj = res.trajectory
    K = len(traj)
    head = Text()
    head.append(
        f"{K} waypoint{'s' if K != 1 else ''}, {max(K - 1, 0)} segment"
        f"{'s' if K != 2 else ''}, {res.checked_points:,} points checked "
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
    if waypoints:
        _render_waypoints(res, console, deg, unit)

    if not res.events:
        return
    et = Table(title="events (lowest point of each dip)")
    et.add_column("kind")
    et.add_column("where")
    if traj.times is not None:
        et.add_column("time (s)", justify="right")
    _point_columns(et, unit, "classification")
    for e in res.events:
        row: list[str | Text] = [Text(_kind(e), style=KIND_STYLE.get(_kind(e), "")), _where(e)]
        if traj.times is not None:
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
    r, times = res.robot, res.trajectory.times

    def table(first: bool) -> Table:
        wt = Table(title="waypoints" if first else None, show_header=first)
        wt.add_column("#", justify="right")
        if times is not None:
            wt.add_column("time (s)", justify="right")
        _point_columns(wt, unit, "class")
        wt.add_column("det T", justify="right")
        wt.add_column("flags")
        return wt

    wt = table(True)
    for p in res.iter_waypoints():
        a = p.analysis
        row: list[str | Text] = [str(p.waypoint)]
        if times is not None:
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
    if wt.row_count:
        console.print(wt)


def write_path_json(
    res: PathResult, fh: IO[str], waypoints: bool = False, extra: dict[str, Any] | None = None
) -> None:
    """The ``singscan.path/2`` JSON of ``path --json``, written to ``fh``.

    With ``waypoints``, the ``waypoints`` array comes last and is written one
    entry at a time as each waypoint is analysed, so memory does not grow with
    the trajectory.  The text equals ``dumps(res.to_json(waypoints))``; ``extra``
    keys (e.g. ``clearance``) are added before the waypoints.
    """
    from .path import waypoint_json

    doc = {**res.to_json(), **(extra or {})}
    if not waypoints:
        fh.write(dumps(doc) + "\n")
        return
    marker = "\u0000waypoints\u0000"
    doc["waypoints"] = marker
    before, after = dumps(doc).split(json.dumps(marker))
    fh.write(before + "[")
    for k, p in enumerate(res.iter_waypoints()):
        entry = dumps(waypoint_json(p)).replace("\n", "\n    ")
        fh.write(("," if k else "") + "\n    " + entry)
    fh.write("\n  ]" + after + "\n")
