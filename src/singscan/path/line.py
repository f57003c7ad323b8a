"""The joint path through a trajectory's waypoints and the points it is checked at.

Path as in :mod:`singscan.path.check`: waypoints ``q_0 … q_{K-1}`` joined by straight
joint-space segments, ``s ∈ [0, K-1]`` the path parameter, ``d(q, q') = max_k
|q_k - q'_k|`` in unit-free joint coordinates (rad; prismatic joints in units
of the length scale).  Segment ``i`` is checked at ``ceil(d_i / step) + 1``
evenly spaced points, served in blocks so that memory does not grow with the
path.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import overload

import numpy as np

from singscan.exceptions import OptionError

__all__ = [
    "BLOCK",
    "MAX_CHECKED_POINTS",
    "SEARCH_TOL",
    "Line",
    "checked_blocks",
    "checked_counts",
    "checked_parameters",
    "joint_distance",
]

#: The bracketing searches locate an event to within this distance in q (rad / m).
SEARCH_TOL = 1e-9
#: A checked path larger than this is refused (pick a larger --step): memory
#: does not grow with the path, but time does (≈ 10⁵ checked points/s).
MAX_CHECKED_POINTS = 100_000_000
#: Checked intervals evaluated, searched and reduced together (bounds memory).
BLOCK = 8192


def joint_distance(a: np.ndarray, b: np.ndarray, scale: np.ndarray | float = 1.0) -> float:
    """``max_k |a_k - b_k| / scale_k``: the largest single-joint move in unit-free
    joint coordinates (rad; prismatic moves in units of the length scale)."""
    d = np.abs(np.asarray(b, float) - np.asarray(a, float)) / scale
    return float(np.max(d)) if len(d) else 0.0


class Line:
    """The piecewise-linear joint path through the waypoints ``P`` (``(K, n)``).

    ``P[0]`` is waypoint ``offset`` of the trajectory, so that a window of a
    long trajectory works in the trajectory's own path parameter ``s``.
    """

    def __init__(self, P: np.ndarray, scale: np.ndarray, offset: int = 0) -> None:
        self.P = P
        self.K = P.shape[0]
        self.scale = scale
        self.offset = offset
        self.seg_len = (
            np.max(np.abs(np.diff(P, axis=0)) / scale, axis=1)
            if self.K > 1 and P.shape[1]
            else np.zeros(max(self.K - 1, 0))
        )

    @overload
    def local(self, s: float) -> int: ...

    @overload
    def local(self, s: np.ndarray) -> np.ndarray: ...

    def local(self, s: np.ndarray | float) -> np.ndarray | int:
        """Row of ``P`` where the segment holding ``s`` starts (the last one at the end)."""
        i = np.clip(np.floor(s).astype(int) - self.offset, 0, max(self.K - 2, 0))
        return int(i) if np.ndim(i) == 0 else i

    @overload
    def segment(self, s: float) -> int: ...

    @overload
    def segment(self, s: np.ndarray) -> np.ndarray: ...

    def segment(self, s: np.ndarray | float) -> np.ndarray | int:
        """Index of the segment holding ``s`` (the last one for ``s = K - 1``)."""
        return self.offset + self.local(s)

    def waypoint(self, k: int) -> np.ndarray:
        """Waypoint ``k`` of the trajectory (one of this line's)."""
        return self.P[k - self.offset]

    def q(self, s: float) -> np.ndarray:
        if self.K == 1:
            return self.P[0].copy()
        i = min(max(math.floor(s) - self.offset, 0), self.K - 2)
        t = s - (self.offset + i)
        if t == 1.0:  # the last waypoint itself, not a rounding of it
            return self.P[i + 1].copy()
        return self.P[i] + t * (self.P[i + 1] - self.P[i])

    def q_many(self, s: np.ndarray) -> np.ndarray:
        if self.K == 1:
            return np.repeat(self.P[:1], np.size(s), axis=0)
        i = self.local(s)
        t = s - (self.offset + i)
        Q = self.P[i] + t[:, None] * (self.P[i + 1] - self.P[i])
        end = t == 1.0  # the last waypoint itself, not a rounding of it
        Q[end] = self.P[i[end] + 1]
        return Q

    def xatol(self, s: float) -> float:
        """Search tolerance in ``s`` for :data:`SEARCH_TOL` in ``q`` near ``s``.

        Brent stops with a bracket of at most 4/3 of its tolerance around the
        minimum, hence the half.
        """
        return 0.5 * SEARCH_TOL / max(float(self.seg_len[self.local(s)]), SEARCH_TOL)


def checked_counts(line: Line, step: float) -> np.ndarray:
    """Intervals per segment, ``ceil(d_i / step)`` (at least one).

    Raises:
        OptionError: a path of more than :data:`MAX_CHECKED_POINTS` checked points.
    """
    # Counted in floats first: a tiny step (1e-300) overflows the division to inf,
    # which no integer holds (the cast wrapped it to a negative count, unchecked).
    with np.errstate(over="ignore"):
        counts = np.maximum(1.0, np.ceil(line.seg_len / step))
    total = float(counts.sum()) + 1
    if not total <= MAX_CHECKED_POINTS:
        many = f"{total:.3g}" if total < float("inf") else "more than 1e+308"
        raise OptionError(
            f"{{step}} {step:g} would check {many} points along the path "
            f"(more than {MAX_CHECKED_POINTS:.3g}); use a larger {{step}}",
            parameter="step",
        )
    return counts.astype(np.int64)


def checked_blocks(line: Line, step: float, size: int = BLOCK) -> Iterator[np.ndarray]:
    """Path parameters of the checked points, ``size`` intervals at a time.

    Each segment is cut into ``ceil(d_i / step)`` equal intervals (at least
    one), waypoints included.  Consecutive blocks share their boundary point
    (the last of one is the first of the next), so that every interval lies
    in exactly one block; a long segment is spread over several blocks.
    Memory is ``O(size)`` whatever the length of the path.

    Raises:
        OptionError: a path of more than :data:`MAX_CHECKED_POINTS` checked points.
    """
    counts = checked_counts(line, step)
    if counts.size == 0:
        yield np.full(1, float(line.offset))
        return
    # Checked point j (0 … N) is the end of interval j: segment i holds the
    # points cum[i] … cum[i+1], at s = i + (j - cum[i]) / counts[i].
    cum = np.concatenate([[0], np.cumsum(counts)])
    for lo in range(0, int(cum[-1]), size):
        j = np.arange(lo, min(lo + size, int(cum[-1])) + 1)
        i = np.minimum(np.searchsorted(cum, j, "right") - 1, counts.size - 1)
        yield (line.offset + i) + (j - cum[i]) / counts[i]


def checked_parameters(line: Line, step: float) -> np.ndarray:
    """All checked points' path parameters at once (``O(points)`` floats; the
    streaming check itself uses :func:`checked_blocks`).

    Args:
        line: the joint path.
        step: largest joint move between checked points (rad / length-scale units).

    Returns:
        The increasing parameters ``s`` in ``[0, K - 1]``, waypoints included.
    """
    return np.unique(np.concatenate(list(checked_blocks(line, step))))
