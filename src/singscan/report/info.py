"""The ``info`` and ``robots`` renderers, and the ``singscan.info/1`` object."""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.table import Table

from singscan.model.limbs import end_effectors
from singscan.model.robot import Robot

__all__ = [
    "end_effectors_json",
    "end_effectors_line",
    "info_json",
    "render_info",
    "render_robots",
]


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
