"""The singular set around a point: projecting a sample onto it, and its normal.

Refinement.  ``s(q) = σ_{r_g}(q)`` (unit-free) vanishes exactly on the
singular set and grows linearly away from it (``|det J|``-like for a
codimension-1 set, cone-like for higher codimension), so the Newton
projection ``q ← q − s ∇s / ‖∇s‖²`` lands on the set in a few steps.  ``∇s``
is taken by forward differences.  A point counts as refined when
``σ_{r_g}/σ_1 < tol / 10``, and is polished a few steps further (towards
``POLISH_RATIO``): where two sets meet ``s`` is the product of two factors, below
``tol / 10`` up to ~1e-3 rad from both, and only a point on one of them has that
one's normal.  Samples whose σ ratio has a positive local minimum (near-singular
but no singular set nearby) are dropped.  Near a set of codimension ≥ 2 the step
on the cone-like ``s`` zigzags across the set; a point whose σ ratio falls slowly
takes a second-order step on the smooth ``s²`` instead (:func:`_second_order_steps`).

Normal.  At a refined point of a codimension-1 set the normal has components
``|∂s/∂q_j|`` (:func:`normals`).  Where the set has codimension ≥ 2, ``σ`` grows
cone-like and ``∇s`` is no normal: the codimension, the normal space and the
joints a set fixes come from :mod:`singscan.singular_set.normal_space` (``normal_space`` and
``fixed_joints`` stay importable from here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from singscan._util.angles import RANGE_SLACK, into_range
from singscan._util.stencil import forward_derivatives, forward_offsets
from singscan.kernels import singular_values
from singscan.measures.metrics import floored_ratio
from singscan.model.robot import Robot
from singscan.singular_set.normal_space import AXIS_TOL as AXIS_TOL
from singscan.singular_set.normal_space import CODIM_TOL as CODIM_TOL
from singscan.singular_set.normal_space import HESS_STEP as HESS_STEP
from singscan.singular_set.normal_space import fixed_joints as fixed_joints
from singscan.singular_set.normal_space import normal_space as normal_space
from singscan.singular_set.normal_space import sigma_near_set

#: A normal is along one joint axis when every other component is below this
#: (exact zeros up to finite-difference noise).
FIXED_TOL = 1e-3
NEWTON_ITERATIONS = 30
FD_STEP = 1e-7
#: Once singular (σ ratio below tol / 10), up to this many more Newton steps, until
#: the σ ratio is below ``POLISH_RATIO``; the best point is kept.
POLISH_ITERATIONS = 4
POLISH_RATIO = 1e-12
#: Difference step and iterations of :func:`project_along` (unit-free joint units).
PROJECT_STEP = 1e-6
PROJECT_ITERATIONS = 12
#: A projection is done when its last step was below this (unit-free).
PROJECT_DONE = 1e-10
#: A set lying at most this far (unit-free) past a joint limit is found on the
#: limit when the limit itself passes the rank test (``σ_{r_g}/σ_1 < tol``).
LIMIT_REACH = 1e-3
#: Newton iterations after which a point whose σ ratio fell by less than
#: ``SLOW_FACTOR`` over the last two takes a second-order step instead (see
#: :func:`_second_order_steps`), at most ``SECOND_ORDER_STEPS`` times.
SECOND_ORDER_AFTER = 3
SLOW_FACTOR = 0.1
SECOND_ORDER_STEPS = 3


@dataclass
class Refined:
    """A point on the singular set, found from a sample."""

    q: np.ndarray
    normal: np.ndarray  # |∂s/∂q_j|, normalised to unit length
    sample: int  # index of the sample it came from
    singular_sample: bool  # the sample itself was singular (q: its projection onto the set)
    # Singular samples of the chunk this point stands for (itself included):
    # their count always, their indices only when per-sample output is kept.
    weight: int = 1
    represents: np.ndarray | None = None


def ratio_and_sigma(
    robot: Robot, Q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``σ_{r_g}/max(σ_1, 1)`` and ``σ_{r_g}`` of many configurations (unit-free).

    Every σ comes from a full SVD (:func:`singscan.kernels.singular_values`:
    the compiled one with numba, LAPACK's otherwise), not the Gram screen.

    Args:
        robot: the robot; Q: ``(P, n)`` configurations (rad / length unit).
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``(ratio, sigma)``, each ``(P,)``.
    """
    # Refinement's points are next to the set, where the Gram screen certifies
    # few: a full SVD of each, without the screen's work first.
    s = singular_values(robot, Q, backend)
    smax = s[:, 0] if s.shape[1] else np.zeros(len(Q))
    smin = s[:, rg - 1] if rg > 0 else np.zeros(len(Q))
    # Floored, so that a Jacobian with one singular value converges too.
    return floored_ratio(smin, smax), smin


