"""The value ``singscan path`` reports: analysed path points, events, totals.

A :class:`PathPoint` is one analysed configuration of the path and where it lies
(path parameter ``s``, segment and interpolation parameter, waypoint, time); a
:class:`PathResult` holds the events, the worst point and per-condition totals
of a checked trajectory (see :mod:`singscan.path.check` for the definitions) and
serialises to ``singscan.path/2``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from singscan._util.json_safe import finite
from singscan.classify.analysis import Analysis, Settings, analyze
from singscan.measures.metrics import sigma_ratio
from singscan.model.robot import Robot
from singscan.path.line import SEARCH_TOL
from singscan.trajectory.waypoints import WaypointSource

if TYPE_CHECKING:
    from singscan.path.clearance import PathClearance

__all__ = [
    "EVENT_KINDS",
    "SUMMARY_KINDS",
    "PathPoint",
    "PathResult",
    "ratio_of",
    "waypoint_json",
]

#: Kinds of path events, most severe first.
EVENT_KINDS = ("singular", "near-singular", "ill-conditioned", "gimbal-lock")


def ratio_of(a: Analysis) -> float:
    """``σ_min / σ_max`` of an analysis.

    Args:
        a: an analysed configuration.

    Returns:
        ``σ_{r_g} / σ_1`` in [0, 1] (unit-free); 0 when σ_1 = 0.
    """
    top = float(a.singular_values[0]) if a.singular_values.size else 0.0
    return float(sigma_ratio(a.sigma_min, top))


@dataclass
class PathPoint:
    """An analysed point of the path and where it lies.

    s: path parameter; segment/t: its segment and interpolation parameter
    (``None`` at a waypoint); waypoint: its index when it is one; time: the
    interpolated time stamp (s) when the trajectory has them; kind: for events.
    """

    s: float
    segment: int | None
    t: float | None
    waypoint: int | None
    time: float | None
    analysis: Analysis
    kind: str | None = None

    @property
    def ratio(self) -> float:
        return ratio_of(self.analysis)

    def point_json(self) -> dict[str, Any]:
        a = self.analysis
        return {
            "q": a.q.tolist(),
            "position": a.position.tolist(),
            "rank": a.rank,
            "sigma_min": a.sigma_min,
            "ratio": self.ratio,
            "condition_number": finite(a.condition_number),
            "classification": a.classification.kind,
            "singular": a.singular,
            "ill_conditioned": a.ill_conditioned,
            "gimbal_lock": a.euler.gimbal_lock,
            "det_T": a.euler.det_T,
            "flags": a.flags,
            "reason": a.classification.reason,
            "certain": a.classification.certain,
        }

    def location_json(self) -> dict[str, Any]:
        return {
            "s": self.s,
            "segment": self.segment,
            "t": self.t,
            "waypoint": self.waypoint,
            "time": self.time,
        }


#: Rows of the summary table: the conditions a path is checked for.
SUMMARY_KINDS = EVENT_KINDS


@dataclass
class PathResult:
    """Everything ``singscan path`` reports about a trajectory.

    Only the events, the worst point and per-condition totals are kept, so
    memory does not grow with the trajectory (a trajectory file is read again
    for :meth:`iter_waypoints`, which analyses every waypoint on request, one
    at a time).

    waypoint_total: waypoints read (all of them, unless ``interrupted``);
    interrupted: the check was stopped (Ctrl-C, SIGTERM) after checking the
    path up to ``reached`` (a path parameter; every total and event covers
    ``[0, reached]`` only); clearance: the certified clearance of the part
    checked, when asked for.

    waypoint_counts: waypoints meeting each condition of :data:`EVENT_KINDS`,
    from the checked measures (singular: rank below generic; near-singular:
    not singular and ρ < near; ill-conditioned: κ > kappa; gimbal-lock:
    |det T| < gimbal_tol).
    """

    robot: Robot
    trajectory: WaypointSource
    settings: Settings
    step: float
    margin: float | None
    near: float
    generic_rank: int
    events: list[PathPoint]
    worst: PathPoint
    ill_conditioned_fraction: float
    length: float
    checked_points: int
    waypoint_counts: dict[str, int] = field(default_factory=dict)
    waypoint_total: int = 0
    interrupted: bool = False
    reached: float = 0.0
    clearance: PathClearance | None = None

    @property
    def min_ratio(self) -> float:
        """The lowest σ_min/σ_max found anywhere on the path."""
        return self.worst.ratio

    @property
    def below_margin(self) -> bool:
        """True when a margin was given and σ_min/σ_max drops below it somewhere."""
        return self.margin is not None and self.min_ratio < self.margin

    @property
    def flags(self) -> list[str]:
        """Conditions met somewhere on the path: singular, ill-conditioned, gimbal-lock."""
        met = {f for p in (*self.events, self.worst) for f in p.analysis.flags}
        met |= {k for k, n in self.waypoint_counts.items() if n}
        return [f for f in ("singular", "ill-conditioned", "gimbal-lock") if f in met]

    def iter_waypoints(self) -> Iterator[PathPoint]:
        """Every waypoint analysed (:func:`singscan.classify.analysis.analyze`), one at a time."""
        for b in self.trajectory.blocks():
            for j, q in enumerate(b.points):
                k = b.start + j
                time = float(b.times[j]) if b.times is not None else None
                a = analyze(self.robot, q, self.settings)
                yield PathPoint(float(k), None, None, k, time, a)

    @property
    def waypoints(self) -> list[PathPoint]:
        """Every waypoint analysed, as a list (memory grows with the trajectory:
        prefer :meth:`iter_waypoints` for long ones)."""
        return list(self.iter_waypoints())

    def summary(self) -> list[dict[str, Any]]:
        """The summary table: per condition, events and waypoints meeting it,
        and the path parameters of its first and last event."""
        rows = []
        for kind in SUMMARY_KINDS:
            at = [e.s for e in self.events if e.kind == kind]
            rows.append(
                {
                    "kind": kind,
                    "events": len(at),
                    "waypoints": int(self.waypoint_counts.get(kind, 0)),
                    "first_s": at[0] if at else None,
                    "last_s": at[-1] if at else None,
                }
            )
        return rows

    def to_json(self, waypoints: bool = False) -> dict[str, Any]:
        """The ``singscan.path/2`` object (see ``singscan schema path``).

        Args:
            waypoints: include ``waypoints``, every waypoint analysed (memory
                grows with the trajectory; ``singscan path --json --waypoints``
                streams them instead).
        """
        s = self.settings
        traj = self.trajectory
        K = self.waypoint_total
        out: dict[str, Any] = {
            "schema": "singscan.path/2",
            "robot": self.robot.summary(),
            "generic_rank": self.generic_rank,
            "trajectory": {
                "source": traj.source,
                "waypoints": K,
                "segments": max(K - 1, 0),
                "has_time": traj.has_time,
                "joint_names": list(traj.joint_names),
                "length": self.length,
            },
            "settings": {
                "tol": s.tol,
                "kappa": s.kappa,
                "euler": s.euler,
                "gimbal_tol": s.gimbal_tol,
                "step": self.step,
                "margin": self.margin,
                "near_singular": self.near,
                "search_tol": SEARCH_TOL,
            },
            "checked_points": self.checked_points,
            "summary": self.summary(),
            "events": [
                {"kind": p.kind, **p.location_json(), **p.point_json()} for p in self.events
            ],
            "worst": {**self.worst.location_json(), **self.worst.point_json()},
            "min_ratio": self.min_ratio,
            "ill_conditioned_fraction": self.ill_conditioned_fraction,
            "below_margin": self.below_margin,
            "flags": self.flags,
            "interrupted": self.interrupted,
            "reached": {"s": self.reached, "waypoint": int(math.floor(self.reached))},
        }
        if self.clearance is not None:
            out["clearance"] = self.clearance.to_json(self.robot)
        if waypoints:
            out["waypoints"] = [waypoint_json(p) for p in self.iter_waypoints()]
        return out


def waypoint_json(p: PathPoint) -> dict[str, Any]:
    """One entry of ``waypoints`` in ``singscan.path/2``."""
    return {"index": p.waypoint, "time": p.time, **p.point_json()}
