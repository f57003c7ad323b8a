"""The reference evaluation: one Pinocchio ``computeFrameJacobian`` per
configuration and a full SVD.  The fast paths are held to it, fall back to it
for the samples their screen rejects, and use it where their rewrite does not
apply (backend ``pinocchio``, unsupported chains, small numpy batches).
"""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from singscan.kernels.batch import Batch
from singscan.measures.metrics import RANK_FLOOR
from singscan.model.robot import Robot, frame_jacobian


def pinocchio_configurations(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration vectors for many configurations (vectorised
    :meth:`Robot.to_pinocchio`: continuous joints become (cos q, sin q), held
    joints keep their ``q_ref`` value).

    Args:
        robot: the robot.
        Q: ``(N, n)`` values of the moving joints (rad / m).

    Returns:
        ``(N, nq)`` Pinocchio configurations.
    """
    Q = np.asarray(Q, dtype=float)
    full = np.repeat(robot.q_ref[None, :], Q.shape[0], axis=0)
    for k in range(robot.n):
        i = int(robot.idx_q[k])
        if robot.continuous[k]:
            full[:, i] = np.cos(Q[:, k])
            full[:, i + 1] = np.sin(Q[:, k])
        else:
            full[:, i] = Q[:, k]
    return full


# A Pinocchio workspace per robot and thread (createData costs ~15 µs, a call on a
# few rows ~30 µs): the Robot value holds none to share, and threads must not share one.
_LOCAL = threading.local()


def _workspace(robot: Robot) -> pin.Data:
    cache = getattr(_LOCAL, "data", None)
    if cache is None:
        cache = _LOCAL.data = weakref.WeakKeyDictionary()
    data = cache.get(robot)
    if data is None:
        data = cache[robot] = robot.model.createData()
    return data


def jacobians_pinocchio(robot: Robot, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference kinematics: one Pinocchio ``computeFrameJacobian``
    (``LOCAL_WORLD_ALIGNED``) per configuration.

    Args:
        robot: the robot.
        Q: ``(N, n)`` values of the moving joints (rad / m).

    Returns:
        ``(J, R, p)``: the unit-free task Jacobians ``(N, m, n)`` (linear rows
        divided by the length scale L, prismatic columns multiplied by it),
        the frame rotations ``(N, 3, 3)`` and positions ``(N, 3)``, metres.
    """
    Q = np.asarray(Q, dtype=float)
    N = Q.shape[0]
    model, fid = robot.model, robot.frame_id
    data = _workspace(robot)
    J6 = np.empty((N, 6, model.nv))
    R = np.empty((N, 3, 3))
    p = np.empty((N, 3))
    Qp = pinocchio_configurations(robot, Q)
    for k in range(N):
        J6[k] = frame_jacobian(model, data, Qp[k], fid)
        M = data.oMf[fid]
        R[k] = M.rotation
        p[k] = M.translation
    # Task rows and moving-joint columns, unit-free (selection vectorised, not per row).
    J = (
        J6[:, robot.rows][:, :, robot.idx_v]
        * robot.row_scale[:, None]
        * robot.joint_scale[None, None, :]
    )
    return J, R, p


def measures(
    J: np.ndarray,
    generic_rank: int,
    tol: float,
    singular_values: Callable[[np.ndarray], np.ndarray] | None = None,
) -> tuple[np.ndarray, ...]:
    """Reference measures of a stack of Jacobians from a full SVD.

    Args:
        J: ``(N, m, n)`` Jacobians.
        generic_rank: r_g (0 ≤ r_g ≤ min(m, n)).
        tol: relative rank tolerance.
        singular_values: ``J ↦ (N, min(m, n))`` singular values, descending
            (default: LAPACK's, ``numpy.linalg.svd``; the compiled backend
            passes its Jacobi SVD).

    Returns:
        ``(σ_1, σ_{r_g}, Π_{i≤r_g} σ_i, rank)``, each ``(N,)``; rank counts
        σ_i > tol·max(σ_1, 1); σ_{r_g} = 0 and the product = 1 when r_g = 0.
    """
    N = J.shape[0]
    if N == 0:
        z = np.zeros(0)
        return z, z.copy(), z.copy(), np.zeros(0, dtype=int)
    if singular_values is None:
        s = np.linalg.svd(J, compute_uv=False)
    else:
        s = singular_values(J)
    rg = generic_rank
    sigma_max = s[:, 0]
    sigma_min = s[:, rg - 1] if rg > 0 else np.zeros(N)
    manip = np.prod(s[:, :rg], axis=1)
    rank = np.sum(s > tol * np.maximum(s[:, :1], RANK_FLOOR), axis=1)
    return sigma_max, sigma_min, manip, rank


def evaluate_reference(robot: Robot, Q: np.ndarray, generic_rank: int, tol: float) -> Batch:
    """:func:`singscan.kernels.evaluate` the slow, obvious way (Pinocchio loop +
    full SVD): the truth the fast backends are held to.

    Args:
        robot: the robot.
        Q: ``(N, n)`` joint values (rad / m).
        generic_rank: r_g (0 ≤ r_g ≤ min(m, n)).
        tol: relative rank tolerance.

    Returns:
        A :class:`~singscan.kernels.batch.Batch` of ``N`` rows.
    """
    J, R, p = jacobians_pinocchio(robot, np.asarray(Q, dtype=float))
    smax, smin, manip, rank = measures(J, generic_rank, tol)
    return Batch(smax, smin, manip, rank, R, p)


def svd_into(
    J: np.ndarray,
    rg: int,
    tol: float,
    where: np.ndarray,
    out: Batch,
    singular_values: Callable[[np.ndarray], np.ndarray] | None = None,
) -> None:
    """Write the full-SVD measures of ``J`` into rows ``where`` of ``out``
    (``singular_values`` as in :func:`measures`)."""
    smax, smin, manip, rank = measures(J, rg, tol, singular_values)
    out.sigma_max[where] = smax
    out.sigma_min[where] = smin
    out.manipulability[where] = manip
    out.rank[where] = rank
