"""The normal space of the singular set at a point: its codimension, and the
joints a set of codimension ≥ 2 holds fixed.

``s² = σ_{r_g}²`` is smooth across the singular set and grows quadratically in
its normal directions whatever the codimension, so the eigenvectors of its
Hessian with large eigenvalues span the normal space (:func:`normal_space`).
Where ``σ`` grows cone-like (codimension ≥ 2) the gradient of ``σ`` is no normal
(:func:`singscan.singular_set.refinement.normals` is for codimension 1).  A normal space
spanned by joint axes means the set fixes those joints at once
(:func:`fixed_joints`: ``q_i = c_i`` and ``q_j = c_j``, the planar 3R's four
collinear postures).  σ at points next to the set comes from a full SVD
(:func:`sigma_near_set`): the batched evaluation's Gram screen certifies none
of them.
"""

from __future__ import annotations

import numpy as np

from singscan._util.stencil import Stencil, hessians, points, stencil
from singscan.kernels import (
    NUMPY_MIN_BATCH,
    jacobian_source,
    jacobians_from,
    stack_singular_values,
)
from singscan.model.robot import Robot

#: Eigenvalues of the Hessian of s² above this fraction of the largest are normal.
CODIM_TOL = 1e-3
#: A normal space is spanned by joint axes when its projector's diagonal is within
#: this of 0 or 1.
AXIS_TOL = 0.05
#: Finite-difference step of the Hessian of s² (unit-free joint units).
HESS_STEP = 1e-4
#: Configurations per Jacobian stack of :func:`sigma_near_set` (bounds its memory).
SVD_BLOCK = 8192


