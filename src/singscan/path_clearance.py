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
from .radius import radii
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

    Args:
        robot: the robot.
        points: ``(K, n)`` waypoints (rad / m).
        s: increasing path parameters of the checked points in ``[0, K-1]``
            (waypoint ``i`` at ``s = i``), such as ``PathResult.samples["s"]``.
        settings: tolerances.
        margin: required clearance (unit-free, rad), or ``None``.
        search: search for the nearest singularity from the lowest point.

    Returns:
        The :class:`PathClearance`.

    Raises:
        OptionError: ``margin`` is not a positive number.
    """
    settings = settings or Settings()
    if margin is not None and not (
        isinstance(margin, (int, float)) and math.isfinite(margin) and margin > 0
    ):
        raise OptionError(f"margin must be a positive number (rad), got {margin!r}")
    P = np.atleast_2d(np.asarray(points, dtype=float))
    K = P.shape[0]
    rg = generic_rank(robot, settings.tol)

    def at(params: np.ndarray) -> np.ndarray:
        if K == 1:
            return np.repeat(P, params.size, axis=0)
        i = np.minimum(np.floor(params).astype(int), K - 2)
        return P[i] + (params - i)[:, None] * (P[i + 1] - P[i])

    def radius(params: np.ndarray) -> np.ndarray:
        out = np.empty(params.size)
        for a in range(0, params.size, 2048):
            out[a : a + 2048] = radii(robot, at(params[a : a + 2048]), settings.tol, rg)
        return out

    S = np.asarray(s, dtype=float)
    R = radius(S)
    k = int(np.argmin(R))
    best, best_s = float(R[k]), float(S[k])
    lo, hi, rlo, rhi = S[:-1], S[1:], R[:-1], R[1:]
    bound = best
    for depth in range(PATH_DEPTH + 1):
        d = np.linalg.norm((at(hi) - at(lo)) / robot.joint_scale, axis=1)
        lb = np.maximum(0.0, (rlo + rhi - d) / 2)
        keep = lb < best
        lo, hi, rlo, rhi, lb = lo[keep], hi[keep], rlo[keep], rhi[keep], lb[keep]
        if lo.size == 0:
            break
        if depth == PATH_DEPTH:
            j = int(np.argmin(lb))
            bound = float(lb[j])
            best_s = float(lo[j] if rlo[j] <= rhi[j] else hi[j])
            break
        mid = (lo + hi) / 2
        rm = radius(mid)
        j = int(np.argmin(rm))
        if rm[j] < best:
            best, best_s = float(rm[j]), float(mid[j])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        rlo, rhi = np.concatenate([rlo, rm]), np.concatenate([rm, rhi])
    q = at(np.array([best_s]))[0]
    nearest = nearest_singularity(robot, q, settings) if search else None
    seg = min(int(math.floor(best_s)), K - 2) if K > 1 else None
    t = best_s - seg if seg is not None else None
    return PathClearance(min(best, bound), best_s, seg, t, q, nearest, search, margin)
