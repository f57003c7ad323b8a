"""Distance to the nearest singularity: a certified radius and the nearest one found.

Coordinates.  Distances are Euclidean in the unit-free joint coordinates
``x = q / joint_scale`` of :mod:`singscan.robot` (rad for revolute joints,
prismatic joints in units of the length scale ``ℓ``), so for an all-revolute
arm ``‖Δx‖`` is in radians and ``‖Δx‖·180/π`` in degrees.  ``J̃(x)`` is the
unit-free task Jacobian and ``s(x) = σ_{r_g}(J̃(x))``.

Certified radius (Weyl).  ``|σ_i(A) - σ_i(B)| ≤ ‖A - B‖₂`` for any matrices,
so if ``‖J̃(x) - J̃(x')‖₂ ≤ L ‖x - x'‖`` then ``s`` and ``σ_1`` are
``L``-Lipschitz, and ``x'`` keeps rank ``r_g`` (``s > tol·σ_1``) whenever
``‖x' - x‖ < r(x) = (s(x) - tol·σ_1(x)) / ((1 + tol) L)``: no configuration
inside that ball is singular.  ``r`` is 1-Lipschitz in ``x``.

The Lipschitz bound ``L``.  In ``LOCAL_WORLD_ALIGNED`` the column of a
revolute joint ``i`` (unit axis ``z_i`` through ``o_i``, frame origin ``p``,
``r_i = p - o_i``) is ``(z_i × r_i / ℓ, z_i)``; a prismatic column is
``(z_i, 0)`` once scaled.  Differentiating along joint ``k``:

* revolute ``k`` upstream of or equal to ``i``: the subtree turns rigidly
  about axis ``k``, so ``∂z_i = z_k × z_i`` and (Jacobi identity)
  ``∂(z_i × r_i) = z_k × (z_i × r_i)``: at most ``ρ_i/ℓ`` in the linear rows,
  ``1`` in the angular rows (``0`` when ``k = i``); a prismatic column ``i``
  moves by ``z_k × z_i``, at most 1;
* revolute ``k`` downstream of ``i``: only ``p`` moves, ``∂p = z_k × r_k``:
  at most ``ρ_k/ℓ`` in the linear rows of a revolute column, 0 otherwise;
* prismatic ``k`` (step ``ℓ`` per unit of ``x_k``): ``∂p = ℓ z_k``, so a
  revolute column upstream moves by ``z_i × z_k``, at most 1; nothing else.

``ρ_i`` bounds ``‖p - o_i‖`` from the chain: the sum of the joint-placement
offsets after joint ``i`` up to the frame, plus the frame's offset, plus the
largest stroke of each prismatic joint in between (held joints count at their
reference values).  Rows outside the task drop out.  With ``M_k`` the
Frobenius bound of ``∂J̃/∂x_k`` (root of the sum of the squares above over
``i``), ``‖ΔJ̃‖₂ ≤ ‖ΔJ̃‖_F ≤ Σ_k M_k |Δx_k| ≤ L ‖Δx‖`` with
``L = (Σ_k M_k²)^½`` (Cauchy–Schwarz).  Planar 2R, ``ℓ = ℓ₁ + ℓ₂``:
``M₁² = ((ℓ₁+ℓ₂)² + ℓ₂²)/ℓ²`` and ``M₂² = 2ℓ₂²/ℓ²``, both attained at ``θ₂ = 0``.

Nearest singularity found.  From ``x₀`` and a few perturbed starts, a Newton
projection ``x ← x - s ∇s / ‖∇s‖²`` (forward differences) lands on
``s = 0``; the landed point then slides along the set towards ``x₀``
(step back a fraction of the way to ``x₀``, project again, keep it when
closer) until the offset is normal to the set.  The result is a *local*
nearest point: the closest singular configuration found, not a proven global
minimum (the certified radius is the guarantee).  Joint limits are not
imposed; the result says whether the point is within them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from .analysis import Settings, analyze, generic_rank
from .exceptions import OptionError
from .families import Family, Refined, family_key, normal_magnitudes
from .robot import Robot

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
            "distance_deg": math.degrees(self.distance) if _deg(robot) else None,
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
        deg = _deg(robot)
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
        text = f"no singularity within {_angle(robot, self.radius)} (certified)"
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
            f"{text}; nearest found {_angle(robot, near.distance)} away "
            f"({near.family}, {near.classification}{limits}; moving {moved})"
        )


def _deg(robot: Robot) -> bool:
    """Distances are shown in degrees when every moving joint is revolute."""
    return not bool(np.any(robot.prismatic))


def _angle(robot: Robot, x: float) -> str:
    if _deg(robot):
        return f"{math.degrees(x):.3g}°"
    return f"{x:.3g} (unit-free: rad, prismatic joints in units of {robot.length_scale:.3g})"


def _signed(robot: Robot, k: int, delta: float) -> str:
    if robot.prismatic[k]:
        return f"{delta:+.3g}"
    return f"{math.degrees(delta):+.3g}°"


def _chain_offsets(robot: Robot) -> tuple[list[int], dict[int, float], float]:
    """Joints supporting the frame, the offset length each contributes, the frame's offset."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q_ref)
    frame = model.frames[robot.frame_id]
    chain = [j for j in model.supports[frame.parentJoint] if j > 0]
    moving = dict(zip(robot.joint_ids, range(robot.n)))
    step: dict[int, float] = {}
    for j in chain:
        if j in moving:
            k = moving[j]
            stroke = float(np.max(np.abs(robot.limits[k]))) if robot.prismatic[k] else 0.0
            step[j] = float(np.linalg.norm(model.jointPlacements[j].translation)) + stroke
        else:  # held at its reference value: its offset is what it is there
            step[j] = float(np.linalg.norm(data.liMi[j].translation))
    return chain, step, float(np.linalg.norm(frame.placement.translation))


