"""A tighter certified singularity-free radius: the Jacobian's own first and second
derivatives at the point, and global bounds on its second and third derivatives.

:mod:`singscan.clearance.radius` certifies ``r = a / L`` with ``a = (σ_{r_g} - tol·max(σ_1, 1))
/ (1 + tol)`` and ``L`` a global Lipschitz bound of ``J̃``.  Near a singularity the
Jacobian changes much more slowly than ``L`` allows in most directions, so this
module bounds the change along a segment ``x + s u`` (``‖u‖ = 1``) by Taylor's
formula with the derivative *at the point* and a global second-order term, and then a
gap radius that lets only the smallest singular values' own rates count::

    ‖J̃(x + ρu) - J̃(x)‖₂ ≤ ρ ‖D_u J̃(x)‖₂ + ρ²/2 · sup ‖d²J̃/ds²‖₂ ≤ L₁ ρ + M₂ ρ²/2,

with ``L₁`` the rate (below) of the derivatives ``∂_k J̃(x)`` (at most
``λ_max(G)^½``, ``G_kl = ⟨∂_k J̃(x), ∂_l J̃(x)⟩_F``, since ``‖D_u J̃‖_F² = uᵀGu``)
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
``M₂ = (Σ_i λ_max(B_i)²)^½``.  The first moving joint drops out of all three when it
changes no singular value (:func:`singscan.clearance.radius.invariant_joint`).

Third order and the second derivative at the point.  The same rules give
``∂_l ∂_k c_i`` exactly from the columns at ``x`` (:func:`second_derivatives`),
and applied three times they bound ``‖∂_m ∂_l ∂_k c_i‖`` by sums of ``ρ_j`` (each
term of the product rule is a nested cross product of unit axes and one ``v_j``,
so of norm at most ``ρ_j``; :func:`_derive` enumerates the terms).  With
``B_i[k, l, m]`` those bounds (the least over the orderings of ``k, l, m``: mixed
partials commute), ``‖d³c̃_i/ds³‖ ≤ Σ |u_k u_l u_m| B_i[k, l, m] ≤ ‖B_i‖₂`` with
``B_i`` read as an ``n × n²`` matrix (``‖u ⊗ u‖ = 1``), and
``M₃ = (Σ_i ‖B_i‖₂²)^½ ≥ sup ‖d³J̃/ds³‖₂``.  Taylor's formula with integral
remainder then bounds, for any fixed compression ``X = PᵀJ̃Q`` (``P``, ``Q`` with
orthonormal columns, so ``‖PᵀMQ‖₂ ≤ ‖M‖₂``)::

    ‖X(x + ρu) - X(x) - ρ D_u X(x)‖₂ ≤ min(M₂ρ²/2,  ρ² s_X/2 + M₃ρ³/6),

with ``s_X ≥ ‖D²_u X(x)‖₂`` for every unit ``u``.

Rates (:func:`_rate`).  For blocks ``T_k`` (``k`` over the kept joints, or over
unordered pairs with the weights ``w`` below for second derivatives; ``‖w‖ = 1``
either way) ``max_{‖w‖=1} ‖Σ_k w_k T_k‖₂`` is at most each of
``λ_max(G)^½`` (``G_kl = ⟨T_k, T_l⟩_F``: ``‖·‖₂ ≤ ‖·‖_F``),
``λ_max(Σ_k T_k T_kᵀ)^½`` (``Σ w_k T_k = [T_1 … T_K](w ⊗ I)`` and ``w ⊗ I`` has
orthonormal columns) and ``λ_max(Σ_k T_kᵀ T_k)^½`` (the transpose); the least is
taken.  Second derivatives are symmetric (``∂_k∂_l = ∂_l∂_k``), so the ordered pairs
fold into unordered ones: ``Σ_kl u_k u_l H_kl = Σ_{k≤l} w_kl H'_kl`` with
``w = (u_k², √2 u_k u_l)`` of norm ``Σ_k u_k⁴ + 2Σ_{k<l} u_k² u_l² = 1`` and
``H'_kk = H_kk``, ``H'_kl = √2 H_kl``.  ``L₁`` and ``S`` are the rates of ``∂_k J̃(x)``
and ``∂_k ∂_l J̃(x)``.

The gap radius.  Weyl's bound lets every part of ``ΔJ̃`` lower ``σ_{r_g}``; most
of it only turns the singular vectors.  With the SVD ``J̃(x) = U Σ Vᵀ`` and
``r = r_g``, compress ``A(h) = U_rᵀ J̃(x + h) V_r = Σ_r + Ẽ(h)``.  By
interlacing ``σ_r(J̃(x + h)) ≥ σ_min(A(h))``, and ``σ_min(A) > τ`` exactly when
``A + F`` is nonsingular for every ``‖F‖₂ ≤ τ``.  Split the singular directions
into ``L`` (the ``k = r - p`` leading ones), ``A`` (the next ``p - 1``) and ``B``
(the last), ``p = 1 … GAP_BLOCKS``, and write ``R_XY ≥ ‖(Ẽ + F)_XY‖`` for the
blocks: on the ball ``‖h‖ ≤ ρ``, ``R_XY = ρ t_XY + min(M₂ρ²/2, ρ² s_XY/2 +
M₃ρ³/6) + τ`` with ``t_XY``, ``s_XY`` the rates of the compressed first and second
derivatives ``U_Xᵀ ∂J̃ V_Y`` (``t_BB`` is the gradient of ``σ_r`` itself).  Twice
the Schur complement: ``(A + F)_LL`` is invertible with inverse of norm at most
``1/g`` when ``g = σ_k - R_LL > 0``; then ``A + F`` is nonsingular exactly when
``S = (A + F)_{A∪B} - (A + F)_{A∪B, L} (A + F)_LL⁻¹ (A + F)_{L, A∪B}`` is, and
``S = Σ_{A∪B} + Ẽ'`` with ``‖Ẽ'_XY‖ ≤ β_XY = R_XY + R_XL R_LY / g``
(``X, Y ∈ {A, B}``).  Again, ``S_AA`` is invertible when ``g₂ = σ_{r-1} - β_AA > 0``
and then ``S`` is nonsingular when its scalar complement is nonzero, which holds when::

    σ_r - β_BB - β_AB β_BA / g₂ > 0.

(``p = 1``: ``A`` is empty and the test is ``σ_r - β_BB > 0``; ``k = 0``: ``L``
is empty and ``β = R``.)  ``τ = tol·max(σ_1 + ρ L₁ + min(M₂ρ²/2, ρ²S/2 + M₃ρ³/6),
1)`` bounds the rank test's threshold at ``x + h`` (Weyl).  Every term grows with
``ρ``, so the three inequalities hold on an interval ``[0, ρ*)``, whose end is found
by bisection (``GAP_STEPS`` halvings, keeping the end at which they hold); the
largest over ``p`` is taken.  No configuration in that ball has rank below ``r_g``.

Scope: serial chains of revolute joints whose moving joints all carry the frame,
in chain order; elsewhere :func:`local_radii` returns the radius of
:mod:`singscan.clearance.radius` unchanged.
"""

