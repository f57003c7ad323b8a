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

from .robot import Robot


@dataclass(frozen=True)
class ProbeSettings:
    """Parameters of the reachability probe (unit-free task units)."""

    epsilon: float = 2e-3      # distance of the probed targets from x*
    accept: float = 0.1        # reached when residual < accept · epsilon
    random_starts: int = 300
    iterations: int = 100
    damping: float = 1e-3
    max_step: float = 0.5      # rad (or unit-free m) per iteration
    seed: int = 0


def solve(robot: Robot, target: pin.SE3, q0: np.ndarray, settings: ProbeSettings,
          goal: float) -> tuple[np.ndarray, float]:
    """Damped least squares from ``q0`` toward ``target``; returns (q, residual)."""
    q = robot.clip(q0.copy())
    lam2 = settings.damping ** 2
    best = np.inf
    for _ in range(settings.iterations):
        e, J = robot.task_error(q, target)
        res = float(np.linalg.norm(e))
        if res < goal:
            return q, res
        # Stagnation: no progress of 1 % over the last iteration means a local minimum.
        if res > 0.99 * best and res > 10 * goal:
            return q, res
        best = min(best, res)
        dq = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(J.shape[0]), e)
        step = np.linalg.norm(dq)
        if step > settings.max_step:
            dq *= settings.max_step / step
        q = robot.clip(q + dq)
    e, _ = robot.task_error(q, target)
    return q, float(np.linalg.norm(e))


def starts(robot: Robot, q: np.ndarray, null_space: np.ndarray,
           settings: ProbeSettings) -> list[np.ndarray]:
    """Start configurations: q, self-motions of q, random configurations."""
    out = [q]
    for k in range(null_space.shape[1]):
        v = null_space[:, k]
        for t in (0.05, 0.5, 1.5):
            out.extend([q + t * v, q - t * v])
    rng = np.random.default_rng(settings.seed)
    out.extend(robot.sample(rng, settings.random_starts))
    return out


def reachable(robot: Robot, target: pin.SE3, start_list: list[np.ndarray],
              settings: ProbeSettings) -> bool:
    """True when some start converges onto ``target`` within the limits."""
    goal = settings.accept * settings.epsilon
    for q0 in start_list:
        _, res = solve(robot, target, q0, settings, goal)
        if res < goal:
            return True
    return False
