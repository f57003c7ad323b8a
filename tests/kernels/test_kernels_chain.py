"""The chain kernel of :mod:`singscan.kernels.chain` against Pinocchio.

Kinematics: the kernel (numpy and, when installed, numba) equals Pinocchio's
``computeFrameJacobian`` / frame placement to 1e-10 on random configurations
of every shipped robot and of a URDF with continuous, prismatic, unaligned and
fixed joints; chains it cannot rewrite are refused with the reason.
"""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pinocchio as pin
import pytest

import singscan.kernels as kernels
from kernels_support import (
    BACKENDS,
    TOL,
    all_robots,
    assert_measures_equal,
    kernel_jacobians,
    mixed_path,
    mixed_robots,
    shipped_robots,
)
from singscan.kernels.chain import axis_frame, joint_axis
from singscan.model.builders import build_robot
from singscan.model.loading import load_robot


@pytest.fixture(params=BACKENDS)
def backend(request):
    return request.param


@pytest.fixture(scope="module")
def shipped():
    return shipped_robots()


@pytest.fixture(scope="module")
def mixed():
    return mixed_robots()


def test_mixed_urdf_is_what_it_claims(mixed):
    r = mixed["full"]
    shortnames = [r.model.joints[j].shortname() for j in r.joint_ids]
    assert r.continuous.tolist() == [False, True, False, False, False]
    assert r.prismatic.tolist() == [False, False, True, False, True]
    assert "JointModelRevoluteUnboundedUnaligned" in shortnames
    assert "JointModelRevoluteUnaligned" in shortnames
    assert "JointModelPrismaticUnaligned" in shortnames
    assert mixed["held"].n == 4 and "j3" not in mixed["held"].joints


def test_kernel_equals_pinocchio(shipped, mixed, backend):
    rng = np.random.default_rng(7)
    for name, robot in all_robots(shipped, mixed):
        Q = robot.sample(rng, 300)
        Q[:50] *= 3.0  # beyond the limits too
        J0, R0, p0 = kernels.jacobians_pinocchio(robot, Q)
        J1, R1, p1 = kernel_jacobians(kernels.chain_kernel(robot), Q, backend)
        np.testing.assert_allclose(J1, J0, rtol=0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(R1, R0, rtol=0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(p1, p0, rtol=0, atol=1e-10, err_msg=name)
        # ...and the facade hands out the same
        J2, _, p2 = kernels.jacobians(robot, Q, backend=backend)
        np.testing.assert_allclose(J2, J0, rtol=0, atol=1e-10, err_msg=name)
        np.testing.assert_allclose(p2, p0, rtol=0, atol=1e-10, err_msg=name)


def test_zero_column_for_a_joint_that_does_not_move_the_frame(mixed, backend):
    robot = mixed["side"]
    Q = robot.sample(np.random.default_rng(1), 20)
    J, _, _ = kernel_jacobians(kernels.chain_kernel(robot), Q, backend)
    assert np.all(J[:, :, robot.joints.index("jside")] == 0.0)


def test_kernel_handles_a_single_and_no_configuration(shipped, backend):
    robot = shipped["ur5"]
    for N in (0, 1, 65):  # 65: a partial numba block
        Q = robot.sample(np.random.default_rng(N), N)
        J0, R0, p0 = kernels.jacobians_pinocchio(robot, Q)
        J1, R1, p1 = kernel_jacobians(kernels.chain_kernel(robot), Q, backend)
        assert J1.shape == (N, 6, 6)
        np.testing.assert_allclose(J1, J0, atol=1e-10)
        np.testing.assert_allclose(R1, R0, atol=1e-10)


def test_joint_axes_of_pinocchio_joints():
    assert joint_axis(pin.JointModelRZ())[0] == 0
    kind, a = joint_axis(pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])))
    assert kind == 0 and np.allclose(a, [0.0, 0.6, 0.8])
    kind, a = joint_axis(pin.JointModelPY())
    assert kind == 1 and np.allclose(a, [0.0, 1.0, 0.0])
    assert joint_axis(pin.JointModelHZ(0.1)) is None
    assert joint_axis(pin.JointModelSpherical()) is None
    for a in (np.array([0.0, 0.0, 1.0]), np.array([0.3, -0.4, 0.5]) / np.sqrt(0.5)):
        A = axis_frame(a)
        np.testing.assert_allclose(A.T @ A, np.eye(3), atol=1e-15)
        np.testing.assert_allclose(A[:, 2], a, atol=1e-15)
        assert np.linalg.det(A) == pytest.approx(1.0)