from __future__ import annotations

import itertools
import math
import weakref
from dataclasses import dataclass

import numpy as np

from singscan.classify.analysis import generic_rank
from singscan.clearance.radius import _chain_offsets, invariant_joint, lipschitz_bound, radii
from singscan.measures.metrics import RANK_FLOOR
from singscan.model.kinematics import frame_jacobian
from singscan.model.robot import Robot


@dataclass(frozen=True)
class _Plan:
    """What the bounds of one robot in scope need.

    Attributes:
        M2: the global second-order bound.
        M3: the global third-order bound.
        keep: ``(n,)`` the joints kept (all but :func:`singscan.clearance.radius.invariant_joint`).
        rho: ``(n,)`` the chain bounds ``ρ_j`` of ``‖v_j‖``, divided by ``ℓ``.
        lin: whether the task has linear rows; ang: whether it has angular rows.
    """

    M2: float
    M3: float
    keep: np.ndarray
    rho: np.ndarray
    lin: bool
    ang: bool


#: Per robot: its :class:`_Plan`, or None (out of scope).
_PLANS: weakref.WeakKeyDictionary[Robot, _Plan | None] = weakref.WeakKeyDictionary()


def _plan(robot: Robot) -> _Plan | None:
    """The :class:`_Plan` of a robot in scope, else ``None``."""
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
        keep = np.ones(robot.n, dtype=bool)
        k0 = invariant_joint(robot)
        if k0 is not None:
            keep[k0] = False
        M2 = float(_second_order(rho[None, :], keep, lin, ang)[0])
        M3 = _third_order(rho, keep, lin, ang)
        plan = _Plan(M2, M3, keep, rho, lin, ang)
    _PLANS[robot] = plan
    return plan


