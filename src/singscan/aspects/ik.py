"""Many-start inverse kinematics: every solution of a pose that random starts reach.

Damped least squares on the unit-free task error, run for all starts at once
with the batched Jacobians of :mod:`singscan.kernels`::

    e = ((p* - p) / ℓ, log(R* Rᵀ))[task rows],   Δx = J̃ᵀ (J̃ J̃ᵀ + λ² I)⁻¹ e,

the step capped at ``MAX_STEP`` rad.  A start converges when ``‖e‖ < TOL``
(unit-free: ``TOL·ℓ`` metres, ``TOL`` rad) and its end is within the joint
limits; converged ends closer than ``SAME`` (rad, shorter way round on circle
joints) are one solution.  Random starts find each solution with a probability
that grows with its basin: the count is what was found, not a proof of all.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from singscan.aspects.domain import Domain
from singscan.kernels import row_jacobians
from singscan.model.robot import Robot

TOL = 1e-10
MAX_STEP = 0.5
LAMBDA = 1e-4
ITERATIONS = 150
SAME = 1e-6


@dataclass(frozen=True)
class Pose:
    """A task pose: position (metres) and rotation of the end-effector frame."""

    position: np.ndarray
    rotation: np.ndarray


def pose_of(robot: Robot, domain: Domain, x: np.ndarray) -> Pose:
    """The pose of the frame at the unit-free point ``x``."""
    _, R, p = row_jacobians(robot, (x * domain.scale)[None, :])
    return Pose(p[0].copy(), R[0].copy())


def _error(robot: Robot, pose: Pose, R: np.ndarray, p: np.ndarray) -> np.ndarray:
    lin = pose.position[None, :] - p
    ang = Rotation.from_matrix(pose.rotation[None, :, :] @ np.transpose(R, (0, 2, 1))).as_rotvec()
    e6 = np.concatenate([lin, ang], axis=1)
    return e6[:, robot.rows] * robot.row_scale[None, :]


def solve(
    robot: Robot,
    domain: Domain,
    pose: Pose,
    starts: np.ndarray,
    iterations: int = ITERATIONS,
) -> np.ndarray:
    """Distinct IK solutions of ``pose`` reached from the unit-free ``starts``.

    Args:
        robot: the robot.
        domain: its joint domain.
        pose: the target.
        starts: ``(S, n)`` unit-free start points.
        iterations: DLS iterations per start.

    Returns:
        ``(K, n)`` distinct unit-free solutions within the limits (circle joints wrapped).
    """
    X = np.array(starts, dtype=float)
    m = robot.m
    for _ in range(iterations):
        J, R, p = row_jacobians(robot, X * domain.scale)
        e = _error(robot, pose, R, p)
        if np.all(np.linalg.norm(e, axis=1) < TOL):
            break
        A = J @ np.transpose(J, (0, 2, 1)) + LAMBDA**2 * np.eye(m)[None]
        dx = np.einsum("bji,bj->bi", J, np.linalg.solve(A, e[:, :, None])[:, :, 0])
        norm = np.linalg.norm(dx, axis=1, keepdims=True)
        X = X + dx * np.minimum(1.0, MAX_STEP / np.maximum(norm, 1e-300))
        X = np.where(domain.circle, domain.to_x(X * domain.scale), X)
    _, R, p = row_jacobians(robot, X * domain.scale)
    good = (np.linalg.norm(_error(robot, pose, R, p), axis=1) < TOL * 100) & domain.inside(X)
    sols: list[np.ndarray] = []
    for x in X[good]:
        if all(np.linalg.norm(domain.delta(x, y)) > SAME for y in sols):
            sols.append(x)
    return np.array(sols).reshape(-1, domain.n)