def sigma_near_set(
    robot: Robot, Q: np.ndarray, rg: int, backend: str | None = None, per_point: int = 0
) -> np.ndarray:
    """``σ_{r_g}`` (unit-free) of configurations next to the singular set, from a
    full SVD of each task Jacobian.

    :func:`singscan.kernels.evaluate` certifies the Gram screen's σ only where
    its error bound is below ``1e-7 σ_{r_g}``, which for a 6-joint arm needs
    ``σ_{r_g} ≳ 5e-4``, and takes a full SVD of the rest.  Points within ~1e-4
    (unit-free) of the set, such as the Hessian steps of :func:`normal_space`,
    would be certified only where ``|∇σ| ≳ 4``.  None was on the shipped robots
    (UR5, Panda, PUMA, planar arms at 10⁵ samples), so the screen is skipped and
    ``σ`` is that same SVD's (the compiled one with the numba backend).  A
    certified point would differ from ``evaluate`` by at most the screen's bound.

    Args:
        robot: the robot; Q: ``(P, n)`` configurations (rad / length unit).
        rg: generic rank (``σ_0 = 0``).
        backend: Jacobian backend (:func:`singscan.kernels.jacobians`).
        per_point: rows that belong to one point (its difference points); the
            Jacobians then come from the source a batch of that many rows, and
            at least ``NUMPY_MIN_BATCH`` (:mod:`singscan.kernels`), would use
            (:func:`singscan.kernels.jacobian_source`), so each point's σ is the
            same whatever else is in the batch.  0: as for the whole batch.

    Returns:
        ``(P,)`` values ``σ_{r_g}``.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, robot.n)
    out = np.zeros(len(Q))
    if rg == 0 or len(Q) == 0:
        return out
    # One source for every block (a short last block must not fall back to
    # Pinocchio where the others do not); blocks of equal size.  A point's
    # stencil is chosen as for a batch of at least NUMPY_MIN_BATCH rows: the
    # chain kernels compute each row alone, so its rows are the same in any
    # batch, and one call over many points costs a fraction of a Pinocchio loop.
    name = jacobian_source(robot, backend, max(per_point, NUMPY_MIN_BATCH) if per_point else len(Q))
    size = -(-len(Q) // -(-len(Q) // SVD_BLOCK))
    for a in range(0, len(Q), size):
        J, _, _ = jacobians_from(robot, Q[a : a + size], name)
        out[a : a + size] = stack_singular_values(J, name)[:, rg - 1]
    return out


def normal_space(
    robot: Robot, q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> np.ndarray:
    """Orthonormal basis ``(n, c)`` of the normal space of the singular set at ``q``.

    ``s² = σ_{r_g}²`` is smooth across the set and grows quadratically in its
    normal directions whatever the codimension c, so the eigenvectors of its
    Hessian (central differences, unit-free joint coordinates) with eigenvalues
    above ``CODIM_TOL`` times the largest span the normal space.

    Args:
        robot: the robot; q: a point on the singular set (rad / m).
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        The basis as columns, in unit-free joint coordinates.
    """
    return normal_spaces(robot, np.asarray(q, dtype=float)[None, :], rg, tol, backend)[0]


def _stencil(robot: Robot) -> Stencil:
    """The central-difference stencil of :func:`normal_space`: a step of
    ``HESS_STEP`` (unit-free) along each joint axis."""
    return stencil(HESS_STEP * np.diag(robot.joint_scale), HESS_STEP)


def normal_spaces(
    robot: Robot, Q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> list[np.ndarray]:
    """:func:`normal_space` of many points: one evaluation of all their
    difference points, one batched eigendecomposition.

    Each basis is, bit for bit, the one :func:`normal_space` finds for the point
    alone: the Jacobians of every point's ``2n² + 1`` difference points come
    from the source one point's would use, whatever the batch.

    Args:
        robot: the robot; Q: ``(P, n)`` points on the singular set (rad / m).
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        ``P`` bases ``(n, c_i)``, as :func:`normal_space`.
    """
    Q = np.asarray(Q, dtype=float).reshape(-1, robot.n)
    # Points in blocks of at most SVD_BLOCK difference points (bounded memory);
    # a point's basis does not depend on its block.
    per = max(1, SVD_BLOCK // (2 * robot.n**2 + 1))
    out: list[np.ndarray] = []
    for a in range(0, len(Q), per):
        out += _normal_spaces_block(robot, Q[a : a + per], rg, backend)
    return out


def _normal_spaces_block(
    robot: Robot, Q: np.ndarray, rg: int, backend: str | None
) -> list[np.ndarray]:
    P, n = len(Q), robot.n
    st = _stencil(robot)
    # The points q, q ± E_i, (q ± E_i) ± E_j (singscan._util.stencil).
    pts = points(st, Q)
    K = pts.shape[1]
    f = (sigma_near_set(robot, pts.reshape(-1, n), rg, backend, per_point=K) ** 2).reshape(P, K)
    H = hessians(st, f)
    lam, V = np.linalg.eigh(H)
    top = np.maximum(lam[:, -1], 1e-300)
    return [V[p][:, lam[p] > CODIM_TOL * float(top[p])] for p in range(P)]


def fixed_joints(
    robot: Robot, q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> tuple[int, ...]:
    """The joints held fixed by a set of codimension ≥ 2 spanned by joint axes, or ()."""
    return fixed_joints_many(robot, np.asarray(q, dtype=float)[None, :], rg, tol, backend)[0]


def fixed_joints_many(
    robot: Robot, Q: np.ndarray, rg: int, tol: float, backend: str | None = None
) -> list[tuple[int, ...]]:
    """:func:`fixed_joints` of many points, from one :func:`normal_spaces` call.

    The normal space ``N`` (``n × c``) is spanned by joint axes when the
    diagonal of its projector ``N Nᵀ`` is within ``AXIS_TOL`` of 0 or 1; the
    joints with diagonal 1 are then held fixed, and there are ``c`` of them.

    Args:
        robot: the robot; Q: ``(P, n)`` points on the singular set (rad / m).
        rg: generic rank; tol: rank tolerance.
        backend: evaluation backend (:func:`singscan.kernels.evaluate`).

    Returns:
        One tuple per point: the joint indices held fixed, or ``()`` (codimension
        below 2, or a normal space not spanned by joint axes).
    """
    out: list[tuple[int, ...]] = []
    for N in normal_spaces(robot, Q, rg, tol, backend):
        joints: tuple[int, ...] = ()
        if N.shape[1] >= 2:
            diag = np.einsum("jc,jc->j", N, N)  # diagonal of the projector N Nᵀ
            if np.all((diag < AXIS_TOL) | (diag > 1 - AXIS_TOL)):
                held = tuple(int(j) for j in np.flatnonzero(diag > 0.5))
                joints = held if len(held) == N.shape[1] else ()
        out.append(joints)
    return out