def _second_order(rho: np.ndarray, keep: np.ndarray, lin: bool, ang: bool) -> np.ndarray:
    """``(N,)`` the bound ``M₂`` of the module docstring for ``(N, n)`` bounds ``ρ`` of
    ``‖v_j‖`` (the chain's)."""
    N, n = rho.shape
    k, m = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    mask = (keep[k] & keep[m]).astype(float)
    rk, rm = rho[:, k], rho[:, m]  # (N, n, n)
    total = np.zeros(N)
    for i in range(n):
        ri = rho[:, i, None, None]
        # B[k, m] bounds ‖∂_m ∂_k c_i‖; symmetrised below.
        bv = np.where(
            k <= i,
            (m < k) * ri + np.where(m <= i, ri, rm),
            (m < i) * rk + np.where(m <= k, rk, rm),
        )
        bz = np.where(k < i, (m < k).astype(float) + (m < i), 0.0)
        # (N, n, n) whichever rows the task has: bz alone is (n, n).
        B = np.sqrt((bv**2 if lin else 0.0) + np.broadcast_to(bz**2 if ang else 0.0, bv.shape))
        B = B * mask
        lam = np.linalg.eigvalsh(0.5 * (B + np.transpose(B, (0, 2, 1))))[:, -1]
        total += lam * lam
    return np.sqrt(total)


def _derive(terms: list[tuple[tuple[int, ...], int | None]], l: int) -> list:
    """``∂_l`` of a sum of nested cross products (the module docstring's rules).

    A term ``(zs, v)`` is a nested cross product of the unit axes ``z_a`` (``a`` in
    ``zs``) and, for linear rows, one ``v_v`` (``v = None``: angular rows, axes only);
    its norm is at most ``ρ_v`` (or 1).  By the product rule ``∂_l`` of the term is the
    sum of the terms with one factor differentiated: ``∂_l z_a = z_l × z_a`` for
    ``l < a`` (else 0) adds ``z_l``; ``∂_l v_j = z_l × v_j`` for ``l ≤ j`` adds ``z_l``,
    and ``∂_l v_j = z_j × v_l`` for ``l > j`` adds ``z_j`` and turns ``v_j`` into ``v_l``.
    """
    out = []
    for zs, v in terms:
        out += [(zs + (l,), v) for a in zs if l < a]
        if v is not None:
            out.append((zs + (l,), v) if l <= v else (zs + (v,), l))
    return out


#: Chains of more kept joints get no third-order bound (``M₃ = ∞``: the second-order
#: remainder alone, still certified): its expansion costs O(n⁴) Python steps, 0.1 s at 12
#: joints but 30 s at 40 and hours at 120.
THIRD_ORDER_MAX_JOINTS = 12


def _third_order(rho: np.ndarray, keep: np.ndarray, lin: bool, ang: bool) -> float:
    """``M₃ ≥ sup ‖d³J̃(x + su)/ds³‖₂`` over ``x`` and unit ``u``: the module docstring's
    third-order bound from the chain bounds ``ρ`` (divided by ``ℓ``); ``inf`` beyond
    :data:`THIRD_ORDER_MAX_JOINTS` kept joints."""
    n = rho.shape[0]
    kept = [k for k in range(n) if keep[k]]
    if len(kept) > THIRD_ORDER_MAX_JOINTS:
        return math.inf
    total = 0.0
    for i in range(n):
        B = np.zeros((n, n, n))
        for k in kept:
            for l in kept:
                for m in kept:
                    # ∂_m ∂_l ∂_k of the column, starting from v_i and z_i.
                    tv: list = [((), i)]
                    tz: list = [((i,), None)]
                    for d in (k, l, m):
                        tv, tz = _derive(tv, d), _derive(tz, d)
                    bv = sum(rho[v] for _, v in tv)
                    B[k, l, m] = math.sqrt((bv**2 if lin else 0.0) + (len(tz) ** 2 if ang else 0.0))
        # Mixed partials commute: each ordering bounds the same derivative.
        B = np.minimum.reduce([np.transpose(B, p) for p in itertools.permutations(range(3))])
        # |Σ u_k u_l u_m b_klm| ≤ ‖B as an n × n² matrix‖₂ for unit u (‖u ⊗ u‖ = 1).
        total += float(np.linalg.norm(B.reshape(n, n * n), 2)) ** 2
    return math.sqrt(total)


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


