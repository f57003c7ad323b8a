"""CSV trajectories read row by row, so that a trajectory of any length fits in memory.

:func:`open_csv` reads the header (if any) and the first row, matching the
columns to the robot (:class:`~singscan.trajectory.table.Columns`); the
returned :class:`TrajectoryFile` reads the whole file again each time its
:meth:`~TrajectoryFile.blocks` is iterated, checking each block of rows as it
converts it (an error names its line).  The format is described in
:mod:`singscan.trajectory.waypoints`.
"""

from __future__ import annotations

import csv
import itertools
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from singscan._util.units import from_degrees
from singscan.exceptions import TrajectoryError
from singscan.kernels.backend import numba_module
from singscan.model.robot import Robot
from singscan.trajectory.table import WAYPOINT_BLOCK, Columns, WaypointBlock

__all__ = ["TrajectoryFile", "data_lines", "open_csv"]

#: Bytes read at a time by the compiled parser (bounds its memory).
PARSE_BYTES = 1 << 20
#: A first line, and a later line (after its newline), that is blank or a comment, as
#: :func:`data_lines` skips them.  Two patterns, not one ``(?:^|\n)…``: a pattern that
#: starts with a literal newline is scanned from newline to newline (20× faster).
_SKIPPED_FIRST = re.compile(r"[^\S\n]*(?:#|\n|$)")
_SKIPPED_LATER = re.compile(r"\n[^\S\n]*(?:#|\n|$)")


def _has_skipped(text: str) -> bool:
    """Whether any line of ``text`` is blank or a comment."""
    return bool(_SKIPPED_FIRST.match(text) or _SKIPPED_LATER.search(text))


class _Slow(Exception):
    """A block the fast reader leaves to the exact one (quotes, or a bad row)."""


def data_lines(path: Path) -> Iterator[tuple[int, str]]:
    """(line number, text) of the lines that are not blank or comments."""
    try:
        with path.open(encoding="utf-8-sig") as fh:
            for k, line in enumerate(fh):
                if line.strip() and not line.lstrip().startswith("#"):
                    yield k + 1, line
    except UnicodeDecodeError:
        raise TrajectoryError(f"{path}: not a UTF-8 text file") from None
    except OSError as exc:
        raise TrajectoryError(f"cannot read {path}: {exc.strerror}") from None


