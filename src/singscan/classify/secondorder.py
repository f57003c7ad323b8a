"""Second-order image of the lost task directions at a singular configuration.

At a singular ``q*`` with lost directions ``L = [u_1 … u_k]`` (orthonormal rows,
unit-free task coordinates) and null space ``N`` (``n × d``, unit-free joint
coordinates), a self-motion ``q = q* + N α`` moves the end effector, to second
order, by

    y_i(α) = ½ αᵀ H_i α,     H_i = Nᵀ ∇²(u_i · f)(q*) N,

in the lost directions (the range components are absorbed by the other
joints at higher order).  For a unit ``u = Σ c_i u_i`` of the lost subspace,
``H_u = Σ c_i H_i``; the side ``+u`` is *locally blocked* to second order iff
``H_u`` is negative semidefinite, i.e. ``λ_max(H_u) ≤ 0``.

One basis vector at a time is not enough when ``k ≥ 2``: every ``H_i`` can be
indefinite while a combination is semidefinite (the outward normal of the
workspace is a combination of the SVD's left null vectors).  So the whole unit
sphere of the lost subspace is searched for the minimum of ``λ_max(H_u)``, a
convex function of ``c``: a fine scan plus refinement on the circle (``k = 2``),
sampled sphere plus local minimisation (``k > 2``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from singscan._util.stencil import hessians, points, stencil
from singscan.classify.reach import task_errors
from singscan.model.robot import Robot

#: Finite-difference step of the Hessians (rad, or unit-free m).
HESSIAN_STEP = 1e-3
#: Eigenvalues of the reduced Hessians below this (unit-free) count as zero.
HESSIAN_TOL = 1e-4
#: Points of the circle scan (k = 2) and sphere samples per dimension (k > 2).
CIRCLE_POINTS = 720
SPHERE_SAMPLES_PER_DIM = 96
#: Weight of the mean eigenvalue in the search objective: breaks ties between
#: directions with the same λ_max (a flat arc of semidefinite H_u) in favour of
#: the one the self-motions pull back hardest, the outward normal.
TIE_WEIGHT = 1e-3
#: Candidate lines ±u closer than this angle (rad) count as one.
DISTINCT_ANGLE = 0.3


@dataclass(frozen=True)
class Direction:
    """A unit lost direction and its second-order verdict.

    Attributes:
        u: unit task direction ``(m,)``, unit-free.
        coefficients: ``c`` with ``u = Σ c_i u_i`` in the lost basis ``(k,)``.
        lambda_max: ``λ_max(H_u)``; ``≤ 0`` means ``+u`` is locally blocked.
        lambda_min: ``λ_min(H_u) = -λ_max(H_{-u})``; ``≥ 0`` means ``-u`` is.
    """

    u: np.ndarray
    coefficients: np.ndarray
    lambda_max: float
    lambda_min: float

    def flipped(self) -> Direction:
        """The opposite direction ``-u`` (``H_{-u} = -H_u``)."""
        return Direction(-self.u, -self.coefficients, -self.lambda_min, -self.lambda_max)

    @property
    def local(self) -> str:
        """``blocked`` (H_u negative definite), ``degenerate`` (semidefinite with a
        zero eigenvalue: higher orders decide) or ``covered`` (some self-motion
        moves the end effector to the +u side)."""
        if self.lambda_max < -HESSIAN_TOL:
            return "blocked"
        if self.lambda_max <= HESSIAN_TOL:
            return "degenerate"
        return "covered"


def _errors(robot: Robot, Q: np.ndarray, x_star: pin.SE3) -> np.ndarray:
    """``f(q) ⊖ x*`` (unit-free task rows) for each row of ``Q``, ``(len(Q), m)``:
    the reachability probe's own task error (:func:`singscan.classify.reach.task_errors`),
    so the second-order test and the probe measure one quantity the same way."""
    return -task_errors(robot, Q, x_star)[0]


def reduced_hessians(
    robot: Robot,
    q: np.ndarray,
    x_star: pin.SE3,
    lost: np.ndarray,
    null_space: np.ndarray,
    h: float = HESSIAN_STEP,
) -> np.ndarray:
    """``H_i = Nᵀ ∇²(u_i · f)(q) N`` for every lost direction, by central differences.

    Args:
        robot: the robot.
        q: singular configuration ``(n,)`` (rad / m), with ``f(q) = x_star``.
        x_star: its end-effector placement.
        lost: lost directions as rows ``(k, m)``, unit-free task coordinates.
        null_space: null space of the unit-free Jacobian ``(n, d)``.
        h: difference step in unit-free joint coordinates.

    Returns:
        ``(k, d, d)`` symmetric matrices (unit-free).
    """
    k, d = lost.shape[0], null_space.shape[1]
    if k == 0 or d == 0:
        return np.zeros((k, d, d))
    # Null vectors are unit-free: a step h·v moves q by h·joint_scale·v.
    st = stencil((h * null_space * robot.joint_scale[:, None]).T, h)
    pts = points(st, np.asarray(q, dtype=float)[None, :])[0]
    E = hessians(st, _errors(robot, pts, x_star)[None])[0]
    return np.einsum("abm,km->kab", E, lost)


def _direction(lost: np.ndarray, H: np.ndarray, c: np.ndarray) -> Direction:
    c = c / np.linalg.norm(c)
    lam = np.linalg.eigvalsh(np.einsum("k,kab->ab", c, H)) if H.shape[1] else np.zeros(1)
    return Direction(c @ lost, c, float(lam[-1]), float(lam[0]))


def _objective(H: np.ndarray, c: np.ndarray) -> float:
    """``λ_max(H_u) + TIE_WEIGHT · mean λ(H_u)`` at ``u ∝ c`` (convex in c)."""
    lam = np.linalg.eigvalsh(np.einsum("k,kab->ab", c / np.linalg.norm(c), H))
    return float(lam[-1] + TIE_WEIGHT * lam.mean())


def _objectives(H: np.ndarray, C: np.ndarray) -> np.ndarray:
    lam = np.linalg.eigvalsh(np.einsum("sk,kab->sab", C, H))
    return lam[:, -1] + TIE_WEIGHT * lam.mean(axis=1)


def _distinct(found: list[Direction], limit: int) -> list[Direction]:
    out: list[Direction] = []
    for f in found:
        # ±u are one tested line: both of its sides are probed.
        if all(math.acos(min(1.0, abs(float(f.u @ g.u)))) > DISTINCT_ANGLE for g in out):
            out.append(f)
        if len(out) == limit:
            break
    return out


def most_blocked(lost: np.ndarray, H: np.ndarray, limit: int = 3, seed: int = 0) -> list[Direction]:
    """Local minima of ``λ_max(H_u)`` over unit ``u`` of the lost subspace, best first
    (ties broken towards the most negative mean eigenvalue, see ``TIE_WEIGHT``).

    Args:
        lost: lost directions as rows ``(k, m)``.
        H: the reduced Hessians ``(k, d, d)`` of :func:`reduced_hessians`.
        limit: at most this many directions, pairwise more than
            ``DISTINCT_ANGLE`` apart.
        seed: seed of the sphere samples (k > 2).

    Returns:
        Directions sorted by ``λ_max`` (most blocked first), at most one per line
        ``±u`` (the caller probes both sides).  For ``k = 1``, the more blocked of
        ``±u_1``.
    """
    k = lost.shape[0]
    if k == 0:
        return []
    if H.shape[1] == 0:  # no self-motion: nothing moves to second order
        return [_direction(lost, H, c) for c in np.vstack([np.eye(k), -np.eye(k)])]
    if k == 1:
        pair = [_direction(lost, H, c) for c in (np.ones(1), -np.ones(1))]
        return _distinct(sorted(pair, key=lambda d: d.lambda_max), limit)
    from scipy.optimize import minimize, minimize_scalar

    found: list[tuple[float, Direction]] = []
    if k == 2:
        theta = np.linspace(0.0, 2 * math.pi, CIRCLE_POINTS, endpoint=False)
        C = np.stack([np.cos(theta), np.sin(theta)], axis=1)
        lam = _objectives(H, C)
        step = theta[1] - theta[0]
        minima = np.flatnonzero((lam <= np.roll(lam, 1)) & (lam <= np.roll(lam, -1)))
        for i in minima[np.argsort(lam[minima])][: 4 * limit]:
            best = minimize_scalar(
                lambda t: _objective(H, np.array([math.cos(t), math.sin(t)])),
                bounds=(theta[i] - step, theta[i] + step),
                method="bounded",
                options={"xatol": 1e-10},
            )
            t = float(best.x)
            found.append((best.fun, _direction(lost, H, np.array([math.cos(t), math.sin(t)]))))
    else:
        rng = np.random.default_rng(seed)
        C = rng.standard_normal((SPHERE_SAMPLES_PER_DIM * k, k))
        C = np.vstack([C / np.linalg.norm(C, axis=1, keepdims=True), np.eye(k), -np.eye(k)])
        lam = _objectives(H, C)
        for i in np.argsort(lam)[: 4 * limit]:
            best = minimize(
                lambda c: _objective(H, c), C[i], method="Nelder-Mead", options={"xatol": 1e-9}
            )
            found.append((best.fun, _direction(lost, H, np.asarray(best.x))))
    return _distinct([d for _, d in sorted(found, key=lambda t: t[0])], limit)
