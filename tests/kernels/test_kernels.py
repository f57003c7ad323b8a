"""The facade of :mod:`singscan.kernels`: ``evaluate`` against the reference
(Pinocchio loop + full SVD) on random, exactly singular and near-singular
(σ ratio 1e-4 … 1e-9) configurations, with every backend passed explicitly."""

from __future__ import annotations

import numpy as np
import pytest

import singscan.kernels as kernels
from kernels_support import (
    BACKENDS,
    RTOL,
    TOL,
    all_robots,
    assert_measures_equal,
    generic_rank,
    kernel_jacobians,
    mixed_robots,
    shipped_robots,
    ur5_configs,
)
from singscan.measures.metrics import sigma_ratio


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


@pytest.fixture(scope="module")
def shipped():
    return shipped_robots()


@pytest.fixture(scope="module")
def mixed():
    return mixed_robots()


def test_evaluate_equals_reference_on_random_configurations(shipped, mixed, backend):
    rng = np.random.default_rng(11)
    for name, robot in all_robots(shipped, mixed):
        Q = robot.sample(rng, 4000)
        J0, R0, p0 = kernels.jacobians_pinocchio(robot, Q)
        rg = generic_rank(robot, J0)
        b = kernels.evaluate(robot, Q, rg, TOL, backend=backend)
        assert_measures_equal(
            (b.sigma_max, b.sigma_min, b.manipulability, b.rank),
            J0,
            rg,
            where=name,
            backend=backend,
        )
        np.testing.assert_allclose(b.rotation, R0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(b.position, p0, atol=1e-10, err_msg=name)
    side = mixed["side"]
    assert generic_rank(side, kernels.jacobians_pinocchio(side, side.sample(rng, 64))[0]) == 4
    # < min(m, n) = 5


def test_exactly_singular_ur5(shipped, backend):
    robot = shipped["ur5"]
    rng = np.random.default_rng(5)
    Q = np.vstack(
        [
            ur5_configs(rng, 200, wrist_2_joint=0.0),
            ur5_configs(rng, 200, elbow_joint=0.0),
            ur5_configs(rng, 100, wrist_2_joint=np.pi),
            ur5_configs(rng, 100, elbow_joint=0.0, wrist_2_joint=0.0),
        ]
    )
    b = kernels.evaluate(robot, Q, 6, TOL, backend=backend)
    ref = kernels.evaluate_reference(robot, Q, 6, TOL)
    assert np.all(ref.rank < 6)
    np.testing.assert_array_equal(b.rank, ref.rank)
    np.testing.assert_allclose(b.sigma_max, ref.sigma_max, rtol=RTOL)
    # σ_min is rounding noise (~1e-17) here: what Pinocchio's and the kernel's
    # Jacobians round to differs, so compare it absolutely...
    np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=0, atol=1e-14)
    # ...and exactly against the SVD of the very Jacobians the kernel computed.
    J, _, _ = kernel_jacobians(kernels.chain_kernel(robot), Q, backend)
    assert_measures_equal(
        (b.sigma_max, b.sigma_min, b.manipulability, b.rank), J, 6, backend=backend
    )


@pytest.mark.parametrize("joint", ["wrist_2_joint", "elbow_joint"])
def test_near_singular_ur5(shipped, backend, joint):
    """σ ratio from 1e-3 down to 1e-9: relative accuracy is kept, ranks agree."""
    robot = shipped["ur5"]
    rng = np.random.default_rng(8)
    eps = np.repeat(10.0 ** -np.arange(2.0, 9.5, 0.25), 20)
    Q = ur5_configs(rng, eps.size)
    Q[:, robot.joints.index(joint)] = eps * rng.choice([-1.0, 1.0], eps.size)
    ref = kernels.evaluate_reference(robot, Q, 6, TOL)
    assert ref.ratio.min() < 1e-9 and ref.ratio.max() > 1e-4
    b = kernels.evaluate(robot, Q, 6, TOL, backend=backend)
    ratio_to_tol = ref.ratio / TOL
    clear = np.abs(ratio_to_tol - 1.0) > 1e-6  # not sitting on the rank threshold
    np.testing.assert_array_equal(b.rank[clear], ref.rank[clear])
    np.testing.assert_allclose(b.sigma_max, ref.sigma_max, rtol=RTOL)
    # Reference σ_min itself is only good to ~1e-16·σ_max absolute (LAPACK):
    np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=RTOL, atol=1e-15)
    J, _, _ = kernel_jacobians(kernels.chain_kernel(robot), Q, backend)
    assert_measures_equal(
        (b.sigma_max, b.sigma_min, b.manipulability, b.rank), J, 6, backend=backend
    )


def test_small_and_empty_batches(shipped, backend):
    robot = shipped["panda"]
    for N in (0, 1, 7, 130):
        Q = robot.sample(np.random.default_rng(N), N)
        b = kernels.evaluate(robot, Q, 6, TOL, backend=backend)
        ref = kernels.evaluate_reference(robot, Q, 6, TOL)
        assert b.sigma_min.shape == (N,) and b.rotation.shape == (N, 3, 3)
        np.testing.assert_array_equal(b.rank, ref.rank)
        np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=RTOL)


def test_pinocchio_backend_is_the_reference(shipped):
    robot = shipped["puma560_dh"]
    Q = robot.sample(np.random.default_rng(9), 300)
    b = kernels.evaluate(robot, Q, 6, TOL, backend="pinocchio")
    J0, R0, p0 = kernels.jacobians_pinocchio(robot, Q)
    s = np.linalg.svd(J0, compute_uv=False)
    np.testing.assert_array_equal(b.sigma_min, s[:, 5])
    np.testing.assert_array_equal(b.position, p0)


def test_batch_ratio_is_sigma_min_over_sigma_max(shipped):
    robot = shipped["ur5"]
    Q = robot.sample(np.random.default_rng(10), 200)
    b = kernels.evaluate(robot, Q, 6, TOL)
    np.testing.assert_array_equal(b.ratio, sigma_ratio(b.sigma_min, b.sigma_max))
    zero = kernels.Batch(*(np.zeros(1) for _ in range(4)), np.eye(3)[None], np.zeros((1, 3)))
    assert zero.ratio.tolist() == [0.0]


def test_evaluate_rejects_wrong_shapes(shipped):
    with pytest.raises(ValueError, match=r"Q must have shape \(N, 6\)"):
        kernels.evaluate(shipped["ur5"], np.zeros((3, 5)), 6, TOL)


def test_prepare_builds_the_kernel(shipped, backend):
    robot = shipped["puma560_dh"]
    assert kernels.prepare(robot, backend=backend) == backend
    assert kernels.chain_kernel(robot) is not None
    assert kernels.prepare(robot, backend="pinocchio") == "pinocchio"
