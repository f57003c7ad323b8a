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
Jacobian (:mod:`singscan.metrics`): 0 at a singularity, 1 when isotropic.

* singular: ``rank J < r_g`` (``ρ ≤ tol``), exactly as ``singscan check``;
* near-singular: ``ρ < near``, with ``near`` = ``--margin`` when given, else
  :data:`NEAR_SINGULAR` = 1e-3 (``κ > 1000``);
* ill-conditioned: ``κ > kappa`` (``ρ < 1/kappa``, default 0.01);
* gimbal lock: ``|det T| < gimbal_tol`` for the Euler convention.

Search.  Wherever a dip may hide between checked points, it is located to
:data:`SEARCH_TOL` in ``q`` (see :mod:`singscan.path_search`).

Events.  A *dip* is a stretch of path below the threshold; candidates (checked
points and searched minima below it) not separated by a checked point at or
above it belong to one dip, and its lowest point is the event.  Each event is
analysed with :func:`singscan.analysis.analyze` (the one definition of rank and
classification), and its kind is the most severe that applies: singular,
near-singular, ill-conditioned; gimbal-lock events come from the |det T| search.

Fraction.  ``ill_conditioned_fraction`` is the length of path where
``κ > kappa`` (ρ interpolated linearly between checked points) over the path
length (the fraction of ill-conditioned waypoints for a path of zero length).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from .analysis import Settings, analyze, generic_rank
from .defaults import DEFAULT_STEP, NEAR_SINGULAR
from .exceptions import OptionError, TrajectoryError
from .path_events import Dips
from .path_result import (
    EVENT_KINDS,
    SUMMARY_KINDS,
    PathPoint,
    PathResult,
    ratio_of,
    waypoint_json,
)
from .path_search import (
    SEARCH_TOL,
    Line,
    checked_blocks,
    ill_conditioned_length,
    joint_distance,
    measure_checked,
    search_gimbal,
    search_ratio,
)
from .robot import Robot
from .trajectory import Trajectory

__all__ = [
    "DEFAULT_STEP",
    "EVENT_KINDS",
    "NEAR_SINGULAR",
    "SEARCH_TOL",
    "PathPoint",
    "PathResult",
    "SUMMARY_KINDS",
    "check_path",
    "joint_distance",
    "ratio_of",
    "validate_margin",
    "validate_step",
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
        raise OptionError(f"--step must be a positive number (rad), got {step!r}")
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
            f"--margin must be a number between 0 and 1 (a bound on σ_min/σ_max), got {margin!r}"
        )
    return float(margin)


