"""The measures an aspect count needs at many points: certified radius and det J.

The certified radius is that of :mod:`singscan.clearance.local_radius` where it applies
(revolute serial chains with the full 6-row task, whose world-aligned Jacobian
the task Jacobian is): the largest of the Lipschitz, second-order and gap radii.
Elsewhere it is that of :mod:`singscan.clearance.radius`,
``r(x) = (σ_{r_g} - tol·max(σ_1, 1)) / ((1 + tol) L)``.  Either way no
configuration within ``r(x)`` of ``x`` (Euclidean, unit-free coordinates) has
rank below ``r_g``.  Both are computed for a batch from the batched Jacobians
of :mod:`singscan.kernels` (the same ``J̃`` ``radius.radii`` takes from Pinocchio).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from singscan.aspects.domain import Domain
from singscan.clearance.local_radius import in_scope, radii_and_sigmas
from singscan.clearance.radius import lipschitz_bound
from singscan.kernels import evaluate, jacobians
from singscan.measures.metrics import RANK_FLOOR
from singscan.model.robot import Robot


@dataclass(frozen=True)
class Measures:
    """Measures of ``N`` unit-free points.

    Attributes:
        radius: ``(N,)`` certified singularity-free radius (unit-free, rad), 0 if singular.
        det: ``(N,)`` det J̃ for a square Jacobian, else ``None``.
        sigma_min: ``(N,)`` σ_{r_g}.
    """

    radius: np.ndarray
    det: np.ndarray | None
    sigma_min: np.ndarray


def measure(
    robot: Robot,
    domain: Domain,
    X: np.ndarray,
    rg: int,
    tol: float,
    backend: str | None = None,
    with_det: bool = True,
) -> Measures:
    """Certified radii (and det J̃ when square) at the unit-free points ``X``.

    Args:
        robot: the robot.
        domain: its joint domain (``q = x · scale``).
        X: ``(N, n)`` unit-free points.
        rg: the generic rank.
        tol: the relative rank tolerance.
        backend: the kernels backend (``None``: ``$SINGSCAN_BACKEND`` or auto).
        with_det: whether to compute det J̃ (square Jacobians); without it the
            singular values come from :func:`singscan.kernels.evaluate`'s screen (faster).

    Returns:
        The :class:`Measures`.
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[0] == 0:
        empty = np.zeros(0)
        return Measures(empty, empty if robot.m == robot.n else None, empty)
    det = None
    if local_applies(robot):
        J, _, _ = jacobians(robot, X * domain.scale, backend)
        # The full task in world axes: J̃ is J6 with its linear rows divided by ℓ.
        radius, s = radii_and_sigmas(robot, J / robot.row_scale[None, :, None], tol, rg)
        det = np.linalg.det(J) if with_det and robot.m == robot.n else None
        return Measures(radius, det, s[:, rg - 1])
    if with_det:
        J, _, _ = jacobians(robot, X * domain.scale, backend)
        s = np.linalg.svd(J, compute_uv=False)
        s1, smin = s[:, 0], s[:, rg - 1]
        det = np.linalg.det(J) if robot.m == robot.n else None
    else:
        b = evaluate(robot, X * domain.scale, rg, tol, backend)
        s1, smin = b.sigma_max, b.sigma_min
    floor = tol * np.maximum(s1, RANK_FLOOR)
    L = lipschitz_bound(robot)
    with np.errstate(divide="ignore", invalid="ignore"):
        radius = (
            np.maximum(0.0, smin - floor) / ((1.0 + tol) * L)
            if L > 0
            else np.where(smin > floor, np.inf, 0.0)
        )
    return Measures(radius, det, smin)


def local_applies(robot: Robot) -> bool:
    """Whether :func:`measure` uses the radius of :mod:`singscan.clearance.local_radius`."""
    return robot.m == 6 and list(robot.rows) == list(range(6)) and in_scope(robot)
