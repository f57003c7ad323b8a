"""Many trajectories checked in one call: ``singscan path ROBOT a.csv b.csv dir/ 'runs/*.csv'``.

Each source is a trajectory file, a directory (its ``.csv``, ``.json``,
``.yaml`` and ``.yml`` files, sorted by name, not recursive) or a glob
pattern (sorted matches).  Every trajectory is checked exactly as alone
(:func:`singscan.path.check.check_path`, with the certified clearance) in the same
process, so the robot, its kernels and the imports are paid for once -- or, with
``workers``, in forked helpers that inherit them, runs of :data:`SHARE` files each.  A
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
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from singscan._util.signals import held, received
from singscan.classify.analysis import Settings, analyze_many
from singscan.clearance.distance import Nearest, nearest_of, nearest_searches
from singscan.defaults import DEFAULT_STEP
from singscan.engines.pools import LocalPool, helper_init, helper_robot
from singscan.engines.workers import start_method
from singscan.exceptions import OptionError, SingscanError, TrajectoryError
from singscan.model.robot import Robot
from singscan.path.check import Walked, walk_path
from singscan.path.result import EVENT_KINDS, PathResult
from singscan.path.walk import CLASSIFY_BATCH, Pending, Walk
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


#: Trajectories a helper process checks at a time (their events and nearest
#: searches batched together, as in one process).
SHARE = 25


def check_paths(
    robot: Robot,
    files: Sequence[Path],
    settings: Settings | None = None,
    step: float = DEFAULT_STEP,
    margin: float | None = None,
    clearance_margin: float | None = None,
    deg: bool = False,
    fail_on: Iterable[str] = (),
    workers: int = 1,
) -> ManyPaths:
    """Check every trajectory file, as ``singscan path`` checks one.

    Args:
        robot: the robot.
        files: trajectory files (:func:`expand_sources`).
        settings, step, margin: as :func:`singscan.path.check.check_path`.
        clearance_margin: the certified clearance each path must keep
            (unit-free, rad), or ``None``.
        deg: the files' joint values are in degrees.
        fail_on: conditions (``singular``, ``ill-conditioned``, ``gimbal-lock``)
            that make a trajectory fail.
        workers: processes that share the files (≥ 1): with ``fork`` and more
            than :data:`SHARE` files, forked helpers check runs of ``SHARE``
            files each, in order; each result is the one this process gives.

    Returns:
        The :class:`ManyPaths`.  After an interrupt: in one process, the
        trajectories up to the one being checked (that one's result marked
        interrupted); shared, the runs of files finished before it (the files
        being checked are counted as not checked).

    Raises:
        OptionError: ``workers`` is not a positive integer.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise OptionError(
            f"{{workers}} must be a positive integer, got {workers!r}", parameter="workers"
        )
    files = list(files)
    settings = settings or Settings()
    runs = [files[lo : lo + SHARE] for lo in range(0, len(files), SHARE)]
    w = min(workers, len(runs))
    job = _Job(settings, step, margin, clearance_margin, deg, tuple(fail_on))
    if w >= 2 and start_method() == "fork":
        return _shared(robot, runs, partial(_run_part, job), w, len(files))
    return _check_here(robot, files, job)


@dataclass(frozen=True)
class _Job:
    """How each file is checked (the arguments of :func:`check_paths`)."""

    settings: Settings
    step: float
    margin: float | None
    clearance_margin: float | None
    deg: bool
    conditions: tuple[str, ...]


def _run_part(job: _Job, run: list[Path]) -> ManyPaths:
    """One run of files in a helper: :func:`_check_here` there."""
    return _check_here(helper_robot(), run, job)


def _shared(
    robot: Robot,
    runs: list[list[Path]],
    check: Callable[[list[Path]], ManyPaths],
    w: int,
    total: int,
) -> ManyPaths:
    """The runs checked by ``w`` forked helpers, their results read in order."""
    outcomes: list[Outcome] = []
    interrupted = False
    pool = LocalPool(w)
    try:
        helpers = pool.start(w, helper_init, (robot,), "fork")
        for done in helpers.imap(check, runs):
            outcomes += done.outcomes
            if done.interrupted:
                interrupted = True
                break
    except KeyboardInterrupt:  # the runs finished are kept; the others not checked
        interrupted = True
    finally:
        pool.close()
    interrupted = interrupted or pool.interrupted or received() is not None
    return ManyPaths(robot, tuple(outcomes), total, interrupted)


