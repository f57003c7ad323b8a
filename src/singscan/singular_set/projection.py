"""Gauss–Newton search for singular configurations, in unit-free joint coordinates
``x = q / joint_scale`` (see :mod:`singscan.clearance.distance`, which uses it to find the
nearest singularity).

The searches are generators that ask for the system at a point and receive it,
so that :func:`run_steps` can run many of them in step with one batched
Jacobian evaluation per round; each follows exactly the path it follows alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from singscan.kernels.reference import pinocchio_configurations
from singscan.measures.metrics import RANK_FLOOR
from singscan.model.robot import Robot

#: Largest Newton step (unit-free); longer steps are shortened to it.
MAX_STEP = 0.5
NEWTON_ITERATIONS = 40
SLIDE_ITERATIONS = 40
FD_STEP = 1e-7
#: Distance off the singular set at which its normal is estimated (unit-free).
NORMAL_OFFSET = 1e-4


class System(NamedTuple):
    """What a search receives at a point ``x`` (:meth:`SingularSearch.systems`)."""

    #: ``σ_1`` of the unit-free task Jacobian at ``x``.
    s1: float
    #: ``σ_{r_g}`` there.
    s: float
    #: The residual ``Nᵀ J(x)ᵀ u``, ``(n - r_g + 1,)``.
    r: np.ndarray
    #: Its forward-difference derivative ``∂r/∂x``, ``(n - r_g + 1, n)``.
    R: np.ndarray
    #: The minimum-norm least-squares solution of ``R Δ = r``, ``(n,)`` (the
    #: Gauss–Newton step is ``-step``); singular values of ``R`` at or below
    #: ``eps · max(shape) · ‖R‖₂`` count as zero, LAPACK ``gelsd``'s rule.
    step: np.ndarray
    #: Orthonormal rows spanning the row space of ``R`` (its right singular vectors
    #: with ``σ > 1e-9 ‖R‖₂``): the normal space of the set when ``x`` is next to it.
    normal: np.ndarray


def _min_norm_steps(R: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    """Minimum-norm solutions of ``R_i Δ = r_i`` and row-space bases of ``R_i``, from one
    stacked SVD ``R_i = U Σ Wᵀ``: ``Δ = W Σ⁺ Uᵀ r``.

    Args:
        R: ``(k, c, n)``; r: ``(k, c)``.

    Returns:
        ``(steps (k, n), rows)``; a point whose ``R`` or ``r`` is not finite gets a
        NaN step and no rows.
    """
    k, c, n = R.shape
    steps = np.full((k, n), np.nan)
    rows: list[np.ndarray] = [np.empty((0, n))] * k
    ok = np.isfinite(R).all(axis=(1, 2)) & np.isfinite(r).all(axis=1)
    if not ok.any():
        return steps, rows
    UR, sv, Wt = np.linalg.svd(R[ok], full_matrices=False)
    top = sv[:, :1]
    inv = np.where(sv > np.finfo(float).eps * max(c, n) * top, 1.0 / np.where(sv > 0, sv, 1.0), 0.0)
    coef = np.einsum("kdc,kd->kc", UR, r[ok]) * inv
    steps[ok] = np.einsum("kcn,kc->kn", Wt, coef)
    keep = sv > 1e-9 * np.maximum(top, 1e-300)
    for i, w, m in zip(np.flatnonzero(ok).tolist(), Wt, keep):
        rows[i] = w[m]
    return steps, rows


class SearchCut(Exception):
    """Thrown into a search whose budget ran out (:func:`run_within`)."""


class SingularSearch:
    """Gauss–Newton projection onto the singular set, in unit-free coordinates.

    With ``J = U Σ Vᵀ`` at the iterate, ``u = u_{r_g}`` and ``N = [v_{r_g} … v_n]``,
    the set is ``r(x) = Nᵀ J(x)ᵀ u = 0`` to first order (a component along
    ``v_1 … v_{r_g-1}`` is absorbed by turning ``u``): ``n - r_g + 1`` smooth
    conditions, ``r = (σ_{r_g}, 0, …)`` at the iterate.  The minimum-norm step
    ``Δx = -R⁺ r`` (``R = ∂r/∂x`` by forward differences) converges on sets of any
    codimension — a plain Newton step on ``σ_{r_g}``, whose graph is a cone there,
    oscillates on the singular sets of redundant arms.  The rows of ``R`` span the
    normal space of the set.
    """

    def __init__(self, robot: Robot, rg: int, tol: float) -> None:
        self.robot, self.rg, self.tol = robot, rg, tol
        self.scale = robot.joint_scale
        self.eye = np.eye(robot.n) * FD_STEP
        self._data = robot.model.createData()  # own workspace: the robot's is not ours

    def system(self, x: np.ndarray) -> System:
        """The :class:`System` at ``x``."""
        return self.systems([x])[0]

    def systems(self, xs: list[np.ndarray]) -> list[System]:
        """:meth:`system` at many points, every step batched: their Jacobians in one
        loop, the SVDs of ``J`` and of ``R`` in one call each.

        The numbers are those of one point at a time (a stacked SVD factors each
        matrix on its own, the contractions sum each point's terms in one fixed
        order), so a search's path does not depend on its company.
        """
        n, k, rg = self.robot.n, len(xs), self.rg
        X = np.empty((k, n + 1, n))
        X[:, 0] = xs
        X[:, 1:] = np.asarray(xs)[:, None, :] + self.eye
        Js = self._jacobians(X.reshape(k * (n + 1), n) * self.scale)
        Js = Js.reshape(k, n + 1, *Js.shape[1:])
        U, S, Vt = np.linalg.svd(Js[:, 0])
        # rows Nᵀ J(x_j)ᵀ u of every point and stencil point x_j (u = u_{r_g}, N = [v_{r_g} …]).
        Ju = np.einsum("kjmn,km->kjn", Js, U[:, :, rg - 1])
        r = np.einsum("kjn,kcn->kjc", Ju, Vt[:, rg - 1 :])
        r0 = r[:, 0]
        R = ((r[:, 1:] - r0[:, None, :]) / FD_STEP).transpose(0, 2, 1)
        steps, rows = _min_norm_steps(R, r0)
        return [
            System(float(S[i, 0]), float(S[i, rg - 1]), r0[i], R[i], steps[i], rows[i])
            for i in range(k)
        ]

    def _jacobians(self, Q: np.ndarray) -> np.ndarray:
        """The unit-free task Jacobians ``(N, m, n)`` at the rows of ``Q`` (rad / m).

        The numbers of :func:`singscan.kernels.jacobians_pinocchio`, without the
        placements it also returns: ~2 µs a row at any batch size, where the numpy
        chain kernel costs ~0.25 ms a call (more than a round of a few searches) and
        saves little on large rounds.
        """
        robot = self.robot
        model, data, fid, nv = robot.model, self._data, robot.frame_id, robot.model.nv
        J6 = np.empty((Q.shape[0], 6, nv))
        # Pinocchio hands one column back as a 6-vector (see kinematics.frame_jacobian).
        into = J6 if nv > 1 else J6[:, :, 0]
        jacobian, world = pin.computeFrameJacobian, pin.LOCAL_WORLD_ALIGNED
        for k, qk in enumerate(pinocchio_configurations(robot, Q)):
            into[k] = jacobian(model, data, qk, fid, world)
        return (
            J6[:, robot.rows][:, :, robot.idx_v]
            * robot.row_scale[:, None]
            * robot.joint_scale[None, None, :]
        )

    # The searches are generators: each ``yield x`` asks for :meth:`system` at x
    # and receives it, so that many of them can run in step (:func:`run_steps`).
    def normal_space_steps(self, x: np.ndarray, toward: np.ndarray) -> Steps:
        norm = _norm(toward)
        at = yield (x + NORMAL_OFFSET * toward / norm if norm > 0 else x)
        return at.normal

    def normal_space(self, x: np.ndarray, toward: np.ndarray) -> np.ndarray:
        """Orthonormal rows spanning the normal space of the set at a singular ``x``.

        Taken a short step off the set along ``toward``, where ``u_{r_g}`` is the lost
        direction even when the Jacobian has more rows than its generic rank.
        """
        return run_steps(self, [self.normal_space_steps(x, toward)])[0]

    def project_steps(self, x: np.ndarray) -> Steps:
        for _ in range(NEWTON_ITERATIONS):
            at = yield x
            if at.s <= self.tol / 10 * max(at.s1, RANK_FLOOR):
                return x
            step = at.step
            norm = _norm(step)
            if norm == 0.0 or not math.isfinite(norm):
                return None
            x = x - (step if norm <= MAX_STEP else step * (MAX_STEP / norm))
        return None

    def project(self, x: np.ndarray) -> np.ndarray | None:
        """Newton projection of ``x`` onto the set (``None``: no convergence)."""
        return run_steps(self, [self.project_steps(x)])[0]

    def slide_steps(self, x0: np.ndarray, xs: np.ndarray) -> Steps:
        """Move the singular point ``xs`` along the set towards ``x0`` while it gets closer.

        First in the tangent space (the offset minus its part in the normal space),
        which stays on a flat set exactly; failing that a step back towards ``x0``.
        """
        alpha, best = 0.5, _norm(xs - x0)
        try:
            for _ in range(SLIDE_ITERATIONS):
                if alpha < 1e-3 or best == 0.0:
                    break
                offset = x0 - xs
                W = yield from self.normal_space_steps(xs, offset)
                tangent = offset - W.T @ (W @ offset)
                improved = False
                for move in (tangent, offset):
                    y = yield from self.project_steps(xs + alpha * move)
                    if y is None:
                        continue
                    d = _norm(y - x0)
                    if d < best - 1e-12:
                        xs, best, improved = y, d, True
                        break
                alpha = min(1.0, alpha * 2) if improved else alpha / 2
        except SearchCut:  # out of budget: the closest singular point reached so far
            pass
        return xs

    def nearest_steps(self, x0: np.ndarray, x: np.ndarray) -> Steps:
        """Project ``x`` onto the set, then slide towards ``x0`` (``None``: no landing)."""
        xs = yield from self.project_steps(x)
        if xs is None:
            return None
        return (yield from self.slide_steps(x0, xs))


def _norm(v: np.ndarray) -> float:
    """``‖v‖₂`` as ``numpy.linalg.norm`` computes it for a real vector (``√(v·v)``),
    without its dispatch."""
    return math.sqrt(float(v.dot(v)))


#: A search of :class:`SingularSearch` as a generator (see :func:`run_steps`).
Steps = Generator[np.ndarray, System, Any]


def run_steps(search: SingularSearch, steps: list[Steps]) -> list[Any]:
    """Run searches in step: each round evaluates what every unfinished one asks for
    in one :meth:`SingularSearch.systems` call.  Each search follows exactly the path it
    follows alone (its numbers are computed row by row)."""
    return run_within(search, steps, None)[0]


def run_within(
    search: SingularSearch,
    steps: list[Steps],
    budget: int | None,
    tick: Callable[[int, int], None] | None = None,
) -> tuple[list[Any], bool]:
    """:func:`run_steps` with at most ``budget`` points evaluated (each point costs
    ``n + 1`` Jacobians: the point and its forward differences).

    A round that would pass the budget is not run: :class:`SearchCut` is thrown into
    every unfinished search instead, and a search that has landed on the set returns
    the closest point it reached (an unlanded one gives ``None``).  Up to the cut, the
    paths are those of :func:`run_steps`.

    Args:
        search: the search system.
        steps: the searches.
        budget: points to evaluate at most (``None``: no limit).
        tick: called with ``(points evaluated, budget or 0)`` after each round.

    Returns:
        ``(results, cut)``: each search's result, and whether the budget cut any.
    """
    out: list[Any] = [None] * len(steps)
    want: dict[int, np.ndarray] = {}
    for i, g in enumerate(steps):
        try:
            want[i] = next(g)
        except StopIteration as stop:
            out[i] = stop.value
    used, cut = 0, False
    while want:
        keys = list(want)
        if budget is not None and used + len(keys) > budget:
            cut = True
            for i in keys:
                try:
                    steps[i].throw(SearchCut())
                except StopIteration as stop:
                    out[i] = stop.value
                except SearchCut:
                    out[i] = None
            break
        answers = search.systems([want[i] for i in keys])
        used += len(keys)
        for i, answer in zip(keys, answers):
            try:
                want[i] = steps[i].send(answer)
            except StopIteration as stop:
                out[i] = stop.value
                del want[i]
        if tick is not None:
            tick(used, budget or 0)
    return out, cut


def run_groups(
    search: SingularSearch, groups: list[tuple[list[Steps], int | None]]
) -> list[tuple[list[Any], bool]]:
    """:func:`run_within` for several groups of searches at once, each with its own
    budget: every round evaluates what every unfinished search of every group
    asks for in one :meth:`SingularSearch.systems` call, and a group whose
    round would pass its budget is cut as :func:`run_within` cuts it.  Each
    group's results are those of :func:`run_within` on it alone (the numbers
    are computed row by row), in fewer, larger rounds.

    Args:
        search: the search system.
        groups: ``(searches, budget)`` pairs (budget ``None``: no limit).

    Returns:
        ``(results, cut)`` per group, in order.
    """
    out: list[list[Any]] = [[None] * len(steps) for steps, _ in groups]
    cut = [False] * len(groups)
    used = [0] * len(groups)
    want: list[dict[int, np.ndarray]] = []
    for g, (steps, _) in enumerate(groups):
        want.append({})
        for i, it in enumerate(steps):
            try:
                want[g][i] = next(it)
            except StopIteration as stop:
                out[g][i] = stop.value
    while any(want):
        asked: list[tuple[int, int]] = []
        for g, (steps, budget) in enumerate(groups):
            keys = list(want[g])
            if not keys:
                continue
            if budget is not None and used[g] + len(keys) > budget:
                cut[g] = True
                for i in keys:
                    try:
                        steps[i].throw(SearchCut())
                    except StopIteration as stop:
                        out[g][i] = stop.value
                    except SearchCut:
                        out[g][i] = None
                want[g] = {}
                continue
            used[g] += len(keys)
            asked += [(g, i) for i in keys]
        if not asked:
            break
        answers = search.systems([want[g][i] for g, i in asked])
        for (g, i), answer in zip(asked, answers):
            try:
                want[g][i] = groups[g][0][i].send(answer)
            except StopIteration as stop:
                out[g][i] = stop.value
                del want[g][i]
    return list(zip(out, cut))
