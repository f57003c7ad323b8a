"""The bracketing search of :func:`singscan.path.check_path`: the checked points of
a joint path, their measures, and where a dip between them is located.

Path and measure as in :mod:`singscan.path`: ``s`` is the path parameter,
``ρ = σ_min/σ_max`` (:func:`singscan.metrics.sigma_ratio`) of the unit-free
task Jacobian, ``d(q, q') = max_k |q_k - q'_k|`` in unit-free joint
coordinates (rad; prismatic joints in units of the length scale).

Search.  Between two checked points ρ can dip below both values (a
singularity crossed between them).  Wherever a dip may hide, it is located by
Brent root finding of ``det J`` when ``J`` is square and ``det J`` changes sign
on the interval, otherwise by bounded Brent minimisation of ρ (golden section
with parabolic steps), to :data:`SEARCH_TOL` in ``q``.  Searched intervals:

* every interval where ``det J`` changes sign;
* in each stretch of checked points below the event threshold
  ``max(near, 1/kappa)``: next to its lowest point and to every strict local
  minimum not already singular;
* next to the lowest checked point of the path (the worst point);
* between two checked points above the threshold, wherever Weyl's inequality
  ``|σ_i(A) - σ_i(B)| ≤ ‖A - B‖₂`` cannot rule a dip below it out: with ``J``
  linear between the points (true to first order in the step),
  ``σ_min ≥ (σ_min,j + σ_min,j+1 - ‖ΔJ‖₂)/2`` and
  ``σ_max ≤ (σ_max,j + σ_max,j+1 + ‖ΔJ‖₂)/2``.  Such an interval is halved (at
  most :data:`SCREEN_DEPTH` times) until the bound clears each piece; a piece
  whose midpoint is below the threshold is searched, and a piece still
  undecided at step/16 is accepted.

Gimbal lock is searched the same way on ``|det T|``: ``(det T)² = 1 - R_ab²``
for one entry ``R_ab`` of the rotation, so it changes by at most ``2θ`` between
points ``θ`` rad apart; flagged intervals are searched directly.  Rounding of
``R_ab`` near ±1 limits its location to about 1e-8 rad.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import overload

import numpy as np

from .analysis import Settings
from .euler import abs_det_T, euler_report
from .exceptions import OptionError
from .kernels import fast_measures, jacobians
from .metrics import sigma_ratio
from .robot import Robot

#: The bracketing searches locate an event to within this distance in q (rad / m).
SEARCH_TOL = 1e-9
#: A checked path larger than this is refused (pick a larger --step): memory
#: does not grow with the path, but time does (≈ 10⁵ checked points/s).
MAX_CHECKED_POINTS = 100_000_000
#: Checked intervals evaluated, searched and reduced together (bounds memory).
BLOCK = 8192
#: Halvings of an interval while Weyl's bound cannot clear it (down to step / 2⁴).
SCREEN_DEPTH = 4
#: Configurations evaluated together (bounds memory on long segments).
CHUNK = 2048


def joint_distance(a: np.ndarray, b: np.ndarray, scale: np.ndarray | float = 1.0) -> float:
    """``max_k |a_k - b_k| / scale_k``: the largest single-joint move in unit-free
    joint coordinates (rad; prismatic moves in units of the length scale)."""
    d = np.abs(np.asarray(b, float) - np.asarray(a, float)) / scale
    return float(np.max(d)) if len(d) else 0.0


class Line:
    """The piecewise-linear joint path through the waypoints ``P`` (``(K, n)``)."""

    def __init__(self, P: np.ndarray, scale: np.ndarray) -> None:
        self.P = P
        self.K = P.shape[0]
        self.scale = scale
        self.seg_len = (
            np.max(np.abs(np.diff(P, axis=0)) / scale, axis=1)
            if self.K > 1 and P.shape[1]
            else np.zeros(max(self.K - 1, 0))
        )

    @overload
    def segment(self, s: float) -> int: ...

    @overload
    def segment(self, s: np.ndarray) -> np.ndarray: ...

    def segment(self, s: np.ndarray | float) -> np.ndarray | int:
        """Index of the segment holding ``s`` (the last one for ``s = K - 1``)."""
        i = np.minimum(np.floor(s).astype(int), max(self.K - 2, 0))
        return int(i) if np.ndim(i) == 0 else i

    def q(self, s: float) -> np.ndarray:
        if self.K == 1:
            return self.P[0].copy()
        i = self.segment(s)
        return self.P[i] + (s - i) * (self.P[i + 1] - self.P[i])

    def q_many(self, s: np.ndarray) -> np.ndarray:
        if self.K == 1:
            return np.repeat(self.P[:1], np.size(s), axis=0)
        i = self.segment(s)
        return self.P[i] + (s - i)[:, None] * (self.P[i + 1] - self.P[i])

    def xatol(self, s: float) -> float:
        """Search tolerance in ``s`` for :data:`SEARCH_TOL` in ``q`` near ``s``.

        Brent stops with a bracket of at most 4/3 of its tolerance around the
        minimum, hence the half.
        """
        return 0.5 * SEARCH_TOL / max(float(self.seg_len[self.segment(s)]), SEARCH_TOL)


def checked_counts(line: Line, step: float) -> np.ndarray:
    """Intervals per segment, ``ceil(d_i / step)`` (at least one).

    Raises:
        OptionError: a path of more than :data:`MAX_CHECKED_POINTS` checked points.
    """
    counts = np.maximum(1, np.ceil(line.seg_len / step)).astype(np.int64)
    total = int(counts.sum()) + 1
    if total > MAX_CHECKED_POINTS:
        raise OptionError(
            f"--step {step:g} would check {total:.3g} points along the path "
            f"(more than {MAX_CHECKED_POINTS:.3g}); use a larger --step"
        )
    return counts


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
        yield np.zeros(1)
        return
    # Checked point j (0 … N) is the end of interval j: segment i holds the
    # points cum[i] … cum[i+1], at s = i + (j - cum[i]) / counts[i].
    cum = np.concatenate([[0], np.cumsum(counts)])
    for lo in range(0, int(cum[-1]), size):
        j = np.arange(lo, min(lo + size, int(cum[-1])) + 1)
        i = np.minimum(np.searchsorted(cum, j, "right") - 1, counts.size - 1)
        yield i + (j - cum[i]) / counts[i]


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


def _jacobians_and_rotations(
    robot: Robot, Q: np.ndarray, backend: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-free task Jacobians ``(N, m, n)`` and end-effector rotations ``(N, 3, 3)``.

    The dense checks need the Jacobians themselves (for ``‖ΔJ‖₂``), not only
    their singular values, so they take them from :mod:`singscan.kernels`.
    """
    J, R, _ = jacobians(robot, Q, backend=backend)
    return J, R


