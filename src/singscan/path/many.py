"""Many trajectories checked in one call: ``singscan path ROBOT a.csv b.csv dir/ 'runs/*.csv'``.

Each source is a trajectory file, a directory (its ``.csv``, ``.json``,
``.yaml`` and ``.yml`` files, sorted by name, not recursive) or a glob
pattern (sorted matches).  Every trajectory is checked exactly as alone
(:func:`singscan.path.check.check_path`, with the certified clearance) in the same
process, so the robot, its kernels and the imports are paid for once.  A
trajectory that cannot be read is recorded with its error and the others go
on; an interrupt stops the run after the trajectory being checked (its
result covers the part checked, marked interrupted).

Verdict of one trajectory: *failed* when a ``fail_on`` condition is met
anywhere on it, σ_min/σ_max drops below ``margin``, or the path is not
certified to keep ``clearance_margin`` away from every singularity (the
conditions of a single ``singscan path``); *error* when it could not be
checked; *ok* otherwise.
"""

from __future__ import annotations

import glob
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from singscan.classify.analysis import Settings
from singscan.defaults import DEFAULT_STEP
from singscan.exceptions import SingscanError, TrajectoryError
from singscan.model.robot import Robot
from singscan.path.check import check_path
from singscan.path.result import EVENT_KINDS, PathResult
from singscan.trajectory.waypoints import FORMATS, open_trajectory

__all__ = ["ManyPaths", "Outcome", "check_paths", "expand_sources"]

_GLOB = set("*?[")


def expand_sources(sources: Sequence[str]) -> list[Path]:
    """The trajectory files named by ``sources`` (files, directories, glob patterns).

    Args:
        sources: paths or patterns, in the order given.

    Returns:
        The files, in order (a directory's and a pattern's sorted by name);
        a file named twice is checked once, at its first place.

    Raises:
        TrajectoryError: a directory without trajectory files, a pattern that
            matches none, or a path that does not exist.
    """
    out: list[Path] = []
    for src in sources:
        p = Path(src)
        if p.is_dir():
            found = sorted(f for f in p.iterdir() if f.is_file() and f.suffix.lower() in FORMATS)
            if not found:
                kinds = ", ".join(sorted(FORMATS))
                raise TrajectoryError(f"{src}: a directory without trajectory files ({kinds})")
        elif p.exists() or not _GLOB & set(src):
            found = [p]
        else:
            found = sorted(Path(m) for m in glob.glob(src) if Path(m).is_file())
            if not found:
                raise TrajectoryError(f"{src}: no file matches this pattern")
        out += found
    seen: set[Path] = set()
    unique = []
    for f in out:
        key = f.resolve()
        if key not in seen:
            seen.add(key)
            unique.append(f)
    return unique


@dataclass(frozen=True)
class Outcome:
    """One trajectory of a many-trajectory check: its result or its error."""

    source: str
    result: PathResult | None
    error: str | None
    failed: bool

    @property
    def status(self) -> str:
        """``ok``, ``failed`` or ``error``."""
        return "error" if self.error is not None else "failed" if self.failed else "ok"

    def to_json(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "status": self.status,
            "error": self.error,
            "result": None if self.result is None else self.result.to_json(),
        }


@dataclass(frozen=True)
class ManyPaths:
    """The outcomes of a many-trajectory check, in the order of the sources."""

    robot: Robot
    outcomes: tuple[Outcome, ...]
    sources: int
    interrupted: bool

    def count(self, status: str) -> int:
        return sum(o.status == status for o in self.outcomes)

    @property
    def events(self) -> dict[str, int]:
        """Events of each kind over every trajectory checked."""
        total = dict.fromkeys(EVENT_KINDS, 0)
        for o in self.outcomes:
            for e in o.result.events if o.result is not None else ():
                total[str(e.kind)] += 1
        return total

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.paths/1`` object (see ``singscan schema paths``)."""
        return {
            "schema": "singscan.paths/1",
            "robot": self.robot.summary(),
            "summary": {
                "trajectories": self.sources,
                "checked": len(self.outcomes) - self.count("error"),
                "ok": self.count("ok"),
                "failed": self.count("failed"),
                "errors": self.count("error"),
                "not_checked": self.sources - len(self.outcomes),
                "events": self.events,
            },
            "interrupted": self.interrupted,
            "trajectories": [o.to_json() for o in self.outcomes],
        }


def failed(res: PathResult, fail_on: Iterable[str]) -> bool:
    """The verdict of ``singscan path`` on one result: exit 1 or not."""
    gap = res.clearance
    return bool(
        set(fail_on) & set(res.flags) or res.below_margin or (gap is not None and gap.below_margin)
    )


def check_paths(
    robot: Robot,
    files: Sequence[Path],
    settings: Settings | None = None,
    step: float = DEFAULT_STEP,
    margin: float | None = None,
    clearance_margin: float | None = None,
    deg: bool = False,
    fail_on: Iterable[str] = (),
) -> ManyPaths:
    """Check every trajectory file in one process, as ``singscan path`` checks one.

    Args:
        robot: the robot.
        files: trajectory files (:func:`expand_sources`).
        settings, step, margin: as :func:`singscan.path.check.check_path`.
        clearance_margin: the certified clearance each path must keep
            (unit-free, rad), or ``None``.
        deg: the files' joint values are in degrees.
        fail_on: conditions (``singular``, ``ill-conditioned``, ``gimbal-lock``)
            that make a trajectory fail.

    Returns:
        The :class:`ManyPaths`; after an interrupt, the trajectories up to the
        one being checked (that one's result marked interrupted).
    """
    conditions = list(fail_on)
    out: list[Outcome] = []
    interrupted = False
    for f in files:
        try:
            traj = open_trajectory(f, robot, deg)
            res = check_path(
                robot,
                traj,
                settings,
                step,
                margin,
                clearance=True,
                clearance_margin=clearance_margin,
            )
        except SingscanError as exc:
            out.append(Outcome(str(f), None, str(exc), False))
            continue
        except KeyboardInterrupt:  # while opening a file: nothing of it checked
            interrupted = True
            break
        out.append(Outcome(str(f), res, None, failed(res, conditions)))
        if res.interrupted:
            interrupted = True
            break
    return ManyPaths(robot, tuple(out), len(files), interrupted)
