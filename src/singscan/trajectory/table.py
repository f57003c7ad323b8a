"""Rows of a trajectory table checked and turned into joint values, a block at a time.

A table is an optional header of column names and rows of cells (numbers, or
text that parses as one).  :class:`Columns` matches the header to the robot's
moving joints once (names in any order, an optional ``time``/``t`` column);
:meth:`Columns.convert` then turns any number of rows into a ``(k, n)`` array
in robot joint order (and ``(k,)`` time stamps), so that a long file can be
checked block by block with the same rules and messages as a short one: a
ragged row, a cell that is not a finite number, or a time stamp before the
previous one is an error naming its row.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from singscan.exceptions import TrajectoryError
from singscan.model.robot import Robot

#: Column names that hold time stamps rather than a joint (case-insensitive).
TIME_COLUMNS = ("time", "t")
#: Waypoints read, converted and checked together from a file (bounds memory).
WAYPOINT_BLOCK = 4096

__all__ = [
    "TIME_COLUMNS",
    "WAYPOINT_BLOCK",
    "Columns",
    "check_widths",
    "WaypointBlock",
    "WaypointSource",
    "number",
    "plural",
]


def plural(word: str, count: int) -> str:
    """``word`` with an ``s`` unless ``count`` is 1."""
    return word if count == 1 else word + "s"


_SEPARATOR_HINT = (
    "; the first row was read as a header because its values are not separated by "
    "commas: separate the values of each row with commas"
)


def _numbers_run_together(cell: str) -> bool:
    """Whether a header cell is numbers separated by spaces, tabs or semicolons."""
    words = cell.replace(";", " ").split()
    try:
        return len(words) > 1 and all(math.isfinite(float(w)) for w in words)
    except ValueError:
        return False


def is_time(name: str, robot: Robot) -> bool:
    """Whether column ``name`` holds time stamps (a joint literally named ``t`` stays one)."""
    return name.strip().lower() in TIME_COLUMNS and name not in robot.joints


def number(value: Any, where: str) -> float:
    """A finite float from a cell: a JSON/YAML number, or text that parses as one.

    Raises:
        TrajectoryError: not a number (booleans included), or not finite.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise TrajectoryError(f"{where}: {value!r} is not a number")
    try:
        out = float(value)
    except ValueError:
        raise TrajectoryError(f"{where}: {value!r} is not a number") from None
    if not math.isfinite(out):
        raise TrajectoryError(f"{where}: {value!r} is not finite")
    return out


def check_widths(
    rows: Sequence[Sequence[Any]], labels: Sequence[str], width: int, ref: str, where: str
) -> None:
    """Raises TrajectoryError at the first row without ``width`` cells (``ref``: what
    has that many, in the message; ``where``: its prefix)."""
    for label, row in zip(labels, rows):
        if len(row) != width:
            raise TrajectoryError(
                f"{where}ragged rows: {label} has {len(row)} "
                f"{plural('value', len(row))}, {ref} has {width}"
            )