def _ratio(sv: np.ndarray, rg: int) -> np.ndarray:
    """σ_{r_g}/σ_1 along the last axis of sorted singular values (0 where σ_1 = 0)."""
    if rg == 0:
        return np.ones(sv.shape[:-1])
    return sigma_ratio(sv[..., rg - 1], sv[..., 0])


def _weyl_bound(smin: np.ndarray, smax: np.ndarray, dJ: np.ndarray) -> np.ndarray:
    """Lower bound of ρ between two points from their σ_min, σ_max and ``‖ΔJ‖₂``."""
    low = np.maximum(0.0, (smin[0] + smin[1] - dJ) / 2.0)
    high = (smax[0] + smax[1] + dJ) / 2.0
    return sigma_ratio(low, high)


@dataclass
class CheckedPoints:
    """Measures at the ``M`` checked points and on the ``M - 1`` intervals between them."""

    s: np.ndarray
    ratio: np.ndarray  # ρ = σ_min/σ_max
    singular: np.ndarray  # rank below the generic rank
    gimbal: np.ndarray  # |det T|
    ratio_lb: np.ndarray  # Weyl lower bound of ρ on each interval (first order)
    sign_change: np.ndarray  # det J changes sign on the interval (square J only)
    gimbal_lb2: np.ndarray  # lower bound of (det T)² on each interval
    length: np.ndarray  # joint distance spanned by each interval


