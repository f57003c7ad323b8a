"""Certified clearance of a joint path: how close it comes to a singularity, at worst.

The certified radius ``r(q)`` of :mod:`singscan.radius` is 1-Lipschitz in the
unit-free joint coordinates, so on the straight segment between two checked
points at distance ``d`` it stays above ``(r_1 + r_2 - d)/2``.  The intervals
whose bound is below the lowest checked radius are halved :data:`PATH_DEPTH`
times; the lowest bound left is a lower bound of ``r`` over the whole path: no
singular configuration is closer to any point of it.  From the lowest point,
the nearest singularity found (:mod:`singscan.distance`) says how far the
path actually is from one there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import Settings, generic_rank
from .distance import Nearest, angle_text, in_degrees, nearest_singularity
from .exceptions import OptionError
from .local_radius import local_radii
from .path_line import Line
from .path_measures import CHUNK
from .robot import Robot

#: Halvings of the intervals between checked points that may hold the lowest clearance.
PATH_DEPTH = 6


@dataclass(frozen=True)
class PathClearance:
    """Certified clearance of a whole joint path (waypoints and the segments between).

    Attributes:
        radius: a lower bound of the certified radius over every point of the path
            (unit-free, rad): no singular configuration is closer to the path.
        s: path parameter where the bound is lowest; q: the configuration there.
        nearest: the nearest singularity found from ``q`` (or ``None``).
        margin: the required clearance (unit-free, rad) or ``None``.
    """

    radius: float
    s: float
    segment: int | None
    t: float | None
    q: np.ndarray
    nearest: Nearest | None
    searched: bool
    margin: float | None

    @property
    def below_margin(self) -> bool:
        """The path is not certified to keep ``margin`` away from every singularity."""
        return self.margin is not None and self.radius < self.margin

    def to_json(self, robot: Robot) -> dict[str, Any]:
        """The ``clearance`` object of ``singscan path --json``."""
        deg = in_degrees(robot)
        return {
            "certified_radius": self.radius,
            "certified_radius_deg": math.degrees(self.radius) if deg else None,
            "s": self.s,
            "segment": self.segment,
            "t": self.t,
            "q": self.q.tolist(),
            "searched": self.searched,
            "nearest": None if self.nearest is None else self.nearest.to_json(robot),
            "margin": self.margin,
            "margin_deg": math.degrees(self.margin) if self.margin is not None else None,
            "below_margin": self.below_margin,
        }

    def describe(self, robot: Robot) -> str:
        """One line for the ``path`` panel."""
        where = f" (segment {self.segment}, t = {self.t:.3f})" if self.segment is not None else ""
        if self.radius == 0.0:
            return f"the path reaches a singular configuration{where}"
        if not math.isfinite(self.radius):
            return "no singularity at any distance (certified: the singular values never change)"
        text = f"no singularity within {angle_text(robot, self.radius)} of the path (certified)"
        if self.segment is not None:
            text += f", lowest on segment {self.segment} at t = {self.t:.3f}"
        near = self.nearest
        if near is not None:
            text += (
                f"; nearest found {angle_text(robot, near.distance)} from there "
                f"({near.family}, {near.classification})"
            )
        return text


class ClearanceScan:
    """The certified clearance of a path, computed block by block of checked points.

    Each block's intervals are halved (:data:`PATH_DEPTH` times) against the
    lowest radius found so far on the whole path; a block whose survivors
    still have a lower bound keeps it.  The result is the lowest of those
    bounds and of the radii found, so memory does not grow with the path and
    a path of one block gets exactly the whole-path bound.
    """

    def __init__(self, robot: Robot, settings: Settings, margin: float | None) -> None:
        if margin is not None and not (
            isinstance(margin, (int, float)) and math.isfinite(margin) and margin > 0
        ):
            raise OptionError(f"margin must be a positive number (rad), got {margin!r}")
        self.robot, self.settings, self.margin = robot, settings, margin
        self.rg = generic_rank(robot, settings.tol)
        self.best = (math.inf, 0.0, np.zeros(robot.n))  # lowest radius found: (r, s, q)
        self.bound: tuple[float, float, np.ndarray] | None = None  # lowest bound left

    def _radius(self, line: Line, params: np.ndarray) -> np.ndarray:
        out = np.empty(params.size)
        for a in range(0, params.size, CHUNK):
            Q = line.q_many(params[a : a + CHUNK])
            out[a : a + CHUNK] = local_radii(self.robot, Q, self.settings.tol, self.rg)
        return out

    def advance(
        self, line: Line, S: np.ndarray
    ) -> tuple[tuple[float, float, np.ndarray], tuple[float, float, np.ndarray] | None]:
        """The state after the checked points ``S`` (increasing path parameters on
        ``line``), without taking it (:meth:`commit` does; :meth:`add` does both)."""
        best, bound = self.best, self.bound

        def found(r: float, s: float) -> None:
            nonlocal best
            if r < best[0]:
                best = (r, s, line.q(s))

        S = np.asarray(S, dtype=float)
        R = self._radius(line, S)
        k = int(np.argmin(R))
        found(float(R[k]), float(S[k]))
        lo, hi, rlo, rhi = S[:-1], S[1:], R[:-1], R[1:]
        scale = self.robot.joint_scale
        for depth in range(PATH_DEPTH + 1):
            d = np.linalg.norm((line.q_many(hi) - line.q_many(lo)) / scale, axis=1)
            lb = np.maximum(0.0, (rlo + rhi - d) / 2)
            keep = lb < best[0]
            lo, hi, rlo, rhi, lb = lo[keep], hi[keep], rlo[keep], rhi[keep], lb[keep]
            if lo.size == 0:
                break
            if depth == PATH_DEPTH:
                j = int(np.argmin(lb))
                if bound is None or lb[j] < bound[0]:
                    at = float(lo[j] if rlo[j] <= rhi[j] else hi[j])
                    bound = (float(lb[j]), at, line.q(at))
                break
            mid = (lo + hi) / 2
            rm = self._radius(line, mid)
            j = int(np.argmin(rm))
            found(float(rm[j]), float(mid[j]))
            lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
            rlo, rhi = np.concatenate([rlo, rm]), np.concatenate([rm, rhi])
        return best, bound

    def commit(
        self,
        state: tuple[tuple[float, float, np.ndarray], tuple[float, float, np.ndarray] | None],
    ) -> None:
        """Take a state :meth:`advance` returned."""
        self.best, self.bound = state

    def add(self, line: Line, S: np.ndarray) -> None:
        """Take the checked points ``S`` (increasing path parameters on ``line``)."""
        self.commit(self.advance(line, S))

    def result(self, waypoints: int, search: bool = True) -> PathClearance:
        """The clearance of the path taken so far, of ``waypoints`` waypoints.

        Args:
            waypoints: the number of waypoints of the path (for segment and t).
            search: search for the nearest singularity from the lowest point.
        """
        low = self.best
        if self.bound is not None and self.bound[0] < low[0]:
            low = self.bound
        radius, best_s, q = low
        nearest = nearest_singularity(self.robot, q, self.settings) if search else None
        seg = min(int(math.floor(best_s)), waypoints - 2) if waypoints > 1 else None
        t = best_s - seg if seg is not None else None
        return PathClearance(radius, best_s, seg, t, q, nearest, search, self.margin)


def path_clearance(
    robot: Robot,
    points: np.ndarray,
    s: np.ndarray,
    settings: Settings | None = None,
    margin: float | None = None,
    search: bool = True,
) -> PathClearance:
    """Certified clearance along the straight joint segments through ``points``.

    ``r`` is 1-Lipschitz in ``x``, so between checked points ``j, j+1`` at
    distance ``d`` it stays above ``(r_j + r_{j+1} - d)/2``; intervals whose bound
    is below the lowest checked radius are halved :data:`PATH_DEPTH` times.
    (:func:`singscan.path.check_path` with ``clearance=True`` computes the same
    block by block, on a trajectory of any length.)

    Args:
        robot: the robot.
        points: ``(K, n)`` waypoints (rad / m).
        s: increasing path parameters of the checked points in ``[0, K-1]``
            (waypoint ``i`` at ``s = i``), such as
            :func:`singscan.path_search.checked_parameters` gives.
        settings: tolerances.
        margin: required clearance (unit-free, rad), or ``None``.
        search: search for the nearest singularity from the lowest point.

    Returns:
        The :class:`PathClearance`.

    Raises:
        OptionError: ``margin`` is not a positive number.
    """
    scan = ClearanceScan(robot, settings or Settings(), margin)
    P = np.atleast_2d(np.asarray(points, dtype=float))
    scan.add(Line(P, robot.joint_scale), np.asarray(s, dtype=float))
    return scan.result(P.shape[0], search)
