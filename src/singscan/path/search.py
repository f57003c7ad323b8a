"""The bracketing search of :func:`singscan.path.check.check_path`: the checked points of
a joint path, their measures, and where a dip between them is located.

Path and measure as in :mod:`singscan.path.check`: ``s`` is the path parameter,
``ρ = σ_min/σ_max`` (:func:`singscan.measures.metrics.sigma_ratio`) of the unit-free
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
points ``θ`` rad apart.  Intervals next to a stretch below the tolerance are
searched directly; an interval flagged by that bound between two points
above it is halved first (all of them together, at most :data:`SCREEN_DEPTH`
times) like the Weyl screen, and searched only where a piece's midpoint is
below the tolerance or a piece is still undecided: a piece the bound clears
cannot hold a searched minimum below it, so the events are the same as
searching every flagged interval.  Rounding of ``R_ab`` near ±1 limits the
location to about 1e-8 rad.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from singscan.classify.analysis import Settings
from singscan.clearance.radius import lipschitz_bound
from singscan.measures.euler import abs_det_T, euler_report
from singscan.model.robot import Robot
from singscan.path.brent import find_root, minimize_bounded
from singscan.path.clearance import SIGMA_FLOOR, SIGMA_SLACK
from singscan.path.line import (
    BLOCK,
    MAX_CHECKED_POINTS,
    SEARCH_TOL,
    Line,
    checked_blocks,
    checked_counts,
    checked_parameters,
    joint_distance,
)
from singscan.path.measures import (
    CHUNK,
    CheckedPoints,
    ill_conditioned_length,
    jacobians_and_rotations,
    measure_checked,
    rank_ratio,
    weyl_bound,
)

__all__ = [
    "BLOCK",
    "CHUNK",
    "MAX_CHECKED_POINTS",
    "SCREEN_DEPTH",
    "SEARCH_TOL",
    "CheckedPoints",
    "Line",
    "checked_blocks",
    "checked_counts",
    "certified_ratio_floor",
    "checked_parameters",
    "dips",
    "ill_conditioned_length",
    "joint_distance",
    "measure_checked",
    "ratio_at",
    "search_gimbal",
    "search_interval",
    "search_ratio",
]

#: Halvings of an interval while Weyl's bound cannot clear it (down to step / 2⁴).
SCREEN_DEPTH = 4
#: Taken off :func:`certified_ratio_floor` for the rounding of the values it
#: bounds (the search's SVD: ~1e-15) and of the bound itself.
RATIO_SLACK = 1e-9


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
    if M > 1:
        # Strict local minima among the points below, against their neighbours
        # (one at either end of the path), all at once.
        pad = np.concatenate([[np.inf], values, [np.inf]])
        near = np.minimum(pad[:-2], pad[2:])
        strict = below & (values >= settled) & (values < (1 - 1e-6) * near)
        for k in np.flatnonzero(strict).tolist():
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
        J, _ = jacobians_and_rotations(robot, line.q_many(s), backend)
        return J, np.linalg.svd(J, compute_uv=False)

    if lo.size == 0:
        return []
    (Jlo, slo), (Jhi, shi) = measure(lo), measure(hi)
    found: list[tuple[float, float]] = []
    for depth in range(SCREEN_DEPTH + 1):
        a = np.linalg.norm(Jhi - Jlo, ord=2, axis=(1, 2))
        keep = (
            weyl_bound(
                np.stack([slo[:, rg - 1], shi[:, rg - 1]]), np.stack([slo[:, 0], shi[:, 0]]), a
            )
            < threshold
        )
        lo, hi, Jlo, Jhi, slo, shi = (x[keep] for x in (lo, hi, Jlo, Jhi, slo, shi))
        if lo.size == 0 or depth == SCREEN_DEPTH:
            break
        mid = (lo + hi) / 2.0
        Jm, sm = measure(mid)
        dip = rank_ratio(sm, rg) < threshold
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
    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    u = None
    if root is not None:
        try:
            u = find_root(lambda x: root(mid + x), -half, half, xatol)
        except ValueError:  # no sign change after all (rounding at the ends)
            u = None
    if u is None:
        u = minimize_bounded(lambda x: f(mid + x), -half, half, xatol)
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
    if not cands:
        return []
    # Checked points not below the threshold (NaN included, as ``max() <`` would
    # say) counted up to each index: the ones strictly between two candidates.
    up = np.concatenate([[0], np.cumsum(~(values < threshold))])
    at = np.array([c[0] for c in cands])
    lo = np.searchsorted(S, at[:-1], "right")
    hi = np.searchsorted(S, at[1:], "left")
    joined = ((hi <= lo) | (up[np.maximum(hi, lo)] == up[lo])).tolist()
    dips: list[tuple[float, float]] = [cands[0]]
    for (s, v), same in zip(cands[1:], joined):
        if not same:
            dips.append((s, v))
        elif v < dips[-1][1]:
            dips[-1] = (s, v)
    return dips


def certified_ratio_floor(robot: Robot, line: Line, smp: CheckedPoints, j: int) -> float:
    """A lower bound of ρ over the whole interval ``[S_j, S_{j+1}]``, not first order:
    ρ as the search evaluates it there cannot be below it.

    σ_i is ``L``-Lipschitz in the unit-free joint coordinates
    (:func:`singscan.clearance.radius.lipschitz_bound`), so at a point of the
    segment at distance ``δ`` from one end and ``d - δ`` from the other,
    ``σ_min ≥ max(σ_min,a - Lδ, σ_min,b - L(d - δ)) ≥ (σ_min,a + σ_min,b - Ld)/2``
    and likewise ``σ_max ≤ (σ_max,a + σ_max,b + Ld)/2``.  The checked points'
    σ come from the Gram screen (within :data:`~singscan.path.clearance.SIGMA_SLACK`
    relative and :data:`~singscan.path.clearance.SIGMA_FLOOR`), and the search's
    own SVD rounds by ~1e-15: :data:`RATIO_SLACK` is taken off for both.
    """
    L = lipschitz_bound(robot)
    d = float(np.linalg.norm((line.q(float(smp.s[j + 1])) - line.q(float(smp.s[j]))) / line.scale))
    a, b = slice(j, j + 2), SIGMA_SLACK
    low = float(np.sum(smp.sigma_min[a])) * (1.0 - b) - 2 * SIGMA_FLOOR - L * d
    high = float(np.sum(smp.sigma_max[a])) * (1.0 + b) + 2 * SIGMA_FLOOR + L * d
    if not (low > 0 and high > 0 and math.isfinite(high)):
        return 0.0
    return low / high - RATIO_SLACK


def ratio_at(robot: Robot, line: Line, rg: int, s: float) -> float:
    """ρ at ``s`` as the search evaluates it: Pinocchio's Jacobian and an SVD, in
    Python floats (the same division as :func:`~singscan.path.measures.rank_ratio`)."""
    sv = np.linalg.svd(robot.jacobian(line.q(s)), compute_uv=False)
    top = float(sv[0])
    return float(sv[rg - 1]) / top if top > 0 else 0.0


def search_interval(robot: Robot, line: Line, rg: int, lo: float, hi: float) -> tuple[float, float]:
    """The bounded Brent minimum ``(s, ρ)`` of ρ on ``[lo, hi]`` (no root search),
    as :func:`search_ratio` searches an interval next to the lowest checked point."""
    return _bracket(lambda x: ratio_at(robot, line, rg, x), lo, hi, line.xatol(lo))


def search_ratio(
    robot: Robot,
    line: Line,
    smp: CheckedPoints,
    rg: int,
    threshold: float,
    tol: float,
    backend: str | None = None,
    deferred: list[tuple[int, float]] | None = None,
) -> list[tuple[float, float]]:
    """Minima ``(s, ρ)`` of ρ between checked points wherever a dip may hide.

    Args:
        robot: the robot; line: the joint path; smp: the checked points' measures.
        rg: the generic rank; threshold: the event threshold on ρ; tol: the rank tolerance.
        backend: the kernels' backend (the Weyl screen's Jacobians).
        deferred: a list to take, instead of searching them, the intervals
            searched only for the worst point (next to the lowest checked
            point, none of the other reasons) on which
            :func:`certified_ratio_floor` proves ρ ≥ ``threshold``: what the
            search would find there cannot be an event, only the worst point,
            and only if no lower ρ is found elsewhere on the path.  Appended
            as ``(j, floor)``; the caller searches them
            (:func:`search_interval`) once it knows the path's lowest ρ, and
            leaves out those whose floor is above it.  ``None``: searched here.
    """
    if rg == 0 or smp.s.size < 2:
        return []
    S, ratio = smp.s, smp.ratio

    def at(s: float) -> float:
        return ratio_at(robot, line, rg, s)

    def det_at(s: float) -> float:
        return float(np.linalg.det(robot.jacobian(line.q(s))))

    searchable = smp.length > 0
    direct = set(np.flatnonzero(smp.sign_change).tolist())
    direct |= _run_targets(ratio, threshold, tol)
    jmin = int(np.argmin(ratio))  # the worst point is searched for in any case
    later = set()  # of those, the ones left to the caller
    for j in (jmin - 1, jmin):
        if 0 <= j < S.size - 1 and j not in direct:
            if deferred is not None and searchable[j]:
                floor = certified_ratio_floor(robot, line, smp, j)
                if floor >= threshold:
                    deferred.append((j, floor))
                    later.add(j)
                    continue
            direct.add(j)
    found = [
        _bracket(at, S[j], S[j + 1], line.xatol(S[j]), det_at if smp.sign_change[j] else None)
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
    flagged = np.array(
        [j for j in np.flatnonzero(outside) if j not in direct and j not in later], dtype=int
    )
    for lo, hi in _weyl_screen(robot, line, rg, threshold, S[flagged], S[flagged + 1], backend):
        found.append(_bracket(at, lo, hi, line.xatol(lo)))
    return found


def _gimbal_screen(
    robot: Robot,
    line: Line,
    settings: Settings,
    lo: np.ndarray,
    hi: np.ndarray,
) -> np.ndarray:
    """Which intervals ``[lo, hi]`` may hold ``|det T|`` below the gimbal tolerance:
    bisection under ``(det T)² ≥ (g_a² + g_b² - 2θ)/2``, one level at a time for all."""
    euler, gtol = settings.euler, settings.gimbal_tol

    def measure(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        _, R = jacobians_and_rotations(robot, line.q_many(s), settings.backend)
        g = abs_det_T(euler, R)
        return R, g * g

    idx = np.arange(lo.size)
    hold = np.zeros(lo.size, bool)
    if lo.size == 0:
        return hold
    (Rlo, glo), (Rhi, ghi) = measure(lo), measure(hi)
    for depth in range(SCREEN_DEPTH + 1):
        cos = (np.einsum("kij,kij->k", Rlo, Rhi) - 1.0) / 2.0
        theta = np.arccos(np.clip(cos, -1.0, 1.0))
        keep = (glo + ghi - 2.0 * theta) / 2.0 < gtol**2
        keep &= ~hold[idx]
        lo, hi, idx, Rlo, Rhi, glo, ghi = (x[keep] for x in (lo, hi, idx, Rlo, Rhi, glo, ghi))
        if lo.size == 0:
            break
        if depth == SCREEN_DEPTH:
            hold[idx] = True  # undecided: searched as before
            break
        mid = (lo + hi) / 2.0
        Rm, gm = measure(mid)
        dip = gm < gtol**2
        hold[idx[dip]] = True
        go = ~dip
        lo, hi, mid, idx, Rlo, Rhi, Rm, glo, ghi, gm = (
            x[go] for x in (lo, hi, mid, idx, Rlo, Rhi, Rm, glo, ghi, gm)
        )
        lo, hi, idx = np.concatenate([lo, mid]), np.concatenate([mid, hi]), np.tile(idx, 2)
        Rlo, Rhi = np.concatenate([Rlo, Rm]), np.concatenate([Rm, Rhi])
        glo, ghi = np.concatenate([glo, gm]), np.concatenate([gm, ghi])
    return hold


def search_gimbal(
    robot: Robot, line: Line, smp: CheckedPoints, settings: Settings, screen: bool = True
) -> list[tuple[float, float]]:
    """Minima ``(s, |det T|)`` between checked points wherever gimbal lock may hide.

    Args:
        robot: the robot; line: the joint path; smp: the checked points' measures.
        settings: the Euler convention and gimbal tolerance.
        screen: halve the intervals flagged between two points above the
            tolerance before searching them (``False``: search every one; the
            events are the same, see the module docstring).
    """
    if smp.s.size < 2:
        return []
    S, gim, gtol = smp.s, smp.gimbal, settings.gimbal_tol

    def gimbal_at(s: float) -> float:
        R = robot.placement(line.q(s)).rotation
        return abs(euler_report(R, settings.euler, gtol).det_T)

    targets = _run_targets(gim, gtol, gtol)
    flagged = np.flatnonzero(
        (gim[:-1] >= gtol) & (gim[1:] >= gtol) & (smp.gimbal_lb2 < gtol**2) & (smp.length > 0)
    )
    flagged = np.array([j for j in flagged.tolist() if j not in targets], dtype=int)
    if screen and flagged.size:
        flagged = flagged[_gimbal_screen(robot, line, settings, S[flagged], S[flagged + 1])]
    targets |= set(flagged.tolist())
    return [
        _bracket(gimbal_at, S[j], S[j + 1], line.xatol(S[j]))
        for j in sorted(targets)
        if smp.length[j] > 0
    ]
