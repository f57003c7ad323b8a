"""Many poses in one call: every configuration of a file analysed in one process.

``check --q-file poses.csv`` reads the poses with the trajectory readers
(:mod:`singscan.trajectory`: CSV with or without a header of joint names,
JSON/YAML lists or ``{joint_names, points}``), then analyses each with
:func:`singscan.analysis.analyze` and gives it a certified singularity-free
radius (:mod:`singscan.distance`).  The robot is loaded, its generic rank
estimated and its Lipschitz bound derived once, so a file of 100 poses costs
about what one ``check`` does: the per-pose work is one SVD, a forward
kinematics and, for singular poses only, the classification probe.  The
nearest-singularity search (``nearest=True``) costs about 0.1 s per pose on a
6-joint arm and is off by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .analysis import Analysis, Settings, analyze
from .distance import Clearance, clearance
from .robot import Robot
from .trajectory import Trajectory, read_trajectory

FLAG_ORDER = ("singular", "ill-conditioned", "gimbal-lock")


@dataclass(frozen=True)
class PoseResult:
    """One analysed pose: its index in the file, analysis and clearance."""

    index: int
    analysis: Analysis
    clearance: Clearance

    def to_json(self) -> dict[str, Any]:
        """A ``singscan.check/1`` object with the pose's ``index`` added."""
        r = self.analysis.robot
        return {
            **self.analysis.to_json(),
            "index": self.index,
            "clearance": self.clearance.to_json(r),
        }


@dataclass(frozen=True)
class PosesResult:
    """Every pose of a file, analysed."""

    robot: Robot
    source: str | None
    poses: tuple[PoseResult, ...]

    @property
    def flags(self) -> list[str]:
        """Conditions met by at least one pose."""
        met = {f for p in self.poses for f in p.analysis.flags}
        return [f for f in FLAG_ORDER if f in met]

    def counts(self) -> dict[str, int]:
        """How many poses meet each condition."""
        return {f: sum(f in p.analysis.flags for p in self.poses) for f in FLAG_ORDER}

    def closest(self) -> PoseResult:
        """The pose with the smallest certified radius."""
        return min(self.poses, key=lambda p: p.clearance.radius)

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.poses/1`` object (see ``singscan schema poses``)."""
        worst = self.closest()
        return {
            "schema": "singscan.poses/1",
            "robot": self.robot.summary(),
            "source": self.source,
            "count": len(self.poses),
            "counts": self.counts(),
            "flags": self.flags,
            "min_certified_radius": worst.clearance.radius,
            "min_certified_radius_index": worst.index,
            "poses": [p.to_json() for p in self.poses],
        }


def check_poses(
    robot: Robot,
    poses: Trajectory | np.ndarray | str | Path,
    settings: Settings | None = None,
    nearest: bool = False,
    deg: bool = False,
) -> PosesResult:
    """Analyse many configurations of one robot.

    Args:
        robot: the robot.
        poses: a file (read by :func:`singscan.trajectory.read_trajectory`), a
            :class:`~singscan.trajectory.Trajectory`, or a ``(K, n)`` array (rad / m).
        settings: thresholds shared with ``check``.
        nearest: also search for the nearest singular configuration of each pose.
        deg: revolute values in the file are in degrees.

    Returns:
        One :class:`PoseResult` per pose, in file order.

    Raises:
        TrajectoryError: the file cannot be read or does not match the robot.
        ConfigurationError: an array row is not one finite value per moving joint.
    """
    settings = settings or Settings()
    source = None
    if isinstance(poses, (str, Path)):
        source = str(poses)
        poses = read_trajectory(poses, robot, deg)
    if isinstance(poses, Trajectory):
        source = poses.source or source
        points = poses.points
    else:
        points = np.atleast_2d(np.asarray(poses, dtype=float))
    results = []
    for k, q in enumerate(points):
        a = analyze(robot, q, settings)
        results.append(PoseResult(k, a, clearance(robot, a.q, settings, search=nearest)))
    return PosesResult(robot, source, tuple(results))


def render_poses(res: PosesResult, console: Any, deg: bool = False) -> None:
    """The ``check --q-file`` table: one row per pose, then a one-line verdict."""
    import math

    from rich.table import Table
    from rich.text import Text

    r = res.robot
    show_deg = not bool(np.any(r.prismatic))
    t = Table(title=f"{r.name} · frame {r.frame} · {len(res.poses)} poses from {res.source}")
    t.add_column("#", justify="right")
    t.add_column("q" + (" (deg)" if deg else ""))
    t.add_column("class")
    t.add_column("κ", justify="right")
    t.add_column("certified" + (" (°)" if show_deg else ""), justify="right")
    if any(p.clearance.searched for p in res.poses):
        t.add_column("nearest found", justify="left")
    t.add_column("flags")
    style = {"regular": "green", "boundary": "bold red", "interior": "bold magenta"}
    for p in res.poses:
        a = p.analysis
        q = np.where(r.prismatic, a.q, np.degrees(a.q)) if deg else a.q
        radius = p.clearance.radius
        row: list[Any] = [
            str(p.index),
            "[" + ", ".join(f"{v:.4g}" for v in q) + "]",
            Text(a.classification.kind, style=style[a.classification.kind]),
            f"{a.condition_number:.4g}" if math.isfinite(a.condition_number) else "∞",
            f"{math.degrees(radius) if show_deg else radius:.3g}",
        ]
        if p.clearance.searched:
            n = p.clearance.nearest
            row.append(
                "–"
                if n is None
                else f"{math.degrees(n.distance) if show_deg else n.distance:.3g} ({n.family})"
            )
        row.append(", ".join(a.flags))
        t.add_row(*row)
    console.print(t)
    counts = res.counts()
    worst = res.closest()
    summary = ", ".join(f"{v} {k}" for k, v in counts.items() if v) or "no pose flagged"
    unit = "°" if show_deg else " (unit-free)"
    scale = math.degrees(worst.clearance.radius) if show_deg else worst.clearance.radius
    console.print(
        f"{len(res.poses)} poses: {summary}; smallest certified radius {scale:.3g}{unit} "
        f"at pose {worst.index}",
        markup=False,
        highlight=False,
    )
