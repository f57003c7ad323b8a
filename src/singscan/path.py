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
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .analysis import Analysis, Settings, analyze, finite, generic_rank
from .euler import abs_det_T, euler_report
from .exceptions import OptionError, TrajectoryError
from .kernels import fast_measures, jacobians
from .robot import Robot
from .trajectory import Trajectory

#: Largest joint move between two checked points (rad, or m for prismatic joints).
DEFAULT_STEP = 0.01
#: σ_min/σ_max below this is near-singular when no --margin is given (κ > 1000).
NEAR_SINGULAR = 1e-3
#: The bracketing searches locate an event to within this distance in q (rad / m).
SEARCH_TOL = 1e-9
#: A checked path larger than this is refused (pick a larger --step).
MAX_CHECKED_POINTS = 1_000_000
#: Halvings of an interval while Weyl's bound cannot clear it (down to step / 2⁴).
SCREEN_DEPTH = 4
#: Configurations evaluated together (bounds memory on long segments).
CHUNK = 2048
KINDS = ("singular", "near-singular", "ill-conditioned", "gimbal-lock")


def joint_distance(a: np.ndarray, b: np.ndarray, scale: np.ndarray | float = 1.0) -> float:
    """``max_k |a_k - b_k| / scale_k``: the largest single-joint move in unit-free
    joint coordinates (rad; prismatic moves in units of the length scale)."""
    d = np.abs(np.asarray(b, float) - np.asarray(a, float)) / scale
    return float(np.max(d)) if len(d) else 0.0


def check_step(step: float) -> float:
    """``step`` if it is a positive finite number, else :class:`OptionError`."""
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


def check_margin(margin: float | None) -> float | None:
    """``margin`` if it is ``None`` or a number in (0, 1), else :class:`OptionError`."""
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


def ratio_of(a: Analysis) -> float:
    """``σ_min / σ_max`` of an analysis (0 when σ_max = 0)."""
    top = float(a.singular_values[0]) if a.singular_values.size else 0.0
    return a.sigma_min / top if top > 0 else 0.0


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
        }

    def location_json(self) -> dict[str, Any]:
        return {
            "s": self.s,
            "segment": self.segment,
            "t": self.t,
            "waypoint": self.waypoint,
            "time": self.time,
        }


