"""The singular-set search run in step (singscan.singular_set.projection): several searches
sharing one Jacobian evaluation per round follow exactly their lone paths, and
land where the analytic singular set is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from singscan.singular_set.projection import SingularSearch, run_steps


def test_searches_in_step_are_the_searches_alone(ur5):
    search = SingularSearch(ur5, 6, 1e-6)
    x0 = np.array([0.3, -1.2, 1.4, -0.6, 1.1, 0.4]) / ur5.joint_scale
    rng = np.random.default_rng(3)
    starts = [x0] + [x0 + 0.3 * d / np.linalg.norm(d) for d in rng.standard_normal((4, 6))]
    together = run_steps(search, [search.nearest_steps(x0, x) for x in starts])
    for x, got in zip(starts, together):
        alone = run_steps(search, [search.nearest_steps(x0, x)])[0]
        assert (got is None) == (alone is None)
        if got is not None:
            assert np.array_equal(got, alone)
    # UR5: sin θ3 = 0, sin θ5 = 0 or the shoulder surface; a landed point is singular.
    for xs in together:
        if xs is not None:
            s = np.linalg.svd(ur5.jacobian(xs * ur5.joint_scale), compute_uv=False)
            assert s[-1] <= 1e-6 * s[0]


def test_projection_of_the_2r_lands_on_theta2_zero_or_pi(robot_2r):
    """det J = l1 l2 sin θ2: the projection from θ2 = 0.3 ends at θ2 = 0."""
    search = SingularSearch(robot_2r, 2, 1e-6)
    x = search.project(np.array([0.5, 0.3]) / robot_2r.joint_scale)
    assert x is not None
    q = x * robot_2r.joint_scale
    assert abs(math.sin(q[1])) < 1e-6


def test_systems_of_many_points_are_those_of_each_point(ur5, panda, planar_robot):
    """One batched round gives every point the bits it gets alone (a one-joint arm,
    whose Jacobian Pinocchio returns as a vector, included)."""
    rng = np.random.default_rng(7)
    for robot, rg in ((ur5, 6), (panda, 6), (planar_robot(1.0), 1)):
        search = SingularSearch(robot, rg, 1e-6)
        xs = list(rng.uniform(-2.5, 2.5, (5, robot.n)))
        for got, x in zip(search.systems(xs), xs):
            alone = search.system(x)
            assert (got.s1, got.s) == (alone.s1, alone.s)
            for a, b in zip(got[2:], alone[2:]):
                assert np.array_equal(a, b)


def test_system_of_the_2r_from_its_analytic_jacobian(robot_2r):
    """2R (l1 = l2 = 1): J = [[-s1 - s12, -s12], [c1 + c12, c12]] / L.  The system at x is
    σ_1, σ_2, r = v_2ᵀ Jᵀ u_2 = σ_2 and R = ∂(u_2ᵀ J v_2)/∂x with u_2, v_2 held."""
    L = robot_2r.length_scale
    q = np.array([0.4, 1.1])
    at = SingularSearch(robot_2r, 2, 1e-6).system(q / robot_2r.joint_scale)
    s1, s2, r, R = at.s1, at.s, at.r, at.R

    def jac(t):
        t1, t2 = t
        return (
            np.array(
                [
                    [-math.sin(t1) - math.sin(t1 + t2), -math.sin(t1 + t2)],
                    [math.cos(t1) + math.cos(t1 + t2), math.cos(t1 + t2)],
                ]
            )
            / L
        )

    U, S, Vt = np.linalg.svd(jac(q))
    assert math.isclose(s1, S[0], rel_tol=1e-12) and math.isclose(s2, S[1], rel_tol=1e-12)
    assert r.shape == (1,) and math.isclose(abs(r[0]), S[1], rel_tol=1e-12)
    h = 1e-6
    grad = [(U[:, 1] @ (jac(q + h * e) - jac(q - h * e)) @ Vt[1]) / (2 * h) for e in np.eye(2)]
    assert R.shape == (1, 2)
    sign = math.copysign(1.0, r[0] * (U[:, 1] @ jac(q) @ Vt[1]))
    assert np.allclose(R[0], sign * np.array(grad), atol=1e-6)
    # The Gauss–Newton step solves R Δ = r with least norm: Δ = Rᵀ r / ‖R‖² for one row,
    # and the normal space of one condition is its gradient's direction.
    want = R[0] * r[0] / (R[0] @ R[0])
    assert np.allclose(at.step, want, rtol=1e-12, atol=1e-14 * np.linalg.norm(want))
    g = np.array(grad) / np.linalg.norm(grad)
    assert at.normal.shape == (1, 2) and math.isclose(abs(at.normal[0] @ g), 1.0, rel_tol=1e-6)


def test_the_steps_are_the_least_squares_ones(ur5, panda):
    """The batched step is numpy's lstsq solution of R Δ = r (gelsd, an independent
    solver) to rounding, and the normal rows are orthonormal and span the rows of R."""
    rng = np.random.default_rng(11)
    for robot in (ur5, panda):
        search = SingularSearch(robot, 6, 1e-6)
        for at in search.systems(list(rng.uniform(-2.5, 2.5, (6, robot.n)))):
            want = np.linalg.lstsq(at.R, at.r, rcond=None)[0]
            assert np.allclose(at.step, want, rtol=1e-9, atol=1e-12 * np.linalg.norm(want))
            W = at.normal
            assert np.allclose(W @ W.T, np.eye(W.shape[0]), atol=1e-12)
            assert np.allclose(at.R - (at.R @ W.T) @ W, 0, atol=1e-9 * np.linalg.norm(at.R))


@pytest.mark.parametrize("name", ["ur5", "panda", "robot_2r"])
def test_the_search_jacobians_are_the_reference_ones(name, request):
    """SingularSearch keeps its own Pinocchio loop (no placements): its Jacobians
    must stay those of kernels.jacobians_pinocchio, bit for bit."""
    from singscan.kernels import jacobians_pinocchio

    robot = request.getfixturevalue(name)
    X = robot.sample(np.random.default_rng(3), 7)
    search = SingularSearch(robot, robot.m if robot.m <= robot.n else robot.n, 1e-6)
    assert np.array_equal(search._jacobians(X), jacobians_pinocchio(robot, X)[0])
