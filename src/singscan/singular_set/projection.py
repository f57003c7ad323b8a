"""Gauss–Newton search for singular configurations, in unit-free joint coordinates
``x = q / joint_scale`` (see :mod:`singscan.clearance.distance`, which uses it to find the
nearest singularity).

The searches are generators that ask for the system at a point and receive it,
so that :func:`run_steps` can run many of them in step with one batched
Jacobian evaluation per round; each follows exactly the path it follows alone.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any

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

    def system(self, x: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
        """``σ_1``, ``σ_{r_g}``, ``r`` and ``R`` at ``x``."""
        return self.systems([x])[0]

    def systems(self, xs: list[np.ndarray]) -> list[tuple[float, float, np.ndarray, np.ndarray]]:
        """:meth:`system` at many points: their Jacobians in one loop, their SVDs in one call.

        The numbers are those of one point at a time (a stacked SVD factors each
        matrix on its own), so a search's path does not depend on its company.
        """
        n, k = self.robot.n, len(xs)
        X = np.empty((k, n + 1, n))
        X[:, 0] = xs
        X[:, 1:] = np.asarray(xs)[:, None, :] + self.eye
        Js = self._jacobians(X.reshape(k * (n + 1), n) * self.scale)
        Js = Js.reshape(k, n + 1, *Js.shape[1:])
        U, S, Vt = np.linalg.svd(Js[:, 0])
        out = []
        for J, Uk, Sk, Vtk in zip(Js, U, S, Vt):
            u, N = Uk[:, self.rg - 1], Vtk[self.rg - 1 :].T
            r = np.einsum("kmn,m,nc->kc", J, u, N)  # rows: Nᵀ J(x_k)ᵀ u
            out.append((float(Sk[0]), float(Sk[self.rg - 1]), r[0], ((r[1:] - r[0]) / FD_STEP).T))
        return out

    def _jacobians(self, Q: np.ndarray) -> np.ndarray:
        """The unit-free task Jacobians ``(N, m, n)`` at the rows of ``Q`` (rad / m).

        The numbers of :func:`singscan.kernels.jacobians_pinocchio` (Pinocchio beats
        the compiled kernel on a few rows), without the placements it also returns.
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
        norm = float(np.linalg.norm(toward))
        _, _, _, R = yield (x + NORMAL_OFFSET * toward / norm if norm > 0 else x)
        _, sv, Wt = np.linalg.svd(R, full_matrices=False)
        return Wt[sv > 1e-9 * max(float(sv[0]), 1e-300)] if sv.size else Wt[:0]

    def normal_space(self, x: np.ndarray, toward: np.ndarray) -> np.ndarray:
        """Orthonormal rows spanning the normal space of the set at a singular ``x``.

        Taken a short step off the set along ``toward``, where ``u_{r_g}`` is the lost
        direction even when the Jacobian has more rows than its generic rank.
        """
        return run_steps(self, [self.normal_space_steps(x, toward)])[0]

    def project_steps(self, x: np.ndarray) -> Steps:
        for _ in range(NEWTON_ITERATIONS):
            s1, s, r, R = yield x
            if s <= self.tol / 10 * max(s1, RANK_FLOOR):
                return x
            step = np.linalg.lstsq(R, r, rcond=None)[0]
            norm = float(np.linalg.norm(step))
            if norm == 0.0 or not np.isfinite(norm):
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
        alpha, best = 0.5, float(np.linalg.norm(xs - x0))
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
                    d = float(np.linalg.norm(y - x0))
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


#: A search of :class:`SingularSearch` as a generator (see :func:`run_steps`).
Steps = Generator[np.ndarray, tuple[float, float, np.ndarray, np.ndarray], Any]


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
