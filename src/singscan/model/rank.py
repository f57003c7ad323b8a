"""The generic rank of a robot's task Jacobian: estimated once, in one place.

``r_g`` is the largest numerical rank of the unit-free task Jacobian over
random configurations within the limits (:func:`singscan.measures.metrics.generic_rank`:
singular sets have measure zero).  Every caller — loading's length-scale check
(:func:`singscan.model.choices.check_scale_keeps_rank`), ``check``, sweeps, paths,
distances — gets it from :func:`estimate_generic_rank`, with one seed
(:data:`SEED`), cached per robot in memory and between runs on disk.
"""

from __future__ import annotations

import weakref

import numpy as np

import singscan.measures.metrics as metrics
from singscan.exceptions import RobotSpecError
from singscan.model.robot import Robot

#: Seed of the random configurations the rank is estimated on.
SEED = 12345

# Robots are immutable and hash by identity: a rank estimated once holds for
# the robot's lifetime, and the entry goes when the robot does.
_GENERIC_RANKS: weakref.WeakKeyDictionary[Robot, dict[tuple[tuple[int, ...], float], int]] = (
    weakref.WeakKeyDictionary()
)


def estimate_generic_rank(robot: Robot, tol: float = metrics.DEFAULT_TOL) -> int:
    """The largest rank of the robot's unit-free task Jacobian over :data:`SEED`'s
    random configurations (0 when the joints never move the task rows), cached.

    Args:
        robot: the robot.
        tol: relative rank tolerance (σ_i > tol·max(σ_1, 1) counts), in (0, 1).

    Returns:
        The rank, 0 ≤ rank ≤ min(m, n).
    """
    cache = _GENERIC_RANKS.setdefault(robot, {})
    key = (tuple(int(r) for r in robot.rows), float(tol))
    if key not in cache:
        cache[key] = _generic_rank_on_disk(robot, float(tol))
    return cache[key]


def generic_rank(robot: Robot, tol: float = metrics.DEFAULT_TOL) -> int:
    """The robot's generic rank for its task (estimated once per robot and ``tol``).

    The largest rank of the unit-free task Jacobian over random configurations
    within the limits (the held joints at ``q_ref``).

    Args:
        robot: the robot.
        tol: relative rank tolerance (σ_i > tol·max(σ_1, 1) counts), in (0, 1).

    Returns:
        The generic rank, 1 ≤ rank ≤ min(m, n).

    Raises:
        RobotSpecError: the rank is 0 (the joints never move the task rows).
    """
    rank = estimate_generic_rank(robot, tol)
    if rank == 0:
        raise RobotSpecError(
            f"{robot.name}: the joints {', '.join(robot.joints)} never move "
            f"the task rows {' '.join(robot.task)} of frame {robot.frame} "
            "(generic rank 0): choose another task, frame or joints"
        )
    return rank


def _generic_rank_on_disk(robot: Robot, tol: float) -> int:
    """The estimate of :func:`generic_rank`, kept on disk between runs: it is a
    pure function of the robot (its pickled recipe) and ``tol``."""
    import pickle

    from singscan._util.cache import cached

    def compute() -> int:
        rng = np.random.default_rng(SEED)
        return int(metrics.generic_rank(robot.jacobian, lambda k: robot.sample(rng, k), tol))

    try:
        key = pickle.dumps((robot, tol))
    except Exception:  # a robot that refuses to be serialised (mimic joints): no key
        return compute()
    return cached("generic-rank", key, compute)