@dataclass(frozen=True)
class Columns:
    """How the cells of a row map to the robot's joints.

    Attributes:
        names: the column names (the robot's joints when the table has no header).
        order: for each robot joint, the index of its column.
        time_col: the index of the time column, or ``None``.
        width: cells per row.
        ref: what a ragged row is compared with in messages (``"the header"``
            or the label of the first row).
        where: ``"<source>: "`` or ``""``, the prefix of every message.
    """

    names: list[str]
    order: list[int]
    time_col: int | None
    width: int
    ref: str
    where: str

    @classmethod
    def of(
        cls,
        robot: Robot,
        header: Sequence[str] | None,
        first_row: Sequence[Any],
        first_label: str,
        source: str | None,
    ) -> Columns:
        """The columns of a table with ``header`` (or none) whose first row is ``first_row``.

        Raises:
            TrajectoryError: a wrong column count (no header), more than one time
                column, repeated, unknown or missing joint names.
        """
        where = f"{source}: " if source else ""
        joints = robot.joints
        if header is None:
            width = len(first_row)
            if width != robot.n:
                hint = (
                    " (add a header row naming the columns to include a time column)"
                    if width == robot.n + 1
                    else ""
                )
                raise TrajectoryError(
                    f"{where}{width} {plural('column', width)} per waypoint, but {robot.name} "
                    f"has {robot.n} moving {plural('joint', robot.n)} ({', '.join(joints)}){hint}"
                )
            return cls(list(joints), list(range(robot.n)), None, width, first_label, where)
        names = [str(h).strip() for h in header]
        time_cols = [i for i, h in enumerate(names) if is_time(h, robot)]
        if len(time_cols) > 1:
            raise TrajectoryError(
                f"{where}more than one time column ({', '.join(names[i] for i in time_cols)})"
            )
        time_col = time_cols[0] if time_cols else None
        joint_cols = [h for i, h in enumerate(names) if i != time_col]
        repeated = sorted(h for h, count in Counter(joint_cols).items() if count > 1)
        if repeated:
            raise TrajectoryError(
                f"{where}{plural('joint', len(repeated))} listed twice: {', '.join(repeated)}"
            )
        unknown = [h for h in joint_cols if h not in joints]
        missing = [j for j in joints if j not in joint_cols]
        if unknown or missing:
            parts = []
            if unknown:
                parts.append(f"unknown {plural('joint', len(unknown))} {', '.join(unknown)}")
            if missing:
                parts.append(f"missing {plural('joint', len(missing))} {', '.join(missing)}")
            raise TrajectoryError(
                f"{where}joint names do not match {robot.name}: "
                f"{'; '.join(parts)} (its moving joints: {', '.join(joints)})"
                + (_SEPARATOR_HINT if unknown and all(map(_numbers_run_together, names)) else "")
            )
        order = [names.index(j) for j in joints]
        return cls(names, order, time_col, len(names), "the header", where)

    def check_widths(self, rows: Sequence[Sequence[Any]], labels: Sequence[str]) -> None:
        """Raises TrajectoryError at the first row without :attr:`width` cells."""
        check_widths(rows, labels, self.width, self.ref, self.where)

    def convert(
        self,
        rows: Sequence[Sequence[Any]],
        labels: Sequence[str],
        previous_time: float | None = None,
        text: bool = False,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Joint values ``(k, n)`` in robot order and time stamps ``(k,)`` of ``rows``.

        Args:
            rows: rows of :attr:`width` cells (checked by :meth:`check_widths`).
            labels: each row's name in messages (``"line 3"``).
            previous_time: the time stamp of the row before these (blocks of one file).
            text: every cell is a ``str`` (CSV), so ``float`` alone decides.

        Returns:
            The values as given (no unit conversion) and the times, or ``None``
            without a time column.

        Raises:
            TrajectoryError: a cell that is not a finite number, or a time
                stamp before the one of the row above.
        """
        order, tc = self.order, self.time_col
        points = np.empty((len(rows), len(order)))
        times = np.empty(len(rows)) if tc is not None else None
        fast = text
        if fast:
            try:
                for k, row in enumerate(rows):
                    points[k] = [float(row[i]) for i in order]
                    if times is not None:
                        times[k] = float(row[tc])  # type: ignore[index]
            except ValueError:
                fast = False
            if fast and not (
                np.isfinite(points).all() and (times is None or np.isfinite(times).all())
            ):
                fast = False
        if not fast:  # the exact check, naming the first bad cell
            names = self.names
            for k, (label, row) in enumerate(zip(labels, rows)):
                for c, i in enumerate(order):
                    points[k, c] = number(row[i], f"{self.where}{label}, {names[i]}")
                if times is not None and tc is not None:
                    times[k] = number(row[tc], f"{self.where}{label}, {names[tc]}")
        if times is not None and times.size:
            t = times if previous_time is None else np.concatenate([[previous_time], times])
            back = np.flatnonzero(np.diff(t) < 0)
            if back.size:
                k = int(back[0]) + (1 if previous_time is None else 0)
                before = times[k - 1] if k > 0 else previous_time
                raise TrajectoryError(
                    f"{self.where}time goes backwards at {labels[k]} "
                    f"({times[k]:g} after {before:g})"
                )
        return points, times


@dataclass(frozen=True)
class WaypointBlock:
    """Consecutive waypoints of a trajectory: ``points[j]`` is waypoint ``start + j``.

    points: ``(k, n)`` joint values in robot order (rad / length unit);
    times: ``(k,)`` seconds or ``None``.
    """

    start: int
    points: np.ndarray
    times: np.ndarray | None


class WaypointSource(Protocol):
    """Waypoints that can be read, in order, as many times as needed."""

    @property
    def source(self) -> str | None: ...

    @property
    def joint_names(self) -> list[str]: ...

    @property
    def has_time(self) -> bool: ...

    def blocks(self, size: int = WAYPOINT_BLOCK) -> Iterator[WaypointBlock]: ...