def measure_checked(
    robot: Robot, line: Line, S: np.ndarray, rg: int, settings: Settings
) -> CheckedPoints:
    """Evaluate every checked point, in chunks of :data:`CHUNK` configurations."""
    M = S.size
    smin, smax, gim, det = np.empty(M), np.empty(M), np.empty(M), np.empty(M)
    rank = np.empty(M, dtype=int)
    dJ, theta = np.zeros(max(M - 1, 0)), np.zeros(max(M - 1, 0))
    square = robot.m == robot.n == rg
    prev = None
    for start in range(0, M, CHUNK):
        stop = min(M, start + CHUNK)
        J, R = _jacobians_and_rotations(robot, line.q_many(S[start:stop]), settings.backend)
        # σ_1 and σ_{r_g} through the Gram screen (the full SVD only where needed).
        smax[start:stop], smin[start:stop], _, rank[start:stop] = fast_measures(
            J, rg, settings.tol, backend=settings.backend
        )
        if square:
            det[start:stop] = np.linalg.det(J)
        gim[start:stop] = abs_det_T(settings.euler, R)
        # Differences with the previous point, across the chunk boundary too.
        if prev is not None:
            J, R = np.concatenate([prev[0][None], J]), np.concatenate([prev[1][None], R])
        first = start - 1 if prev is not None else start
        if J.shape[0] > 1:
            dJ[first : stop - 1] = np.linalg.norm(J[1:] - J[:-1], ord=2, axis=(1, 2))
            cos = (np.einsum("kij,kij->k", R[:-1], R[1:]) - 1.0) / 2.0
            theta[first : stop - 1] = np.arccos(np.clip(cos, -1.0, 1.0))
        prev = (J[-1], R[-1])
    ratio = sigma_ratio(smin, smax) if rg > 0 else np.ones(M)
    g2 = gim * gim
    seg = line.segment(S[:-1]) if M > 1 else np.zeros(0, int)
    return CheckedPoints(
        s=S,
        ratio=ratio,
        singular=rank < rg,
        gimbal=gim,
        ratio_lb=_weyl_bound(np.stack([smin[:-1], smin[1:]]), np.stack([smax[:-1], smax[1:]]), dJ),
        sign_change=(det[:-1] * det[1:] < 0) if square else np.zeros(max(M - 1, 0), bool),
        # (det T)² = 1 - R_ab² and |ΔR_ab| ≤ θ, so (det T)² moves by at most 2θ.
        gimbal_lb2=(g2[:-1] + g2[1:] - 2.0 * theta) / 2.0,
        length=np.diff(S) * line.seg_len[seg] if M > 1 else np.zeros(0),
    )


def _run_targets(values: np.ndarray, threshold: float, settled: float) -> set[int]:
    """Intervals to search inside stretches of checked points below ``threshold``.

    The event of a stretch is its lowest point, so only the intervals next to
    a sampled local minimum can hold it: the stretch's lowest point, and every
    strict local minimum not yet below ``settled`` (below it the kind of the
    event is known already; the strictness excludes rounding noise on flat
    stretches).
    """
    below = values < threshold
    out: set[int] = set()
    M = values.size
    # Stretches of consecutive checked points below the threshold.
    edges = np.flatnonzero(np.diff(np.concatenate([[0], below.astype(int), [0]])))
    for start, stop in zip(edges[::2], edges[1::2]):
        k = start + int(np.argmin(values[start:stop]))
        out |= {k - 1, k}
        for k in range(start, stop):
            v = values[k]
            others = np.delete(values[max(k - 1, 0) : k + 2], min(k, 1))
            if v >= settled and others.size and v < (1 - 1e-6) * others.min():
                out |= {k - 1, k}
    return {j for j in out if 0 <= j < M - 1}


