"""Distance to the nearest singularity: a certified radius and the nearest one found.

Coordinates.  Distances are Euclidean in the unit-free joint coordinates
``x = q / joint_scale`` of :mod:`singscan.robot` (rad for revolute joints,
prismatic joints in units of the length scale ``ℓ``), so for an all-revolute
arm ``‖Δx‖`` is in radians and ``‖Δx‖·180/π`` in degrees.  ``J̃(x)`` is the
unit-free task Jacobian and ``s(x) = σ_{r_g}(J̃(x))``.

The certified radius (:mod:`singscan.radius`) is the guarantee; this module
finds the nearest singular configuration.

Nearest singularity found.  From ``x₀`` and a few perturbed starts, a
Gauss–Newton projection (see :class:`_Search`) lands on the singular set; the
landed point then slides along the set towards ``x₀`` (a step along the
tangent part of the offset, or back towards ``x₀``, projected again and kept
when closer) until the offset is normal to the set.  The result is a *local*
nearest point: the closest singular configuration found, not a proven global
minimum (the certified radius is the guarantee).  Joint limits are not
imposed; the result says whether the point is within them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import Settings, analyze, generic_rank
from .exceptions import OptionError
from .families import Family
from .grouping import family_key
from .metrics import RANK_FLOOR
from .radius import lipschitz_bound, radii, sigmas
from .robot import Robot
from .singular_set import Refined, normal_magnitudes

#: Perturbed starts of the nearest-singularity search, besides q itself.
DEFAULT_STARTS = 6
#: Radius of the perturbed starts (unit-free joint coordinates, rad).
START_RADIUS = 0.3
#: Largest Newton step (unit-free); longer steps are shortened to it.
MAX_STEP = 0.5
NEWTON_ITERATIONS = 40
SLIDE_ITERATIONS = 40
FD_STEP = 1e-7
#: Distance off the singular set at which its normal is estimated (unit-free).
NORMAL_OFFSET = 1e-4


@dataclass(frozen=True)
class Nearest:
    """The nearest singular configuration found from ``q`` (local search).

    Attributes:
        q: the singular configuration ``q_s`` (rad / m).
        delta: ``q_s - q`` with revolute differences wrapped to (-π, π] (rad / m).
        distance: ``‖Δx‖₂`` in unit-free joint coordinates (rad).
        family: its family label (``"wrist_2_joint = 0.000"``, or a surface).
        classification: ``boundary`` or ``interior`` (:func:`singscan.analysis.analyze`).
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
    """

    q: np.ndarray
    sigma: float
    lipschitz: float
    radius: float
    nearest: Nearest | None
    searched: bool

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
            "nearest": None if near is None else near.to_json(robot),
        }

    def describe(self, robot: Robot) -> str:
        """One line: ``no singularity within 4.1° (certified); nearest found 11.3° away (…)``."""
        if not math.isfinite(self.radius):
            return "no singularity at any distance (certified: the singular values never change)"
        text = f"no singularity within {angle_text(robot, self.radius)} (certified)"
        near = self.nearest
        if near is None:
            return text + ("; no singular configuration found nearby" if self.searched else "")
        if near.distance == 0.0:
            return f"singular here: {near.family} ({near.classification})"
        moved = ", ".join(
            f"{j['joint']} {_signed(robot, j['index'], j['delta'])}" for j in near.moves(robot)[:3]
        )
        limits = "" if near.within_limits else ", outside the joint limits"
        return (
            f"{text}; nearest found {angle_text(robot, near.distance)} away "
            f"({near.family}, {near.classification}{limits}; moving {moved})"
        )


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
    wrapped = (delta + math.pi) % (2 * math.pi) - math.pi
    return np.where(robot.prismatic, delta, wrapped)


class _Search:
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

    def system(self, x: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
        """``σ_1``, ``σ_{r_g}``, ``r`` and ``R`` at ``x``."""
        X = np.vstack([x, x + self.eye]) * self.scale
        J = np.stack([self.robot.jacobian(q) for q in X])
        U, S, Vt = np.linalg.svd(J[0])
        u, N = U[:, self.rg - 1], Vt[self.rg - 1 :].T
        r = np.einsum("kmn,m,nc->kc", J, u, N)  # rows: Nᵀ J(x_k)ᵀ u
        return float(S[0]), float(S[self.rg - 1]), r[0], ((r[1:] - r[0]) / FD_STEP).T

    def gradient(self, x: np.ndarray) -> tuple[float, float, np.ndarray]:
        """``σ_1``, ``σ_{r_g}`` and the gradient of the signed ``σ_{r_g}`` at ``x``."""
        s1, s, _, R = self.system(x)
        return s1, s, R[0]

    def normal_space(self, x: np.ndarray, toward: np.ndarray) -> np.ndarray:
        """Orthonormal rows spanning the normal space of the set at a singular ``x``.

        Taken a short step off the set along ``toward``, where ``u_{r_g}`` is the lost
        direction even when the Jacobian has more rows than its generic rank.
        """
        norm = float(np.linalg.norm(toward))
        _, _, _, R = self.system(x + NORMAL_OFFSET * toward / norm if norm > 0 else x)
        _, sv, Wt = np.linalg.svd(R, full_matrices=False)
        return Wt[sv > 1e-9 * max(float(sv[0]), 1e-300)] if sv.size else Wt[:0]

    def project(self, x: np.ndarray) -> np.ndarray | None:
        for _ in range(NEWTON_ITERATIONS):
            s1, s, r, R = self.system(x)
            if s <= self.tol / 10 * max(s1, RANK_FLOOR):
                return x
            step = np.linalg.lstsq(R, r, rcond=None)[0]
            norm = float(np.linalg.norm(step))
            if norm == 0.0 or not np.isfinite(norm):
                return None
            x = x - (step if norm <= MAX_STEP else step * (MAX_STEP / norm))
        return None

    def slide(self, x0: np.ndarray, xs: np.ndarray) -> np.ndarray:
        """Move the singular point ``xs`` along the set towards ``x0`` while it gets closer.

        First in the tangent space (the offset minus its part in the normal space),
        which stays on a flat set exactly; failing that a step back towards ``x0``.
        """
        alpha, best = 0.5, float(np.linalg.norm(xs - x0))
        for _ in range(SLIDE_ITERATIONS):
            if alpha < 1e-3 or best == 0.0:
                break
            offset = x0 - xs
            W = self.normal_space(xs, offset)
            tangent = offset - W.T @ (W @ offset)
            improved = False
            for move in (tangent, offset):
                y = self.project(xs + alpha * move)
                if y is None:
                    continue
                d = float(np.linalg.norm(y - x0))
                if d < best - 1e-12:
                    xs, best, improved = y, d, True
                    break
            alpha = min(1.0, alpha * 2) if improved else alpha / 2
        return xs


def family_label(robot: Robot, q: np.ndarray, rg: int, tol: float) -> str:
    """The family a singular configuration belongs to, labelled as ``singscan sweep`` does."""
    normal = normal_magnitudes(robot, q, rg, tol)
    key, fixed, names = family_key(
        robot, Refined(q=q, normal=normal, sample=0, singular_sample=True)
    )
    return Family(key, fixed, names).label(robot)


def nearest_singularity(
    robot: Robot,
    q: Any,
    settings: Settings | None = None,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
) -> Nearest | None:
    """The nearest singular configuration found from ``q`` (a local search).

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
    settings = settings or Settings()
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 0:
        raise OptionError(
            f"{{starts}} must be a non-negative integer, got {starts!r}", parameter="starts"
        )
    q = robot.check_q(q)
    rg = generic_rank(robot, settings.tol)
    search = _Search(robot, rg, settings.tol)
    x0 = q / robot.joint_scale
    rng = np.random.default_rng(seed)
    dirs = rng.standard_normal((starts, robot.n))
    dirs /= np.maximum(np.linalg.norm(dirs, axis=1, keepdims=True), 1e-12)
    best: tuple[float, np.ndarray] | None = None
    for x in [x0, *(x0 + START_RADIUS * d for d in dirs)]:
        xs = search.project(x)
        if xs is None:
            continue
        xs = search.slide(x0, xs)
        d = float(np.linalg.norm(_wrap(robot, (xs - x0) * robot.joint_scale) / robot.joint_scale))
        if best is None or d < best[0]:
            best = (d, xs)
    if best is None:
        return None
    qs = best[1] * robot.joint_scale
    a = analyze(robot, qs, settings)
    return Nearest(
        q=qs,
        delta=_wrap(robot, qs - q),
        distance=best[0],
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
) -> Clearance:
    """Certified radius at ``q`` and, with ``search``, the nearest singularity found.

    Args:
        robot: the robot.
        q: one value per moving joint (rad / m).
        settings: tolerances.
        search: run the nearest-singularity search.
        starts: perturbed starts of the search.

    Returns:
        The :class:`Clearance` of ``q``.
    """
    settings = settings or Settings()
    q = robot.check_q(q)
    rg = generic_rank(robot, settings.tol)
    s1, s = sigmas(robot, q[None], rg)
    radius = float(radii(robot, q[None], settings.tol, rg)[0])
    nearest = nearest_singularity(robot, q, settings, starts) if search else None
    return Clearance(q, float(s[0]), lipschitz_bound(robot), radius, nearest, search)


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
    search = _Search(robot, generic_rank(robot, settings.tol), settings.tol)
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
    search = _Search(robot, generic_rank(robot, settings.tol), settings.tol)
    W = search.normal_space(qs / robot.joint_scale, rng.standard_normal(robot.n))
    d = rng.standard_normal(W.shape[0]) @ W if W.shape[0] else rng.standard_normal(robot.n)
    return d / np.linalg.norm(d)