def second_derivatives(robot: Robot, J6: np.ndarray) -> np.ndarray:
    """``(N, n, n, m, n)``: ``∂²J̃/∂x_k∂x_l`` (unit-free task Jacobian), index ``k, l``
    before the task rows and the columns, from world-aligned Jacobians.

    The module docstring's column rules applied twice: with ``∂_l z_k = [l < k] z_l × z_k``
    and ``∂_l v_i = z_l × v_i`` (``l ≤ i``) or ``z_i × v_l`` (``l > i``),
    ``∂_l ∂_k v_i = ∂_l z_k × v_i + z_k × ∂_l v_i`` for ``k ≤ i``,
    ``∂_l z_i × v_k + z_i × ∂_l v_k`` for ``k > i``, and
    ``∂_l ∂_k z_i = ∂_l z_k × z_i + z_k × ∂_l z_i`` for ``k < i`` (0 otherwise).

    Args:
        robot: a robot for which :func:`in_scope` holds.
        J6: ``(N, 6, n)`` world-aligned frame Jacobians (physical units).

    Returns:
        The second derivatives.
    """
    v, z = J6[:, :3], J6[:, 3:]
    n = robot.n
    up = np.triu(np.ones((n, n), dtype=bool))  # [k, i]: k ≤ i
    zv = np.cross(z[:, :, :, None], v[:, :, None, :], axis=1)  # [a, b]: z_a × v_b
    zz = np.cross(z[:, :, :, None], z[:, :, None, :], axis=1)
    dv = np.where(up[None, None], zv, np.transpose(zv, (0, 1, 3, 2)))  # [l, i]: ∂_l v_i
    dz = np.where(np.triu(up, 1)[None, None], zz, 0.0)  # [l, i]: ∂_l z_i
    X = np.cross
    # Axes [N, 3, l, k, i].
    lin_up = X(dz[:, :, :, :, None], v[:, :, None, None, :], axis=1) + X(
        z[:, :, None, :, None], dv[:, :, :, None, :], axis=1
    )
    lin_down = X(dz[:, :, :, None, :], v[:, :, None, :, None], axis=1) + X(
        z[:, :, None, None, :], dv[:, :, :, :, None], axis=1
    )
    lin = np.where(up[None, None, None], lin_up, lin_down)
    ang = X(dz[:, :, :, :, None], z[:, :, None, None, :], axis=1) + X(
        z[:, :, None, :, None], dz[:, :, :, None, :], axis=1
    )
    ang = np.where(np.triu(up, 1)[None, None, None], ang, 0.0)
    H = np.concatenate([lin, ang], axis=1)  # (N, 6, l, k, i)
    H = np.transpose(H, (0, 3, 2, 1, 4))[:, :, :, robot.rows, :]
    return H * robot.row_scale[None, None, None, :, None]