def test_unsupported_joint_falls_back_to_pinocchio(backend):
    model = pin.Model()
    j = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "a")
    j = model.addJoint(j, pin.JointModelHZ(0.1), pin.SE3(np.eye(3), np.array([0.3, 0, 0])), "h")
    j = model.addJoint(j, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0.2, 0, 0.1])), "b")
    model.addFrame(
        pin.Frame("ee", j, pin.SE3(np.eye(3), np.array([0.2, 0, 0])), pin.FrameType.OP_FRAME)
    )
    robot = build_robot(model, name="helical", frame="ee", task="position")
    assert kernels.chain_kernel(robot) is None
    assert "JointModelHZ" in kernels.unsupported_reason(robot)
    Q = robot.sample(np.random.default_rng(0), 200)
    b = kernels.evaluate(robot, Q, 3, TOL, backend=backend)
    ref = kernels.evaluate_reference(robot, Q, 3, TOL)
    np.testing.assert_array_equal(b.rank, ref.rank)
    np.testing.assert_allclose(b.sigma_min, ref.sigma_min, rtol=1e-6)
    np.testing.assert_allclose(b.position, ref.position, atol=1e-12)


def test_kernel_is_built_once_and_held_no_longer_than_its_robot(tmp_path):
    robot = load_robot(mixed_path(tmp_path), frame="tool")
    kernel = kernels.chain_kernel(robot)
    assert kernel is not None and kernels.unsupported_reason(robot) is None
    assert kernels.chain_kernel(robot) is kernel
    alive = weakref.ref(kernel)
    del robot, kernel
    gc.collect()
    assert alive() is None


def test_kernel_is_rebuilt_when_the_robot_changes(tmp_path):
    robot = load_robot(mixed_path(tmp_path), frame="tool", joints=["j1", "j2", "j4", "j5"])
    Q = robot.sample(np.random.default_rng(0), 200)
    first = kernels.chain_kernel(robot)
    robot = robot.holding({"j3": 0.15})  # the held prismatic
    assert kernels.chain_kernel(robot) is not first
    b = kernels.evaluate(robot, Q, 4, TOL)
    J0, _, p0 = kernels.jacobians_pinocchio(robot, Q)
    np.testing.assert_allclose(b.position, p0, atol=1e-10)
    assert_measures_equal((b.sigma_max, b.sigma_min, b.manipulability, b.rank), J0, 4)


def _leaves(x):
    if isinstance(x, (list, tuple)):
        return [leaf for v in x for leaf in _leaves(v)]
    return [x]


def test_compiled_program_is_the_direct_arithmetic_bit_for_bit(shipped, mixed):
    """entries() runs the straight-line program recorded from entries_reference():
    every entry (constants as floats, the rest as arrays) is identical, for the
    shipped arms and the mixed URDF (continuous, prismatic, unaligned joints), in
    batches of 1, 7 and 500, beyond the limits too."""
    rng = np.random.default_rng(11)
    for name, robot in all_robots(shipped, mixed):
        kernel = kernels.chain_kernel(robot)
        for count in (1, 7, 500):
            Qt = np.ascontiguousarray((robot.sample(rng, count) * 2.5).T)
            fast, slow = _leaves(kernel.entries(Qt)), _leaves(kernel.entries_reference(Qt))
            assert len(fast) == len(slow), name
            for a, b in zip(fast, slow):
                assert type(a) is type(b) and np.array_equal(a, b), name