def lipschitz_bounds(robot: Robot) -> np.ndarray:
    """Per-joint bounds ``M_k ≥ sup_x ‖∂J̃/∂x_k‖_F`` from the chain geometry.

    Args:
        robot: the robot (its task, frame, moving joints and length scale).

    Returns:
        ``(n,)`` unit-free bounds; ``L = ‖M‖₂`` bounds ``‖J̃(x) - J̃(x')‖₂ / ‖x - x'‖``.
    """
    model = robot.model
    chain, step, tip = _chain_offsets(robot)
    # ρ_j: bound of the distance from joint j's axis point to the frame origin.
    rho: dict[int, float] = {}
    total = tip
    for j in reversed(chain):
        rho[j] = total
        total += step[j]
    lin = any(r < 3 for r in robot.rows)
    ang = any(r >= 3 for r in robot.rows)
    ell = robot.length_scale
    ids = robot.joint_ids
    M2 = np.zeros(robot.n)
    for k, jk in enumerate(ids):
        for i, ji in enumerate(ids):
            if ji not in rho or jk not in rho:
                continue  # a joint that does not move the frame has a zero column
            k_up = jk in model.supports[ji]  # k upstream of or equal to i
            i_up = ji in model.supports[jk] and ji != jk  # i strictly upstream of k
            lin_b = ang_b = 0.0
            if not robot.prismatic[k]:
                if k_up and not robot.prismatic[i]:
                    lin_b, ang_b = rho[ji] / ell, (0.0 if i == k else 1.0)
                elif k_up:
                    lin_b = 1.0
                elif i_up and not robot.prismatic[i]:
                    lin_b = rho[jk] / ell
            elif i_up and not robot.prismatic[i]:
                lin_b = 1.0
            M2[k] += (lin_b**2 if lin else 0.0) + (ang_b**2 if ang else 0.0)
    return np.sqrt(M2)


def lipschitz_bound(robot: Robot) -> float:
    """``L``: ``‖J̃(x) - J̃(x')‖₂ ≤ L ‖x - x'‖₂`` for all x, x' (cached on the robot).

    Args:
        robot: the robot.

    Returns:
        The unit-free bound (the module docstring derives it).
    """
    key = ("lipschitz", tuple(robot.rows), robot.q_ref.tobytes(), robot.length_scale)
    if key not in robot.cache:
        robot.cache[key] = float(np.linalg.norm(lipschitz_bounds(robot)))
    return robot.cache[key]


def _sigmas(robot: Robot, Q: np.ndarray, rg: int) -> tuple[np.ndarray, np.ndarray]:
    """``(σ_1, σ_{r_g})`` of the unit-free Jacobian at each row of ``Q``."""
    J = np.stack([robot.jacobian(q) for q in Q])
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, 0], s[:, rg - 1]


def radii(robot: Robot, Q: np.ndarray, tol: float, rg: int | None = None) -> np.ndarray:
    """Certified singularity-free radii ``r(q) = (σ_{r_g} - tol σ_1) / ((1 + tol) L)``.

    Args:
        robot: the robot.
        Q: ``(N, n)`` configurations (rad / m).
        tol: the relative rank tolerance of :class:`singscan.analysis.Settings`.
        rg: the generic rank (estimated when omitted).

    Returns:
        ``(N,)`` radii in unit-free joint coordinates (rad), 0 at singular configurations.
    """
    rg = generic_rank(robot, tol) if rg is None else rg
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    s1, s = _sigmas(robot, Q, rg)
    return np.maximum(0.0, s - tol * s1) / ((1.0 + tol) * lipschitz_bound(robot))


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
            if s <= self.tol / 10 * s1:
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
        raise OptionError(f"starts must be a non-negative integer, got {starts!r}")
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
    s1, s = _sigmas(robot, q[None], rg)
    radius = float(radii(robot, q[None], settings.tol, rg)[0])
    nearest = nearest_singularity(robot, q, settings, starts) if search else None
    return Clearance(q, float(s[0]), lipschitz_bound(robot), radius, nearest, search)


