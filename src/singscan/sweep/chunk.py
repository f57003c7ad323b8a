"""Sweeps: cover joint space, measure every sample, find and name the singular families.

Pipeline (one way): sample (:mod:`singscan.sampling.plan`) → evaluate in chunks
(:mod:`singscan.kernels`) → refine band samples onto the singular set
(:mod:`singscan.singular_set.refinement`) → group and classify a bounded number of points per family
(:mod:`singscan.classify.classification`, the same test as ``check``) → aggregate
(:mod:`singscan.sweep.aggregation`).  This module computes one chunk
(:func:`run_chunk`); :func:`singscan.run_sweep` (:mod:`singscan.engines.driver`) runs a whole
sweep (processes, engines, interrupts).

Per-sample definitions are those of :mod:`singscan.measures.metrics`: rank against the
generic rank, σ_min = σ_{r_g}, κ = σ_1/σ_{r_g}, manipulability, gimbal lock
(|det T| < gimbal_tol) and ill-conditioning (κ > kappa).  A sample whose
Jacobian is rank-deficient is singular; its class (boundary/interior) is the
class of the family it belongs to, computed exactly for up to
``classify_per_family`` members chosen to cover the family, and inherited by
every other member from the nearest classified one.

Memory is bounded: a chunk of samples is evaluated at a time and only
counters, fixed-size histograms, the worst few samples and the (capped) refined
points are kept — unless per-sample output (``--out``) is asked for.
"""

from __future__ import annotations

import numpy as np

from singscan.classify.analysis import Settings
from singscan.kernels import evaluate
from singscan.measures.euler import abs_det_T
from singscan.measures.metrics import condition_numbers, floored_ratio
from singscan.model.robot import Robot
from singscan.sampling.plan import Plan, chunk, grid_minima
from singscan.singular_set.refinement import Refined, normals, refine_many
from singscan.sweep.result import (
    HIST_EDGES,
    WORST,
    ChunkResult,
    SweepSettings,
)

_BINS = len(HIST_EDGES) - 1
_PER_UNIT = _BINS / (HIST_EDGES[-1] - HIST_EDGES[0])


def _hist(values: np.ndarray) -> np.ndarray:
    """Counts of log10(values) (clipped to the edges) in the bins of ``HIST_EDGES``:
    ``np.histogram(..., bins=HIST_EDGES)[0]``, bin for bin: the index by
    arithmetic on the equal-width edges, then one correction against the bin's
    own edges (rounding moves a value at most one bin), at half the cost of
    ``np.histogram``'s search on a 16 k-sample chunk."""
    with np.errstate(divide="ignore"):
        logs = np.log10(np.maximum(values, 1e-300))
    logs = np.clip(logs, HIST_EDGES[0], HIST_EDGES[-1])
    logs = logs[~np.isnan(logs)]  # np.histogram leaves NaN out
    idx = ((logs - HIST_EDGES[0]) * _PER_UNIT).astype(np.intp)
    np.minimum(idx, _BINS - 1, out=idx)
    # Rounding can put a value one bin off: compare it with the bin's own edges.
    idx -= logs < HIST_EDGES[idx]
    idx += (logs >= HIST_EDGES[idx + 1]) & (idx != _BINS - 1)
    return np.bincount(idx, minlength=_BINS)


def _smallest(values: np.ndarray, k: int) -> np.ndarray:
    """Indices of the ``k`` smallest values in ascending order, ties by index:
    ``np.argsort(values, kind="stable")[:k]`` without sorting everything."""
    if values.size <= 4 * k:
        return np.argsort(values, kind="stable")[:k]
    kth = np.partition(values, k - 1)[k - 1]
    if not kth == kth:  # fewer than k non-NaN values: argsort puts NaN last
        return np.argsort(values, kind="stable")[:k]
    candidates = np.flatnonzero(values <= kth)  # in index order
    return candidates[np.argsort(values[candidates], kind="stable")[:k]]


