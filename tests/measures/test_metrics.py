"""Singular-value measures (singscan.measures.metrics) against direct numpy linear algebra."""

from __future__ import annotations

import math

import numpy as np
import pytest

import singscan.measures.metrics as metrics
from conftest import planar_2r_jacobian
from singscan.classify.analysis import generic_rank


def random_matrix_with_singular_values(rng, m, n, s):
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    S = np.zeros((m, n))
    S[: len(s), : len(s)] = np.diag(s)
    return U @ S @ V.T


def test_numerical_rank_is_relative():
    s = np.array([2.0, 0.5, 1e-3, 1e-7, 0.0])
    assert metrics.numerical_rank(s) == 3  # 1e-7 < 1e-6 * 2
    assert metrics.numerical_rank(s, tol=1e-2) == 2
    assert metrics.numerical_rank(s, tol=1e-8) == 4
    # Relative to σ_1 above the unit-free floor of 1...
    assert metrics.numerical_rank(1e3 * s) == 3
    # ...and to that floor below it: a Jacobian that vanishes altogether has
    # rank 0, even with a single singular value (one joint or one task row).
    assert metrics.numerical_rank(1e-3 * s) == 2
    assert metrics.numerical_rank(np.array([1e-16])) == 0
    assert metrics.numerical_rank(np.array([1e-3])) == 1
    assert metrics.numerical_rank(np.zeros(3)) == 0
    # Works row-wise on stacks.
    np.testing.assert_array_equal(metrics.numerical_rank(np.array([s, 10 * s])), [3, 3])


def test_numerical_rank_matches_numpy_matrix_rank():
    rng = np.random.default_rng(30)
    for k in range(0, 5):
        s = np.sort(rng.uniform(0.1, 2.0, 4))[::-1]
        s[k:] = 0.0
        J = random_matrix_with_singular_values(rng, 4, 6, s)
        sv = np.linalg.svd(J, compute_uv=False)
        tol = 1e-6
        expected = np.linalg.matrix_rank(J, tol=tol * sv[0]) if k else 0
        assert metrics.numerical_rank(sv, tol) == expected == k


def test_condition_number_and_manipulability_full_rank():
    rng = np.random.default_rng(31)
    for _ in range(5):
        J = rng.standard_normal((3, 5))
        s = np.linalg.svd(J, compute_uv=False)
        assert metrics.condition_number(s, 3) == pytest.approx(np.linalg.cond(J), rel=1e-12)
        assert metrics.manipulability(s, 3) == pytest.approx(
            math.sqrt(np.linalg.det(J @ J.T)), rel=1e-10
        )
        assert metrics.sigma_min(s, 3) == pytest.approx(
            1 / np.linalg.norm(np.linalg.pinv(J), 2), rel=1e-10
        )


def test_measures_use_the_generic_rank_not_m():
    # A 6 x 2 Jacobian of generic rank 2: sigma_3..6 are structurally zero.
    s = np.array([3.0, 0.5, 0.0, 0.0, 0.0, 0.0][:2])
    assert metrics.condition_number(s, 2) == pytest.approx(6.0)
    assert metrics.manipulability(s, 2) == pytest.approx(1.5)
    assert metrics.sigma_min(s, 2) == pytest.approx(0.5)


def test_condition_number_infinite_at_rank_loss():
    s = np.array([1.0, 0.0])
    assert metrics.condition_number(s, 2) == math.inf
    assert metrics.manipulability(s, 2) == 0.0
    assert metrics.sigma_min(s, 2) == 0.0


@pytest.mark.parametrize("l1,l2", [(1.0, 1.0), (1.0, 0.5), (0.3, 2.0)])
def test_2r_manipulability_is_abs_det(l1, l2):
    rng = np.random.default_rng(32)
    for q in rng.uniform(-math.pi, math.pi, (10, 2)):
        J = planar_2r_jacobian(q, l1, l2)
        s = np.linalg.svd(J, compute_uv=False)
        assert metrics.manipulability(s, 2) == pytest.approx(
            l1 * l2 * abs(math.sin(q[1])), abs=1e-12 * (l1 + l2) ** 2
        )


def test_dls_damping_variable_profile():
    eps, lam_max = 0.05, 0.05
    assert metrics.dls_damping(0.2, eps, lam_max) == 0.0
    assert metrics.dls_damping(eps, eps, lam_max) == 0.0
    assert metrics.dls_damping(0.0, eps, lam_max) == pytest.approx(lam_max)
    # lambda^2 = (1 - (s/eps)^2) lambda_max^2
    for s in (0.01, 0.03, 0.049):
        lam = metrics.dls_damping(s, eps, lam_max)
        assert lam**2 == pytest.approx((1 - (s / eps) ** 2) * lam_max**2, rel=1e-12)
    lams = [metrics.dls_damping(s, eps, lam_max) for s in np.linspace(0, eps, 20)]
    assert all(a >= b for a, b in zip(lams, lams[1:]))


def test_damped_norm_matches_explicit_damped_inverse():
    rng = np.random.default_rng(33)
    for lam in (1e-3, 0.05, 0.3):
        for s_true in ([1.0, 0.2, 0.01], [2.0, 0.0, 0.0], [0.5, 0.4, 0.3]):
            J = random_matrix_with_singular_values(rng, 3, 5, s_true)
            s = np.linalg.svd(J, compute_uv=False)
            explicit = J.T @ np.linalg.inv(J @ J.T + lam**2 * np.eye(3))
            assert metrics.damped_norm(s, lam) == pytest.approx(
                np.linalg.norm(explicit, 2), rel=1e-9
            )
            assert metrics.damped_norm(s, lam) <= 1 / (2 * lam) * (1 + 1e-12)


def test_damped_norm_undamped_is_pinv_norm():
    rng = np.random.default_rng(34)
    J = rng.standard_normal((3, 4))
    s = np.linalg.svd(J, compute_uv=False)
    assert metrics.damped_norm(s, 0.0) == pytest.approx(
        np.linalg.norm(np.linalg.pinv(J), 2), rel=1e-10
    )
    assert metrics.damped_norm(np.array([1.0, 0.0]), 0.0) == math.inf


def test_generic_rank_of_known_robots(robot_2r, robot_3r, puma, ur5, panda):
    assert generic_rank(robot_2r) == 2
    assert generic_rank(robot_3r) == 2  # redundant: 3 joints, 2 task rows
    assert generic_rank(puma) == 6
    assert generic_rank(ur5) == 6
    assert generic_rank(panda) == 6  # 7 joints, 6-D task


def test_generic_rank_below_task_dimension(tmp_path):
    from conftest import write_planar_spec
    from singscan.model.loading import load_robot

    path = write_planar_spec(tmp_path, [1.0, 0.5], name="p2full", task="full")
    robot = load_robot(path)
    assert robot.m == 6
    assert generic_rank(robot) == 2  # a planar 2R spans 2 of 6 directions
    robot = load_robot(path, task="orientation")
    assert generic_rank(robot) == 1  # only wz moves
    robot = load_robot(path, task="x,y,wz")
    assert generic_rank(robot) == 2


def test_generic_rank_function_takes_maximum():
    calls = []

    def jac(q):
        calls.append(q)
        return np.diag([1.0, float(q[0])])

    seq = iter([[0.0], [0.0], [1.0], [0.0]])
    assert metrics.generic_rank(jac, lambda k: [next(seq) for _ in range(k)], samples=4) == 2
    assert len(calls) == 4
