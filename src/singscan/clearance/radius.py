"""Certified singularity-free radius: a Lipschitz bound of the Jacobian from the chain geometry.

Coordinates.  Distances are Euclidean in the unit-free joint coordinates
``x = q / joint_scale`` of :mod:`singscan.model.robot` (rad for revolute joints,
prismatic joints in units of the length scale ``ℓ``), so for an all-revolute
arm ``‖Δx‖`` is in radians and ``‖Δx‖·180/π`` in degrees.  ``J̃(x)`` is the
unit-free task Jacobian and ``s(x) = σ_{r_g}(J̃(x))``.

Certified radius (Weyl).  ``|σ_i(A) - σ_i(B)| ≤ ‖A - B‖₂`` for any matrices,
so if ``‖J̃(x) - J̃(x')‖₂ ≤ L ‖x - x'‖`` then ``s`` and ``σ_1`` are
``L``-Lipschitz, and ``x'`` keeps rank ``r_g`` (``s > tol·max(σ_1, 1)``, the
rank test of :mod:`singscan.measures.metrics`) whenever
``‖x' - x‖ < r(x) = (s(x) - tol·max(σ_1(x), 1)) / ((1 + tol) L)``: no
configuration inside that ball is singular.  ``r`` is 1-Lipschitz in ``x``.

The Lipschitz bound ``L``.  In ``LOCAL_WORLD_ALIGNED`` the column of a
revolute joint ``i`` (unit axis ``z_i`` through ``o_i``, frame origin ``p``,
``r_i = p - o_i``) is ``(z_i × r_i / ℓ, z_i)``; a prismatic column is
``(z_i, 0)`` once scaled.  Differentiating along joint ``k``:

* revolute ``k`` upstream of or equal to ``i``: the subtree turns rigidly
  about axis ``k``, so ``∂z_i = z_k × z_i`` and (Jacobi identity)
  ``∂(z_i × r_i) = z_k × (z_i × r_i)``: at most ``ρ_i/ℓ`` in the linear rows,
  ``1`` in the angular rows (``0`` when ``k = i``); a prismatic column ``i``
  moves by ``z_k × z_i``, at most 1;
* revolute ``k`` downstream of ``i``: only ``p`` moves, ``∂p = z_k × r_k``:
  at most ``ρ_k/ℓ`` in the linear rows of a revolute column, 0 otherwise;
* prismatic ``k`` (step ``ℓ`` per unit of ``x_k``): ``∂p = ℓ z_k``, so a
  revolute column upstream moves by ``z_i × z_k``, at most 1; nothing else.

``ρ_i`` bounds ``‖p - o_i‖`` from the chain: the sum of the joint-placement
offsets after joint ``i`` up to the frame, plus the frame's offset, plus the
largest stroke of each prismatic joint in between (held joints count at their
reference values).  Rows outside the task drop out.  With ``M_k`` the
Frobenius bound of ``∂J̃/∂x_k`` (root of the sum of the squares above over
``i``), ``‖ΔJ̃‖₂ ≤ ‖ΔJ̃‖_F ≤ Σ_k M_k |Δx_k| ≤ L ‖Δx‖`` with
``L = (Σ_k M_k²)^½`` (Cauchy–Schwarz).  Planar 2R, ``ℓ = ℓ₁ + ℓ₂``:
``M₁² = ((ℓ₁+ℓ₂)² + ℓ₂²)/ℓ²`` and ``M₂² = 2ℓ₂²/ℓ²``, both attained at ``θ₂ = 0``.

The first joint.  Turning the first moving joint turns the whole Jacobian
(``J̃ → diag(R, R) J̃``) and changes no singular value when the task rows are
rotation-invariant (:func:`invariant_joint`), so its ``M_k`` drops out of ``L``
(for the 2R, ``L = √2 ℓ₂/ℓ``): the bound is on how fast the singular values
can change, which is all the certificate needs.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
import pinocchio as pin

from singscan.classify.analysis import generic_rank
from singscan.kernels.reference import jacobians_pinocchio
from singscan.measures.metrics import RANK_FLOOR
from singscan.model.kinematics import frame_jacobian
from singscan.model.robot import Robot

#: L per robot (a Robot is immutable and hashes by identity).
_BOUNDS: weakref.WeakKeyDictionary[Robot, float] = weakref.WeakKeyDictionary()


def _chain_offsets(robot: Robot) -> tuple[list[int], dict[int, float], float]:
    """Joints supporting the frame, the offset length each contributes, the frame's offset."""
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q_ref)
    frame = model.frames[robot.frame_id]
    chain = [j for j in model.supports[frame.parentJoint] if j > 0]
    moving = dict(zip(robot.joint_ids, range(robot.n)))
    step: dict[int, float] = {}
    for j in chain:
        if j in moving:
            k = moving[j]
            stroke = float(np.max(np.abs(robot.limits[k]))) if robot.prismatic[k] else 0.0
            step[j] = math.hypot(*model.jointPlacements[j].translation) + stroke
        else:  # held at its reference value: its offset is what it is there
            step[j] = math.hypot(*data.liMi[j].translation)
    # hypot, not a norm of squares: tiny offsets must not underflow to 0
    return chain, step, math.hypot(*frame.placement.translation)