def local_radii(robot: Robot, Q: np.ndarray, tol: float, rg: int | None = None) -> np.ndarray:
    """Certified singularity-free radii: the largest of :func:`singscan.clearance.radius.radii`, the
    second-order radius and the gap radius of this module (see the module docstring).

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
    if _plan(robot) is None or Q.shape[0] == 0:
        return radii(robot, Q, tol, rg)
    return radii_from_world(robot, _world_jacobians(robot, Q), tol, rg)


def in_scope(robot: Robot) -> bool:
    """Whether :func:`radii_from_world` applies (a revolute serial chain in chain order)."""
    return _plan(robot) is not None


def radii_from_world(robot: Robot, J6: np.ndarray, tol: float, rg: int) -> np.ndarray:
    """The radii of :func:`local_radii` from world-aligned Jacobians computed elsewhere.

    Args:
        robot: a robot for which :func:`in_scope` holds.
        J6: ``(N, 6, n)`` world-aligned frame Jacobians (physical units).
        tol: the relative rank tolerance.
        rg: the generic rank.

    Returns:
        ``(N,)`` radii (rad), 0 at singular configurations.
    """
    return radii_and_sigmas(robot, J6, tol, rg)[0]


def radii_and_sigmas(
    robot: Robot, J6: np.ndarray, tol: float, rg: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`radii_from_world` and the singular values of the unit-free task Jacobians.

    Args:
        robot, J6, tol, rg: as in :func:`radii_from_world`.

    Returns:
        ``(radius, s)``: ``(N,)`` radii (rad) and ``(N, min(m, n))`` singular values.
    """
    plan = _plan(robot)
    assert plan is not None
    keep = plan.keep
    N = J6.shape[0]
    J = J6[:, robot.rows, :] * robot.row_scale[None, :, None]  # revolute: no column scale
    U, s, Vt = np.linalg.svd(J)
    a = np.maximum(0.0, s[:, rg - 1] - tol * np.maximum(s[:, 0], RANK_FLOOR)) / (1.0 + tol)
    L = lipschitz_bound(robot)
    with np.errstate(divide="ignore"):  # as radius.radii: L = 0 never changes a value
        base = a / L
    if not keep.any() or N == 0:  # a one-joint arm whose joint changes no singular value
        return (np.where(a > 0, np.inf, 0.0) if not keep.any() else base), s
    D = column_derivatives(robot, np.zeros((N, robot.n)), J6)[:, keep]  # (N, K, m, n)
    H = second_derivatives(robot, J6)[:, keep][:, :, keep]  # (N, K, K, m, n)
    # Σ_kl u_k u_l H_kl = Σ_{k≤l} w_kl H'_kl with w = (u_k², √2 u_k u_l), ‖w‖ = 1, and
    # H'_kl = H_kl (k = l) or √2 H_kl: the unordered pairs only (H_kl = H_lk).
    k_i, l_i = np.triu_indices(D.shape[1])
    H = H[:, k_i, l_i] * np.where(k_i == l_i, 1.0, math.sqrt(2.0))[None, :, None, None]
    L1, S = _rates([D, H])
    bounds = _Bounds(L1, S, np.full(N, plan.M2), np.full(N, plan.M3))
    terms = _gap_terms(U, s, np.transpose(Vt, (0, 2, 1)), D, H, rg)
    best = np.maximum(base, _second_radii(a, s, terms, bounds, tol, rg))
    return best, s


@dataclass(frozen=True)
class _Bounds:
    """The whole-matrix bounds of the module docstring at ``N`` points.

    Attributes:
        L1: ``(N,)`` ``‖D_u J̃(x)‖₂ ≤ L₁``; S: ``(N,)`` ``‖D²_u J̃(x)‖₂ ≤ S``.
        M2: ``(N,)`` the global second-order bound; M3: ``(N,)`` the third-order one.
    """

    L1: np.ndarray
    S: np.ndarray
    M2: np.ndarray
    M3: np.ndarray

    def remainder(self, rho: np.ndarray, s2: np.ndarray) -> np.ndarray:
        """The bound of ``‖X(x + ρu) - X(x) - ρ D_u X(x)‖₂`` for a compression ``X`` of
        ``J̃`` whose second derivative at ``x`` is at most ``s2``: the least of the
        second-order and the third-order Taylor remainders."""
        # fmin: with M₃ = ∞ (a long chain) the third-order term is ∞, or NaN at ρ = 0,
        # and the second-order one is the bound.
        with np.errstate(invalid="ignore"):
            third = rho * rho * (0.5 * s2 + self.M3 * rho / 6.0)
        return np.fmin(0.5 * self.M2 * rho * rho, third)


def _second_radii(
    a: np.ndarray,
    s: np.ndarray,
    terms: list[tuple[np.ndarray, ...]],
    b: _Bounds,
    tol: float,
    rg: int,
) -> np.ndarray:
    """The larger of the second-order and the gap radius."""
    L1, M2 = b.L1, b.M2
    root = L1 + np.sqrt(L1 * L1 + 2.0 * M2 * a)
    with np.errstate(divide="ignore", invalid="ignore"):
        r2 = np.where(root > 0, 2.0 * a / root, np.where(a > 0, np.inf, 0.0))
    # All block sizes bisected at once: (P·N,) arrays, point-wise bounds repeated.
    P = len(terms)
    block = tuple(np.concatenate(col) for col in zip(*terms))
    rep = _Bounds(*(np.tile(x, P) for x in (b.L1, b.S, b.M2, b.M3)))
    r3 = _bisect(np.tile(s, (P, 1)), block, rep, tol, rg).reshape(P, -1).max(axis=0)
    return np.maximum(np.where(a > 0, r2, 0.0), np.where(a > 0, r3, 0.0))


