"""Many poses in one call: every configuration of a file analysed in one process.

``check --q-file poses.csv`` reads the poses with the trajectory readers
(:mod:`singscan.trajectory.waypoints`: CSV with or without a header of joint names,
JSON/YAML lists or ``{joint_names, points}``), then analyses each with
:func:`singscan.classify.analysis.analyze` and gives it a certified singularity-free
radius (:mod:`singscan.clearance.distance`).  The robot is loaded, its generic rank
estimated and its Lipschitz bound derived once, so a file of 100 poses costs
about what one ``check`` does: the per-pose work is one SVD, a forward
kinematics and, for singular poses only, the classification probe.  The
nearest-singularity search (``nearest=True``) costs about 0.1 s per pose on a
6-joint arm and is off by default.

Memory.  :func:`iter_poses` reads a CSV file block by block and yields one
:class:`PoseResult` at a time; :class:`PosesTally` keeps what the summary needs
(counts and the smallest radius), and :func:`write_poses_json` and
:func:`render_poses_stream` write each pose as it comes, so ``check --q-file``
holds a bounded number of poses whatever the file's length.
:func:`check_poses` keeps every result (for the Python API).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np

from singscan._util.json_safe import dumps
from singscan.classify.analysis import Analysis, Settings, analyze
from singscan.clearance.distance import Clearance, clearance
from singscan.model.robot import Robot
from singscan.trajectory.waypoints import Trajectory, TrajectoryFile, open_trajectory

#: Poses per table of the ``check --q-file`` text output (one table per block).
TABLE_ROWS = 1000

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


@dataclass
class PosesTally:
    """What the summary of many poses needs, accumulated one pose at a time.

    Attributes:
        count: poses seen.
        counts: poses meeting each condition of :data:`FLAG_ORDER`.
        closest_index: index of the pose with the smallest certified radius (first one).
        closest_radius: that radius (unit-free, rad).
    """

    count: int = 0
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(FLAG_ORDER, 0))
    closest_index: int = -1
    closest_radius: float = float("inf")

    def add(self, p: PoseResult) -> None:
        """Count one more pose."""
        for f in p.analysis.flags:
            if f in self.counts:
                self.counts[f] += 1
        if self.closest_index < 0 or p.clearance.radius < self.closest_radius:
            self.closest_index, self.closest_radius = p.index, p.clearance.radius
        self.count += 1

    @property
    def flags(self) -> list[str]:
        """Conditions met by at least one pose."""
        return [f for f in FLAG_ORDER if self.counts[f]]

    def to_json(self) -> dict[str, Any]:
        """The summary fields of ``singscan.poses/1``."""
        return {
            "count": self.count,
            "counts": dict(self.counts),
            "flags": self.flags,
            "min_certified_radius": self.closest_radius,
            "min_certified_radius_index": self.closest_index,
        }


def _tally(poses: Iterable[PoseResult]) -> PosesTally:
    t = PosesTally()
    for p in poses:
        t.add(p)
    return t


@dataclass(frozen=True)
class PosesResult:
    """Every pose of a file, analysed (held in memory: the Python API)."""

    robot: Robot
    source: str | None
    poses: tuple[PoseResult, ...]

    @property
    def flags(self) -> list[str]:
        """Conditions met by at least one pose."""
        return _tally(self.poses).flags

    def counts(self) -> dict[str, int]:
        """How many poses meet each condition."""
        return _tally(self.poses).counts

    def closest(self) -> PoseResult:
        """The pose with the smallest certified radius (the first of equals)."""
        return self.poses[_tally(self.poses).closest_index]

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.poses/1`` object (see ``singscan schema poses``)."""
        return {
            **header_json(self.robot, self.source),
            **_tally(self.poses).to_json(),
            "poses": [p.to_json() for p in self.poses],
        }


def header_json(robot: Robot, source: str | None) -> dict[str, Any]:
    """The fields of ``singscan.poses/1`` known before any pose is analysed."""
    return {"schema": "singscan.poses/1", "robot": robot.summary(), "source": source}


