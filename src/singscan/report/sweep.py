"""The ``sweep`` renderer: coverage, counts, statistics, families, worst samples."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from rich.console import Console
from rich.table import Table
from rich.text import Text

from singscan.report.format import CLASS_STYLE, fmt, q_vec

if TYPE_CHECKING:
    from singscan.sweep.result import SweepResult

__all__ = ["render_sweep"]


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
            *(
                (
                    "   ",
                    (f"unclassified {c['unclassified']:,}", CLASS_STYLE.get("unclassified", "")),
                )
                if c.get("unclassified")
                else ()
            ),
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
        f"{sm['classified_points']} points classified"
        + (
            (
                "; interrupted: families not classified"
                if res.partial
                else "; --classify-max reached"
            )
            if sm.get("classification_cut")
            else ""
        )
        + ")"
    )
    ft.add_column("family")
    ft.add_column("class")
    ft.add_column("hits", justify="right")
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
            f"{f['coverage']['hits']:,}",
            f"{f['band_fraction']:.2%}",
            q_vec(np.array(f["example_q"]), r, deg),
        )
    if not j["families"]:
        ft.add_row("none found", "", "", "", "")
    console.print(ft)
    for f in j["families"]:
        if f.get("separation"):
            console.print(f"  {f['label']}: {f['separation']}")
        if "structure" in f:
            console.print(f"  {f['label']}: {f['structure']['words']}")
        if "tilt" in f:
            console.print(f"  {f['label']}: {f['tilt']['words']}")
        if f["coverage"]["few"]:
            console.print(f"  {f['label']}: {f['coverage']['words']}")

    wt = Table(title="worst-conditioned samples")
    wt.add_column("q" + (" (deg)" if deg else ""))
    wt.add_column("σ_min", justify="right")
    wt.add_column("κ", justify="right")
    for w in j["worst"][:5]:
        kappa = w["condition_number"]
        wt.add_row(
            q_vec(np.array(w["q"]), r, deg),
            fmt(w["sigma_min"], 3),
            fmt(math.inf if kappa is None else kappa, 3),
        )
    console.print(wt)
