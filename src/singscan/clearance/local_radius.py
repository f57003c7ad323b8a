"""A tighter certified singularity-free radius: the Jacobian's own derivative at the
point, and a global bound on its second derivative.

:mod:`singscan.clearance.radius` certifies ``r = a / L`` with ``a = (σ_{r_g} - tol·max(σ_1, 1))
/ (1 + tol)`` and ``L`` a global Lipschitz bound of ``J̃``.  Near a singularity the
Jacobian changes much more slowly than ``L`` allows in most directions, so this
module bounds the change along a segment ``x + s u`` (``‖u‖ = 1``) by Taylor's
formula with the derivative *at the point* and a global second-order term::

    ‖J̃(x + ρu) - J̃(x)‖₂ ≤ ρ ‖D_u J̃(x)‖_F + ρ²/2 · sup ‖d²J̃/ds²‖_F ≤ L₁ ρ + M₂ ρ²/2,

with ``L₁ = λ_max(G)^½``, ``G_kl = ⟨∂_k J̃(x), ∂_l J̃(x)⟩_F`` (so ``‖D_u J̃‖_F² = uᵀGu``)
and ``M₂`` below.  Weyl's inequality as in :mod:`singscan.clearance.radius` then keeps the rank
for every ``ρ < r₂ = 2a / (L₁ + (L₁² + 2 M₂ a)^½)``, the positive root of
``M₂ρ²/2 + L₁ρ = a``.  The radius returned is ``max(r, r₂)``: both are certified.

Derivatives of the columns (revolute joints, world axes at the frame origin ``p``;
``c_i = (v_i, z_i)``, ``v_i = z_i × (p - o_i)``): for ``k`` upstream of or equal to
``i`` the subtree turns rigidly about axis ``k``, ``∂_k v_i = z_k × v_i`` and
``∂_k z_i = z_k × z_i``; for ``k`` downstream only ``p`` moves,
``∂_k v_i = z_i × v_k`` and ``∂_k z_i = 0``.  So ``∂_k J`` is built from the columns
of ``J`` itself.  Differentiating once more, with ``‖z‖ = 1`` and ``‖v_j‖ ≤ ρ_j``
(the chain bound of :mod:`singscan.clearance.radius`)::

    k ≤ i:  ‖∂_l ∂_k v_i‖ ≤ [l < k] ρ_i + (ρ_i if l ≤ i else ρ_l)
    k > i:  ‖∂_l ∂_k v_i‖ ≤ [l < i] ρ_k + (ρ_k if l ≤ k else ρ_l)
    k < i:  ‖∂_l ∂_k z_i‖ ≤ [l < k] + [l < i];   k ≥ i: 0

(linear rows divided by ``ℓ``; rows outside the task drop out).  With ``B_i`` the
symmetrised matrix of these bounds, ``‖d²c̃_i/ds²‖ ≤ |u|ᵀ B_i |u| ≤ λ_max(B_i)``, and
``M₂ = (Σ_i λ_max(B_i)²)^½``.  The first moving joint drops out of both when it
changes no singular value (:func:`singscan.clearance.radius.invariant_joint`).

Scope: serial chains of revolute joints whose moving joints all carry the frame,
in chain order; elsewhere :func:`local_radii` returns the radius of
:mod:`singscan.clearance.radius` unchanged.
"""

from __future__ import annotations

import weakref

import numpy as np

from singscan.classify.analysis import generic_rank
from singscan.clearance.radius import _chain_offsets, invariant_joint, lipschitz_bound, radii
from singscan.measures.metrics import RANK_FLOOR
from singscan.model.kinematics import frame_jacobian
from singscan.model.robot import Robot

#: Per robot: the second-order bound M₂ and the mask of joints kept, or None (out of scope).
_PLANS: weakref.WeakKeyDictionary[Robot, tuple[float, np.ndarray] | None] = (
    weakref.WeakKeyDictionary()
)


def _plan(robot: Robot) -> tuple[float, np.ndarray] | None:
    """``(M₂, keep)`` for a robot in scope, else ``None``."""
    if robot in _PLANS:
        return _PLANS[robot]
    plan = None
    chain, step, tip = _chain_offsets(robot)
    ids = list(robot.joint_ids)
    in_order = [j for j in chain if j in ids] == ids
    if in_order and not np.any(robot.prismatic):
        rho_by_id: dict[int, float] = {}
        total = tip
        for j in reversed(chain):
            rho_by_id[j] = total
            total += step[j]
        rho = np.array([rho_by_id[j] for j in ids]) / robot.length_scale
        lin = any(r < 3 for r in robot.rows)
        ang = any(r >= 3 for r in robot.rows)
        n = robot.n
        keep = np.ones(n, dtype=bool)
        k0 = invariant_joint(robot)
        if k0 is not None:
            keep[k0] = False
        lam = []
        for i in range(n):
            B = np.zeros((n, n))
            for k in range(n):
                for m in range(n):
                    if not (keep[k] and keep[m]):
                        continue
                    if k <= i:
                        bv = (m < k) * rho[i] + (rho[i] if m <= i else rho[m])
                    else:
                        bv = (m < i) * rho[k] + (rho[k] if m <= k else rho[m])
                    bz = float((m < k) + (m < i)) if k < i else 0.0
                    B[k, m] = np.sqrt((bv**2 if lin else 0.0) + (bz**2 if ang else 0.0))
                    # (l, k) order: B[k, m] bounds ∂_m ∂_k; symmetrised below
            lam.append(float(np.max(np.linalg.eigvalsh(0.5 * (B + B.T)))))
        plan = (float(np.linalg.norm(lam)), keep)
    _PLANS[robot] = plan
    return plan