#: Bisection steps of the gap radius (the bracket shrinks by 2^-GAP_STEPS).
GAP_STEPS = 32


def _rate(T: np.ndarray) -> np.ndarray:
    """``(N,)`` a bound of ``max_{‖w‖=1} ‖Σ_k w_k T_k‖₂`` for the ``(N, K, p, q)`` blocks
    ``T_k``: the least of three spectral norms, each an upper bound.

    With ``T(w) = Σ_k w_k T_k``: (i) ``‖T(w)‖₂ ≤ ‖T(w)‖_F = ‖[vec T_1 … vec T_K] w‖
    ≤ λ_max(G)^½``, ``G_kl = ⟨T_k, T_l⟩_F``; (ii) ``T(w) = [T_1 … T_K](w ⊗ I_q)`` and
    ``w ⊗ I_q`` has orthonormal columns, so ``‖T(w)‖₂ ≤ ‖[T_1 … T_K]‖₂ =
    λ_max(Σ_k T_k T_kᵀ)^½``; (iii) likewise ``T(w) = (wᵀ ⊗ I_p)[T_1; …; T_K]``,
    ``‖T(w)‖₂ ≤ λ_max(Σ_k T_kᵀ T_k)^½``.  For second derivatives ``k`` runs over
    ordered pairs and ``w = u ⊗ u``, also of norm 1.
    """
    return _rates([T])[0]


def _rates(blocks: list[np.ndarray]) -> list[np.ndarray]:
    """:func:`_rate` of each ``(N, K, p, q)`` array of ``blocks``, the eigenvalue
    problems of one size solved in one call (the walks' batches are small)."""
    mats: list[tuple[int, np.ndarray]] = []
    for b, T in enumerate(blocks):
        N, K, p, q = T.shape
        if p == 0 or q == 0 or K == 0:
            continue
        F = T.reshape(N, K, p * q)
        gram = F @ np.transpose(F, (0, 2, 1)) if K <= p * q else np.transpose(F, (0, 2, 1)) @ F
        wide = np.transpose(T, (0, 2, 1, 3)).reshape(N, p, K * q)  # [T_1 … T_K]
        tall = T.reshape(N, K * p, q)  # [T_1; …; T_K]
        mats += [(b, gram), (b, wide @ np.transpose(wide, (0, 2, 1)))]
        mats.append((b, np.transpose(tall, (0, 2, 1)) @ tall))
    best = [np.full(T.shape[0], np.inf) for T in blocks]
    for d in sorted({A.shape[1] for _, A in mats}):
        group = [(b, A) for b, A in mats if A.shape[1] == d]
        stack = np.concatenate([A for _, A in group])
        top = stack[:, 0, 0] if d == 1 else np.linalg.eigvalsh(stack)[:, -1]
        at = 0
        for b, A in group:
            best[b] = np.minimum(best[b], top[at : at + A.shape[0]])
            at += A.shape[0]
    return [np.sqrt(np.maximum(np.where(np.isfinite(v), v, 0.0), 0.0)) for v in best]


#: Largest trailing block (the ``p`` smallest singular values) tried by the gap radius.
GAP_BLOCKS = 3