def _check_here(robot: Robot, files: Sequence[Path], job: _Job) -> ManyPaths:
    """:func:`check_paths` in this process."""
    settings = job.settings
    walked: list[tuple[Path, Walked | str]] = []
    interrupted = False
    for f in files:
        try:
            traj = open_trajectory(f, robot, job.deg)
            w = walk_path(
                robot,
                traj,
                settings,
                job.step,
                job.margin,
                clearance=True,
                clearance_margin=job.clearance_margin,
            )
        except SingscanError as exc:
            walked.append((f, str(exc)))
            continue
        except KeyboardInterrupt:  # while opening a file: nothing of it checked
            interrupted = True
            break
        walked.append((f, w))
        if w.interrupted:
            interrupted = True
            break
    walks = [w for _, w in walked if isinstance(w, Walked)]
    found: dict[int, tuple[Nearest | None, bool]] = {}
    try:
        _analyse_events(robot, settings, walks)
        found = _search_nearest(robot, settings, walks)
    except KeyboardInterrupt:  # each result is then taken as an interrupted one's
        interrupted = True
        for w in walks:
            w.interrupted = True
    out: list[Outcome] = []
    for f, done in walked:
        if isinstance(done, str):
            out.append(Outcome(str(f), None, done, False))
            continue
        res = done.result(found.get(id(done)))
        out.append(Outcome(str(f), res, None, failed(res, job.conditions)))
    return ManyPaths(robot, tuple(out), len(files), interrupted)


def _analyse_events(robot: Robot, settings: Settings, walks: list[Walked]) -> None:
    """The events and worst points of every path analysed in full together,
    :data:`~singscan.path.walk.CLASSIFY_BATCH` at a time (each analysis is that
    of the point alone, :func:`~singscan.classify.analysis.analyze_many`), and handed
    to the walks."""
    items: list[tuple[Walk, Pending | None, np.ndarray]] = []
    for w in walks:
        todo, worst = w.walk.to_analyse()
        items += [(w.walk, e, e.where.q) for e in todo] + [(w.walk, None, q) for q in worst]
    for lo in range(0, len(items), CLASSIFY_BATCH):
        part = items[lo : lo + CLASSIFY_BATCH]
        analyses = analyze_many(robot, [q for _, _, q in part], settings)
        with held():
            for (walk, e, q), a in zip(part, analyses):
                if e is None:
                    walk.known[q.tobytes()] = a
                else:
                    walk.analysed[e] = e.where.point(a, e.kind)


def _search_nearest(
    robot: Robot, settings: Settings, walks: list[Walked]
) -> dict[int, tuple[Nearest | None, bool]]:
    """Each path's nearest singularity from its clearance's lowest point (the
    search of a single ``singscan path``), what they find analysed together."""
    todo = [w for w in walks if w.walk.scan is not None and not w.interrupted]
    scans = [w.walk.scan for w in todo if w.walk.scan is not None]
    qs = [robot.check_q(scan.lowest()[2]) for scan in scans]
    ran = nearest_searches(robot, qs, settings, [scan.budget() for scan in scans])
    searched = [(w, q, hit, cut) for w, q, (hit, cut) in zip(todo, qs, ran)]
    out: dict[int, tuple[Nearest | None, bool]] = {
        id(w): (None, cut) for w, _, hit, cut in searched if hit is None
    }
    hits = [x for x in searched if x[2] is not None]
    for lo in range(0, len(hits), CLASSIFY_BATCH):
        part = hits[lo : lo + CLASSIFY_BATCH]
        analyses = analyze_many(robot, [x[2][1] for x in part if x[2] is not None], settings)
        for (w, q, hit, cut), a in zip(part, analyses):
            assert hit is not None
            out[id(w)] = (nearest_of(robot, q, hit, settings, a), cut)
    return out