def along_one_axis(normal: np.ndarray) -> bool:
    """Whether a normal (``|∂s/∂q_j|``, unit length) is along one joint axis: its
    second-largest component is below ``FIXED_TOL`` (always, for one joint)."""
    return len(normal) < 2 or float(np.sort(normal)[-2]) < FIXED_TOL


def normal_magnitudes(
    robot: Robot, q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> np.ndarray:
    """The normal of the singular set at a point, component magnitudes.

    Args:
        robot: the robot.
        q: a point on (or near) the singular set (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``(n,)`` values ``|∂s/∂q_j|`` in unit-free joint coordinates
        (one-sided differences), normalised to unit length (zeros if all vanish).
    """
    return normals(robot, np.asarray(q, dtype=float)[None, :], rg, tol, backend)[0]


def normals(
    robot: Robot, Q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> np.ndarray:
    """:func:`normal_magnitudes` of many points, in one batched evaluation
    (:func:`singscan.singular_set.normal_space.sigma_near_set`: the points and their steps are next
    to the set).

    Args:
        robot: the robot.
        Q: ``(P, n)`` points on (or near) the singular set (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``(P, n)``: row i is the normal at ``Q[i]``, as in :func:`normal_magnitudes`.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, robot.n)
    P, n = Q.shape
    if P == 0:
        return np.zeros((0, n))
    h = 1e-5
    # Steps and derivatives in unit-free joint coordinates (prismatic q / L).
    steps = h * np.diag(robot.joint_scale)
    stacked = np.concatenate([Q[:, None, :], Q[:, None, :] + steps[None]], axis=1)
    s = sigma_near_set(robot, stacked.reshape(-1, n), rg, backend).reshape(P, n + 1)
    g = np.abs(s[:, 1:] - s[:, :1]) / h
    norm = np.linalg.norm(g, axis=1)
    return np.divide(g, norm[:, None], out=g.copy(), where=norm[:, None] > 0)


def refine(
    robot: Robot,
    q0: np.ndarray,
    rg: int,
    tol: float,
    axes: tuple[int, ...] = (),
    backend: str | None = None,
) -> np.ndarray | None:
    """Newton projection of ``q0`` onto the singular set ``σ_{r_g} = 0``.

    Args:
        robot: the robot.
        q0: the starting sample (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance; refined means ``σ_{r_g}/σ_1 < tol / 10``.
        axes: the joints that may move (a sweep over a slice stays in it);
            empty for all.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        The refined point within the joint limits, or ``None`` when the
        projection does not get there (no singular set nearby).
    """
    return refine_many(robot, np.asarray(q0, dtype=float)[None, :], rg, tol, axes, backend)[0]


def refine_many(
    robot: Robot,
    Q0: np.ndarray,
    rg: int,
    tol: float,
    axes: tuple[int, ...] = (),
    backend: str | None = None,
) -> list[np.ndarray | None]:
    """:func:`refine` of many samples at once: every Newton iteration evaluates
    the points still moving and their difference steps in one batch.

    Each point follows exactly the iteration of :func:`refine` (the batch only
    shares the evaluation call), so its result does not depend on the others
    beyond the evaluation's documented accuracy.

    Args:
        robot: the robot.
        Q0: ``(P, n)`` starting samples (rad / length unit).
        rg: the generic rank.
        tol: relative rank tolerance; refined means ``σ_{r_g}/σ_1 < tol / 10``.
        axes: the joints that may move; empty for all.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        One entry per sample: the refined point, or ``None`` (see :func:`refine`).
    """
    q = np.array(Q0, dtype=float).reshape(-1, robot.n)
    P, n = q.shape
    out: list[np.ndarray | None] = [None] * P
    # Rows: unit steps of the unit-free joint coordinates that may move.
    eye = np.diag(robot.joint_scale)
    eye = eye[list(axes)] if axes else eye
    k = eye.shape[0]
    scale = np.asarray(robot.joint_scale)
    active = np.arange(P)
    best = np.full(P, np.inf)
    polished = np.zeros(P, dtype=int)
    landed: dict[int, np.ndarray] = {}  # the best point on the set so far
    past: dict[int, np.ndarray] = {}  # landed, but beyond a limit
    # σ ratios of the last two iterations, and second-order steps taken, per point.
    before = np.full((P, 2), np.inf)
    second = np.zeros(P, dtype=int)
    for it in range(NEWTON_ITERATIONS + POLISH_ITERATIONS):
        if active.size == 0:
            break
        qa = q[active]
        stacked = np.concatenate([qa[:, None, :], qa[:, None, :] + FD_STEP * eye[None]], axis=1)
        ratio, s = ratio_and_sigma(robot, stacked.reshape(-1, n), rg, tol, backend)
        ratio, s = ratio.reshape(-1, k + 1), s.reshape(-1, k + 1)
        hit = ratio[:, 0] < tol / 10
        for i, r in zip(active[hit], ratio[hit, 0]):
            if r < best[i]:
                best[i] = r
                landed[i] = q[i].copy()
        # Singular by the rank test is not yet on the set: where two sets meet,
        # σ ∝ |f1| |f2| is below tol/10 up to ~1e-3 rad from both, and the normal
        # there is blurred.  A few more steps bring the point onto one of them.
        polished[active[hit]] += 1
        done = hit & ((ratio[:, 0] < POLISH_RATIO) | (polished[active] > POLISH_ITERATIONS))
        g = (s[:, 1:] - s[:, :1]) / FD_STEP  # gradients in unit-free coordinates
        gg = np.einsum("ij,ij->i", g, g)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = (s[:, 0] / gg)[:, None] * (g @ eye)  # back to q
        slow = ~hit & (ratio[:, 0] > SLOW_FACTOR * before[active, 0]) & (it >= SECOND_ORDER_AFTER)
        spent = slow & (second[active] >= SECOND_ORDER_STEPS)
        slow &= ~spent
        if slow.any():
            step[slow] = _second_order_steps(robot, qa[slow], eye, rg, tol, backend)
            second[active[slow]] += 1
        before[active] = np.column_stack([before[active, 1], ratio[:, 0]])
        with np.errstate(invalid="ignore"):
            # A long step means the linear model is poor here: no singular set is close.
            short = np.linalg.norm(step / scale, axis=1) <= 0.5
        moving = ~done & (gg != 0.0) & short & ~spent
        q[active[moving]] -= step[moving]
        active = active[moving]
    for i, qi in landed.items():
        # Periodic joints wrap into their range; a set on a limit is kept when
        # the point lands a few ulps past it.
        out[i] = into_range(qi, robot.limits, robot.prismatic, RANGE_SLACK * scale)
        if out[i] is None:
            past[i] = qi
    _onto_limits(robot, past, out, rg, tol, backend)
    return out


def _second_order_steps(
    robot: Robot, Q: np.ndarray, eye: np.ndarray, rg: int, tol: float, backend: str | None
) -> np.ndarray:
    """Steps onto the singular set from the second-order model of ``f = s²``.

    Near a set of codimension c ≥ 2, ``s = σ_{r_g}`` grows cone-like and the
    Newton step on ``s`` zigzags across it (the Panda: a σ ratio alternating
    3e-4, 6e-5, 3e-4, … for 30 iterations).  ``f = s²`` is smooth there:
    ``f ≈ ½ dᵀ H d`` with ``d`` the offset from the set, so ``∇f = H d`` and the
    step ``−H⁺ ∇f`` (``H⁺`` on the eigenvalues above ``CODIM_TOL`` times the
    largest: the normal space) lands on the set of the model at once.  ``H``
    and ``∇f`` are forward differences along the moving joints
    (:func:`singscan._util.stencil.forward_derivatives`, step ``HESS_STEP``), ``σ``
    from :func:`ratio_and_sigma`: the model only steers the step, and the
    iteration that follows decides whether the point landed.

    Args:
        robot: the robot; Q: ``(P, n)`` points (rad / length unit).
        eye: ``(k, n)`` unit steps of the moving joints (rows, in joint units).
        rg: generic rank; tol: rank tolerance; backend: evaluation backend.

    Returns:
        ``(P, n)`` steps to subtract from ``Q`` (zero where ``H`` vanishes).
    """
    P, n = Q.shape
    offsets = forward_offsets(HESS_STEP * eye)
    pts = (Q[:, None, :] + offsets[None]).reshape(-1, n)
    f = ratio_and_sigma(robot, pts, rg, tol, backend)[1].reshape(P, len(offsets)) ** 2
    grad, H = forward_derivatives(f, len(eye), HESS_STEP)
    lam, V = np.linalg.eigh(H)
    keep = lam > CODIM_TOL * np.maximum(lam[:, -1:], 1e-300)
    coef = np.einsum("pkc,pk->pc", V, grad)
    coef = np.where(keep, coef / np.where(keep, lam, 1.0), 0.0)
    d = np.einsum("pkc,pc->pk", V, coef)  # unit-free, along the moving joints
    return d @ eye


def _onto_limits(
    robot: Robot,
    past: dict[int, np.ndarray],
    out: list[np.ndarray | None],
    rg: int,
    tol: float,
    backend: str | None,
) -> None:
    """Points that landed on a set just beyond a limit, put on the limit when it is
    singular by the rank test there (a URDF rounding π/2 down to 1.570795 leaves
    human's hip set π/2 − 1.570795 = 1.3e-6 rad outside, and σ_{r_g}/σ_1 ≈ 2e-7 at
    the limit: the samples there are singular, so the set is found)."""
    if not past:
        return
    idx = sorted(past)
    reach = LIMIT_REACH * np.asarray(robot.joint_scale)
    put = [into_range(past[i], robot.limits, robot.prismatic, reach) for i in idx]
    keep = [(i, p) for i, p in zip(idx, put) if p is not None]
    if not keep:
        return
    ratio, _ = ratio_and_sigma(robot, np.array([p for _, p in keep]), rg, tol, backend)
    for (i, p), r in zip(keep, ratio):
        if r < tol:
            out[i] = p


def project_along(
    robot: Robot,
    Q: np.ndarray,
    j: int | np.ndarray,
    rg: int,
    tol: float,
    backend: str | None = None,
) -> np.ndarray:
    """Project points onto the singular set moving joint ``j`` alone, to full precision.

    Along the line ``q + t e_j`` the set is a root of ``s = σ_{r_g}``, which grows
    like ``a |t − c|`` on both sides.  With ``s_±`` at ``t ± h``, the slope is
    ``a = |s_+ − s_-| / 2h`` when ``|t − c| > h`` (then ``s_+ + s_- = 2s``), else
    ``a = (s_+ + s_-) / 2h`` (then ``|s_+ − s_-| = 2s``), and the root is ``s/a``
    away towards the smaller of ``s_±``: one step is
    exact on a V, a few reach ``|t − c| ≈ PROJECT_DONE`` (unit-free) where
    :func:`refine` stops at ``σ_{r_g}/σ_1 < tol / 10``, ``|t − c|`` up to
    ``tol σ_1 / 10 a`` (1e-3 rad where ``a`` is small: two sets meeting).

    Args:
        robot: the robot; Q: ``(P, n)`` starting points (rad / length unit).
        j: the joint that moves, or ``(P,)`` joints, one per point.
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``(P, n)`` projected points; a row is NaN where no root is near along ``q_j``
        (a step longer than 0.5 unit-free, no slope, or an end point that is not
        singular: ``σ_{r_g}/σ_1 ≥ tol / 10``, as in :func:`refine`).
    """
    q = np.array(Q, dtype=float).reshape(-1, robot.n)
    h = PROJECT_STEP
    along = np.broadcast_to(np.asarray(j, dtype=int), (len(q),))
    e = np.zeros_like(q)
    e[np.arange(len(q)), along] = np.asarray(robot.joint_scale)[along]
    active = np.arange(len(q))
    for _ in range(PROJECT_ITERATIONS):
        if active.size == 0:
            break
        qa = q[active]
        ea = e[active]
        pts = np.concatenate([qa, qa + h * ea, qa - h * ea])
        _, s = ratio_and_sigma(robot, pts, rg, tol, backend)
        s0, sp, sm = s.reshape(3, -1)
        # |t − c| > h: s_+ + s_- = 2 s and |s_+ − s_-| = 2ah; below h the other way round.
        far = np.abs(sp + sm - 2 * s0) < np.abs(np.abs(sp - sm) - 2 * s0)
        a = np.where(far, np.abs(sp - sm), sp + sm) / (2 * h)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(sp < sm, 1.0, -1.0) * s0 / a
        bad = ~np.isfinite(t) | (np.abs(t) > 0.5)
        q[active[bad]] = np.nan
        good = ~bad
        q[active[good]] += t[good, None] * ea[good]
        active = active[good & (np.abs(t) > PROJECT_DONE) & (s0 > 0)]
    # A minimum of s above zero (no set along q_j) is where the steps stall, too.
    ok = np.all(np.isfinite(q), axis=1)
    ratio, _ = ratio_and_sigma(robot, q[ok], rg, tol, backend)
    q[np.flatnonzero(ok)[~(ratio < tol / 10)]] = np.nan
    return q