@dataclass(frozen=True)
class TrajectoryFile:
    """A CSV trajectory read row by row: :meth:`blocks` reads the file again each time.

    Its header and first row were checked by :func:`open_trajectory`; every
    other row is checked as it is read (the error names its line).
    """

    path: Path
    robot: Robot
    columns: Columns
    header: bool
    delimiter: str
    deg: bool
    source: str | None
    joint_names: list[str]

    @property
    def has_time(self) -> bool:
        """Whether the waypoints have time stamps (a time column)."""
        return self.columns.time_col is not None

    def size_hint(self) -> int:
        """About how many waypoints the file holds: its size in bytes over the
        length of its first data row (a cheap estimate, for choosing a backend)."""
        row = 0
        try:
            size = self.path.stat().st_size
            for _, line in itertools.islice(data_lines(self.path), 2 if self.header else 1):
                row = len(line.encode())
        except (OSError, TrajectoryError):
            return 0
        return size // max(row, 1)

    def _rows(self) -> Iterator[tuple[str, list[str]]]:
        numbers: list[int] = []

        def lines() -> Iterator[str]:
            for k, line in data_lines(self.path):
                numbers.append(k)
                yield line

        rows = csv.reader(lines(), delimiter=self.delimiter)
        if self.header:
            next(rows)
            numbers.clear()
        for row in rows:
            label = f"line {numbers[-1]}"
            numbers.clear()
            yield label, [c.strip() for c in row]

    def blocks(self, size: int = WAYPOINT_BLOCK) -> Iterator[WaypointBlock]:
        """The waypoints, ``size`` at a time, in rad / length unit and robot order.

        Three readers give the same blocks, tried in turn: when numba is loaded
        already (a long path loads it for its kernels), plain numeric text is
        parsed by :mod:`singscan.trajectory.parse`; otherwise, or from the
        first part it does not take, blocks of plain numeric rows are parsed
        by ``numpy.loadtxt``; from the first block that is not (a quoted cell,
        a bad or ragged row, a non-finite value, time going backwards), the
        rows are read by the exact reader, which gives the same blocks and
        names the first bad cell.

        Raises:
            TrajectoryError: a ragged row, a cell that is not a finite number,
                a time stamp before the previous one, an unreadable file.
        """
        done = 0  # waypoints yielded: a later reader starts there
        readers = [self._loadtxt_blocks, self.exact_blocks]
        if "numba" in sys.modules and numba_module() is not None:
            readers.insert(0, self._compiled_blocks)
        for reader in readers:
            try:
                for out in reader(size):
                    if out.start >= done:
                        yield out
                        done = out.start + len(out.points)
                return
            except _Slow:
                continue

    def _table_block(self, start: int, table: np.ndarray, previous: float | None) -> WaypointBlock:
        """A block from its rows' values (``_Slow`` when time goes backwards)."""
        cols = self.columns
        if table.shape[1] != cols.width or not np.isfinite(table).all():
            raise _Slow
        points = table[:, cols.order]
        times = None
        if cols.time_col is not None:
            times = table[:, cols.time_col]
            t = times if previous is None else np.concatenate([[previous], times])
            if np.any(np.diff(t) < 0):
                raise _Slow
        if self.deg:
            points = from_degrees(points, self.robot.prismatic)
        return WaypointBlock(start, points, times)

    def _compiled_blocks(self, size: int) -> Iterator[WaypointBlock]:
        """:meth:`blocks` by the compiled parser (``_Slow`` from the first part it
        does not take: a comment, a blank line, anything but plain numbers)."""
        from singscan.trajectory.parse import parse_rows

        width, delim = self.columns.width, self.delimiter
        start, previous = 0, None
        pending = np.empty((0, width))
        try:
            with self.path.open("rb") as fh:
                if fh.read(3) != b"\xef\xbb\xbf":
                    fh.seek(0)
                if self.header:
                    line = fh.readline()
                    if not line.strip() or line.lstrip().startswith(b"#"):
                        raise _Slow
                rest = b""
                while True:
                    chunk = fh.read(PARSE_BYTES)
                    data = rest + chunk
                    cut = data.rfind(b"\n") + 1 if chunk else len(data)
                    body, rest = data[:cut], data[cut:]
                    if len(rest) > PARSE_BYTES:  # a line longer than a chunk: not a waypoint
                        raise _Slow
                    if body:
                        rows = body.count(b"\n") + (not body.endswith(b"\n"))
                        table = parse_rows(body, delim, width, rows)
                        if table is None:
                            raise _Slow
                        pending = np.concatenate([pending, table])
                        while len(pending) >= size:
                            out = self._table_block(start, pending[:size], previous)
                            yield out
                            pending = pending[size:]
                            start += size
                            previous = None if out.times is None else float(out.times[-1])
                    if not chunk:
                        break
        except OSError as exc:
            raise TrajectoryError(f"cannot read {self.path}: {exc.strerror}") from None
        if len(pending):
            yield self._table_block(start, pending, previous)

    def _loadtxt_blocks(self, size: int) -> Iterator[WaypointBlock]:
        """:meth:`blocks` by ``numpy.loadtxt`` (``_Slow`` from the first block it
        does not take)."""
        start, previous = 0, None
        for lines in self._data_chunks(size):
            out = self._fast_block(start, lines, previous)
            yield out
            start += len(lines)
            previous = None if out.times is None else float(out.times[-1])

    def _data_chunks(self, size: int) -> Iterator[list[str]]:
        """The data lines (not blank nor comments, after the header), ``size`` at a time."""
        try:
            with self.path.open(encoding="utf-8-sig") as fh:
                pending: list[str] = []
                header = self.header
                while chunk := list(itertools.islice(fh, size)):
                    text = "".join(chunk)
                    if '"' in text:
                        raise _Slow
                    # Without the chunk's last newline, which "\n$" would match
                    # (a blank last line still leaves its own "\n" before it).
                    if _has_skipped(text[:-1] if text.endswith("\n") else text):
                        chunk = [t for t in chunk if t.strip() and not t.lstrip().startswith("#")]
                    if header and chunk:
                        chunk, header = chunk[1:], False
                    pending += chunk
                    while len(pending) >= size:
                        yield pending[:size]
                        pending = pending[size:]
                if pending:
                    yield pending
        except UnicodeDecodeError:
            raise TrajectoryError(f"{self.path}: not a UTF-8 text file") from None
        except OSError as exc:
            raise TrajectoryError(f"cannot read {self.path}: {exc.strerror}") from None

    def _fast_block(self, start: int, lines: list[str], previous: float | None) -> WaypointBlock:
        try:
            table = np.loadtxt(
                lines, delimiter=self.delimiter, comments=None, ndmin=2, dtype=float, quotechar=None
            )
        except ValueError:
            raise _Slow from None
        if table.shape != (len(lines), self.columns.width):
            raise _Slow
        return self._table_block(start, table, previous)

    def exact_blocks(self, size: int = WAYPOINT_BLOCK) -> Iterator[WaypointBlock]:
        """:meth:`blocks` cell by cell, with ``csv`` and ``float``: the reference."""
        start, previous = 0, None
        labels: list[str] = []
        rows: list[list[str]] = []

        def block() -> WaypointBlock:
            self.columns.check_widths(rows, labels)
            points, times = self.columns.convert(rows, labels, previous, text=True)
            if self.deg:
                points = from_degrees(points, self.robot.prismatic)
            return WaypointBlock(start, points, times)

        for label, row in self._rows():
            labels.append(label)
            rows.append(row)
            if len(rows) == size:
                out = block()
                yield out
                start += len(rows)
                previous = None if out.times is None else float(out.times[-1])
                labels, rows = [], []
        if rows:
            yield block()