def run_chunk(
    robot: Robot, plan: Plan, index: int, settings: Settings, sweep: SweepSettings, rg: int
) -> ChunkResult:
    """Evaluate one chunk of the plan.

    Args:
        robot: the robot.
        plan: the coverage.
        index: the chunk, in ``[0, plan.chunks)``.
        settings: per-configuration settings.
        sweep: band threshold, refinement budget, whether arrays are kept.
        rg: the generic rank.

    Returns:
        The chunk's counters, histograms, worst samples and refined points.
    """
    Q = chunk(plan, index)
    b = evaluate(robot, Q, rg, settings.tol, backend=settings.backend)
    ratio = b.ratio
    singular = b.rank < rg
    kappa = condition_numbers(b.sigma_max, b.sigma_min, singular)
    ill = ~(kappa <= settings.kappa)
    det_t = abs_det_T(settings.euler, b.rotation)
    gimbal = det_t < settings.gimbal_tol
    # The floored ratio, so that a one-row or one-joint Jacobian has a band too.
    floored = floored_ratio(b.sigma_min, b.sigma_max)
    in_band_mask = floored < sweep.band
    order = _smallest(ratio, WORST)
    worst = [
        (float(ratio[i]), float(b.sigma_min[i]), float(kappa[i]), Q[i].tolist()) for i in order
    ]
    start = index * plan.chunk
    refined: list[Refined] = []
    # Chunk i refines its share of refine_max: the shares add up to refine_max.
    share = (index + 1) * sweep.refine_max // plan.chunks - index * sweep.refine_max // plan.chunks
    # Singular samples (a grid can hold millions) are represented by at most
    # `quota` of them; each other one counts for its nearest representative.
    sing = np.flatnonzero(singular)
    quota = max(1, share)
    reps = (
        sing
        if sing.size <= quota
        else sing[np.linspace(0, sing.size - 1, quota).round().astype(int)]
    )
    owner = np.arange(sing.size)
    if reps.size < sing.size:
        owner = np.empty(sing.size, dtype=int)
        for lo in range(0, sing.size, 4096):
            d = ((Q[sing[lo : lo + 4096], None, :] - Q[None, reps, :]) ** 2).sum(-1)
            owner[lo : lo + 4096] = np.argmin(d, axis=1)
    # A set whose band is narrower than the grid spacing (σ/σ_max rising fast across
    # it) passes between grid points: it leaves a local minimum of the ratio there.
    valley = np.zeros(len(Q), dtype=bool)
    valley[grid_minima(plan, index, floored)] = True
    near = np.flatnonzero((in_band_mask | valley) & ~singular)
    if near.size > share:
        near = near[np.linspace(0, near.size - 1, share).round().astype(int)] if share else near[:0]
    # A singular sample is only within the rank tolerance of the set (near two sets
    # that meet, up to ~1e-3 rad from both): its representatives are projected too.
    projected = refine_many(
        robot, Q[np.concatenate([reps, near])], rg, settings.tol, plan.axes, settings.backend
    )
    on_set = [Q[i] if q is None else q for i, q in zip(reps, projected)]
    found = [(int(i), q) for i, q in zip(near, projected[reps.size :]) if q is not None]
    # One batched evaluation for the normals of every point this chunk keeps.
    points = np.array(on_set + [q for _, q in found]).reshape(-1, robot.n)
    normal = normals(robot, points, rg, settings.tol, settings.backend)
    for k, i in enumerate(reps):
        mine = sing[owner == k]
        refined.append(
            Refined(
                np.array(on_set[k]),
                normal[k].copy(),
                start + int(i),
                True,
                weight=int(mine.size),
                represents=start + mine if sweep.keep_samples else None,
            )
        )
    for k, (i, q) in enumerate(found):
        refined.append(Refined(q, normal[len(reps) + k].copy(), start + i, False))
    arrays = None
    if sweep.keep_samples:
        arrays = {
            "q": Q,
            "sigma_min": b.sigma_min,
            "sigma_ratio": ratio,
            "condition_number": kappa,
            "manipulability": b.manipulability,
            "singular": singular,
            "ill_conditioned": ill,
            "gimbal_lock": gimbal,
            "abs_det_T": det_t,
            "position": b.position,
        }
    # Singular samples (σ ratio 0 up to rounding) are counted apart from the
    # histograms: their σ_min is noise and their κ is ∞.
    regular = ~singular
    return ChunkResult(
        index,
        len(Q),
        int(singular.sum()),
        int(ill.sum()),
        int(gimbal.sum()),
        int(in_band_mask.sum()),
        _hist(ratio[regular]),
        _hist(b.sigma_min[regular]),
        worst,
        refined,
        arrays,
    )