def _world_jacobians(robot: Robot, Q: np.ndarray) -> np.ndarray:
    """``(N, 6, n)`` world-aligned Jacobians (physical units) of the moving joints."""
    data = robot.model.createData()
    return np.stack(
        [
            frame_jacobian(robot.model, data, robot.to_pinocchio(q), robot.frame_id)[:, robot.idx_v]
            for q in Q
        ]
    )


def column_derivatives(robot: Robot, Q: np.ndarray, J6: np.ndarray | None = None) -> np.ndarray:
    """``(N, n, m, n)``: ``∂J̃/∂x_k`` (unit-free task Jacobian) at each row of ``Q``,
    index ``k`` before the task rows and the columns.

    Args:
        robot: a robot in the scope of this module (revolute serial chain).
        Q: ``(N, n)`` joint values (rad).
        J6: their world-aligned Jacobians, when already computed.

    Returns:
        The derivatives, from the columns of the world-aligned Jacobians.
    """
    J6 = _world_jacobians(robot, np.atleast_2d(Q)) if J6 is None else J6
    v, z = J6[:, :3], J6[:, 3:]
    n = robot.n
    # [N, 3, k, i] pairs: z_k × v_i, z_k × z_i (k ≤ i) and z_i × v_k (k > i).
    zk_vi = np.cross(z[:, :, :, None], v[:, :, None, :], axis=1)
    zk_zi = np.cross(z[:, :, :, None], z[:, :, None, :], axis=1)
    up = np.triu(np.ones((n, n), dtype=bool))[None, None]  # k ≤ i
    lin = np.where(up, zk_vi, np.transpose(zk_vi, (0, 1, 3, 2)))
    ang = np.where(up, zk_zi, 0.0)
    D = np.concatenate([lin, ang], axis=1)  # (N, 6, k, i)
    D = np.transpose(D, (0, 2, 1, 3))[:, :, robot.rows, :]
    return D * robot.row_scale[None, None, :, None]


def local_radii(robot: Robot, Q: np.ndarray, tol: float, rg: int | None = None) -> np.ndarray:
    """Certified singularity-free radii, ``max`` of :func:`singscan.clearance.radius.radii` and the
    second-order radius of this module (see the module docstring).

    Args:
        robot: the robot.
        Q: ``(N, n)`` configurations (rad).
        tol: the relative rank tolerance.
        rg: the generic rank (estimated when omitted).

    Returns:
        ``(N,)`` radii in unit-free joint coordinates (rad), 0 at singular configurations.
    """
    rg = generic_rank(robot, tol) if rg is None else rg
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    plan = _plan(robot)
    if plan is None or Q.shape[0] == 0:
        return radii(robot, Q, tol, rg)
    M2, keep = plan
    J6 = _world_jacobians(robot, Q)
    J = J6[:, robot.rows, :] * robot.row_scale[None, :, None]  # revolute: no column scale
    s = np.linalg.svd(J, compute_uv=False)
    a = np.maximum(0.0, s[:, rg - 1] - tol * np.maximum(s[:, 0], RANK_FLOOR)) / (1.0 + tol)
    L = lipschitz_bound(robot)
    with np.errstate(divide="ignore"):  # as radius.radii: L = 0 never changes a value
        base = a / L
    if keep.any():  # a one-joint arm whose joint changes no singular value has none
        D = column_derivatives(robot, Q, J6)[:, keep].reshape(Q.shape[0], int(keep.sum()), -1)
        G = D @ np.transpose(D, (0, 2, 1))
        L1 = np.sqrt(np.maximum(np.linalg.eigvalsh(G)[:, -1], 0.0))
    else:
        L1 = np.zeros(Q.shape[0])
    root = L1 + np.sqrt(L1 * L1 + 2.0 * M2 * a)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = np.where(root > 0, 2.0 * a / root, np.where(a > 0, np.inf, 0.0))
    return np.maximum(base, np.where(a > 0, r2, 0.0))