def _as_trajectory(robot: Robot, points: Any, times: Sequence[float] | None) -> Trajectory:
    if isinstance(points, Trajectory):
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
) -> PathResult:
    """Check a trajectory: every waypoint and the straight segments between them.

    See the module docstring for the definitions (ρ = σ_min/σ_max, events, search).

    Args:
        robot: the robot.
        points: a :class:`~singscan.trajectory.Trajectory` or a ``(K, n)`` array
            of waypoints in robot joint order (rad revolute, length unit prismatic).
        settings: rank tolerance, κ threshold, Euler convention, gimbal tolerance.
        step: largest unit-free joint move between checked points (rad; prismatic
            moves in units of the length scale), > 0.
        margin: bound on σ_min/σ_max in (0, 1), also the near-singular threshold;
            ``None`` for :data:`NEAR_SINGULAR`.
        times: one time stamp per waypoint (s), when ``points`` is an array.

    Returns:
        The :class:`PathResult`: analysed waypoints, events, worst point,
        ill-conditioned fraction of the path length.

    Raises:
        OptionError: ``step`` or ``margin`` out of range, or a step that would
            check more than :data:`~singscan.path_search.MAX_CHECKED_POINTS` points.
        TrajectoryError: ``points`` or ``times`` of the wrong shape or not finite.
    """
    settings = settings or Settings()
    step = validate_step(step)
    margin = validate_margin(margin)
    traj = _as_trajectory(robot, points, times)
    line = Line(traj.points, robot.joint_scale)
    near = margin if margin is not None else NEAR_SINGULAR
    threshold = max(near, 1.0 / settings.kappa)
    rg = generic_rank(robot, settings.tol)

    def point(s: float, kind: str | None = None) -> PathPoint:
        k = int(round(s))
        if joint_distance(line.q(s), line.P[k], line.scale) <= 10 * SEARCH_TOL:
            s = float(k)  # a waypoint the search could only approach
        a = analyze(robot, line.q(s), settings)
        if float(s).is_integer():
            time = float(traj.times[k]) if traj.times is not None else None
            return PathPoint(s, None, None, k, time, a, kind)
        i = line.segment(s)
        t = s - i
        time = None
        if traj.times is not None:
            time = float(traj.times[i] + t * (traj.times[i + 1] - traj.times[i]))
        return PathPoint(s, i, t, None, time, a, kind)

    def ratio_event(s: float) -> PathPoint | None:
        p = point(s)
        a = p.analysis
        kind = (
            "singular"
            if a.singular
            else "near-singular"
            if p.ratio < near
            else "ill-conditioned"
            if a.ill_conditioned
            else None
        )
        return replace(p, kind=kind) if kind else None

    def gimbal_event(s: float) -> PathPoint | None:
        p = point(s)
        return replace(p, kind="gimbal-lock") if p.analysis.euler.gimbal_lock else None

    # Blocks of checked points, reduced as they are measured: dips that reach
    # a block's end stay open until the next block says whether they go on.
    events: list[PathPoint] = []
    streams = (
        Dips(threshold, ratio_event, events),
        Dips(settings.gimbal_tol, gimbal_event, events),
    )
    lowest = (math.inf, 0.0)
    counts = dict.fromkeys(EVENT_KINDS, 0)
    checked = 0
    ill_length = total_length = 0.0
    for block, S in enumerate(checked_blocks(line, step)):
        smp = measure_checked(robot, line, S, rg, settings)
        fresh = slice(0 if block == 0 else 1, None)  # the shared first point counted once
        checked += S[fresh].size
        total_length += float(smp.length.sum())
        ill_length += ill_conditioned_length(smp, settings.kappa)
        wp = np.zeros(S.size, bool)
        wp[fresh] = S[fresh] == np.round(S[fresh])
        counts["singular"] += int(np.sum(wp & smp.singular))
        counts["near-singular"] += int(np.sum(wp & ~smp.singular & (smp.ratio < near)))
        counts["ill-conditioned"] += int(np.sum(wp & (smp.ratio < 1.0 / settings.kappa)))
        counts["gimbal-lock"] += int(np.sum(wp & (smp.gimbal < settings.gimbal_tol)))
        refined = search_ratio(robot, line, smp, rg, threshold, settings.tol, settings.backend)
        jmin = int(np.argmin(smp.ratio))
        lowest = min([lowest, (float(smp.ratio[jmin]), float(S[jmin]))])
        lowest = min([lowest] + [(v, s) for s, v in refined])
        streams[0].add(S, smp.ratio, refined)
        streams[1].add(S, smp.gimbal, search_gimbal(robot, line, smp, settings))
    for stream in streams:
        stream.close()
    events.sort(key=lambda e: (e.s, EVENT_KINDS.index(str(e.kind))))
    worst = min([point(lowest[1]), *(replace(e, kind=None) for e in events)], key=lambda p: p.ratio)
    if total_length > 0:
        fraction = ill_length / total_length
    else:  # every waypoint is the same configuration
        fraction = 1.0 if analyze(robot, traj.points[0], settings).ill_conditioned else 0.0

    return PathResult(
        robot=robot,
        trajectory=traj,
        settings=settings,
        step=step,
        margin=margin,
        near=near,
        generic_rank=rg,
        events=events,
        worst=worst,
        ill_conditioned_fraction=fraction,
        length=total_length,
        checked_points=checked,
        waypoint_counts=counts,
    )
