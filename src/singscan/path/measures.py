"""Measures at the checked points of a joint path, and on the intervals between them.

``ρ = σ_min/σ_max`` (:func:`singscan.measures.metrics.sigma_ratio`) of the unit-free task
Jacobian, whether the rank is below generic, ``|det T|`` of the Euler
convention, and per interval the first-order bounds the search
(:mod:`singscan.path.search`) screens with: Weyl's lower bound of ρ, a sign
change of ``det J`` (square ``J``), a lower bound of ``(det T)²``, and the
interval's joint distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from singscan.classify.analysis import Settings
from singscan.kernels import fast_measures, jacobians
from singscan.kernels.backend import backend_for, numba_module
from singscan.measures.euler import abs_det_T
from singscan.measures.metrics import sigma_ratio
from singscan.model.robot import Robot
from singscan.path.line import Line

__all__ = [
    "CHUNK",
    "CheckedPoints",
    "det_sign_changes",
    "ill_conditioned_length",
    "jacobians_and_rotations",
    "measure_checked",
    "rank_ratio",
    "weyl_bound",
]

#: Configurations evaluated together (bounds memory on long segments).
CHUNK = 2048


def jacobians_and_rotations(
    robot: Robot, Q: np.ndarray, backend: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Unit-free task Jacobians ``(N, m, n)`` and end-effector rotations ``(N, 3, 3)``.

    The dense checks need the Jacobians themselves (for ``‖ΔJ‖₂``), not only
    their singular values, so they take them from :mod:`singscan.kernels`.
    """
    J, R, _ = jacobians(robot, Q, backend=backend)
    return J, R


def rank_ratio(sv: np.ndarray, rg: int) -> np.ndarray:
    """σ_{r_g}/σ_1 along the last axis of sorted singular values (0 where σ_1 = 0)."""
    if rg == 0:
        return np.ones(sv.shape[:-1])
    return sigma_ratio(sv[..., rg - 1], sv[..., 0])


def weyl_bound(smin: np.ndarray, smax: np.ndarray, dJ: np.ndarray) -> np.ndarray:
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
    ratio_lb: np.ndarray  # Weyl lower bound of ρ on each interval (first order, ‖ΔJ‖_F)
    sign_change: np.ndarray  # det J changes sign on the interval (square J only)
    gimbal_lb2: np.ndarray  # lower bound of (det T)² on each interval
    length: np.ndarray  # joint distance spanned by each interval
    sigma_max: np.ndarray  # σ_1 (Gram screen, within 5e-8 relative)
    sigma_min: np.ndarray  # σ_{r_g} (likewise)


def det_sign_changes(J: np.ndarray, backend: str | None = None) -> np.ndarray:
    """``det J_k · det J_{k+1} < 0`` for consecutive square Jacobians ``J`` ``(N, n, n)``,
    exactly as with ``numpy.linalg.det``'s values.

    With numba (:func:`~singscan.kernels.backend.backend_for` by ``N``), the
    determinants come from :mod:`singscan.kernels.determinant` (about 20 times
    faster than LAPACK's batched ``det`` on 6×6 matrices), and LAPACK is asked
    only for those whose sign is not certain and their neighbours; otherwise
    all from ``numpy.linalg.det``.

    Args:
        J: ``(N, n, n)`` Jacobians, ``N ≥ 1``.
        backend: as :func:`singscan.kernels.fast_measures`.

    Returns:
        ``(N - 1,)`` booleans.
    """
    if backend_for(backend, J.shape[0], reuse_loaded=True) == "numba" and numba_module():
        from singscan.kernels.determinant import DET_MAX_N, determinants

        if J.shape[-1] <= DET_MAX_N:
            det, certain = determinants(J)
            if not certain.all():
                # An uncertain sign, and its neighbours', from LAPACK: an interval
                # with an uncertain end then takes LAPACK's product itself; two
                # certain ends have LAPACK's signs and a product far from underflow.
                need = ~certain
                need[1:] |= ~certain[:-1]
                need[:-1] |= ~certain[1:]
                det[need] = np.linalg.det(J[need])
            return det[:-1] * det[1:] < 0
    det = np.linalg.det(J)
    return det[:-1] * det[1:] < 0


def measure_checked(
    robot: Robot,
    line: Line,
    S: np.ndarray,
    rg: int,
    settings: Settings,
    spectral: bool = False,
    Q: np.ndarray | None = None,
) -> CheckedPoints:
    """Evaluate every checked point, in chunks of :data:`CHUNK` configurations.

    ``spectral``: Weyl's bound with ``‖ΔJ‖₂`` itself (an SVD per interval)
    rather than ``‖ΔJ‖_F``; the search re-checks with ``‖ΔJ‖₂`` either way.
    ``Q``: ``line.q_many(S)`` when the caller has it already.
    """
    M = S.size
    smin, smax, gim = np.empty(M), np.empty(M), np.empty(M)
    rank = np.empty(M, dtype=int)
    dJ, theta = np.zeros(max(M - 1, 0)), np.zeros(max(M - 1, 0))
    square = robot.m == robot.n == rg
    sign_change = np.zeros(max(M - 1, 0), bool)
    prev = None
    for start in range(0, M, CHUNK):
        stop = min(M, start + CHUNK)
        part = line.q_many(S[start:stop]) if Q is None else Q[start:stop]
        J, R = jacobians_and_rotations(robot, part, settings.backend)
        # σ_1 and σ_{r_g} through the Gram screen (the full SVD only where needed).
        smax[start:stop], smin[start:stop], _, rank[start:stop] = fast_measures(
            J, rg, settings.tol, backend=settings.backend
        )
        gim[start:stop] = abs_det_T(settings.euler, R)
        # Differences with the previous point, across the chunk boundary too.
        if prev is not None:
            J, R = np.concatenate([prev[0][None], J]), np.concatenate([prev[1][None], R])
        first = start - 1 if prev is not None else start
        if square and J.shape[0] > 1:
            sign_change[first : stop - 1] = det_sign_changes(J, settings.backend)
        if J.shape[0] > 1:
            # ‖ΔJ‖_F ≥ ‖ΔJ‖₂: a cheaper, weaker bound; the search's Weyl screen
            # takes ‖ΔJ‖₂ on the intervals it lets through, so the same are searched.
            D = J[1:] - J[:-1]
            dJ[first : stop - 1] = (
                np.linalg.norm(D, ord=2, axis=(1, 2))
                if spectral
                else np.sqrt(np.einsum("kij,kij->k", D, D))
            )
            cos = (np.einsum("kij,kij->k", R[:-1], R[1:]) - 1.0) / 2.0
            theta[first : stop - 1] = np.arccos(np.clip(cos, -1.0, 1.0))
        prev = (J[-1], R[-1])
    ratio = sigma_ratio(smin, smax) if rg > 0 else np.ones(M)
    g2 = gim * gim
    seg = line.local(S[:-1]) if M > 1 else np.zeros(0, int)
    return CheckedPoints(
        s=S,
        ratio=ratio,
        singular=rank < rg,
        gimbal=gim,
        ratio_lb=weyl_bound(np.stack([smin[:-1], smin[1:]]), np.stack([smax[:-1], smax[1:]]), dJ),
        sign_change=sign_change,
        # (det T)² = 1 - R_ab² and |ΔR_ab| ≤ θ, so (det T)² moves by at most 2θ.
        gimbal_lb2=(g2[:-1] + g2[1:] - 2.0 * theta) / 2.0,
        length=np.diff(S) * line.seg_len[seg] if M > 1 else np.zeros(0),
        sigma_max=smax,
        sigma_min=smin,
    )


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
