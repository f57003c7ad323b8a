"""MoveIt Servo thresholds: Servo's condition number from an independent Pinocchio
model, thresholds that stop closer approaches and leave well-conditioned poses alone."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
import yaml

from singscan.clearance.servo import servo_condition_numbers, servo_thresholds
from singscan.exceptions import OptionError


@pytest.fixture(scope="module")
def res(ur5):
    return servo_thresholds(ur5, 2.0, 10.0, starts=16, samples=3000)


def servo_kappa(model, data, frame_id, q):
    """σ_1/σ_6 of the unscaled 6 x 6 Jacobian, straight from a URDF model."""
    J = pin.computeFrameJacobian(model, data, q, frame_id, pin.LOCAL_WORLD_ALIGNED)
    s = np.linalg.svd(J, compute_uv=False)
    return s[0] / s[5]


def test_condition_number_as_servo_computes_it(ur5, ur5_urdf_path):
    model = pin.buildModelFromUrdf(str(ur5_urdf_path))
    data = model.createData()
    fid = model.getFrameId("tool0")
    rng = np.random.default_rng(1)
    Q = rng.uniform(-3, 3, (10, 6))
    expected = [servo_kappa(model, data, fid, q) for q in Q]
    assert servo_condition_numbers(ur5, Q) == pytest.approx(expected, rel=1e-9)


def test_known_ur5_families_found(res):
    labels = {f.family for f in res.families}
    assert {"wrist_2_joint = 0.000", "elbow_joint = 0.000"} <= labels


def test_thresholds_stop_closer_approaches(res, ur5):
    assert res.ordered and res.lower > 1
    # wrist_2_joint 1° from its singular value 0 (closer than --stop-deg 2): halted.
    rng = np.random.default_rng(5)
    for q in ur5.sample(rng, 8):
        q[4] = math.radians(1.0)
        assert servo_condition_numbers(ur5, q[None])[0] >= res.hard_stop
    # A well-conditioned pose (κ ≈ 15, over 17° from any singularity found) is not slowed.
    assert servo_condition_numbers(ur5, np.array([[0.1, -1.2, 1.5, -0.5, 0.3, 0.2]]))[0] < (
        res.lower
    )


def test_shares_of_joint_space(res):
    slowed, stopped = res.shares(res.lower, res.hard_stop)
    k = res.joint_space
    assert stopped == pytest.approx(np.mean(k >= res.hard_stop))
    assert 0 < slowed < 1 and 0 < stopped < 1
    # A lower hard stop stops more of joint space.
    assert res.shares(res.lower, res.hard_stop / 2)[1] > stopped


def test_cli_yaml_snippet(cli, tmp_path):
    png = tmp_path / "servo.png"
    proc = cli(
        "servo-thresholds",
        "ur5",
        "--frame",
        "tool0",
        "--starts",
        "8",
        "--samples",
        "500",
        "--plot",
        png,
    )
    assert proc.returncode == 0, proc.stderr
    data = yaml.safe_load(proc.stdout)
    assert set(data) == {"lower_singularity_threshold", "hard_stop_singularity_threshold"}
    assert 1 < data["lower_singularity_threshold"] < data["hard_stop_singularity_threshold"]
    assert all(type(v) is float for v in data.values())  # doubles, as ROS 2 types them
    assert "of joint space" in proc.stdout
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(stop_deg=5.0, slow_deg=5.0), "slow_deg"),
        (dict(stop_deg=-1.0), "stop_deg"),
        (dict(quantile=1.5), "quantile"),
        (dict(starts=0), "starts"),
    ],
)
def test_bad_arguments(ur5, kwargs, message):
    with pytest.raises(OptionError, match=message):
        servo_thresholds(ur5, **kwargs)


def test_fewer_joints_divide_by_sigma_n(robot_2r):
    """A 2R arm: Servo (with moveit2 PR #3750) divides by σ_2 of its 6 x 2 Jacobian,
    whose rows are x, y (the planar Jacobian) and wz = (1, 1)."""
    from conftest import planar_2r_jacobian

    q = np.array([0.3, 0.9])
    J = np.vstack([planar_2r_jacobian(q, 1.0, 1.0), [1.0, 1.0]])
    s = np.linalg.svd(J, compute_uv=False)
    assert servo_condition_numbers(robot_2r, q[None])[0] == pytest.approx(s[0] / s[1])


def test_configurations_of_a_block_are_those_of_one_at_a_time():
    """The block's Pinocchio vectors are to_pinocchio's, bit for bit, on a chain with
    continuous, prismatic and held joints (so κ is Servo's whatever the block)."""
    from kernels_support import mixed_robots
    from singscan.clearance.servo import _pinocchio_block

    rng = np.random.default_rng(5)
    for robot in mixed_robots().values():
        Q = rng.uniform(-4, 4, (40, robot.n))
        block = _pinocchio_block(robot, Q)
        assert any(robot.continuous)
        assert np.array_equal(block, np.array([robot.to_pinocchio(q) for q in Q]))
