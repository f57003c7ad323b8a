"""Global reachability probe: can *any* configuration within the joint limits
reach a task-space target?

Used to settle whether a singular configuration lies on the workspace
boundary.  The probe runs damped least squares (Levenberg–Marquardt) on the
unit-free task error from many starts: the singular configuration itself,
self-motions along its null space (which can reach other points of the same
fibre, from where the lost direction may be producible — the wrist flip), and
random configurations (other IK branches).  The joint-limit box is enforced by
projection after every step.

A target counts as reached when the residual falls below ``accept`` (a
fraction of the probe distance ε, so that a blocked side, whose residual is at
least its distance ε to the reachable set, can never pass).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .kernels import jacobians
from .robot import Robot


@dataclass(frozen=True)
class ProbeSettings:
    """Parameters of the reachability probe (unit-free task units)."""

    epsilon: float = 2e-3  # distance of the probed targets from x*
    accept: float = 0.1  # reached when residual < accept · epsilon
    random_starts: int = 300
    iterations: int = 100
    damping: float = 1e-3
    max_step: float = 0.5  # rad (or unit-free m) per iteration
    seed: int = 0
    wave: int = 64  # starts solved together


def log3_batch(R: np.ndarray) -> np.ndarray:
    """Rotation vectors of a stack of rotations ``(N, 3, 3)`` (robust up to angle π).

    Via the unit quaternion (Shepperd's branch choice: largest diagonal term),
    ``log R = 2 atan2(‖v‖, w) v/‖v‖`` with ``w ≥ 0``.
    """
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    diag = np.stack([R[:, 0, 0], R[:, 1, 1], R[:, 2, 2]], axis=1)
    quat = np.empty((len(R), 4))  # (w, x, y, z)
    use_w = tr >= diag.max(axis=1)
    w = 0.5 * np.sqrt(np.maximum(1.0 + tr, 1e-300))
    quat[:, 0] = w
    quat[:, 1] = (R[:, 2, 1] - R[:, 1, 2]) / (4 * w)
    quat[:, 2] = (R[:, 0, 2] - R[:, 2, 0]) / (4 * w)
    quat[:, 3] = (R[:, 1, 0] - R[:, 0, 1]) / (4 * w)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        sel = ~use_w & (diag[:, i] >= diag.max(axis=1))
        use_w |= sel  # later axes must not overwrite this row
        if not sel.any():
            continue
        Rs = R[sel]
        c = 0.5 * np.sqrt(np.maximum(1.0 + Rs[:, i, i] - Rs[:, j, j] - Rs[:, k, k], 1e-300))
        quat[sel, 1 + i] = c
        quat[sel, 0] = (Rs[:, k, j] - Rs[:, j, k]) / (4 * c)
        quat[sel, 1 + j] = (Rs[:, j, i] + Rs[:, i, j]) / (4 * c)
        quat[sel, 1 + k] = (Rs[:, k, i] + Rs[:, i, k]) / (4 * c)
    quat[quat[:, 0] < 0] *= -1
    v = quat[:, 1:]
    nv = np.linalg.norm(v, axis=1)
    angle = 2 * np.arctan2(nv, quat[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        factor = np.where(nv > 1e-12, angle / np.maximum(nv, 1e-300), 2.0)
    return v * factor[:, None]


def task_errors(robot: Robot, Q: np.ndarray, target: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """Unit-free errors ``target ⊖ f(q)`` ``(S, m)`` and Jacobians ``(S, m, n)`` of many q."""
    J, R, p = jacobians(robot, Q)
    e6 = np.concatenate(
        [
            target.translation[None, :] - p,
            log3_batch(target.rotation[None, :, :] @ np.transpose(R, (0, 2, 1))),
        ],
        axis=1,
    )
    return e6[:, robot.rows] * robot.row_scale, J


def solve_batch(
    robot: Robot, target: pin.SE3, Q0: np.ndarray, settings: ProbeSettings, goal: float
) -> tuple[np.ndarray, np.ndarray]:
    """Damped least squares from every row of ``Q0`` at once; (final q, residuals).

    A start stops when it reaches ``goal`` or stagnates (less than 1 % progress in
    an iteration while still far from the goal: a local minimum).
    """
    Q = robot.clip(np.array(Q0, dtype=float))
    res = np.full(len(Q), np.inf)
    active = np.ones(len(Q), dtype=bool)
    eye = settings.damping**2 * np.eye(robot.m)
    for _ in range(settings.iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        e, J = task_errors(robot, Q[idx], target)
        r = np.linalg.norm(e, axis=1)
        stalled = (r > 0.99 * res[idx]) & (r > 10 * goal)
        res[idx] = np.minimum(res[idx], r)
        done = (r < goal) | stalled
        active[idx[done]] = False
        if np.any(r < goal):
            break
        go = ~done
        if not go.any():
            break
        Jg, eg = J[go], e[go]
        JJt = Jg @ np.transpose(Jg, (0, 2, 1)) + eye
        dq = np.einsum("smn,sm->sn", Jg, np.linalg.solve(JJt, eg[..., None])[..., 0])
        step = np.linalg.norm(dq, axis=1, keepdims=True)
        dq *= np.minimum(1.0, settings.max_step / np.maximum(step, 1e-300))
        Q[idx[go]] = robot.clip(Q[idx[go]] + dq * robot.joint_scale)  # q̃ step → q
    return Q, res


def starts(
    robot: Robot, q: np.ndarray, null_space: np.ndarray, settings: ProbeSettings
) -> np.ndarray:
    """Start configurations: q, self-motions of q, random configurations."""
    out = [q]
    for k in range(null_space.shape[1]):
        v = null_space[:, k] * robot.joint_scale
        for t in (0.05, 0.5, 1.5):
            out.extend([q + t * v, q - t * v])
    rng = np.random.default_rng(settings.seed)
    return np.vstack([np.array(out), robot.sample(rng, settings.random_starts)])


def reachable(
    robot: Robot, target: pin.SE3, start_list: np.ndarray, settings: ProbeSettings
) -> bool:
    """True when some start converges onto ``target`` within the limits.

    Starts run in waves, nearest first, so that an easy target costs one wave.
    """
    goal = settings.accept * settings.epsilon
    for lo in range(0, len(start_list), settings.wave):
        _, res = solve_batch(robot, target, start_list[lo : lo + settings.wave], settings, goal)
        if np.any(res < goal):
            return True
    return False
