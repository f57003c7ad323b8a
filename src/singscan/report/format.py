"""Shared pieces of the rich renderers: number and vector formatting, class colours."""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from singscan._util.units import degree_factor
from singscan.model.robot import Robot

__all__ = ["CLASS_STYLE", "fmt", "q_text", "q_vec", "vec"]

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


def q_vec(q: np.ndarray, robot: Robot, deg: bool) -> str:
    """A configuration as :func:`vec` (revolute joints in degrees with ``deg``)."""
    return vec(np.asarray(q) * degree_factor(robot.prismatic, deg), 4)


def q_text(robot: Robot, q: np.ndarray, deg: bool) -> str:
    """``joint value, …`` for every joint (revolute joints in degrees with ``deg``)."""
    shown = np.asarray(q) * degree_factor(robot.prismatic, deg)
    parts = []
    for k, name in enumerate(robot.joints):
        unit = "°" if deg and not robot.prismatic[k] else ""
        parts.append(f"{name} {shown[k]:.4g}{unit}")
    return ", ".join(parts)
