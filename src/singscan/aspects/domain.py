"""The joint domain of an aspect count: circles and intervals, in unit-free coordinates.

A revolute joint whose range covers a full turn (``hi - lo ≥ 2π``) is a circle:
its ends meet, and the distance between two values is the shorter way round.
Any other joint is an interval, and a straight segment between two points of
the box stays in it (the box is convex).  Coordinates are the unit-free
``x = q / joint_scale`` of :mod:`singscan.model.robot`, in which the certified radii
of :mod:`singscan.clearance.radius` are measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from singscan.model.robot import Robot

#: A range this close below a full turn still counts as one (limits written to 16 digits).
FULL_TURN_SLACK = 1e-9


@dataclass(frozen=True)
class Domain:
    """The joint domain of one robot, in unit-free coordinates ``x = q / joint_scale``.

    Attributes:
        lower: ``(n,)`` lower bounds of ``x``.
        upper: ``(n,)`` upper bounds (``lower + period`` on a circle).
        circle: ``(n,)`` whether each joint is a full-turn revolute joint.
        scale: ``(n,)`` the joint scale (``q = x * scale``).
    """

    lower: np.ndarray
    upper: np.ndarray
    circle: np.ndarray
    scale: np.ndarray

    @property
    def n(self) -> int:
        """The number of moving joints."""
        return int(self.lower.shape[0])

    @property
    def period(self) -> np.ndarray:
        """``(n,)`` the period of each circle joint (2π / scale), ``inf`` on intervals."""
        return np.where(self.circle, self.upper - self.lower, np.inf)

    def delta(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """``b - a``, the shorter way round on circle joints (broadcasts over rows)."""
        d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
        per = np.where(self.circle, self.upper - self.lower, 1.0)
        wrapped = d - per * np.round(d / per)
        return np.where(self.circle, wrapped, d)

    def to_q(self, x: np.ndarray) -> np.ndarray:
        """Joint values (rad / m) of unit-free points (circle joints wrapped into range)."""
        x = np.asarray(x, dtype=float)
        per = np.where(self.circle, self.upper - self.lower, 1.0)
        folded = self.lower + np.mod(x - self.lower, per)
        return np.where(self.circle, folded, x) * self.scale

    def to_x(self, q: np.ndarray) -> np.ndarray:
        """Unit-free points of joint values, circle joints wrapped into range."""
        return self.to_q(np.asarray(q, dtype=float) / self.scale) / self.scale

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``(count, n)`` unit-free points drawn uniformly in the domain."""
        return self.lower + (self.upper - self.lower) * rng.random((count, self.n))

    def inside(self, x: np.ndarray) -> np.ndarray:
        """Whether each row lies within the limits (always on circle joints)."""
        x = np.atleast_2d(x)
        ok = (x >= self.lower - 1e-12) & (x <= self.upper + 1e-12)
        return np.all(ok | self.circle, axis=1)

    def volume(self) -> float:
        """The volume of the domain in unit-free coordinates."""
        return float(np.prod(self.upper - self.lower))

    def describe(self) -> list[str]:
        """One word per joint: ``circle`` or ``interval``."""
        return ["circle" if c else "interval" for c in self.circle]


def joint_domain(robot: Robot) -> Domain:
    """The domain of ``robot``'s moving joints: circles for full-turn revolute joints.

    Args:
        robot: the robot.

    Returns:
        Its :class:`Domain`.
    """
    lo = robot.limits[:, 0] / robot.joint_scale
    hi = robot.limits[:, 1] / robot.joint_scale
    span = robot.limits[:, 1] - robot.limits[:, 0]
    circle = ~np.asarray(robot.prismatic, dtype=bool) & (span >= 2 * math.pi - FULL_TURN_SLACK)
    upper = np.where(circle, lo + 2 * math.pi / robot.joint_scale, hi)
    return Domain(lo.astype(float), upper.astype(float), circle, robot.joint_scale.astype(float))