def iter_poses(
    robot: Robot,
    poses: Trajectory | np.ndarray | str | Path,
    settings: Settings | None = None,
    nearest: bool = False,
    deg: bool = False,
) -> tuple[str | None, Iterator[PoseResult]]:
    """Analyse many configurations of one robot, one at a time.

    Args:
        robot: the robot.
        poses: a file (a CSV file is read block by block, see
            :func:`singscan.trajectory.waypoints.open_trajectory`), a
            :class:`~singscan.trajectory.waypoints.Trajectory`, or a ``(K, n)`` array (rad / m).
        settings: thresholds shared with ``check``.
        nearest: also search for the nearest singular configuration of each pose.
        deg: revolute values in the file are in degrees.

    Returns:
        ``(source, results)``: the file the poses came from (or ``None``) and an
        iterator of one :class:`PoseResult` per pose, in file order.

    Raises:
        TrajectoryError: the file cannot be read or does not match the robot (every
            row is checked before this returns).
        ConfigurationError: an array row is not one finite value per moving joint.
    """
    settings = settings or Settings()
    source = None
    read: Trajectory | TrajectoryFile | None = None
    if isinstance(poses, (str, Path)):
        source = str(poses)
        read = open_trajectory(poses, robot, deg)
    elif isinstance(poses, Trajectory):
        read = poses
    if read is None:
        blocks: Iterable[np.ndarray] = [np.atleast_2d(np.asarray(poses, dtype=float))]
    else:
        source = read.source or source
        # Every row checked before any is analysed (a CSV file is read twice, in blocks):
        # a bad last row must not cut a document already half written.
        for _ in read.blocks():
            pass
        blocks = (b.points for b in read.blocks())

    def results() -> Iterator[PoseResult]:
        k = 0
        for points in blocks:
            for q in points:
                a = analyze(robot, q, settings)
                yield PoseResult(k, a, clearance(robot, a.q, settings, search=nearest))
                k += 1

    return source, results()


def check_poses(
    robot: Robot,
    poses: Trajectory | np.ndarray | str | Path,
    settings: Settings | None = None,
    nearest: bool = False,
    deg: bool = False,
) -> PosesResult:
    """Analyse many configurations of one robot, every result kept (see :func:`iter_poses`).

    Returns:
        One :class:`PoseResult` per pose, in file order.
    """
    source, results = iter_poses(robot, poses, settings, nearest, deg)
    return PosesResult(robot, source, tuple(results))


def write_poses_json(
    robot: Robot, source: str | None, results: Iterable[PoseResult], fh: IO[str]
) -> PosesTally:
    """The ``singscan.poses/1`` JSON of ``check --q-file --json``, one pose at a time.

    The ``poses`` array is written as each pose is analysed and the summary fields
    follow it, so memory does not grow with the number of poses; the document
    parses to what :meth:`PosesResult.to_json` gives (the keys in another order).

    Returns:
        The tally of the poses written.
    """
    head = dumps(header_json(robot, source))
    fh.write(head[: head.rindex("}")].rstrip() + ',\n  "poses": [')
    tally = PosesTally()
    for p in results:
        entry = dumps(p.to_json()).replace("\n", "\n    ")
        fh.write(("," if tally.count else "") + "\n    " + entry)
        tally.add(p)
    fh.write("\n  ],\n" + dumps(tally.to_json())[2:] + "\n")
    return tally


def render_poses(res: PosesResult, console: Any, deg: bool = False) -> None:
    """The ``check --q-file`` table: one row per pose, then a one-line verdict."""
    render_poses_stream(res.robot, res.source, res.poses, console, deg)


def render_poses_stream(
    robot: Robot, source: str | None, results: Iterable[PoseResult], console: Any, deg: bool
) -> PosesTally:
    """The ``check --q-file`` tables, :data:`TABLE_ROWS` poses each, then the verdict.

    Returns:
        The tally of the poses shown.
    """
    import math

    tally = PosesTally()
    block: list[PoseResult] = []
    first = True
    for p in results:
        block.append(p)
        tally.add(p)
        if len(block) == TABLE_ROWS:
            _table(robot, source, block, console, deg, first=first, last=False)
            block, first = [], False
    if block:
        _table(robot, source, block, console, deg, first=first, last=True)
    show_deg = not bool(np.any(robot.prismatic))
    summary = ", ".join(f"{v} {k}" for k, v in tally.counts.items() if v) or "no pose flagged"
    unit = "°" if show_deg else " (unit-free)"
    r = tally.closest_radius
    scale = math.degrees(r) if show_deg else r
    console.print(
        f"{tally.count} poses: {summary}; smallest certified radius {scale:.3g}{unit} "
        f"at pose {tally.closest_index}",
        markup=False,
        highlight=False,
    )
    return tally


def _table(
    r: Robot,
    source: str | None,
    poses: list[PoseResult],
    console: Any,
    deg: bool,
    first: bool,
    last: bool,
) -> None:
    """One table of consecutive poses."""
    import math

    from rich.table import Table
    from rich.text import Text

    show_deg = not bool(np.any(r.prismatic))
    if first and last:
        title = f"{r.name} · frame {r.frame} · {len(poses)} poses from {source}"
    else:
        title = (
            f"{r.name} · frame {r.frame} · poses {poses[0].index}–{poses[-1].index} from {source}"
        )
    t = Table(title=title)
    t.add_column("#", justify="right")
    t.add_column("q" + (" (deg)" if deg else ""))
    t.add_column("class")
    t.add_column("κ", justify="right")
    t.add_column("certified" + (" (°)" if show_deg else ""), justify="right")
    if any(p.clearance.searched for p in poses):
        t.add_column("nearest found", justify="left")
    t.add_column("flags")
    style = {"regular": "green", "boundary": "bold red", "interior": "bold magenta"}
    for p in poses:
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
