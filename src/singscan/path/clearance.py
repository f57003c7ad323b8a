"""Certified clearance of a joint path: how close it comes to a singularity, at worst.

The certified radius ``r(q)`` of :mod:`singscan.clearance.radius` is 1-Lipschitz in the
unit-free joint coordinates, so on the straight segment between two checked
points at distance ``d`` it stays above ``(r_1 + r_2 - d)/2``.  The intervals
whose bound is below the lowest checked radius are halved :data:`PATH_DEPTH`
times; the lowest bound left is a lower bound of ``r`` over the whole path: no
singular configuration is closer to any point of it.  From the lowest point,
the nearest singularity found (:mod:`singscan.clearance.distance`) says how far the
path actually is from one there.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from singscan.classify.analysis import Settings, generic_rank
from singscan.clearance.distance import (
    Nearest,
    angle_text,
    in_degrees,
    nearest_within,
    search_budget,
)
from singscan.clearance.radius import lipschitz_bound, radii, radii_from_sigmas
from singscan.exceptions import OptionError
from singscan.kernels import fast_measures, jacobians
from singscan.model.robot import Robot
from singscan.path.line import Line
from singscan.path.measures import CHUNK

#: Halvings of the intervals between checked points that may hold the lowest clearance.
PATH_DEPTH = 6
#: Relative error allowed for σ from the Gram screen (5e-8 promised, see
#: :mod:`singscan.kernels.screen`), and an absolute floor (unit-free σ).
SIGMA_SLACK, SIGMA_FLOOR = 1e-7, 1e-12


@dataclass(frozen=True)
class PathClearance:
    """Certified clearance of a whole joint path (waypoints and the segments between).

    Attributes:
        radius: a lower bound of the certified radius over every point of the path
            (unit-free, rad): no singular configuration is closer to the path.
        s: path parameter where the bound is lowest; q: the configuration there.
        nearest: the nearest singularity found from ``q`` (or ``None``).
        margin: the required clearance (unit-free, rad) or ``None``.
        cut: whether the search ran out of its budget (then ``nearest`` is the
            closest singular configuration reached before the cut, or ``None``).
        budget: points the search could evaluate (``None``: no limit, or no search).
    """

    radius: float
    s: float
    segment: int | None
    t: float | None
    q: np.ndarray
    nearest: Nearest | None
    searched: bool
    margin: float | None
    cut: bool = False
    budget: int | None = None

    @property
    def below_margin(self) -> bool:
        """The path is not certified to keep ``margin`` away from every singularity."""
        return self.margin is not None and self.radius < self.margin

    def to_json(self, robot: Robot) -> dict[str, Any]:
        """The ``clearance`` object of ``singscan path --json``."""
        deg = in_degrees(robot)
        return {
            "certified_radius": self.radius,
            "certified_radius_deg": math.degrees(self.radius) if deg else None,
            "s": self.s,
            "segment": self.segment,
            "t": self.t,
            "q": self.q.tolist(),
            "searched": self.searched,
            "search_cut": self.cut,
            "search_budget": self.budget,
            "nearest": None if self.nearest is None else self.nearest.to_json(robot),
            "margin": self.margin,
            "margin_deg": math.degrees(self.margin) if self.margin is not None else None,
            "below_margin": self.below_margin,
        }

    def describe(self, robot: Robot) -> str:
        """One line for the ``path`` panel."""
        where = f" (segment {self.segment}, t = {self.t:.3f})" if self.segment is not None else ""
        if self.radius == 0.0:
            return f"the path reaches a singular configuration{where}"
        if not math.isfinite(self.radius):
            return "no singularity at any distance (certified: the singular values never change)"
        text = f"no singularity within {angle_text(robot, self.radius)} of the path (certified)"
        if self.segment is not None:
            text += f", lowest on segment {self.segment} at t = {self.t:.3f}"
        near = self.nearest
        if near is not None:
            text += (
                f"; nearest found {angle_text(robot, near.distance)} from there "
                f"({near.family}, {near.classification})"
            )
        if self.cut:
            text += f"; search cut after its budget of {self.budget} points"
        return text


class ClearanceScan:
    """The certified clearance of a path, computed block by block of checked points.

    Each block's intervals are halved (:data:`PATH_DEPTH` times) against the
    lowest radius found so far on the whole path; a block whose survivors
    still have a lower bound keeps it.  The result is the lowest of those
    bounds and of the radii found, so memory does not grow with the path and
    a path of one block gets exactly the whole-path bound.
    """

    def __init__(self, robot: Robot, settings: Settings, margin: float | None) -> None:
        if margin is not None and not (
            isinstance(margin, (int, float)) and math.isfinite(margin) and margin > 0
        ):
            raise OptionError(f"margin must be a positive number (rad), got {margin!r}")
        self.robot, self.settings, self.margin = robot, settings, margin
        self.rg = generic_rank(robot, settings.tol)
        self.best = (math.inf, 0.0, np.zeros(robot.n))  # lowest radius found: (r, s, q)
        self.bound: tuple[float, float, np.ndarray] | None = None  # lowest bound left

    def _radius(self, line: Line, params: np.ndarray) -> np.ndarray:
        out = np.empty(params.size)
        for a in range(0, params.size, CHUNK):
            Q = line.q_many(params[a : a + CHUNK])
            out[a : a + CHUNK] = radii(self.robot, Q, self.settings.tol, self.rg)
        return out

    def _fast(self, s1: np.ndarray, srg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Radii from screened σ and a bound of their error (0 where not finite)."""
        tol = self.settings.tol
        fast = radii_from_sigmas(self.robot, s1, srg, tol)
        with np.errstate(divide="ignore", invalid="ignore"):
            err = (SIGMA_SLACK * (s1 + srg) + SIGMA_FLOOR) / (
                (1.0 + tol) * lipschitz_bound(self.robot)
            )
        return fast, np.where(np.isfinite(fast), err, 0.0)

    def _fast_radius(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_fast` at the configurations ``Q``."""
        s1, srg = np.empty(len(Q)), np.empty(len(Q))
        for a in range(0, len(Q), CHUNK):
            J, _, _ = jacobians(self.robot, Q[a : a + CHUNK], self.settings.backend)
            s1[a : a + CHUNK], srg[a : a + CHUNK], _, _ = fast_measures(
                J, self.rg, self.settings.tol, backend=self.settings.backend
            )
        return self._fast(s1, srg)

    def advance(
        self,
        line: Line,
        S: np.ndarray,
        sigmas: tuple[np.ndarray, np.ndarray] | None = None,
        Q: np.ndarray | None = None,
    ) -> tuple[tuple[float, float, np.ndarray], tuple[float, float, np.ndarray] | None]:
        """The state after the checked points ``S`` (increasing path parameters on
        ``line``), without taking it (:meth:`commit` does; :meth:`add` does both).

        Args:
            line: the joint path.
            S: the checked points' path parameters.
            Q: ``line.q_many(S)``, when the caller has it already.
            sigmas: ``(σ_1, σ_{r_g})`` at ``S`` from the batched screen
                (:func:`singscan.kernels.fast_measures`), if at hand.  The radii
                are then screened values with a bound of their error (the
                midpoints' too, from the batched kernels), and a radius is
                computed exactly (Pinocchio and an SVD, as without ``sigmas``)
                only where a decision of the halving depends on it: the lowest
                point, an interval the bound neither keeps nor drops for sure,
                the lowest bound left.  So every decision, and the result, is
                the one the exact radii give.
        """
        best, bound = self.best, self.bound
        exact = sigmas is None

        def found(r: float, s: float) -> None:
            nonlocal best
            if r < best[0]:
                best = (r, s, line.q(s))

        def settle(s: np.ndarray, r: np.ndarray, e: np.ndarray, m: np.ndarray) -> None:
            """Exact radii in place where ``m`` and not exact yet."""
            m = m & (e > 0)
            if m.any():
                r[m] = self._radius(line, s[m])
                e[m] = 0.0

        def lowest(s: np.ndarray, r: np.ndarray, e: np.ndarray) -> int:
            """Index of the exact lowest radius (the first of equals, as argmin)."""
            settle(s, r, e, r - e <= np.min(r + e))
            cand = np.flatnonzero(e == 0)
            cand = cand[r[cand] <= np.min(r[cand])]
            return int(cand[0])

        S = np.asarray(S, dtype=float)
        scale = self.robot.joint_scale
        if exact:
            R, E = self._radius(line, S), np.zeros(S.size)
        else:
            R, E = self._fast(*sigmas)  # type: ignore[misc]
        # A point can lower ``best`` only if its radius can be below it: exact
        # radii are computed for the lowest only then (found changes nothing else).
        if S.size and np.min(R - E) < best[0]:
            k = lowest(S, R, E)
            found(float(R[k]), float(S[k]))
        Q = line.q_many(S) if Q is None else Q
        # The intervals' ends, their configurations (carried, not recomputed:
        # line.q_many is elementwise), radii and radius errors.
        lo, hi, qlo, qhi, rlo, rhi = S[:-1], S[1:], Q[:-1], Q[1:], R[:-1], R[1:]
        elo, ehi = E[:-1].copy(), E[1:].copy()
        rlo, rhi = rlo.copy(), rhi.copy()
        for depth in range(PATH_DEPTH + 1):
            d = np.linalg.norm((qhi - qlo) / scale, axis=1)
            low = np.maximum(0.0, (rlo - elo + rhi - ehi - d) / 2)
            high = np.maximum(0.0, (rlo + elo + rhi + ehi - d) / 2)
            unsure = (low < best[0]) & ~(high < best[0])
            settle(lo, rlo, elo, unsure)
            settle(hi, rhi, ehi, unsure)
            lb = np.maximum(0.0, (rlo + rhi - d) / 2)
            keep = np.where(unsure, lb < best[0], high < best[0])
            lo, hi, qlo, qhi, rlo, rhi, elo, ehi = (
                x[keep] for x in (lo, hi, qlo, qhi, rlo, rhi, elo, ehi)
            )
            if lo.size == 0:
                break
            if depth == PATH_DEPTH:
                d = np.linalg.norm((qhi - qlo) / scale, axis=1)
                low = np.maximum(0.0, (rlo - elo + rhi - ehi - d) / 2)
                high = np.maximum(0.0, (rlo + elo + rhi + ehi - d) / 2)
                cand = low <= np.min(high)
                settle(lo, rlo, elo, cand)
                settle(hi, rhi, ehi, cand)
                lb = np.maximum(0.0, (rlo + rhi - d) / 2)
                j = int(np.flatnonzero(cand)[np.argmin(lb[cand])])
                if bound is None or lb[j] < bound[0]:
                    at = float(lo[j] if rlo[j] <= rhi[j] else hi[j])
                    bound = (float(lb[j]), at, line.q(at))
                break
            mid = (lo + hi) / 2
            qm = line.q_many(mid)
            if exact:
                rm, em = self._radius(line, mid), np.zeros(mid.size)
            else:
                rm, em = self._fast_radius(qm)
            if np.min(rm - em) < best[0]:
                j = lowest(mid, rm, em)
                found(float(rm[j]), float(mid[j]))
            lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
            qlo, qhi = np.concatenate([qlo, qm]), np.concatenate([qm, qhi])
            rlo, rhi = np.concatenate([rlo, rm]), np.concatenate([rm, rhi])
            elo, ehi = np.concatenate([elo, em]), np.concatenate([em, ehi])
        return best, bound

    def commit(
        self,
        state: tuple[tuple[float, float, np.ndarray], tuple[float, float, np.ndarray] | None],
    ) -> None:
        """Take a state :meth:`advance` returned."""
        self.best, self.bound = state

    def add(self, line: Line, S: np.ndarray) -> None:
        """Take the checked points ``S`` (increasing path parameters on ``line``)."""
        self.commit(self.advance(line, S))

    def lowest(self) -> tuple[float, float, np.ndarray]:
        """``(radius, s, q)``: the lowest bound of the path taken so far, and where."""
        low = self.best
        if self.bound is not None and self.bound[0] < low[0]:
            low = self.bound
        return low

    def budget(self, budget: int | None | str = "auto") -> int | None:
        """The nearest search's budget: ``"auto"`` resolved, else as given.

        Raises:
            OptionError: a string other than ``"auto"``.
        """
        if budget == "auto":
            return search_budget(self.robot)
        if isinstance(budget, str):
            raise OptionError(
                f"{{budget}} must be 'auto', a positive integer or None, got {budget!r}",
                parameter="budget",
            )
        return budget

    def result(
        self,
        waypoints: int,
        search: bool = True,
        budget: int | None | str = "auto",
        tick: Callable[[int, int], None] | None = None,
        found: tuple[Nearest | None, bool] | None = None,
    ) -> PathClearance:
        """The clearance of the path taken so far, of ``waypoints`` waypoints.

        Args:
            waypoints: the number of waypoints of the path (for segment and t).
            search: search for the nearest singularity from the lowest point.
            budget: points the search may evaluate: ``"auto"``
                (:func:`singscan.clearance.distance.search_budget`, the budget of ``check``,
                which shrinks with the chain's length), a positive integer, or
                ``None`` (no limit).
            tick: progress callback of the search ``(points evaluated, budget)``.
            found: the search's outcome ``(nearest, cut)`` when done already
                (:meth:`lowest` is where it starts; many paths are searched
                and their findings analysed together, :mod:`singscan.path.many`).
        """
        radius, best_s, q = self.lowest()
        budget = self.budget(budget)
        if not search:
            nearest, cut = None, False
        elif found is not None:
            nearest, cut = found
        else:
            nearest, cut = nearest_within(self.robot, q, self.settings, budget=budget, tick=tick)
        seg = min(int(math.floor(best_s)), waypoints - 2) if waypoints > 1 else None
        t = best_s - seg if seg is not None else None
        return PathClearance(
            radius,
            best_s,
            seg,
            t,
            q,
            nearest,
            search,
            self.margin,
            cut,
            budget if search else None,
        )


def path_clearance(
    robot: Robot,
    points: np.ndarray,
    s: np.ndarray,
    settings: Settings | None = None,
    margin: float | None = None,
    search: bool = True,
) -> PathClearance:
    """Certified clearance along the straight joint segments through ``points``.

    ``r`` is 1-Lipschitz in ``x``, so between checked points ``j, j+1`` at
    distance ``d`` it stays above ``(r_j + r_{j+1} - d)/2``; intervals whose bound
    is below the lowest checked radius are halved :data:`PATH_DEPTH` times.
    (:func:`singscan.path.check.check_path` with ``clearance=True`` computes the same
    block by block, on a trajectory of any length.)

    Args:
        robot: the robot.
        points: ``(K, n)`` waypoints (rad / m).
        s: increasing path parameters of the checked points in ``[0, K-1]``
            (waypoint ``i`` at ``s = i``), such as
            :func:`singscan.path.search.checked_parameters` gives.
        settings: tolerances.
        margin: required clearance (unit-free, rad), or ``None``.
        search: search for the nearest singularity from the lowest point.

    Returns:
        The :class:`PathClearance`.

    Raises:
        OptionError: ``margin`` is not a positive number.
    """
    scan = ClearanceScan(robot, settings or Settings(), margin)
    P = np.atleast_2d(np.asarray(points, dtype=float))
    scan.add(Line(P, robot.joint_scale), np.asarray(s, dtype=float))
    return scan.result(P.shape[0], search)