def lipschitz_bounds(robot: Robot) -> np.ndarray:
    """Per-joint bounds ``M_k ≥ sup_x ‖∂J̃/∂x_k‖_F`` from the chain geometry.

    Args:
        robot: the robot (its task, frame, moving joints and length scale).

    Returns:
        ``(n,)`` unit-free bounds; ``L = ‖M‖₂`` bounds ``‖J̃(x) - J̃(x')‖₂ / ‖x - x'‖``.
    """
    model = robot.model
    chain, step, tip = _chain_offsets(robot)
    # ρ_j: bound of the distance from joint j's axis point to the frame origin.
    rho: dict[int, float] = {}
    total = tip
    for j in reversed(chain):
        rho[j] = total
        total += step[j]
    lin = any(r < 3 for r in robot.rows)
    ang = any(r >= 3 for r in robot.rows)
    ell = robot.length_scale
    ids = robot.joint_ids
    M2 = np.zeros(robot.n)
    for k, jk in enumerate(ids):
        for i, ji in enumerate(ids):
            if ji not in rho or jk not in rho:
                continue  # a joint that does not move the frame has a zero column
            k_up = jk in model.supports[ji]  # k upstream of or equal to i
            i_up = ji in model.supports[jk] and ji != jk  # i strictly upstream of k
            lin_b = ang_b = 0.0
            if not robot.prismatic[k]:
                if k_up and not robot.prismatic[i]:
                    lin_b, ang_b = rho[ji] / ell, (0.0 if i == k else 1.0)
                elif k_up:
                    lin_b = 1.0
                elif i_up and not robot.prismatic[i]:
                    lin_b = rho[jk] / ell
            elif i_up and not robot.prismatic[i]:
                lin_b = 1.0
            M2[k] += (lin_b**2 if lin else 0.0) + (ang_b**2 if ang else 0.0)
    return np.sqrt(M2)


def _block_invariant(rows: set[int], axis: np.ndarray) -> bool:
    """Whether the coordinate rows ``rows`` of a 3-vector span a subspace that every
    rotation about ``axis`` maps onto itself."""
    if len(rows) in (0, 3):
        return True
    c = int(np.argmax(np.abs(axis)))
    if abs(axis[c]) < 1 - 1e-9:
        return False
    return rows in ({c}, {0, 1, 2} - {c})