@dataclass
class PathResult:
    """Everything ``singscan path`` reports about a trajectory."""

    robot: Robot
    trajectory: Trajectory
    settings: Settings
    step: float
    margin: float | None
    near: float
    generic_rank: int
    waypoints: list[PathPoint]
    events: list[PathPoint]
    worst: PathPoint
    ill_conditioned_fraction: float
    length: float
    checked_points: int
    samples: dict[str, np.ndarray] = field(repr=False, default_factory=dict)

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
        met = {f for p in (*self.waypoints, *self.events, self.worst) for f in p.analysis.flags}
        return [f for f in ("singular", "ill-conditioned", "gimbal-lock") if f in met]

    def to_json(self) -> dict[str, Any]:
        """The ``singscan.path/1`` object (see ``singscan schema path``)."""
        s = self.settings
        traj = self.trajectory
        return {
            "schema": "singscan.path/1",
            "robot": self.robot.summary(),
            "generic_rank": self.generic_rank,
            "trajectory": {
                "source": traj.source,
                "waypoints": len(traj),
                "segments": max(len(traj) - 1, 0),
                "has_time": traj.times is not None,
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
            "waypoints": [
                {"index": p.waypoint, "time": p.time, **p.point_json()} for p in self.waypoints
            ],
            "events": [
                {"kind": p.kind, **p.location_json(), **p.point_json()} for p in self.events
            ],
            "worst": {**self.worst.location_json(), **self.worst.point_json()},
            "min_ratio": self.min_ratio,
            "ill_conditioned_fraction": self.ill_conditioned_fraction,
            "below_margin": self.below_margin,
            "flags": self.flags,
        }


# ---------------------------------------------------------------------------
# The path and its checked points
# ---------------------------------------------------------------------------
class _Line:
    """The piecewise-linear joint path through the waypoints ``P`` (``(K, n)``)."""

    def __init__(self, P: np.ndarray, scale: np.ndarray) -> None:
        self.P = P
        self.K = P.shape[0]
        self.scale = scale
        self.seg_len = np.array([joint_distance(P[i], P[i + 1], scale) for i in range(self.K - 1)])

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


def _checked_parameters(line: _Line, step: float) -> np.ndarray:
    """Path parameters of the checked points: ``ceil(d_i / step)`` equal intervals per
    segment (at least one), waypoints included."""
    counts = [max(1, math.ceil(d / step)) for d in line.seg_len]
    total = sum(counts) + 1
    if total > MAX_CHECKED_POINTS:
        raise OptionError(
            f"{{step}} {step:g} would check {total:.3g} points along the path "
            f"(more than {MAX_CHECKED_POINTS}); use a larger {{step}}",
            parameter="step",
        )
    parts = [np.zeros(1)] + [i + np.arange(1, n + 1) / n for i, n in enumerate(counts)]
    return np.concatenate(parts)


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
    top = sv[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(top > 0, sv[..., rg - 1] / np.where(top > 0, top, 1.0), 0.0)


def _weyl_bound(smin: np.ndarray, smax: np.ndarray, dJ: np.ndarray) -> np.ndarray:
    """Lower bound of ρ between two points from their σ_min, σ_max and ``‖ΔJ‖₂``."""
    low = np.maximum(0.0, (smin[0] + smin[1] - dJ) / 2.0)
    high = (smax[0] + smax[1] + dJ) / 2.0
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(high > 0, low / np.where(high > 0, high, 1.0), 0.0)


@dataclass
class _Samples:
    """Measures at the ``M`` checked points and on the ``M - 1`` intervals between them."""

    s: np.ndarray
    ratio: np.ndarray  # ρ = σ_min/σ_max
    gimbal: np.ndarray  # |det T|
    ratio_lb: np.ndarray  # Weyl lower bound of ρ on each interval (first order)
    sign_change: np.ndarray  # det J changes sign on the interval (square J only)
    gimbal_lb2: np.ndarray  # lower bound of (det T)² on each interval
    length: np.ndarray  # joint distance spanned by each interval


def _sample(robot: Robot, line: _Line, S: np.ndarray, rg: int, settings: Settings) -> _Samples:
    """Evaluate every checked point, in chunks of :data:`CHUNK` configurations."""
    M = S.size
    smin, smax, gim, det = np.empty(M), np.empty(M), np.empty(M), np.empty(M)
    dJ, theta = np.zeros(max(M - 1, 0)), np.zeros(max(M - 1, 0))
    square = robot.m == robot.n == rg
    prev = None
    for start in range(0, M, CHUNK):
        stop = min(M, start + CHUNK)
        J, R = _jacobians_and_rotations(robot, line.q_many(S[start:stop]), settings.backend)
        # σ_1 and σ_{r_g} through the Gram screen (the full SVD only where needed).
        smax[start:stop], smin[start:stop], _, _ = fast_measures(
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
    # Columns (σ_1, σ_{r_g}): the second of two is σ_min.
    ratio = _ratio(np.column_stack([smax, smin]), 2) if rg > 0 else np.ones(M)
    g2 = gim * gim
    seg = line.segment(S[:-1]) if M > 1 else np.zeros(0, int)
    return _Samples(
        s=S,
        ratio=ratio,
        gimbal=gim,
        ratio_lb=_weyl_bound(np.stack([smin[:-1], smin[1:]]), np.stack([smax[:-1], smax[1:]]), dJ),
        sign_change=(det[:-1] * det[1:] < 0) if square else np.zeros(max(M - 1, 0), bool),
        # (det T)² = 1 - R_ab² and |ΔR_ab| ≤ θ, so (det T)² moves by at most 2θ.
        gimbal_lb2=(g2[:-1] + g2[1:] - 2.0 * theta) / 2.0,
        length=np.diff(S) * line.seg_len[seg] if M > 1 else np.zeros(0),
    )


# ---------------------------------------------------------------------------
# Locating dips
# ---------------------------------------------------------------------------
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


def _screen(
    robot: Robot,
    line: _Line,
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


def _search(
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


def _dips(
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


def _search_ratio(
    robot: Robot,
    line: _Line,
    smp: _Samples,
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
        _search(ratio_at, S[j], S[j + 1], line.xatol(S[j]), det_at if smp.sign_change[j] else None)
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
    for lo, hi in _screen(robot, line, rg, threshold, S[flagged], S[flagged + 1], backend):
        found.append(_search(ratio_at, lo, hi, line.xatol(lo)))
    return found


def _search_gimbal(
    robot: Robot, line: _Line, smp: _Samples, settings: Settings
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
        _search(gimbal_at, S[j], S[j + 1], line.xatol(S[j]))
        for j in sorted(targets)
        if smp.length[j] > 0
    ]


def _ill_conditioned_fraction(smp: _Samples, kappa: float, waypoints: list[PathPoint]) -> float:
    """Share of the path length with κ > kappa, ρ linear between checked points."""
    total = float(smp.length.sum())
    if total == 0:
        return float(np.mean([w.analysis.ill_conditioned for w in waypoints]))
    c = 1.0 / kappa
    lo = np.minimum(smp.ratio[:-1], smp.ratio[1:])
    hi = np.maximum(smp.ratio[:-1], smp.ratio[1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        part = np.where(
            hi < c, 1.0, np.where(lo >= c, 0.0, (c - lo) / np.where(hi > lo, hi - lo, 1.0))
        )
    return float(np.sum(part * smp.length) / total)


# ---------------------------------------------------------------------------
# The check
# ---------------------------------------------------------------------------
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

    ``points``: a :class:`~singscan.trajectory.Trajectory` or a ``(K, n)``
    array of waypoints (robot joint order, rad / m); ``step``: largest joint
    move between checked points; ``margin``: σ_min/σ_max bound, also the
    near-singular threshold.  See the module docstring for the definitions.
    """
    settings = settings or Settings()
    step = check_step(step)
    margin = check_margin(margin)
    traj = _as_trajectory(robot, points, times)
    line = _Line(traj.points, robot.joint_scale)
    near = margin if margin is not None else NEAR_SINGULAR
    threshold = max(near, 1.0 / settings.kappa)
    rg = generic_rank(robot, settings.tol)

    S = _checked_parameters(line, step)
    smp = _sample(robot, line, S, rg, settings)
    refined_ratio = _search_ratio(robot, line, smp, rg, threshold, settings.tol, settings.backend)
    refined_gimbal = _search_gimbal(robot, line, smp, settings)

    # Analysed points, one per location: waypoints first.
    cache: dict[float, PathPoint] = {}
    for k in range(line.K):
        time = float(traj.times[k]) if traj.times is not None else None
        cache[float(k)] = PathPoint(
            float(k), None, None, k, time, analyze(robot, traj.points[k], settings)
        )
    waypoints = list(cache.values())

    def point(s: float, kind: str | None = None) -> PathPoint:
        k = int(round(s))
        if joint_distance(line.q(s), line.P[k], line.scale) <= 10 * SEARCH_TOL:
            s = float(k)  # a waypoint the search could only approach
        if s not in cache:
            i = line.segment(s)
            t = s - i
            time = None
            if traj.times is not None:
                time = float(traj.times[i] + t * (traj.times[i + 1] - traj.times[i]))
            cache[s] = PathPoint(s, i, t, None, time, analyze(robot, line.q(s), settings))
        p = cache[s]
        return PathPoint(p.s, p.segment, p.t, p.waypoint, p.time, p.analysis, kind)

    events = []
    for s, _ in _dips(S, smp.ratio, threshold, refined_ratio):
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
        if kind:
            events.append(point(s, kind))
    for s, _ in _dips(S, smp.gimbal, settings.gimbal_tol, refined_gimbal):
        p = point(s)
        if p.analysis.euler.gimbal_lock:
            events.append(point(s, "gimbal-lock"))
    events.sort(key=lambda e: (e.s, KINDS.index(e.kind)))

    jmin = int(np.argmin(smp.ratio))
    lowest = min([(float(smp.ratio[jmin]), float(S[jmin]))] + [(v, s) for s, v in refined_ratio])
    worst = min(
        [point(lowest[1]), *(point(e.s) for e in events), *waypoints], key=lambda p: p.ratio
    )

    return PathResult(
        robot=robot,
        trajectory=traj,
        settings=settings,
        step=step,
        margin=margin,
        near=near,
        generic_rank=rg,
        waypoints=waypoints,
        events=events,
        worst=worst,
        ill_conditioned_fraction=_ill_conditioned_fraction(smp, settings.kappa, waypoints),
        length=float(smp.length.sum()),
        checked_points=int(S.size),
        samples={"s": S, "ratio": smp.ratio, "gimbal": smp.gimbal},
    )
