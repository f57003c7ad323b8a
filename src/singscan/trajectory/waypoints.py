"""Joint trajectories: waypoints in memory, or read from CSV, JSON or YAML files.

A trajectory is a sequence of waypoints ``q_0 … q_{K-1}``, one value per
moving joint of the robot (rad for revolute joints, m for prismatic ones),
optionally with a time stamp per waypoint (s).  Accepted shapes:

* CSV (``.csv``; comma-, tab- or semicolon-separated): an optional header row
  of column names, then one waypoint per row.  With a header, the columns are
  joint names in any order plus an optional ``time`` (or ``t``) column;
  without one, there is exactly one column per moving joint, in the robot's
  joint order.  Blank lines and lines starting with ``#`` are ignored.
* JSON (``.json``) or YAML (``.yaml``/``.yml``): a list of waypoints (lists of
  numbers, robot order), or a mapping ``{"joint_names": [...], "points":
  [[...], ...]}`` with an optional ``"times": [...]``; ``joint_names`` may
  also contain ``time``/``t``.

Named columns are matched to the robot's moving joints and reordered; a
missing, unknown or repeated joint name is an error, as is a ragged row, a
value that is not a finite number, or time stamps that go backwards.

Memory.  A CSV file is read row by row: :func:`open_trajectory` checks its
header and first row and returns a :class:`TrajectoryFile` whose
:meth:`~TrajectoryFile.blocks` reads :data:`WAYPOINT_BLOCK` waypoints at a
time, so a trajectory of any length is checked in bounded memory (a bad row
is reported, by line, when the reading reaches it).  A JSON or YAML file is
one document and is parsed in one piece: it may have at most
:data:`MAX_DOCUMENT_BYTES` bytes (write longer trajectories as CSV).
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from singscan._util.units import from_degrees
from singscan.exceptions import TrajectoryError
from singscan.model.model_files import check_file
from singscan.model.robot import Robot
from singscan.trajectory.csv_rows import TrajectoryFile, open_csv
from singscan.trajectory.table import (
    TIME_COLUMNS,
    WAYPOINT_BLOCK,
    Columns,
    WaypointBlock,
    WaypointSource,
    check_widths,
    plural,
)

FORMATS = {".csv": "csv", ".json": "json", ".yaml": "yaml", ".yml": "yaml"}
MAPPING_KEYS = ("joint_names", "points", "times")
#: A JSON/YAML trajectory is parsed in one piece, so its size is bounded (bytes).
MAX_DOCUMENT_BYTES = 32 * 2**20

__all__ = [
    "FORMATS",
    "MAX_DOCUMENT_BYTES",
    "TIME_COLUMNS",
    "WAYPOINT_BLOCK",
    "Trajectory",
    "TrajectoryFile",
    "WaypointBlock",
    "WaypointSource",
    "from_table",
    "open_trajectory",
    "read_trajectory",
]


@dataclass
class Trajectory:
    """Waypoints in the robot's joint order, in memory.

    points: ``(K, n)`` joint values (rad / m); times: ``(K,)`` seconds or ``None``;
    joint_names: the robot's moving joints (the column order of ``points``);
    source: where the waypoints came from (a file path), if anywhere.
    """

    points: np.ndarray
    times: np.ndarray | None
    joint_names: list[str]
    source: str | None = None

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @property
    def has_time(self) -> bool:
        """Whether the waypoints have time stamps."""
        return self.times is not None

    def blocks(self, size: int = WAYPOINT_BLOCK) -> Iterator[WaypointBlock]:
        """The waypoints, ``size`` at a time (views, no copies)."""
        for lo in range(0, len(self), size):
            times = None if self.times is None else self.times[lo : lo + size]
            yield WaypointBlock(lo, self.points[lo : lo + size], times)


def from_table(
    rows: Sequence[Sequence[Any]],
    robot: Robot,
    header: Sequence[str] | None = None,
    labels: Sequence[str] | None = None,
    source: str | None = None,
    deg: bool = False,
) -> Trajectory:
    """Build a :class:`Trajectory` from rows of cells and optional column names.

    Args:
        rows: one row of cells (numbers or numeric text) per waypoint.
        robot: the robot the trajectory is for.
        header: column names (joint names, optionally a time column); ``None``
            for the robot's joints in order.
        labels: names of the rows in error messages (``"line 3"``, ``"point 2"``).
        source: where the rows came from (error messages, reports).
        deg: revolute joint values are in degrees.

    Returns:
        The :class:`Trajectory` in rad / length unit, robot joint order.

    Raises:
        TrajectoryError: wrong column count, unknown or repeated names,
            non-numeric or non-finite cells, times that go backwards.
    """
    where = f"{source}: " if source else ""
    labels = list(labels) if labels is not None else [f"point {k + 1}" for k in range(len(rows))]
    if len(rows) == 0:
        raise TrajectoryError(f"{where}empty trajectory: no waypoints")
    width = len(header) if header is not None else len(rows[0])
    check_widths(rows, labels, width, "the header" if header is not None else labels[0], where)
    cols = Columns.of(robot, header, rows[0], labels[0], source)
    points, times = cols.convert(rows, labels)
    if deg:
        points = from_degrees(points, robot.prismatic)
    return Trajectory(points=points, times=times, joint_names=list(robot.joints), source=source)


def _check_file(path: Path) -> None:
    check_file(path, "trajectory file", TrajectoryError)


def _read_text(path: Path) -> str:
    _check_file(path)
    size = path.stat().st_size
    if size > MAX_DOCUMENT_BYTES:
        raise TrajectoryError(
            f"{path}: {size / 2**20:.0f} MiB is more than a {path.suffix} trajectory may have "
            f"({MAX_DOCUMENT_BYTES // 2**20} MiB: it is parsed in one piece); write it as "
            ".csv, which is read row by row"
        )
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise TrajectoryError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise TrajectoryError(f"cannot read {path}: {exc.strerror}") from None


def _parse_structured(data: Any, src: str) -> tuple[list[str] | None, list, list[str]]:
    """Header, rows and row labels from a loaded JSON/YAML document."""
    header = None
    times = None
    if isinstance(data, dict):
        unknown = sorted(str(k) for k in data if k not in MAPPING_KEYS)
        if unknown:
            raise TrajectoryError(
                f"{src}: unknown {plural('key', len(unknown))} "
                f"{', '.join(unknown)} (allowed: {', '.join(MAPPING_KEYS)})"
            )
        if "points" not in data:
            raise TrajectoryError(f"{src}: missing key 'points' (a list of waypoints)")
        if "joint_names" in data:
            header = data["joint_names"]
            if not isinstance(header, list) or not all(isinstance(h, str) for h in header):
                raise TrajectoryError(f"{src}: 'joint_names' must be a list of strings")
        times = data.get("times")
        data = data["points"]
    if data is None:
        data = []
    if not isinstance(data, list):
        raise TrajectoryError(
            f"{src}: expected a list of waypoints or a mapping with "
            f"'joint_names' and 'points', got {type(data).__name__}"
        )
    labels = [f"point {k + 1}" for k in range(len(data))]
    for label, row in zip(labels, data):
        if not isinstance(row, list):
            raise TrajectoryError(f"{src}: {label} must be a list of numbers, got {row!r}")
    if times is not None:
        if not isinstance(times, list) or len(times) != len(data):
            raise TrajectoryError(
                f"{src}: 'times' must be a list with one time per point ({len(data)})"
            )
        if header is not None and any(h.strip().lower() in TIME_COLUMNS for h in header):
            raise TrajectoryError(
                f"{src}: give time stamps either in 'times' or as a 'time' column, not both"
            )
        if header is None:
            raise TrajectoryError(f"{src}: 'times' needs 'joint_names' (the columns of 'points')")
        header = list(header) + ["time"]
        data = [list(row) + [t] for row, t in zip(data, times)]
    return header, data, labels


def _read_document(path: Path, fmt: str, robot: Robot, deg: bool) -> Trajectory:
    src = str(path)
    text = _read_text(path)
    if not text.strip():
        raise TrajectoryError(f"{src}: empty trajectory: no waypoints")
    if fmt == "json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise TrajectoryError(
                f"{src}: malformed JSON at line {exc.lineno} ({exc.msg})"
            ) from None
    else:
        import yaml  # here: CSV and JSON trajectories need no YAML parser

        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            at = f" at line {mark.line + 1}" if mark is not None else ""
            raise TrajectoryError(f"{src}: malformed YAML{at}") from None
    del text
    header, rows, labels = _parse_structured(data, src)
    return from_table(rows, robot, header=header, labels=labels, source=src, deg=deg)


def open_trajectory(
    path: str | Path, robot: Robot, deg: bool = False
) -> TrajectoryFile | Trajectory:
    """Open a trajectory file for reading in bounded memory.

    Args:
        path: a ``.csv``, ``.json``, ``.yaml``/``.yml`` file (format from the
            suffix), as for :func:`read_trajectory`.
        robot: the robot the trajectory is for.
        deg: revolute joint values are given in degrees.

    Returns:
        For CSV, a :class:`TrajectoryFile` (header and first row checked, the
        rest read and checked block by block); for JSON/YAML, the whole
        :class:`Trajectory` (a document is parsed in one piece, up to
        :data:`MAX_DOCUMENT_BYTES`).

    Raises:
        TrajectoryError: as :func:`read_trajectory`, for what can be seen
            before the rows are read (all of it for JSON/YAML).
    """
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        if not path.exists():
            raise TrajectoryError(f"trajectory file not found: {path}")
        raise TrajectoryError(
            f"{path}: unknown trajectory format {path.suffix or '(none)'!r} "
            "(use .csv, .json, .yaml or .yml)"
        )
    _check_file(path)
    if fmt == "csv":
        return open_csv(path, robot, deg)
    return _read_document(path, fmt, robot, deg)


def read_trajectory(path: str | Path, robot: Robot, deg: bool = False) -> Trajectory:
    """Read a whole trajectory file and match its columns to ``robot``'s joints.

    Memory grows with the trajectory (``(K, n)`` floats); :func:`open_trajectory`
    reads a CSV file block by block instead.

    Args:
        path: a ``.csv``, ``.json``, ``.yaml``/``.yml`` file (format from the
            suffix): rows of joint values, with an optional header naming the
            joints (any order) and an optional time column (s).
        robot: the robot the trajectory is for.
        deg: revolute joint values are given in degrees (prismatic ones are
            always in the model's length unit).

    Returns:
        The :class:`Trajectory`, joint values in rad / length unit, robot joint order.

    Raises:
        TrajectoryError: a missing or unreadable file, malformed text, unknown
            or repeated joint names, non-numeric or non-finite values, times
            that go backwards, no waypoints, or a JSON/YAML file larger than
            :data:`MAX_DOCUMENT_BYTES`.
    """
    opened = open_trajectory(path, robot, deg)
    if isinstance(opened, Trajectory):
        return opened
    blocks = list(opened.blocks())
    points = np.concatenate([b.points for b in blocks])
    times = None if not opened.has_time else np.concatenate([b.times for b in blocks])
    return Trajectory(points, times, list(opened.joint_names), opened.source)
