"""Batched evaluation of many configurations: task Jacobians and their
singular-value measures, for sweeps and dense path checks.

``evaluate(robot, Q, generic_rank, tol)`` is the one batched entry point.
Its result must agree with the per-configuration definitions of
:mod:`singscan.metrics` (σ within 1e-6 relative, identical ranks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .robot import Robot


@dataclass
class Batch:
    """Measures of ``N`` configurations (unit-free Jacobian).

    sigma_max: σ_1; sigma_min: σ_{r_g}; manipulability: Π_{i≤r_g} σ_i;
    rank: numerical rank (σ_i > tol·σ_1); rotation (N, 3, 3) and position
    (N, 3, metres) of the end-effector frame.
    """

    sigma_max: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    rank: np.ndarray
    rotation: np.ndarray
    position: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """σ_min / σ_max (0 where σ_max = 0): the unit-free distance to singularity."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.sigma_max > 0, self.sigma_min / self.sigma_max, 0.0)


def jacobians_pinocchio(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference: one Pinocchio ``computeFrameJacobian`` per configuration.

    Returns the unit-free task Jacobians ``(N, m, n)``, rotations and positions.
    """
    N = Q.shape[0]
    J = np.empty((N, robot.m, robot.n))
    R = np.empty((N, 3, 3))
    p = np.empty((N, 3))
    model, data, fid = robot.model, robot.data, robot.frame_id
    rows, cols, scale = robot.rows, robot.idx_v, robot.row_scale[:, None]
    for k in range(N):
        J6 = pin.computeFrameJacobian(model, data, robot.to_pinocchio(Q[k]), fid,
                                      pin.LOCAL_WORLD_ALIGNED)
        J[k] = J6[np.ix_(rows, cols)] * scale
        M = data.oMf[fid]
        R[k] = M.rotation
        p[k] = M.translation
    return J, R, p


def measures(J: np.ndarray, generic_rank: int, tol: float) -> tuple[np.ndarray, ...]:
    """σ_1, σ_{r_g}, manipulability and rank of a stack of Jacobians (full SVD)."""
    s = np.linalg.svd(J, compute_uv=False)
    rg = generic_rank
    sigma_max = s[:, 0]
    sigma_min = s[:, rg - 1] if rg > 0 else np.zeros(len(s))
    manip = np.prod(s[:, :rg], axis=1)
    rank = np.sum(s > tol * s[:, :1], axis=1)
    return sigma_max, sigma_min, manip, rank


def evaluate(robot: Robot, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
    """Measures of every row of ``Q`` (``(N, n)``, rad / m)."""
    J, R, p = jacobians_pinocchio(robot, np.asarray(Q, dtype=float))
    smax, smin, manip, rank = measures(J, generic_rank, tol)
    return Batch(smax, smin, manip, rank, R, p)