def _weyl_screen(
    robot: Robot,
    line: Line,
    rg: int,
    threshold: float,
    lo: np.ndarray,
    hi: np.ndarray,
    backend: str | None = None,
) -> list[tuple[float, float]]:
    """Pieces of the intervals ``[lo, hi]`` (path parameter) that hold a dip of ρ below
    ``threshold``, by bisection under Weyl's bound, one level at a time for all.

    A piece is cleared when the bound proves ρ ≥ threshold on it; a piece whose
    midpoint is below the threshold holds a dip and is returned for the search;
    a piece still undecided after :data:`SCREEN_DEPTH` halvings is accepted (any
    dip left in it is shallower than the bound's resolution there).
    """

    def measure(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        J, _ = _jacobians_and_rotations(robot, line.q_many(s), backend)
        return J, np.linalg.svd(J, compute_uv=False)

    if lo.size == 0:
        return []
    (Jlo, slo), (Jhi, shi) = measure(lo), measure(hi)
    found: list[tuple[float, float]] = []
    for depth in range(SCREEN_DEPTH + 1):
        a = np.linalg.norm(Jhi - Jlo, ord=2, axis=(1, 2))
        keep = (
            _weyl_bound(
                np.stack([slo[:, rg - 1], shi[:, rg - 1]]), np.stack([slo[:, 0], shi[:, 0]]), a
            )
            < threshold
        )
        lo, hi, Jlo, Jhi, slo, shi = (x[keep] for x in (lo, hi, Jlo, Jhi, slo, shi))
        if lo.size == 0 or depth == SCREEN_DEPTH:
            break
        mid = (lo + hi) / 2.0
        Jm, sm = measure(mid)
        dip = _ratio(sm, rg) < threshold
        found += list(zip(lo[dip].tolist(), hi[dip].tolist()))
        go = ~dip
        lo, hi, mid, Jlo, Jhi, Jm, slo, shi, sm = (
            x[go] for x in (lo, hi, mid, Jlo, Jhi, Jm, slo, shi, sm)
        )
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        Jlo, Jhi = np.concatenate([Jlo, Jm]), np.concatenate([Jm, Jhi])
        slo, shi = np.concatenate([slo, sm]), np.concatenate([sm, shi])
    return found


def _bracket(
    f: Callable[[float], float],
    lo: float,
    hi: float,
    xatol: float,
    root: Callable[[float], float] | None = None,
) -> tuple[float, float]:
    """Lowest ``(s, f(s))`` on ``[lo, hi]``: a root of ``root`` if it changes sign
    there, else the bounded Brent minimum.  Works in a coordinate centred on the
    interval so that the relative part of scipy's tolerance stays negligible."""
    # Imported here: scipy.optimize takes longer to import than the CLI to start.
    from scipy.optimize import brentq, minimize_scalar

    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    u = None
    if root is not None:
        try:
            u = brentq(lambda x: root(mid + x), -half, half, xtol=xatol)
        except ValueError:  # no sign change after all (rounding at the ends)
            u = None
    if u is None:
        u = minimize_scalar(
            lambda x: f(mid + x), bounds=(-half, half), method="bounded", options={"xatol": xatol}
        ).x
    s = float(mid + u)
    return s, f(s)


def dips(
    S: np.ndarray, values: np.ndarray, threshold: float, refined: list[tuple[float, float]]
) -> list[tuple[float, float]]:
    """Lowest point ``(s, value)`` of each stretch below ``threshold``.

    Candidates are the checked points and searched minima below the threshold;
    two consecutive candidates are in the same dip unless a checked point
    between them is at or above the threshold.
    """
    cands = [(float(S[j]), float(values[j])) for j in np.flatnonzero(values < threshold)]
    cands += [(s, v) for s, v in refined if v < threshold]
    cands.sort()
    dips: list[tuple[float, float]] = []
    prev_s = None
    for s, v in cands:
        if prev_s is not None:
            between = values[np.searchsorted(S, prev_s, "right") : np.searchsorted(S, s, "left")]
            if between.size == 0 or between.max() < threshold:
                if v < dips[-1][1]:
                    dips[-1] = (s, v)
                prev_s = s
                continue
        dips.append((s, v))
        prev_s = s
    return dips


def search_ratio(
    robot: Robot,
    line: Line,
    smp: CheckedPoints,
    rg: int,
    threshold: float,
    tol: float,
    backend: str | None = None,
) -> list[tuple[float, float]]:
    """Minima ``(s, ρ)`` of ρ between checked points wherever a dip may hide."""
    if rg == 0 or smp.s.size < 2:
        return []
    S, ratio = smp.s, smp.ratio

    def ratio_at(s: float) -> float:
        return float(_ratio(np.linalg.svd(robot.jacobian(line.q(s)), compute_uv=False), rg))

    def det_at(s: float) -> float:
        return float(np.linalg.det(robot.jacobian(line.q(s))))

    searchable = smp.length > 0
    direct = set(np.flatnonzero(smp.sign_change).tolist())
    direct |= _run_targets(ratio, threshold, tol)
    jmin = int(np.argmin(ratio))  # the worst point is searched for in any case
    direct |= {j for j in (jmin - 1, jmin) if 0 <= j < S.size - 1}
    found = [
        _bracket(ratio_at, S[j], S[j + 1], line.xatol(S[j]), det_at if smp.sign_change[j] else None)
        for j in sorted(direct)
        if searchable[j]
    ]
    # Between two checked points above the threshold: only where Weyl cannot rule a dip out.
    outside = (
        (ratio[:-1] >= threshold)
        & (ratio[1:] >= threshold)
        & searchable
        & (smp.ratio_lb < threshold)
    )
    flagged = np.array([j for j in np.flatnonzero(outside) if j not in direct], dtype=int)
    for lo, hi in _weyl_screen(robot, line, rg, threshold, S[flagged], S[flagged + 1], backend):
        found.append(_bracket(ratio_at, lo, hi, line.xatol(lo)))
    return found


def search_gimbal(
    robot: Robot, line: Line, smp: CheckedPoints, settings: Settings
) -> list[tuple[float, float]]:
    """Minima ``(s, |det T|)`` between checked points wherever gimbal lock may hide."""
    if smp.s.size < 2:
        return []
    S, gim, gtol = smp.s, smp.gimbal, settings.gimbal_tol

    def gimbal_at(s: float) -> float:
        R = robot.placement(line.q(s)).rotation
        return abs(euler_report(R, settings.euler, gtol).det_T)

    targets = _run_targets(gim, gtol, gtol)
    targets |= set(
        np.flatnonzero((gim[:-1] >= gtol) & (gim[1:] >= gtol) & (smp.gimbal_lb2 < gtol**2)).tolist()
    )
    return [
        _bracket(gimbal_at, S[j], S[j + 1], line.xatol(S[j]))
        for j in sorted(targets)
        if smp.length[j] > 0
    ]


def ill_conditioned_length(smp: CheckedPoints, kappa: float) -> float:
    """Length of path between the checked points with κ > kappa, ρ linear between
    them (rad / length-scale units, as :attr:`CheckedPoints.length`)."""
    if smp.length.size == 0:
        return 0.0
    c = 1.0 / kappa
    lo = np.minimum(smp.ratio[:-1], smp.ratio[1:])
    hi = np.maximum(smp.ratio[:-1], smp.ratio[1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        part = np.where(
            hi < c, 1.0, np.where(lo >= c, 0.0, (c - lo) / np.where(hi > lo, hi - lo, 1.0))
        )
    return float(np.sum(part * smp.length))
