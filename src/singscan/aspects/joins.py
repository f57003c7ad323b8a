"""Certified joins: a straight segment covered by a chain of certified free balls.

A join from ``a`` to ``b`` (unit-free points, the shorter way round on circle
joints) walks the segment: from the current point ``p_k`` with certified radius
``r_k`` it steps ``0.95 r_k`` along the segment to ``p_{k+1}``, which lies in
the open ball ``B(p_k, r_k)``, so ``[p_k, p_{k+1}] ⊂ B(p_k, r_k)`` is regular.
It succeeds once ``|b - p_k| < r_k + r_b``: the rest of the segment lies in
``B(p_k, r_k) ∪ B(b, r_b)``.  It fails when the radius falls below
``RADIUS_FLOOR`` or ``RADIUS_DROP`` times the largest radius met on the walk
(the segment runs into, or very near, the singular set; never above a tenth
of the smaller end radius) or after ``max_steps``.  Every join that
succeeds is therefore a certified singularity-free path, and both ends lie
in one aspect.  Many walks run as one batch, one Jacobian evaluation per step.
"""

from __future__ import annotations

import numpy as np

from singscan.aspects.domain import Domain
from singscan.aspects.regular import measure
from singscan.model.robot import Robot

#: Step as a share of the certified radius (strictly inside the ball).
STEP = 0.95
#: A certified radius below this (rad) ends a walk as failed ...
RADIUS_FLOOR = 1e-10
#: ... and so does one below this share of the largest radius met on the walk
#: (the segment is running into the singular set).
RADIUS_DROP = 1e-3
#: Steps after which a walk gives up.
MAX_STEPS = 1500


def walk(
    robot: Robot,
    domain: Domain,
    A: np.ndarray,
    rA: np.ndarray,
    B: np.ndarray,
    rB: np.ndarray,
    rg: int,
    tol: float,
    backend: str | None = None,
    max_steps: int = MAX_STEPS,
) -> tuple[np.ndarray, np.ndarray]:
    """Certify the segments ``A[i] → B[i]`` free of singularities, all at once.

    Args:
        robot: the robot.
        domain: its joint domain.
        A: ``(P, n)`` start points (unit-free); rA: their certified radii.
        B: ``(P, n)`` end points; rB: their certified radii.
        rg: the generic rank; tol: the rank tolerance.
        backend: the kernels backend.
        max_steps: steps after which a walk fails.

    Returns:
        ``(ok, steps)``: ``(P,)`` whether each segment was certified, and the
        Jacobian evaluations each took.
    """
    P = A.shape[0]
    D = domain.delta(A, B)
    length = np.linalg.norm(D, axis=1)
    t = np.zeros(P)
    r = rA.astype(float).copy()
    top = r.copy()
    low = np.minimum(rA, rB)
    ok = np.zeros(P, dtype=bool)
    steps = np.zeros(P, dtype=np.int64)
    active = (rA > 0) & (rB > 0)
    for _ in range(max_steps):
        done = active & (length - t < r + rB)
        ok |= done
        active &= ~done
        if not active.any():
            break
        idx = np.nonzero(active)[0]
        t[idx] = np.minimum(t[idx] + STEP * r[idx], length[idx])
        X = A[idx] + (t[idx] / np.where(length[idx] > 0, length[idx], 1.0))[:, None] * D[idx]
        r[idx] = measure(robot, domain, X, rg, tol, backend, with_det=False).radius
        steps[idx] += 1
        top[idx] = np.maximum(top[idx], r[idx])
        # A walk into a target near the wall ends with radii like the target's.
        floor = np.maximum(RADIUS_FLOOR, np.minimum(RADIUS_DROP * top[idx], 0.1 * low[idx]))
        active[idx[r[idx] < floor]] = False
    return ok, steps
