"""Checking a joint trajectory: its waypoints *and* the straight segments between them.

Path.  Waypoints ``q_0 … q_{K-1}`` are joined by straight joint-space segments
``q(s) = q_i + (s - i)(q_{i+1} - q_i)`` for ``s ∈ [i, i+1]``: ``s ∈ [0, K-1]``
is the path parameter and ``t = s - i ∈ [0, 1]`` the interpolation parameter
of segment ``i``.

Distance.  ``d(q, q') = max_k |q_k - q'_k|``, the largest single-joint move
(rad, or m for prismatic joints).  Segment ``i`` is checked at ``N_i + 1``
evenly spaced points, ``N_i = ceil(d(q_i, q_{i+1}) / step)``, so no joint
moves more than ``step`` between two checked points (default
:data:`DEFAULT_STEP` = 0.01 rad ≈ 0.57°).  Path length is measured with ``d``.

Measure.  ``ρ(q) = σ_min / σ_max = σ_{r_g} / σ_1 = 1/κ`` of the unit-free task
Jacobian (:mod:`singscan.measures.metrics`): 0 at a singularity, 1 when isotropic.

* singular: ``rank J < r_g`` (``ρ ≤ tol``), exactly as ``singscan check``;
* near-singular: ``ρ < near``, with ``near`` = ``--margin`` when given, else
  :data:`NEAR_SINGULAR` = 1e-3 (``κ > 1000``);
* ill-conditioned: ``κ > kappa`` (``ρ < 1/kappa``, default 0.01);
* gimbal lock: ``|det T| < gimbal_tol`` for the Euler convention.

Search.  Wherever a dip may hide between checked points, it is located to
:data:`SEARCH_TOL` in ``q`` (see :mod:`singscan.path.search`).

Events.  A *dip* is a stretch of path below the threshold; candidates (checked
points and searched minima below it) not separated by a checked point at or
above it belong to one dip, and its lowest point is the event.  Each event is
analysed with :func:`singscan.classify.analysis.analyze` (the one definition of rank and
classification), and its kind is the most severe that applies: singular,
near-singular, ill-conditioned; gimbal-lock events come from the |det T| search.

Fraction.  ``ill_conditioned_fraction`` is the length of path where
``κ > kappa`` (ρ interpolated linearly between checked points) over the path
length (the fraction of ill-conditioned waypoints for a path of zero length).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from singscan.classify.analysis import Settings
from singscan.clearance.distance import Nearest
from singscan.defaults import DEFAULT_STEP, NEAR_SINGULAR
from singscan.exceptions import OptionError, TrajectoryError
from singscan.model.robot import Robot
from singscan.path.clearance import ClearanceScan
from singscan.path.result import (
    EVENT_KINDS,
    SUMMARY_KINDS,
    PathPoint,
    PathResult,
    ratio_of,
    waypoint_json,
)
from singscan.path.search import SEARCH_TOL, joint_distance
from singscan.path.walk import Walk
from singscan.trajectory.waypoints import Trajectory, TrajectoryFile, WaypointSource

__all__ = [
    "DEFAULT_STEP",
    "EVENT_KINDS",
    "NEAR_SINGULAR",
    "SEARCH_TOL",
    "PathPoint",
    "PathResult",
    "SUMMARY_KINDS",
    "Walked",
    "check_path",
    "joint_distance",
    "ratio_of",
    "validate_margin",
    "validate_step",
    "walk_path",
    "waypoint_json",
]


def validate_step(step: float) -> float:
    """The path check's step, validated.

    Args:
        step: largest joint move between checked points (rad / length-scale units).

    Returns:
        ``step`` as a float.

    Raises:
        OptionError: not a positive finite number.
    """
    if (
        isinstance(step, bool)
        or not isinstance(step, (int, float))
        or not math.isfinite(step)
        or step <= 0
    ):
        raise OptionError(
            f"{{step}} must be a positive number (rad), got {step!r}", parameter="step"
        )
    return float(step)


def validate_margin(margin: float | None) -> float | None:
    """The path check's margin on σ_min/σ_max, validated.

    Args:
        margin: ``None`` or a number in (0, 1) (unit-free).

    Returns:
        ``margin`` as a float, or ``None``.

    Raises:
        OptionError: a number outside (0, 1), or not a number.
    """
    if margin is None:
        return None
    if (
        isinstance(margin, bool)
        or not isinstance(margin, (int, float))
        or not math.isfinite(margin)
        or not 0 < margin < 1
    ):
        raise OptionError(
            f"{{margin}} must be a number between 0 and 1 (a bound on σ_min/σ_max), got {margin!r}",
            parameter="margin",
        )
    return float(margin)


def _as_source(robot: Robot, points: Any, times: Sequence[float] | None) -> WaypointSource:
    if isinstance(points, (Trajectory, TrajectoryFile)):
        return points
    try:
        P = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise TrajectoryError("trajectory points must be a (K, n) array of numbers") from None
    if P.ndim != 2 or P.shape[0] == 0 or P.shape[1] != robot.n:
        raise TrajectoryError(
            f"trajectory points must have shape (K ≥ 1, {robot.n}) for "
            f"{robot.name}, got {list(P.shape)}"
        )
    if not np.all(np.isfinite(P)):
        raise TrajectoryError("trajectory points must be finite")
    T = None if times is None else np.asarray(times, dtype=float)
    if T is not None and (T.shape != (P.shape[0],) or not np.all(np.isfinite(T))):
        raise TrajectoryError("times must be one finite number per waypoint")
    return Trajectory(points=P, times=T, joint_names=list(robot.joints))


def check_path(
    robot: Robot,
    points: Any,
    settings: Settings | None = None,
    step: float = DEFAULT_STEP,
    margin: float | None = None,
    times: Sequence[float] | None = None,
    clearance: bool = False,
    clearance_margin: float | None = None,
    per_point: bool = False,
) -> PathResult:
    """Check a trajectory: every waypoint and the straight segments between them.

    See the module docstring for the definitions (ρ = σ_min/σ_max, events, search).
    The trajectory is read and checked :data:`~singscan.trajectory.waypoints.WAYPOINT_BLOCK`
    waypoints at a time, so memory does not grow with its length when it is a
    :class:`~singscan.trajectory.waypoints.TrajectoryFile`.  A ``KeyboardInterrupt``
    (Ctrl-C; SIGTERM under the CLI) stops the check: the result then covers the
    path up to :attr:`PathResult.reached` and is marked ``interrupted``.

    Args:
        robot: the robot.
        points: a :class:`~singscan.trajectory.waypoints.Trajectory`, a
            :class:`~singscan.trajectory.waypoints.TrajectoryFile`
            (:func:`~singscan.trajectory.waypoints.open_trajectory`) or a ``(K, n)`` array
            of waypoints in robot joint order (rad revolute, length unit prismatic).
        settings: rank tolerance, κ threshold, Euler convention, gimbal tolerance.
        step: largest unit-free joint move between checked points (rad; prismatic
            moves in units of the length scale), > 0.
        margin: bound on σ_min/σ_max in (0, 1), also the near-singular threshold;
            ``None`` for :data:`NEAR_SINGULAR`.
        times: one time stamp per waypoint (s), when ``points`` is an array.
        clearance: also compute the certified clearance of the path
            (:mod:`singscan.path.clearance`, as ``singscan path`` does).
        clearance_margin: the clearance required (unit-free, rad), or ``None``.
        per_point: the reference route, for tests: a CSV file read cell by
            cell, every flagged interval searched without the batched screens,
            clearance radii all from Pinocchio, events classified one at a
            time.  Same result, several times slower.

    Returns:
        The :class:`PathResult`: events, worst point, per-condition totals,
        ill-conditioned fraction of the path length (and the clearance).

    Raises:
        OptionError: ``step``, ``margin`` or ``clearance_margin`` out of range,
            or a step that would check more than
            :data:`~singscan.path.search.MAX_CHECKED_POINTS` points between
            the waypoints of one block.
        TrajectoryError: ``points`` or ``times`` of the wrong shape or not
            finite, or a bad row of a trajectory file (named by its line).
    """
    walked = walk_path(
        robot, points, settings, step, margin, times, clearance, clearance_margin, per_point
    )
    return walked.result()


@dataclass
class Walked:
    """A path walked by :func:`walk_path`, its result not taken yet: the events
    found are not analysed in full, the nearest singularity not searched for.

    :func:`singscan.path.many.check_paths` walks many paths first, then analyses
    their events (and searches their nearest singularities) together.
    """

    walk: Walk
    trajectory: WaypointSource
    step: float
    margin: float | None
    interrupted: bool

    def result(self, found: tuple[Nearest | None, bool] | None = None) -> PathResult:
        """The :class:`PathResult` (see :func:`check_path`); ``found``: the
        clearance's nearest search, when done already."""
        walk, traj = self.walk, self.trajectory
        try:
            return walk.result(traj, self.step, self.margin, self.interrupted, found)
        except KeyboardInterrupt:  # while analysing the worst point or searching the nearest
            self.interrupted = True
            return walk.result(traj, self.step, self.margin, interrupted=True)


def walk_path(
    robot: Robot,
    points: Any,
    settings: Settings | None = None,
    step: float = DEFAULT_STEP,
    margin: float | None = None,
    times: Sequence[float] | None = None,
    clearance: bool = False,
    clearance_margin: float | None = None,
    per_point: bool = False,
) -> Walked:
    """The walk of :func:`check_path` (same arguments and errors), its result not
    taken yet: :meth:`Walked.result` takes it."""
    settings = settings or Settings()
    step = validate_step(step)
    margin = validate_margin(margin)
    traj = _as_source(robot, points, times)
    scan = ClearanceScan(robot, settings, clearance_margin) if clearance else None
    near = margin if margin is not None else NEAR_SINGULAR
    walk = Walk(robot, settings, near, scan, per_point)
    interrupted = False
    try:
        walk.run(traj, step)
    except KeyboardInterrupt:
        interrupted = True
    return Walked(walk, traj, step, margin, interrupted)