def _numeric(c: str) -> bool:
    try:
        float(c)
    except ValueError:
        return False
    return True


def open_csv(path: Path, robot: Robot, deg: bool) -> TrajectoryFile:
    """Check the header (if any) and the first row of a CSV trajectory; the rest is read later.

    Raises:
        TrajectoryError: no waypoints, a header that does not name every column
            or does not match the robot's joints, a wrong column count.
    """
    src = str(path)
    first: list[tuple[int, str]] = []
    for item in data_lines(path):
        first.append(item)
        if len(first) == 2:
            break
    if not first:
        raise TrajectoryError(f"{src}: empty trajectory: no waypoints")
    text = first[0][1]
    delimiter = "," if "," in text else "\t" if "\t" in text else ";" if ";" in text else ","
    cells = [
        [c.strip() for c in row] for row in csv.reader([t for _, t in first], delimiter=delimiter)
    ]
    kinds = [_numeric(c) for c in cells[0]]
    header = not any(kinds)
    if not header and not all(kinds):
        bad = cells[0][kinds.index(False)]
        raise TrajectoryError(
            f"{src}: line {first[0][0]}: {bad!r} is not a number "
            "(a header row must name every column)"
        )
    if header and len(first) < 2:
        raise TrajectoryError(f"{src}: empty trajectory: no waypoints")
    row, k = (cells[1], first[1][0]) if header else (cells[0], first[0][0])
    cols = Columns.of(robot, cells[0] if header else None, row, f"line {k}", src)
    return TrajectoryFile(path, robot, cols, header, delimiter, deg, src, list(robot.joints))