def invariant_joint(robot: Robot) -> int | None:
    """The moving joint whose motion changes no singular value of the task Jacobian.

    The first moving joint of the chain moves everything after it rigidly: a
    prismatic one changes no column, a revolute one turns every column by the same
    rotation ``R`` about its (fixed) axis, ``J̃ → diag(R, R) J̃``, which keeps the
    singular values whenever the task rows span subspaces that ``R`` maps onto
    themselves (all or none of a block; ``x y`` or ``z`` alone about a z axis).

    Args:
        robot: the robot.

    Returns:
        Its index in ``q``, or ``None``.
    """
    model = robot.model
    chain, _, _ = _chain_offsets(robot)
    moving = [k for k, j in enumerate(robot.joint_ids) if j in chain]
    if not moving:
        return None
    k0 = min(moving, key=lambda k: len(model.supports[robot.joint_ids[k]]))
    if robot.prismatic[k0]:
        return k0
    q = robot.to_pinocchio(robot.clip(np.zeros(robot.n)))
    J6 = frame_jacobian(model, model.createData(), q, robot.frame_id)
    axis = J6[3:, robot.idx_v[k0]]
    lin = {int(r) for r in robot.rows if r < 3}
    ang = {int(r) - 3 for r in robot.rows if r >= 3}
    return k0 if _block_invariant(lin, axis) and _block_invariant(ang, axis) else None


def lipschitz_bound(robot: Robot) -> float:
    """``L``: ``|σ_i(J̃(x)) - σ_i(J̃(x'))| ≤ L ‖x - x'‖₂`` for all x, x' (cached per robot).

    ``L = ‖M‖₂`` over the joints other than :func:`invariant_joint`: with ``x'_0``
    moved back to ``x_0`` the singular values stay, and the rest is Weyl's
    inequality with ``‖J̃(x) - J̃(x'')‖₂ ≤ Σ_{k≠0} M_k |Δx_k|``.

    Args:
        robot: the robot.

    Returns:
        The unit-free bound (the module docstring derives it).
    """
    if robot not in _BOUNDS:
        M = lipschitz_bounds(robot)
        k0 = invariant_joint(robot)
        if k0 is not None:
            M[k0] = 0.0
        _BOUNDS[robot] = float(np.linalg.norm(M))
    return _BOUNDS[robot]


def sigmas(robot: Robot, Q: np.ndarray, rg: int) -> tuple[np.ndarray, np.ndarray]:
    """``(σ_1, σ_{r_g})`` of the unit-free Jacobian at each row of ``Q``."""
    # Pinocchio's Jacobians with the selection and scaling done for the whole
    # batch: the values of robot.jacobian (the same operations), twice as fast.
    J = jacobians_pinocchio(robot, np.atleast_2d(np.asarray(Q, dtype=float)))[0]
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, 0], s[:, rg - 1]


def radii(robot: Robot, Q: np.ndarray, tol: float, rg: int | None = None) -> np.ndarray:
    """Certified singularity-free radii ``r(q) = (σ_{r_g} - tol·max(σ_1, 1)) / ((1 + tol) L)``.

    Args:
        robot: the robot.
        Q: ``(N, n)`` configurations (rad / m).
        tol: the relative rank tolerance of :class:`singscan.classify.analysis.Settings`.
        rg: the generic rank (estimated when omitted).

    Returns:
        ``(N,)`` radii in unit-free joint coordinates (rad), 0 at singular configurations.
    """
    rg = generic_rank(robot, tol) if rg is None else rg
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    s1, s = sigmas(robot, Q, rg)
    return radii_from_sigmas(robot, s1, s, tol)


def radii_from_sigmas(robot: Robot, s1: np.ndarray, s: np.ndarray, tol: float) -> np.ndarray:
    """The radii of :func:`radii` from ``σ_1`` and ``σ_{r_g}`` computed elsewhere.

    Args:
        robot: the robot (for its Lipschitz bound).
        s1: ``(N,)`` σ_1 of the unit-free Jacobians; s: ``(N,)`` their σ_{r_g}.
        tol: the relative rank tolerance.

    Returns:
        ``(N,)`` radii (rad), as :func:`radii`.
    """
    # The rank test counts σ > tol·max(σ_1, RANK_FLOOR); that threshold is (tol·L)-Lipschitz too.
    floor = tol * np.maximum(s1, RANK_FLOOR)
    with np.errstate(divide="ignore"):  # L = 0: the singular values never change, r = ∞
        return np.maximum(0.0, s - floor) / ((1.0 + tol) * lipschitz_bound(robot))
