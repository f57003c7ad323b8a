"""Kinematic classification of a configuration: regular, boundary or interior.

Definitions (unit-free task coordinates, see :mod:`singscan.robot`):

* ``q*`` is *singular* when ``rank J(q*) < r_g`` (the generic rank).
* The *lost directions* ``u`` are the task directions the image of ``J`` has at
  nearby regular configurations but not at ``q*``.  When ``m = r_g`` they are
  the left singular vectors ``u_{r+1..m}``; otherwise they are recovered from
  the range of ``J`` at a nearby configuration, with ``range J(q*)`` removed.
* ``q*`` is a *boundary* singularity when, for some lost ``u``, the poses
  ``x* ⊕ εu`` or ``x* ⊕ (-εu)`` are reachable on one side only, by any
  configuration within the joint limits; otherwise it is *interior*.

Method, per lost direction ``u``:

1. Second-order test.  ``g(q) = u · (f(q) ⊖ x*)`` has zero gradient at ``q*``
   (``Jᵀu = 0``).  Along the null space ``N`` of ``J`` the image moves in ``u``
   by ``½ αᵀ H α`` with ``H = Nᵀ ∇²g N`` (central differences).  ``H``
   indefinite ⇒ both sides are covered locally ⇒ interior for this ``u``.
2. ``H`` definite ⇒ a local fold: only the side ``-sign(H) u`` is covered
   locally.  The blocked side may still be reached by another IK branch, so it
   goes to the global reachability probe (:mod:`singscan.reach`).
3. ``H`` degenerate (wrist singularities, the equal-link 2R folded onto its
   base) ⇒ both sides go to the probe.

Boundary when the probe finds a side unreachable for some ``u``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .reach import ProbeSettings, reachable, starts
from .robot import Robot

#: Eigenvalues of the reduced Hessian below this (unit-free) count as zero.
HESSIAN_TOL = 1e-4
#: Finite-difference step of the Hessian (rad, or unit-free m).
HESSIAN_STEP = 1e-3
#: Size of the configuration step used to recover lost directions.
NEARBY_STEP = 1e-5


@dataclass
class Classification:
    """How a configuration is classified, and why."""

    kind: str  # regular | boundary | interior
    lost_directions: np.ndarray  # (k, m), rows are unit vectors
    method: str  # rank | second-order | reachability
    hessian_eigenvalues: list[list[float]] = field(default_factory=list)
    blocked: list[str] = field(default_factory=list)  # per direction: none|+|-|both
    reason: str = ""

    @property
    def singular(self) -> bool:
        return self.kind != "regular"


def lost_directions(
    robot: Robot, q: np.ndarray, U: np.ndarray, rank: int, generic_rank: int, seed: int = 0
) -> np.ndarray:
    """Orthonormal lost task directions as rows, ``(r_g - r, m)``."""
    k = generic_rank - rank
    if k <= 0:
        return np.zeros((0, robot.m))
    if robot.m == generic_rank:
        return U[:, rank:generic_rank].T.copy()
    rng = np.random.default_rng(seed)
    w = rng.standard_normal(robot.n)
    step = NEARBY_STEP * robot.joint_scale * w / np.linalg.norm(w)
    Un, _, _ = np.linalg.svd(robot.jacobian(q + step))
    near = Un[:, :generic_rank]
    here = U[:, :rank]
    residual = near - here @ (here.T @ near)
    Ur, _, _ = np.linalg.svd(residual)
    return Ur[:, :k].T.copy()


def _g(robot: Robot, q: np.ndarray, x_star: pin.SE3, u: np.ndarray) -> float:
    e, _ = robot.task_error(q, x_star)
    return float(-u @ e)  # task_error is x* ⊖ f(q); g wants f(q) ⊖ x*


def reduced_hessian(
    robot: Robot,
    q: np.ndarray,
    x_star: pin.SE3,
    u: np.ndarray,
    null_space: np.ndarray,
    h: float = HESSIAN_STEP,
) -> np.ndarray:
    """``Nᵀ ∇²(u·f) N`` at ``q`` by central differences (g(q) = 0 there)."""
    k = null_space.shape[1]
    H = np.zeros((k, k))
    # Null vectors are in unit-free joint coordinates: step h·joint_scale·v in q.
    N = null_space * robot.joint_scale[:, None]
    for a in range(k):
        va = h * N[:, a]
        H[a, a] = (_g(robot, q + va, x_star, u) + _g(robot, q - va, x_star, u)) / h**2
        for b in range(a + 1, k):
            vb = h * N[:, b]
            H[a, b] = H[b, a] = (
                _g(robot, q + va + vb, x_star, u)
                - _g(robot, q + va - vb, x_star, u)
                - _g(robot, q - va + vb, x_star, u)
                + _g(robot, q - va - vb, x_star, u)
            ) / (4 * h**2)
    return H


def _self_motion(robot: Robot, null_space: np.ndarray) -> str:
    """Which joints take part in the self-motions (null space), in words."""
    if null_space.shape[1] == 0:
        return ""
    weight = np.linalg.norm(null_space, axis=1)
    names = [robot.joints[i] for i in np.flatnonzero(weight > 0.1)]
    return f"; self-motion of {', '.join(names)}" if names else ""


def _describe(
    robot: Robot,
    q: np.ndarray,
    x_star: pin.SE3,
    kind: str,
    lost: np.ndarray,
    blocked: list[str],
    null_space: np.ndarray,
) -> str:
    fmt = ", ".join
    motion = _self_motion(robot, null_space)
    dirs = "; ".join(
        "[" + fmt(f"{v:.3g}" for v in np.where(np.abs(u) < 5e-13, 0.0, u)) + "]" for u in lost
    )
    word = "direction" if len(lost) == 1 else "directions"
    if kind == "interior":
        where = "end effector inside the workspace, reached all around by other configurations"
        return f"interior singularity: {where}; lost {word} {dirs}{motion}"
    # Boundary: say whether the arm is at its largest or smallest reach.
    detail = "end effector on the workspace boundary"
    lin = [i for i, r in enumerate(robot.task) if not r.startswith("w")]
    if lin:
        base = robot.base_placement(q).translation
        radial6 = np.zeros(6)
        radial6[:3] = x_star.translation - base
        radial = radial6[robot.rows][lin]
        for u, side in zip(lost, blocked):
            if side not in ("+", "-") or np.linalg.norm(radial) == 0:
                continue
            out = (1 if side == "+" else -1) * float(u[lin] @ radial) / np.linalg.norm(radial)
            if out > 0.7:
                detail = "arm fully stretched (largest reach)"
            elif out < -0.7:
                detail = "arm folded (smallest reach)"
    return f"boundary singularity: {detail}; lost {word} {dirs}{motion}"


def classify(
    robot: Robot,
    q: np.ndarray,
    U: np.ndarray,
    Vt: np.ndarray,
    rank: int,
    generic_rank: int,
    probe: ProbeSettings = ProbeSettings(),
) -> Classification:
    """Classify ``q`` given the SVD ``J = U Σ Vᵀ`` of its task Jacobian."""
    if rank >= generic_rank:
        return Classification(
            "regular",
            np.zeros((0, robot.m)),
            "rank",
            reason="regular: Jacobian has its generic rank",
        )
    lost = lost_directions(robot, q, U, rank, generic_rank, probe.seed)
    null_space = Vt[rank:].T
    x_star = robot.placement(q)
    start_list: np.ndarray | None = None
    eigs: list[list[float]] = []
    blocked: list[str] = []
    method = "second-order"
    for u in lost:
        H = reduced_hessian(robot, q, x_star, u, null_space)
        lam = np.linalg.eigvalsh(H) if H.size else np.zeros(0)
        eigs.append(lam.tolist())
        big = lam[np.abs(lam) > HESSIAN_TOL]
        if big.size and big.min() < 0 < big.max():
            blocked.append("none")  # indefinite: both sides covered locally
            continue
        if big.size == lam.size and lam.size:
            sides = ["+"] if lam[0] < 0 else ["-"]  # definite: one side blocked locally
        else:
            sides = ["+", "-"]  # degenerate
        method = "reachability"
        if start_list is None:
            start_list = starts(robot, q, null_space, probe)
        unreached = [
            s
            for s in sides
            if not reachable(
                robot,
                robot.displaced(x_star, (1 if s == "+" else -1) * probe.epsilon * u),
                start_list,
                probe,
            )
        ]
        blocked.append("both" if len(unreached) == 2 else (unreached[0] if unreached else "none"))
    # Report a boundary direction pointing to its unreachable side.
    for k, side in enumerate(blocked):
        if side == "-":
            lost[k] = -lost[k]
            blocked[k] = "+"
    kind = "boundary" if any(b != "none" for b in blocked) else "interior"
    return Classification(
        kind,
        lost,
        method,
        eigs,
        blocked,
        _describe(robot, q, x_star, kind, lost, blocked, null_space),
    )
