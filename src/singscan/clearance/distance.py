"""Distance to the nearest singularity: a certified radius and the nearest one found.

Coordinates.  Distances are Euclidean in the unit-free joint coordinates
``x = q / joint_scale`` of :mod:`singscan.model.robot` (rad for revolute joints,
prismatic joints in units of the length scale ``ℓ``), so for an all-revolute
arm ``‖Δx‖`` is in radians and ``‖Δx‖·180/π`` in degrees.  ``J̃(x)`` is the
unit-free task Jacobian and ``s(x) = σ_{r_g}(J̃(x))``.

The certified radius (:mod:`singscan.clearance.radius`) is the guarantee; this module
finds the nearest singular configuration.

Nearest singularity found.  From ``x₀`` and a few perturbed starts, a
Gauss–Newton projection (:class:`singscan.singular_set.projection.SingularSearch`) lands on
the singular set; the
landed point then slides along the set towards ``x₀`` (a step along the
tangent part of the offset, or back towards ``x₀``, projected again and kept
when closer) until the offset is normal to the set.  The result is a *local*
nearest point: the closest singular configuration found, not a proven global
minimum (the certified radius is the guarantee).  Joint limits are not
imposed; the result says whether the point is within them.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from singscan._util.angles import wrap_joints
from singscan.classify.analysis import Analysis, Settings, analyze, generic_rank
from singscan.clearance.local_radius import local_radii
from singscan.clearance.radius import lipschitz_bound, sigmas
from singscan.exceptions import OptionError
from singscan.model.robot import Robot
from singscan.singular_set.families import Family
from singscan.singular_set.grouping import family_key
from singscan.singular_set.projection import SingularSearch, run_groups, run_within
from singscan.singular_set.refinement import Refined, normal_magnitudes

#: Perturbed starts of the nearest-singularity search, besides q itself.
DEFAULT_STARTS = 6
#: Radius of the perturbed starts (unit-free joint coordinates, rad).
START_RADIUS = 0.3
#: Work of the default search, in Jacobian columns: a point of the search costs its
#: ``n + 1`` Jacobians of ``n`` columns, so the default budget is
#: ``SEARCH_WORK / (n (n + 1))`` points (:func:`search_budget`).  A 6- or 7-joint arm
#: uses at most ~1 300 points (of 4 700 / 3 500 allowed) and is never cut; a 200-joint
#: chain, whose points cost ~300 ms each, gets the floor below.
SEARCH_WORK = 200_000
#: Fewest points the default budget allows: two rounds of every start.
MIN_ROUNDS = 2


def search_budget(robot: Robot, starts: int = DEFAULT_STARTS) -> int:
    """Points the default nearest-singularity search may evaluate on ``robot``.

    ``max(SEARCH_WORK // (n (n + 1)), MIN_ROUNDS · (starts + 1))``: the work of a point
    grows with the chain (``n + 1`` Jacobians, an SVD and a least-squares step of
    ``n`` columns), so the number of points shrinks with ``n²``.
    """
    n = robot.n
    return max(SEARCH_WORK // (n * (n + 1)), MIN_ROUNDS * (starts + 1))


@dataclass(frozen=True)
class Nearest:
    """The nearest singular configuration found from ``q`` (local search).

    Attributes:
        q: the singular configuration ``q_s`` (rad / m).
        delta: ``q_s - q`` with revolute differences wrapped to (-π, π] (rad / m).
        distance: ``‖Δx‖₂`` in unit-free joint coordinates (rad).
        family: its family label (``"wrist_2_joint = 0.000"``, or a surface).
        classification: ``boundary`` or ``interior`` (:func:`singscan.classify.analysis.analyze`).
        reason: the classification's explanation.
        within_limits: whether ``q_s`` is inside the joint limits.
    """

    q: np.ndarray
    delta: np.ndarray
    distance: float
    family: str
    classification: str
    reason: str
    within_limits: bool

    def moves(self, robot: Robot) -> list[dict[str, Any]]:
        """Joint moves ``q_s - q``, largest unit-free move first (joints that move at all)."""
        x = np.abs(self.delta / robot.joint_scale)
        top = float(x.max()) if x.size else 0.0
        order = np.argsort(-x, kind="stable")
        return [
            {
                "index": int(k),
                "joint": robot.joints[k],
                "delta": float(self.delta[k]),
                "delta_deg": None if robot.prismatic[k] else math.degrees(self.delta[k]),
                "share": float(x[k] / self.distance) if self.distance > 0 else 0.0,
            }
            for k in order
            if top > 0 and x[k] > 1e-9 * max(top, 1.0)
        ]

    def to_json(self, robot: Robot) -> dict[str, Any]:
        """The ``nearest`` object of the ``clearance`` report."""
        return {
            "q": self.q.tolist(),
            "delta": self.delta.tolist(),
            "distance": self.distance,
            "distance_deg": math.degrees(self.distance) if in_degrees(robot) else None,
            "moves": self.moves(robot),
            "family": self.family,
            "classification": self.classification,
            "reason": self.reason,
            "within_limits": self.within_limits,
            "local": True,
        }


@dataclass(frozen=True)
class Clearance:
    """How far ``q`` is from a singularity.

    Attributes:
        q: the configuration (rad / m).
        sigma: ``σ_{r_g}`` of the unit-free Jacobian at ``q``.
        lipschitz: the bound ``L`` of the robot (see the module docstring).
        radius: certified singularity-free radius ``r(q)`` (unit-free, rad).
        nearest: the nearest singularity found, or ``None`` (none found / not searched).
        searched: whether the nearest-singularity search ran.
        cut: whether the search ran out of its budget (then ``nearest`` is the
            closest singular configuration reached before the cut, or ``None``).
        budget: points the search could evaluate (``None``: no limit, or no search).
    """

    q: np.ndarray
    sigma: float
    lipschitz: float
    radius: float
    nearest: Nearest | None
    searched: bool
    cut: bool = False
    budget: int | None = None

    def to_json(self, robot: Robot) -> dict[str, Any]:
        """The ``clearance`` object of ``singscan check --json``."""
        deg = in_degrees(robot)
        near = self.nearest
        return {
            "sigma_min": self.sigma,
            "lipschitz": self.lipschitz,
            "certified_radius": self.radius,
            "certified_radius_deg": math.degrees(self.radius) if deg else None,
            "searched": self.searched,
            "search_cut": self.cut,
            "search_budget": self.budget,
            "nearest": None if near is None else near.to_json(robot),
        }

    def describe(self, robot: Robot) -> str:
        """One line: ``no singularity within 4.1° (certified); nearest found 11.3° away (…)``."""
        if not math.isfinite(self.radius):
            return "no singularity at any distance (certified: the singular values never change)"
        text = f"no singularity within {angle_text(robot, self.radius)} (certified)"
        near = self.nearest
        if near is None:
            if self.cut:
                return text + f"; no singular configuration found ({self.cut_text()})"
            return text + ("; no singular configuration found nearby" if self.searched else "")
        if near.distance == 0.0:
            return f"singular here: {near.family} ({near.classification})"
        moved = ", ".join(
            f"{j['joint']} {_signed(robot, j['index'], j['delta'])}" for j in near.moves(robot)[:3]
        )
        limits = "" if near.within_limits else ", outside the joint limits"
        cut = f"; {self.cut_text()}" if self.cut else ""
        return (
            f"{text}; nearest found {angle_text(robot, near.distance)} away "
            f"({near.family}, {near.classification}{limits}; moving {moved}{cut})"
        )

    def cut_text(self) -> str:
        """``search cut after its budget of 14 points``."""
        return f"search cut after its budget of {self.budget} points"


def in_degrees(robot: Robot) -> bool:
    """Distances are shown in degrees when every moving joint is revolute."""
    return not bool(np.any(robot.prismatic))


def angle_text(robot: Robot, x: float) -> str:
    if in_degrees(robot):
        return f"{math.degrees(x):.3g}°"
    return f"{x:.3g} (unit-free: rad, prismatic joints in units of {robot.length_scale:.3g})"


def _signed(robot: Robot, k: int, delta: float) -> str:
    if robot.prismatic[k]:
        return f"{delta:+.3g}"
    return f"{math.degrees(delta):+.3g}°"


def _wrap(robot: Robot, delta: np.ndarray) -> np.ndarray:
    return wrap_joints(robot.prismatic, delta)


def family_label(robot: Robot, q: np.ndarray, rg: int, tol: float) -> str:
    """The family a singular configuration belongs to, labelled as ``singscan sweep`` does."""
    normal = normal_magnitudes(robot, q, rg, tol)
    key, fixed, names = family_key(
        robot, Refined(q=q, normal=normal, sample=0, singular_sample=True), rg, tol
    )
    return Family(key, fixed, names).label(robot)


def nearest_singularity(
    robot: Robot,
    q: Any,
    settings: Settings | None = None,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
) -> Nearest | None:
    """The nearest singular configuration found from ``q`` (a local search, no budget).

    Args:
        robot: the robot.
        q: one value per moving joint (rad / m).
        settings: tolerances (``tol``) and the classification probe.
        starts: perturbed starts besides ``q`` (≥ 0).
        seed: seed of the perturbations.

    Returns:
        The closest singular configuration reached from any start, classified, or
        ``None`` when no start reached the singular set.

    Raises:
        OptionError: ``starts`` is negative.
    """
    return nearest_within(robot, q, settings, starts, seed, None)[0]


def nearest_within(
    robot: Robot,
    q: Any,
    settings: Settings | None = None,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    budget: int | None = None,
    tick: Callable[[int, int], None] | None = None,
) -> tuple[Nearest | None, bool]:
    """:func:`nearest_singularity` with at most ``budget`` points evaluated.

    Args:
        robot, q, settings, starts, seed: as :func:`nearest_singularity`.
        budget: points the search may evaluate (``None``: no limit); see
            :func:`search_budget` for the default of ``check``.
        tick: progress callback ``(points evaluated, budget)``.

    Returns:
        ``(nearest, cut)``: the closest singular configuration reached (or ``None``)
        and whether the budget cut the search.

    Raises:
        OptionError: ``starts`` is negative, or ``budget`` is not a positive integer.
    """
    settings = settings or Settings()
    if budget is not None and (
        isinstance(budget, bool) or not isinstance(budget, int) or budget < 1
    ):
        raise OptionError(
            f"{{budget}} must be a positive integer, got {budget!r}", parameter="budget"
        )
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 0:
        raise OptionError(
            f"{{starts}} must be a non-negative integer, got {starts!r}", parameter="starts"
        )
    q = robot.check_q(q)
    found, cut = nearest_search(robot, q, settings, starts, seed, budget, tick)
    if found is None:
        return None, cut
    return nearest_of(robot, q, found, settings, analyze(robot, found[1], settings)), cut


def nearest_search(
    robot: Robot,
    q: np.ndarray,
    settings: Settings,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    budget: int | None = None,
    tick: Callable[[int, int], None] | None = None,
) -> tuple[tuple[float, np.ndarray] | None, bool]:
    """The search of :func:`nearest_within` without the analysis of what it found.

    Returns:
        ``((distance, q_s), cut)``: the closest singular configuration reached
        (unit-free distance, rad / m), or ``None``; and whether the budget cut
        the search.  :func:`nearest_of` turns it into a :class:`Nearest`.
    """
    return nearest_searches(robot, [q], settings, [budget], starts, seed, tick)[0]


def nearest_searches(
    robot: Robot,
    qs: list[np.ndarray],
    settings: Settings,
    budgets: list[int | None],
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    tick: Callable[[int, int], None] | None = None,
) -> list[tuple[tuple[float, np.ndarray] | None, bool]]:
    """:func:`nearest_search` from each of ``qs``, each with its budget, run in
    step (:func:`singscan.singular_set.projection.run_groups`): the results of one search at
    a time, in fewer rounds.  ``tick`` only for a single search."""
    rg = generic_rank(robot, settings.tol)
    search = SingularSearch(robot, rg, settings.tol)
    dirs = np.random.default_rng(seed).standard_normal((starts, robot.n))
    dirs /= np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-12)
    x0s = [q / robot.joint_scale for q in qs]
    groups = [
        [search.nearest_steps(x0, x) for x in [x0, *(x0 + START_RADIUS * d for d in dirs)]]
        for x0 in x0s
    ]
    if len(groups) == 1:
        ran = [run_within(search, groups[0], budgets[0], tick)]
    else:
        ran = run_groups(search, list(zip(groups, budgets)))
    out: list[tuple[tuple[float, np.ndarray] | None, bool]] = []
    for x0, (found, cut) in zip(x0s, ran):
        best: tuple[float, np.ndarray] | None = None
        for xs in found:
            if xs is None:
                continue
            d = float(
                np.linalg.norm(_wrap(robot, (xs - x0) * robot.joint_scale) / robot.joint_scale)
            )
            if best is None or d < best[0]:
                best = (d, xs)
        out.append(((None if best is None else (best[0], best[1] * robot.joint_scale)), cut))
    return out


def nearest_of(
    robot: Robot,
    q: np.ndarray,
    found: tuple[float, np.ndarray],
    settings: Settings,
    a: Analysis,
) -> Nearest:
    """The :class:`Nearest` of a search from ``q`` that found ``found`` (see
    :func:`nearest_search`), ``a`` the analysis of its configuration (so that
    a caller can analyse many together, :func:`singscan.classify.analysis.analyze_many`)."""
    distance, qs = found
    rg = generic_rank(robot, settings.tol)
    return Nearest(
        q=qs,
        delta=_wrap(robot, qs - q),
        distance=distance,
        family=family_label(robot, qs, rg, settings.tol),
        classification=a.classification.kind,
        reason=a.classification.reason,
        within_limits=not a.outside_limits,
    )


def clearance(
    robot: Robot,
    q: Any,
    settings: Settings | None = None,
    search: bool = True,
    starts: int = DEFAULT_STARTS,
    budget: int | None | str = "auto",
    tick: Callable[[int, int], None] | None = None,
) -> Clearance:
    """Certified radius at ``q`` and, with ``search``, the nearest singularity found.

    Args:
        robot: the robot.
        q: one value per moving joint (rad / m).
        settings: tolerances.
        search: run the nearest-singularity search.
        starts: perturbed starts of the search.
        budget: points the search may evaluate: ``"auto"`` (:func:`search_budget`,
            which shrinks with the chain's length), a positive integer, or ``None``
            (no limit).
        tick: progress callback of the search ``(points evaluated, budget)``.

    Returns:
        The :class:`Clearance` of ``q``.
    """
    settings = settings or Settings()
    q = robot.check_q(q)
    rg = generic_rank(robot, settings.tol)
    s1, s = sigmas(robot, q[None], rg)
    radius = float(local_radii(robot, q[None], settings.tol, rg)[0])
    if budget == "auto":
        budget = search_budget(robot, starts) if isinstance(starts, int) else None
    elif isinstance(budget, str):
        raise OptionError(
            f"{{budget}} must be 'auto', a positive integer or None, got {budget!r}",
            parameter="budget",
        )
    nearest, cut = (
        nearest_within(robot, q, settings, starts, 0, budget, tick) if search else (None, False)
    )
    return Clearance(
        q,
        float(s[0]),
        lipschitz_bound(robot),
        radius,
        nearest,
        search,
        cut,
        budget if search else None,
    )


def project_to_singular(
    robot: Robot, q: Any, settings: Settings | None = None
) -> np.ndarray | None:
    """Newton projection of ``q`` onto the singular set ``σ_{r_g} = 0`` (no joint limits).

    Args:
        robot: the robot.
        q: one value per moving joint (rad / m).
        settings: tolerances (``tol``: the set is ``σ_{r_g} ≤ tol/10 · σ_1``).

    Returns:
        A singular configuration (rad / m), or ``None`` when the projection does not converge.
    """
    settings = settings or Settings()
    q = robot.check_q(q)
    search = SingularSearch(robot, generic_rank(robot, settings.tol), settings.tol)
    x = search.project(q / robot.joint_scale)
    return None if x is None else x * robot.joint_scale


def normal_direction(
    robot: Robot, qs: np.ndarray, rng: np.random.Generator, settings: Settings | None = None
) -> np.ndarray:
    """A unit normal of the singular set at ``qs`` (unit-free joint coordinates).

    For a hypersurface the normal (up to sign); for a set of higher codimension
    (redundant arms) a random direction of its normal space.
    """
    settings = settings or Settings()
    search = SingularSearch(robot, generic_rank(robot, settings.tol), settings.tol)
    W = search.normal_space(qs / robot.joint_scale, rng.standard_normal(robot.n))
    d = rng.standard_normal(W.shape[0]) @ W if W.shape[0] else rng.standard_normal(robot.n)
    return d / np.linalg.norm(d)
