"""Map planning: which panels to draw, and which sweep to run for them.

A joint-plane map covers two joints (a slice of a larger arm: its full
Jacobian, two coordinates varied, the others held); a workspace map covers any
number.  :func:`plan_maps` turns that choice into a :class:`~singscan.sampling.plan.Plan`
(a grid over one or two joints, a Sobol sequence over more), checked before any
sample is evaluated, so a bad choice fails fast.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from singscan._util.outputs import check_writable
from singscan.defaults import DEFAULT_DPI, PANEL_SIZE  # noqa: F401 (maps.PANEL_SIZE)
from singscan.defaults import DEFAULT_MAP_GRID as DEFAULT_GRID
from singscan.defaults import DEFAULT_MAP_SAMPLES as DEFAULT_SAMPLES
from singscan.exceptions import OptionError
from singscan.sampling.plan import Plan, make_plan

if TYPE_CHECKING:
    from singscan.model.robot import Robot

METRICS = ("ratio", "manipulability", "condition")
#: The values of ``kind``: which panels a map file holds.
PANELS = ("joint", "workspace", "both")
PROJECTIONS = ("xy", "xz", "yz", "all")
FORMATS = (".png", ".svg")

#: The width (px at DEFAULT_DPI) each panel beyond the first adds.
EXTRA_PANEL_WIDTH = 520


def parse_size(text: str) -> tuple[int, int]:
    """A figure size written ``WIDTHxHEIGHT`` in pixels.

    Args:
        text: ``800x600`` (``×`` or ``X`` also accepted, an optional ``px``).

    Returns:
        ``(width, height)`` in pixels, each within 100..10000.

    Raises:
        OptionError: ``size`` is not of that form or out of range.
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*(px)?\s*", text, re.ASCII)
    if not m:
        raise OptionError(
            f"{{size}} takes WIDTHxHEIGHT in pixels, such as 800x600; got {text!r}",
            parameter="size",
        )
    w, h = int(m.group(1)), int(m.group(2))
    if not (100 <= w <= 10_000 and 100 <= h <= 10_000):
        raise OptionError(
            f"{{size}}: width and height must be within 100..10000 px, got {w}x{h}",
            parameter="size",
        )
    return w, h


def validate_options(
    out: str | Path | None = None,
    metric: str = "ratio",
    kind: str | None = None,
    projection: str | None = None,
    dpi: float = DEFAULT_DPI,
) -> None:
    """Validate the map file name and drawing options before any work is done.

    Args:
        out: the map file (``.png`` or ``.svg``, in an existing directory), or None.
        metric: one of :data:`METRICS`.
        kind: one of :data:`PANELS`, or None (chosen from the joint count).
        projection: one of :data:`PROJECTIONS`, or None (chosen from the samples).
        dpi: pixels per inch, within 10..1200.

    Raises:
        OptionError: naming the first argument out of its domain.
    """
    if out is not None:
        check_writable(out, "out", FORMATS, ignore_case=True)
    if metric not in METRICS:
        raise OptionError(
            f"unknown {{metric}} {metric!r} (use {', '.join(METRICS)})", parameter="metric"
        )
    if kind is not None and kind not in PANELS:
        raise OptionError(f"unknown {{kind}} {kind!r} (use {', '.join(PANELS)})", parameter="kind")
    if projection is not None and projection not in PROJECTIONS:
        raise OptionError(
            f"unknown {{projection}} {projection!r} (use {', '.join(PROJECTIONS)})",
            parameter="projection",
        )
    if not (isinstance(dpi, (int, float)) and math.isfinite(dpi) and 10 <= dpi <= 1200):
        raise OptionError(f"{{dpi}} must be within 10..1200, got {dpi!r}", parameter="dpi")


def resolve_kind(kind: str | None, joints: Sequence[str], robot: str) -> list[str]:
    """The panels to draw.

    Args:
        kind: ``joint``, ``workspace``, ``both``, or None: both maps when the
            sweep covers two joints, else the workspace alone.
        joints: the names of the swept joints.
        robot: the robot's name, for the message.

    Returns:
        ``["joint"]``, ``["workspace"]`` or ``["joint", "workspace"]``.

    Raises:
        OptionError: a joint-plane map is asked for over a number of joints other than two.
    """
    n = len(joints)
    if kind is None:
        return ["joint", "workspace"] if n == 2 else ["workspace"]
    if kind in ("joint", "both") and n != 2:
        raise OptionError(
            f"the joint-plane map covers two joints, and {robot} moves {n} "
            f"({', '.join(joints)}): choose two with {{joints}} A B "
            "(or draw {kind} workspace)",
            parameter="kind",
        )
    return {"joint": ["joint"], "workspace": ["workspace"], "both": ["joint", "workspace"]}[kind]


