"""The streaming walk of :func:`singscan.path.check.check_path`: a trajectory, block by block.

Waypoints arrive :data:`~singscan.trajectory.waypoints.WAYPOINT_BLOCK` at a time; each
block becomes a :class:`Window` (a :class:`~singscan.path.line.Line` that
starts at the last waypoint of the block before, so no segment is lost) and
its checked points are measured, searched and reduced in blocks of
:data:`~singscan.path.line.BLOCK` intervals (definitions in
:mod:`singscan.path.check`).  What is kept between blocks does not grow with the
path: the events, totals, the lowest point so far, the dips still open and
the clearance scan.  A block's results replace the state only once the block
is done, with interrupts held, so that a ``KeyboardInterrupt`` leaves the
state of the last finished block and :meth:`Walk.result` reports the path up
to there.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np

from singscan._util.signals import held
from singscan.classify.analysis import Analysis, Settings, analyze, analyze_many, generic_rank
from singscan.clearance.distance import Nearest
from singscan.kernels.backend import backend_for
from singscan.model.robot import Robot
from singscan.path.clearance import ClearanceScan
from singscan.path.events import Dips
from singscan.path.result import EVENT_KINDS, PathPoint, PathResult
from singscan.path.search import (
    SEARCH_TOL,
    Line,
    checked_blocks,
    ill_conditioned_length,
    joint_distance,
    measure_checked,
    search_gimbal,
    search_interval,
    search_ratio,
)
from singscan.trajectory.waypoints import WAYPOINT_BLOCK, Trajectory, TrajectoryFile, WaypointSource

__all__ = ["Pending", "Place", "Walk", "Window", "waypoint_hint", "windows"]

#: Events classified together at the end of the walk (one batch of probes).
CLASSIFY_BATCH = 128
#: Intervals searched only for the worst point kept waiting at most (bounds memory).
DEFERRED_MAX = 64


@dataclass(frozen=True)
class Place:
    """Where a point of the path lies, and its configuration (not analysed yet)."""

    s: float
    segment: int | None
    t: float | None
    waypoint: int | None
    time: float | None
    q: np.ndarray

    def point(self, a: Analysis, kind: str | None = None) -> PathPoint:
        return PathPoint(self.s, self.segment, self.t, self.waypoint, self.time, a, kind)


@dataclass(frozen=True, eq=False)
class Pending:
    """An event found (its place and kind); its full analysis, whose
    classification is the costly part, is done with all the others at the end."""

    where: Place
    kind: str


@dataclass(frozen=True)
class Window:
    """The waypoints at hand: a line through them and their time stamps."""

    line: Line
    times: np.ndarray | None

    def place(self, s: float) -> Place:
        line, T = self.line, self.times
        k = int(round(s))
        if joint_distance(line.q(s), line.waypoint(k), line.scale) <= 10 * SEARCH_TOL:
            s = float(k)  # a waypoint the search could only approach
        q = line.q(s)
        if float(s).is_integer():
            time = float(T[k - line.offset]) if T is not None else None
            return Place(s, None, None, k, time, q)
        i = line.segment(s)
        t = s - i
        time = None
        if T is not None:
            j = i - line.offset
            time = float(T[j] + t * (T[j + 1] - T[j]))
        return Place(s, i, t, None, time, q)

    def around(self, s: float) -> Window:
        """The window of the one segment holding ``s``: its two waypoints, so that
        :meth:`place` and the line's ``q`` and ``xatol`` on it are this window's."""
        line = self.line
        i = line.local(s)
        T = None if self.times is None else self.times[i : i + 2]
        return Window(Line(line.P[i : i + 2], line.scale, line.offset + i), T)


def windows(
    traj: WaypointSource, scale: np.ndarray, exact: bool = False
) -> Iterator[tuple[int, Window]]:
    """(waypoints read, window) for each block of waypoints, each window starting
    at the last waypoint of the one before (the segment between them is its);
    ``exact``: a CSV file read cell by cell (the reference reader)."""
    last: tuple[np.ndarray, np.ndarray | None] | None = None
    blocks = traj.exact_blocks if exact and isinstance(traj, TrajectoryFile) else traj.blocks
    for b in blocks(WAYPOINT_BLOCK):
        P, T, start = b.points, b.times, b.start
        if last is not None:
            P = np.concatenate([last[0], P])
            T = None if T is None or last[1] is None else np.concatenate([last[1], T])
            start -= 1
        last = (b.points[-1:], None if b.times is None else b.times[-1:])
        yield b.start + len(b.points), Window(Line(P, scale, start), T)


def waypoint_hint(traj: WaypointSource) -> int:
    """About how many waypoints ``traj`` has (a CSV file: its size over its
    first row's), to choose the kernel backend by; it decides nothing else."""
    if isinstance(traj, Trajectory):
        return len(traj)
    if isinstance(traj, TrajectoryFile):
        return traj.size_hint()
    return 0


class Walk:
    """The state of a path check, advanced one block of checked points at a time.

    Each block is measured, searched and reduced into new values first, and
    those replace the state at once (interrupts held), so that an interrupt
    leaves the state of the last finished block.
    """

    def __init__(
        self,
        robot: Robot,
        settings: Settings,
        near: float,
        scan: ClearanceScan | None,
        per_point: bool = False,
    ) -> None:
        self.robot, self.settings, self.near, self.scan = robot, settings, near, scan
        # The reference route (tests): no screen shortcut, events classified one by one.
        self.per_point = per_point
        self.rg = generic_rank(robot, settings.tol)
        self.threshold = max(near, 1.0 / settings.kappa)
        self.dips: tuple[Dips[Pending], Dips[Pending]] = (
            Dips(self.threshold),
            Dips(settings.gimbal_tol),
        )
        self.events: list[Pending] = []
        self.analysed: dict[Pending, PathPoint] = {}  # events classified so far
        # Analyses of other points done already (by configuration), e.g. the
        # worst point analysed with many paths' events (singscan.path.many).
        self.known: dict[bytes, Analysis] = {}
        self.counts = dict.fromkeys(EVENT_KINDS, 0)
        self.lowest: tuple[float, float, Place] | None = None  # (ρ, s, where)
        # Intervals to search for the worst point only, waiting until the path's
        # lowest ρ says whether they can hold it: (certified floor of ρ, lo, hi,
        # the window of their segment), see search_ratio's ``deferred``.
        self.deferred: list[tuple[float, float, float, Window]] = []
        self.checked = 0
        self.ill_length = self.total_length = 0.0
        self.blocks = 0
        self.read = 0
        self.reached = 0.0
        # Every block walked: a dip still open then ends with the path (an interrupt
        # afterwards, in the analysis or the nearest search, cuts nothing).
        self.finished = False
        self.first: np.ndarray | None = None  # waypoint 0

    def analyse(self, q: np.ndarray) -> Analysis:
        known = self.known.get(q.tobytes())
        return known if known is not None else analyze(self.robot, q, self.settings)

    def _events(self) -> list[Pending]:
        """The events found: those of the dips that ended and, once every block is
        walked, of the dips the path ends in.  A walk cut short leaves out a dip
        still open at the cut: its lowest point (and so its kind) lies perhaps
        beyond it; the worst point still counts it."""
        if not self.finished:
            return list(self.events)
        return self.events + self.dips[0].close() + self.dips[1].close()

    def to_analyse(self) -> tuple[list[Pending], list[np.ndarray]]:
        """What :meth:`result` will analyse in full (the events, the worst point),
        so that a caller may analyse many paths' together and hand them in
        (:attr:`analysed`, :attr:`known`); each analysis is that of the point alone."""
        self.settle_worst()
        todo = [e for e in self._events() if e not in self.analysed]
        return todo, [] if self.lowest is None else [self.lowest[2].q]

    def ratio_kind(self, p: PathPoint) -> str | None:
        a = p.analysis
        return (
            "singular"
            if a.singular
            else "near-singular"
            if p.ratio < self.near
            else "ill-conditioned"
            if a.ill_conditioned
            else None
        )

    def points(self, win: Window, S: list[float]) -> list[tuple[Place, PathPoint]]:
        """The points of the path at ``S``: rank, σ, κ and Euler check, not classified."""
        places = [win.place(s) for s in S]
        found = analyze_many(self.robot, [w.q for w in places], self.settings, classified=False)
        return [(w, w.point(a)) for w, a in zip(places, found)]

    def ratio_events(self, win: Window, S: list[float]) -> list[Pending | None]:
        out: list[Pending | None] = []
        for where, p in self.points(win, S):
            kind = self.ratio_kind(p)
            out.append(Pending(where, kind) if kind else None)
        return out

    def gimbal_events(self, win: Window, S: list[float]) -> list[Pending | None]:
        return [
            Pending(where, "gimbal-lock") if p.analysis.euler.gimbal_lock else None
            for where, p in self.points(win, S)
        ]

    def classify_events(self, pending: list[Pending]) -> list[PathPoint]:
        """The events analysed in full, classified :data:`CLASSIFY_BATCH` at a time;
        each finished batch is kept, so that a result asked for again goes on."""
        todo = [e for e in pending if e not in self.analysed]
        size = 1 if self.per_point else CLASSIFY_BATCH
        for lo in range(0, len(todo), size):
            part = todo[lo : lo + size]
            found = analyze_many(self.robot, [e.where.q for e in part], self.settings)
            with held():
                for e, a in zip(part, found):
                    self.analysed[e] = e.where.point(a, e.kind)
        return [self.analysed[e] for e in pending]

    def run(self, traj: WaypointSource, step: float) -> None:
        # A long path is worth numba's start-up (~0.6 s): with backend ``auto``
        # it is loaded now, and every chunk after runs compiled
        # (:func:`~singscan.kernels.backend.backend_for`, ``reuse_loaded``).
        backend_for(self.settings.backend, waypoint_hint(traj))
        for read, win in windows(traj, self.robot.joint_scale, self.per_point):
            self.read = read
            for S in checked_blocks(win.line, step):
                self.block(win, S)
        self.finished = True
        self.settle_worst()

    def settle_worst(self, keep: int = 0) -> None:
        """Search the waiting intervals (:attr:`deferred`) that may still hold the
        worst point, lowest floor first, until at most ``keep`` are left.

        One whose floor is above the lowest ρ found is dropped unsearched: the
        lowest ρ only goes down, so it can never hold the worst point.  The
        lowest of all the values is the same whichever order they are found
        in, so the worst point is the one of searching every block at once.
        """
        while True:
            low = self.lowest
            with held():
                self.deferred = sorted(
                    (c for c in self.deferred if low is None or not c[0] > low[0]),
                    key=lambda c: c[0],
                )
            if len(self.deferred) <= keep:
                return
            _, lo, hi, win = self.deferred[0]
            s, v = search_interval(self.robot, win.line, self.rg, lo, hi)
            with held():
                if low is None or (v, s) < low[:2]:
                    self.lowest = (v, s, win.place(s))
                self.deferred.pop(0)

    def block(self, win: Window, S: np.ndarray) -> None:
        robot, settings, rg, line, near = self.robot, self.settings, self.rg, win.line, self.near
        Q = line.q_many(S)  # the checked configurations, for the measures and the clearance
        smp = measure_checked(robot, line, S, rg, settings, spectral=self.per_point, Q=Q)
        fresh = slice(0 if self.blocks == 0 else 1, None)  # the shared first point counted once
        wp = np.zeros(S.size, bool)
        wp[fresh] = S[fresh] == np.round(S[fresh])
        counts = {
            "singular": int(np.sum(wp & smp.singular)),
            "near-singular": int(np.sum(wp & ~smp.singular & (smp.ratio < near))),
            "ill-conditioned": int(np.sum(wp & (smp.ratio < 1.0 / settings.kappa))),
            "gimbal-lock": int(np.sum(wp & (smp.gimbal < settings.gimbal_tol))),
        }
        later: list[tuple[int, float]] = []
        refined = search_ratio(
            robot,
            line,
            smp,
            rg,
            self.threshold,
            settings.tol,
            settings.backend,
            deferred=None if self.per_point else later,
        )
        waiting = [
            (floor, float(S[j]), float(S[j + 1]), win.around(float(S[j]))) for j, floor in later
        ]
        jmin = int(np.argmin(smp.ratio))
        low = min([(float(smp.ratio[jmin]), float(S[jmin]))] + [(v, s) for s, v in refined])
        lowest = self.lowest
        if lowest is None or low < lowest[:2]:
            lowest = (low[0], low[1], win.place(low[1]))
        ratio_events, ratio_open = self.dips[0].step(
            S, smp.ratio, refined, lambda s: self.ratio_events(win, s)
        )
        gimbal = search_gimbal(robot, line, smp, settings, screen=not self.per_point)
        gimbal_events, gimbal_open = self.dips[1].step(
            S, smp.gimbal, gimbal, lambda s: self.gimbal_events(win, s)
        )
        first = self.first if self.first is not None else line.q(float(S[0]))
        scanned = (
            self.scan.advance(
                line, S, None if self.per_point else (smp.sigma_max, smp.sigma_min), Q
            )
            if self.scan is not None
            else None
        )
        with held():
            self.checked += S[fresh].size
            self.total_length += float(smp.length.sum())
            self.ill_length += ill_conditioned_length(smp, settings.kappa)
            for kind, n in counts.items():
                self.counts[kind] += n
            self.lowest, self.first = lowest, first
            self.deferred += waiting
            self.events += ratio_events + gimbal_events
            self.dips[0].commit(ratio_open)
            self.dips[1].commit(gimbal_open)
            if self.scan is not None and scanned is not None:
                self.scan.commit(scanned)
            self.blocks += 1
            self.reached = float(S[-1])
        self.settle_worst(DEFERRED_MAX)

    def result(
        self,
        traj: WaypointSource,
        step: float,
        margin: float | None,
        interrupted: bool,
        found: tuple[Nearest | None, bool] | None = None,
    ) -> PathResult:
        """The result of the blocks finished (the whole path unless ``interrupted``);
        ``found``: the clearance's nearest search done already (see
        :meth:`ClearanceScan.result <singscan.path.clearance.ClearanceScan.result>`)."""
        if self.lowest is None:  # stopped before the first block: waypoint 0 alone
            self.alone(traj)
        self.settle_worst()
        assert self.lowest is not None and self.first is not None
        events = sorted(
            self.classify_events(self._events()),
            key=lambda e: (e.s, EVENT_KINDS.index(str(e.kind))),
        )
        where = self.lowest[2]
        worst = where.point(self.analyse(where.q))
        worst = min([worst, *(replace(e, kind=None) for e in events)], key=lambda p: p.ratio)
        if self.total_length > 0:
            fraction = self.ill_length / self.total_length
        else:  # every waypoint checked is the same configuration
            fraction = 1.0 if self.analyse(self.first).ill_conditioned else 0.0
        gap = None
        if self.scan is not None and (self.blocks or not interrupted):
            gap = self.scan.result(self.read, search=not interrupted, found=found)
        return PathResult(
            robot=self.robot,
            trajectory=traj,
            settings=self.settings,
            step=step,
            margin=margin,
            near=self.near,
            generic_rank=self.rg,
            events=events,
            worst=worst,
            ill_conditioned_fraction=fraction,
            length=self.total_length,
            checked_points=max(self.checked, 1),
            waypoint_counts=self.counts,
            waypoint_total=self.read,
            interrupted=interrupted,
            reached=self.reached,
            clearance=gap,
        )

    def alone(self, traj: WaypointSource) -> None:
        """Waypoint 0 checked alone: an interrupt came before the first block was done."""
        b = next(iter(traj.blocks(1)))
        where = Place(
            0.0, None, None, 0, None if b.times is None else float(b.times[0]), b.points[0]
        )
        p = where.point(self.analyse(where.q))
        a, settings = p.analysis, self.settings
        self.counts["singular"] += int(a.singular)
        self.counts["near-singular"] += int(not a.singular and p.ratio < self.near)
        self.counts["ill-conditioned"] += int(p.ratio < 1.0 / settings.kappa)
        self.counts["gimbal-lock"] += int(a.euler.gimbal_lock)
        kind = self.ratio_kind(p)
        self.events += [Pending(where, kind)] if kind else []
        self.events += [Pending(where, "gimbal-lock")] if a.euler.gimbal_lock else []
        self.lowest, self.first = (p.ratio, 0.0, where), where.q
        self.checked, self.read = 1, max(self.read, 1)