def _gap_terms(
    U: np.ndarray, s: np.ndarray, V: np.ndarray, D: np.ndarray, H: np.ndarray, rg: int
) -> list[tuple[np.ndarray, ...]]:
    """Per trailing block size ``p = 1 … GAP_BLOCKS``: ``(σ_k, σ_{r-1})`` and the first-
    and second-order rates of the blocks ``LL AA BB LA AL LB BL AB BA`` of the module
    docstring's gap radius (``L`` the ``k = r - p`` leading directions, ``A`` the next
    ``p - 1``, ``B`` the last; a singular value is ``∞`` when its block is empty).

    Args:
        U, s, V: the SVD ``J̃ = U diag(s) Vᵀ`` of the ``N`` unit-free Jacobians.
        D: ``(N, K, m, n)`` their derivatives along the kept joints.
        H: ``(N, K(K+1)/2, m, n)`` their second derivatives along unordered pairs of
            kept joints, weighted as in :func:`radii_and_sigmas`.
        rg: the generic rank.

    Returns:
        One tuple of ``(N,)`` arrays per block size: the two singular values, the nine
        first-order rates, the nine second-order rates.
    """
    # The derivatives in the singular bases: T_k = U_rᵀ D_k V_r, sliced into blocks.
    Ur, Vr = U[:, :, :rg], V[:, :, :rg]
    UrT, Vr4 = np.transpose(Ur, (0, 2, 1))[:, None], Vr[:, None]
    T = UrT @ D @ Vr4
    T2 = UrT @ H @ Vr4
    sizes = range(1, min(rg, GAP_BLOCKS) + 1)
    blocks = []
    for p in sizes:
        L, A, B = slice(0, rg - p), slice(rg - p, rg - 1), slice(rg - 1, rg)
        pairs = ((L, L), (A, A), (B, B), (L, A), (A, L), (L, B), (B, L), (A, B), (B, A))
        blocks += [X[:, :, a, b] for X in (T, T2) for a, b in pairs]
    rates = _rates(blocks)
    inf = np.full(s.shape[0], np.inf)
    out: list[tuple[np.ndarray, ...]] = []
    for c, p in enumerate(sizes):
        k = rg - p
        out.append(
            (
                s[:, k - 1] if k else inf,
                s[:, rg - 2] if p > 1 else inf,
                *rates[18 * c : 18 * c + 18],
            )
        )
    return out


def _bisect(s: np.ndarray, block: tuple[np.ndarray, ...], b: _Bounds, tol: float, rg: int):
    """The largest ``ρ`` (to ``2^-GAP_STEPS`` of the bracket) at which the nested block
    certificate of the module docstring holds, 0 where it holds nowhere."""
    s_lead, s_mid = block[0], block[1]
    t, h = block[2:11], block[11:20]
    LL, AA, BB, LA, AL, LB, BL, AB, BA = range(9)
    sr = s[:, rg - 1]

    def holds(rho: np.ndarray) -> np.ndarray:
        eps = rho * b.L1 + b.remainder(rho, b.S)  # ‖J̃(x + h) - J̃(x)‖₂ on the ball
        tau = tol * np.maximum(s[:, 0] + eps, RANK_FLOOR)
        R = [rho * t[i] + b.remainder(rho, h[i]) + tau for i in range(9)]
        with np.errstate(divide="ignore", invalid="ignore"):
            g = s_lead - R[LL]
            c = np.where(np.isfinite(s_lead), 1.0 / g, 0.0)
            aa = R[AA] + R[AL] * R[LA] * c
            ab = R[AB] + R[AL] * R[LB] * c
            ba = R[BA] + R[BL] * R[LA] * c
            bb = R[BB] + R[BL] * R[LB] * c
            g2 = s_mid - aa
            c2 = np.where(np.isfinite(s_mid), 1.0 / g2, 0.0)
            last = sr - bb - ab * ba * c2
        return (g > 0) & (g2 > 0) & (last > 0)

    # Every bound grows with ρ, so the certificate holds on an interval [0, ρ*); it
    # needs ρ t_BB < σ_r, ρ t_LL < σ_k and a remainder below σ_r, which bounds ρ*.
    lo = np.zeros(s.shape[0])
    with np.errstate(divide="ignore", invalid="ignore"):
        hi = np.where(t[BB] > 0, sr / t[BB], np.inf)
        hi = np.minimum(hi, np.where(t[LL] > 0, s_lead / t[LL], np.inf))
        second = np.sqrt(2.0 * sr / np.maximum(b.M2, 1e-300))
        third = np.cbrt(6.0 * sr / np.maximum(b.M3, 1e-300))
        hi = np.minimum(hi, np.maximum(second, third))
    hi = np.where(np.isfinite(hi), hi, 1e6)
    for _ in range(GAP_STEPS):
        mid = 0.5 * (lo + hi)
        ok = holds(mid)
        lo = np.where(ok, mid, lo)
        hi = np.where(ok, hi, mid)
    return np.where(holds(lo), lo, 0.0)