def plan_maps(
    robot: Robot,
    joints: Sequence[str] | None = None,
    q: Sequence[float] | None = None,
    *,
    grid: Sequence[int] | None = None,
    samples: int | None = None,
    kind: str | None = None,
) -> Plan:
    """The sweep behind a map: a grid over one or two joints, Sobol samples over more.

    With ``joints``, the sweep is a slice of the whole arm: those joints vary
    over their limits, every other moving joint is held at ``q`` (its full
    Jacobian is evaluated).  Without, all moving joints vary.  With neither
    ``grid`` nor ``samples``: a :data:`DEFAULT_GRID`-point grid per joint over
    at most two joints, else :data:`DEFAULT_SAMPLES` Sobol samples.

    Args:
        robot: the robot to map.
        joints: names of the joints to vary (distinct moving joints), or None for all.
        q: the posture the other joints are held at (rad, or length unit for
            prismatic joints; one value per moving joint), clipped to the
            limits; default: all zero.
        grid: grid points per swept joint (one value, or one per joint).
        samples: Sobol (or grid) sample count.
        kind: the panels that will be drawn (see :func:`resolve_kind`), checked
            here so that a map that cannot be drawn is refused before sweeping.

    Returns:
        The :class:`~singscan.sampling.plan.Plan` to pass to
        :func:`singscan.engines.driver.run_sweep`
        (with ``SweepSettings(keep_samples=True)``), seed 0.

    Raises:
        OptionError: a joint named twice or not a moving joint, a panel that
            cannot be drawn over these joints, or a bad ``grid``/``samples``.
        ConfigurationError: ``q`` has the wrong length or is not finite.
    """
    base = robot.clip(robot.check_q(q) if q is not None else np.zeros(robot.n))
    axes = None
    if joints is not None:
        names = list(joints)
        if len(set(names)) != len(names):
            raise OptionError(
                f"{{joints}}: {', '.join(names)} names a joint twice", parameter="joints"
            )
        unknown = [n for n in names if n not in robot.joints]
        if unknown:
            raise OptionError(
                f"{{joints}}: {', '.join(unknown)} is not a moving joint of "
                f"{robot.name} ({', '.join(robot.joints)})",
                parameter="joints",
            )
        axes = [robot.joints.index(n) for n in names]
    resolve_kind(kind, [robot.joints[a] for a in axes] if axes else robot.joints, robot.name)
    counts = list(grid) if grid is not None else None
    swept_n = len(axes) if axes else robot.n
    if counts is None and samples is None:
        counts, samples = ([DEFAULT_GRID], None) if swept_n <= 2 else (None, DEFAULT_SAMPLES)
    method = "grid" if counts is not None or swept_n <= 2 else "sobol"
    return make_plan(
        robot.limits, method, samples, counts, 0, axes=axes, base=base.tolist() if axes else None
    )


def resolve_projection(projection: str | None, position: np.ndarray) -> list[tuple[int, int]]:
    """Coordinate pairs of the workspace panels.

    Args:
        projection: ``xy``, ``xz``, ``yz``, ``all``, or None: the plane the
            samples lie in when they lie in one normal to an axis (xy for
            planar arms), else the three projections.
        position: ``(N, 3)`` end-effector positions (m).

    Returns:
        Pairs of coordinate indices (0, 1, 2 for x, y, z), one per panel.
    """
    pairs = {"xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
    if projection is None:
        span = np.ptp(position, axis=0) if len(position) else np.zeros(3)
        flat = np.flatnonzero(span <= 1e-9 * max(float(span.max()), 1e-300))
        if flat.size:
            # z first: a planar arm's positions are flat in z (and maybe more).
            keep = [a for a in range(3) if a != (2 if 2 in flat else int(flat[0]))]
            return [(keep[0], keep[1])]
        return list(pairs.values())
    return list(pairs.values()) if projection == "all" else [pairs[projection]]