#: Halvings of the intervals between checked points that may hold the lowest clearance.
PATH_DEPTH = 6


@dataclass(frozen=True)
class PathClearance:
    """Certified clearance of a whole joint path (waypoints and the segments between).

    Attributes:
        radius: a lower bound of the certified radius over every point of the path
            (unit-free, rad): no singular configuration is closer to the path.
        s: path parameter where the bound is lowest; q: the configuration there.
        nearest: the nearest singularity found from ``q`` (or ``None``).
        margin: the required clearance (unit-free, rad) or ``None``.
    """

    radius: float
    s: float
    segment: int | None
    t: float | None
    q: np.ndarray
    nearest: Nearest | None
    searched: bool
    margin: float | None

    @property
    def below_margin(self) -> bool:
        """The path is not certified to keep ``margin`` away from every singularity."""
        return self.margin is not None and self.radius < self.margin

    def to_json(self, robot: Robot) -> dict[str, Any]:
        """The ``clearance`` object of ``singscan path --json``."""
        deg = _deg(robot)
        return {
            "certified_radius": self.radius,
            "certified_radius_deg": math.degrees(self.radius) if deg else None,
            "s": self.s,
            "segment": self.segment,
            "t": self.t,
            "q": self.q.tolist(),
            "searched": self.searched,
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
        text = f"no singularity within {_angle(robot, self.radius)} of the path (certified)"
        if self.segment is not None:
            text += f", lowest on segment {self.segment} at t = {self.t:.3f}"
        near = self.nearest
        if near is not None:
            text += (
                f"; nearest found {_angle(robot, near.distance)} from there "
                f"({near.family}, {near.classification})"
            )
        return text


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

    Args:
        robot: the robot.
        points: ``(K, n)`` waypoints (rad / m).
        s: increasing path parameters of the checked points in ``[0, K-1]``
            (waypoint ``i`` at ``s = i``), such as ``PathResult.samples["s"]``.
        settings: tolerances.
        margin: required clearance (unit-free, rad), or ``None``.
        search: search for the nearest singularity from the lowest point.

    Returns:
        The :class:`PathClearance`.

    Raises:
        OptionError: ``margin`` is not a positive number.
    """
    settings = settings or Settings()
    if margin is not None and not (
        isinstance(margin, (int, float)) and math.isfinite(margin) and margin > 0
    ):
        raise OptionError(f"margin must be a positive number of degrees, got {margin!r}")
    P = np.atleast_2d(np.asarray(points, dtype=float))
    K = P.shape[0]
    rg = generic_rank(robot, settings.tol)

    def at(params: np.ndarray) -> np.ndarray:
        if K == 1:
            return np.repeat(P, params.size, axis=0)
        i = np.minimum(np.floor(params).astype(int), K - 2)
        return P[i] + (params - i)[:, None] * (P[i + 1] - P[i])

    def radius(params: np.ndarray) -> np.ndarray:
        out = np.empty(params.size)
        for a in range(0, params.size, 2048):
            out[a : a + 2048] = radii(robot, at(params[a : a + 2048]), settings.tol, rg)
        return out

    S = np.asarray(s, dtype=float)
    R = radius(S)
    k = int(np.argmin(R))
    best, best_s = float(R[k]), float(S[k])
    lo, hi, rlo, rhi = S[:-1], S[1:], R[:-1], R[1:]
    bound = best
    for depth in range(PATH_DEPTH + 1):
        d = np.linalg.norm((at(hi) - at(lo)) / robot.joint_scale, axis=1)
        lb = np.maximum(0.0, (rlo + rhi - d) / 2)
        keep = lb < best
        lo, hi, rlo, rhi, lb = lo[keep], hi[keep], rlo[keep], rhi[keep], lb[keep]
        if lo.size == 0:
            break
        if depth == PATH_DEPTH:
            j = int(np.argmin(lb))
            bound = float(lb[j])
            best_s = float(lo[j] if rlo[j] <= rhi[j] else hi[j])
            break
        mid = (lo + hi) / 2
        rm = radius(mid)
        j = int(np.argmin(rm))
        if rm[j] < best:
            best, best_s = float(rm[j]), float(mid[j])
        lo, hi = np.concatenate([lo, mid]), np.concatenate([mid, hi])
        rlo, rhi = np.concatenate([rlo, rm]), np.concatenate([rm, rhi])
    q = at(np.array([best_s]))[0]
    nearest = nearest_singularity(robot, q, settings) if search else None
    seg = min(int(math.floor(best_s)), K - 2) if K > 1 else None
    t = best_s - seg if seg is not None else None
    return PathClearance(min(best, bound), best_s, seg, t, q, nearest, search, margin)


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
