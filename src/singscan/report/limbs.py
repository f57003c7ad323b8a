"""Presenting a robot with several limbs: one section per limb, one JSON entry per limb.

``info`` gives ``singscan.info-limbs/1`` (one ``singscan.info/1`` object per
limb) and ``sweep`` ``singscan.sweep-limbs/1`` (:class:`singscan.engines.multilimb.LimbSweeps`);
the tables are those of a single robot, each under a rule naming its limb.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rich.console import Console

from singscan.model.robot import Robot
from singscan.report import (
    end_effectors_json,
    end_effectors_line,
    info_json,
    render_info,
    render_sweep,
)

if TYPE_CHECKING:
    from singscan.engines.multilimb import LimbSweeps


def info_limbs_json(robots: list[Robot], ranks: list[int]) -> dict[str, Any]:
    """The ``singscan.info-limbs/1`` object.

    Args:
        robots: one robot per limb (:func:`singscan.model.loading.load_limbs`).
        ranks: the generic rank of each.

    Returns:
        The robot, its end effectors and one ``singscan.info/1`` object per limb,
        each with its ``limb`` name.
    """
    first = robots[0]
    return {
        "schema": "singscan.info-limbs/1",
        "robot": {"name": first.name, "source": first.source, "limbs": [r.frame for r in robots]},
        "end_effectors": end_effectors_json(first),
        "limbs": [dict(info_json(r, rg), limb=r.frame) for r, rg in zip(robots, ranks)],
    }


def render_info_limbs(robots: list[Robot], ranks: list[int], console: Console) -> None:
    """``info`` of a robot with several limbs: one table per limb, then the frames."""
    first = robots[0]
    console.print(
        f"{first.name}  ({first.source}): {len(robots)} limbs, named after their end effectors",
        markup=False,
        highlight=False,
    )
    for r, rg in zip(robots, ranks):
        console.rule(f"limb {r.frame}", style="cyan")
        render_info(r, rg, console, title=f"{r.name} · limb {r.frame}")
    console.rule(style="cyan")
    console.print(end_effectors_line(first), markup=False, highlight=False)
    frames = [f.name for f in first.model.frames]
    console.print(f"frames ({len(frames)}): " + ", ".join(frames))


def render_limb_sweeps(res: LimbSweeps, console: Console, deg: bool = False) -> None:
    """``sweep`` of a robot with several limbs: one report section per limb."""
    console.print(
        f"{res.name}  ({res.source}): {len(res.limbs)} limbs: {', '.join(res.limbs)}",
        markup=False,
        highlight=False,
    )
    for r in res.results:
        console.rule(f"limb {r.robot.frame}", style="cyan")
        render_sweep(r, console, deg)
    missing = res.limbs[len(res.results) :]
    if missing:
        console.print(f"[bold yellow]not swept (interrupted):[/] {', '.join(missing)}")
