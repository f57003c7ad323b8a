"""Joint trajectories: reading waypoints from CSV, JSON or YAML files.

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
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .exceptions import TrajectoryError
from .robot import Robot
from .units import from_degrees

#: Column names that hold time stamps rather than a joint (case-insensitive).
TIME_COLUMNS = ("time", "t")
FORMATS = {".csv": "csv", ".json": "json", ".yaml": "yaml", ".yml": "yaml"}
MAPPING_KEYS = ("joint_names", "points", "times")


@dataclass
class Trajectory:
    """Waypoints in the robot's joint order.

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


def _is_time(name: str, robot: Robot) -> bool:
    # A robot joint literally named "t" stays a joint.
    return name.strip().lower() in TIME_COLUMNS and name not in robot.joints


def _number(value: Any, where: str) -> float:
    """A finite float from a cell; JSON/YAML numbers, or text that parses as one."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise TrajectoryError(f"{where}: {value!r} is not a number")
    try:
        out = float(value)
    except ValueError:
        raise TrajectoryError(f"{where}: {value!r} is not a number") from None
    if not math.isfinite(out):
        raise TrajectoryError(f"{where}: {value!r} is not finite")
    return out


def _plural(word: str, count: int) -> str:
    return word if count == 1 else word + "s"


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
    for label, row in zip(labels, rows):
        if len(row) != width:
            ref = "the header" if header is not None else labels[0]
            raise TrajectoryError(
                f"{where}ragged rows: {label} has {len(row)} "
                f"{_plural('value', len(row))}, {ref} has {width}"
            )
    joints = robot.joints
    if header is None:
        if width != robot.n:
            hint = (
                " (add a header row naming the columns to include a time column)"
                if width == robot.n + 1
                else ""
            )
            raise TrajectoryError(
                f"{where}{width} {_plural('column', width)} per waypoint, but {robot.name} has "
                f"{robot.n} moving joints ({', '.join(joints)}){hint}"
            )
        names = list(joints)
        time_col = None
    else:
        names = [str(h).strip() for h in header]
        time_cols = [i for i, h in enumerate(names) if _is_time(h, robot)]
        if len(time_cols) > 1:
            raise TrajectoryError(
                f"{where}more than one time column ({', '.join(names[i] for i in time_cols)})"
            )
        time_col = time_cols[0] if time_cols else None
        joint_cols = [h for i, h in enumerate(names) if i != time_col]
        repeated = sorted(h for h, count in Counter(joint_cols).items() if count > 1)
        if repeated:
            raise TrajectoryError(
                f"{where}{_plural('joint', len(repeated))} listed twice: {', '.join(repeated)}"
            )
        unknown = [h for h in joint_cols if h not in joints]
        missing = [j for j in joints if j not in joint_cols]
        if unknown or missing:
            parts = []
            if unknown:
                parts.append(f"unknown {_plural('joint', len(unknown))} {', '.join(unknown)}")
            if missing:
                parts.append(f"missing {_plural('joint', len(missing))} {', '.join(missing)}")
            raise TrajectoryError(
                f"{where}joint names do not match {robot.name}: "
                f"{'; '.join(parts)} (its moving joints: {', '.join(joints)})"
            )
    order = [names.index(j) for j in joints]
    points = np.empty((len(rows), robot.n))
    times = np.empty(len(rows)) if time_col is not None else None
    for k, (label, row) in enumerate(zip(labels, rows)):
        for c, i in enumerate(order):
            points[k, c] = _number(row[i], f"{where}{label}, {names[i]}")
        if times is not None and time_col is not None:
            times[k] = _number(row[time_col], f"{where}{label}, {names[time_col]}")
    if times is not None and np.any(np.diff(times) < 0):
        k = int(np.flatnonzero(np.diff(times) < 0)[0]) + 1
        raise TrajectoryError(
            f"{where}time goes backwards at {labels[k]} ({times[k]:g} after {times[k - 1]:g})"
        )
    if deg:
        points = from_degrees(points, robot.prismatic)
    return Trajectory(points=points, times=times, joint_names=list(joints), source=source)


def _read_text(path: Path) -> str:
    if not path.exists():
        raise TrajectoryError(f"trajectory file not found: {path}")
    if path.is_dir():
        raise TrajectoryError(f"trajectory path is a directory, not a file: {path}")
    try:
        return path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise TrajectoryError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise TrajectoryError(f"cannot read {path}: {exc.strerror}") from None


def _parse_csv(text: str, src: str) -> tuple[list[str] | None, list[list[str]], list[str]]:
    lines = [
        (k + 1, line)
        for k, line in enumerate(text.splitlines())
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise TrajectoryError(f"{src}: empty trajectory: no waypoints")
    first = lines[0][1]
    delimiter = "," if "," in first else "\t" if "\t" in first else ";" if ";" in first else ","
    cells = [
        [c.strip() for c in row]
        for row in csv.reader((line for _, line in lines), delimiter=delimiter)
    ]
    labels = [f"line {k}" for k, _ in lines]

    def numeric(c: str) -> bool:
        try:
            float(c)
        except ValueError:
            return False
        return True

    head = cells[0]
    kinds = [numeric(c) for c in head]
    if not any(kinds):
        return head, cells[1:], labels[1:]
    if not all(kinds):
        bad = head[kinds.index(False)]
        raise TrajectoryError(
            f"{src}: {labels[0]}: {bad!r} is not a number (a header row must name every column)"
        )
    return None, cells, labels


def _parse_structured(data: Any, src: str) -> tuple[list[str] | None, list, list[str]]:
    """Header, rows and row labels from a loaded JSON/YAML document."""
    header = None
    times = None
    if isinstance(data, dict):
        unknown = sorted(str(k) for k in data if k not in MAPPING_KEYS)
        if unknown:
            raise TrajectoryError(
                f"{src}: unknown {_plural('key', len(unknown))} "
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


def read_trajectory(path: str | Path, robot: Robot, deg: bool = False) -> Trajectory:
    """Read a trajectory file and match its columns to ``robot``'s joints.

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
            that go backwards, or no waypoints.
    """
    path = Path(path)
    src = str(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        if not path.exists():
            raise TrajectoryError(f"trajectory file not found: {path}")
        raise TrajectoryError(
            f"{src}: unknown trajectory format {path.suffix or '(none)'!r} "
            "(use .csv, .json, .yaml or .yml)"
        )
    text = _read_text(path)
    if fmt == "csv":
        header, rows, labels = _parse_csv(text, src)
    else:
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
            try:
                data = yaml.safe_load(text)
            except yaml.YAMLError as exc:
                mark = getattr(exc, "problem_mark", None)
                at = f" at line {mark.line + 1}" if mark is not None else ""
                raise TrajectoryError(f"{src}: malformed YAML{at}") from None
        header, rows, labels = _parse_structured(data, src)
    return from_table(rows, robot, header=header, labels=labels, source=src, deg=deg)
