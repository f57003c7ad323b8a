"""The second-order certified radius: never larger than the distance to a singularity.

Independent truth: an adversarial search for the least σ_min inside the certified
ball (scipy SLSQP from several starts, and dense radial probes) on Jacobians from
central differences of plain Pinocchio forward kinematics (conftest.fd_jacobian),
plus finite-difference checks of the analytic column derivatives.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize

from conftest import fd_jacobian
from singscan.clearance.local_radius import (
    _plan,
    _rate,
    column_derivatives,
    local_radii,
    second_derivatives,
)
from singscan.clearance.radius import radii

TOL = 1e-6


def _margin(robot, q):
    """σ_rg - tol·max(σ_1, 1) of the unit-free task Jacobian, by finite differences."""
    J = fd_jacobian(robot, q)[[("x", "y", "z", "wx", "wy", "wz").index(t) for t in robot.task]]
    J = J * robot.row_scale[:, None]
    s = np.linalg.svd(J, compute_uv=False)
    rg = min(robot.m, robot.n)
    return s[rg - 1] - TOL * max(s[0], 1.0)


def _configs(robot, near):
    rng = np.random.default_rng(11)
    Q = list(robot.sample(rng, 4))
    for q in robot.sample(rng, len(near)):
        for k, v in near.pop(0).items():
            q[k] = v
        Q.append(q)
    return np.array(Q)


CASES = [
    ("robot_2r", [{1: 0.02}, {1: 3.1}]),
    ("robot_3r", [{1: 0.01, 2: 0.02}]),
    ("ur5", [{4: 0.02}, {2: 0.03}, {4: 0.01, 2: 3.12}]),
    ("panda", [{3: -0.05}, {5: 0.03}]),
    ("puma", [{4: 0.02}, {2: -1.5}]),
]


def _least_margin(robot, q, radius, starts):
    """The least margin SLSQP finds over the closed ball of ``radius`` around ``q``."""
    cons = {"type": "ineq", "fun": lambda h: radius**2 - h @ h}
    best = _margin(robot, q)
    for u in starts:
        res = minimize(
            lambda h: _margin(robot, q + h),
            0.5 * radius * u,
            constraints=[cons],
            method="SLSQP",
            options={"maxiter": 80},
        )
        h = res.x * min(1.0, radius / max(np.linalg.norm(res.x), 1e-300))
        best = min(best, _margin(robot, q + h))
    return best


@pytest.mark.parametrize(("fixture", "near"), CASES)
def test_no_singularity_inside_the_ball(request, fixture, near):
    robot = request.getfixturevalue(fixture)
    Q = _configs(robot, list(near))
    r_new = local_radii(robot, Q, TOL)
    r_old = radii(robot, Q, TOL)
    assert np.all(r_new >= r_old * (1 - 1e-12))
    rng = np.random.default_rng(5)
    # The search has teeth: inside balls inflated 10x it finds singular points.
    U0 = rng.normal(size=(6, robot.n))
    U0 /= np.linalg.norm(U0, axis=1, keepdims=True)
    caught = sum(_least_margin(robot, q, 10 * r, U0) <= 0 for q, r in zip(Q, r_new) if r > 0)
    assert caught >= 1
    for q, r in zip(Q, r_new):
        if r <= 0:
            continue
        # Dense radial probes at 0.999 r.
        U = rng.normal(size=(60, robot.n))
        U /= np.linalg.norm(U, axis=1, keepdims=True)
        assert min(_margin(robot, q + 0.999 * r * u) for u in U) > 0
        # Adversarial local minimisation of the margin over the closed ball.
        cons = {"type": "ineq", "fun": lambda h, r=r: (0.999 * r) ** 2 - h @ h}
        for u in U[:3]:
            res = minimize(
                lambda h, q=q: _margin(robot, q + h),
                0.5 * r * u,
                constraints=[cons],
                method="SLSQP",
                options={"maxiter": 60},
            )
            h = res.x * min(1.0, 0.999 * r / max(np.linalg.norm(res.x), 1e-300))
            assert _margin(robot, q + h) > 0


@pytest.mark.parametrize("fixture", ["robot_2r", "ur5", "panda", "puma"])
def test_column_derivatives_match_finite_differences(request, fixture):
    robot = request.getfixturevalue(fixture)
    Q = robot.sample(np.random.default_rng(3), 3)
    D = column_derivatives(robot, Q)
    h = 1e-6
    for q, Dq in zip(Q, D):
        for k in range(robot.n):
            e = np.zeros(robot.n)
            e[k] = h
            fd = (robot.jacobian(q + e) - robot.jacobian(q - e)) / (2 * h)
            assert np.allclose(Dq[k], fd, atol=1e-7)


def test_tighter_near_the_singular_set(ur5):
    q = np.array([0.3, -1.0, 1.2, -0.7, 0.02, 0.4])
    assert local_radii(ur5, q[None], TOL)[0] > 1.3 * radii(ur5, q[None], TOL)[0]


def test_planar_2r_radius_against_the_distance_by_hand(robot_2r):
    # det J = l1 l2 sin θ2 (by hand): the singular set is θ2 ∈ {0, π}, whatever θ1, so
    # the distance (unit-free = rad for this arm) is the distance of θ2 to 0 or π.
    # The radius never exceeds it, and the ball inflated 10x always holds a singular
    # point, which the adversarial search finds.
    assert np.allclose(robot_2r.joint_scale, 1.0)
    rng = np.random.default_rng(8)
    t2 = np.array([0.01, 0.2, 0.7, 1.3, 1.9, 2.6, 3.1, -0.4, -2.2])
    Q = np.stack([rng.uniform(-np.pi, np.pi, t2.size), t2], axis=1)
    d = np.minimum(np.abs(t2) % np.pi, np.pi - np.abs(t2) % np.pi)
    r = local_radii(robot_2r, Q, TOL)
    assert np.all(r > 0) and np.all(r <= d)
    assert np.all(d < 10 * r)
    U = np.array([[0.0, 1.0], [0.0, -1.0], [0.6, 0.8]])
    for q, ri in zip(Q, r):
        assert _least_margin(robot_2r, q, 10 * ri, U) <= 0
        assert _least_margin(robot_2r, q, 0.999 * ri, U) > 0


@pytest.mark.parametrize("fixture", ["robot_2r", "ur5", "panda", "puma"])
def test_second_derivatives_match_finite_differences(request, fixture):
    robot = request.getfixturevalue(fixture)
    Q = robot.sample(np.random.default_rng(4), 2)
    J6 = np.stack([fd_jacobian(robot, q) for q in Q])
    H = second_derivatives(robot, J6)
    h = 1e-4
    for q, Hq in zip(Q, H):
        for k in range(robot.n):
            for m in range(robot.n):
                ek, em = np.eye(robot.n)[k] * h, np.eye(robot.n)[m] * h
                fd = (
                    robot.jacobian(q + ek + em)
                    - robot.jacobian(q + ek - em)
                    - robot.jacobian(q - ek + em)
                    + robot.jacobian(q - ek - em)
                ) / (4 * h * h)
                assert np.allclose(Hq[k, m], fd, atol=1e-6)


def _along(robot, q, u, order, h=2e-2):
    """``d^order J̃(q + s u) / ds^order`` at s = 0 by central differences (O(h²))."""
    J = [robot.jacobian(q + t * h * u) for t in (-2, -1, 0, 1, 2)]
    if order == 2:
        return (J[1] - 2 * J[2] + J[3]) / h**2
    return (J[4] - 2 * J[3] + 2 * J[1] - J[0]) / (2 * h**3)


@pytest.mark.parametrize("fixture", ["robot_2r", "ur5", "panda", "puma"])
def test_global_second_and_third_order_bounds_hold(request, fixture):
    # M2, M3 bound ‖d²J̃/ds²‖₂, ‖d³J̃/ds³‖₂ along any unit direction that leaves the
    # invariant first joint alone; checked at random points and by maximising over
    # (q, u) with scipy from the best of them.
    robot = request.getfixturevalue(fixture)
    plan = _plan(robot)
    keep = plan.keep.astype(float)
    rng = np.random.default_rng(6)

    def norm_of(z, order):
        q, u = z[: robot.n], z[robot.n :] * keep
        u = u / max(np.linalg.norm(u), 1e-300)
        return np.linalg.norm(_along(robot, q, u, order), 2)

    for order, bound in ((2, plan.M2), (3, plan.M3)):
        Z = np.concatenate([robot.sample(rng, 60), rng.normal(size=(60, robot.n))], axis=1)
        vals = [norm_of(z, order) for z in Z]
        assert max(vals) <= bound * (1 + 1e-2)
        z0 = Z[int(np.argmax(vals))]
        res = minimize(
            lambda z, o=order: -norm_of(z, o), z0, method="Nelder-Mead", options={"maxiter": 400}
        )
        assert -res.fun <= bound * (1 + 1e-2)


def test_rate_bounds_every_combination():
    # max_{|u|=1} ‖Σ u_k T_k‖₂ ≤ _rate(T), and _rate(T) is no larger than the Frobenius
    # (Gram) bound; the maximum is approached by scipy from random starts.
    rng = np.random.default_rng(9)
    for K, p, q in ((5, 1, 1), (5, 3, 3), (6, 2, 4), (25, 3, 2)):
        T = rng.normal(size=(1, K, p, q))
        bound = _rate(T)[0]
        F = T.reshape(K, -1)
        assert bound <= np.sqrt(np.linalg.eigvalsh(F @ F.T)[-1]) * (1 + 1e-12)

        def neg(u, T=T):
            u = u / np.linalg.norm(u)
            return -np.linalg.norm(np.tensordot(u, T[0], axes=1), 2)

        best = min(minimize(neg, rng.normal(size=K), method="Nelder-Mead").fun for _ in range(5))
        assert -best <= bound * (1 + 1e-9)
        assert -best >= 0.5 * bound  # the bound is not vacuous here


def test_long_chain_radius_without_the_third_order_bound(tmp_path):
    # 14 revolute links in a plane (task x, y): the rank drops to 1 exactly when every
    # link lies on one line, q_j ∈ {0, π} for j = 2..14 (by hand: each column of J is
    # perpendicular to the vector from its joint to the tip; rank 1 iff all those are
    # parallel).  The unit-free distance to that set is (Σ_j d(q_j, {0, π})²)^½.  Beyond
    # THIRD_ORDER_MAX_JOINTS the radius runs on the second-order remainder alone (M₃ = ∞),
    # still never past that distance, and finite.
    from singscan.clearance.local_radius import THIRD_ORDER_MAX_JOINTS
    from singscan.model.loading import load_robot

    n = 14
    assert n - 1 > THIRD_ORDER_MAX_JOINTS
    spec = tmp_path / "long.yaml"
    spec.write_text("name: long\ntype: planar\nlinks: [" + ", ".join(["0.1"] * n) + "]\n")
    robot = load_robot(spec)
    assert np.allclose(robot.joint_scale, 1.0)
    plan = _plan(robot)
    assert plan is not None and plan.M3 == np.inf
    rng = np.random.default_rng(3)
    Q = rng.uniform(0.2, 1.2, (6, n)) * rng.choice([-1.0, 1.0], (6, n))
    a = np.abs(Q[:, 1:]) % np.pi
    d = np.sqrt((np.minimum(a, np.pi - a) ** 2).sum(axis=1))
    r = local_radii(robot, Q, TOL)
    assert np.all(np.isfinite(r)) and np.all(r > 0) and np.all(r <= d)
